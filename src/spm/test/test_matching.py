"""Eq. 3.1 costs against hand-computed values (both third terms), vectorised = loops, gating, optimal assignment."""

import itertools
import math
from collections import Counter

import numpy as np
import pytest

from spm.graph import SceneGraph
from spm.matching import assign, bench, cost_matrix, cost_matrix_loops, match, random_graph
from spm.params import SpmParams

D = math.radians


def graph(tilts_deg, labels, edges, pans_deg=None):
    n = len(labels)
    pans = pans_deg if pans_deg is not None else [0.0] * n
    dirs = np.array([[D(p), D(t)] for p, t in zip(pans, tilts_deg, strict=True)])
    return SceneGraph(dirs, labels, [1] * n, [Counter({lab: 1}) for lab in labels], [1.0] * n, None, set(edges))


# SSM: s0 chair (tilt 0), s1 table (tilt 3), s2 chair (tilt -6); edges s0-s1, s0-s2.
#   neighbour labels: s0 {table, chair}, s1 {chair}, s2 {chair}
# SPM: p0 chair (1.5), p1 table (3), p2 monitor (9), p3 chair (-6); edges p0-p1, p0-p2, p1-p3.
#   neighbour labels: p0 {table, monitor}, p1 {chair, chair}, p2 {chair}, p3 {table}
SSM = graph([0, 3, -6], ["chair", "table", "chair"], [(0, 1), (0, 2)])
SPM = graph([1.5, 3, 9, -6], ["chair", "table", "monitor", "chair"], [(0, 1), (0, 2), (1, 3)])
LABEL = np.array([[0, 1, 1, 0], [1, 0, 1, 1], [0, 1, 1, 0]])  # [label_i != label_j]
TILT = np.array([[1.5, 3, 9, 6], [1.5, 0, 6, 9], [7.5, 9, 15, 0]]) / 15.0  # |tilt_i - tilt_j| / tau_d
# neighbour labels of i missing from j's multiset: s0 misses chair in p0, table in p1/p2, chair in p3;
# s1 and s2 ({chair}) miss it in p0 and p3 only.
MISSING = np.array([[1, 1, 1, 1], [1, 0, 0, 1], [1, 0, 0, 1]])
# double sum of mismatches: s0 vs p0: (t,t)0 (t,m)1 (c,t)1 (c,m)1 = 3; vs p1: (t,c)x2 = 2; vs p2: (t,c) = 1;
# vs p3: (c,t) = 1; {chair} vs p0: 2, p1: 0, p2: 0, p3: 1
LITERAL = np.array([[3, 2, 1, 1], [2, 0, 0, 1], [2, 0, 0, 1]])


def test_hand_computed_corrected_cost():
    expected = 1.0 * LABEL + 0.2 * TILT + 0.2 * MISSING
    np.testing.assert_allclose(cost_matrix(SSM, SPM, SpmParams()), expected, atol=1e-12)
    np.testing.assert_allclose(cost_matrix_loops(SSM, SPM, SpmParams()), expected, atol=1e-12)
    assert cost_matrix(SSM, SPM, SpmParams())[1, 1] == pytest.approx(0.0)  # same label, tilt, neighbours


def test_hand_computed_literal_cost():
    p = SpmParams(literal_label_term=True)
    expected = 1.0 * LABEL + 0.2 * TILT + 0.2 * LITERAL
    np.testing.assert_allclose(cost_matrix(SSM, SPM, p), expected, atol=1e-12)
    np.testing.assert_allclose(cost_matrix_loops(SSM, SPM, p), expected, atol=1e-12)


def test_weights_and_radius_scale_the_terms():
    p = SpmParams(match_weights=(2.0, 0.5, 0.1), edge_radius_deg=30.0)
    expected = 2.0 * LABEL + 0.5 * TILT / 2.0 + 0.1 * MISSING
    np.testing.assert_allclose(cost_matrix(SSM, SPM, p), expected, atol=1e-12)


