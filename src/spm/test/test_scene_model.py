"""The SSM of a base point: tracking, label coherence, same-label merge, edges (hand-computed cases)."""

import functools
import math
from collections import Counter

import numpy as np
import pytest

from spm.graph import temporary_ssm
from spm.params import SpmParams
from spm.scene_model import BasePointModel, candidate_extents

D = math.radians


def fixation(nodes, params=None, features=None):
    """A temporary SSM from (pan_deg, label[, probability]) tuples at tilt 0."""
    dirs = np.array([[D(n[0]), 0.0] for n in nodes]).reshape(-1, 2)
    labels = [n[1] for n in nodes]
    probs = [n[2] if len(n) > 2 else 1.0 for n in nodes]
    return temporary_ssm(dirs, labels, probs, features, params or SpmParams())


def run(labels, pan=0.0, **kw):
    """One object at pan (deg) observed once per fixation with the given labels."""
    model = BasePointModel(**kw)
    for lab in labels:
        model.add(fixation([(pan, lab)]))
    return model.ssm()


@pytest.mark.parametrize("tau", [2, 3, 4, 5])
def test_flip_at_observation_tau_minus_one_never_enters(tau):
    p = SpmParams(label_coherence=tau)
    # tau - 1 observations of chair, then a flip: the chair run never reaches tau
    assert len(run(["chair"] * (tau - 1) + ["table"], params=p)) == 0
    # the flip at observation tau - 1 itself (the run of tau - 2 chairs is broken, then tau - 1 chairs again)
    labels = ["chair"] * (tau - 2) + ["table"] + ["chair"] * (tau - 1)
    assert len(run(labels, params=p)) == 0


@pytest.mark.parametrize("tau", [1, 2, 4, 5])
def test_exactly_tau_consecutive_observations_enter(tau):
    g = run(["chair"] * tau, params=SpmParams(label_coherence=tau))
    assert list(g.labels) == ["chair"]
    assert list(g.counts) == [tau]
    assert g.votes == [Counter(chair=tau)]


def test_label_coherence_is_two_shipped_and_four_in_the_thesis_values():
    assert len(run(["chair"])) == 0
    assert len(run(["chair"] * 2)) == 1
    thesis = SpmParams.thesis()
    assert len(run(["chair"] * 3, params=thesis)) == 0
    assert len(run(["chair"] * 4, params=thesis)) == 1


def test_unknown_never_counts_toward_coherence():
    run = functools.partial(globals()["run"], params=SpmParams(label_coherence=4))
    assert len(run(["unknown"] * 10)) == 0
    assert len(run(["unknown"] * 10, label_coherence_disabled=True)) == 0
    # unknown breaks the run: 2 + 2 chairs never make 4
    assert len(run(["chair", "chair", "unknown", "chair", "chair"])) == 0
    # ... and does not count: 3 chairs, unknown, 1 chair -> no
    assert len(run(["chair"] * 3 + ["unknown", "chair"])) == 0
    # 4 chairs after the unknown make it; every observation is counted, the unknown vote included
    g = run(["chair", "chair", "unknown", "chair", "chair", "chair", "chair"])
    assert list(g.labels) == ["chair"]
    assert list(g.counts) == [7]
    assert g.votes == [Counter(chair=6, unknown=1)]


def test_non_coherent_votes_cannot_win_the_label():
    # coherent chair, then many unknowns and a scattered table: the label stays chair
    g = run(["chair"] * 4 + ["unknown"] * 6 + ["table", "unknown", "table"])
    assert list(g.labels) == ["chair"]
    assert list(g.counts) == [13]
    assert g.votes == [Counter(chair=4, unknown=7, table=2)]


def test_later_coherent_run_of_another_label_majority_of_votes():
    assert list(run(["chair"] * 4 + ["table"] * 5).labels) == ["table"]
    assert list(run(["chair"] * 5 + ["table"] * 4).labels) == ["chair"]
    # tie between two coherent labels: the one coherent first
    assert list(run(["table"] * 4 + ["chair"] * 4).labels) == ["table"]


def test_disabled_mode_lets_a_single_observation_in():
    g = run(["cup"], label_coherence_disabled=True)
    assert list(g.labels) == ["cup"]
    assert list(g.counts) == [1]
    assert len(run(["cup"])) == 0
    # majority of the non-unknown votes, unknown cannot win; tie goes to the label observed first
    g = run(["unknown", "unknown", "unknown", "cup", "mug", "mug"], label_coherence_disabled=True)
    assert list(g.labels) == ["mug"]
    assert list(g.counts) == [6]
    assert list(run(["mug", "cup"], label_coherence_disabled=True).labels) == ["mug"]
    assert list(run(["cup", "mug"], label_coherence_disabled=True).labels) == ["cup"]


