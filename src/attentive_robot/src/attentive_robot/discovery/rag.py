"""Region adjacency graph of one segmented frame (thesis App. B, second step), vectorised over the label image.

Conventions:
- The label image lives at the working resolution (w, h); attributes are reported at the INPUT resolution (W, H) of
  the camera, using the nearest-neighbour upsampling that `RegionGraph.mask` uses: input pixel X belongs to working
  pixel floor(X * w / W). Areas, centroids and boxes are therefore exactly those of the upsampled masks.
- Pixel coordinates are OpenCV/ROS ones: pixel (u, v) is centred at integer u, v, as the camera's K expects.
- The enclosing-disk radius is the largest distance from the centroid to the centre of a segment pixel. The
  farthest pixel of a set from any point is a boundary pixel (otherwise its outward 4-neighbour would be farther),
  so only boundary pixels are visited. At a reduced working resolution the distance is taken to the centres of the
  working pixels' input blocks (off by at most half a block). The radius is at least half a pixel, so rho > 0.
- Mean colour: the mean RGB of the segment's pixels, expressed in CIELAB (cv2, L 0..100, a and b about -128..127),
  so colour distances are perceptual without converting every pixel.
- Directions: the centroid pixel through the camera at the head angles of the image stamp (the thesis's mu_l), and
  the angular radius of the disk (the largest angle to 4 rim points, as geometry.angular_radius does). The solid
  angle is the sum of the segment's pixel solid angles (each working pixel: its input block's pixel count times the
  solid angle of an input pixel at the block centre).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import cv2
import numpy as np
import scipy.sparse as sp

from apes_common.geometry import PinholeCamera, angular_distance, pixel_solid_angles, pixels_to_directions
from attentive_robot.discovery.segmentation import compact_labels

# Columns of the per-label sums that merging can add up.
_AREA, _SUM_U, _SUM_V, _COUNT, _SUM_R, _SUM_G, _SUM_B, _OMEGA = range(8)
_CONSTANT_COLUMNS = [_AREA, _SUM_U, _SUM_V, _COUNT, _OMEGA]  # per-pixel weights fixed by the camera: PixelGrid


class PixelGrid:
    """Per-working-pixel constants for one (camera, working size): input coverage, block centres, solid angles.

    Cached by the pipeline: it depends only on the camera and the working resolution.
    """

    def __init__(self, camera: PinholeCamera, width: int, height: int):
        self.camera = camera
        self.width, self.height = int(width), int(height)
        big_w, big_h = camera.width, camera.height
        # Input pixels X with floor(X * w / W) == x: X in [ceil(x W / w), ceil((x + 1) W / w)).
        xs, ys = np.arange(self.width), np.arange(self.height)
        self.x_start = (xs * big_w + self.width - 1) // self.width
        self.x_end = ((xs + 1) * big_w + self.width - 1) // self.width
        self.y_start = (ys * big_h + self.height - 1) // self.height
        self.y_end = ((ys + 1) * big_h + self.height - 1) // self.height
        self.centre_x = (self.x_start + self.x_end - 1) / 2.0
        self.centre_y = (self.y_start + self.y_end - 1) / 2.0
        cover = np.outer(self.y_end - self.y_start, self.x_end - self.x_start).astype(np.float64)
        uu, vv = np.meshgrid(self.centre_x, self.centre_y)
        self.cover = cover.ravel()
        self.weighted_x = (cover * uu).ravel()
        self.weighted_y = (cover * vv).ravel()
        self.solid_angle = (pixel_solid_angles(camera, uu, vv) * cover).ravel()
        # Per-pixel weights in the order of _CONSTANT_COLUMNS, and a one-hot CSR skeleton for label_sums.
        self.constants = np.stack(
            [self.cover, self.weighted_x, self.weighted_y, np.ones_like(self.cover), self.solid_angle], axis=1
        )
        self.ones = np.ones(self.width * self.height)
        self.indptr = np.arange(self.width * self.height + 1, dtype=np.int64)
        # Input row/column -> working row/column, for masks at the input resolution.
        self.row_of = (np.arange(big_h) * self.height) // big_h
        self.col_of = (np.arange(big_w) * self.width) // big_w

    def matches(self, camera: PinholeCamera, width: int, height: int) -> bool:
        return camera == self.camera and (width, height) == (self.width, self.height)

    def upsample(self, image: np.ndarray) -> np.ndarray:
        """A working-resolution image at the input resolution (nearest neighbour, the masks' convention)."""
        return image[self.row_of[:, None], self.col_of[None, :]]


@dataclass
class RegionGraph:
    """Nodes (segments) with attributes and undirected adjacency edges of one frame. Arrays are indexed by label."""

    labels: np.ndarray  # (h, w) int32 label image at the working resolution, labels 0..n-1
    area_px: np.ndarray  # (n,) int64, pixels at the input resolution
    centroid: np.ndarray  # (n, 2) float (u, v) at the input resolution
    radius_px: np.ndarray  # (n,) enclosing-disk radius, input pixels
    bbox: np.ndarray  # (n, 4) int64 (x, y, w, h) at the input resolution
    lab: np.ndarray  # (n, 3) mean colour in CIELAB
    rgb: np.ndarray  # (n, 3) mean RGB 0..255
    edges: np.ndarray  # (E, 2) int64, i < j, sorted
    boundary_len: np.ndarray  # (E,) number of 4-neighbour pixel pairs across the edge (working resolution)
    pan: np.ndarray  # (n,) rad, centroid direction
    tilt: np.ndarray  # (n,) rad
    angular_radius: np.ndarray  # (n,) rad
    solid_angle: np.ndarray  # (n,) sr
    boundary_px: np.ndarray  # (n,) boundary pixels (other-label 4-neighbour or image border); merged: the old ones
    sums: np.ndarray  # (n, 8) per-label sums (area, u, v, pixel count, r, g, b, solid angle) for merging
    border_idx: np.ndarray = field(repr=False)  # flat indices of boundary pixels (working resolution)
    border_labels: np.ndarray = field(repr=False)  # their labels
    grid: PixelGrid = field(repr=False)

    @property
    def n(self) -> int:
        return int(self.area_px.shape[0])

    @property
    def input_shape(self) -> tuple[int, int]:
        return (self.grid.camera.height, self.grid.camera.width)

    @property
    def degree(self) -> np.ndarray:
        return np.bincount(self.edges.ravel(), minlength=self.n)

    def neighbours(self, i: int) -> set[int]:
        e = self.edges
        return set(e[e[:, 0] == i, 1].tolist()) | set(e[e[:, 1] == i, 0].tolist())

    def mask(self, label: int) -> np.ndarray:
        """Bool (H, W) mask of one segment at the input resolution."""
        return self.grid.upsample(self.labels == label)

    def label_image(self) -> np.ndarray:
        """The label image at the input resolution."""
        return self.grid.upsample(self.labels)


def neighbour_pairs(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Label pairs (a, b) of horizontally and vertically neighbouring pixels that differ, with the masks of where
    they differ (horizontal (h, w-1), vertical (h-1, w))."""
    dh = labels[:, :-1] != labels[:, 1:]
    dv = labels[:-1, :] != labels[1:, :]
    a = np.concatenate([labels[:, :-1][dh], labels[:-1, :][dv]])
    b = np.concatenate([labels[:, 1:][dh], labels[1:, :][dv]])
    return a, b, dh, dv


def boundary_mask(dh: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Pixels with a 4-neighbour of another label, plus the image border (segments end there too)."""
    h, w = dv.shape[0] + 1, dh.shape[1] + 1
    border = np.zeros((h, w), dtype=bool)
    border[:, :-1] |= dh
    border[:, 1:] |= dh
    border[:-1, :] |= dv
    border[1:, :] |= dv
    border[0, :] = border[-1, :] = True
    border[:, 0] = border[:, -1] = True
    return border


def adjacency(a: np.ndarray, b: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique undirected edges (E, 2) from neighbour label pairs, their boundary lengths, and each pair's edge index."""
    lo = np.minimum(a, b).astype(np.int64)
    hi = np.maximum(a, b).astype(np.int64)
    pair = lo * n + hi
    if n <= 512:
        # A histogram over the n*n pair codes is linear time; np.unique sorts.
        hist = np.bincount(pair, minlength=n * n)
        keys = np.flatnonzero(hist)
        counts = hist[keys]
        code = np.zeros(n * n, np.int64)
        code[keys] = np.arange(keys.size)
        inverse = code[pair]
    else:
        keys, inverse, counts = np.unique(pair, return_inverse=True, return_counts=True)
    edges = np.stack([keys // n, keys % n], axis=1) if keys.size else np.zeros((0, 2), np.int64)
    return edges, counts, inverse


def angular_radii(camera: PinholeCamera, u: np.ndarray, v: np.ndarray, r: np.ndarray) -> np.ndarray:
    """geometry.angular_radius for many disks at once (the largest angle from the centre ray to 4 rim points)."""
    return _directions_and_radii(camera, u, v, r, 0.0, 0.0)[2]


def _directions_and_radii(camera, u, v, r, head_pan, head_tilt):
    """Centre directions and angular radii of disks in one pass through the camera model (angles between rays do
    not depend on the head angles, so the rim is taken at the same head angles as the centre)."""
    n = u.shape[0]
    uu = np.concatenate([u, u + r, u - r, u, u])
    vv = np.concatenate([v, v, v, v + r, v - r])
    p, t = pixels_to_directions(camera, uu, vv, head_pan, head_tilt)
    p, t = p.reshape(5, n), t.reshape(5, n)
    radius = np.max(angular_distance(p[0][None], t[0][None], p[1:], t[1:]), axis=0)
    return p[0], t[0], radius


def label_sums(labels: np.ndarray, rgb: np.ndarray, grid: PixelGrid, n: int) -> np.ndarray:
    """(n, 8) per-label sums: input area, area-weighted u and v, working pixel count, r, g, b, solid angle.

    One sparse one-hot (pixels x labels) product instead of eight weighted bincounts (~2x faster).
    """
    onehot = sp.csr_matrix((grid.ones, labels.ravel(), grid.indptr), shape=(labels.size, n))
    out = np.empty((n, 8))
    out[:, _CONSTANT_COLUMNS] = onehot.T @ grid.constants
    out[:, _SUM_R : _SUM_B + 1] = onehot.T @ rgb.reshape(-1, 3)
    return out


def rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """(n, 3) RGB 0..255 -> (n, 3) CIELAB."""
    if rgb.shape[0] == 0:
        return np.zeros((0, 3))
    px = (np.asarray(rgb, np.float32) / 255.0).reshape(-1, 1, 3)
    return cv2.cvtColor(px, cv2.COLOR_RGB2Lab).reshape(-1, 3).astype(np.float64)


@dataclass
class RegionStats:
    """What merging needs of a frame's segments, before directions, radii and boxes are worked out."""

    labels: np.ndarray
    sums: np.ndarray
    edges: np.ndarray
    boundary_len: np.ndarray
    border_idx: np.ndarray
    border_labels: np.ndarray
    boundary_px: np.ndarray
    grid: PixelGrid

    @property
    def n(self) -> int:
        return int(self.sums.shape[0])

    @property
    def lab(self) -> np.ndarray:
        return rgb_to_lab(self.sums[:, _SUM_R : _SUM_B + 1] / self.sums[:, _COUNT : _COUNT + 1])


def region_stats(labels: np.ndarray, rgb: np.ndarray, grid: PixelGrid) -> RegionStats:
    """Per-segment sums, adjacency and boundary pixels of a label image (working resolution) and its RGB image.

    Labels are expected as 0..n-1 (as OpenCV numbers segments); a label image with gaps is renumbered first.
    """
    h, w = labels.shape
    if (w, h) != (grid.width, grid.height) or rgb.shape[:2] != (h, w):
        raise ValueError("labels, rgb and the pixel grid must share the working resolution")
    if labels.size == 0 or labels.min() < 0:
        raise ValueError("labels must be non-negative")
    n = int(labels.max()) + 1
    sums = label_sums(labels, rgb, grid, n)
    if np.any(sums[:, _COUNT] <= 0):
        labels = compact_labels(labels)
        n = int(labels.max()) + 1
        sums = label_sums(labels, rgb, grid, n)
    a, b, dh, dv = neighbour_pairs(labels)
    edges, counts, _ = adjacency(a, b, n)
    border_idx = np.flatnonzero(boundary_mask(dh, dv))
    border_labels = labels.ravel()[border_idx]
    return RegionStats(
        labels, sums, edges, counts, border_idx, border_labels, np.bincount(border_labels, minlength=n), grid
    )


def merge_stats(stats: RegionStats | RegionGraph, lut: np.ndarray) -> RegionStats:
    """The segments after relabelling with a compact lookup table (old label -> new label).

    Worked out without visiting the image again: sums add up, edges are mapped and pooled, and the old boundary
    pixels (a superset of the new ones, all inside the segments) still give exact radii and boxes; boundary_px then
    counts those old boundary pixels.
    """
    lut = np.asarray(lut, dtype=np.int64)
    m = int(lut.max()) + 1
    if m == stats.n and np.array_equal(lut, np.arange(stats.n)):
        return RegionStats(
            stats.labels,
            stats.sums,
            stats.edges,
            stats.boundary_len,
            stats.border_idx,
            stats.border_labels,
            stats.boundary_px,
            stats.grid,
        )
    onehot = np.zeros((m, stats.n))
    onehot[lut, np.arange(stats.n)] = 1.0
    sums = onehot @ stats.sums
    e = lut[stats.edges]
    keep = e[:, 0] != e[:, 1]
    e = np.sort(e[keep], axis=1)
    keys, inverse = np.unique(e[:, 0] * m + e[:, 1], return_inverse=True)
    edges = np.stack([keys // m, keys % m], axis=1) if keys.size else np.zeros((0, 2), np.int64)
    counts = np.bincount(inverse, weights=stats.boundary_len[keep], minlength=keys.size).astype(np.int64)
    border_labels = lut[stats.border_labels]
    return RegionStats(
        lut[stats.labels].astype(np.int32),
        sums,
        edges,
        counts,
        stats.border_idx,
        border_labels,
        np.bincount(border_labels, minlength=m),
        stats.grid,
    )


def assemble(stats: RegionStats, head_pan: float, head_tilt: float) -> RegionGraph:
    """The region graph: attributes at the input resolution and as viewing directions at the head angles."""
    grid = stats.grid
    h, w = stats.labels.shape
    n = stats.n
    sums = stats.sums
    area = sums[:, _AREA]
    cu = sums[:, _SUM_U] / area
    cv = sums[:, _SUM_V] / area
    mean_rgb = sums[:, _SUM_R : _SUM_B + 1] / sums[:, _COUNT : _COUNT + 1]
    # Radius and bounding box from boundary pixels only: the extremes of a pixel set lie on its boundary.
    bl = stats.border_labels
    by, bx = np.divmod(stats.border_idx, w)
    du = grid.centre_x[bx] - cu[bl]
    dv = grid.centre_y[by] - cv[bl]
    r2 = np.zeros(n)
    np.maximum.at(r2, bl, du * du + dv * dv)
    radius = np.maximum(np.sqrt(r2), 0.5)
    xmin = np.full(n, w, np.int64)
    ymin = np.full(n, h, np.int64)
    xmax = np.full(n, -1, np.int64)
    ymax = np.full(n, -1, np.int64)
    np.minimum.at(xmin, bl, bx)
    np.minimum.at(ymin, bl, by)
    np.maximum.at(xmax, bl, bx)
    np.maximum.at(ymax, bl, by)
    x0, y0 = grid.x_start[xmin], grid.y_start[ymin]
    bbox = np.stack([x0, y0, grid.x_end[xmax] - x0, grid.y_end[ymax] - y0], axis=1)
    pan, tilt, ang = _directions_and_radii(grid.camera, cu, cv, radius, head_pan, head_tilt)
    return RegionGraph(
        labels=stats.labels,
        area_px=np.rint(area).astype(np.int64),
        centroid=np.stack([cu, cv], axis=1),
        radius_px=radius,
        bbox=bbox,
        lab=rgb_to_lab(mean_rgb),
        rgb=mean_rgb,
        edges=stats.edges,
        boundary_len=stats.boundary_len,
        pan=pan,
        tilt=tilt,
        angular_radius=ang,
        solid_angle=sums[:, _OMEGA].copy(),
        boundary_px=stats.boundary_px,
        sums=sums,
        border_idx=stats.border_idx,
        border_labels=stats.border_labels,
        grid=grid,
    )


def build_rag(labels: np.ndarray, rgb: np.ndarray, grid: PixelGrid, head_pan: float, head_tilt: float) -> RegionGraph:
    """The region adjacency graph of a label image (working resolution) and its RGB image there."""
    return assemble(region_stats(labels, rgb, grid), head_pan, head_tilt)


def merged_graph(graph: RegionGraph | RegionStats, lut: np.ndarray, head_pan: float, head_tilt: float) -> RegionGraph:
    """The graph after relabelling with a compact lookup table (see merge_stats)."""
    return assemble(merge_stats(graph, lut), head_pan, head_tilt)


def edge_strengths(graph: RegionGraph | RegionStats, gradient: np.ndarray) -> np.ndarray:
    """Mean gradient magnitude along each edge's boundary, in the order of graph.edges."""
    labels = graph.labels
    a, b, dh, dv = neighbour_pairs(labels)
    g = np.concatenate(
        [
            0.5 * (gradient[:, :-1][dh] + gradient[:, 1:][dh]),
            0.5 * (gradient[:-1, :][dv] + gradient[1:, :][dv]),
        ]
    )
    _, counts, inverse = adjacency(a, b, graph.n)
    if counts.shape[0] != graph.edges.shape[0]:
        raise ValueError("graph does not belong to this label image")
    return np.bincount(inverse, weights=g, minlength=counts.shape[0]) / counts


def merge_slivers(stats: RegionGraph | RegionStats, sliver_ratio: float) -> np.ndarray:
    """A compact label lookup table (n,) merging slivers: segments with fewer than sliver_ratio pixels per boundary
    pixel (the one-pixel rims that smoothing and resizing leave along strong edges, which Felzenszwalb's minimum
    size does not catch when they are long). Each goes to the neighbour of the closest mean colour (CIE76), a
    solid neighbour whenever it has one; all at once, from the colours before merging.
    """
    n = stats.n
    idx = np.arange(n)
    if n < 2 or sliver_ratio <= 0 or stats.edges.shape[0] == 0:
        return idx
    thin = stats.sums[:, _COUNT] / np.maximum(stats.boundary_px, 1) < sliver_ratio
    if not thin.any():
        return idx
    lab = stats.lab
    e = stats.edges
    d = np.linalg.norm(lab[e[:, 0]] - lab[e[:, 1]], axis=1)
    src = np.concatenate([e[:, 0], e[:, 1]])
    dst = np.concatenate([e[:, 1], e[:, 0]])
    dist = np.concatenate([d, d])
    sel = thin[src]
    src, dst, dist = src[sel], dst[sel], dist[sel] + np.where(thin[dst[sel]], 1e6, 0.0)
    order = np.lexsort((dist, src))
    src, dst = src[order], dst[order]
    first = np.ones(src.size, bool)
    first[1:] = src[1:] != src[:-1]
    parent = idx.copy()
    parent[src[first]] = dst[first]
    # Two slivers that only touch each other pick each other: the smaller label becomes the root.
    mutual = (parent[parent] == idx) & (parent != idx)
    parent[mutual & (idx < parent)] = idx[mutual & (idx < parent)]
    for _ in range(64):  # pointer jumping to the roots
        nxt = parent[parent]
        if np.array_equal(nxt, parent):
            break
        parent = nxt
    else:  # a longer cycle (exact colour ties): leave its members unmerged
        stuck = parent[parent] != parent
        parent[stuck] = idx[stuck]
    return np.unique(parent, return_inverse=True)[1]


def merge_similar(
    graph: RegionGraph | RegionStats,
    max_delta_e: float,
    edge_strength: np.ndarray | None = None,
    max_edge_strength: float = np.inf,
) -> np.ndarray:
    """A compact label lookup table (n,) merging adjacent segments whose mean colours differ by less than
    max_delta_e (CIE76 Delta E on the pooled mean RGB) and whose shared boundary is weaker than max_edge_strength.

    Greedy agglomeration, most similar pair first, the merged colour updated after each merge so that gradual
    shading does not chain unrelated regions.
    """
    n = graph.n
    if n < 2 or graph.edges.shape[0] == 0 or max_delta_e <= 0:
        return np.arange(n)
    weak = np.ones(graph.edges.shape[0], bool) if edge_strength is None else edge_strength < max_edge_strength
    count = graph.sums[:, _COUNT].copy()
    rgb_sum = graph.sums[:, _SUM_R : _SUM_B + 1].copy()
    lab = graph.lab.copy()
    parent = np.arange(n)
    version = [0] * n
    near: list[set[int]] = [set() for _ in range(n)]
    for i, j in graph.edges[weak].tolist():
        near[i].add(j)
        near[j].add(i)
    heap = []
    for i, j in graph.edges[weak].tolist():
        d = float(np.linalg.norm(lab[i] - lab[j]))
        if d < max_delta_e:
            heap.append((d, i, j, 0, 0))
    heapq.heapify(heap)
    while heap:
        d, i, j, vi, vj = heapq.heappop(heap)
        if version[i] != vi or version[j] != vj or parent[i] != i or parent[j] != j:
            continue  # stale: one side has merged since
        # Merge j into i; i's colour is recomputed from the pooled RGB sums.
        parent[j] = i
        count[i] += count[j]
        rgb_sum[i] += rgb_sum[j]
        lab[i] = rgb_to_lab((rgb_sum[i] / count[i])[None])[0]
        version[i] += 1
        near[i] |= near[j]
        near[i] -= {i, j}
        for k in near[j]:
            near[k].discard(j)
            if k != i:
                near[k].add(i)
        near[j] = set()
        others = sorted(near[i])
        if others:
            dist = np.linalg.norm(lab[others] - lab[i], axis=1)
            for k, dk in zip(others, dist.tolist(), strict=True):
                if dk < max_delta_e:
                    a, b = (i, k) if i < k else (k, i)
                    heapq.heappush(heap, (dk, a, b, version[a], version[b]))
    root = parent.copy()
    while True:
        nxt = root[root]
        if np.array_equal(nxt, root):
            break
        root = nxt
    return np.unique(root, return_inverse=True)[1]