def test_missing_neighbour_labels_are_capped_at_max_edges():
    # a hub with three distinct neighbour labels against an isolated node: 3 missing, capped at N_r = 2
    a = graph([0, 0, 0, 0], ["hub", "x", "y", "z"], [(0, 1), (0, 2), (0, 3)])
    b = graph([0], ["hub"], [])
    for p, third in [(SpmParams(max_edges=4), 3), (SpmParams(max_edges=2), 2)]:
        assert cost_matrix(a, b, p)[0, 0] == pytest.approx(0.2 * third)
        assert cost_matrix_loops(a, b, p)[0, 0] == pytest.approx(0.2 * third)
    # the literal double sum is 3 x 0 pairs here; the other way round it is also 0 (no neighbours on one side)
    assert cost_matrix(a, b, SpmParams(literal_label_term=True))[0, 0] == pytest.approx(0.0)
    # multiset, not set: two chairs against one chair miss one
    c = graph([0, 0, 0], ["t", "chair", "chair"], [(0, 1), (0, 2)])
    d = graph([0, 0], ["t", "chair"], [(0, 1)])
    assert cost_matrix(c, d, SpmParams())[0, 0] == pytest.approx(0.2)
    assert cost_matrix(d, c, SpmParams())[0, 0] == pytest.approx(0.0)


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("literal", [False, True])
def test_vectorised_equals_loops_on_random_graphs(seed, literal):
    rng = np.random.default_rng(seed)
    p = SpmParams(literal_label_term=literal, max_edges=int(rng.integers(1, 6)))
    a = random_graph(int(rng.integers(1, 30)), rng, p, n_labels=4)
    b = random_graph(int(rng.integers(1, 30)), rng, p, n_labels=5)
    np.testing.assert_allclose(cost_matrix(a, b, p), cost_matrix_loops(a, b, p), atol=1e-12)
    # isolated nodes on either side
    a.edges, b.edges = set(list(a.edges)[:2]), set()
    np.testing.assert_allclose(cost_matrix(a, b, p), cost_matrix_loops(a, b, p), atol=1e-12)
    np.testing.assert_allclose(cost_matrix(b, a, p), cost_matrix_loops(b, a, p), atol=1e-12)


def test_gating_happens_before_the_assignment():
    # Ungated optimum is (0,1)+(1,0) = 4.9, leaving only (1,0) after gating. Gated first, the only admissible
    # pairs share column 0 and the cheaper (0,0) wins.
    cost = np.array([[0.5, 3.0], [1.9, 10.0]])
    assert assign(cost, 2.0) == [(0, 0, 0.5)]
    assert assign(np.array([[2.0]]), 2.0) == [(0, 0, 2.0)]  # cost == threshold is kept
    assert assign(np.array([[2.0001]]), 2.0) == []
    assert assign(np.zeros((0, 3)), 2.0) == []


def brute_force(cost, threshold):
    """Best (count, -total) over all one-to-one assignments of the smaller side, counting admissible pairs only."""
    n, m = cost.shape
    best = (0, 0.0)
    if n <= m:
        maps = ([(i, j) for i, j in enumerate(perm)] for perm in itertools.permutations(range(m), n))
    else:
        maps = ([(i, j) for j, i in enumerate(perm)] for perm in itertools.permutations(range(n), m))
    for pairs in maps:
        ok = [cost[i, j] for i, j in pairs if cost[i, j] <= threshold]
        key = (len(ok), -sum(ok))
        if key[0] > best[0] or (key[0] == best[0] and key[1] > best[1] + 1e-12):
            best = key
    return best[0], -best[1]


@pytest.mark.parametrize("seed", range(40))
def test_assignment_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    n, m = (int(x) for x in rng.integers(1, 6, 2))
    cost = rng.uniform(0.0, 4.0, (n, m))
    pairs = assign(cost, 2.0)
    count, total = brute_force(cost, 2.0)
    assert len(pairs) == count
    assert sum(c for _, _, c in pairs) == pytest.approx(total)
    assert len({i for i, _, _ in pairs}) == len(pairs) == len({j for _, j, _ in pairs})


@pytest.mark.parametrize("seed", range(10))
def test_match_on_graphs_equals_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    p = SpmParams()
    a = random_graph(int(rng.integers(2, 6)), rng, p, n_labels=3, spread_deg=20)
    b = random_graph(int(rng.integers(2, 6)), rng, p, n_labels=3, spread_deg=20)
    pairs = match(a, b, p)
    assert all(c <= p.match_threshold for _, _, c in pairs)
    count, total = brute_force(cost_matrix_loops(a, b, p), p.match_threshold)
    assert len(pairs) == count and sum(c for _, _, c in pairs) == pytest.approx(total)
    loop_pairs = match(a, b, p, loops=True)
    assert [(i, j) for i, j, _ in loop_pairs] == [(i, j) for i, j, _ in pairs]
    np.testing.assert_allclose([c for *_, c in loop_pairs], [c for *_, c in pairs], atol=1e-12)


def test_identical_graphs_match_themselves():
    rng = np.random.default_rng(3)
    p = SpmParams()
    a = random_graph(25, rng, p, n_labels=25)  # distinct labels: the identity is the unique zero-cost assignment
    pairs = match(a, a, p)
    assert [(i, j) for i, j, _ in pairs] == [(k, k) for k in range(25)]
    assert all(c == pytest.approx(0.0) for _, _, c in pairs)


def test_bench_reports_both_versions():
    out = bench(n=10, repeats=2)
    assert out["nodes"] == 10 and out["match_ms"] > 0 and out["match_loops_ms"] > 0
