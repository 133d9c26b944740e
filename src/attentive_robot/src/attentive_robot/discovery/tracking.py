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


def _common_motion(shifts: np.ndarray) -> float:
    """The median of the shifts where it stands out of their spread (more than 4 of its standard errors, 1.2533
    sigma / sqrt(n) with sigma from the median absolute deviation), else 0: a static view's centroids jitter by a
    pixel or so between frames (vtest.avi held still: 0.07 deg on average, 0.2 deg at the 90th percentile)."""
    median = float(np.median(shifts))
    sigma = 1.4826 * float(np.median(np.abs(shifts - median)))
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


def box_edges(graph, head: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pan, tilt) (n, 4) of the midpoints of each node's box edges (left, right, top, bottom; on the rows and
    columns of its centroid) seen at the head angles, and their image coordinates (n, 4): u of the left and right
    edges, v of the top and bottom ones (input pixels)."""
    x, y, w, h = (graph.bbox[:, k].astype(float) for k in range(4))
    cu, cv = graph.centroid[:, 0], graph.centroid[:, 1]
    u = np.stack([x, x + w, cu, cu], axis=1)
    v = np.stack([cv, cv, y, y + h], axis=1)
    pan, tilt = pixels_to_directions(graph.grid.camera, u, v, head[0], head[1])
    return pan, tilt, np.stack([x, x + w, y, y + h], axis=1)


def _running_mean(mean: float | None, value: float | None, alpha: float) -> float | None:
    """An exponential running mean; None for no value yet, and a value of None leaves it as it is."""
    if value is None:
        return mean
    return value if mean is None else mean + alpha * (value - mean)


@dataclass
class _Steadiness:
    omega: float  # solid angle at the last observation
    pan: float
    tilt: float
    radius: float  # angular radius at the last observation
    at_border: bool
    head: tuple[float, float]
    area_change: float | None = None  # running mean of the relative solid-angle change between observations
    position_change: float | None = None  # running mean of the centroid jump in radii
    edge_change: float | None = None  # running mean of the jump of the edges away from the border, in radii
    confirmed: bool = False  # reported once: stays a candidate while tracked
    sides: np.ndarray | None = None  # (4,) bool: touches the left, right, top, bottom image border
    edges: tuple[np.ndarray, np.ndarray] | None = None  # (pan, tilt) (4,) of its box's edge midpoints
    radius_px: float = 0.0
    first_stamp: float | None = None  # the stamp of its first observation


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
        self._state: dict[int, _Steadiness] = {}

    def reset(self) -> None:
        self._state.clear()

    def update(
        self,
        track_ids: np.ndarray,
        graph: RegionGraph,
        at_border: np.ndarray,
        head: tuple[float, float],
        alive: Iterator[int] | set[int] | None = None,
        sides: np.ndarray | None = None,
        stamp: float | None = None,
    ) -> np.ndarray:
        """Measure this frame's nodes (track_ids[j] is node j's track); returns which nodes are steady (bool (n,)).

        at_border (n,) bool: the node touches the image border. sides (n, 4) bool, optional: which borders (left,
        right, top, bottom); with it, and max_edge_change > 0, a border node is measured by its other edges while
        the head turns (graph then needs bbox, centroid, radius_px and its camera, see the class docstring). alive:
        the tracks the tracker still keeps; the state of the others is dropped. stamp: the frame's time (s), kept
        as a new track's first sighting (`ages`); where time went back (a bag replayed from its start), a track's
        first sighting moves to now.
        """
        steady = np.ones(track_ids.size, bool)
        a = self.alpha
        edge_pan = edge_tilt = None
        if sides is not None and self.max_edge_change > 0 and np.any(at_border):
            edge_pan, edge_tilt, edge_px = box_edges(graph, head)
        for j, t in enumerate(track_ids.tolist()):
            omega, pan, tilt = float(graph.solid_angle[j]), float(graph.pan[j]), float(graph.tilt[j])
            radius, border = float(graph.angular_radius[j]), bool(at_border[j])
            s = self._state.get(t)
            if s is None:
                s = self._state[t] = _Steadiness(omega, pan, tilt, radius, border, head, first_stamp=stamp)
            else:
                if stamp is not None and s.first_stamp is not None and stamp < s.first_stamp:
                    s.first_stamp = stamp
                head_moved = abs(head[0] - s.head[0]) + abs(head[1] - s.head[1]) > 1e-6
                da = dp = de = None
                if not ((border or s.at_border) and head_moved):
                    da = abs(omega - s.omega) / max(omega, s.omega, 1e-12)
                    dpan = abs((pan - s.pan + math.pi) % (2.0 * math.pi) - math.pi)
                    dp = math.hypot(dpan * math.cos(0.5 * (tilt + s.tilt)), tilt - s.tilt)
                    dp /= max(radius, s.radius, 1e-9)
                elif edge_pan is not None and s.edges is not None:
                    de = self._edge_jump(graph, j, sides[j], edge_px[j], s, head)
                s.area_change = _running_mean(s.area_change, da, a)
                s.position_change = _running_mean(s.position_change, dp, a)
                s.edge_change = _running_mean(s.edge_change, de, a)
                s.omega, s.pan, s.tilt, s.radius, s.at_border, s.head = omega, pan, tilt, radius, border, head
            if edge_pan is not None and border:
                s.sides, s.edges, s.radius_px = sides[j].copy(), (edge_pan[j], edge_tilt[j]), float(graph.radius_px[j])
            else:
                s.sides = s.edges = None
            steady[j] = s.confirmed or (
                (s.area_change is None or s.area_change <= self.max_area_change)
                and (s.position_change is None or s.position_change <= self.max_position_change)
                and (s.edge_change is None or s.edge_change <= self.max_edge_change)
            )
        if alive is not None:
            keep = set(alive)
            self._state = {t: s for t, s in self._state.items() if t in keep}
        return steady

    @staticmethod
    def _edge_jump(graph, j: int, sides: np.ndarray, edges_now: np.ndarray, s: _Steadiness, head) -> float | None:
        """The largest jump, in radii, of the box edges that are away from the border in both frames (None: none)."""
        touched = sides | s.sides
        interior = touched[[1, 0, 3, 2]] & ~touched  # the edge opposite a border, away from it in both frames
        if not interior.any():
            return None
        u, v, _ = directions_to_pixels(graph.grid.camera, s.edges[0], s.edges[1], head[0], head[1])
        predicted = np.array([u[0], u[1], v[2], v[3]])
        # Less one working pixel: a box edge moves by whole pixels of the segmentation's image.
        quantum = graph.grid.camera.width / graph.labels.shape[1]
        jump = np.maximum(np.abs(edges_now - predicted)[interior] - quantum, 0.0)
        if not np.all(np.isfinite(jump)):
            return None  # an edge went behind the camera: a turn of 90 deg between two frames
        return float(jump.max()) / max(float(graph.radius_px[j]), s.radius_px, 1e-9)

    def ages(self, track_ids: np.ndarray, stamp: float) -> np.ndarray:
        """(n,) seconds since each track was first seen (0 where its first sighting had no stamp)."""
        firsts = [getattr(self._state.get(t), "first_stamp", None) for t in track_ids.tolist()]
        return np.array([0.0 if f is None else stamp - f for f in firsts], float)

    def confirmed(self, track_ids: np.ndarray) -> np.ndarray:
        """(n,) bool: which of these tracks were reported before."""
        return np.array([s is not None and s.confirmed for s in map(self._state.get, track_ids.tolist())], bool)

    def confirm(self, track_ids: np.ndarray) -> None:
        """These tracks were reported: they stay steady from now on."""
        for t in track_ids.tolist():
            s = self._state.get(t)
            if s is not None:
                s.confirmed = True
