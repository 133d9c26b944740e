"""Segment tracking by region-graph matching and temporal coherence (thesis App. B, third and fourth steps).

Each frame's nodes are matched one-to-one to the previous frame's nodes by the weighted Manhattan distance of
normalised signatures (eq. B.1); nodes left over are then matched, in one more optimal assignment, against the
graphs of the frames before it, back to `window` frames: every track missing from the previous frame competes with
its latest appearance there. So a segment hidden for fewer than `window` frames keeps its track id. (The thesis
writes l - tau_w < m < l; we take the previous track_window frames, i.e. l - tau_w <= m < l. One pooled assignment
rather than one per older frame: cheaper, and a node is not taken by whichever older frame comes first.)

Signature distance between nodes i and j (each term is dimensionless and about 1 for "very different"):
- position: (|pan_i - pan_j| cos(mean tilt) + |tilt_i - tilt_j|) / position_scale, on viewing directions so that
  camera motion does not move a static segment; position_scale is the camera's horizontal FOV unless
  DiscoveryParams.position_scale_deg sets it;
- area: |a_i - a_j| / max(a_i, a_j) on solid angles (relative, in [0, 1));
- colour: mean over L, a, b of |difference| / channel range (100, 255, 255);
- edges: |deg_i - deg_j| / max(deg_i, deg_j) (RAG degree; weight 0 by default, as in the thesis).

Nodes still unmatched may then take over a track lost within the window that was where they are and looked like
them, whatever their size (`reid_distance`; 0 disables it): a segment that split or merged.

With `lock_mutual` (DiscoveryParams.track_lock_mutual), each assignment first fixes the pairs of a node and a track
that are each other's cheapest match (gated_assignment), so a track stays with its segment instead of being handed
on to make up one more match.

Lifespan (exact definition): the number of frames, counting the current one, in which the track's segment was
observed. Hidden frames do not count and do not reset it; a track whose segment stays unmatched for `window` frames
is forgotten. A track becomes an object candidate in the first frame its lifespan reaches `coherence_lifespan`, and
stays one in every later frame it is observed (the pipeline's steadiness rule, steadiness.TrackSteadiness, asks
more).

Memory is flat: the history (the node existence matrix M of the thesis, one row per frame mapping tracks to nodes,
with the node signatures) is a ring buffer of `window` rows, and only tracks seen within the window are kept.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import linear_sum_assignment

from attentive_robot.discovery.rag import RegionGraph

if TYPE_CHECKING:
    from apes_common.geometry import PinholeCamera
    from attentive_robot.discovery.pipeline import DiscoveryParams

_LAB_RANGE = np.array([100.0, 255.0, 255.0])
_FORBIDDEN = 1e6
LOCK_MODES = ("off", "partial", "all")  # DiscoveryParams.track_lock_mutual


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

    def __init__(self, params: DiscoveryParams, camera: PinholeCamera, id_source: Iterator[int] | None = None):
        """The tracking fields of params (DiscoveryParams checks their ranges): sig_weights, seg_match_threshold,
        track_window, coherence_lifespan, reid_distance, reid_colour, track_lock_mutual, track_drift_min_matches
        and position_scale_deg (None: camera's horizontal FOV). id_source: shared by the trackers of several
        levels so that ids are unique across levels."""
        self.weights = tuple(float(w) for w in params.sig_weights)
        self.match_threshold = float(params.seg_match_threshold)
        self.window = int(params.track_window)
        self.coherence_lifespan = int(params.coherence_lifespan)
        scale = params.position_scale_deg
        self.position_scale = camera.hfov if scale is None else math.radians(scale)
        self.reid_distance = float(params.reid_distance)
        self.reid_colour = float(params.reid_colour)
        self.lock_mutual = params.track_lock_mutual
        self.drift_min_matches = int(params.track_drift_min_matches)
        self._drift = (0.0, 0.0)  # (pan, tilt) rad per frame: the common motion the next update expects
        self._measured = (0.0, 0.0)  # the last frame's own measurement of it
        self.frame = -1
        self._history: deque[_Row] = deque(maxlen=self.window)
        self._tracks: dict[int, Track] = {}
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