def test_same_label_tracks_5_deg_apart_merge_with_summed_counts():
    model = BasePointModel()
    for _ in range(4):  # two chairs in one temporary SSM: one-to-one tracking keeps them two tracks
        assert model.add(fixation([(0, "chair", 0.5), (5, "chair", 1.0)])) == [0, 1]
    model.add(fixation([(5, "chair", 1.0)]))  # the second track has 5 observations
    assert len(model.tracks) == 2
    g = model.ssm()
    assert list(g.labels) == ["chair"]
    assert list(g.counts) == [9]
    assert g.votes == [Counter(chair=9)]
    # count-weighted mean on the sphere: (4 * u(0) + 5 * u(5 deg)) -> pan atan2(5 sin 5, 4 + 5 cos 5)
    expected = math.atan2(5 * math.sin(D(5)), 4 + 5 * math.cos(D(5)))
    np.testing.assert_allclose(g.directions, [[expected, 0.0]], atol=1e-12)
    np.testing.assert_allclose(g.probabilities, [(4 * 0.5 + 5 * 1.0) / 9])
    assert g.edges == set()


def test_same_label_tracks_20_deg_apart_do_not_merge():
    model = BasePointModel()
    for _ in range(4):
        model.add(fixation([(0, "chair"), (20, "chair")]))
    g = model.ssm()
    assert list(g.labels) == ["chair", "chair"]
    assert list(g.counts) == [4, 4]
    np.testing.assert_allclose(g.directions, [[0.0, 0.0], [D(20), 0.0]], atol=1e-12)
    assert g.edges == set()  # 20 deg > edge_radius 15


def test_merge_radius_is_strict_and_needs_the_same_label():
    for sep, n in [(12.4, 1), (12.6, 2)]:
        model = BasePointModel()
        for _ in range(4):
            model.add(fixation([(0, "chair"), (sep, "chair")]))
        assert len(model.ssm()) == n
    model = BasePointModel()
    for _ in range(4):
        model.add(fixation([(0, "chair"), (5, "table")]))
    g = model.ssm()
    assert list(g.labels) == ["chair", "table"]
    assert g.edges == {(0, 1)}  # edges by graph.py's rule: 5 deg <= 15


def box(*half_extents_deg):
    return [[D(w), D(h)] for w, h in half_extents_deg]


def test_with_boxes_tracks_merge_when_one_centre_lies_in_the_other_box():
    # two monitors 11.7 deg apart, each 4 x 3 deg half-extents: two objects (without boxes, 12.5 deg merges them)
    for extents, n in [(box((4, 3), (4, 3)), 2), (None, 1)]:
        model = BasePointModel()
        for _ in range(3):
            model.add(fixation([(0, "monitor"), (11.7, "monitor")]), extents)
        assert len(model.ssm()) == n
    # two tall bookshelves side by side, 16.5 deg apart, 8 x 16 deg: apart (a disk of radius 18 deg would hold both)
    model = BasePointModel()
    for _ in range(3):
        model.add(fixation([(0, "bookshelf"), (16.5, "bookshelf")]), box((8, 16), (8, 16)))
    assert len(model.ssm()) == 2
    # a strip of a whiteboard 20 deg from the centre of the whole (25 x 10 deg): one node at the mean direction
    model = BasePointModel()
    for _ in range(3):
        model.add(fixation([(0, "whiteboard"), (20, "whiteboard")]), box((25, 10), (3, 8)))
    g = model.ssm()
    assert list(g.counts) == [6]
    np.testing.assert_allclose(g.directions, [[D(10), 0.0]], atol=1e-12)
    # the limit is strict: 19.9 deg apart merge under a 20 deg half-width, 20.1 deg do not
    for sep, n in [(19.9, 1), (20.1, 2)]:
        model = BasePointModel()
        for _ in range(3):
            model.add(fixation([(0, "sofa"), (sep, "sofa")]), box((20, 5), (3, 3)))
        assert len(model.ssm()) == n
    # a track's box is the count-weighted mean of its known boxes: 10, unknown, 16 -> 13 deg, so 12.9 deg merges
    model = BasePointModel()
    for w in (10, math.nan, 16):
        model.add(fixation([(0, "chair"), (12.9, "chair")]), box((w, 5), (2, 2)))
    np.testing.assert_allclose(model.tracks[0].extent, [D(13), D(5)])
    assert len(model.ssm()) == 1
    with pytest.raises(ValueError, match="extents"):
        model.add(fixation([(0, "chair")]), box((1, 1), (2, 2)))


