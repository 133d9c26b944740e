"""Merging an SSM into an SPM: counts, votes, majority label, spherical direction means, edges unioned and limited."""

import math
from collections import Counter

import numpy as np
import pytest

from spm.graph import SceneGraph
from spm.matching import random_graph
from spm.merge import majority_label, merge
from spm.params import SpmParams
from spm.registration import match_registered

D = math.radians


def node_graph(pans_deg, labels, counts, votes, probs, feats, edges, tilts_deg=None):
    tilts = tilts_deg if tilts_deg is not None else [0.0] * len(labels)
    dirs = np.radians(np.stack([pans_deg, tilts], axis=1))
    return SceneGraph(dirs, labels, counts, votes, probs, feats, set(edges))


def test_merging_a_graph_into_itself_changes_only_counts_and_votes():
    rng = np.random.default_rng(0)
    p = SpmParams()
    g = random_graph(30, rng, p, n_labels=6)
    g.features = rng.normal(size=(30, 5))
    before = g.copy()
    out = merge(g, g, [(k, k, 0.0) for k in range(30)], p)
    assert len(out) == 30
    np.testing.assert_array_equal(out.counts, 2 * g.counts)
    assert out.votes == [Counter({lab: 2 * c for lab, c in v.items()}) for v in g.votes]
    np.testing.assert_array_equal(out.labels, g.labels)
    np.testing.assert_array_equal(out.directions, g.directions)
    np.testing.assert_allclose(out.probabilities, g.probabilities, rtol=1e-15)
    np.testing.assert_allclose(out.features, g.features, rtol=1e-14)
    assert out.edges == g.edges
    # pure: the inputs are untouched
    np.testing.assert_array_equal(g.counts, before.counts)
    assert g.votes == before.votes and g.edges == before.edges


def test_hand_merge():
    # SPM: p0 chair at pan 0 (3 obs), p1 table at pan 20 (1 obs), edge p0-p1.
    # SSM: s0 chair at pan 10 (1 obs) matches p0; s1 cup at pan 12 (2 obs) is new; edge s0-s1 -> p0-(new 2).
    spm = node_graph(
        [0, 20],
        ["chair", "table"],
        [3, 1],
        [Counter(chair=3), Counter(table=1)],
        [0.8, 0.6],
        np.array([[1.0, 0.0], [0.0, 1.0]]),
        [(0, 1)],
    )
    ssm = node_graph(
        [10, 12],
        ["chair", "cup"],
        [1, 2],
        [Counter(chair=1), Counter(cup=2)],
        [0.4, 0.9],
        np.array([[0.0, 4.0], [2.0, 2.0]]),
        [(0, 1)],
    )
    out = merge(spm, ssm, [(0, 0, 0.1)])
    assert list(out.labels) == ["chair", "table", "cup"]
    assert list(out.counts) == [4, 1, 2]
    assert out.votes == [Counter(chair=4), Counter(table=1), Counter(cup=2)]
    # count-weighted mean of unit vectors (3 at 0 deg, 1 at 10 deg) on the horizon
    expected_pan = math.atan2(math.sin(D(10)), 3 + math.cos(D(10)))
    assert out.directions[0, 0] == pytest.approx(expected_pan)
    assert out.directions[0, 1] == pytest.approx(0.0)
    np.testing.assert_allclose(np.degrees(out.directions[1:]), [[20, 0], [12, 0]])
    np.testing.assert_allclose(out.probabilities, [(3 * 0.8 + 0.4) / 4, 0.6, 0.9])
    np.testing.assert_allclose(out.features, [[0.75, 1.0], [0.0, 1.0], [2.0, 2.0]])
    assert out.edges == {(0, 1), (0, 2)}


def test_majority_vote_and_ties():
    assert majority_label(Counter(chair=1, table=1), "chair") == "chair"  # tie -> the SPM's label
    assert majority_label(Counter(chair=1, table=1), "table") == "table"
    assert majority_label(Counter(chair=1, table=2), "chair") == "table"
    spm = node_graph([0], ["chair"], [1], [Counter(chair=1)], [1.0], None, [])
    tie = merge(spm, node_graph([0], ["table"], [1], [Counter(table=1)], [1.0], None, []), [(0, 0)])
    assert list(tie.labels) == ["chair"] and tie.votes == [Counter(chair=1, table=1)]
    flip = merge(spm, node_graph([0], ["table"], [2], [Counter(table=2)], [1.0], None, []), [(0, 0)])
    assert list(flip.labels) == ["table"]


