"""sensor_msgs/Image <-> numpy without cv_bridge (Debian's cv_bridge breaks under numpy 2).

Works on any object with the fields of sensor_msgs/Image (height, width, encoding, is_bigendian, step, data), so the
library needs no rospy; nodes pass their messages straight in.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

# encoding -> (numpy dtype, channels)
ENCODINGS: dict[str, tuple[np.dtype, int]] = {
    "rgb8": (np.dtype(np.uint8), 3),
    "bgr8": (np.dtype(np.uint8), 3),
    "mono8": (np.dtype(np.uint8), 1),
    "mono16": (np.dtype(np.uint16), 1),
    "16UC1": (np.dtype(np.uint16), 1),
    "32FC1": (np.dtype(np.float32), 1),
}


class ImageEncodingError(ValueError):
    """An image whose encoding, size or buffer cannot be converted."""


@dataclass
class ImageFields:
    """The fields of a sensor_msgs/Image, for building a message without rospy."""

    height: int
    width: int
    encoding: str
    is_bigendian: int
    step: int
    data: bytes


def image_to_numpy(msg) -> np.ndarray:
    """An (h, w, 3) or (h, w) array in native byte order; step padding is dropped. Raises ImageEncodingError."""
    if msg.encoding not in ENCODINGS:
        # repr: an encoding of any characters stays one line
        raise ImageEncodingError(f"unsupported image encoding {msg.encoding!r} (supported: {', '.join(ENCODINGS)})")
    dtype, channels = ENCODINGS[msg.encoding]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise ImageEncodingError(f"empty image {w}x{h}")
    row_bytes = w * channels * dtype.itemsize
    if step < row_bytes:
        raise ImageEncodingError(f"step {step} is shorter than a row of {row_bytes} bytes ({msg.encoding}, width {w})")
    data = msg.data if isinstance(msg.data, (bytes, bytearray, memoryview)) else bytes(msg.data)
    if len(data) < step * h:
        raise ImageEncodingError(f"image buffer of {len(data)} bytes is shorter than step*height = {step * h}")
    rows = np.frombuffer(data, np.uint8, count=step * h).reshape(h, step)[:, :row_bytes]
    order = ">" if msg.is_bigendian else "<"
    arr = np.ascontiguousarray(rows).view(dtype.newbyteorder(order)).reshape(h, w, channels)
    arr = arr.astype(dtype.newbyteorder("="), copy=False)
    return arr[:, :, 0] if channels == 1 else arr


def numpy_to_image(array: np.ndarray, encoding: str, step: int | None = None, bigendian: bool = False) -> ImageFields:
    """The fields of a sensor_msgs/Image holding array; rows may be padded to step bytes."""
    if encoding not in ENCODINGS:
        raise ImageEncodingError(f"unsupported image encoding {encoding!r} (supported: {', '.join(ENCODINGS)})")
    dtype, channels = ENCODINGS[encoding]
    arr = np.asarray(array)
    expected_ndim = 3 if channels == 3 else 2
    if arr.ndim != expected_ndim or (channels == 3 and arr.shape[2] != 3):
        raise ImageEncodingError(f"array of shape {arr.shape} does not fit encoding '{encoding}'")
    h, w = arr.shape[:2]
    row_bytes = w * channels * dtype.itemsize
    step = row_bytes if step is None else int(step)
    if step < row_bytes:
        raise ImageEncodingError(f"step {step} is shorter than a row of {row_bytes} bytes")
    raw = np.ascontiguousarray(arr.astype(dtype.newbyteorder(">" if bigendian else "<"))).view(np.uint8)
    raw = raw.reshape(h, row_bytes)
    if step > row_bytes:
        raw = np.concatenate([raw, np.zeros((h, step - row_bytes), np.uint8)], axis=1)
    return ImageFields(h, w, encoding, int(bigendian), step, raw.tobytes())


def to_rgb8(msg) -> np.ndarray:
    """An (h, w, 3) uint8 RGB array of a colour image message (rgb8 or bgr8)."""
    arr = image_to_numpy(msg)
    if msg.encoding == "bgr8":
        return np.ascontiguousarray(arr[:, :, ::-1])
    if msg.encoding != "rgb8":
        raise ImageEncodingError(f"expected a colour image (rgb8 or bgr8), got '{msg.encoding}'")
    return arr


NATIVE_BIGENDIAN = sys.byteorder == "big"


def paste_mask(crop, x_offset: int, y_offset: int, shape) -> np.ndarray:
    """A full (h, w) bool mask from a mask cropped to a bounding box at (x_offset, y_offset) (an ObjectCandidate's
    bbox-cropped mask); what lies beyond the image is dropped."""
    full = np.zeros(shape[:2], dtype=bool)
    crop = np.asarray(crop, dtype=bool)
    x, y = int(x_offset), int(y_offset)
    h, w = min(crop.shape[0], full.shape[0] - y), min(crop.shape[1], full.shape[1] - x)
    if h > 0 and w > 0:
        full[y : y + h, x : x + w] = crop[:h, :w]
    return full
