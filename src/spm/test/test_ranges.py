"""Nodes with ranges (the depth camera): planar registration across base points, the distance gate, and ranges
carried through tracking, merging and the graph file. Expectations come from the geometry of scripted scenes."""

import math
from collections import Counter

import numpy as np
import pytest

from apes_common.geometry import vector_to_direction
from spm.graph import SceneGraph, closest_upright_pair, combine_ranges, temporary_ssm
from spm.graph_file import read_graph, write_graph
from spm.merge import join_same_label, merge
from spm.params import SpmParams
from spm.registration import match_registered, move_planar, register_by_labels, register_planar
from spm.scene_model import BasePointModel

HEAD_Z = 0.6


def seen_from(points_world, base):
    """Head-frame (direction, range) of world points from a base pose (x, y, yaw rad)."""
    x, y, yaw = base
    d = np.asarray(points_world, dtype=float) - [x, y, HEAD_Z]
    c, s = math.cos(-yaw), math.sin(-yaw)
    local = np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]])
    pan, tilt = vector_to_direction(local)
    return np.column_stack([pan, tilt]), np.linalg.norm(local, axis=1)


def graph_of(points_world, labels, base, with_ranges=True):
    dirs, ranges = seen_from(points_world, base)
    g = temporary_ssm(dirs, labels, np.full(len(labels), 0.9), None, SpmParams(), ranges if with_ranges else None)
    return g


def test_planar_motion_is_recovered_under_noise_and_outliers():
    rng = np.random.default_rng(3)
    world = np.column_stack([rng.uniform(1, 5, 20), rng.uniform(-3, 3, 20), rng.uniform(0, 1.5, 20)])
    spm_dirs, spm_r = seen_from(world, (0.0, 0.0, 0.0))
    ssm_dirs, ssm_r = seen_from(world, (0.4, -0.9, math.radians(35)))
    spm_pts = SceneGraph(spm_dirs, ["x"] * 20, [1] * 20, [Counter(x=1)] * 20, [1] * 20, ranges=spm_r).points
    ssm_pts = SceneGraph(ssm_dirs, ["x"] * 20, [1] * 20, [Counter(x=1)] * 20, [1] * 20, ranges=ssm_r).points
    ssm_pts[:, :2] += rng.normal(0, 0.05, (20, 2))  # 5 cm of depth noise
    pairs = [(k, k) for k in range(16)] + [(16, 2), (17, 9), (18, 0), (19, 5)]  # 20 % wrong matches
    yaw, t = register_planar(ssm_pts, spm_pts, pairs, inlier_m=0.5)
    # the SSM frame is the SPM frame turned by 35 deg and moved to (0.4, -0.9): p_spm = R(35) p_ssm + (0.4, -0.9)
    assert math.degrees(yaw) == pytest.approx(35.0, abs=2.0)
    np.testing.assert_allclose(t, [0.4, -0.9], atol=0.1)


def test_too_few_agreeing_pairs_give_no_planar_motion():
    pts = np.array([[1.0, 0.0, 0.0], [2.0, 1.0, 0.0], [np.nan, np.nan, np.nan]])
    assert register_planar(pts, pts, [(0, 0), (1, 1), (2, 2)], inlier_m=0.5) is None  # 2 known pairs < 3
    assert register_planar(pts, pts, [], inlier_m=0.5) is None


def test_move_planar_moves_points_and_turns_directions_without_range():
    g = SceneGraph(
        [[0.0, 0.0], [0.5, 0.1]], ["a", "b"], [1, 1], [Counter(a=1), Counter(b=1)], [1, 1], ranges=[2.0, np.nan]
    )
    moved = move_planar(g, math.pi / 2, (1.0, 0.0))
    # (2, 0, 0) turned by 90 deg is (0, 2, 0); moved by (1, 0): (1, 2, 0)
    assert moved.ranges[0] == pytest.approx(math.sqrt(5))
    assert moved.pan[0] == pytest.approx(math.atan2(2, 1)) and moved.tilt[0] == pytest.approx(0.0)
    assert moved.pan[1] == pytest.approx(0.5 + math.pi / 2) and moved.tilt[1] == 0.1 and np.isnan(moved.ranges[1])


