"""Segment tracking by region-graph matching and temporal coherence (thesis App. B, third and fourth steps).

Each frame's nodes are matched one-to-one to the previous frame's nodes by the weighted Manhattan distance of
normalised signatures (eq. B.1); nodes left over are then matched, in one more optimal assignment, against the
graphs of the frames before it, back to `window` frames: every track missing from the previous frame competes with
its latest appearance there. So a segment hidden for fewer than `window` frames keeps its track id. (The thesis
writes l - tau_w < m < l; we follow DESIGN's "previous track_window frames", i.e. l - tau_w <= m < l. One pooled
assignment rather than one per older frame: cheaper, and a node is not taken by whichever older frame comes first.)

Signature distance between nodes i and j (each term is dimensionless and about 1 for "very different"):
- position: (|pan_i - pan_j| cos(mean tilt) + |tilt_i - tilt_j|) / position_scale, on viewing directions so that
  camera motion does not move a static segment; position_scale defaults to the camera's horizontal FOV;
- area: |a_i - a_j| / max(a_i, a_j) on solid angles (relative, in [0, 1));
- colour: mean over L, a, b of |difference| / channel range (100, 255, 255);
- edges: |deg_i - deg_j| / max(deg_i, deg_j) (RAG degree; weight 0 by default, as in the thesis).

Nodes still unmatched may then take over a track lost within the window that was where they are and looked like
them, whatever their size (`reid_distance`; 0, the default here, disables it): a segment that split or merged.

With `lock_mutual`, each assignment first fixes the pairs of a node and a track that are each other's cheapest
match (gated_assignment), so a track stays with its segment instead of being handed on to make up one more match.

Lifespan (exact definition): the number of frames, counting the current one, in which the track's segment was
observed. Hidden frames do not count and do not reset it; a track whose segment stays unmatched for `window` frames
is forgotten. A track becomes an object candidate in the first frame its lifespan reaches `coherence_lifespan`, and
stays one in every later frame it is observed (the pipeline's steadiness rule, `TrackSteadiness`, asks more).

Memory is flat: the history (the node existence matrix M of the thesis, one row per frame mapping tracks to nodes,
with the node signatures) is a ring buffer of `window` rows, and only tracks seen within the window are kept.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from apes_common.geometry import directions_to_pixels, pixels_to_directions
from attentive_robot.discovery.rag import RegionGraph

_LAB_RANGE = np.array([100.0, 255.0, 255.0])
_FORBIDDEN = 1e6
LOCK_MODES = ("off", "partial", "all")  # SegmentTracker.lock_mutual


@dataclass
class Signatures:
    """Node signatures of one frame (one row per node)."""

    pan: np.ndarray
    tilt: np.ndarray
    area: np.ndarray  # solid angle, sr
    lab: np.ndarray  # (n, 3)
    degree: np.ndarray
    partial: np.ndarray | None = None  # (n,) bool: cut by the image border while the head turned (size unreliable)

    @classmethod
    def of(cls, graph: RegionGraph, partial: np.ndarray | None = None) -> Signatures:
        return cls(
            graph.pan.copy(),
            graph.tilt.copy(),
            graph.solid_angle.copy(),
            graph.lab.copy(),
            graph.degree.astype(np.float64),
            None if partial is None else np.asarray(partial, bool).copy(),
        )

    @property
    def n(self) -> int:
        return int(self.pan.shape[0])

    @property
    def cut(self) -> np.ndarray:
        """(n,) bool: partial, or all False where it is not given."""
        return self.partial if self.partial is not None else np.zeros(self.n, bool)

    def subset(self, idx: np.ndarray) -> Signatures:
        partial = None if self.partial is None else self.partial[idx]
        return Signatures(self.pan[idx], self.tilt[idx], self.area[idx], self.lab[idx], self.degree[idx], partial)

    @classmethod
    def concat(cls, parts: list[Signatures]) -> Signatures:
        fields = [np.concatenate([getattr(p, f) for p in parts]) for f in ("pan", "tilt", "area", "lab", "degree")]
        partial = None
        if any(p.partial is not None for p in parts):
            partial = np.concatenate([p.cut for p in parts])
        return cls(*fields, partial)


def signature_distance(
    a: Signatures, b: Signatures, weights: tuple[float, float, float, float], position_scale: float
) -> np.ndarray:
    """The (a.n, b.n) matrix of weighted Manhattan distances between normalised signatures (eq. B.1)."""
    wp, wa, wc, we = weights
    dpan = np.abs((a.pan[:, None] - b.pan[None, :] + math.pi) % (2.0 * math.pi) - math.pi)
    mean_tilt = 0.5 * (a.tilt[:, None] + b.tilt[None, :])
    dtilt = np.abs(a.tilt[:, None] - b.tilt[None, :])
    cost = wp * (dpan * np.cos(mean_tilt) + dtilt) / position_scale
    if wa:
        larger = np.maximum(np.maximum(a.area[:, None], b.area[None, :]), 1e-12)
        area = np.abs(a.area[:, None] - b.area[None, :]) / larger
        if a.partial is not None or b.partial is not None:  # a size cut by the border is not compared
            area = np.where(a.cut[:, None] | b.cut[None, :], 0.0, area)
        cost += wa * area
    if wc:
        dcol = np.abs(a.lab[:, None, :] - b.lab[None, :, :]) / _LAB_RANGE
        cost += wc * dcol.mean(axis=2)
    if we:
        larger = np.maximum(np.maximum(a.degree[:, None], b.degree[None, :]), 1.0)
        cost += we * np.abs(a.degree[:, None] - b.degree[None, :]) / larger
    return cost


def gated_assignment(
    cost: np.ndarray, threshold: float, lock_mutual: bool | np.ndarray = False
) -> tuple[np.ndarray, np.ndarray]:
    """Optimal one-to-one assignment keeping only pairs with cost <= threshold.

    Pairs above the threshold are made prohibitively expensive before solving, so the solver maximises the number of
    valid matches first and then minimises their total cost (plain solve-then-gate could trade a valid match for a
    cheaper invalid one).

    lock_mutual: first fix every valid pair whose row and column are each other's cheapest, then assign the rest;
    an (n, m) bool array instead of True: only the pairs it marks may be fixed so.
    Maximising the number of matches alone lets a loose gate break such a pair to make up one more match: a large
    surface hands its track to a small piece near its centroid and takes another track (on vtest.avi the floor
    changed its id 13 times in 100 frames while the head panned).
    """
    if cost.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    lockable = np.broadcast_to(np.asarray(lock_mutual, bool), cost.shape)
    if not lockable.any():
        return _max_valid_assignment(cost, threshold)
    n, m = cost.shape
    row_best = np.argmin(cost, axis=1)
    col_best = np.argmin(cost, axis=0)
    rows = np.arange(n)
    mutual = (col_best[row_best] == rows) & (cost[rows, row_best] <= threshold) & lockable[rows, row_best]
    locked = np.flatnonzero(mutual)
    rest_rows = np.setdiff1d(np.arange(n), locked)
    rest_cols = np.setdiff1d(np.arange(m), row_best[locked])
    r, c = _max_valid_assignment(cost[np.ix_(rest_rows, rest_cols)], threshold)
    rows = np.concatenate([locked, rest_rows[r]])
    cols = np.concatenate([row_best[locked], rest_cols[c]])
    order = np.argsort(rows, kind="stable")
    return rows[order].astype(np.int64), cols[order].astype(np.int64)


def _max_valid_assignment(cost: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    if cost.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    gated = np.where(cost <= threshold, cost, _FORBIDDEN)
    rows, cols = linear_sum_assignment(gated)
    keep = cost[rows, cols] <= threshold
    return rows[keep], cols[keep]


def _median(x: np.ndarray) -> float:
    """np.median of a small 1-d array, to the last bit, without its overhead (it runs several times a frame)."""
    s = np.sort(x)
    m = s.size // 2
    return float(s[m]) if s.size % 2 else float((s[m - 1] + s[m]) / 2.0)


def _common_motion(shifts: np.ndarray) -> float:
    """The median of the shifts where it stands out of their spread (more than 4 of its standard errors, 1.2533
    sigma / sqrt(n) with sigma from the median absolute deviation), else 0: a static view's centroids jitter by a
    pixel or so between frames (vtest.avi held still: 0.07 deg on average, 0.2 deg at the 90th percentile)."""
    median = _median(shifts)
    sigma = 1.4826 * _median(np.abs(shifts - median))
    return median if abs(median) > 4.0 * 1.2533 * sigma / math.sqrt(shifts.size) else 0.0


def _agreed(now: float, before: float) -> float:
    """The motion two consecutive measurements agree on: the smaller of the two where they go the same way, else
    0. The median of a handful of jittering centroids stands out by chance now and then (4 % of the frames with 7
    matches, 1.4 % with 10, for normal jitter), never for long; a moving view moves for many frames."""
    if now * before <= 0.0:
        return 0.0
    return now if abs(now) <= abs(before) else before


@dataclass
class _Row:
    """One row of the existence matrix: a frame's nodes, their track ids and signatures."""

    frame: int
    track_ids: np.ndarray  # (n,) int64, track of node j
    signatures: Signatures


