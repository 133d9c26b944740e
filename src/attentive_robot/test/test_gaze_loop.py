"""The gaze loop with fake head and candidate interfaces: scripted streams, a head that never settles, interruptions."""

import math

import numpy as np
import pytest

from attentive_robot.exploration.apf import Candidates
from attentive_robot.exploration.explorer import Explorer, ExplorerParams
from attentive_robot.exploration.gaze_loop import (
    CandidateSet,
    GazeLoop,
    GazeLoopParams,
    HeadOutcome,
    cover_directions,
)

R = math.radians
FRAME_DT = 0.1
MOVE_S = 0.8  # every movement of the fake head takes this long


class FakeRobot:
    """A clock, a head that jumps to its goal (or halfway, when it cannot settle) in MOVE_S, and a camera whose
    frames every FRAME_DT carry script(t, fixations) -> [(id, pan_deg, tilt_deg)]: the candidates in that frame."""

    def __init__(self, script, settles=True):
        self.script = script
        self.settles = settles
        self.t = 0.0
        self.position = (0.0, 0.0)
        self.loop = None
        self.frames = []
        self.looks = []
        self.waits = []  # (stamp, timeout, nonempty) of every first_after
        self.interrupt_next_look = False

    def frame(self):
        rows = self.script(self.t, len(self.loop.explorer.fixations))
        d = np.radians([(p, t) for _, p, t in rows]).reshape(-1, 2)
        cands = Candidates(d, np.full(len(rows), R(3.0)), np.full(len(rows), 0.01), [i for i, _, _ in rows])
        s = self.loop.observe(CandidateSet(round(self.t, 6), self.position, cands, origin=len(self.frames)))
        self.frames.append(s)

    def advance(self, seconds):
        end = self.t + seconds
        while self.t < end - 1e-9:
            self.t = round(self.t + FRAME_DT, 6)
            self.frame()

    # CandidateSource
    def now(self):
        return self.t

    def latest(self):
        return self.frames[-1] if self.frames else None

    def first_after(self, stamp, timeout, nonempty=False):
        self.waits.append((stamp, timeout, nonempty))
        deadline = self.t + timeout
        while True:
            s = self.latest()
            if s is not None and s.stamp >= stamp - 1e-9 and (len(s.candidates) or not nonempty):
                return s
            if self.t >= deadline - 1e-9:
                return None
            self.advance(FRAME_DT)

    # Head
    def gaze(self):
        return self.position

    def look_at(self, direction):
        self.looks.append(direction)
        if self.interrupt_next_look:
            self.interrupt_next_look = False
            raise InterruptedError("paused")
        goal = direction if self.settles else tuple((a + b) / 2 for a, b in zip(self.position, direction, strict=True))
        self.advance(MOVE_S / 2)
        self.position = goal
        self.advance(MOVE_S / 2)
        return HeadOutcome(True) if self.settles else HeadOutcome(False, "timeout")


def make_loop(script, settles=True, warnings=None, **params):
    robot = FakeRobot(script, settles)
    explorer = Explorer(ExplorerParams.thesis(max_movements=3))
    loop = GazeLoop(
        explorer, robot, robot, GazeLoopParams(**params), warn=None if warnings is None else warnings.append
    )
    robot.loop = loop
    robot.frame()  # the first frame, at t = 0
    return loop, robot


# Three candidates, more than 25 deg from each other and from the start. The camera shows candidate j from
# t = 1.0 + 1.3 j s on (the earlier ones stay in view): movement j, which takes 0.8 s of head motion and 0.5 s of
# dwell, starts at exactly that time, so each decision sees one uninhibited candidate.
SHOWN = [(11, 40.0, 0.0), (12, -30.0, 10.0), (13, 10.0, -35.0)]


def one_more_per_fixation(t, k):
    return [c for j, c in enumerate(SHOWN) if t >= 1.0 + 1.3 * j - 1e-9]