def two_monitors_scene():
    """From base point A the SPM knows monitor M1 and five anchors; from B (moved 1 m, turned 40 deg) the SSM sees
    the anchors and monitor M2, 1 m beside M1: after one offset of directions M2 lands near M1."""
    anchors = [[4.0, -2.0, 0.5], [3.5, 2.5, 1.0], [5.0, 0.5, 1.6], [2.0, -3.0, 0.2], [1.0, 3.0, 0.8]]
    labels = ["chair", "picture", "window", "bin", "door"]
    m1, m2 = [3.1, 1.35, 0.9], [3.1, 0.35, 0.9]
    spm = graph_of(anchors + [m1], labels + ["monitor"], (0.0, 0.0, 0.0))
    ssm_base = (0.5, -0.9, math.radians(40))
    return spm, anchors, labels, m2, ssm_base


def test_identical_neighbour_is_not_matched_with_ranges_but_is_with_directions_only():
    spm, anchors, labels, m2, base = two_monitors_scene()
    params = SpmParams()
    ssm = graph_of(anchors + [m2], labels + ["monitor"], base)
    reg = match_registered(ssm, spm, params)
    assert reg.translation is not None
    assert math.degrees(reg.dpan) == pytest.approx(40.0, abs=0.5)
    assert sorted((i, j) for i, j, _ in reg.pairs) == [(k, k) for k in range(5)]  # M2 (5) stays unmatched
    # the moved SSM puts M2 where it is in the SPM frame: 1 m from M1
    assert np.linalg.norm(reg.ssm.points[5] - spm.points[5]) == pytest.approx(1.0, abs=0.01)

    flat = graph_of(anchors + [m2], labels + ["monitor"], base, with_ranges=False)
    spm_flat = graph_of(anchors + [[3.1, 1.35, 0.9]], labels + ["monitor"], (0.0, 0.0, 0.0), with_ranges=False)
    reg_flat = match_registered(flat, spm_flat, params)
    assert reg_flat.translation is None and (5, 5) in {(i, j) for i, j, _ in reg_flat.pairs}  # the wrong match
    off = match_registered(ssm, spm, SpmParams(use_ranges=False))
    assert off.translation is None and (5, 5) in {(i, j) for i, j, _ in off.pairs}


def test_the_same_monitor_is_matched_and_its_range_merged():
    spm, anchors, labels, _, base = two_monitors_scene()
    m1 = [3.1, 1.35, 0.9]
    ssm = graph_of(anchors + [m1], labels + ["monitor"], base)
    reg = match_registered(ssm, spm, SpmParams())
    assert sorted((i, j) for i, j, _ in reg.pairs) == [(k, k) for k in range(6)]
    merged = merge(spm, reg.ssm, reg.pairs)
    np.testing.assert_allclose(merged.ranges, spm.ranges, atol=1e-6)  # the moved SSM's ranges are the SPM's


def test_track_range_is_the_count_weighted_mean_of_known_ranges():
    model = BasePointModel(SpmParams())
    for r in (2.0, math.nan, 2.4, 2.4):  # within the tracking range gate (ratio 1.2 < 1.25)
        model.add(temporary_ssm([[0.1, 0.0]], ["mug"], [0.9], None, SpmParams(), [r]))
    ssm = model.ssm()
    assert len(ssm) == 1 and ssm.counts[0] == 4
    assert ssm.ranges[0] == pytest.approx(6.8 / 3.0)
    model = BasePointModel(SpmParams())
    for _ in range(2):
        model.add(temporary_ssm([[0.1, 0.0]], ["mug"], [0.9], None, SpmParams()))
    assert np.isnan(model.ssm().ranges[0])


