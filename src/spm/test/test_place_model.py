"""PlaceModel: base points in, SSMs merged into the SPM with registration, committed only when asked; and the
registration's consensus offset on scenes with repeated labels (hand-built cases)."""

import math

import numpy as np
import pytest

from spm.graph import SceneGraph
from spm.matching import cost_matrix
from spm.merge import merge, merged_indices
from spm.params import SpmParams
from spm.place_model import PlaceModel
from spm.registration import consensus_pan, match_registered, registered_cost

D = math.radians
# a place: (pan_deg, tilt_deg, label); chairs repeat, as around a table
PLACE = [
    (-40, -10, "chair"),
    (-25, -10, "chair"),
    (-10, -10, "chair"),
    (-25, -15, "table"),
    (10, 5, "monitor"),
    (25, 5, "monitor"),
    (40, 20, "picture"),
    (60, -5, "sofa"),
]


def observe(place: PlaceModel, b: int, objects, offset_deg=0.0, times=2):
    """times fixations of base point b, each seeing every object, shifted by -offset_deg in pan (the base turned)."""
    for _ in range(times):
        place.add_fixation(
            b,
            [(D(p - offset_deg), D(t)) for p, t, _ in objects],
            [lab for _, _, lab in objects],
            [0.9] * len(objects),
        )


def test_first_base_point_becomes_the_spm_and_commit_is_explicit():
    place = PlaceModel()
    observe(place, 0, PLACE)
    result = place.merge_base_point(0)
    assert result.registration is None and len(result.spm) == len(PLACE)
    assert len(place.spm) == 0 and place.merged == 0  # nothing changes before commit
    np.testing.assert_array_equal(result.node_index, np.arange(len(PLACE)))
    assert result.members == [[k] for k in range(len(PLACE))]  # one track per object, in order
    place.commit(result)
    assert len(place.spm) == len(PLACE) and place.merged == 1 and place.open == {}
    np.testing.assert_array_equal(place.spm.counts, [2] * len(PLACE))


def test_second_base_point_turned_35_deg_merges_one_to_one():
    place = PlaceModel()
    observe(place, 0, PLACE)
    place.commit(place.merge_base_point(0))
    # the base turned 35 deg: every direction is 35 deg less in pan; one object is new, one is not seen
    seen = PLACE[:-1] + [(80, 10, "plant")]
    observe(place, 1, seen, offset_deg=35.0, times=3)
    result = place.merge_base_point(1)
    assert math.degrees(result.registration.dpan) == pytest.approx(35.0, abs=1e-6)
    assert math.degrees(result.registration.dtilt) == pytest.approx(0.0, abs=1e-6)
    assert sorted((i, j) for i, j, _ in result.registration.pairs) == [(k, k) for k in range(len(PLACE) - 1)]
    np.testing.assert_array_equal(result.node_index, list(range(len(PLACE) - 1)) + [len(PLACE)])
    place.commit(result)
    assert len(place.spm) == len(PLACE) + 1 and place.merged == 2
    np.testing.assert_array_equal(place.spm.counts, [5] * (len(PLACE) - 1) + [2, 3])
    assert str(place.spm.labels[-1]) == "plant"
    assert math.degrees(place.spm.pan[-1]) == pytest.approx(80.0, abs=1e-6)  # the new node in the SPM's frame


def test_a_stale_merge_is_refused_and_discard_forgets_a_base_point():
    place = PlaceModel()
    observe(place, 0, PLACE)
    observe(place, 1, PLACE)
    first, second = place.merge_base_point(0), place.merge_base_point(1)
    place.commit(first)
    with pytest.raises(ValueError, match="no longer current"):
        place.commit(second)  # computed against the empty SPM: committing it would lose base point 0
    assert place.discard(1) and not place.discard(1)
    assert place.merge_base_point(1) is None


def test_a_bad_fixation_changes_nothing():
    place = PlaceModel()
    place.add_fixation(0, [(0.0, 0.0)], ["chair"], [0.9], [[1.0, 2.0]])
    with pytest.raises(ValueError):
        place.add_fixation(0, [(0.0, 0.0)], ["chair"], [0.9])  # features before, none now
    with pytest.raises(ValueError):
        place.add_fixation(1, [(0.0, 0.0)], ["chair"], [0.9], [[1.0, 2.0], [3.0, 4.0]])  # 2 features, 1 node
    assert list(place.open) == [0] and len(place.open[0].tracks) == 1


