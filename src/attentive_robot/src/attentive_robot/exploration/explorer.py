"""The visual-exploration state machine of one base point (thesis ch. 2.2, docs/design.md, gap 3).

Per movement k: the candidates within inhibition_radius of any past fixation are inhibited (eq. 2.2); the APF of
the rest (eq. 2.3) is climbed from the current gaze direction (eq. 2.1) and the critical point reached is the next
fixation. When no candidate is left uninhibited, the head looks at the nearest part of the reachable field that no
view has covered yet. The base point is done after max_movements fixations, or when the field is covered and
nothing uninhibited remains.

Beyond the thesis's "nearest" (ExplorerParams.coverage_order 'tour', the configured choice): the unseen cell that
begins the shortest open path from the gaze through every unseen cell, so that the coverage phase sweeps the field
instead of leaving isolated cells for long jumps at the end of the base point.

Beyond the thesis (on by default, off in ExplorerParams.thesis(); see ExplorerParams.memory_radius_deg): before
that coverage fallback, the APF of the uninhibited candidates remembered from earlier movements of the base point,
near the gaze and outside the current view. CandidateMemory is the gaze loop's other, time-window option
(GazeLoopParams.candidate_memory_s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from apes_common.geometry import (
    XTION_HEIGHT,
    XTION_HFOV_DEG,
    XTION_VFOV_DEG,
    XTION_WIDTH,
    PinholeCamera,
    angular_distance,
    directions_to_pixels,
    wrap_angle,
)
from attentive_robot.exploration.apf import AscentResult, Candidates, PotentialField, inhibited_mask
from attentive_robot.exploration.scanpath import shortest_open_path

# Remembered tracks per base point at most (the oldest observation is forgotten first): bounds memory and time
# when discovery keeps issuing new ids for hours at one base point.
MEMORY_MAX_TRACKS = 1000
# The coverage tour plans through at most this many pending directions, the nearest to the gaze (LKH on 40 points
# takes ~50 ms; with 40 deg cells a field has at most ~15 cells, so the bound only bites with fine grids).
TOUR_MAX_POINTS = 40
COVERAGE_ORDERS = ("nearest", "tour")


@dataclass(frozen=True)
class ExplorerParams:
    """Exploration parameters; the thesis's values where it gives one (docs/design.md, "Parameters": epsilon,
    max_movements). Angles in degrees.

    memory_radius_deg (beyond the thesis; 0 = off, as in thesis()): the thesis climbs the APF of the
    current candidate set O(t) only, and with nothing uninhibited there looks at the nearest unseen coverage cell,
    which walks the head cell by cell over empty fringes of the field (upper and lower rows) before it reaches
    objects it has already glimpsed. With a radius > 0 the explorer remembers the candidate set of each decision
    (each track at its latest direction; a track that a later view no longer shows inside that view is
    forgotten), and when the current set has nothing uninhibited it first climbs the APF of the remembered
    uninhibited candidates within memory_radius_deg of the gaze (all of them lie outside the current view). Only
    when there are none does it fall back to coverage. The bound keeps the saccade local: an unbounded memory
    finds objects sooner still but jumps across the field and back (longer scanpath; the measurements below).
    Inhibition of return, the ascent and the end condition are the thesis's.

    coverage_order: how the fallback picks among the unseen cells. 'nearest' (docs/design.md, gap 3): the unseen cell
    nearest the gaze; greedy, it leaves single cells behind that cost a long jump back at the end of the base
    point. 'tour' (beyond the thesis): plan the shortest open path from the gaze through every unseen cell and
    every remembered uninhibited candidate within memory_radius_deg (scanpath.shortest_open_path: exact for few
    points, LKH beyond) and go to its first point; replanned at every fallback, since the APF takes over again
    whenever a view brings uninhibited candidates.

    coverage_cell_deg 40: about one image per cell, so a coverage movement reveals a whole cell and a base point
    needs fewer of them (a fine grid, the thesis variant's 5 deg, approximates "the nearest unexplored part").

    The defaults are the configured robot (config/exploration.yaml equals them); thesis() is the literal method.
    With 'nearest' the last unseen cells are left behind for a long jump back; 'tour' plans the sweep and removes
    those jumps; a memory of 60 deg reaches objects in fewer movements than none, and a wider one pulls the head
    across the field and back. The measurements are docs/results.md E4 and E5.
    """

    inhibition_radius_deg: float = 25.0  # epsilon, S^2 proximity threshold of inhibition of return
    max_movements: int = 49  # fixations per base point (the thesis's experiment)
    pan_limits_deg: tuple[float, float] = (-90.0, 90.0)  # reachable optical-axis pan (thesis F)
    tilt_limits_deg: tuple[float, float] = (-90.0, 90.0)
    hfov_deg: float = XTION_HFOV_DEG  # camera field of view, for the coverage of the field
    vfov_deg: float = XTION_VFOV_DEG
    gain: float = 1.0  # ascent gain (1 = full mean-shift step; see PotentialField.ascend)
    max_step_deg: float = 10.0  # step bound per ascent iteration
    tol_deg: float = 0.05  # the ascent stops when its step is shorter
    max_iterations: int = 500  # ascent iteration bound
    min_move_deg: float = 1.0  # an ascent ending closer than this to its start counts as "already there"
    coverage_cell_deg: float = 40.0  # cell size of the coverage grid over the pan/tilt limits (see above)
    scaled_ascent: bool = True  # False: plain gradient steps of eq. 2.1 (gain then in rad per unit gradient)
    memory_radius_deg: float = 60.0  # beyond the thesis (see above): remembered candidates this near; 0 = off
    coverage_order: str = "tour"  # 'tour' (see above) or 'nearest' unseen cell (docs/design.md, gap 3)

    def __post_init__(self):
        for name in (
            "inhibition_radius_deg",
            "hfov_deg",
            "vfov_deg",
            "gain",
            "max_step_deg",
            "tol_deg",
            "coverage_cell_deg",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not (math.isfinite(self.memory_radius_deg) and 0.0 <= self.memory_radius_deg <= 180.0):
            raise ValueError(f"memory_radius_deg must be in [0, 180], got {self.memory_radius_deg}")
        if self.coverage_order not in COVERAGE_ORDERS:
            raise ValueError(f"coverage_order must be one of {COVERAGE_ORDERS}, got {self.coverage_order!r}")
        if self.max_movements < 0 or self.max_iterations < 0 or self.min_move_deg < 0:
            raise ValueError("max_movements, max_iterations and min_move_deg must be >= 0")
        lo, hi = self.pan_limits_deg
        if not (-180.0 <= lo < hi <= 180.0):
            raise ValueError(f"pan_limits_deg must satisfy -180 <= lo < hi <= 180, got {self.pan_limits_deg}")
        lo, hi = self.tilt_limits_deg
        if not (-90.0 <= lo < hi <= 90.0):
            raise ValueError(f"tilt_limits_deg must satisfy -90 <= lo < hi <= 90, got {self.tilt_limits_deg}")

    @classmethod
    def thesis(cls, **overrides) -> ExplorerParams:
        """The literal thesis method (docs/design.md, gap 3): the APF of the current candidates only (no memory), then
        the nearest unseen part of the field on a fine grid; overrides are other fields."""
        return replace(cls(memory_radius_deg=0.0, coverage_order="nearest", coverage_cell_deg=5.0), **overrides)

    @property
    def pan_limits(self) -> tuple[float, float]:
        return (math.radians(self.pan_limits_deg[0]), math.radians(self.pan_limits_deg[1]))

    @property
    def tilt_limits(self) -> tuple[float, float]:
        return (math.radians(self.tilt_limits_deg[0]), math.radians(self.tilt_limits_deg[1]))


@dataclass(frozen=True)
class Fixation:
    """The next gaze target.

    source: 'apf' (the ascent from the current gaze), 'apf_alternative' (the ascent from the centroid of the
    next best uninhibited candidate, when the first ended where the head already is or near a past fixation),
    'centroid' (that candidate's centroid itself, when every ascent did), 'memory' (nothing uninhibited in the
    current set: the ascent over the remembered uninhibited candidates near the gaze, or the best of their
    centroids, or with coverage_order 'tour' the remembered candidate that begins the tour;
    ExplorerParams.memory_radius_deg), 'coverage' (nothing uninhibited: the nearest unseen cell of the field, or
    the first of the tour). potential = phi at the target (0 for coverage); uninhibited_ids = the candidates whose APF
    produced it (Fixation.msg).
    """

    pan: float
    tilt: float
    source: str
    potential: float = 0.0
    iterations: int = 0
    uninhibited_ids: tuple[int, ...] = ()

    @property
    def direction(self) -> tuple[float, float]:
        return (self.pan, self.tilt)


class CoverageGrid:
    """Which parts of the reachable field some view has seen: cells over the pan/tilt limits, a cell seen once
    its centre falls inside the image of a view (the pinhole footprint, exact at any tilt)."""

    def __init__(self, pan_limits, tilt_limits, cell: float, camera: PinholeCamera):
        self.camera = camera
        n_pan = max(1, math.ceil((pan_limits[1] - pan_limits[0]) / cell - 1e-9))
        n_tilt = max(1, math.ceil((tilt_limits[1] - tilt_limits[0]) / cell - 1e-9))
        pans = pan_limits[0] + (np.arange(n_pan) + 0.5) * (pan_limits[1] - pan_limits[0]) / n_pan
        tilts = tilt_limits[0] + (np.arange(n_tilt) + 0.5) * (tilt_limits[1] - tilt_limits[0]) / n_tilt
        tt, pp = np.meshgrid(tilts, pans, indexing="ij")
        self.centres = np.stack([pp.reshape(-1), tt.reshape(-1)], axis=-1)  # (cells, 2) rad
        self.seen = np.zeros(len(self.centres), dtype=bool)

    def reset(self) -> None:
        self.seen[:] = False

    def in_view(self, pan, tilt, view_pan: float, view_tilt: float) -> np.ndarray:
        """True for the directions (arrays, rad) inside the image of a view at (view_pan, view_tilt)."""
        u, v, in_front = directions_to_pixels(self.camera, pan, tilt, view_pan, view_tilt)
        with np.errstate(invalid="ignore"):
            return in_front & (u >= 0) & (u <= self.camera.width) & (v >= 0) & (v <= self.camera.height)

    def mark_view(self, pan: float, tilt: float) -> None:
        self.seen |= self.in_view(self.centres[:, 0], self.centres[:, 1], pan, tilt)

    @property
    def complete(self) -> bool:
        return bool(self.seen.all())

    @property
    def fraction(self) -> float:
        return float(self.seen.mean())

    @property
    def unseen(self) -> np.ndarray:
        """(k, 2) rad: the centres of the cells no view has seen, in row order."""
        return self.centres[~self.seen]

    def nearest_unseen(self, pan: float, tilt: float) -> tuple[float, float] | None:
        """The unseen cell centre nearest on S^2 (ties: the first in row order); None when all are seen."""
        idx = np.flatnonzero(~self.seen)
        if len(idx) == 0:
            return None
        c = self.centres[idx]
        i = idx[int(np.argmin(angular_distance(pan, tilt, c[:, 0], c[:, 1])))]
        return float(self.centres[i, 0]), float(self.centres[i, 1])


class Explorer:
    """The exploration of one base point. Call update_candidates() as candidates arrive, next_fixation() for the
    next gaze target, and record_fixation() with the direction the head settled at."""

    def __init__(self, params: ExplorerParams | None = None):
        self.params = params or ExplorerParams()
        p = self.params
        self._eps = math.radians(p.inhibition_radius_deg)
        self._min_move = math.radians(p.min_move_deg)
        camera = PinholeCamera.from_fov(XTION_WIDTH, XTION_HEIGHT, p.hfov_deg, p.vfov_deg)
        self.coverage = CoverageGrid(p.pan_limits, p.tilt_limits, math.radians(p.coverage_cell_deg), camera)
        self._ascent = dict(
            gain=p.gain,
            max_step=math.radians(p.max_step_deg),
            tol=math.radians(p.tol_deg),
            max_iterations=p.max_iterations,
            pan_limits=p.pan_limits,
            tilt_limits=p.tilt_limits,
            scaled=p.scaled_ascent,
        )
        self.reset()

    # -- state --------------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start a new base point: no fixations, nothing seen, no candidates."""
        self._fixations: list[tuple[float, float]] = []
        self._candidates = Candidates.empty()
        self._plan = np.zeros((0, 2))  # the coverage tour of the latest decision, target first (coverage_order tour)
        self._memory: dict[int, tuple[float, float, float, float]] = {}  # id -> pan, tilt, rho, a; oldest first
        self.coverage.reset()

    def update_candidates(self, candidates: Candidates | None) -> None:
        """The latest candidate set (directions in the base frame); replaces the previous one."""
        self._candidates = Candidates.empty() if candidates is None else candidates

    def record_fixation(self, direction) -> None:
        """The head settled at direction (pan, tilt) rad: one movement done; inhibits around it, marks it seen."""
        pan, tilt = self._clip(direction)
        self._fixations.append((pan, tilt))
        self.coverage.mark_view(pan, tilt)

    def record_view(self, direction) -> None:
        """A view that is no fixation (e.g. passing frames): counts for coverage only."""
        self.coverage.mark_view(*self._clip(direction))

    @property
    def plan(self) -> np.ndarray:
        """(k, 2) rad: the tour the latest decision planned, its target first (coverage_order 'tour' only; empty
        when that decision was the APF's or the base point is done). For display: it is replanned at every
        fallback."""
        return np.zeros((0, 2)) if self.done else self._plan.copy()

    @property
    def fixations(self) -> list[tuple[float, float]]:
        return list(self._fixations)

    @property
    def candidates(self) -> Candidates:
        return self._candidates

    @property
    def remembered(self) -> Candidates:
        """The remembered candidates that are not in the current set (empty with memory_radius_deg 0)."""
        current = {int(i) for i in self._candidates.ids}
        ids = [i for i in self._memory if i not in current]
        v = np.array([self._memory[i] for i in ids], dtype=float).reshape(-1, 4)
        return Candidates(v[:, :2], v[:, 2], v[:, 3], np.array(ids, dtype=np.int64))

    def _reachable(self, directions) -> np.ndarray:
        d = np.asarray(directions, dtype=float).reshape(-1, 2)
        return np.stack([np.clip(d[:, 0], *self.params.pan_limits), np.clip(d[:, 1], *self.params.tilt_limits)], -1)

    def _inhibited(self, candidates: Candidates | None = None) -> np.ndarray:
        # A centroid outside the limits (seen at the image edge) is judged at its nearest reachable direction:
        # the head can only fixate it from the limit, and it must still be inhibited after doing so.
        c = self._candidates if candidates is None else candidates
        return inhibited_mask(self._reachable(c.directions), self._fixations, self._eps)

    def _remember(self, view: tuple[float, float]) -> None:
        """Merge the current set, seen from view, into the memory (memory_radius_deg > 0 only). Fed at the
        decisions, not per frame: the node hands the explorer a set only there, and the evaluation must measure
        the node."""
        if self.params.memory_radius_deg <= 0:
            return
        current = self._candidates
        old = self.remembered
        if len(old):
            # The view supersedes the memory inside it: a track there that discovery no longer reports is gone.
            gone = self.coverage.in_view(old.directions[:, 0], old.directions[:, 1], *view)
            for i in old.ids[gone]:
                del self._memory[int(i)]
        for d, rho, a, i in zip(
            current.directions, current.angular_radius, current.solid_angle, current.ids, strict=True
        ):
            self._memory.pop(int(i), None)  # re-insert: the dict stays ordered by latest observation
            self._memory[int(i)] = (float(d[0]), float(d[1]), float(rho), float(a))
        for i in list(self._memory)[: max(0, len(self._memory) - MEMORY_MAX_TRACKS)]:
            del self._memory[i]

    @property
    def inhibited_ids(self) -> list[int]:
        """Ids of the current candidates within inhibition_radius of a past fixation (eq. 2.2)."""
        return [int(i) for i in self._candidates.ids[self._inhibited()]]

    @property
    def uninhibited_ids(self) -> list[int]:
        return [int(i) for i in self._candidates.ids[~self._inhibited()]]

    def potential_field(self) -> PotentialField:
        """The APF of the uninhibited candidates: what the next movement climbs."""
        return PotentialField(self._candidates.subset(~self._inhibited()))

    @property
    def done(self) -> bool:
        if len(self._fixations) >= self.params.max_movements:
            return True
        return self.coverage.complete and not np.any(~self._inhibited())

    # -- the decision -------------------------------------------------------------------------------------------
    def next_fixation(self, current_direction) -> Fixation | None:
        """The next gaze target from the current gaze direction (pan, tilt) rad, or None when the base point is
        done. The current view counts as seen. Does not record the fixation: call record_fixation() once the
        head has settled.

        Order of choice: (1) the ascent of the uninhibited APF from the current direction; it is rejected when
        it ends within min_move of the start (already at a maximum: no new view) or within inhibition_radius
        of a past fixation (that region was looked at); then (2) the ascents from the centroids of the
        uninhibited candidates, best phi at the centroid first, with the same test; then (3) the best
        candidate's centroid itself (clipped to the limits), never inhibited and so always new; (4) with
        nothing uninhibited and memory_radius_deg > 0, the ascent over the remembered uninhibited candidates
        within that radius (same test), else their best centroid; (5) the nearest unseen cell of the coverage
        grid. With coverage_order 'tour', (4) and (5) are one choice: the first point of the shortest open path
        through those remembered candidates and the unseen cells.
        """
        start = self._clip(current_direction)
        self.coverage.mark_view(*start)
        self._remember(start)
        self._plan = np.zeros((0, 2))
        if self.done:
            return None
        field = self.potential_field()
        ids = tuple(int(i) for i in field.candidates.ids)
        if len(field) == 0:
            if self.params.coverage_order == "tour":
                return self._from_tour(start)
            remembered = self._from_memory(start)
            if remembered is not None:
                return remembered
            target = self.coverage.nearest_unseen(*start)
            return None if target is None else Fixation(target[0], target[1], "coverage")

        result = field.ascend(start, **self._ascent)
        if self._acceptable(result, start):
            return self._fixation(result, "apf", ids)
        mu = field.candidates.directions
        order = np.argsort(-field.value(mu[:, 0], mu[:, 1]), kind="stable")
        for i in order:
            result = field.ascend(mu[i], **self._ascent)
            if self._acceptable(result, start):
                return self._fixation(result, "apf_alternative", ids)
        best = self._clip(mu[order[0]])
        return Fixation(best[0], best[1], "centroid", float(field.value(*best)), 0, ids)

    def _remembered_near(self, start: tuple[float, float]) -> Candidates:
        """The remembered uninhibited candidates whose reachable direction lies within memory_radius_deg of start."""
        mem = self.remembered
        radius = math.radians(self.params.memory_radius_deg)
        if radius <= 0 or len(mem) == 0:
            return mem.subset(np.zeros(len(mem), dtype=bool))
        reach = self._reachable(mem.directions)
        near = angular_distance(start[0], start[1], reach[:, 0], reach[:, 1]) <= radius
        return mem.subset(near & ~self._inhibited(mem))

    def _from_tour(self, start: tuple[float, float]) -> Fixation | None:
        """Steps (4) and (5) of next_fixation with coverage_order 'tour'; None when nothing is pending."""
        mem = self._remembered_near(start)
        remembered = self._reachable(mem.directions)
        pending = np.concatenate([remembered, self.coverage.unseen])
        if len(pending) == 0:
            return None
        keep = np.arange(len(pending))
        if len(pending) > TOUR_MAX_POINTS:
            dist = angular_distance(start[0], start[1], pending[:, 0], pending[:, 1])
            keep = np.sort(np.argsort(dist, kind="stable")[:TOUR_MAX_POINTS])
        order, _ = shortest_open_path(np.concatenate([np.asarray(start)[None, :], pending[keep]]), start_fixed=True)
        self._plan = pending[keep][np.asarray(order[1:]) - 1]
        first = int(keep[order[1] - 1])
        pan, tilt = (float(a) for a in pending[first])
        if first < len(remembered):
            phi = float(PotentialField(mem).value(pan, tilt))
            return Fixation(pan, tilt, "memory", phi, 0, tuple(int(i) for i in mem.ids))
        return Fixation(pan, tilt, "coverage")

    def _from_memory(self, start: tuple[float, float]) -> Fixation | None:
        """Step (4) of next_fixation, or None when no remembered candidate qualifies."""
        mem = self._remembered_near(start)
        if len(mem) == 0:
            return None
        field = PotentialField(mem)
        ids = tuple(int(i) for i in mem.ids)
        result = field.ascend(start, **self._ascent)
        if self._acceptable(result, start):
            return self._fixation(result, "memory", ids)
        # Like step (3): a centroid is uninhibited and, being outside the current view, no "already there".
        mu = mem.directions
        best = self._clip(mu[int(np.argmax(field.value(mu[:, 0], mu[:, 1])))])
        return Fixation(best[0], best[1], "memory", float(field.value(*best)), 0, ids)

    def _acceptable(self, result: AscentResult, start: tuple[float, float]) -> bool:
        if float(angular_distance(result.pan, result.tilt, *start)) < self._min_move:
            return False
        return not inhibited_mask([result.direction], self._fixations, self._eps)[0]

    @staticmethod
    def _fixation(result: AscentResult, source: str, ids: tuple[int, ...]) -> Fixation:
        return Fixation(result.pan, result.tilt, source, result.value, result.iterations, ids)

    def _clip(self, direction) -> tuple[float, float]:
        pan = float(np.clip(wrap_angle(float(direction[0])), *self.params.pan_limits))
        tilt = float(np.clip(float(direction[1]), *self.params.tilt_limits))
        return pan, tilt

    # -- visualisation ------------------------------------------------------------------------------------------
    def apf_image(self, width: int, height: int) -> np.ndarray:
        """phi of the uninhibited candidates over the field as a (height, width) float32 image in [0, 1]
        (Fig. 2.3a). Pixel centres sample the pan/tilt limits as a viewer facing the field sees them:
        column 0 = the left pan limit (pan positive left), row 0 = the top tilt limit."""
        if width < 1 or height < 1:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        (p0, p1), (t0, t1) = self.params.pan_limits, self.params.tilt_limits
        pans = p1 - (np.arange(width) + 0.5) * (p1 - p0) / width
        tilts = t1 - (np.arange(height) + 0.5) * (t1 - t0) / height
        tt, pp = np.meshgrid(tilts, pans, indexing="ij")
        return self.potential_field().value(pp, tt).astype(np.float32)


class CandidateMemory:
    """The candidate tracks seen at one base point within the last max_age_s seconds, each at its latest
    observation (base-frame directions); max_age_s = inf keeps every one. The gaze loop's candidate_memory_s
    (GazeLoopParams; the node and the evaluation run the same loop): it feeds the explorer every remembered track
    as the current set.

    Beyond the thesis, whose O(t) is the latest frame's candidates only: with a memory the APF also pulls toward
    candidates seen a moment ago and now out of view, instead of the nearest unseen cell once the view is
    exhausted. Tracks that broke during a saccade come back under new ids; the duplicates lie within the
    inhibition radius of each other, so one fixation inhibits them together."""

    def __init__(self, max_age_s: float = math.inf):
        if not max_age_s > 0:
            raise ValueError(f"max_age_s must be > 0, got {max_age_s}")
        self.max_age_s = float(max_age_s)
        self._tracks: dict[int, tuple[float, float, float, float, float]] = {}  # id -> pan, tilt, rho, a, stamp

    def __len__(self) -> int:
        return len(self._tracks)

    def reset(self) -> None:
        self._tracks.clear()

    def update(self, candidates: Candidates, stamp: float) -> Candidates:
        """Merge one frame's candidates seen at stamp (s; a track's latest observation wins) and forget tracks
        older than max_age_s; returns the remembered ones."""
        for d, rho, a, i in zip(
            candidates.directions, candidates.angular_radius, candidates.solid_angle, candidates.ids, strict=True
        ):
            self._tracks[int(i)] = (float(d[0]), float(d[1]), float(rho), float(a), float(stamp))
        if math.isfinite(self.max_age_s):
            self._tracks = {i: v for i, v in self._tracks.items() if stamp - v[4] <= self.max_age_s}
        v = np.array(list(self._tracks.values()), dtype=float).reshape(-1, 5)
        return Candidates(v[:, :2], v[:, 2], v[:, 3], np.array(list(self._tracks), dtype=np.int64))
