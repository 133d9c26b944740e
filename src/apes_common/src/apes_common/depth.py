"""Ranges of image regions from a depth image registered to the colour camera (the Xtion's depth_registered).

A depth image holds, per pixel, the distance along the optical axis: float metres (32FC1; 0, NaN and inf invalid)
or uint16 millimetres (16UC1, the Xtion's raw format; 0 invalid). The range of a region is the median over its
pixels with a valid depth of their distance to the camera centre (depth times the length of the pixel's ray),
so it is the distance along the region's viewing direction whatever the region's place in the image.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from apes_common.geometry import PinholeCamera

MIN_VALID_FRAC = 0.25  # a region with depth on fewer of its pixels has no range (a reflection, a window, out of range)


def depth_metres(depth: np.ndarray) -> np.ndarray:
    """A depth image as float32 metres with NaN where invalid (uint16 is millimetres); ValueError otherwise."""
    d = np.asarray(depth)
    if d.ndim != 2:
        raise ValueError(f"a depth image must be 2-D, got shape {d.shape}")
    if d.dtype == np.uint16:
        out = d.astype(np.float32) / 1000.0
        out[d == 0] = np.nan
        return out
    if d.dtype not in (np.float32, np.float64):
        raise ValueError(f"a depth image must be float metres or uint16 millimetres, got {d.dtype}")
    out = d.astype(np.float32)
    out[~np.isfinite(out) | (out <= 0)] = np.nan
    return out


def region_range(depth: np.ndarray, mask: np.ndarray, camera: PinholeCamera) -> float:
    """The range (m) of a bool mask of the colour image (module docstring), NaN when fewer than MIN_VALID_FRAC of
    its pixels have a valid depth. camera: the colour camera at the mask's resolution; the depth image may have
    another resolution (the mask is resized to it, nearest neighbour)."""
    m = np.asarray(mask, dtype=bool)
    d = depth_metres(depth)
    if m.shape != d.shape:
        m = cv2.resize(m.astype(np.uint8), (d.shape[1], d.shape[0]), interpolation=cv2.INTER_NEAREST).astype(bool)
        camera = camera.scaled(d.shape[1], d.shape[0])
    v, u = np.nonzero(m)
    if len(v) == 0:
        return math.nan
    z = d[v, u]
    valid = np.isfinite(z)
    if valid.sum() < MIN_VALID_FRAC * len(z):
        return math.nan
    x = (u[valid] + 0.5 - camera.cx) / camera.fx
    y = (v[valid] + 0.5 - camera.cy) / camera.fy
    return float(np.median(z[valid] * np.sqrt(1.0 + x * x + y * y)))
