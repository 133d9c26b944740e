"""SSM -> SPM registration by the signed robust offset of the matched pairs (docs/design.md, gap 5, replacing eq. 3.5).

The offset (dpan, dtilt) is what must be ADDED to an SSM direction to express it in the SPM frame:

    dpan  = circular median of wrap(pan_spm - pan_ssm)   over matched pairs, in [-pi, pi)
    dtilt = median of (tilt_spm - tilt_ssm)

The pan median is taken on the circle: the wrapped differences are re-wrapped around a reference (the difference
with the least summed circular deviation to the others), their plain median taken and the reference added back. For
offsets away from +-pi this equals the median of the wrapped differences; near +-pi it stays correct where a plain
median of values split between -pi and +pi would not.

Planar registration (beyond the thesis; used when the depth camera gave the nodes ranges): between base points the
robot turns AND moves, so one offset of viewing directions leaves near objects with a parallax of 10-25 deg, and
two same-label neighbours (two monitors, two chairs) are then told apart by nothing. With ranges, the nodes are
points in their head frames and the base's move between base points is a rigid motion of the floor plane: a yaw
and a translation (tx, ty), the head's height staying the same. :func:`register_planar` estimates it from the
initial matches by RANSAC over pairs of matches (two correspondences fix a planar motion; the hypothesis with the
most matches within ``match_distance_m`` wins, ties by the smaller summed residual) and refits it on the inliers
(weighted 2-D Kabsch); at least 3 inliers are required, else the offset of viewing directions is used. The SSM's
nodes with a range are then moved by the motion (direction and range recomputed from the moved point), those
without only turned by the yaw; and a pair whose two nodes have ranges is gated out when their points are farther
apart than ``match_distance_m``.

Those initial matches come from viewing directions, which a move of a few metres changes by tens of degrees: from
a base point far from the last one, the consensus pan and the 25-degree gate leave two or three pairs, too few for
the motion, and the base point's objects enter the SPM again (on random places, 2 matches of 6 common objects).
So, with ranges, the motion is first sought among the points alone (:func:`register_by_labels`): every pair of
same-label correspondences (named labels, heights within ``match_distance_m``, their two distances within it of
each other) is a hypothesis, and the one under which the most SSM and SPM nodes find a same-label partner within
``match_distance_m`` wins, as above. Only when it finds fewer than 3 inliers does the direction-based path run.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from apes_common.geometry import angular_distance, vector_to_direction, wrap_angle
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


MAX_HYPOTHESES = 2000  # RANSAC hypotheses of register_planar (all pairs of matches up to 63 matches)


def _planar_fit(zp: np.ndarray, zq: np.ndarray) -> tuple[complex, complex]:
    """Least-squares planar motion z -> turn z + t (|turn| = 1) taking points zp onto zq, as complex x + iy (2-D
    Kabsch: turn is the phase of sum conj(zp - mean) (zq - mean))."""
    cp, cq = zp.mean(), zq.mean()
    s = complex(np.sum(np.conj(zp - cp) * (zq - cq)))
    turn = s / abs(s) if abs(s) > 0 else 1.0 + 0j
    return turn, cq - turn * cp


def _pair_motions(zp: np.ndarray, zq: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The planar motion z -> turn z + t that each pair of correspondences (a, b) fixes (points as complex x + iy):
    turn = e^(i yaw) turns zp_b - zp_a onto zq_b - zq_a (no turn where the two points coincide), t maps the pair's
    midpoints."""
    turn = (zq[b] - zq[a]) * np.conj(zp[b] - zp[a])
    size = np.abs(turn)
    turn = np.where(size > 0, turn / np.maximum(size, 1e-300), 1.0)
    return turn, 0.5 * (zq[a] + zq[b]) - turn * 0.5 * (zp[a] + zp[b])


def register_planar(ssm_points, spm_points, pairs, inlier_m: float, min_inliers: int = 3):
    """The planar motion (yaw rad, (tx, ty) m) taking SSM head-frame points onto the SPM's (module docstring), or
    None when fewer than min_inliers matched pairs with both points known agree within inlier_m.

    ssm_points (n, 3), spm_points (m, 3): metres, NaN rows unknown; pairs: (i in SSM, j in SPM[, cost]) tuples."""
    i, j = _pair_indices(pairs)
    if len(i) == 0:
        return None
    p = np.asarray(ssm_points, dtype=float).reshape(-1, 3)[i, :2]
    q = np.asarray(spm_points, dtype=float).reshape(-1, 3)[j, :2]
    known = np.isfinite(p).all(axis=1) & np.isfinite(q).all(axis=1)
    p, q = p[known], q[known]
    k = len(p)
    if k < max(2, min_inliers):
        return None
    # every pair of correspondences (a, b) fixes a hypothesis: the yaw turning p_b - p_a onto q_b - q_a; beyond
    # MAX_HYPOTHESES pairs a fixed-seed sample of them (a 200-node SSM has 19900), so the result stays reproducible
    a, b = np.triu_indices(k, 1)
    if len(a) > MAX_HYPOTHESES:
        pick = np.random.default_rng(0).choice(len(a), MAX_HYPOTHESES, replace=False)
        a, b = a[pick], b[pick]
    # planar points as complex numbers: the motion is z -> e^(i yaw) z + t
    zp, zq = p[:, 0] + 1j * p[:, 1], q[:, 0] + 1j * q[:, 1]
    turn, t = _pair_motions(zp, zq, a, b)
    residual = np.abs(turn[:, None] * zp[None, :] + t[:, None] - zq[None, :])  # (hypotheses, k)
    inliers = residual <= inlier_m
    support = inliers.sum(axis=1)
    spread = np.where(inliers, residual, 0.0).sum(axis=1)
    best = int(np.lexsort((spread, -support))[0])
    if support[best] < min_inliers:
        return None
    keep = inliers[best]
    for _ in range(3):  # refit on the inliers, re-select them against the refit
        fit_turn, fit_t = _planar_fit(zp[keep], zq[keep])
        new = np.abs(fit_turn * zp + fit_t - zq) <= inlier_m
        if new.sum() < min_inliers or np.array_equal(new, keep):
            break
        keep = new
    return float(np.angle(fit_turn)), np.array([fit_t.real, fit_t.imag])


