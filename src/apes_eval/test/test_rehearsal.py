"""The rehearsal's scripted operator (apes_eval.rehearsal): when it gives the go, and what it counts."""

from apes_eval.rehearsal import GO_REPEAT_S, ScriptedOperator


def test_the_go_follows_each_merge_and_is_repeated_until_the_exploration_starts():
    op = ScriptedOperator([0, 2, 1])
    op.merged(3, now=0.0)  # the stored place already holds 3 base points: the count starts there
    op.started(0)  # the first base point: where the robot stands at launch
    assert op.go(10.0) is None and op.explored_without_go == 0
    op.merged(4, now=11.0)
    assert op.go(10.5) is None  # not before its time
    assert op.go(11.0) == 2
    assert op.go(11.0 + GO_REPEAT_S / 2) is None
    assert op.go(11.0 + GO_REPEAT_S) == 2  # place_mission was not waiting yet: sent again
    op.started(2)
    assert op.go(100.0) is None  # started: no more gos for it
    op.merged(5, now=101.0)
    assert op.go(101.0) == 1
    op.started(1)
    assert not op.finished
    op.merged(6, now=120.0)
    assert op.finished and op.go(200.0) is None
    s = op.summary(place_mission_starts=1, wall_s=12.34)
    assert s["base_points_merged"] == 3 and s["gos"] == [2, 1] and s["explored_without_go"] == 0
    assert s["explorations_started"] == [0, 2, 1] and s["place_mission_starts"] == 1 and s["wall_s"] == 12.3


def test_an_exploration_without_the_operators_go_is_counted_once_per_base_point():
    op = ScriptedOperator([0, 1, 2])
    op.merged(0, now=0.0)
    op.started(0)
    op.started(0)  # the same base point started again (an exploration that respawned): not a new one
    op.started(1)  # no go was given for 1: a respawned mission explored it by itself
    op.started(1)
    assert op.explored_without_go == 1
    op.started(2)
    assert op.explored_without_go == 2
    op2 = ScriptedOperator([5, 6])
    op2.started(6)  # not the base point the robot stands at
    assert op2.explored_without_go == 1
