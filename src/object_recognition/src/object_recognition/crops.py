"""Crops of object candidates for the recogniser: a square window around the candidate's bounding box with a context
margin, optionally with the pixels outside the candidate's mask greyed out. The same function cuts the training
crops (dataset capture) and the crops at run time, so the classifier sees at run time what it was trained on.
Plain Python, no ROS.
"""

from __future__ import annotations

import cv2
import numpy as np

# Context added on each side, as a fraction of the box's larger side: a CNN trained on ImageNet expects an object
# with some surroundings, and discovery's segments are often tighter than the object (a chair's seat, a table top).
CONTEXT_MARGIN = 0.15
MAX_SIDE = 256  # crops are stored and passed on at most this size (the network input is smaller)
MASK_FILL = (124, 116, 104)  # ImageNet mean RGB: "nothing" to a network normalised with it
# A candidate whose segment fills less than this share of its box is unknown: its crop shows mostly something else
# (a wall around a picture, the floor around a chair, a strip of a table). Right names fill their box far more often
# than that; chosen on lab and lounge, checked on office and studio (docs/recognition.md, docs/results.md R4).
MIN_FILL = 0.25


def context_window(bbox, image_width: int, image_height: int, margin: float = CONTEXT_MARGIN) -> tuple[int, ...]:
    """The square window (x0, y0, x1, y1), x1/y1 exclusive, centred on bbox = (x, y, w, h) px, of side
    max(w, h) * (1 + 2 margin). It may reach beyond the image (crop() pads there)."""
    x, y, w, h = (float(v) for v in bbox)
    if not (w > 0 and h > 0) or not np.all(np.isfinite([x, y, w, h])):
        raise ValueError(f"empty or invalid box {tuple(bbox)}")
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    side = max(w, h) * (1.0 + 2.0 * margin)
    cx, cy = x + w / 2.0, y + h / 2.0
    x0, y0 = int(round(cx - side / 2.0)), int(round(cy - side / 2.0))
    s = max(1, int(round(side)))
    return x0, y0, x0 + s, y0 + s


def crop(
    rgb: np.ndarray,
    bbox,
    margin: float = CONTEXT_MARGIN,
    mask: np.ndarray | None = None,
    max_side: int = MAX_SIDE,
) -> np.ndarray:
    """The context window of bbox cut from an (H, W, 3) uint8 image, square, at most max_side px (area-resampled).

    Beyond the image the window is padded by replicating the border. mask (H, W) bool, optional: pixels outside it
    become MASK_FILL (the candidate alone, without its surroundings)."""
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3) uint8 image, got {img.shape} {img.dtype}")
    h, w = img.shape[:2]
    x0, y0, x1, y1 = context_window(bbox, w, h, margin)
    if bbox[2] > w or bbox[3] > h:  # no object is larger than its image: the padding would be unbounded
        raise ValueError(f"box {tuple(bbox)} is larger than the {w}x{h} image")
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != (h, w):
            raise ValueError(f"mask of shape {m.shape} for an image of {(h, w)}")
        img = np.where(m[..., None], img, np.array(MASK_FILL, np.uint8))
    cx0, cy0, cx1, cy1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
    if cx0 >= cx1 or cy0 >= cy1:
        raise ValueError(f"box {tuple(bbox)} lies outside the {w}x{h} image")
    out = cv2.copyMakeBorder(
        np.ascontiguousarray(img[cy0:cy1, cx0:cx1]),
        cy0 - y0,
        y1 - cy1,
        cx0 - x0,
        x1 - cx1,
        cv2.BORDER_REPLICATE,
    )
    if out.shape[0] > max_side:
        out = cv2.resize(out, (max_side, max_side), interpolation=cv2.INTER_AREA)
    return out


def mask_bbox(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    """(x, y, w, h) of the True pixels of a mask, or None when it is empty."""
    ys, xs = np.nonzero(np.asarray(mask, dtype=bool))
    if len(xs) == 0:
        return None
    return int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)