def test_combine_ranges_and_the_graph_file_round_trip(tmp_path):
    out = combine_ranges([2.0, np.nan, 1.0, np.nan], [1, 1, 3, 1], [4.0, 5.0, np.nan, np.nan], [3, 1, 1, 1])
    np.testing.assert_allclose(out[:3], [3.5, 5.0, 1.0])
    assert np.isnan(out[3])
    g = SceneGraph(
        [[0.0, 0.0], [0.5, 0.1]], ["a", "b"], [1, 2], [Counter(a=1), Counter(b=2)], [1, 1], ranges=[2.5, np.nan]
    )
    path = write_graph(tmp_path / "g.json", g)
    back, _ = read_graph(path)
    assert back.ranges[0] == 2.5 and np.isnan(back.ranges[1])
    assert "range_m" not in path.read_text().split('"id": 1')[1]  # an unknown range is left out


def test_ranges_must_match_the_nodes():
    with pytest.raises(ValueError, match="ranges"):
        SceneGraph([[0.0, 0.0]], ["a"], [1], [Counter(a=1)], [1.0], ranges=[1.0, 2.0])
    g = SceneGraph([[0.0, 0.0]] * 3, ["a"] * 3, [1] * 3, [Counter(a=1)] * 3, [1.0] * 3, ranges=[-1.0, np.inf, 0.0])
    assert np.isnan(g.ranges).all()  # not a distance: unknown


def _one(pan_deg, label, range_m, params=None):
    return temporary_ssm([[math.radians(pan_deg), 0.0]], [label], [0.9], None, params or SpmParams(), [range_m])


SMALL_BOX = np.array([[math.radians(1.0), math.radians(1.0)]])  # no same-label merge between nodes 3 deg apart


@pytest.mark.parametrize("ratio, tracks", [(1.25, [0, 1, 0, 1]), (0.0, [0, 0, 0, 0])])
def test_one_object_behind_another_keeps_its_own_track_by_range(ratio, tracks):
    # two robots nearly in one direction, 2.0 m and 2.75 m away (ratio 1.375), seen in turns
    params = SpmParams(track_range_ratio=ratio)
    model = BasePointModel(params)
    seen = [model.add(_one(pan, "robot", r, params), SMALL_BOX)[0] for pan, r in [(0, 2.0), (3, 2.75)] * 2]
    assert seen == tracks
    ssm = model.ssm()
    if ratio:
        np.testing.assert_allclose(sorted(ssm.ranges), [2.0, 2.75])
    else:  # the gate off: one track of both, at their mean range
        assert len(ssm) == 1 and ssm.ranges[0] == pytest.approx(2.375)


@pytest.mark.parametrize("range_m, continues", [(2.49, True), (2.5, False), (1.61, True), (1.59, False)])
def test_the_range_gate_refuses_at_the_ratio_either_way(range_m, continues):
    model = BasePointModel(SpmParams())  # track_range_ratio 1.25
    model.add(_one(0, "mug", 2.0))
    assert model.add(_one(1, "mug", range_m)) == [0 if continues else 1]


def test_the_range_gate_needs_both_ranges_and_ranges_in_use():
    model = BasePointModel(SpmParams())
    model.add(_one(0, "mug", math.nan))
    assert model.add(_one(1, "mug", 4.0)) == [0]  # the track has no range yet
    assert model.add(_one(1, "mug", math.nan)) == [0]  # the candidate has none
    assert model.add(_one(1, "mug", 8.0)) == [1]  # the track's range is 4.0 now
    params = SpmParams(use_ranges=False)
    model = BasePointModel(params)
    model.add(_one(0, "mug", 2.0, params))
    assert model.add(_one(1, "mug", 8.0, params)) == [0]  # directions only


