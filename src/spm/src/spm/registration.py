"""SSM -> SPM registration by the signed robust offset of the matched pairs (DESIGN.md item 5, replacing eq. 3.5).

The offset (dpan, dtilt) is what must be ADDED to an SSM direction to express it in the SPM frame:

    dpan  = circular median of wrap(pan_spm - pan_ssm)   over matched pairs, in [-pi, pi)
    dtilt = median of (tilt_spm - tilt_ssm)

The pan median is taken on the circle: the wrapped differences are re-wrapped around a reference (the difference
with the least summed circular deviation to the others), their plain median taken and the reference added back. For
offsets away from +-pi this equals the median of the wrapped differences; near +-pi it stays correct where a plain
median of values split between -pi and +pi would not.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from apes_common.geometry import angular_distance, wrap_angle
from spm.graph import SceneGraph
from spm.matching import Pair, assign, cost_matrix, cost_matrix_loops
from spm.params import SpmParams


def _pair_indices(pairs: Iterable[Sequence]) -> tuple[np.ndarray, np.ndarray]:
    pairs = list(pairs)
    i = np.array([int(p[0]) for p in pairs], dtype=np.int64)
    j = np.array([int(p[1]) for p in pairs], dtype=np.int64)
    return i, j


def circular_median(angles) -> float:
    """Median of angles on the circle (radians), in [-pi, pi)."""
    a = wrap_angle(np.asarray(angles, dtype=float).ravel())
    if a.size == 0:
        raise ValueError("circular_median of no angles")
    spread = np.abs(wrap_angle(a[:, None] - a[None, :])).sum(axis=1)
    ref = a[int(np.argmin(spread))]
    return float(wrap_angle(ref + np.median(wrap_angle(a - ref))))


def register(ssm_dirs, spm_dirs, pairs) -> tuple[float, float]:
    """Signed robust offset (dpan, dtilt) in radians taking SSM directions into the SPM frame (module docstring).

    ssm_dirs (n, 2), spm_dirs (m, 2): (pan, tilt) radians; pairs: (i in SSM, j in SPM[, cost]) tuples.
    No pairs: (0, 0).
    """
    i, j = _pair_indices(pairs)
    if len(i) == 0:
        return 0.0, 0.0
    ssm_dirs = np.asarray(ssm_dirs, dtype=float).reshape(-1, 2)
    spm_dirs = np.asarray(spm_dirs, dtype=float).reshape(-1, 2)
    dpan = circular_median(spm_dirs[j, 0] - ssm_dirs[i, 0])
    dtilt = float(np.median(spm_dirs[j, 1] - ssm_dirs[i, 1]))
    return dpan, dtilt


def shift(graph: SceneGraph, dpan: float, dtilt: float) -> SceneGraph:
    """A copy of graph with every direction shifted by (dpan, dtilt): pan wrapped, tilt clipped to [-pi/2, pi/2]."""
    out = graph.copy()
    if len(out):
        out.directions[:, 0] = wrap_angle(out.directions[:, 0] + dpan)
        out.directions[:, 1] = np.clip(out.directions[:, 1] + dtilt, -math.pi / 2, math.pi / 2)
    return out


@dataclass
class Registration:
    """Result of :func:`match_registered`: the final pairs (i in SSM, j in SPM, cost), the offset and the SSM
    shifted into the SPM frame (what :func:`spm.merge.merge` should receive)."""

    pairs: list[Pair]
    dpan: float
    dtilt: float
    ssm: SceneGraph
    initial_pairs: list[Pair]


def consensus_pan(ssm: SceneGraph, spm: SceneGraph, cost: np.ndarray, params: SpmParams) -> float | None:
    """The pan offset that the most same-label admissible pairs agree on, or None when there is no such pair.

    Each same-label pair (i, j) with c_ij <= match_threshold votes for wrap(pan_j - pan_i); every SSM node casts one
    vote in all, shared among its pairs; an offset's support is the sum of the votes weighted by a triangular kernel of
    half-width match_radius_deg (1 at the offset, 0 at the radius), on a 1-degree grid, and the best supported offset
    wins (ties: the smallest |offset|): the densest agreement, not the edge of a wide window. Why not the median of the
    first assignment: eq. 3.1 has no pan term, so before registration a chair pairs with any chair at its tilt, and the
    median of such pairs is noise; the offset that the most objects agree on is not."""
    same = (ssm.labels[:, None] == spm.labels[None, :]) & (cost <= params.match_threshold)
    i, j = np.nonzero(same)
    if len(i) == 0:
        return None
    weight = 1.0 / same.sum(axis=1)[i]
    offset_deg = np.degrees(wrap_angle(spm.pan[j] - ssm.pan[i]))
    grid = np.arange(-180, 180)
    votes = np.bincount(np.round(offset_deg).astype(np.int64) % 360, weights=weight, minlength=360)
    r = min(179, int(params.match_radius_deg))
    kernel = 1.0 - np.abs(np.arange(-r, r + 1)) / (r + 1.0)
    window = np.convolve(np.concatenate([votes[-r:], votes, votes[:r]]), kernel, mode="valid")
    support = np.roll(window, 180)  # index 0 of window is offset 0 deg; grid starts at -180
    best = np.flatnonzero(support >= support.max() - 1e-9)
    return math.radians(float(grid[best[np.argmin(np.abs(grid[best]))]]))


def registered_cost(ssm: SceneGraph, spm: SceneGraph, cost: np.ndarray, dpan: float, params: SpmParams) -> np.ndarray:
    """Eq. 3.1's cost once the pan frame is known: the pan difference of the SSM shifted by dpan enters like the
    tilt difference, as an arc (|wrap(pan_i + dpan - pan_j)| cos of the mean tilt, a2 per tau_d), and pairs farther
    apart on the sphere than match_radius_deg are gated out (inf), as are pairs whose eq. 3.1 cost is already above
    match_threshold (inadmissible either way; only the admissible entries are computed)."""
    out = np.full(cost.shape, np.inf)
    i, j = np.nonzero(cost <= params.match_threshold)
    if len(i):
        pan_i = ssm.pan[i] + dpan
        arc = np.abs(wrap_angle(pan_i - spm.pan[j])) * np.cos(0.5 * (ssm.tilt[i] + spm.tilt[j]))
        c = cost[i, j] + (params.match_weights[1] / math.radians(params.edge_radius_deg)) * arc
        far = angular_distance(pan_i, ssm.tilt[i], spm.pan[j], spm.tilt[j]) > math.radians(params.match_radius_deg)
        out[i, j] = np.where(far, np.inf, c)
    return out


def match_registered(ssm: SceneGraph, spm: SceneGraph, params: SpmParams, loops: bool = False) -> Registration:
    """Register the SSM on the SPM and match them (DESIGN.md item 5):
    1. eq. 3.1 costs (no pan term) and the consensus pan offset of the same-label pairs (consensus_pan);
    2. the gated assignment on the costs with that pan (registered_cost): the initial matches;
    3. the signed robust offset (register: medians in pan and tilt) over the initial matches, the SSM shifted by it;
    4. the final gated assignment on the shifted SSM's costs with its pan (offset 0): the final pairs.
    Without any same-label admissible pair there is no registration (offset 0) and no pair."""
    cost_fn = cost_matrix_loops if loops else cost_matrix
    cost = cost_fn(ssm, spm, params)
    pan0 = consensus_pan(ssm, spm, cost, params) if cost.size else None
    if pan0 is None:
        return Registration([], 0.0, 0.0, ssm.copy(), [])
    first = assign(registered_cost(ssm, spm, cost, pan0, params), params.match_threshold)
    dpan, dtilt = register(ssm.directions, spm.directions, first)
    shifted = shift(ssm, dpan, dtilt)
    if loops:
        shifted_cost = cost_fn(shifted, spm, params)
    else:  # only eq. 3.1's tilt term moves with the shift: update it instead of recomputing the whole matrix
        tilt_weight = params.match_weights[1] / math.radians(params.edge_radius_deg)
        moved = np.abs(shifted.tilt[:, None] - spm.tilt[None, :]) - np.abs(ssm.tilt[:, None] - spm.tilt[None, :])
        shifted_cost = cost + tilt_weight * moved
    final_cost = registered_cost(shifted, spm, shifted_cost, 0.0, params)
    final = assign(final_cost, params.match_threshold)
    return Registration(final, dpan, dtilt, shifted, first)
