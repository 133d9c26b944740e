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
    wait."""

    start_wait_s: float = 30.0
    timeout_s: float = 900.0
    merge_wait_s: float = 60.0
    recognizer_wait_s: float = 300.0

    def __post_init__(self):
        require_at_least(self, ("start_wait_s", "timeout_s", "merge_wait_s"), strict=True)
        require_at_least(self, ("recognizer_wait_s",))


@dataclass
class MissionIO:
    """What the mission needs from the robot. start(b), stop(): exploration/command's START b and STOP; state():
    the latest exploration/state (an ExplorationState; None before the exploration has reported); merged(): base
    points merged into the current place so far (None before the place model has reported); arrived(b, first): block
    until the robot stands at base point b (False: the mission ends there); explored(b), merged_into(b): told when b
    is done and when it is merged; log(text): progress for the operator; clock(): seconds; shutdown(): True once the
    node is stopping."""

    start: Callable[[int], None]
    stop: Callable[[], None]
    state: Callable[[], Any]
    merged: Callable[[], int | None]
    arrived: Callable[[int, bool], bool]
    explored: Callable[[int], None] = lambda b: None
    merged_into: Callable[[int], None] = lambda b: None
    log: Callable[[str], None] = print
    clock: Callable[[], float] = time.monotonic
    shutdown: Callable[[], bool] = lambda: False
    sleep: Callable[[float], None] = time.sleep


@dataclass
class MissionResult:
    done: list[int] = field(default_factory=list)  # base points explored and merged
    errors: list[str] = field(default_factory=list)


def _wait(io: MissionIO, pred, timeout: float) -> bool:
    deadline = io.clock() + timeout
    while not io.shutdown():
        if pred():
            return True
        if io.clock() >= deadline:
            return False
        io.sleep(0.05)
    return False


def run_mission(io: MissionIO, base_points: Sequence[int], params: MissionParams) -> MissionResult:
    """The mission of the module docstring over base_points, in order; returns what was done."""
    result = MissionResult()
    p = params
    for k, b in enumerate(base_points):
        if not io.arrived(b, k == 0):
            io.log(f"mission ended before base point {b}")
            break
        if io.shutdown():
            break
        before = io.merged() or 0
        io.log(f"base point {b}: exploring")
        io.start(b)
        if not _wait(io, lambda b=b: _started(io.state(), b), p.start_wait_s):
            result.errors.append(f"base point {b}: the exploration did not start")
            io.log(result.errors[-1])
            continue
        restarts: list[float] = []
        if not _wait(io, lambda b=b, r=restarts: _done(io.state(), b) or _restart_if_idle(io, b, r), p.timeout_s):
            io.stop()
            result.errors.append(f"base point {b}: not done within {p.timeout_s:.0f} s")
            io.log(result.errors[-1])
            continue
        io.explored(b)
        state = io.state()
        io.log(
            f"base point {b}: explored ({state.fixations} fixations, {state.reason}); merging it into the place model"
        )
        if not _wait(io, lambda before=before: (io.merged() or 0) > before, p.merge_wait_s):
            result.errors.append(f"base point {b}: not merged into the place model within {p.merge_wait_s:.0f} s")
            io.log(result.errors[-1])
            continue
        result.done.append(int(b))
        io.merged_into(b)
        io.log(f"base point {b}: merged ({io.merged()} base points in the place)")
    return result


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