def register_by_labels(
    ssm: SceneGraph, spm: SceneGraph, inlier_m: float, unknown: str = "unknown", min_inliers: int = 3
):
    """The planar motion (yaw rad, (tx, ty) m) taking the SSM's points onto the SPM's, found from the labels and
    points alone (module docstring), or None when no hypothesis has min_inliers inliers.

    Correspondences: pairs (i, j) of one label other than unknown, both with a point, heights (z) within inlier_m.
    A hypothesis is two correspondences with distinct nodes whose SSM points lie at least inlier_m apart and whose
    two distances agree within inlier_m (a rigid motion keeps distances); beyond MAX_HYPOTHESES a fixed-seed sample.
    Its support is the smaller of the numbers of distinct SSM and SPM nodes of the correspondences it brings within
    inlier_m (horizontally); the best support wins, ties by the smaller summed residual, then it is refitted on its
    inliers (2-D Kabsch) as register_planar does."""
    p, q = ssm.points, spm.points
    known_p, known_q = np.isfinite(p).all(axis=1), np.isfinite(q).all(axis=1)
    same = (ssm.labels[:, None] == spm.labels[None, :]) & (ssm.labels[:, None] != unknown)
    same &= known_p[:, None] & known_q[None, :]
    same &= np.abs(np.nan_to_num(p[:, 2])[:, None] - np.nan_to_num(q[:, 2])[None, :]) <= inlier_m
    ci, cj = np.nonzero(same)
    zp, zq = p[ci, 0] + 1j * p[ci, 1], q[cj, 0] + 1j * q[cj, 1]
    a, b = np.triu_indices(len(ci), 1)
    span_p, span_q = np.abs(zp[b] - zp[a]), np.abs(zq[b] - zq[a])
    ok = (ci[a] != ci[b]) & (cj[a] != cj[b]) & (span_p >= inlier_m) & (np.abs(span_p - span_q) <= inlier_m)
    a, b = a[ok], b[ok]
    if len(a) == 0:
        return None
    if len(a) > MAX_HYPOTHESES:
        pick = np.random.default_rng(0).choice(len(a), MAX_HYPOTHESES, replace=False)
        a, b = a[pick], b[pick]
    turn, t = _pair_motions(zp, zq, a, b)  # spans are >= inlier_m > 0
    residual = np.abs(turn[:, None] * zp[None, :] + t[:, None] - zq[None, :])  # (hypotheses, correspondences)
    inliers = residual <= inlier_m
    h, k = np.nonzero(inliers)
    has_i = np.zeros((len(a), len(ssm)), dtype=bool)
    has_j = np.zeros((len(a), len(spm)), dtype=bool)
    has_i[h, ci[k]] = True
    has_j[h, cj[k]] = True
    support = np.minimum(has_i.sum(axis=1), has_j.sum(axis=1))
    spread = np.where(inliers, residual, 0.0).sum(axis=1)
    best = int(np.lexsort((spread, -support))[0])
    if support[best] < min_inliers:
        return None
    keep = inliers[best]
    fit_turn, fit_t = _planar_fit(zp[keep], zq[keep])
    for _ in range(3):  # re-select the inliers against the refit, refit on them
        new = np.abs(fit_turn * zp + fit_t - zq) <= inlier_m
        if new.sum() < min_inliers or np.array_equal(new, keep):
            break
        keep = new
        fit_turn, fit_t = _planar_fit(zp[keep], zq[keep])
    return float(np.angle(fit_turn)), np.array([fit_t.real, fit_t.imag])