def test_a_scripted_stream_gives_the_fixations_computed_by_hand():
    warnings = []
    loop, robot = make_loop(one_more_per_fixation, warnings=warnings)
    movements = loop.run()
    # One uninhibited candidate at each decision: the APF of one disc peaks at its centre, so the ascent ends there.
    assert [m.index for m in movements] == [0, 1, 2]
    for m, (cid, pan, tilt) in zip(movements, SHOWN, strict=True):
        assert m.target.source == "apf" and m.target.uninhibited_ids == (cid,)
        assert m.direction == pytest.approx((R(pan), R(tilt)), abs=R(0.1))
        assert m.settled and m.reason == ""
    # Timing, by hand: no candidate before 1.0 s, so the start waits until then (start_wait_s 3 s, non-empty).
    assert robot.waits[0] == (0.0, 3.0, True)
    # Movement k starts at 1.0 + k * (0.8 + 0.5): it ends 0.8 s later, and the fixation's set is the first frame at
    # or after end + dwell_s (0.5).
    ends = [1.0 + MOVE_S + k * (MOVE_S + 0.5) for k in range(3)]
    assert [m.stamp for m in movements] == pytest.approx(ends)
    assert [m.candidates.stamp for m in movements] == pytest.approx([e + 0.5 for e in ends])
    assert [w[0] for w in robot.waits[1:]] == pytest.approx([e + 0.5 for e in ends])
    assert all(w[1:] == (0.5 + 2.0, False) for w in robot.waits[1:])  # dwell + candidate_wait_s, any set
    # The fixation's set is what the camera saw then: fixation k's, at 1.0 + 1.3 (k + 1) s, shows the next one.
    assert [sorted(m.candidates.candidates.ids) for m in movements] == [[11, 12], [11, 12, 13], [11, 12, 13]]
    assert loop.done and loop.step() is None and warnings == []
    assert loop.start_direction == (0.0, 0.0)
    assert len(robot.looks) == 3  # a done base point moves nothing


def test_a_head_that_never_settles_gives_fixations_where_it_stopped_with_the_reason():
    warnings = []
    loop, robot = make_loop(lambda t, k: SHOWN[:1], settles=False, warnings=warnings)
    m = loop.step()
    assert not m.settled and m.reason == "timeout"
    halfway = (R(40.0) / 2, 0.0)
    assert m.direction == pytest.approx(halfway) and m.target.direction == pytest.approx((R(40.0), 0.0), abs=R(0.1))
    assert loop.explorer.fixations == [pytest.approx(halfway)]
    assert len(warnings) == 1 and "without settling: timeout" in warnings[0]
    # From where it stopped, 20 deg from the candidate (inside epsilon 25): the candidate is inhibited now.
    assert loop.explorer.inhibited_ids == [11]


def test_no_candidates_are_warned_about_and_the_loop_goes_on():
    warnings = []
    loop, robot = make_loop(lambda t, k: [], warnings=warnings, start_wait_s=0.3, candidate_wait_s=0.2, dwell_s=0.0)
    m = loop.step()
    assert m.target.source == "coverage" and m.candidates is not None and len(m.candidates.candidates) == 0
    assert warnings == ["no candidates within 0.3 s of the start"]
    assert robot.waits[0] == (0.0, 0.3, True) and robot.t == pytest.approx(0.3 + MOVE_S)


def test_an_interrupted_movement_records_nothing_and_the_next_step_starts_over():
    loop, robot = make_loop(one_more_per_fixation)
    robot.interrupt_next_look = True
    with pytest.raises(InterruptedError):
        loop.step()
    assert loop.explorer.fixations == []
    m = loop.step()
    assert m.index == 0 and m.direction == pytest.approx((R(40.0), 0.0), abs=R(0.1))


def test_observe_counts_views_for_coverage_and_feeds_the_memory():
    loop, robot = make_loop(lambda t, k: SHOWN[:1], candidate_memory_s=1.0)
    assert loop.explorer.coverage.fraction > 0  # the first frame's view
    seen = loop.explorer.coverage.fraction
    robot.position = (R(-60.0), R(-40.0))
    robot.frame()
    assert loop.explorer.coverage.fraction > seen
    # With a memory, a set without candidate 11 still carries it until it is older than 1 s.
    empty = Candidates.empty()
    out = loop.observe(CandidateSet(0.5, (math.nan, math.nan), empty))
    assert list(out.candidates.ids) == [11]
    assert list(loop.observe(CandidateSet(1.2, (math.nan, math.nan), empty)).candidates.ids) == []
    loop.reset(5.0)
    assert loop.start_stamp == 5.0 and loop.explorer.fixations == [] and loop.explorer.coverage.fraction == 0.0


