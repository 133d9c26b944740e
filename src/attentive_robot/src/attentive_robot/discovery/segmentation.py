"""Felzenszwalb-Huttenlocher graph segmentation at a working resolution (thesis App. B, first step).

The thesis segments 640x480 frames with sigma 0.7, k 150 and a minimum segment size of 1000 px. Segmentation is the
most expensive step of discovery, so it runs at a reduced working resolution; the minimum size is scaled with the
image area so that it keeps covering the same solid angle.

k and resolution: the merge criterion is w(e) <= Int(C) + k/|C|. At a smaller resolution the same physical region has
fewer pixels, so an unchanged k merges more (k/|C| grows by the area ratio), while the area-averaging resize lowers
the internal differences Int(C) (which merges less). So the k a segmenter runs with is given for its working
resolution (DiscoveryParams.seg_k_working, the extra levels' own k), the minimum size at the reference.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

# The resolution the thesis parameters were chosen for (the Asus Xtion).
REFERENCE_WIDTH = 640
REFERENCE_HEIGHT = 480


def scaled_min_size(min_size: int, width: int, height: int) -> int:
    """The minimum segment size at width x height covering the same image fraction as min_size at 640x480."""
    return max(1, int(round(min_size * (width * height) / (REFERENCE_WIDTH * REFERENCE_HEIGHT))))


class GraphSegmenter:
    """OpenCV ximgproc GraphSegmentation at a working resolution of width x height: sigma, k at that resolution,
    and min_size (px) at the 640x480 reference, scaled by area (pipeline.level_segmenters builds a level's from
    DiscoveryParams).

    `segment(rgb)` takes an image at any resolution, resizes it to the working resolution (INTER_AREA) and returns a
    label image there with labels 0..n-1.
    """

    def __init__(self, sigma: float, k: float, min_size: int, width: int, height: int):
        if width <= 0 or height <= 0:
            raise ValueError(f"working resolution must be positive, got {width}x{height}")
        if sigma < 0 or k <= 0 or min_size < 1:
            raise ValueError(f"invalid segmentation parameters sigma={sigma} k={k} min_size={min_size}")
        self.width = int(width)
        self.height = int(height)
        self.sigma = float(sigma)
        self.k = float(k)
        self.min_size = scaled_min_size(min_size, self.width, self.height)
        self._seg = cv2.ximgproc.segmentation.createGraphSegmentation(self.sigma, self.k, self.min_size)

    def resize(self, rgb: np.ndarray) -> np.ndarray:
        """The image at the working resolution (unchanged when it already is)."""
        h, w = rgb.shape[:2]
        if (w, h) == (self.width, self.height):
            return rgb
        # INTER_AREA is fast only for integer factors: average by the largest one, then interpolate the rest
        # (640x480 -> 320x240 -> 256x192 costs ~0.4 ms instead of ~2.3 ms for a direct INTER_AREA).
        f = min(w // self.width, h // self.height)
        if f >= 2 and w % f == 0 and h % f == 0:
            rgb = cv2.resize(rgb, (w // f, h // f), interpolation=cv2.INTER_AREA)
            if (w // f, h // f) == (self.width, self.height):
                return rgb
            return cv2.resize(rgb, (self.width, self.height), interpolation=cv2.INTER_LINEAR)
        return cv2.resize(rgb, (self.width, self.height), interpolation=cv2.INTER_AREA)

    def segment_working(self, rgb_working: np.ndarray) -> np.ndarray:
        """Labels (h, w) int32, 0..n-1 as OpenCV numbers segments, of an image already at the working resolution.

        Not renumbered here (it costs a pass over the image); build_rag renumbers a label image with gaps.
        """
        if rgb_working.shape[:2] != (self.height, self.width):
            got = f"{rgb_working.shape[1]}x{rgb_working.shape[0]}"
            raise ValueError(f"expected a {self.width}x{self.height} image, got {got}")
        return self._seg.processImage(np.ascontiguousarray(rgb_working))

    def segment(self, rgb: np.ndarray) -> np.ndarray:
        return self.segment_working(self.resize(rgb))


# The widest shadow of a structured-light camera, as a share of the image width: its projector sits a baseline b
# beside the camera, so an edge at the nearest range z casts a shadow up to f b / z wide on what lies behind it. The
# Asus Xtion: b 7.5 cm, z 0.8 m (its nearest range), f = 0.90 of the width (58 deg across): 0.085.
SHADOW_WIDTH_FRAC = 0.085


def fill_shadows(depth: np.ndarray, max_gap_px: int) -> np.ndarray:
    """The range image with each short run of pixels without a return along a row (at most max_gap_px, with a
    return at both ends) given the farther of its two ends' ranges; every other pixel as it was (float64).

    A structured-light camera cannot see its projector's pattern where the occluding edge shades it: a strip without
    returns along one side of every near object, on the background. Taking the farther range puts the jump at the
    object's edge, where split_at_range_jumps cuts; left without returns the strip would join object and background.
    Runs that touch the image border or are wider than max_gap_px (a window, a black surface, beyond the range)
    stay without a return."""
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim != 2:
        raise ValueError(f"expected an (H, W) range image, got {depth.shape}")
    known = np.isfinite(depth) & (depth > 0)
    if known.all() or max_gap_px < 1:
        return depth.copy()
    h, w = depth.shape
    cols = np.broadcast_to(np.arange(w), (h, w))
    # the nearest pixel with a return at or before / at or after each pixel of its row (-1 / w: none)
    left = np.maximum.accumulate(np.where(known, cols, -1), axis=1)
    right = np.minimum.accumulate(np.where(known, cols, w)[:, ::-1], axis=1)[:, ::-1]
    gap = ~known & (left >= 0) & (right < w) & (right - left - 1 <= max_gap_px)
    ends = [np.take_along_axis(depth, np.clip(end, 0, w - 1), axis=1) for end in (left, right)]
    return np.where(gap, np.maximum(*ends), depth)


def split_at_range_jumps(labels: np.ndarray, depth: np.ndarray, max_jump: float) -> np.ndarray:
    """The segments of a label image cut where the range jumps: labels 0..n-1 of the connected pieces of each
    segment whose 4-neighbours differ in range by at most max_jump of the nearer one (relative).

    Colour alone cannot part touching things of one colour (chairs side by side, a brown chair before a brown door);
    their ranges can. A slanted surface changes its range smoothly (a floor 5 m away by about 2 % a pixel at 256 px
    across 58 deg), an occluding edge by much more. depth: metres, same shape; NaN, inf or <= 0 (no return) never
    cuts, so a strip without returns along an edge (a structured-light camera's shadow) would join the two sides:
    give such strips a range first (fill_shadows). Every new segment lies inside one old one.
    """
    labels = np.asarray(labels)
    depth = np.asarray(depth, dtype=np.float64)
    if depth.shape != labels.shape:
        raise ValueError(f"depth {depth.shape} does not match the labels {labels.shape}")
    if not max_jump > 0:
        raise ValueError(f"max_jump must be > 0, got {max_jump}")
    h, w = labels.shape
    known = np.isfinite(depth) & (depth > 0)

    def joined(a, b):  # neighbour pairs (a, b) that stay in one piece
        same = labels[a] == labels[b]
        both = known[a] & known[b]
        with np.errstate(invalid="ignore"):  # NaN ranges: not both known, so never compared
            near = np.abs(depth[a] - depth[b]) <= max_jump * np.minimum(depth[a], depth[b])
        return same & (~both | near)

    # OpenCV's connected components cannot cut between two pixels, so the pixels go on the even cells of a grid
    # twice as fine and each kept neighbour link on the odd cell between them: 4-connected pieces of that grid are
    # the pieces of the label image (8x faster at 256x192 than scipy's connected_components on the pixel graph).
    grid = np.zeros((2 * h - 1, 2 * w - 1), np.uint8)
    grid[::2, ::2] = 1
    grid[::2, 1::2] = joined((slice(None), slice(None, -1)), (slice(None), slice(1, None)))
    grid[1::2, ::2] = joined((slice(None, -1), slice(None)), (slice(1, None), slice(None)))
    _, pieces = cv2.connectedComponents(grid, connectivity=4, ltype=cv2.CV_32S)
    pieces = pieces[::2, ::2] - 1  # 0 is the links' background
    return raster_order(pieces)


def raster_order(labels: np.ndarray) -> np.ndarray:
    """Labels 0..n-1 renumbered in the order they first appear in raster order (a no-op when they already do)."""
    flat = labels.ravel()
    if flat.size == 0 or (flat[0] == 0 and np.all(np.diff(np.maximum.accumulate(flat)) <= 1)):
        return labels.astype(np.int32, copy=False)
    _, first, inverse = np.unique(flat, return_index=True, return_inverse=True)
    rank = np.empty(first.size, np.int32)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size, dtype=np.int32)
    return rank[inverse].reshape(labels.shape)


def compact_labels(labels: np.ndarray) -> np.ndarray:
    """labels renumbered 0..n-1 keeping their order (a no-op when already compact)."""
    labels = np.asarray(labels)
    counts = np.bincount(labels.ravel())
    present = counts > 0
    if present.all():
        return labels.astype(np.int32, copy=False)
    lut = np.cumsum(present) - 1
    return lut[labels].astype(np.int32)


def felzenszwalb_skimage(rgb: np.ndarray, sigma: float, k: float, min_size: int) -> np.ndarray:
    """scikit-image's felzenszwalb with the same parameter meaning (a reference for parity checks).

    skimage scales its `scale` by 1/255 internally because it works on [0, 1] floats, so k means the same as in
    OpenCV, which works on 0..255 values.
    """
    from skimage.segmentation import felzenszwalb

    return compact_labels(felzenszwalb(rgb, scale=k, sigma=sigma, min_size=min_size))


def _pairs(x: np.ndarray) -> np.ndarray:
    x = x.astype(np.float64)
    return x * (x - 1.0) / 2.0


def adjusted_rand_index(a: np.ndarray, b: np.ndarray) -> float:
    """Hubert-Arabie adjusted Rand index of two partitions (label arrays of one shape), from the contingency table.

    1 for identical partitions (up to renaming), about 0 for independent ones.
    """
    a = np.asarray(a).ravel()
    b = np.asarray(b).ravel()
    if a.shape != b.shape:
        raise ValueError("partitions must have the same number of elements")
    n = a.size
    _, ai = np.unique(a, return_inverse=True)
    _, bi = np.unique(b, return_inverse=True)
    nb = int(bi.max()) + 1
    table = np.bincount(ai.astype(np.int64) * nb + bi, minlength=(int(ai.max()) + 1) * nb)
    index = _pairs(table).sum()
    sum_a = _pairs(np.bincount(ai)).sum()
    sum_b = _pairs(np.bincount(bi)).sum()
    expected = sum_a * sum_b / (n * (n - 1) / 2.0) if n > 1 else 0.0
    maximum = 0.5 * (sum_a + sum_b)
    if math.isclose(maximum, expected):
        # Both partitions trivial (all one cluster or all singletons): identical structure.
        return 1.0
    return float((index - expected) / (maximum - expected))
