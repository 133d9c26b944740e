"""The robot's mission over base points with a scripted exploration and place model (spm.mission)."""

import dataclasses
from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from spm.database import PlaceDatabase
from spm.graph import SceneGraph
from spm.mission import MissionIO, MissionLedger, MissionParams, plan_mission, run_mission


def _state_type():
    """attentive_robot/ExplorationState as its .msg file defines it (fields and constants), without the catkin
    workspace: the mission reads the fields and constants of whatever message it is given."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    name = "attentive_robot/msg/ExplorationState"
    msg = Path(__file__).resolve().parents[2] / "attentive_robot" / "msg" / "ExplorationState.msg"
    ts.register(get_types_from_msg(msg.read_text(), name))
    return ts.types[name], ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]


ExplorationState, Header, Time = _state_type()


def state(kind, b, fixations=0, reason=""):
    header = Header(seq=0, stamp=Time(sec=0, nanosec=0), frame_id="")
    return ExplorationState(header=header, state=kind, base_point=b, fixations=fixations, reason=reason)


IDLE = state(ExplorationState.IDLE, 0)


class FakeRobot:
    """An exploration that is done 3 ticks after START b, and a place model that merges 2 ticks after that.
    commands: ("start", b) and ("stop",) as the mission gave them."""

    def __init__(self, skip_merge=(), never_done=(), start_after=0.0, on_merge=lambda b: None):
        self.on_merge = on_merge
        self.t = 0.0
        self.state = IDLE
        self.start_after = start_after
        self.count = 0
        self.commands, self.logs, self.arrivals = [], [], []
        self.skip_merge, self.never_done = set(skip_merge), set(never_done)
        self.started = None

    def tick(self, dt):
        self.t += dt
        if self.started is not None:
            b, t0 = self.started
            if self.t - t0 >= self.start_after and self.state.state == ExplorationState.IDLE:
                self.state = state(ExplorationState.EXPLORING, b)
            done = self.state.state == ExplorationState.DONE
            if b not in self.never_done and self.t - t0 >= self.start_after + 0.15 and not done:
                self.state = state(ExplorationState.DONE, b, 7, "max_movements")
            if done and self.t - t0 >= self.start_after + 0.25 and b not in self.skip_merge:
                self.count += 1
                self.started = None
                self.on_merge(b)

    def io(self, operator=lambda b: True):
        def start(b):
            self.commands.append(("start", b))
            self.started = (b, self.t)
            self.state = IDLE if self.start_after > 0 else state(ExplorationState.EXPLORING, b)

        def stop():
            self.commands.append(("stop",))
            self.started, self.state = None, IDLE

        def arrived(b, first):
            self.arrivals.append((b, first))
            return first or operator(b)

        return MissionIO(
            start=start,
            stop=stop,
            state=lambda: self.state,
            merged=lambda: self.count,
            arrived=arrived,
            log=self.logs.append,
            clock=lambda: self.t,
            sleep=self.tick,
        )


def test_every_base_point_is_explored_and_merged_in_order_and_the_operator_asked_between():
    robot = FakeRobot()
    result = run_mission(robot.io(), [0, 2, 1], MissionParams())
    assert result.done == [0, 2, 1] and result.errors == []
    assert robot.commands == [("start", 0), ("start", 2), ("start", 1)]
    assert robot.arrivals == [(0, True), (2, False), (1, False)]
    assert robot.count == 3
    assert "base point 2: explored (7 fixations, max_movements); merging it into the place model" in robot.logs


def test_the_done_state_of_another_base_point_does_not_end_this_one():
    robot = FakeRobot(never_done={1})
    io = robot.io()
    state_of = io.state

    def stale_done():  # base point 0's DONE stays latched while base point 1 explores
        s = state_of()
        return state(ExplorationState.DONE, 0, 7) if s.state == ExplorationState.EXPLORING else s

    io.state = stale_done
    result = run_mission(io, [0, 1], MissionParams(timeout_s=1.0))
    assert result.done == [0] and result.errors == ["base point 1: the exploration did not start"]


def test_a_base_point_not_merged_is_reported_and_the_mission_goes_on():
    robot = FakeRobot(skip_merge={2})
    result = run_mission(robot.io(), [0, 2, 1], MissionParams(merge_wait_s=1.0))
    assert result.done == [0, 1]
    assert result.errors == ["base point 2: not merged into the place model within 1 s"]  # explored twice, once said
    assert robot.commands.count(("start", 2)) == 2


def test_a_base_point_whose_merge_was_lost_is_explored_again_once():
    robot = FakeRobot(skip_merge={2})
    io = robot.io()
    start = io.start

    def start_and_mend(b):  # the place model crashed with base point 2's fixations: the second exploration merges
        if robot.commands.count(("start", 2)) == 1 and b == 2:
            robot.skip_merge.discard(2)
        start(b)

    io.start = start_and_mend
    result = run_mission(io, [0, 2, 1], MissionParams(merge_wait_s=1.0))
    assert result.done == [0, 2, 1] and result.errors == []
    assert robot.commands.count(("start", 2)) == 2 and robot.count == 3
    assert "base point 2: not merged into the place model within 1 s; exploring it again" in robot.logs
    # explore_again 0: reported at once, explored once
    never = FakeRobot(skip_merge={2})
    result = run_mission(never.io(), [0, 2], MissionParams(merge_wait_s=1.0, explore_again=0))
    assert result.errors == ["base point 2: not merged into the place model within 1 s"]
    assert never.commands.count(("start", 2)) == 1


def test_a_base_point_not_done_is_stopped_and_the_operator_can_end_the_mission():
    robot = FakeRobot(never_done={0})
    result = run_mission(robot.io(operator=lambda b: False), [0, 1], MissionParams(timeout_s=2.0))
    assert result.done == [] and result.errors == ["base point 0: not done within 2 s"]
    assert robot.commands == [("start", 0), ("stop",)]
    assert robot.logs[-1] == "mission ended before base point 1"


def test_an_exploration_that_respawns_mid_base_point_is_started_again():
    robot = FakeRobot()
    io = robot.io()
    state = io.state
    crashed = []

    def state_after_crash():
        # 0.1 s into base point 1 the exploration node dies and comes back idle
        started = robot.started
        if started and started[0] == 1 and robot.t - started[1] >= 0.1 and not crashed:
            crashed.append(robot.t)
            robot.state, robot.started = IDLE, None
        return state()

    io.state = state_after_crash
    result = run_mission(io, [0, 1], MissionParams())
    assert result.done == [0, 1] and result.errors == []
    assert robot.commands == [("start", 0), ("start", 1), ("start", 1)]
    assert any("starting the base point again" in line for line in robot.logs)


def test_an_exploration_that_does_not_start_within_start_wait_s_is_reported():
    slow = FakeRobot(start_after=2.0)  # the exploration reports EXPLORING 2 s after the command
    result = run_mission(slow.io(), [0, 1], MissionParams(start_wait_s=1.0))
    assert result.done == []
    assert result.errors == [f"base point {b}: the exploration did not start" for b in (0, 1)]
    patient = FakeRobot(start_after=2.0)
    assert run_mission(patient.io(), [0, 1], MissionParams(start_wait_s=3.0)).done == [0, 1]


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(MissionParams)])
def test_a_negative_wait_is_refused(name):
    with pytest.raises(ValueError, match=name):
        MissionParams(**{name: -1.0})


# ---------------------------------------------------------------- the operator's flow over a stored mission
PLACE = "lab"
ONE_NODE = SceneGraph([[0.1, 0.0]], ["chair"], [1], [{"chair": 1}], [0.9])


class StoredRobot(FakeRobot):
    """FakeRobot whose place model saves each merge in a place database with its base point id, as the spm node
    does; the operator answers from a script of answers (True: go, False: q) and each question is logged."""

    def __init__(self, db, answers=(), **kw):
        super().__init__(on_merge=lambda b: db.save(PLACE, ONE_NODE, base_point=b), **kw)
        self.answers = list(answers)

    def operator(self, b):
        return self.answers.pop(0) if self.answers else False


def run_node(db, base_points, robot, stop_when=lambda robot: False):
    """One start of the place_mission node: plan with the stored mission, run, record its end. stop_when(robot):
    a shutdown (Ctrl-C, a crash) at that moment."""
    ledger = MissionLedger(db, PLACE)
    plan = ledger.begin(base_points)
    if plan.over:
        return plan, None
    io = robot.io(operator=robot.operator)
    io.shutdown = lambda: stop_when(robot)
    io.went = ledger.went
    result = run_mission(io, plan.todo, MissionParams(), here=plan.here)
    ledger.end(result, stopped=stop_when(robot))
    return plan, result


@pytest.fixture
def db(tmp_path):
    with PlaceDatabase(tmp_path / "places.db") as database:
        yield database


def test_a_finished_mission_is_not_started_again_by_a_respawn(db):
    robot = StoredRobot(db, answers=[True])
    plan, result = run_node(db, [0, 1], robot)
    assert plan.new and plan.here and result.done == [0, 1]
    assert db.mission(PLACE)["status"] == "finished" and db.merged_base_points(PLACE) == [0, 1]
    again = StoredRobot(db, answers=[True, True])
    plan, result = run_node(db, [0, 1], again)
    assert plan.over == "finished" and result is None
    assert again.commands == [] and again.arrivals == []  # nothing explored, nobody asked


def test_q_ends_the_mission_for_good(db):
    robot = StoredRobot(db, answers=[False])
    plan, result = run_node(db, [0, 1, 2], robot)
    assert result.done == [0] and result.ended
    assert robot.arrivals == [(0, True), (1, False)]
    assert db.mission(PLACE)["status"] == "ended"
    again = StoredRobot(db, answers=[True, True])
    plan, _ = run_node(db, [0, 1, 2], again)
    assert plan.over == "ended" and again.commands == []


def test_a_respawn_mid_base_point_resumes_it_without_a_new_go(db):
    robot = StoredRobot(db, answers=[True])
    # the node dies while base point 1 explores (the operator gave its go)
    plan, result = run_node(db, [0, 1, 2], robot, stop_when=lambda r: r.started is not None and r.started[0] == 1)
    assert result.done == [0] and not result.ended
    assert db.mission(PLACE)["status"] == "running" and db.mission(PLACE)["arrived_at"] == 1
    again = StoredRobot(db, answers=[True])
    plan, result = run_node(db, [0, 1, 2], again)
    assert plan.resumed and plan.todo == (1, 2) and plan.here
    assert again.arrivals == [(1, True), (2, False)]  # 1 without a go (the robot is there), 2 asked for
    assert result.done == [1, 2] and db.merged_base_points(PLACE) == [0, 1, 2]
    assert db.mission(PLACE)["status"] == "finished"


def test_a_respawn_while_waiting_for_the_go_asks_for_it_again(db):
    robot = StoredRobot(db, answers=[])  # the node dies while it waits for the operator at base point 1
    stop = lambda r: r.arrivals[-1:] == [(1, False)]  # noqa: E731
    plan, result = run_node(db, [0, 1], robot, stop_when=stop)
    assert result.done == [0] and not result.ended and db.mission(PLACE)["status"] == "running"
    again = StoredRobot(db, answers=[True])
    plan, result = run_node(db, [0, 1], again)
    assert plan.resumed and plan.todo == (1,) and not plan.here
    assert again.arrivals == [(1, False)] and result.done == [1]


def test_new_ids_continue_a_stored_place(db):
    run_node(db, [0, 1], StoredRobot(db, answers=[True]))
    robot = StoredRobot(db, answers=[True])
    plan, result = run_node(db, [2, 3], robot)
    assert plan.new and plan.todo == (2, 3) and plan.here
    assert robot.commands == [("start", 2), ("start", 3)] and result.done == [2, 3]
    assert db.merged_base_points(PLACE) == [0, 1, 2, 3]
    assert len(db.load(PLACE)) == 1 and db.places()[0]["scene_models"] == 4


def test_base_points_merged_already_are_skipped_and_the_robot_stands_at_the_first_of_the_list():
    stored = {"base_points": [1], "arrived_at": 1, "status": "finished"}
    plan = plan_mission([0, 1, 2], merged=[1], stored=stored)
    assert plan.new and plan.todo == (0, 2) and plan.here
    plan = plan_mission([1, 2], merged=[1], stored=stored)  # it stands at 1, merged: 2 needs the operator's go
    assert plan.todo == (2,) and not plan.here
    plan = plan_mission([1], merged=[1], stored=None)
    assert plan.todo == () and plan.over == "finished"


def test_a_shutdown_mid_base_point_says_stopped_and_ends_the_mission():
    robot = FakeRobot(never_done={0})
    io = robot.io()
    io.shutdown = lambda: robot.t >= 0.5  # Ctrl-C half a second into base point 0, whose exploration never ends
    result = run_mission(io, [0, 1], MissionParams(timeout_s=900.0))
    assert result.done == [] and result.errors == ["base point 0: stopped before it was done (shutdown)"]
    assert robot.t < 1.0  # not the 900 s of the time-out
    assert robot.commands == [("start", 0)] and not any("not done within" in line for line in robot.logs)
    assert robot.arrivals == [(0, True)]  # base point 1 is never asked for
