"""Scene graphs on the viewing sphere: the temporary SSM of one fixation (thesis 3.2.1) and the shared graph type.

A :class:`SceneGraph` is the attributed graph of thesis ch. 3 (nodes = labelled objects with a viewing direction,
edges = spatial relations within ``edge_radius_deg``, at most ``max_edges`` per node). The same type holds a
temporary SSM, an SSM and an SPM: node attributes are arrays, so costs and merges are vectorised.

Edge rule (used by :func:`temporary_ssm` and :func:`relimit_edges`, the thesis leaves it open):
candidate pairs (i, j), i < j, with angular distance <= edge_radius are taken in increasing distance (ties broken by
(i, j)); a pair is kept only if BOTH ends still have fewer than ``max_edges`` edges. So a node whose nearest
neighbour is already full simply does not get that edge and tries its next nearest. The rule is symmetric, never
exceeds ``max_edges`` at any node, and is idempotent (re-limiting a limited edge set keeps it unchanged).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from apes_common.geometry import angular_distance, direction_to_vector, wrap_angle
from spm.params import SpmParams

Edge = tuple[int, int]


@dataclass
class SceneGraph:
    """Attributed graph on the viewing sphere.

    directions: (n, 2) float, (pan, tilt) radians; labels: (n,) str; counts: (n,) int observation counts;
    votes: one Counter label -> observations per node; probabilities: (n,) float mean recognition probability;
    features: (n, F) float mean feature, or None; edges: set of (i, j) with i < j; ranges: (n,) float metres from
    the head to the object along its direction (the depth camera's, NaN where unknown; None: all unknown). With a
    range a node is a point in the head frame (:attr:`points`), which registration across base points uses.
    """

    directions: np.ndarray
    labels: np.ndarray
    counts: np.ndarray
    votes: list[Counter]
    probabilities: np.ndarray
    features: np.ndarray | None = None
    edges: set[Edge] = field(default_factory=set)
    ranges: np.ndarray | None = None

    def __post_init__(self):
        self.directions = np.asarray(self.directions, dtype=float).reshape(-1, 2)
        n = len(self.directions)
        ranges = np.full(n, np.nan) if self.ranges is None else np.asarray(self.ranges, dtype=float).reshape(-1)
        if len(ranges) != n:
            raise ValueError(f"ranges must have one value per node ({n}), got {len(ranges)}")
        self.ranges = np.where(np.isfinite(ranges) & (ranges > 0), ranges, np.nan)
        self.labels = np.asarray(self.labels, dtype=str).reshape(n)
        self.counts = np.asarray(self.counts, dtype=np.int64).reshape(n)
        self.probabilities = np.asarray(self.probabilities, dtype=float).reshape(n)
        if self.features is not None:
            self.features = np.asarray(self.features, dtype=float)
            if self.features.ndim != 2 or len(self.features) != n:
                raise ValueError(f"features must be (n, F) with n={n}, got {self.features.shape}")
        if len(self.votes) != n:
            raise ValueError(f"votes must have one Counter per node ({n}), got {len(self.votes)}")
        self.votes = [Counter(v) for v in self.votes]
        edges = set()
        for i, j in self.edges:
            i, j = int(i), int(j)
            if i == j or not (0 <= i < n and 0 <= j < n):
                raise ValueError(f"invalid edge ({i}, {j}) for {n} nodes")
            edges.add((min(i, j), max(i, j)))
        self.edges = edges

    @classmethod
    def empty(cls, feature_dim: int | None = None) -> SceneGraph:
        """A graph with no nodes (an SPM before its first merge)."""
        features = None if feature_dim is None else np.zeros((0, feature_dim))
        return cls(np.zeros((0, 2)), np.zeros(0, dtype=str), np.zeros(0), [], np.zeros(0), features, set())

    def __len__(self) -> int:
        return len(self.directions)

    @property
    def pan(self) -> np.ndarray:
        return self.directions[:, 0]

    @property
    def tilt(self) -> np.ndarray:
        return self.directions[:, 1]

    @property
    def points(self) -> np.ndarray:
        """(n, 3) positions in the head frame, metres (x forward, y left, z up); NaN rows where the range is unknown."""
        return direction_to_vector(self.pan, self.tilt) * self.ranges[:, None]

    def copy(self) -> SceneGraph:
        return SceneGraph(
            self.directions.copy(),
            self.labels.copy(),
            self.counts.copy(),
            [Counter(v) for v in self.votes],
            self.probabilities.copy(),
            None if self.features is None else self.features.copy(),
            set(self.edges),
            self.ranges.copy(),
        )

    def edge_array(self) -> np.ndarray:
        """Edges as a sorted (k, 2) int array."""
        if not self.edges:
            return np.zeros((0, 2), dtype=np.int64)
        return np.array(sorted(self.edges), dtype=np.int64)

    def degrees(self) -> np.ndarray:
        e = self.edge_array()
        return np.bincount(e.ravel(), minlength=len(self)) if len(e) else np.zeros(len(self), dtype=np.int64)

    def neighbours(self) -> list[list[int]]:
        """Neighbour indices of each node (eq. 3.3)."""
        nb: list[list[int]] = [[] for _ in range(len(self))]
        for i, j in sorted(self.edges):
            nb[i].append(j)
            nb[j].append(i)
        return nb

    def adjacency(self) -> np.ndarray:
        """(n, n) 0/1 int adjacency matrix."""
        a = np.zeros((len(self), len(self)), dtype=np.int64)
        e = self.edge_array()
        if len(e):
            a[e[:, 0], e[:, 1]] = 1
            a[e[:, 1], e[:, 0]] = 1
        return a


def combine_ranges(range_a, weight_a, range_b, weight_b) -> np.ndarray:
    """Weighted mean of two nodes' ranges (arrays or scalars), element-wise: where one range is unknown (NaN) the
    other is the result; where both are, NaN."""
    ra, rb = np.asarray(range_a, dtype=float), np.asarray(range_b, dtype=float)
    wa = np.where(np.isfinite(ra), np.asarray(weight_a, dtype=float), 0.0)
    wb = np.where(np.isfinite(rb), np.asarray(weight_b, dtype=float), 0.0)
    total = wa + wb
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (wa * np.nan_to_num(ra) + wb * np.nan_to_num(rb)) / total
    return np.where(total > 0, out, np.nan)


def limit_edges(
    directions: np.ndarray, candidates: np.ndarray, params: SpmParams, within_radius: bool = True
) -> set[Edge]:
    """Apply the module's edge rule to candidate pairs (k, 2): nearest first, both ends with room, and (when
    within_radius) no longer than edge_radius.

    The distances are computed in one vectorised call; the greedy degree check is a loop over the (few) candidates
    within the radius, since whether a pair fits depends on the pairs taken before it.
    """
    candidates = np.asarray(candidates, dtype=np.int64).reshape(-1, 2)
    if len(candidates) == 0:
        return set()
    lo = np.minimum(candidates[:, 0], candidates[:, 1])
    hi = np.maximum(candidates[:, 0], candidates[:, 1])
    keep = lo != hi
    lo, hi = lo[keep], hi[keep]
    d = angular_distance(directions[lo, 0], directions[lo, 1], directions[hi, 0], directions[hi, 1])
    if within_radius:
        within = d <= math.radians(params.edge_radius_deg)
        lo, hi, d = lo[within], hi[within], d[within]
    order = np.lexsort((hi, lo, d))  # by distance, then i, then j
    degree = np.zeros(len(directions), dtype=np.int64)
    kept: set[Edge] = set()
    cap = params.max_edges
    for i, j in zip(lo[order].tolist(), hi[order].tolist(), strict=True):
        if (i, j) in kept or degree[i] >= cap or degree[j] >= cap:
            continue
        kept.add((i, j))
        degree[i] += 1
        degree[j] += 1
    return kept


def temporary_ssm(directions, labels, probabilities, features, params: SpmParams, ranges=None) -> SceneGraph:
    """Temporary SSM of one fixation (thesis 3.2.1): the labelled candidates as nodes, edges by the module's rule.

    directions: (n, 2) (pan, tilt) radians; labels: n str; probabilities: n floats; features: (n, F) or None;
    ranges: n metres (NaN unknown) or None.
    Each node starts with one observation and one vote for its label.
    """
    directions = np.asarray(directions, dtype=float).reshape(-1, 2)
    n = len(directions)
    labels = np.asarray(labels, dtype=str).reshape(n)
    iu, ju = np.triu_indices(n, k=1)
    graph = SceneGraph(
        directions,
        labels,
        np.ones(n, dtype=np.int64),
        [Counter({str(lab): 1}) for lab in labels],
        probabilities,
        features,
        set(),
        ranges,
    )
    graph.edges = limit_edges(directions, np.stack([iu, ju], axis=1), params)
    return graph


def relimit_edges(graph: SceneGraph, params: SpmParams) -> SceneGraph:
    """A copy of graph whose edges are re-limited by the module's rule (after a merge moved or joined nodes).

    Only existing edges are candidates (no new relations are invented), ranked by their current length; an edge is
    not dropped for being longer than edge_radius (a merged direction may move a relation observed within it just
    past the radius), only for exceeding max_edges.
    """
    out = graph.copy()
    out.edges = limit_edges(out.directions, graph.edge_array(), params, within_radius=False)
    return out


def closest_same_label_pair(directions, labels, radius: float, extents=None) -> tuple[int, int] | None:
    """The closest pair (i < j) of nodes with the same label that qualify, ties by the lower indices; None when
    there is none. A pair qualifies when it is strictly closer than radius (rad) on the sphere; with extents ((n, 2)
    angular half-width and half-height per node, rad, NaN unknown), a pair whose two nodes both have one qualifies
    instead when the centre of one lies strictly inside the other's box (|pan difference| cos(mean tilt) and |tilt
    difference| below its half-extents). The same-label rule of an SSM (spm.scene_model, rule 4) and of a merged
    SPM (spm.merge.join_same_label) joins such pairs one at a time."""
    dirs = np.asarray(directions, dtype=float).reshape(-1, 2)
    labels = np.asarray(labels)
    d = angular_distance(dirs[:, None, 0], dirs[:, None, 1], dirs[None, :, 0], dirs[None, :, 1])
    close = d < radius
    if extents is not None:
        e = np.asarray(extents, dtype=float).reshape(-1, 2)
        known = np.isfinite(e).all(axis=1)
        both = known[:, None] & known[None, :]
        dx = np.abs(wrap_angle(dirs[:, None, 0] - dirs[None, :, 0])) * np.cos(
            0.5 * (dirs[:, None, 1] + dirs[None, :, 1])
        )
        dy = np.abs(dirs[:, None, 1] - dirs[None, :, 1])
        inside_i = (dx < e[:, None, 0]) & (dy < e[:, None, 1])  # the centre of j in i's box
        inside = inside_i | inside_i.T
        close = np.where(both, inside, close)
    return _closest_qualifying_pair(labels, close, d)


def closest_upright_pair(points, labels, radius_m: float) -> tuple[int, int] | None:
    """The pair (i < j) of nodes with the same label and both a point whose horizontal distance (x, y, metres) is
    the smallest and strictly below radius_m, ties by the lower indices; None when there is none. Views of one tall
    object (a plant's pot and leaves, a bookshelf's shelves) lie one above the other."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    labels = np.asarray(labels)
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    return _closest_qualifying_pair(labels, np.nan_to_num(d, nan=np.inf) < radius_m, d)


def _closest_qualifying_pair(labels: np.ndarray, qualifies: np.ndarray, d: np.ndarray) -> tuple[int, int] | None:
    """The pair (i < j) of one label that qualifies with the smallest d, ties by the lower indices, or None."""
    ok = (labels[:, None] == labels[None, :]) & qualifies
    ok &= np.triu(np.ones_like(ok), k=1).astype(bool)
    if not ok.any():
        return None
    ii, jj = np.nonzero(ok)
    best = np.lexsort((jj, ii, d[ii, jj]))[0]
    return int(ii[best]), int(jj[best])