def move_planar(graph: SceneGraph, yaw: float, translation) -> SceneGraph:
    """A copy of graph moved by a planar motion: nodes with a range as points (direction and range recomputed), the
    others turned by yaw (tilt kept)."""
    out = graph.copy()
    if not len(out):
        return out
    known = np.isfinite(out.ranges)
    out.directions[:, 0] = wrap_angle(out.directions[:, 0] + yaw)
    if known.any():
        pts = graph.points[known]
        tx, ty = (float(x) for x in translation)
        xy = np.exp(1j * yaw) * (pts[:, 0] + 1j * pts[:, 1]) + complex(tx, ty)
        moved = np.column_stack([xy.real, xy.imag, pts[:, 2]])
        pan, tilt = vector_to_direction(moved)
        out.directions[known, 0] = pan
        out.directions[known, 1] = tilt
        out.ranges[known] = np.linalg.norm(moved, axis=1)
    return out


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
    translation: tuple[float, float] | None = None  # (tx, ty) m of a planar registration; None: directions only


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


def gate_distance(cost: np.ndarray, ssm: SceneGraph, spm: SceneGraph, limit_m: float) -> np.ndarray:
    """cost with the pairs whose two nodes both have a point and lie farther apart than limit_m made inf (only the
    admissible, finite entries are measured)."""
    i, j = np.nonzero(np.isfinite(cost))
    d = np.linalg.norm(ssm.points[i] - spm.points[j], axis=1)  # NaN where a range is unknown: kept
    far = d > limit_m
    out = cost.copy()
    out[i[far], j[far]] = np.inf
    return out


def match_registered(ssm: SceneGraph, spm: SceneGraph, params: SpmParams, loops: bool = False) -> Registration:
    """Register the SSM on the SPM and match them (docs/design.md, gap 5):
    0. when the nodes have ranges and params.use_ranges: the planar motion from labels and points alone
       (register_by_labels); found, it is step 3's motion, the initial matches are empty and steps 1-2 are skipped;
    1. eq. 3.1 costs (no pan term) and the consensus pan offset of the same-label pairs (consensus_pan);
    2. the gated assignment on the costs with that pan (registered_cost): the initial matches;
    3. the signed robust offset (register: medians in pan and tilt) over the initial matches, the SSM shifted by it;
       or, when the nodes have ranges and params.use_ranges, the planar motion (register_planar), the SSM
       moved by it (move_planar) and the pairs farther apart than match_distance_m gated out;
    4. the final gated assignment on the shifted SSM's costs with its pan (offset 0): the final pairs.
    Without any same-label admissible pair there is no registration (offset 0) and no pair."""
    cost_fn = cost_matrix_loops if loops else cost_matrix
    cost = cost_fn(ssm, spm, params)
    planar = None
    if params.use_ranges and cost.size:
        planar = register_by_labels(ssm, spm, params.match_distance_m)
    first: list[Pair] = []
    if planar is None:
        pan0 = consensus_pan(ssm, spm, cost, params) if cost.size else None
        if pan0 is None:
            return Registration([], 0.0, 0.0, ssm.copy(), [])
        first = assign(registered_cost(ssm, spm, cost, pan0, params), params.match_threshold)
        if params.use_ranges:
            planar = register_planar(ssm.points, spm.points, first, params.match_distance_m)
    if planar is not None:
        dpan, dtilt, translation = planar[0], 0.0, (float(planar[1][0]), float(planar[1][1]))
        shifted = move_planar(ssm, dpan, planar[1])
    else:
        dpan, dtilt = register(ssm.directions, spm.directions, first)
        translation, shifted = None, shift(ssm, dpan, dtilt)
    if loops:
        shifted_cost = cost_fn(shifted, spm, params)
    else:  # only eq. 3.1's tilt term moves with the shift: update it instead of recomputing the whole matrix
        tilt_weight = params.match_weights[1] / math.radians(params.edge_radius_deg)
        moved = np.abs(shifted.tilt[:, None] - spm.tilt[None, :]) - np.abs(ssm.tilt[:, None] - spm.tilt[None, :])
        shifted_cost = cost + tilt_weight * moved
    final_cost = registered_cost(shifted, spm, shifted_cost, 0.0, params)
    if planar is not None:
        final_cost = gate_distance(final_cost, shifted, spm, params.match_distance_m)
    final = assign(final_cost, params.match_threshold)
    return Registration(final, dpan, dtilt, shifted, first, translation)


def base_pose(reg: Registration | None) -> tuple[float, float, float, bool]:
    """(x, y, yaw, planar): the base at the registered base point in the SPM's frame (the place frame: the first base
    point's), from the registration's motion of the SSM into it (a point p of the SSM lies at R(yaw) p + (x, y) in
    the place); planar False: directions only, the turn known and the translation not (0, 0). None (the first base
    point): the place frame's origin."""
    if reg is None:
        return 0.0, 0.0, 0.0, True
    if reg.translation is None:
        return 0.0, 0.0, float(reg.dpan), False
    return float(reg.translation[0]), float(reg.translation[1]), float(reg.dpan), True


def place_in_base(x: float, y: float, yaw: float) -> tuple[float, float, float]:
    """The place frame's origin and heading in the base's frame, for a base at (x, y, yaw) in the place: the
    inverse motion (what tf's base_link -> place transform is)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return -(c * x + s * y), -(-s * x + c * y), -yaw