@dataclass
class Track:
    id: int
    lifespan: int
    first_frame: int
    last_frame: int


class SegmentTracker:
    """Tracks region-graph nodes over frames; `update` returns each node's track id and lifespan."""

    def __init__(
        self,
        weights: tuple[float, float, float, float] = (0.8, 0.7, 0.5, 0.0),
        match_threshold: float = 0.25,
        window: int = 10,
        coherence_lifespan: int = 5,
        position_scale: float = math.radians(58.0),
        id_source: Iterator[int] | None = None,
        reid_distance: float = 0.0,
        reid_colour: float = 0.05,
        lock_mutual: str = "off",
        drift_min_matches: int = 0,
    ):
        if window < 1 or coherence_lifespan < 1:
            raise ValueError(f"window ({window}) and coherence_lifespan ({coherence_lifespan}) must be >= 1")
        if len(weights) != 4 or any(w < 0 for w in weights):
            raise ValueError(f"weights must be 4 non-negative numbers, got {weights}")
        if match_threshold <= 0 or position_scale <= 0:
            raise ValueError("match_threshold and position_scale must be positive")
        self.weights = tuple(float(w) for w in weights)
        self.match_threshold = float(match_threshold)
        self.window = int(window)
        self.coherence_lifespan = int(coherence_lifespan)
        self.position_scale = float(position_scale)
        if reid_distance < 0 or reid_colour < 0:
            raise ValueError("reid_distance and reid_colour must be non-negative")
        self.reid_distance = float(reid_distance)
        self.reid_colour = float(reid_colour)
        if lock_mutual not in LOCK_MODES:
            raise ValueError(f"lock_mutual must be one of {LOCK_MODES}, got {lock_mutual!r}")
        self.lock_mutual = lock_mutual
        if drift_min_matches < 0:
            raise ValueError(f"drift_min_matches must be >= 0 (0: off), got {drift_min_matches}")
        self.drift_min_matches = int(drift_min_matches)
        self._drift = (0.0, 0.0)  # (pan, tilt) rad per frame: the common motion the next update expects
        self._measured = (0.0, 0.0)  # the last frame's own measurement of it
        self.frame = -1
        self._history: deque[_Row] = deque(maxlen=self.window)
        self._tracks: dict[int, Track] = {}
        # Trackers of several segmentation levels share one source so that ids are unique across levels.
        self._ids = itertools.count() if id_source is None else id_source

    @property
    def history_length(self) -> int:
        return len(self._history)

    @property
    def track_count(self) -> int:
        return len(self._tracks)

    def alive(self) -> set[int]:
        """The ids of the tracks still kept (seen within the window)."""
        return set(self._tracks)

    def track(self, track_id: int) -> Track | None:
        return self._tracks.get(track_id)

    def reset(self) -> None:
        """Forget every track; ids keep counting up, so an old id is never reused."""
        self._history.clear()
        self._tracks.clear()
        self._drift = self._measured = (0.0, 0.0)
        self.frame = -1

    def update(self, graph: RegionGraph, partial: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Match this frame's graph against the window; returns (track_ids, lifespans) per node, int64 (n,).
        partial (n,) bool, optional: nodes cut by the image border while the head turns; their size is not
        compared (with a node of another frame that was partial too, or with one that is now)."""
        return self.update_signatures(Signatures.of(graph, partial))

    def update_signatures(self, sig: Signatures) -> tuple[np.ndarray, np.ndarray]:
        self.frame += 1
        n = sig.n
        ids = np.full(n, -1, np.int64)
        rows = list(self._history)
        if rows:
            # The previous frame's graph first (eq. B.1 and the optimal one-to-one assignment).
            last = rows[-1]
            previous = self._predicted(last)
            r, c = gated_assignment(
                signature_distance(sig, previous, self.weights, self.position_scale),
                self.match_threshold,
                self._lockable(sig, previous),
            )
            ids[r] = last.track_ids[c]
            self._measure_drift(sig, last.signatures, r, c)
        free = np.flatnonzero(ids < 0)
        if free.size and len(rows) > 1:
            # Then the older graphs, for the nodes still unmatched: every track missing from the previous frame,
            # at its latest appearance in the window, in one assignment.
            older = rows[-2::-1]  # newest first
            tids = np.concatenate([row.track_ids for row in older])
            _, latest = np.unique(tids, return_index=True)
            latest = latest[~np.isin(tids[latest], last.track_ids)]
            if latest.size:
                pool = Signatures.concat([self._predicted(row) for row in older]).subset(latest)
                unmatched = sig.subset(free)
                cost = signature_distance(unmatched, pool, self.weights, self.position_scale)
                r, c = gated_assignment(cost, self.match_threshold, self._lockable(unmatched, pool))
                ids[free[r]] = tids[latest[c]]
        free = np.flatnonzero(ids < 0)
        if free.size and rows and self.reid_distance > 0:
            self._reidentify(sig, ids, free, rows)
        for j in np.flatnonzero(ids < 0):
            t = next(self._ids)
            ids[j] = t
            self._tracks[t] = Track(t, 0, self.frame, self.frame)
        lifespans = np.empty(n, np.int64)
        for j, t in enumerate(ids.tolist()):
            tr = self._tracks[t]
            tr.lifespan += 1
            tr.last_frame = self.frame
            lifespans[j] = tr.lifespan
        self._history.append(_Row(self.frame, ids, sig))
        # A track unseen in the whole window can never be matched again: forget it.
        oldest = self.frame - self.window + 1
        for t in [t for t, tr in self._tracks.items() if tr.last_frame < oldest]:
            del self._tracks[t]
        return ids, lifespans

    def _reidentify(self, sig: Signatures, ids: np.ndarray, free: np.ndarray, rows: list[_Row]) -> None:
        """Nodes still unmatched take over a track lost within the window when they lie where it was and look like
        it, whatever their size: a segment that split or merged with a neighbour (real footage: ~3 in 4 new tracks
        at a lost track's place differ from it mostly in area) keeps its id instead of starting a new track.

        Where: the angular distance of the centroids is at most reid_distance times the equivalent-disk radius of
        the larger of the two; looks: mean normalised CIELAB difference at most reid_colour.
        """
        older = rows[::-1]  # newest first
        tids = np.concatenate([row.track_ids for row in older])
        _, latest = np.unique(tids, return_index=True)
        latest = latest[~np.isin(tids[latest], ids)]
        if not latest.size:
            return
        pool = Signatures.concat([self._predicted(row) for row in older]).subset(latest)
        new = sig.subset(free)
        dpan = np.abs((new.pan[:, None] - pool.pan[None, :] + math.pi) % (2.0 * math.pi) - math.pi)
        mean_tilt = 0.5 * (new.tilt[:, None] + pool.tilt[None, :])
        dist = np.hypot(dpan * np.cos(mean_tilt), new.tilt[:, None] - pool.tilt[None, :])
        radius = np.sqrt(np.maximum(new.area[:, None], pool.area[None, :]) / math.pi)
        reach = dist / np.maximum(radius, 1e-9) / self.reid_distance
        colour = (np.abs(new.lab[:, None, :] - pool.lab[None, :, :]) / _LAB_RANGE).mean(axis=2) / max(
            self.reid_colour, 1e-9
        )
        cost = np.where(colour <= 1.0, reach + colour, np.inf)
        r, c = gated_assignment(np.where(reach <= 1.0, cost, np.inf), 2.0, self._lockable(new, pool))
        ids[free[r]] = tids[latest[c]]

    @property
    def drift(self) -> tuple[float, float]:
        """The common motion on the sphere (pan, tilt; rad per frame) the next update expects (0, 0 when off)."""
        return self._drift

    def _measure_drift(self, sig: Signatures, previous: Signatures, r: np.ndarray, c: np.ndarray) -> None:
        """The median motion of this frame's matches to the previous frame, where the frame before agrees (_agreed):
        what the whole view moves on the sphere a frame.
        A static room keeps its directions, so it is about 0 on the robot; it is not where the head's angles are
        late or early against the images (the view moves with the head while it turns) or where the whole view
        moves (footage read with --pan-speed-deg). Where it is not, the previous positions of a neighbour of similar
        size and colour lie closer than the segment's own, and the assignment swaps them. Too few matches: 0.
        Segments cut by the border while the head pans are left out: they move as they enter or leave the view."""
        if not self.drift_min_matches:
            return
        whole = ~(sig.cut[r] | previous.cut[c])  # a border segment moves as it enters the view
        r, c = r[whole], c[whole]
        measured = (0.0, 0.0)
        if r.size >= self.drift_min_matches:
            dpan = (sig.pan[r] - previous.pan[c] + math.pi) % (2.0 * math.pi) - math.pi
            measured = (_common_motion(dpan), _common_motion(sig.tilt[r] - previous.tilt[c]))
        self._drift = (_agreed(measured[0], self._measured[0]), _agreed(measured[1], self._measured[1]))
        self._measured = measured

    def _predicted(self, row: _Row) -> Signatures:
        """A row's signatures moved by the drift over the frames since (constant motion); as they are when off."""
        sig = row.signatures
        if self._drift == (0.0, 0.0):  # always so when off
            return sig
        gap = self.frame - row.frame
        return replace(sig, pan=sig.pan + self._drift[0] * gap, tilt=sig.tilt + self._drift[1] * gap)

    def _lockable(self, a: Signatures, b: Signatures) -> bool | np.ndarray:
        """Which (a, b) pairs the assignment may fix first when they are each other's best (gated_assignment)."""
        if self.lock_mutual == "all":
            return True
        if self.lock_mutual == "partial" and (a.partial is not None or b.partial is not None):
            return a.cut[:, None] | b.cut[None, :]
        return False

    def coherent(self, lifespans: np.ndarray) -> np.ndarray:
        """Which nodes are object candidates (lifespan reached coherence_lifespan)."""
        return np.asarray(lifespans) >= self.coherence_lifespan

    def existence_matrix(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The thesis's node existence matrix over the window: (frames, track_ids, M) with M[r, c] = node index of
        track track_ids[c] in frame frames[r], or -1 where it was not observed."""
        frames = np.array([row.frame for row in self._history], np.int64)
        if self._history:
            tracks = np.unique(np.concatenate([row.track_ids for row in self._history]))
        else:
            tracks = np.zeros(0, np.int64)
        m = np.full((len(self._history), tracks.size), -1, np.int64)
        for r, row in enumerate(self._history):
            m[r, np.searchsorted(tracks, row.track_ids)] = np.arange(row.track_ids.size)
        return frames, tracks, m


@dataclass
class NodeViews:
    """What TrackSteadiness reads of a frame's nodes, of one level or of several concatenated (all seen by one
    camera at one head angle): one update for every level costs a third of one per level."""

    solid_angle: np.ndarray  # (n,) sr
    pan: np.ndarray
    tilt: np.ndarray
    angular_radius: np.ndarray
    bbox: np.ndarray | None = None  # (n, 4) x, y, w, h in input pixels; None: the box edges cannot be measured
    centroid: np.ndarray | None = None  # (n, 2) u, v in input pixels
    radius_px: np.ndarray | None = None
    quantum: np.ndarray | None = None  # (n,) one pixel of the node's segmentation in input pixels
    camera: object = None

    @classmethod
    def of(cls, graph) -> NodeViews:
        """From a RegionGraph (or anything with its attributes; the box ones are optional)."""
        if isinstance(graph, NodeViews):
            return graph
        views = cls(graph.solid_angle, graph.pan, graph.tilt, graph.angular_radius)
        if getattr(graph, "bbox", None) is not None:
            camera = graph.grid.camera
            quantum = np.full(len(graph.solid_angle), camera.width / graph.labels.shape[1])
            views = replace(
                views,
                bbox=graph.bbox,
                centroid=graph.centroid,
                radius_px=graph.radius_px,
                quantum=quantum,
                camera=camera,
            )
        return views

    @classmethod
    def concat(cls, parts: list[NodeViews]) -> NodeViews:
        def cat(name):
            return np.concatenate([getattr(p, name) for p in parts])

        views = cls(cat("solid_angle"), cat("pan"), cat("tilt"), cat("angular_radius"))
        if parts and all(p.bbox is not None for p in parts):
            views = replace(
                views,
                bbox=cat("bbox"),
                centroid=cat("centroid"),
                radius_px=cat("radius_px"),
                quantum=cat("quantum"),
                camera=parts[0].camera,
            )
        return views


def box_edges(nodes: NodeViews, head: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pan, tilt) (n, 4) of the midpoints of each node's box edges (left, right, top, bottom; on the rows and
    columns of its centroid) seen at the head angles, and their image coordinates (n, 4): u of the left and right
    edges, v of the top and bottom ones (input pixels)."""
    x, y, w, h = (nodes.bbox[:, k].astype(float) for k in range(4))
    cu, cv = nodes.centroid[:, 0], nodes.centroid[:, 1]
    u = np.stack([x, x + w, cu, cu], axis=1)
    v = np.stack([cv, cv, y, y + h], axis=1)
    pan, tilt = pixels_to_directions(nodes.camera, u, v, head[0], head[1])
    return pan, tilt, np.stack([x, x + w, y, y + h], axis=1)


def _lookup(keys: np.ndarray, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, found) of queries in the sorted array keys (rows clipped where not found)."""
    rows = np.minimum(np.searchsorted(keys, queries), max(keys.size - 1, 0))
    found = keys[rows] == queries if keys.size else np.zeros(queries.size, bool)
    return rows, found


def _running_means(mean: np.ndarray, value: np.ndarray, alpha: float) -> np.ndarray:
    """Exponential running means, elementwise; NaN stands for no value (yet): a NaN value leaves the mean as it is."""
    return np.where(np.isnan(value), mean, np.where(np.isnan(mean), value, mean + alpha * (value - mean)))


@dataclass(frozen=True)
class SteadinessMeasures:
    """One track's running means (None: never measured) and whether it was reported."""

    area_change: float | None
    position_change: float | None
    edge_change: float | None
    confirmed: bool


# Per-track state of TrackSteadiness, one array each (row i: track ids[i]); NaN where there is no value.
_STATE_SHAPES = {
    "omega": (),  # solid angle at the last observation
    "pan": (),
    "tilt": (),
    "radius": (),  # angular radius at the last observation
    "at_border": (),
    "head": (2,),  # head angles at the last observation
    "area_change": (),  # running mean of the relative solid-angle change between observations
    "position_change": (),  # running mean of the centroid jump in radii
    "edge_change": (),  # running mean of the jump of the edges away from the border, in radii
    "confirmed": (),  # reported once: stays a candidate while tracked
    "has_edges": (),  # its last observation was at the border with its box edges measured
    "sides": (4,),  # touches the left, right, top, bottom image border
    "edge_pan": (4,),  # directions of its box's edge midpoints
    "edge_tilt": (4,),
    "radius_px": (),
    "first_stamp": (),  # the stamp of its first observation
}
_BOOL_STATE = ("at_border", "confirmed", "has_edges", "sides")


class TrackSteadiness:
    """A coherence rule that asks more of a track than its lifespan: a steady size and place on the sphere.

    Between consecutive observations of a track it measures the relative change of the solid angle and the jump of
    the centroid direction in units of the angular radius, and keeps exponential running means of both (weight
    `alpha` for the newest). A track is steady while both means are within their limits; one never measured yet
    counts as steady. Real footage motivates it: on vtest.avi three in four new tracks at a lost track's place come
    from a segment that split or merged (its area changed by more than half), and such tracks keep flickering.

    A segment that touches the image border while the head turns grows or shrinks as it enters or leaves the view
    without being unsteady, so its size and centroid are not measured then. Its edges away from the border are
    (`sides` given): a surface entering the view keeps them where they are on the sphere, a segment that splits or
    merges from frame to frame does not. Each such edge of the box (left, right, top, bottom) seen at the previous
    frame is projected into this frame's image at this frame's head angles, and its jump (along u for the left and
    right edges, v for the top and bottom ones) in radii is the position change. On vtest.avi seen through a window
    that slides across it with the head angle to match (the robot panning in front of a real room) border segments
    are most of the id switches. Without `sides`, or with no edge away from the border in both frames, such an
    observation is not measured. With a still head a border segment has no excuse: it is measured as any other.

    Once a track has been reported (`confirm`) it stays steady while tracked (hysteresis), so a candidate does not
    blink in and out as its running means hover about the limits.
    """

    # The state is kept as arrays over the tracks, not one object per track: the rule runs on every node of
    # every level and frame, and per-node Python cost 2 ms a frame (a third of the pipeline's besides
    # segmentation).

    def __init__(
        self, max_area_change: float, max_position_change: float, alpha: float = 0.15, max_edge_change: float = 0.0
    ):
        """max_edge_change: the limit on the edges of border segments while the head turns; 0: not measured."""
        if max_area_change <= 0 or max_position_change <= 0 or max_edge_change < 0 or not 0 < alpha <= 1:
            raise ValueError("steadiness limits must be positive (the edge limit >= 0) and alpha in (0, 1]")
        self.max_area_change = float(max_area_change)
        self.max_position_change = float(max_position_change)
        self.max_edge_change = float(max_edge_change)
        self.alpha = float(alpha)
        self.reset()

    def reset(self) -> None:
        self._ids = np.zeros(0, np.int64)  # sorted
        self._s = {
            key: np.zeros((0, *shape), bool if key in _BOOL_STATE else float) for key, shape in _STATE_SHAPES.items()
        }

    def __contains__(self, track_id: int) -> bool:
        return bool(self._rows(np.array([track_id]))[1][0])

    def measures(self, track_id: int) -> SteadinessMeasures | None:
        """A track's running means, or None for a track without state."""
        row, found = self._rows(np.array([track_id]))
        if not found[0]:
            return None
        means = [float(self._s[key][row[0]]) for key in ("area_change", "position_change", "edge_change")]
        return SteadinessMeasures(*(None if math.isnan(m) else m for m in means), bool(self._s["confirmed"][row[0]]))

    def _rows(self, track_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rows, found) of these tracks in the state arrays (rows clipped where not found)."""
        return _lookup(self._ids, np.asarray(track_ids, np.int64))

    def update(
        self,
        track_ids: np.ndarray,
        graph: RegionGraph | NodeViews,
        at_border: np.ndarray,
        head: tuple[float, float],
        alive: Iterator[int] | set[int] | None = None,
        sides: np.ndarray | None = None,
        stamp: float | None = None,
    ) -> np.ndarray:
        """Measure this frame's nodes (track_ids[j] is node j's track, each at most once); returns which nodes are
        steady (bool (n,)).

        at_border (n,) bool: the node touches the image border. sides (n, 4) bool, optional: which borders (left,
        right, top, bottom); with it, and max_edge_change > 0, a border node is measured by its other edges while
        the head turns (graph then needs bbox, centroid, radius_px and its camera, see the class docstring). alive:
        the tracks the tracker still keeps; the state of the others is dropped. stamp: the frame's time (s), kept
        as a new track's first sighting (`ages`); where time went back (a bag replayed from its start), a track's
        first sighting moves to now.
        """
        track_ids = np.asarray(track_ids, np.int64)
        n = track_ids.size
        st = self._s
        graph = NodeViews.of(graph)
        border = np.asarray(at_border, bool)
        omega = np.asarray(graph.solid_angle, float)[:n]
        pan, tilt = np.asarray(graph.pan, float)[:n], np.asarray(graph.tilt, float)[:n]
        radius = np.asarray(graph.angular_radius, float)[:n]
        head_now = np.array([float(head[0]), float(head[1])])
        rows, found = self._rows(track_ids)
        known, r = np.flatnonzero(found), rows[found]
        with_edges = sides is not None and self.max_edge_change > 0 and bool(np.any(border)) and graph.bbox is not None
        if with_edges:
            edge_pan, edge_tilt, edge_px = box_edges(graph, head)
        if stamp is not None:
            first = st["first_stamp"][r]
            st["first_stamp"][r] = np.where(first > stamp, stamp, first)  # time went back (NaN compares False)
        # A border segment grows and shrinks as it enters or leaves the view while the head turns: excused.
        moved = np.abs(head_now[0] - st["head"][r, 0]) + np.abs(head_now[1] - st["head"][r, 1]) > 1e-6
        excused = (border[known] | st["at_border"][r]) & moved
        area = np.abs(omega[known] - st["omega"][r]) / np.maximum(np.maximum(omega[known], st["omega"][r]), 1e-12)
        dpan = np.abs((pan[known] - st["pan"][r] + math.pi) % (2.0 * math.pi) - math.pi)
        jump = np.hypot(dpan * np.cos(0.5 * (tilt[known] + st["tilt"][r])), tilt[known] - st["tilt"][r])
        jump /= np.maximum(np.maximum(radius[known], st["radius"][r]), 1e-9)
        edge = np.full(known.size, np.nan)
        by_edges = np.flatnonzero(excused & st["has_edges"][r]) if with_edges else np.zeros(0, np.int64)
        if by_edges.size:
            edge[by_edges] = self._edge_jumps(graph, known[by_edges], sides, edge_px, r[by_edges], head)
        a = self.alpha
        st["area_change"][r] = _running_means(st["area_change"][r], np.where(excused, np.nan, area), a)
        st["position_change"][r] = _running_means(st["position_change"][r], np.where(excused, np.nan, jump), a)
        st["edge_change"][r] = _running_means(st["edge_change"][r], edge, a)
        new = np.flatnonzero(~found)
        if new.size:
            r = self._append(track_ids[new], stamp)
            rows[new] = r
            if r.size and (np.diff(self._ids) <= 0).any():  # ids out of order (not so from a SegmentTracker)
                order = np.argsort(self._ids, kind="stable")
                self._ids = self._ids[order]
                self._s = st = {key: v[order] for key, v in st.items()}
                rows = np.searchsorted(self._ids, track_ids)
        st["omega"][rows], st["pan"][rows], st["tilt"][rows], st["radius"][rows] = omega, pan, tilt, radius
        st["at_border"][rows], st["head"][rows] = border, head_now
        st["has_edges"][rows] = border & with_edges
        if with_edges:
            at = rows[border]
            st["sides"][at] = sides[border]
            st["edge_pan"][at], st["edge_tilt"][at] = edge_pan[border], edge_tilt[border]
            st["radius_px"][at] = np.asarray(graph.radius_px, float)[border]

        def within(key: str, limit: float) -> np.ndarray:
            mean = st[key][rows]
            return np.isnan(mean) | (mean <= limit)

        steady = st["confirmed"][rows] | (
            within("area_change", self.max_area_change)
            & within("position_change", self.max_position_change)
            & within("edge_change", self.max_edge_change)
        )
        if alive is not None:
            _, keep = _lookup(np.sort(np.fromiter(alive, np.int64)), self._ids)  # np.isin costs more here
            if not keep.all():
                self._ids = self._ids[keep]
                self._s = {key: v[keep] for key, v in self._s.items()}
        return steady

    def _append(self, track_ids: np.ndarray, stamp: float | None) -> np.ndarray:
        """New rows for these tracks, never measured; returns their rows."""
        start = self._ids.size
        self._ids = np.concatenate([self._ids, track_ids])
        for key, shape in _STATE_SHAPES.items():
            fill = False if key in _BOOL_STATE else np.nan
            self._s[key] = np.concatenate([self._s[key], np.full((track_ids.size, *shape), fill)])
        self._s["first_stamp"][start:] = np.nan if stamp is None else stamp
        return np.arange(start, self._ids.size)

    def _edge_jumps(
        self, graph: NodeViews, js: np.ndarray, sides: np.ndarray, edge_px: np.ndarray, rows: np.ndarray, head
    ) -> np.ndarray:
        """(m,) the largest jump, in radii, of the box edges of nodes js that are away from the border in both frames
        (NaN where there is none): each node's edges of its previous observation (state rows) projected at this
        frame's head angles against where they are now (edge_px)."""
        st = self._s
        touched = sides[js] | st["sides"][rows]
        interior = touched[:, [1, 0, 3, 2]] & ~touched  # the edge opposite a border, away from it in both frames
        u, v, _ = directions_to_pixels(graph.camera, st["edge_pan"][rows], st["edge_tilt"][rows], *head)
        predicted = np.stack([u[:, 0], u[:, 1], v[:, 2], v[:, 3]], axis=1)
        # Less one working pixel: a box edge moves by whole pixels of the segmentation's image.
        jump = np.abs(edge_px[js] - predicted) - graph.quantum[js, None]
        finite = np.isfinite(jump)
        largest = np.where(interior & finite, np.maximum(jump, 0.0), 0.0).max(axis=1)
        radius = np.maximum(np.maximum(np.asarray(graph.radius_px, float)[js], st["radius_px"][rows]), 1e-9)
        # No edge away from the border, or one went behind the camera (a turn of 90 deg between two frames): none.
        unmeasured = ~interior.any(axis=1) | (interior & ~finite).any(axis=1)
        return np.where(unmeasured, np.nan, largest / radius)

    def ages(self, track_ids: np.ndarray, stamp: float) -> np.ndarray:
        """(n,) seconds since each track was first seen (0 where its first sighting had no stamp)."""
        rows, found = self._rows(track_ids)
        first = np.where(found, self._s["first_stamp"][rows] if self._ids.size else np.nan, np.nan)
        return np.where(np.isnan(first), 0.0, stamp - first)

    def confirmed(self, track_ids: np.ndarray) -> np.ndarray:
        """(n,) bool: which of these tracks were reported before."""
        rows, found = self._rows(track_ids)
        return found & (self._s["confirmed"][rows] if self._ids.size else False)

    def confirm(self, track_ids: np.ndarray) -> None:
        """These tracks were reported: they stay steady from now on."""
        rows, found = self._rows(track_ids)
        self._s["confirmed"][rows[found]] = True