def test_merged_indices_follow_merge():
    rng = np.random.default_rng(3)
    p = SpmParams()
    spm = SceneGraph(rng.uniform(-1, 1, (6, 2)), list("abcdef"), [1] * 6, [{x: 1} for x in "abcdef"], [1.0] * 6)
    ssm = SceneGraph(rng.uniform(-1, 1, (4, 2)), list("axcz"), [1] * 4, [{x: 1} for x in "axcz"], [1.0] * 4)
    pairs = [(0, 0, 0.0), (2, 2, 0.0)]
    idx = merged_indices(len(ssm), len(spm), pairs)
    np.testing.assert_array_equal(idx, [0, 6, 2, 7])
    out = merge(spm, ssm, pairs, p)
    assert [str(out.labels[k]) for k in idx] == ["a", "x", "c", "z"]


def test_consensus_offset_beats_the_median_of_label_only_matches():
    # eq. 3.1 has no pan term: before registration each chair may pair with any chair. Three chairs 15 deg apart
    # and a 40 deg turn: the consensus of the same-label pairs still finds 40 deg
    p = SpmParams()
    spm = SceneGraph([(D(x), 0.0) for x in (-15, 0, 15, 50)], ["chair"] * 3 + ["sofa"], [1] * 4, [{}] * 4, [1.0] * 4)
    ssm = SceneGraph(
        [(D(x - 40), 0.0) for x in (-15, 0, 15, 50)], ["chair"] * 3 + ["sofa"], [1] * 4, [{}] * 4, [1.0] * 4
    )
    cost = cost_matrix(ssm, spm, p)
    assert math.degrees(consensus_pan(ssm, spm, cost, p)) == pytest.approx(40.0)
    reg = match_registered(ssm, spm, p)
    assert sorted((i, j) for i, j, _ in reg.pairs) == [(0, 0), (1, 1), (2, 2), (3, 3)]
    # no pair with the same label: no registration
    other = SceneGraph([(0.0, 0.0)], ["plant"], [1], [{}], [1.0])
    assert consensus_pan(other, spm, cost_matrix(other, spm, p), p) is None
    assert match_registered(other, spm, p).pairs == []


def test_registered_cost_adds_the_pan_arc_and_gates_by_distance_on_the_sphere():
    p = SpmParams(match_radius_deg=15.0)
    spm = SceneGraph([(0.0, 0.0), (0.0, D(60))], ["chair", "light"], [1, 1], [{}] * 2, [1.0] * 2)
    ssm = SceneGraph(
        [(D(10), 0.0), (D(16), 0.0), (D(25), D(60))], ["chair", "chair", "light"], [1] * 3, [{}] * 3, [1.0] * 3
    )
    c = registered_cost(ssm, spm, cost_matrix(ssm, spm, p), 0.0, p)
    assert c[0, 0] == pytest.approx(0.2 * 10 / 15)  # a2 per tau_d of pan difference, at tilt 0 the whole arc
    assert c[1, 0] == np.inf  # 16 deg > match_radius_deg 15
    # at tilt 60 deg a pan difference of 25 deg is an arc of 12.5 deg (cos 60 = 0.5): costs that, and passes
    # the gate (the great-circle distance is 12.4 deg)
    assert c[2, 1] == pytest.approx(0.2 * 12.5 / 15)


@pytest.mark.parametrize("seed", range(3))
def test_vectorised_registration_equals_the_loop_costs(seed):
    from spm.matching import random_graph

    rng = np.random.default_rng(seed)
    p = SpmParams()
    spm = random_graph(60, rng, p, n_labels=6, spread_deg=90.0)
    ssm = random_graph(30, rng, p, n_labels=6, spread_deg=90.0)
    fast, slow = match_registered(ssm, spm, p), match_registered(ssm, spm, p, loops=True)
    assert (fast.dpan, fast.dtilt) == pytest.approx((slow.dpan, slow.dtilt), abs=1e-12)
    assert [(i, j) for i, j, _ in fast.pairs] == [(i, j) for i, j, _ in slow.pairs]
    np.testing.assert_allclose([c for *_, c in fast.pairs], [c for *_, c in slow.pairs], atol=1e-9)


def test_a_rename_reaches_the_spm_and_the_open_base_point():
    objects = [(0, 0, "new_object_1"), (30, 0, "table")]
    place = PlaceModel(SpmParams(use_ranges=False))
    observe(place, 0, objects)
    place.commit(place.merge_base_point(0))
    observe(place, 1, objects)  # open: its tracks carry the old name
    place.rename_label("new_object_1", "kettle")
    assert list(place.spm.labels) == ["kettle", "table"] and place.spm.votes[0] == {"kettle": 2}
    assert int(place.spm.counts[0]) == 2
    place.commit(place.merge_base_point(1))
    assert sorted(place.spm.labels) == ["kettle", "table"] and place.spm.votes[0] == {"kettle": 4}