def test_box_test_uses_the_arc_of_pan_at_the_tilt():
    # at tilt 60 deg a pan difference of 10 deg is an arc of 5 deg: inside a 6 deg half-width, outside a 4 deg one
    for half_width, n in [(6, 1), (4, 2)]:
        model = BasePointModel()
        dirs = np.array([[0.0, D(60)], [D(10), D(60)]])
        for _ in range(3):
            model.add(temporary_ssm(dirs, ["lamp", "lamp"], [1, 1], None, SpmParams()), box((half_width, 3), (1, 1)))
        assert len(model.ssm()) == n


def test_candidate_extents_from_bbox_area_and_solid_angle():
    # 100 x 50 px with 4000 px covering 0.004 sr: 1e-3 rad per pixel, half-extents 0.05 and 0.025 rad
    np.testing.assert_allclose(candidate_extents([100], [50], [4000], [0.004]), [[0.05, 0.025]])
    assert np.isnan(candidate_extents([100], [50], [0], [0.0])).all()  # a message without area: unknown


def test_merge_is_closest_pair_first_and_recomputed():
    # chairs at 0, 9, 20 deg: (0,9) at 9 deg is the closest pair and merges first, at 4.5 deg; the merged node is
    # then 15.5 deg from the third, beyond 12.5: two nodes remain (single linkage on the original directions would
    # also have joined (9,20) at 11 deg)
    model = BasePointModel()
    for _ in range(4):
        model.add(fixation([(0, "chair"), (9, "chair"), (20, "chair")]))
    g = model.ssm()
    assert list(g.counts) == [8, 4]
    np.testing.assert_allclose(g.directions, [[D(4.5), 0.0], [D(20), 0.0]], atol=1e-12)
    assert g.edges == set()  # 15.5 deg > edge_radius 15


def test_tracking_follows_a_slow_drift_as_one_track():
    model = BasePointModel()
    for k in range(30):  # 0.5 deg per fixation, 14.5 deg in all: more than the track radius, still one track
        assert model.add(fixation([(0.5 * k, "chair")])) == [0]
    g = model.ssm()
    assert len(model.tracks) == 1
    assert list(g.counts) == [30]
    np.testing.assert_allclose(g.directions, [[D(7.25), 0.0]], atol=1e-12)  # symmetric mean of 0..14.5 deg


def test_track_reference_is_the_mean_direction_not_the_latest():
    model = BasePointModel()
    for pan in (0.0, 0.0, 0.0, 12.0):  # mean after these: 3 deg
        assert model.add(fixation([(pan, "chair")])) == [0]
    # 15 deg is 3 deg from the latest observation but 12 deg from the mean: within 12.5, the same track
    assert model.add(fixation([(15.0, "chair")])) == [0]
    # 18.5 deg is 13.1 deg from the mean of (0, 0, 0, 12, 15) = 5.4 deg: a new track, though 3.5 deg from the latest
    assert model.add(fixation([(18.5, "chair")])) == [1]


def test_node_beyond_the_track_radius_starts_a_new_track():
    model = BasePointModel()
    assert model.add(fixation([(0, "chair")])) == [0]
    assert model.add(fixation([(12.4, "chair")])) == [0]  # the default radius is 12.5 deg, half the inhibition radius
    assert model.add(fixation([(6.2 + 12.6, "chair")])) == [1]  # 12.6 deg from the mean (6.2 deg)
    assert len(model.tracks) == 2
    # the track radius is a constructor argument in degrees
    model = BasePointModel(track_radius_deg=10)
    model.add(fixation([(0, "chair")]))
    assert model.add(fixation([(10.5, "chair")])) == [1]


def test_assignment_is_optimal_not_greedy():
    model = BasePointModel()
    model.add(fixation([(0, "a"), (10, "b")]))
    # greedy nearest would give 6 -> track 1 (4 deg), then 16 -> track 0 (16 deg): 20 deg in all; optimal is 12
    assert model.add(fixation([(6, "a"), (16, "b")])) == [0, 1]
    # track means now 3 and 13 deg. Three nodes, two tracks: -5 deg is within the radius of track 0 (8 deg), but
    # 7 -> 0, 17 -> 1, -5 new costs 4 + 4 + 12.5; -5 -> 0, 7 -> 1, 17 new costs 8 + 6 + 12.5
    assert model.add(fixation([(7, "a"), (17, "b"), (-5, "c")])) == [0, 1, 2]


