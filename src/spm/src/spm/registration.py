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

from apes_common.geometry import wrap_angle
from spm.graph import SceneGraph
from spm.matching import Pair, match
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


def match_registered(ssm: SceneGraph, spm: SceneGraph, params: SpmParams, loops: bool = False) -> Registration:
    """Match, estimate the offset from the matches, shift the SSM into the SPM frame, match again (final pairs)."""
    first = match(ssm, spm, params, loops=loops)
    dpan, dtilt = register(ssm.directions, spm.directions, first)
    shifted = shift(ssm, dpan, dtilt)
    final = match(shifted, spm, params, loops=loops)
    return Registration(final, dpan, dtilt, shifted, first)
