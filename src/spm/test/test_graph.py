"""Temporary SSMs and the edge rule (nearest first, an edge kept only if both ends have room)."""

import math
from collections import Counter

import numpy as np
import pytest

from apes_common.geometry import angular_distance
from spm.graph import SceneGraph, relimit_edges, temporary_ssm
from spm.params import SpmParams

D = math.radians


def line(pans_deg):
    return np.array([[D(p), 0.0] for p in pans_deg])


def test_nodes_carry_one_observation_and_their_label():
    g = temporary_ssm(line([0, 5]), ["chair", "table"], [0.9, 0.6], np.eye(2), SpmParams())
    assert list(g.labels) == ["chair", "table"]
    assert list(g.counts) == [1, 1]
    assert g.votes == [Counter(chair=1), Counter(table=1)]
    np.testing.assert_allclose(g.probabilities, [0.9, 0.6])
    np.testing.assert_allclose(g.features, np.eye(2))
    assert g.edges == {(0, 1)}


def test_edge_radius_is_inclusive_and_great_circle():
    p = SpmParams()
    assert temporary_ssm(line([0, 14.9]), ["a", "b"], [1, 1], None, p).edges == {(0, 1)}
    assert temporary_ssm(line([0, 15.1]), ["a", "b"], [1, 1], None, p).edges == set()
    # 20 deg of pan at 60 deg tilt is only ~10 deg on the sphere
    dirs = np.array([[0.0, D(60)], [D(20), D(60)]])
    assert temporary_ssm(dirs, ["a", "b"], [1, 1], None, p).edges == {(0, 1)}


def test_nearest_first_both_ends_need_room():
    # pans 0, 1, 3, 7, 12 deg. Pairs by distance: (0,1)1 (1,2)2 (0,2)3 (2,3)4 (3,4)5 (1,3)6 (0,3)7 (2,4)9 ...
    # With N_r = 2: (0,1), (1,2), (0,2) fill nodes 0-2; (2,3) is refused because node 2 is full although node 3
    # has room; (3,4) is kept; everything else touches a full node.
    dirs = line([0, 1, 3, 7, 12])
    labels = list("abcde")
    g = temporary_ssm(dirs, labels, [1] * 5, None, SpmParams(max_edges=2))
    assert g.edges == {(0, 1), (1, 2), (0, 2), (3, 4)}
    # N_r = 4, all within 15 deg: the complete graph
    g = temporary_ssm(dirs, labels, [1] * 5, None, SpmParams(max_edges=4))
    assert len(g.edges) == 10
    # radius 5.5 deg: the pairs no further apart than 5 deg
    g = temporary_ssm(dirs, labels, [1] * 5, None, SpmParams(edge_radius_deg=5.5))
    assert g.edges == {(0, 1), (1, 2), (0, 2), (2, 3), (3, 4)}


@pytest.mark.parametrize("seed", range(5))
def test_random_graphs_respect_the_limits_and_relimit_is_idempotent(seed):
    rng = np.random.default_rng(seed)
    p = SpmParams()
    n = 60
    dirs = np.stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-0.3, 0.3, n)], axis=1)
    g = temporary_ssm(dirs, ["x"] * n, np.ones(n), None, p)
    assert g.degrees().max() <= p.max_edges
    e = g.edge_array()
    d = angular_distance(dirs[e[:, 0], 0], dirs[e[:, 0], 1], dirs[e[:, 1], 0], dirs[e[:, 1], 1])
    assert np.all(d <= D(p.edge_radius_deg))
    assert relimit_edges(g, p).edges == g.edges
    tighter = relimit_edges(g, SpmParams(max_edges=2))
    assert tighter.edges <= g.edges and tighter.degrees().max() <= 2


def test_edges_are_normalised_and_validated():
    g = SceneGraph(line([0, 1]), ["a", "b"], [1, 1], [Counter(a=1), Counter(b=1)], [1, 1], None, {(1, 0)})
    assert g.edges == {(0, 1)}
    with pytest.raises(ValueError):
        SceneGraph(line([0, 1]), ["a", "b"], [1, 1], [Counter(), Counter()], [1, 1], None, {(0, 2)})
    assert len(SceneGraph.empty()) == 0
    assert len(temporary_ssm(np.zeros((0, 2)), [], [], None, SpmParams())) == 0


def test_where_is_answers_with_directions_most_confident_first():
    from collections import Counter

    import numpy as np

    from spm.graph import SceneGraph
    from spm.query import vote_shares, where_is

    g = SceneGraph(
        directions=np.radians([[10.0, 0.0], [-20.0, 5.0], [40.0, -3.0]]),
        labels=["cup", "cup", "book"],
        counts=[2, 8, 4],
        votes=[Counter(cup=1, unknown=1), Counter(cup=8), Counter(book=4)],
        probabilities=[0.5, 0.9, 0.8],
        ranges=[1.5, np.nan, 3.0],
    )
    assert vote_shares(g).tolist() == [0.5, 1.0, 1.0]
    pan, tilt, conf, ranges = where_is(g, "cup", label_coherence=4)
    # node 1: share 1 x min(1, 8/4) = 1; node 0: share 0.5 x min(1, 2/4) = 0.25.
    assert np.allclose(np.degrees(pan), [-20.0, 10.0]) and np.allclose(np.degrees(tilt), [5.0, 0.0])
    assert conf == [1.0, 0.25]
    assert np.isnan(ranges[0]) and ranges[1] == 1.5  # the ranges follow their nodes
    assert where_is(g, "sofa", 4) == ([], [], [], [])
