"""The gaze loop of one base point (thesis ch. 2.3), written once: the exploration node and the closed-loop
evaluation both run this class, each with its own head and candidate source.

One movement: the next fixation from the measured gaze over the latest candidate set (Explorer.next_fixation) ->
look there (the head reports whether it settled; if not, the fixation is where it stopped) -> the first candidate
set stamped at or after the end of the movement + dwell_s, waiting up to candidate_wait_s more -> record the
fixation at the measured direction. The first movement waits up to start_wait_s for the first non-empty candidate
set (the exploration starts with the arrival of candidates). Every candidate set that arrives, during movements too,
goes through observe(): passing views count for coverage, and with candidate_memory_s > 0 the explorer sees the
candidates of the last candidate_memory_s seconds instead of the latest set only (CandidateMemory).

Second looks (beyond the thesis; GazeLoopParams.second_look_rounds, 0 = the thesis): when the explorer is done, a
SecondLookSource (optional) reports the directions of what was seen but not yet named with confidence (on the robot
the place model's tracks whose label has not become coherent). The loop looks again, in rounds: each round covers
the reported directions with as few looks as it can (cover_directions: one look serves every direction within
second_look_radius_deg of it), visits them along the shortest open path from the gaze, and records each as a
fixation (source 'second_look') exactly like the explorer's; a later round only revisits reported directions
within the radius of the previous round's looks, so the new things a look reveals do not start an endless tour.
The base point ends after the last round, when nothing is reported, or at max_movements fixations.

The head and the candidate source are small interfaces (Head, CandidateSource). The node implements them with the
LookAt action and the candidate topic; the evaluation with the simulated head and camera. Either may raise from
any of their calls to abandon the movement in progress (the node's pause and stop): nothing is then recorded.
Plain Python, no ROS.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from apes_common.geometry import angular_distance
from apes_common.params import require_at_least
from attentive_robot.exploration.apf import Candidates
from attentive_robot.exploration.explorer import CandidateMemory, Explorer, Fixation
from attentive_robot.exploration.scanpath import shortest_open_path


@dataclass(frozen=True)
class GazeLoopParams:
    """Timing of the loop, in seconds (the exploration node's parameters of these names).

    dwell_s: after a movement ends, the candidates of frames this much later are the fixation's (at 10 Hz, 0.5 s
        is the 5 frames discovery needs for coherence). candidate_wait_s: after the dwell, how long to wait for such
        a set before fixating without one. start_wait_s: how long the first movement waits for the first candidates.
    candidate_memory_s: > 0, the explorer sees every candidate track of that many seconds instead of the latest set
        only (beyond the thesis, CandidateMemory; 0 = the thesis's O(t)).
    second_look_rounds: rounds of second looks once the explorer is done (module docstring; 0: none, the thesis).
        Two, because a label must be seen on label_coherence (2) consecutive observations of an object.
    second_look_radius_deg: one second look serves every reported direction within this radius of it: the central
        part of the view (58 x 45 deg), where a candidate is whole and recognised best.
    """

    dwell_s: float = 0.5
    start_wait_s: float = 3.0
    candidate_wait_s: float = 2.0
    candidate_memory_s: float = 0.0
    second_look_rounds: int = 2
    second_look_radius_deg: float = 20.0

    def __post_init__(self):
        require_at_least(self, ("dwell_s", "start_wait_s", "candidate_wait_s", "second_look_rounds"))
        require_at_least(self, ("second_look_radius_deg",), strict=True)
        require_at_least(self, ("candidate_memory_s",), finite=False)  # inf: every track of the base point


@dataclass(frozen=True)
class CandidateSet:
    """One frame's candidates: stamp (s, the source's clock), view = the head angles (pan, tilt) rad of the frame
    (NaN when unknown), the APF's view of its candidates, and what it came from (a message, a frame result)."""

    stamp: float
    view: tuple[float, float]
    candidates: Candidates
    origin: Any = None


@dataclass(frozen=True)
class HeadOutcome:
    """How a look ended: settled at the goal, or not (reason: 'timeout', 'preempted', a fault, 'no result')."""

    settled: bool
    reason: str = ""