def test_params_are_validated():
    with pytest.raises(ValueError, match="dwell_s"):
        GazeLoopParams(dwell_s=-0.1)
    assert GazeLoopParams(candidate_memory_s=math.inf).candidate_memory_s == math.inf


class DoneAfter(Explorer):
    """An explorer that is done after `after` fixations (or at max_movements)."""

    def __init__(self, after, max_movements=10):
        super().__init__(ExplorerParams.thesis(max_movements=max_movements))
        self.after = after

    @property
    def done(self):
        return len(self.fixations) >= min(self.after, self.params.max_movements)


class Reports:
    """A SecondLookSource that reports the given rounds of directions (degrees) and logs its calls."""

    def __init__(self, *rounds):
        self.rounds = [[(R(p), R(t)) for p, t in r] for r in rounds]
        self.calls = []

    def pending(self, fixations):
        self.calls.append(fixations)
        return self.rounds[len(self.calls) - 1] if len(self.calls) <= len(self.rounds) else []


def second_look_loop(source, after=2, max_movements=10, **params):
    robot = FakeRobot(lambda t, k: SHOWN)
    loop = GazeLoop(DoneAfter(after, max_movements), robot, robot, GazeLoopParams(**params), second_looks=source)
    robot.loop = loop
    robot.frame()
    return loop, robot


def test_second_looks_cover_the_reported_directions_in_rounds():
    # round 1: (50, 0) and (58, 5) are 9.4 deg apart, one look serves both; (-40, 0) needs its own
    # round 2: (57, 2) lies within 20 deg of round 1's look at (50, 0) and (-45, 3) of (-40, 0): looked at again;
    # (0, 60) is new and far from both: not
    source = Reports([(50, 0), (58, 5), (-40, 0)], [(57, 2), (-45, 3), (0, 60)])
    loop, robot = second_look_loop(source)
    movements = loop.run()
    explored, again = movements[:2], movements[2:]
    assert all(m.target.source != "second_look" for m in explored)
    assert [m.target.source for m in again] == ["second_look"] * 4
    assert source.calls == [2, 4]  # each round asks with the fixations taken so far
    looks = [tuple(round(math.degrees(a), 6) for a in m.target.direction) for m in again]
    # round 1 from the gaze after the explorer's last fixation, (10, -35): (50, 0) is 52 deg away and (-40, 0) 60,
    # so the shortest open path visits 50 first
    assert [m.direction for m in explored][-1] == pytest.approx((R(10), R(-35)), abs=R(0.1))
    assert looks[:2] == [(50.0, 0.0), (-40.0, 0.0)]
    # round 2 from (-40, 0): -45 first, then 57
    assert looks[2:] == [(-45.0, 3.0), (57.0, 2.0)]
    assert [m.index for m in movements] == list(range(6)) and len(loop.explorer.fixations) == 6
    assert loop.done and loop.step() is None and len(source.calls) == 2


def test_nothing_reported_ends_the_base_point_and_zero_rounds_never_ask():
    source = Reports([])
    loop, _ = second_look_loop(source)
    assert len(loop.run()) == 2 and source.calls == [2] and loop.done
    source = Reports([(50, 0)])
    loop, _ = second_look_loop(source, second_look_rounds=0)
    assert len(loop.run()) == 2 and source.calls == []


def test_second_looks_stop_at_max_movements():
    source = Reports([(50, 0), (-40, 0), (0, 40)])
    loop, _ = second_look_loop(source, after=2, max_movements=3)
    movements = loop.run()
    assert len(movements) == 3 and movements[2].target.source == "second_look" and loop.done


def test_cover_directions_by_hand():
    pts = [(R(0), 0.0), (R(15), 0.0), (R(30), 0.0), (R(100), 0.0)]
    # 15 deg covers its two neighbours: it is chosen first (3 covered), then 100 alone
    assert cover_directions(pts, R(16)) == [1, 3]
    assert cover_directions(pts, R(1)) == [0, 1, 2, 3]
    assert cover_directions([], R(10)) == []
