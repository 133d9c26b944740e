"""The mission over the base points of a place on the robot (thesis ch. 3: explore, build the SSM, merge it into the
SPM, store it, go to the next base point), without ROS: the place_mission node gives it its I/O.

Per base point b: wait until the robot stands there (`arrived(b, first)`: on the robot the first is where it stands
at launch and the operator moves the base to the later ones; in simulation the simulator moves it), start the
exploration of b, wait until the exploration state says b is done (`explored(b)`), then until the place model has
merged it (its count of merged base points grew; `merged_into(b)`), then the next. The robot's place_mission node and
the simulated demo mission both run it, with MissionParams. An exploration that reports IDLE while a base point is
under way (its node respawned) is started on it again. A base point that does not finish or is not merged in time is
reported and the mission goes on with the next: what was stored stays stored (the spm node saves each merge in one
transaction).

The exploration state is the latest attentive_robot/ExplorationState message, read by its fields and compared with
its own constants (IDLE, EXPLORING, DONE), so this module imports no message class.

The operator's mission is stored (:class:`MissionLedger`, in the place database beside the place), so that a node
that respawns, a relaunch and a later mission over the same place each do the right thing (:func:`plan_mission`):
- base points are known by id: those already merged into the place are never explored again, so a stored place is
  continued with new ids (``base_points: [2, 3]`` after ``[0, 1]``);
- a mission ends once: finished (every base point tried) or ended by the operator (``q``). A node started again over
  the same base points finds it over and explores nothing; a launch with other base points starts a new mission;
- no base point is explored without the operator's go, except the one the robot stands at: at a new mission the
  first base point of the list, after a respawn the base point the operator last sent it to, if not yet merged.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from apes_common.params import require_at_least


@dataclass(frozen=True)
class MissionParams:
    """The mission's waits, s, for place_mission and demo_mission alike. start_wait_s: a base point whose
    exploration has not started by then is reported; timeout_s: a base point not done by then is stopped and
    reported; merge_wait_s: how long the place model may take to merge a done base point; recognizer_wait_s: how long
    the node waits at the start for the recogniser to serve recognize_image (its model loaded; the first load on a
    machine exports it to ONNX) before the first base point, whose fixations would otherwise go unlabelled; 0: do not
    wait. explore_again: a done base point the place model did not merge (it lost the base point's fixations when
    it crashed) is explored again this many times before it is reported."""

    start_wait_s: float = 30.0
    timeout_s: float = 900.0
    merge_wait_s: float = 60.0
    recognizer_wait_s: float = 300.0
    explore_again: int = 1

    def __post_init__(self):
        require_at_least(self, ("start_wait_s", "timeout_s", "merge_wait_s"), strict=True)
        require_at_least(self, ("recognizer_wait_s", "explore_again"))


@dataclass
class MissionIO:
    """What the mission needs from the robot. start(b), stop(): exploration/command's START b and STOP; state():
    the latest exploration/state (an ExplorationState; None before the exploration has reported); merged(): base
    points merged into the current place so far (None before the place model has reported); arrived(b, first): block
    until the robot stands at base point b (False: the mission ends there); explored(b), merged_into(b): told when b
    is done and when it is merged; log(text): progress for the operator; went(b): told when the robot stands at b
    and its exploration is about to start (MissionLedger.went); clock(): seconds; shutdown(): True once the node is
    stopping."""

    start: Callable[[int], None]
    stop: Callable[[], None]
    state: Callable[[], Any]
    merged: Callable[[], int | None]
    arrived: Callable[[int, bool], bool]
    explored: Callable[[int], None] = lambda b: None
    merged_into: Callable[[int], None] = lambda b: None
    log: Callable[[str], None] = print
    went: Callable[[int], None] = lambda b: None
    clock: Callable[[], float] = time.monotonic
    shutdown: Callable[[], bool] = lambda: False
    sleep: Callable[[float], None] = time.sleep


@dataclass
class MissionResult:
    done: list[int] = field(default_factory=list)  # base points explored and merged
    errors: list[str] = field(default_factory=list)
    ended: bool = False  # the operator ended the mission before its last base point


def _wait(io: MissionIO, pred, timeout: float) -> bool:
    deadline = io.clock() + timeout
    while not io.shutdown():
        if pred():
            return True
        if io.clock() >= deadline:
            return False
        io.sleep(0.05)
    return False


def run_mission(io: MissionIO, base_points: Sequence[int], params: MissionParams, here: bool = True) -> MissionResult:
    """The mission of the module docstring over base_points, in order; returns what was done. here: the robot
    stands at the first of them already (arrived(b, first=True)); False: the operator's go is awaited for it too."""
    result = MissionResult()
    p = params
    for k, b in enumerate(base_points):
        if not io.arrived(b, k == 0 and here):
            result.ended = not io.shutdown()
            io.log(f"mission ended before base point {b}")
            break
        if io.shutdown():
            break
        io.went(b)
        error, again = None, p.explore_again
        while True:
            error = _explore_and_merge(io, b, p)
            if error != _not_merged(p) or again == 0 or io.shutdown():
                break  # merged, or a failure exploring again would not mend
            again -= 1
            io.log(f"base point {b}: {error}; exploring it again")
        if error is not None:
            result.errors.append(f"base point {b}: {error}")
            io.log(result.errors[-1])
            if io.shutdown():
                break
            continue
        result.done.append(int(b))
        io.merged_into(b)
        io.log(f"base point {b}: merged ({io.merged()} base points in the place)")
    return result


