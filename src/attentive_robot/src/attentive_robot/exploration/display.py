"""Display geometry of the exploration, shared by the exploration node (rviz markers, the APF image) and the
evaluation (its panorama), so both draw what the evaluation measures. Plain Python, no ROS.

Directions are (pan, tilt) in radians in the base frame; pan is positive to the left.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import cv2
import numpy as np

from apes_common.geometry import direction_to_vector

if TYPE_CHECKING:
    from attentive_robot.exploration.explorer import Explorer

# The exploration's marker colours (RGBA in [0, 1]), in rviz (exploration_msgs) and wherever they are looked for.
FIXATION_RGBA = (0.1, 0.3, 1.0, 1.0)  # blue, as the scanpath of Fig. 2.6
TARGET_RGBA = (1.0, 0.0, 1.0, 1.0)
INHIBITED_RGBA = (1.0, 0.35, 0.1, 0.18)  # translucent: the scene stays visible through the discs
CANDIDATE_RGBA = (0.1, 0.9, 0.2, 1.0)  # green crosses of Fig. 2.4
INHIBITED_CANDIDATE_RGBA = (0.55, 0.55, 0.55, 1.0)
UNSEEN_RGBA = (1.0, 1.0, 1.0, 0.6)  # coverage cells no view has seen yet
PLAN_RGBA = (1.0, 0.6, 0.0, 0.8)  # orange: the coverage tour the explorer plans next


def great_circle_path(directions, max_step: float = math.radians(2.0)) -> np.ndarray:
    """(M, 2) directions (pan, tilt) rad along the great-circle arcs joining consecutive directions, points no
    more than max_step apart; the input points are kept, the first and last are the ends. The head's own path is
    the straight (pan, tilt) line, but scanpath lengths are measured along great circles: this is what is
    measured."""
    d = np.asarray(directions, dtype=float).reshape(-1, 2)
    if len(d) < 2:
        return d.copy()
    if max_step <= 0:
        raise ValueError(f"max_step must be > 0, got {max_step}")
    vec = direction_to_vector(d[:, 0], d[:, 1])
    out = [d[:1]]
    for a, b, pb in zip(vec[:-1], vec[1:], d[1:], strict=True):
        angle = math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))
        n = max(1, math.ceil(angle / max_step))
        if angle < 1e-9 or math.pi - angle < 1e-9:
            # identical or antipodal ends: no unique arc; keep the endpoint
            out.append(pb[None, :])
            continue
        s = np.linspace(0.0, 1.0, n + 1)[1:]
        pts = (np.sin((1 - s) * angle)[:, None] * a + np.sin(s * angle)[:, None] * b) / math.sin(angle)
        pan = np.arctan2(pts[:, 1], pts[:, 0])
        tilt = np.arctan2(pts[:, 2], np.hypot(pts[:, 0], pts[:, 1]))
        seg = np.stack([pan, tilt], axis=-1)
        seg[-1] = pb  # the exact endpoint (no atan2 round-off, no pan wrap)
        out.append(seg)
    return np.concatenate(out)


def sphere_points(directions, radius: float = 1.0, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(N, 3) points at radius along the directions (pan, tilt) rad from centre, in the base frame."""
    d = np.asarray(directions, dtype=float).reshape(-1, 2)
    return np.asarray(centre, dtype=float)[None, :] + radius * direction_to_vector(d[:, 0], d[:, 1])


def z_to_direction_quaternion(pan: float, tilt: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation Rz(pan) Ry(pi/2 - tilt), which turns the z axis onto direction (pan, tilt):
    the orientation of a disc (flat cylinder) facing the centre of the viewing sphere."""
    s1, c1 = math.sin(pan / 2.0), math.cos(pan / 2.0)
    half = (math.pi / 2.0 - tilt) / 2.0
    s2, c2 = math.sin(half), math.cos(half)
    return (-s1 * s2, c1 * s2, s1 * c2, c1 * c2)


def field_pixel(pan, tilt, pan_limits, tilt_limits, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (x right, y down) of directions in an image spanning the limits as Explorer.apf_image
    does: column 0 = the left (upper) pan limit, row 0 = the upper tilt limit, pixel centres at integers."""
    (p0, p1), (t0, t1) = pan_limits, tilt_limits
    x = (p1 - np.asarray(pan, dtype=float)) / (p1 - p0) * width - 0.5
    y = (t1 - np.asarray(tilt, dtype=float)) / (t1 - t0) * height - 0.5
    return x, y


def apf_rgb(explorer: Explorer, width: int, height: int, current=None, target=None) -> np.ndarray:
    """The APF of the uninhibited candidates over the field as an (height, width, 3) uint8 colour image (Fig. 2.3a):
    jet colour map scaled by the image's own maximum (phi's peak is below 1 when candidates are apart), past
    fixations as white circles of the inhibition radius, the current gaze as a white cross, the target as a
    magenta dot."""
    phi = explorer.apf_image(width, height)
    peak = float(phi.max())
    grey = np.zeros(phi.shape, np.uint8) if peak <= 0 else np.clip(phi / peak * 255.0, 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(grey, cv2.COLORMAP_JET), cv2.COLOR_BGR2RGB)
    pl, tl = explorer.params.pan_limits, explorer.params.tilt_limits
    px_per_rad = width / (pl[1] - pl[0])
    eps = math.radians(explorer.params.inhibition_radius_deg)
    for pan, tilt in explorer.fixations:
        x, y = field_pixel(pan, tilt, pl, tl, width, height)
        cv2.circle(rgb, (int(round(float(x))), int(round(float(y)))), max(1, int(eps * px_per_rad)), (255, 255, 255), 1)
    for point, colour, kind in ((current, (255, 255, 255), "cross"), (target, (255, 0, 255), "dot")):
        if point is None:
            continue
        x, y = field_pixel(point[0], point[1], pl, tl, width, height)
        pt = (int(round(float(x))), int(round(float(y))))
        if kind == "cross":
            cv2.drawMarker(rgb, pt, colour, cv2.MARKER_CROSS, max(5, width // 25), 1)
        else:
            cv2.circle(rgb, pt, max(2, width // 60), colour, -1)
    return rgb