def test_direction_mean_across_the_seam():
    spm = node_graph([179], ["a"], [1], [Counter(a=1)], [1.0], None, [], tilts_deg=[10])
    ssm = node_graph([-177], ["a"], [1], [Counter(a=1)], [1.0], None, [], tilts_deg=[10])
    out = merge(spm, ssm, [(0, 0)])
    # 179 and -177 (= 183) average to 181 = -179 deg, not to the 1 deg of a naive mean
    assert math.degrees(out.directions[0, 0]) == pytest.approx(-179.0, abs=1e-6)
    assert math.degrees(out.directions[0, 1]) == pytest.approx(10.0, abs=0.01)


@pytest.mark.parametrize("seed", range(5))
def test_edges_never_exceed_max_edges_over_repeated_merges(seed):
    rng = np.random.default_rng(seed)
    p = SpmParams()
    spm = random_graph(40, rng, p, n_labels=6)
    for _ in range(5):
        ssm = random_graph(40, rng, p, n_labels=6)
        reg = match_registered(ssm, spm, p)
        n_before = len(spm)
        spm = merge(spm, reg.ssm, reg.pairs, p)
        assert len(spm) == n_before + len(ssm) - len(reg.pairs)
        assert spm.degrees().max() <= p.max_edges
        np.testing.assert_array_equal(spm.counts, [sum(v.values()) for v in spm.votes])


def test_merge_into_an_empty_spm_adopts_the_ssm():
    rng = np.random.default_rng(1)
    ssm = random_graph(10, rng, SpmParams())
    ssm.features = np.ones((10, 3))
    out = merge(SceneGraph.empty(), ssm, [])
    np.testing.assert_array_equal(out.directions, ssm.directions)
    assert out.edges == ssm.edges and out.features.shape == (10, 3)


def test_invalid_pairs_are_refused():
    g = random_graph(3, np.random.default_rng(0), SpmParams())
    with pytest.raises(ValueError):
        merge(g, g, [(0, 0), (1, 0)])
    with pytest.raises(ValueError):
        merge(g, g, [(5, 0)])


def test_unknown_votes_do_not_relabel_a_named_node():
    from collections import Counter

    from spm.merge import majority_label

    assert majority_label(Counter(chair=4, unknown=7), "chair") == "chair"
    assert majority_label(Counter(chair=4, table=5, unknown=9), "chair") == "table"
    assert majority_label(Counter(unknown=3), "unknown") == "unknown"


def test_join_same_label_by_hand():
    from spm.merge import join_same_label

    g = node_graph(
        [0.0, 10.0, 30.0, 5.0, 40.0],
        ["shelf", "shelf", "shelf", "chair", "chair"],
        [2, 6, 1, 3, 3],
        [Counter(shelf=2), Counter(shelf=5, unknown=1), Counter(shelf=1), Counter(chair=3), Counter(chair=3)],
        [0.5, 0.8, 0.9, 0.7, 0.7],
        None,
        [(0, 3), (1, 2), (3, 4)],
    )
    out, index = join_same_label(g, D(12.5), SpmParams())
    # shelves at 0 and 10 deg (10 < 12.5) join into node 0; the shelf at 30 is 22 deg from their mean; the chairs
    # are 35 deg apart
    np.testing.assert_array_equal(index, [0, 0, 1, 2, 3])
    assert list(out.labels) == ["shelf", "shelf", "chair", "chair"]
    np.testing.assert_array_equal(out.counts, [8, 1, 3, 3])
    assert out.votes[0] == Counter(shelf=7, unknown=1)
    assert math.degrees(out.pan[0]) == pytest.approx(7.5, abs=0.01)  # count-weighted mean of 0 and 10 deg
    assert out.probabilities[0] == pytest.approx((2 * 0.5 + 6 * 0.8) / 8)
    assert out.edges == {(0, 2), (0, 1), (2, 3)}  # (1, 2) became (0, 1)
    # nothing closer than the radius: unchanged
    same, idx = join_same_label(g, D(5.0), SpmParams())
    np.testing.assert_array_equal(idx, np.arange(5)) and np.testing.assert_array_equal(same.counts, g.counts)