STOPPED = "stopped before it was done (shutdown)"


def _explore_and_merge(io: MissionIO, b: int, p: MissionParams) -> str | None:
    """Explore base point b and wait for its merge; None when merged, else what went wrong."""
    before = io.merged() or 0
    io.log(f"base point {b}: exploring")
    io.start(b)
    if not _wait(io, lambda: _started(io.state(), b), p.start_wait_s):
        return STOPPED if io.shutdown() else "the exploration did not start"
    restarts: list[float] = []
    if not _wait(io, lambda: _done(io.state(), b) or _restart_if_idle(io, b, restarts), p.timeout_s):
        if io.shutdown():  # Ctrl-C: every node stops anyway
            return STOPPED
        io.stop()
        return f"not done within {p.timeout_s:.0f} s"
    io.explored(b)
    state = io.state()
    io.log(f"base point {b}: explored ({state.fixations} fixations, {state.reason}); merging it into the place model")
    if not _wait(io, lambda: (io.merged() or 0) > before, p.merge_wait_s):
        return STOPPED if io.shutdown() else _not_merged(p)
    return None


def _not_merged(p: MissionParams) -> str:
    return f"not merged into the place model within {p.merge_wait_s:.0f} s"


RESTART_AFTER_S = 5.0  # an idle exploration is commanded again at most this often (it takes a moment to start)


def _restart_if_idle(io: MissionIO, b: int, restarts: list[float]) -> bool:
    """An exploration node that respawned mid-base-point reports idle: command the base point again (what the
    place model got from its earlier fixations stays in the base point's SSM), at most every RESTART_AFTER_S.
    Never ends the wait itself."""
    state = io.state()
    idle = state is not None and state.state == state.IDLE
    if idle and (not restarts or io.clock() - restarts[-1] >= RESTART_AFTER_S):
        restarts.append(io.clock())
        io.log(f"base point {b}: the exploration restarted; starting the base point again")
        io.start(b)
    return False


def _started(state, b: int) -> bool:
    """The exploration of b is under way or already done."""
    return state is not None and state.base_point == b and state.state in (state.EXPLORING, state.DONE)


def _done(state, b: int) -> bool:
    return state is not None and state.base_point == b and state.state == state.DONE


OVER = ("finished", "ended")  # the stored statuses of a mission that is over (spm.database.MISSION_STATUSES)


@dataclass(frozen=True)
class MissionPlan:
    """What a mission over base_points does now (plan_mission). todo: the base points to explore, in order; here:
    the robot stands at todo[0] with no go needed; over: "finished" or "ended" when there is nothing to explore (a
    mission over the same base points is over, or every one is merged); new: a mission to record (none over these
    base points was stored); resumed: an unfinished stored mission over the same base points goes on."""

    todo: tuple[int, ...]
    here: bool
    over: str | None = None
    new: bool = False
    resumed: bool = False


def plan_mission(base_points: Sequence[int], merged: Sequence[int], stored: dict | None) -> MissionPlan:
    """The plan of a mission over base_points (module docstring) given the ids already merged into the place and
    the stored mission of the place (PlaceDatabase.mission: base_points, arrived_at, status; None: none)."""
    plan = [int(b) for b in base_points]
    done = {int(b) for b in merged}
    todo = tuple(b for b in plan if b not in done)
    left = None if todo else "finished"
    same = stored is not None and [int(b) for b in stored["base_points"]] == plan
    if same and stored["status"] in OVER:
        return MissionPlan((), False, over=stored["status"])
    if same:
        arrived = stored.get("arrived_at")
        here = bool(todo) and todo[0] == (plan[0] if arrived is None else int(arrived))
        return MissionPlan(todo, here, left, resumed=True)
    return MissionPlan(todo, bool(todo) and todo[0] == plan[0], left, new=True)


class MissionLedger:
    """The stored mission of one place in the place database (spm.database.PlaceDatabase: mission, set_mission,
    merged_base_points). begin() plans and records it; went(b) records each base point the robot was sent to;
    end() records how it ended."""

    def __init__(self, db, place: str):
        self.db, self.place = db, place

    def begin(self, base_points: Sequence[int]) -> MissionPlan:
        plan = plan_mission(base_points, self.db.merged_base_points(self.place), self.db.mission(self.place))
        if plan.new:
            self.db.set_mission(self.place, list(base_points), status=plan.over or "running", new=True)
        elif plan.resumed and plan.over:  # every base point merged, the end not recorded (stopped just before)
            self.db.set_mission(self.place, status=plan.over)
        return plan

    def went(self, b: int) -> None:
        self.db.set_mission(self.place, arrived_at=int(b))

    def end(self, result: MissionResult, stopped: bool) -> str | None:
        """Record the end of a run: "ended" by the operator, "finished" when it ran to its end; None when it was
        stopped (a shutdown, Ctrl-C): it stays running, and the next start resumes it. Returns what was recorded."""
        status = "ended" if result.ended else None if stopped else "finished"
        if status is not None:
            self.db.set_mission(self.place, status=status)
        return status
