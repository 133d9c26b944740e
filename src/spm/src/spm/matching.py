"""SSM -> SPM matching: the cost of eq. 3.1 (repaired as docs/design.md, gap 4 says) and the gated optimal assignment.

The cost of matching SSM node i with SPM node j (docs/design.md, gap 4)::

    c_ij = a1 * [label_i != label_j]
         + a2 * |tilt_i - tilt_j| / tau_d
         + a3 * T3(i, j)

    corrected (default):  T3 = min(N_r, |L(i) - L(j)|)   multiset difference: the neighbour labels of i that are
                          missing from j's neighbour-label multiset, i.e. sum_l max(0, n_i(l) - n_j(l))
    literal (params.literal_label_term):
                          T3 = sum_{i' in N(i)} sum_{j' in N(j)} [label_i' != label_j']   (eq. 3.1 as printed)

with (a1, a2, a3) = params.match_weights, tau_d = radians(params.edge_radius_deg), N_r = params.max_edges,
N(.) the graph neighbours (eq. 3.3), L(.) the multiset of their labels and n_i(l) the number of i's neighbours
labelled l. The first term is eq. 3.1's a1 (1 - v(lambda_i, lambda_j)) with v of eq. 3.2 (1 iff the labels agree);
the second is the tilt (elevation) difference, so a difference of tau_d costs a2. Pan does not enter the cost: the
SSM's pan frame is unknown until registration.

Gating (tau_m = params.match_threshold): pairs with c_ij > tau_m are made impossible before the assignment (their
cost is replaced by a constant larger than any sum of admissible costs), so the assignment maximises the number of
admissible pairs and, among those, minimises their total cost; gated pairs are then dropped.
"""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
from scipy.optimize import linear_sum_assignment

from spm.graph import SceneGraph
from spm.params import SpmParams

Pair = tuple[int, int, float]  # (SSM node, SPM node, cost)


def _label_codes(ssm: SceneGraph, spm: SceneGraph) -> tuple[np.ndarray, np.ndarray, int]:
    vocab, codes = np.unique(np.concatenate([ssm.labels, spm.labels]), return_inverse=True)
    return codes[: len(ssm)], codes[len(ssm) :], len(vocab)


def _neighbour_label_counts(graph: SceneGraph, codes: np.ndarray, n_labels: int) -> np.ndarray:
    """(n, L) int: n_i(l), the number of neighbours of node i labelled l."""
    counts = np.zeros((len(graph), n_labels), dtype=np.int64)
    e = graph.edge_array()
    if len(e):
        np.add.at(counts, (e[:, 0], codes[e[:, 1]]), 1)
        np.add.at(counts, (e[:, 1], codes[e[:, 0]]), 1)
    return counts


def cost_matrix(ssm: SceneGraph, spm: SceneGraph, params: SpmParams) -> np.ndarray:
    """(n, m) costs c_ij of eq. 3.1 (module docstring) for SSM node i and SPM node j, vectorised."""
    a1, a2, a3 = params.match_weights
    n, m = len(ssm), len(spm)
    if n == 0 or m == 0:
        return np.zeros((n, m))
    ci, cj, n_labels = _label_codes(ssm, spm)
    cost = a1 * (ci[:, None] != cj[None, :])
    cost = cost + (a2 / math.radians(params.edge_radius_deg)) * np.abs(ssm.tilt[:, None] - spm.tilt[None, :])
    ni = _neighbour_label_counts(ssm, ci, n_labels)
    nj = _neighbour_label_counts(spm, cj, n_labels)
    if params.literal_label_term:
        # sum over neighbour pairs of mismatches = |N(i)| |N(j)| - (pairs with equal labels)
        third = np.outer(ni.sum(1), nj.sum(1)) - ni @ nj.T
    else:
        # |L(i) - L(j)| = sum over the labels l that i's neighbours carry of max(0, n_i(l) - n_j(l)): at most N_r
        # (row, label) entries per SSM row are non-zero, so only those are broadcast against the SPM's counts
        third = np.zeros((n, m), dtype=np.int64)
        rows, labs = np.nonzero(ni)  # row-major: rows sorted
        if len(rows):
            contrib = np.maximum(ni[rows, labs][:, None] - nj[:, labs].T, 0)  # (k, m)
            starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
            third[rows[starts]] = np.add.reduceat(contrib, starts, axis=0)
        third = np.minimum(third, params.max_edges)
    return cost + a3 * third