@pytest.mark.parametrize("ratio", [1.0, 0.5, -1.0])
def test_a_range_ratio_of_one_or_less_is_refused(ratio):
    with pytest.raises(ValueError):
        SpmParams(track_range_ratio=ratio)


def test_far_move_is_registered_from_labels_and_points_alone():
    # the robot moved 3.5 m and turned 150 deg: every object's direction changed by tens of degrees, so the consensus
    # pan of the directions fails; the labels and points alone give the motion
    rng = np.random.default_rng(5)
    labels = ["chair", "chair", "table", "bin", "plant", "door", "picture", "light", "box", "sofa"]
    world = np.column_stack([rng.uniform(-3, 3, 10), rng.uniform(-3, 3, 10), rng.uniform(0.2, 1.8, 10)])
    base = (3.5, 1.0, math.radians(150))
    spm = graph_of(world, labels, (0.0, 0.0, 0.0))
    ssm = graph_of(world, labels, base)
    found = register_by_labels(ssm, spm, inlier_m=0.5)
    assert found is not None
    yaw, t = found
    # p_spm = R(yaw) p_ssm + t with the SSM's head at the base pose: yaw 150 deg, t = (3.5, 1.0)
    assert math.degrees(yaw) == pytest.approx(150.0, abs=0.5)
    np.testing.assert_allclose(t, [3.5, 1.0], atol=0.02)
    reg = match_registered(ssm, spm, SpmParams())
    assert reg.translation is not None and reg.initial_pairs == []
    assert sorted((i, j) for i, j, _ in reg.pairs) == [(k, k) for k in range(10)]


def test_labels_alone_need_three_agreeing_objects_of_named_labels():
    world = np.array([[2.0, 0.0, 0.5], [0.0, 2.0, 0.5], [-2.0, -1.0, 1.0]])
    spm = graph_of(world, ["chair", "bin", "unknown"], (0.0, 0.0, 0.0))
    ssm = graph_of(world, ["chair", "bin", "unknown"], (1.0, 0.5, 0.3))
    assert register_by_labels(ssm, spm, inlier_m=0.5) is None  # the unknown node is no correspondence: 2 < 3
    named = graph_of(world, ["chair", "bin", "door"], (1.0, 0.5, 0.3))
    spm_named = graph_of(world, ["chair", "bin", "door"], (0.0, 0.0, 0.0))
    assert register_by_labels(named, spm_named, inlier_m=0.5) is not None
    # heights that disagree by more than inlier_m are no correspondence
    lifted = graph_of(world + [0.0, 0.0, 0.8], ["chair", "bin", "door"], (1.0, 0.5, 0.3))
    assert register_by_labels(lifted, spm_named, inlier_m=0.5) is None


def test_one_tall_object_seen_at_two_heights_is_joined_two_chairs_are_not():
    # a plant's pot and leaves 0.6 m one above the other, 2 m away (17 deg apart: not one by direction); two chairs
    # side by side 0.8 m apart stay two
    world = np.array([[2.0, 0.0, 0.0], [2.05, 0.05, 0.6], [0.5, 2.0, 0.0], [-0.3, 2.0, 0.0]])
    g = graph_of(world, ["plant", "plant", "chair", "chair"], (0.0, 0.0, 0.0))
    assert math.degrees(g.directions[1, 1] - g.directions[0, 1]) > 12.5  # not one by direction
    joined, index = join_same_label(g, math.radians(12.5), SpmParams(), upright_m=0.5)
    assert list(joined.labels) == ["plant", "chair", "chair"]
    assert index.tolist() == [0, 0, 1, 2]
    alone, _ = join_same_label(g, math.radians(12.5), SpmParams())
    assert len(alone) == 4  # without upright_m the rule is the directions' alone
    assert closest_upright_pair(g.points, g.labels, 0.5) == (0, 1)
    assert closest_upright_pair(g.points, ["plant", "bin", "chair", "chair"], 0.5) is None
