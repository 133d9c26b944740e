"""The robot's mission over base points with a scripted exploration and place model (spm.mission)."""

from spm.mission import MissionIO, run_mission


class FakeRobot:
    """An exploration that is done 3 ticks after "start b", and a place model that merges 2 ticks after that."""

    def __init__(self, skip_merge=(), never_done=()):
        self.t = 0.0
        self.text = "idle base_point=0 fixations=0"
        self.count = 0
        self.commands, self.logs, self.arrivals = [], [], []
        self.skip_merge, self.never_done = set(skip_merge), set(never_done)
        self.started = None

    def tick(self, dt):
        self.t += dt
        if self.started is not None:
            b, t0 = self.started
            if b not in self.never_done and self.t - t0 >= 0.15 and not self.text.startswith("done"):
                self.text = f"done base_point={b} fixations=7"
            if self.text.startswith("done") and self.t - t0 >= 0.25 and b not in self.skip_merge:
                self.count += 1
                self.started = None

    def io(self, operator=lambda b: True):
        def command(text):
            self.commands.append(text)
            if text.startswith("start"):
                b = int(text.split()[1])
                self.started = (b, self.t)
                self.text = f"exploring base_point={b} fixations=0"

        def arrived(b, first):
            self.arrivals.append((b, first))
            return first or operator(b)

        return MissionIO(
            command=command,
            state=lambda: self.text,
            merged=lambda: self.count,
            arrived=arrived,
            log=self.logs.append,
            clock=lambda: self.t,
            sleep=self.tick,
        )


def test_every_base_point_is_explored_and_merged_in_order_and_the_operator_asked_between():
    robot = FakeRobot()
    result = run_mission(robot.io(), [0, 2, 1])
    assert result.done == [0, 2, 1] and result.errors == []
    assert robot.commands == ["start 0", "start 2", "start 1"]
    assert robot.arrivals == [(0, True), (2, False), (1, False)]
    assert robot.count == 3


def test_a_base_point_not_merged_is_reported_and_the_mission_goes_on():
    robot = FakeRobot(skip_merge={2})
    result = run_mission(robot.io(), [0, 2, 1], merge_wait_s=1.0)
    assert result.done == [0, 1]
    assert result.errors == ["base point 2: not merged into the place model within 1 s"]


def test_a_base_point_not_done_is_stopped_and_the_operator_can_end_the_mission():
    robot = FakeRobot(never_done={0})
    result = run_mission(robot.io(operator=lambda b: False), [0, 1], timeout_s=2.0)
    assert result.done == [] and result.errors == ["base point 0: not done within 2 s"]
    assert robot.commands == ["start 0", "stop"]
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
            robot.text, robot.started = "idle base_point=0 fixations=0", None
        return state()

    io.state = state_after_crash
    result = run_mission(io, [0, 1])
    assert result.done == [0, 1] and result.errors == []
    assert robot.commands == ["start 0", "start 1", "start 1"]
    assert any("starting the base point again" in line for line in robot.logs)