def cost_matrix_loops(ssm: SceneGraph, spm: SceneGraph, params: SpmParams) -> np.ndarray:
    """The same costs as :func:`cost_matrix`, computed with plain Python loops (baseline and test peer)."""
    a1, a2, a3 = params.match_weights
    tau_d = math.radians(params.edge_radius_deg)
    nb_s, nb_p = ssm.neighbours(), spm.neighbours()
    lab_s = [str(x) for x in ssm.labels]
    lab_p = [str(x) for x in spm.labels]
    tilt_s = [float(x) for x in ssm.tilt]
    tilt_p = [float(x) for x in spm.tilt]
    out = np.zeros((len(ssm), len(spm)))
    for i in range(len(ssm)):
        li = [lab_s[k] for k in nb_s[i]]
        for j in range(len(spm)):
            lj = [lab_p[k] for k in nb_p[j]]
            c = a1 * (0.0 if lab_s[i] == lab_p[j] else 1.0)
            c += a2 * abs(tilt_s[i] - tilt_p[j]) / tau_d
            if params.literal_label_term:
                third = 0
                for x in li:
                    for y in lj:
                        if x != y:
                            third += 1
            else:
                missing = Counter(li)
                missing.subtract(Counter(lj))
                third = min(params.max_edges, sum(v for v in missing.values() if v > 0))
            out[i, j] = c + a3 * third
    return out


def assign(cost: np.ndarray, threshold: float) -> list[Pair]:
    """Gated optimal assignment of a cost matrix (module docstring): pairs (row, col, cost), cost <= threshold."""
    cost = np.asarray(cost, dtype=float)
    if cost.size == 0:
        return []
    admissible = cost <= threshold
    big = (min(cost.shape) + 1) * (max(threshold, 0.0) + 1.0)
    rows, cols = linear_sum_assignment(np.where(admissible, cost, big))
    return [(int(r), int(c), float(cost[r, c])) for r, c in zip(rows, cols, strict=True) if admissible[r, c]]


def match(ssm: SceneGraph, spm: SceneGraph, params: SpmParams, loops: bool = False) -> list[Pair]:
    """Optimal SSM-SPM matches (i in ssm, j in spm, c_ij) with c_ij <= match_threshold (no registration)."""
    cost = (cost_matrix_loops if loops else cost_matrix)(ssm, spm, params)
    return assign(cost, params.match_threshold)


# ---------------------------------------------------------------- benchmark


def random_graph(n: int, rng: np.random.Generator, params: SpmParams, n_labels: int = 8, spread_deg: float = 60.0):
    """A random temporary-SSM-style graph of n nodes in a spread_deg x spread_deg/2 patch (benchmarks, tests)."""
    from spm.graph import temporary_ssm

    half = math.radians(spread_deg) / 2
    dirs = np.stack([rng.uniform(-half, half, n), rng.uniform(-half / 2, half / 2, n)], axis=1)
    labels = [f"l{k}" for k in rng.integers(0, n_labels, n)]
    return temporary_ssm(dirs, labels, rng.uniform(0.5, 1.0, n), None, params)


def bench(n: int = 40, repeats: int = 50, seed: int = 0, params: SpmParams | None = None) -> dict:
    """Median times (ms) for two n-node graphs: cost matrix + gated assignment (``match_ms``) and the same with
    registration (match, offset, shift, match again: ``match_registered_ms``), vectorised and with the loop costs."""
    from spm.registration import match_registered  # registration imports this module

    params = params or SpmParams()
    rng = np.random.default_rng(seed)
    a, b = random_graph(n, rng, params), random_graph(n, rng, params)

    def timed(fn, loops: bool) -> float:
        fn(a, b, params, loops=loops)  # warm-up
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn(a, b, params, loops=loops)
            ts.append(time.perf_counter() - t0)
        return round(float(np.median(ts)) * 1e3, 4)

    return {
        "nodes": n,
        "max_edges": params.max_edges,
        "match_ms": timed(match, False),
        "match_loops_ms": timed(match, True),
        "match_registered_ms": timed(match_registered, False),
        "match_registered_loops_ms": timed(match_registered, True),
        "repeats": repeats,
    }