class Head(Protocol):
    def gaze(self) -> tuple[float, float]:
        """The measured direction (pan, tilt) rad now; may wait until the head state is known."""

    def look_at(self, direction: tuple[float, float]) -> HeadOutcome:
        """Move toward direction and return once the movement has ended, settled or not."""


class CandidateSource(Protocol):
    def now(self) -> float:
        """The current time on the clock of the candidate stamps, s."""

    def latest(self) -> CandidateSet | None:
        """The latest candidate set passed through GazeLoop.observe since the reset, or None."""

    def first_after(self, stamp: float, timeout: float, nonempty: bool = False) -> CandidateSet | None:
        """The first such set stamped at or after stamp (with a candidate, if nonempty), waiting up to timeout s
        from now; None when none came."""


class SecondLookSource(Protocol):
    def pending(self, fixations: int) -> list[tuple[float, float]]:
        """The directions (pan, tilt) rad to look at again, as known once the first `fixations` fixations of the
        base point have been taken into account (may wait for that)."""


def cover_directions(directions, radius: float) -> list[int]:
    """Indices of a small subset of directions such that every direction lies within radius (rad, inclusive) of
    one of them: greedy set cover, each step the direction that covers the most not yet covered ones (ties: the
    lower index). Greedy is within a log factor of the optimum, and the sets are small."""
    d = np.asarray(directions, dtype=float).reshape(-1, 2)
    near = angular_distance(d[:, None, 0], d[:, None, 1], d[None, :, 0], d[None, :, 1]) <= radius
    left = np.ones(len(d), dtype=bool)
    chosen = []
    while left.any():
        gain = (near & left[None, :]).sum(axis=1)
        k = int(np.argmax(gain))
        chosen.append(k)
        left &= ~near[k]
    return chosen


@dataclass(frozen=True)
class Movement:
    """One movement of the loop: the k-th fixation (from 0), the target it was sent to (Explorer.Fixation: its
    source and the candidates whose APF produced it), the recorded direction, the time the movement ended, whether
    the head settled (and why not), and the fixation's candidate set (None when none came in time)."""

    index: int
    target: Fixation
    direction: tuple[float, float]
    stamp: float
    settled: bool
    reason: str
    candidates: CandidateSet | None


