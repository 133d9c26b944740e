"""How place models look, in rviz and in figures: one stable colour per label (pure Python, no ROS)."""

from __future__ import annotations

import colorsys
import hashlib

from attentive_robot.exploration.display import (
    CANDIDATE_RGBA,
    FIXATION_RGBA,
    INHIBITED_RGBA,
    PLAN_RGBA,
    TARGET_RGBA,
)

UNKNOWN_RGBA = (0.6, 0.6, 0.6, 1.0)

# A label's hue keeps this far (degrees) from every exploration marker's, so that in rviz a place-model node never
# reads as a fixation, a candidate, an inhibited disc, the planned tour or the target.
MARKER_HUE_MARGIN_DEG = 15.0
EXPLORATION_RGBAS = (CANDIDATE_RGBA, FIXATION_RGBA, INHIBITED_RGBA, PLAN_RGBA, TARGET_RGBA)


def hue_deg(rgba) -> float:
    return colorsys.rgb_to_hsv(*rgba[:3])[0] * 360.0


def _free_hue_arcs(margin: float) -> list[tuple[float, float]]:
    """The arcs of the hue circle [0, 360) farther than margin from every exploration marker hue, in order."""
    blocked = []
    for h in sorted(hue_deg(c) for c in EXPLORATION_RGBAS):
        lo, hi = h - margin, h + margin
        if blocked and lo <= blocked[-1][1]:
            blocked[-1] = (blocked[-1][0], max(blocked[-1][1], hi))
        else:
            blocked.append((lo, hi))
    # the circle: an arc blocked past 360 wraps to the start
    if blocked[-1][1] - 360.0 >= blocked[0][0]:
        blocked[0] = (blocked[-1][0] - 360.0, max(blocked[0][1], blocked[-1][1] - 360.0))
        blocked.pop()
    free = [(blocked[k][1], blocked[k + 1][0]) for k in range(len(blocked) - 1)]
    free.append((blocked[-1][1], blocked[0][0] + 360.0))
    return [(lo, hi) for lo, hi in free if hi > lo]


FREE_HUE_ARCS = _free_hue_arcs(MARKER_HUE_MARGIN_DEG)


def label_rgba(label: str, unknown: str = "unknown") -> tuple[float, float, float, float]:
    """A stable colour for a label (the same in every run and process): a hash of the name picks a hue among the
    free arcs (FREE_HUE_ARCS), uniformly over their total length."""
    if label == unknown:
        return UNKNOWN_RGBA
    u = int.from_bytes(hashlib.sha1(label.encode()).digest()[:4], "big") / 2**32
    t = u * sum(hi - lo for lo, hi in FREE_HUE_ARCS)
    for lo, hi in FREE_HUE_ARCS:
        if t < hi - lo:
            break
        t -= hi - lo
    h = ((lo + min(t, hi - lo)) % 360.0) / 360.0
    r, g, b = colorsys.hsv_to_rgb(h, 0.75, 0.95)
    return (r, g, b, 1.0)
