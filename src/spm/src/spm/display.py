"""How place models look, in rviz and in figures: one stable colour per label (pure Python, no ROS)."""

from __future__ import annotations

import colorsys
import hashlib

UNKNOWN_RGBA = (0.6, 0.6, 0.6, 1.0)


def label_rgba(label: str, unknown: str = "unknown") -> tuple[float, float, float, float]:
    """A stable colour for a label (the same in every run and process): hue from a hash of the name."""
    if label == unknown:
        return UNKNOWN_RGBA
    h = int.from_bytes(hashlib.sha1(label.encode()).digest()[:4], "big") / 2**32
    r, g, b = colorsys.hsv_to_rgb(h, 0.75, 0.95)
    return (r, g, b, 1.0)