class GazeLoop:
    """Runs the exploration of one base point movement by movement.

    lock (optional, re-entrant): held around every use of the explorer and the head.gaze() before it, so that
    observe() may be called from another thread (the node's subscribers) while step() waits on the head or the
    candidates; a gaze() that waits must release it (threading.Condition.wait does). on_target(current,
    target) is called once a movement's target is chosen, before the head moves; warn(text) gets what a user
    should hear about (no candidates at the start, a movement that did not settle, a fixation without candidates).
    second_looks: the SecondLookSource of the module docstring (None: no second looks).
    """

    def __init__(
        self,
        explorer: Explorer,
        head: Head,
        source: CandidateSource,
        params: GazeLoopParams | None = None,
        lock=None,
        on_target: Callable[[tuple[float, float], Fixation], None] | None = None,
        warn: Callable[[str], None] | None = None,
        second_looks: SecondLookSource | None = None,
    ):
        self.second_looks = second_looks
        self.explorer = explorer
        self.head = head
        self.source = source
        self.params = params or GazeLoopParams()
        self._lock = lock if lock is not None else contextlib.nullcontext()
        self._on_target = on_target or (lambda current, target: None)
        self._warn = warn or (lambda text: None)
        p = self.params
        self.memory = CandidateMemory(p.candidate_memory_s) if p.candidate_memory_s > 0 else None
        self.reset(0.0)

    def reset(self, start_stamp: float) -> None:
        """A new base point from start_stamp on: no fixations, nothing seen, no remembered candidates."""
        with self._lock:
            self.explorer.reset()
            if self.memory is not None:
                self.memory.reset()
            self.start_stamp = float(start_stamp)
            self.start_direction: tuple[float, float] | None = None
            self._started = False
            self._planned: list[tuple[float, float]] = []  # second looks of the round in progress
            self._round = 0
            self._previous_round: list[tuple[float, float]] = []

    def observe(self, candidate_set: CandidateSet) -> CandidateSet:
        """A candidate set arrived: its view counts for coverage, and it is merged into the memory (if any).
        Returns the set the explorer is to see (the memory's tracks with candidate_memory_s > 0)."""
        with self._lock:
            out = candidate_set
            if self.memory is not None:
                out = replace(out, candidates=self.memory.update(out.candidates, out.stamp))
            if all(math.isfinite(a) for a in out.view):
                self.explorer.record_view(out.view)
            return out

    @property
    def done(self) -> bool:
        """The explorer is done and no second look is planned or due."""
        with self._lock:
            if self._round == 0 and not self.explorer.done:
                return False
            if self.second_looks is None or self._at_max():
                return True
            return not self._planned and self._round >= self.params.second_look_rounds

    def _at_max(self) -> bool:
        return len(self.explorer.fixations) >= self.explorer.params.max_movements

    def _second_look(self, current: tuple[float, float]) -> Fixation | None:
        """The next second look, planning a new round when the last one is spent; None when there is none."""
        p = self.params
        if self._at_max():
            return None
        while not self._planned:
            if self.second_looks is None or self._round >= p.second_look_rounds:
                return None
            reported = [tuple(map(float, d)) for d in self.second_looks.pending(len(self.explorer.fixations))]
            radius = math.radians(p.second_look_radius_deg)
            if self._round > 0 and reported:
                prev = np.array(self._previous_round).reshape(-1, 2)
                rep = np.array(reported)
                dist = angular_distance(rep[:, None, 0], rep[:, None, 1], prev[None, :, 0], prev[None, :, 1])
                reported = [d for d, ok in zip(reported, (dist <= radius).any(axis=1), strict=True) if ok]
            self._round += 1
            if not reported:
                self._round = p.second_look_rounds  # nothing left to verify: no further round
                return None
            looks = [reported[k] for k in cover_directions(reported, radius)]
            order, _ = shortest_open_path([current, *looks])
            self._planned = [looks[k - 1] for k in order[1:]]
            self._previous_round = list(self._planned)
        pan, tilt = self._planned.pop(0)
        return Fixation(pan, tilt, "second_look")

    def step(self) -> Movement | None:
        """One movement, or None when the base point is done (nothing is then moved or recorded)."""
        p = self.params
        if not self._started:
            if self.source.first_after(self.start_stamp, p.start_wait_s, nonempty=True) is None:
                self._warn(f"no candidates within {p.start_wait_s:.1f} s of the start")
            self._started = True
        with self._lock:  # the gaze is read under the lock: an interruption cannot slip in before the decision
            current = self.head.gaze()
            latest = self.source.latest()
            if latest is not None:
                self.explorer.update_candidates(latest.candidates)
            if self.start_direction is None:
                self.start_direction = current
            # once second looks have begun the exploration is over, whatever they reveal
            target = self.explorer.next_fixation(current) if self._round == 0 and not self.explorer.done else None
        if target is None:
            target = self._second_look(current)
        if target is None:
            return None
        self._on_target(current, target)
        outcome = self.head.look_at(target.direction)
        ended = self.source.now()
        if not outcome.settled:
            self._warn(
                f"movement to ({math.degrees(target.pan):.1f}, {math.degrees(target.tilt):.1f}) deg ended without "
                f"settling: {outcome.reason or 'not settled'}; fixating where the head is"
            )
        fresh = self.source.first_after(ended + p.dwell_s, p.dwell_s + p.candidate_wait_s)
        with self._lock:
            where = self.head.gaze()
            if fresh is not None:
                self.explorer.update_candidates(fresh.candidates)
            self.explorer.record_fixation(where)
            k = len(self.explorer.fixations) - 1
            recorded = self.explorer.fixations[-1]
        if fresh is None:
            self._warn(f"no candidate set within {p.candidate_wait_s:.1f} s after fixation {k}: fixated without one")
        return Movement(k, target, recorded, ended, outcome.settled, outcome.reason, fresh)

    def run(self, on_movement: Callable[[Movement], None] | None = None) -> list[Movement]:
        """Every movement until the base point is done."""
        movements = []
        while (m := self.step()) is not None:
            movements.append(m)
            if on_movement is not None:
                on_movement(m)
        return movements
