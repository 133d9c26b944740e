"""Ranges of image regions from a depth image registered to the colour camera (the Xtion's depth_registered).

A depth image holds, per pixel, the distance along the optical axis: float metres (32FC1; 0, NaN and inf invalid)
or uint16 millimetres (16UC1, the Xtion's raw format; 0 invalid). The range of a region is the median over its
pixels with a valid depth of their distance to the camera centre (depth times the length of the pixel's ray),
so it is the distance along the region's viewing direction whatever the region's place in the image.
"""

from __future__ import annotations

import collections
import math
import threading
import time
from collections.abc import Callable

import cv2
import numpy as np

from apes_common.geometry import PinholeCamera

MIN_VALID_FRAC = 0.25  # a region with depth on fewer of its pixels has no range (a reflection, a window, out of range)


def _checked(depth: np.ndarray) -> np.ndarray:
    d = np.asarray(depth)
    if d.ndim != 2:
        raise ValueError(f"a depth image must be 2-D, got shape {d.shape}")
    if d.dtype not in (np.uint16, np.float32, np.float64):
        raise ValueError(f"a depth image must be float metres or uint16 millimetres, got {d.dtype}")
    return d


def _metres(values: np.ndarray) -> np.ndarray:
    """Depth values of a checked image as float32 metres, NaN where invalid (uint16 is millimetres, 0 invalid)."""
    if values.dtype == np.uint16:
        out = values.astype(np.float32) / 1000.0
        out[values == 0] = np.nan
        return out
    out = values.astype(np.float32)
    out[~np.isfinite(out) | (out <= 0)] = np.nan
    return out


def depth_metres(depth: np.ndarray) -> np.ndarray:
    """A depth image as float32 metres with NaN where invalid (uint16 is millimetres); ValueError otherwise."""
    return _metres(_checked(depth))


def depth_millimetres(depth: np.ndarray) -> np.ndarray:
    """A depth image as uint16 millimetres, the Xtion's raw format (16UC1, 0 = no return): the inverse of
    depth_metres to the nearest millimetre; invalid depths and those past 65.534 m are 0."""
    metres = depth_metres(depth)
    mm = np.rint(np.nan_to_num(metres, nan=0.0) * 1000.0)
    return np.where((mm >= 1) & (mm <= 65534), mm, 0).astype(np.uint16)


def region_range(depth: np.ndarray, mask: np.ndarray, camera: PinholeCamera) -> float:
    """The range (m) of a bool mask of the colour image (module docstring), NaN when fewer than MIN_VALID_FRAC of
    its pixels have a valid depth. camera: the colour camera at the mask's resolution; the depth image may have
    another resolution (the mask is resized to it, nearest neighbour)."""
    m = np.asarray(mask, dtype=bool)
    d = _checked(depth)  # only the mask's pixels are converted: this runs per candidate, per frame
    if m.shape != d.shape:
        m = cv2.resize(m.astype(np.uint8), (d.shape[1], d.shape[0]), interpolation=cv2.INTER_NEAREST).astype(bool)
        camera = camera.scaled(d.shape[1], d.shape[0])
    v, u = np.nonzero(m)
    if len(v) == 0:
        return math.nan
    z = _metres(d[v, u])
    valid = np.isfinite(z)
    if valid.sum() < MIN_VALID_FRAC * len(z):
        return math.nan
    x = (u[valid] + 0.5 - camera.cx) / camera.fx
    y = (v[valid] + 0.5 - camera.cy) / camera.fy
    return float(np.median(z[valid] * np.sqrt(1.0 + x * x + y * y)))


class DepthBuffer:
    """The latest depth images by stamp, for pairing each colour image with the depth image of its moment.

    A camera driver publishes depth and colour on two topics, so the depth image of a colour image's stamp may
    arrive just after it. :meth:`nearest` returns the buffered item whose stamp is nearest within match_s; while a
    live stream (its latest item within live_s of the stamp asked for) has not reached that stamp yet, it waits for
    it up to match_s of clock time. Thread-safe: add from a subscriber callback, nearest from a processing thread.
    clock (seconds) and wait (block up to a timeout in seconds, with the buffer's lock held: a
    threading.Condition's wait, woken by add) are time.monotonic and the buffer's condition by default; a test
    gives its own to run the waiting without the wall clock.
    """

    def __init__(
        self,
        match_s: float,
        max_len: int = 10,
        live_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        wait: Callable[[float], object] | None = None,
    ):
        if match_s < 0 or max_len < 1:
            raise ValueError(f"invalid depth buffer: match_s {match_s}, max_len {max_len}")
        self.match_s, self.live_s = float(match_s), float(live_s)
        self._items: collections.deque = collections.deque(maxlen=max_len)
        self._cond = threading.Condition()
        self._clock = clock
        self._wait = wait or self._cond.wait

    def add(self, stamp: float, item) -> None:
        with self._cond:
            self._items.append((float(stamp), item))
            self._cond.notify_all()

    def nearest(self, stamp: float, wait: bool = True):
        """The item nearest stamp within match_s, or None (class docstring: it may wait up to match_s)."""
        deadline = self._clock() + (self.match_s if wait else 0.0)
        with self._cond:
            while True:
                near = min(self._items, key=lambda d: abs(d[0] - stamp), default=None)
                if near is not None and abs(near[0] - stamp) <= self.match_s:
                    return near[1]
                latest = self._items[-1][0] if self._items else -math.inf
                left = deadline - self._clock()
                if not (stamp - self.live_s < latest < stamp) or left <= 0:
                    return None
                self._wait(left)
