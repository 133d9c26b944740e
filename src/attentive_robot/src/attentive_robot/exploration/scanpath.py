"""Scanpath measures on S^2 (docs/design.md, "Evaluation definitions": path ratio of Fig. 2.6).

path ratio = length of the scanpath as driven / length of the shortest open path through the same fixations,
starting where the robot started (the first fixation). The shortest path is exact (Held-Karp dynamic programming)
up to EXACT_MAX_N fixations and found by LKH (elkai) beyond.
"""

from __future__ import annotations

import math

import elkai
import numpy as np

from apes_common.geometry import angular_distance

EXACT_MAX_N = 12  # Held-Karp up to here: 2^11 x 11 states, a few ms
_HELD_KARP_LIMIT = 16  # beyond, the DP table (2^15 x 15) grows too large to be worth it
_LKH_SCALE = 1e5  # LKH wants integer costs: 1e-5 rad resolution, and x100 (its PRECISION) still fits an int
_LKH_RUNS = 10


def _as_directions(directions) -> np.ndarray:
    d = np.asarray(directions, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(d)):
        raise ValueError("directions must be finite")
    return d


def distance_matrix(directions) -> np.ndarray:
    """(n, n) great-circle distances in radians between the directions (pan, tilt) rad."""
    d = _as_directions(directions)
    return angular_distance(d[:, None, 0], d[:, None, 1], d[None, :, 0], d[None, :, 1])


def path_length(directions) -> float:
    """Sum of the great-circle distances (rad) between consecutive directions (pan, tilt) rad; 0 for n < 2."""
    d = _as_directions(directions)
    if len(d) < 2:
        return 0.0
    return float(np.sum(angular_distance(d[:-1, 0], d[:-1, 1], d[1:, 0], d[1:, 1])))


def _order_length(dist: np.ndarray, order) -> float:
    return float(sum(dist[a, b] for a, b in zip(order[:-1], order[1:], strict=True)))


def _held_karp(dist: np.ndarray, start: int) -> list[int]:
    """The exact shortest Hamiltonian path from start, free end, by DP over subsets (vectorised per layer)."""
    n = len(dist)
    others = [i for i in range(n) if i != start]
    m = len(others)
    if m == 0:
        return [start]
    sub = dist[np.ix_(others, others)]
    full = (1 << m) - 1
    dp = np.full((1 << m, m), np.inf)  # dp[S, j]: shortest path from start through set S, ending at others[j]
    parent = np.full((1 << m, m), -1, dtype=np.int64)
    for j in range(m):
        dp[1 << j, j] = dist[start, others[j]]
    masks = np.arange(1 << m)
    popcount = np.array([bin(s).count("1") for s in range(1 << m)])
    for k in range(2, m + 1):
        layer = masks[popcount == k]
        for j in range(m):
            with_j = layer[(layer >> j) & 1 == 1]
            prev = with_j ^ (1 << j)
            cand = dp[prev] + sub[:, j][None, :]  # dp is inf for ends outside prev, so they never win
            best = np.argmin(cand, axis=1)
            dp[with_j, j] = cand[np.arange(len(with_j)), best]
            parent[with_j, j] = best
    j = int(np.argmin(dp[full]))
    order, s = [], full
    while j >= 0:
        order.append(others[j])
        s, j = s ^ (1 << j), int(parent[s, j])
    return [start] + order[::-1]


def _lkh(dist: np.ndarray, start: int | None) -> list[int]:
    """LKH on the open-path problem: a dummy node closes the path into a tour.

    Fixed start: dummy-start costs 0 and dummy-other costs M > pi (any path's tail swap gains at most pi), so an
    optimal tour enters the dummy from the end node and leaves it to start. Free start: all dummy costs 0.
    """
    n = len(dist)
    big = int(math.ceil(_LKH_SCALE * (math.pi + 1.0))) + n
    scaled = np.rint(dist * _LKH_SCALE).astype(np.int64)
    matrix = [[int(x) for x in row] + [0 if (start is None or i == start) else big] for i, row in enumerate(scaled)]
    matrix.append([0 if (start is None or i == start) else big for i in range(n)] + [0])
    tour = elkai.DistanceMatrix(matrix).solve_tsp(runs=_LKH_RUNS)[:-1]  # the tour repeats its first node
    k = tour.index(n)
    seq = tour[k + 1 :] + tour[:k]  # the real nodes, in tour order after the dummy
    if start is None or seq[0] == start:
        return seq
    if seq[-1] == start:
        return seq[::-1]
    i = seq.index(start)  # a heuristic miss: still return a valid path from start
    return seq[i:] + seq[:i]


def shortest_open_path(directions, start_fixed: bool = True, method: str = "auto") -> tuple[list[int], float]:
    """The shortest open path through all directions (pan, tilt) rad: (order of indices, length in rad).

    start_fixed: the path starts at directions[0] (where the robot was); else any start. method: 'auto' (exact
    for n <= EXACT_MAX_N, LKH beyond), 'exact' (Held-Karp, n <= 16) or 'lkh'. Deterministic.
    """
    if method not in ("auto", "exact", "lkh"):
        raise ValueError(f"method must be 'auto', 'exact' or 'lkh', got {method!r}")
    dist = distance_matrix(directions)
    n = len(dist)
    if n == 0:
        return [], 0.0
    if n == 1:
        return [0], 0.0
    if method == "exact" or (method == "auto" and n <= EXACT_MAX_N):
        if n > _HELD_KARP_LIMIT:
            raise ValueError(f"exact shortest path is limited to {_HELD_KARP_LIMIT} directions, got {n}")
        if start_fixed:
            order = _held_karp(dist, 0)
        else:
            # A virtual start at zero distance to all makes the free-start path a fixed-start one.
            padded = np.zeros((n + 1, n + 1))
            padded[:n, :n] = dist
            order = _held_karp(padded, n)[1:]
    else:
        order = _lkh(dist, 0 if start_fixed else None)
    return order, _order_length(dist, order)


def path_ratio(directions) -> float:
    """path_length / shortest open path from the first direction; 1.0 when both are 0.

    Always >= 1: the driven path is itself an open path from the first direction, so it bounds a heuristic
    (LKH) answer too."""
    length = path_length(directions)
    shortest = min(shortest_open_path(directions, start_fixed=True)[1], length)
    if shortest <= 0.0:
        return 1.0
    return length / shortest