def test_no_pair_is_forced_when_a_new_track_costs_less():
    model = BasePointModel()
    model.add(fixation([(0, "a"), (12, "b")]))
    # pairing both (11.9 -> track 0, 24 -> track 1: 11.9 + 12 = 23.9 deg) would maximise the pairs; 11.9 -> track 1
    # (0.1 deg) and 24 starting a new track (12.5) costs 12.6: the node at 24 starts track 2
    assert model.add(fixation([(11.9, "a"), (24, "b")])) == [1, 2]


def test_feature_and_probability_means_and_purity():
    p = SpmParams()
    model = BasePointModel(p)
    for k in range(4):
        dirs = np.array([[0.0, 0.0]])
        model.add(temporary_ssm(dirs, ["cup"], [0.25 * (k + 1)], np.array([[float(k), 1.0]]), p))
    g1 = model.ssm()
    g2 = model.ssm()
    np.testing.assert_allclose(g1.features, [[1.5, 1.0]])
    np.testing.assert_allclose(g1.probabilities, [0.625])
    assert list(g2.counts) == [4]
    with pytest.raises(ValueError):
        model.add(fixation([(0, "cup")]))  # no features after temporaries with features


def test_empty_inputs():
    model = BasePointModel()
    assert model.add(fixation([])) == []
    assert len(model.ssm()) == 0


def sized_model(size_m, range_m=2.0, label="sofa", sizes=None, **params):
    """A base point model of one track seen twice at range_m whose box makes its view size_m wide (rule 7's
    measure: range x 2 tan of the larger half-extent; the half-height is a third of it)."""
    p = SpmParams(**params)
    model = BasePointModel(p, class_sizes={"sofa": 2.0} if sizes is None else sizes)
    half = math.atan(size_m / (2.0 * range_m)) if math.isfinite(size_m) else math.nan
    for _ in range(2):
        g = temporary_ssm(np.array([[0.0, 0.0]]), [label], [0.9], None, p, [range_m])
        model.add(g, [[half, half / 3.0]])
    return model.ssm()


def test_a_node_below_the_fraction_of_its_class_size_is_a_fragment():
    # the sofa is 2.0 m typically, the fraction 0.5: 1.0 m is the limit (strictly below is dropped)
    assert SpmParams().min_size_fraction == 0.5
    assert len(sized_model(0.99)) == 0
    assert len(sized_model(1.01)) == 1
    assert len(sized_model(0.99, range_m=5.0)) == 0  # the size, not the angle: far and small is still small
    assert len(sized_model(0.69, min_size_fraction=0.3)) == 1
    assert len(sized_model(1.9)) == 1


def test_the_size_rule_keeps_what_it_cannot_measure_or_compare():
    assert len(sized_model(0.2, label="mug")) == 1  # no size for the class
    assert len(sized_model(0.2, sizes={})) == 1  # a bundle without sizes
    assert len(sized_model(0.2, range_m=math.nan)) == 1  # no range
    assert len(sized_model(math.nan)) == 1  # no box
    assert len(sized_model(0.2, min_size_fraction=0.0)) == 1  # the rule off
    assert len(sized_model(0.2, use_ranges=False)) == 1  # directions only
    assert SpmParams.thesis().min_size_fraction == 0.0


def test_the_size_is_taken_after_the_same_label_merge():
    # two views of one sofa 6 deg apart, 0.6 m (a fragment alone) and 1.2 m, the first's box holding the second's
    # centre: rule 4 joins them first, so the fragment's observations count in the kept node (4, not 2)
    p = SpmParams()
    model = BasePointModel(p, class_sizes={"sofa": 2.0})
    halves = [math.atan(s / 4.0) for s in (0.6, 1.2)]
    for _ in range(2):
        g = temporary_ssm(np.array([[0.0, 0.0], [D(6.0), 0.0]]), ["sofa"] * 2, [0.9] * 2, None, p, [2.0, 2.0])
        model.add(g, [[halves[0], 0.05], [halves[1], 0.05]])
    ssm = model.ssm()
    assert len(ssm) == 1 and int(ssm.counts[0]) == 4


def test_an_invalid_size_fraction_is_refused():
    for bad in (-0.1, 1.0):
        with pytest.raises(ValueError, match="invalid SPM parameters"):
            SpmParams(min_size_fraction=bad)
