"""What a structured-light depth camera (the robot's Asus Xtion) does to a range image that the simulator does not:
the shadows of its projector.

The projector sits a baseline beside the infrared camera. A point the camera sees but the projector cannot (a nearer
surface lies on the ray between them) gets no pattern and so no range: a strip without returns along the side of
every near object that faces away from the projector, on what lies behind it, as wide as the two surfaces' disparity
difference f b (1 / z_near - 1 / z_far). The simulator renders exact ranges, so evaluations that ask how discovery
fares with the robot's depth camera add these (`./apes eval discovery --scene S --depth-shadows`).
"""

from __future__ import annotations

import numpy as np

XTION_BASELINE_M = 0.075  # projector to infrared camera, Asus Xtion / PrimeSense Carmine


def projector_shadows(depth: np.ndarray, fx: float, baseline_m: float = XTION_BASELINE_M) -> np.ndarray:
    """The (H, W) bool mask of the pixels that a projector baseline_m to the camera's right (image +u; negative: to
    its left) cannot light. depth: metres along the optical axis (inf or NaN: nothing there, never an occluder).

    A point at column u and depth z is at projector column u - fx b / z. Seen from the projector, a point is hidden
    when a point to its right in the image (towards the projector) lands further left on the projector's image.
    Hand-written: a running minimum along each row, which no library offers for this geometry."""
    z = np.asarray(depth, dtype=np.float64)
    if z.ndim != 2 or not fx > 0:
        raise ValueError(f"expected an (H, W) range image and fx > 0, got {z.shape} and fx={fx}")
    if baseline_m < 0:
        return projector_shadows(z[:, ::-1], fx, -baseline_m)[:, ::-1]
    known = np.isfinite(z) & (z > 0)
    disparity = np.where(known, fx * baseline_m / np.where(known, z, 1.0), 0.0)
    key = np.arange(z.shape[1])[None, :] - disparity  # projector column
    key = np.where(known, key, np.inf)  # no surface there: it occludes nothing
    # the smallest projector column among the pixels strictly to the right of each pixel
    right_min = np.minimum.accumulate(key[:, ::-1], axis=1)[:, ::-1]
    right_min = np.concatenate([right_min[:, 1:], np.full((z.shape[0], 1), np.inf)], axis=1)
    return known & (key > right_min + 0.5)  # half a pixel: a surface does not shadow itself


def with_projector_shadows(depth: np.ndarray, fx: float, baseline_m: float = XTION_BASELINE_M) -> np.ndarray:
    """The range image as the depth camera gives it: NaN (no return) where the projector cannot light (float32)."""
    out = np.array(depth, dtype=np.float32)
    out[projector_shadows(depth, fx, baseline_m)] = np.nan
    return out
