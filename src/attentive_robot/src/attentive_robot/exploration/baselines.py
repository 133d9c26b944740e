"""Baseline gaze strategies and the "objects found" measures the APF exploration is compared with (Fig. 2.6).

Directions are (pan, tilt) in radians; limits and fields of view are in degrees, like the parameters.
"""

from __future__ import annotations

import math

import numpy as np

from apes_common.geometry import XTION_HFOV_DEG, XTION_VFOV_DEG, angular_distance


def _axis(lo_deg: float, hi_deg: float, spacing_deg: float) -> np.ndarray:
    """Evenly spaced optical-axis positions from lo to hi inclusive, no further apart than spacing."""
    count = max(1, math.ceil((hi_deg - lo_deg) / spacing_deg - 1e-9)) + 1
    return np.radians(np.linspace(lo_deg, hi_deg, count)) if hi_deg > lo_deg else np.radians([lo_deg])


def raster_grid(
    pan_limits_deg: tuple[float, float] = (-90.0, 90.0),
    tilt_limits_deg: tuple[float, float] = (-90.0, 90.0),
    hfov_deg: float = XTION_HFOV_DEG,
    vfov_deg: float = XTION_VFOV_DEG,
    overlap: float = 0.2,
) -> np.ndarray:
    """One boustrophedon pass over the field, (n, 2) rad: rows from the top tilt limit down, the first row from
    the left pan limit (pan positive left) rightwards, each next row reversed. Neighbouring fixations are at
    most (1 - overlap) FOV apart, and the outermost sit on the limits, so consecutive images overlap."""
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap must be in [0, 1), got {overlap}")
    pans = _axis(pan_limits_deg[0], pan_limits_deg[1], hfov_deg * (1.0 - overlap))[::-1]  # left first
    tilts = _axis(tilt_limits_deg[0], tilt_limits_deg[1], vfov_deg * (1.0 - overlap))[::-1]  # top first
    rows = [np.stack([pans if r % 2 == 0 else pans[::-1], np.full(len(pans), t)], axis=-1) for r, t in enumerate(tilts)]
    return np.concatenate(rows)


def raster_scan(n: int, **grid_kwargs) -> np.ndarray:
    """The first n fixations of a raster scan, (n, 2) rad: raster_grid() passes, each pass the previous one
    reversed (the scan turns back where it ended, like a boustrophedon). Keywords go to raster_grid()."""
    grid = raster_grid(**grid_kwargs)
    passes = math.ceil(max(n, 0) / len(grid))
    seq = [grid if k % 2 == 0 else grid[::-1] for k in range(passes)]
    return np.concatenate(seq)[:n] if seq else np.zeros((0, 2))


def random_saccades(
    n: int,
    seed: int = 0,
    pan_limits_deg: tuple[float, float] = (-90.0, 90.0),
    tilt_limits_deg: tuple[float, float] = (-90.0, 90.0),
) -> np.ndarray:
    """n fixations (n, 2) rad drawn uniformly over the field's area on S^2 (pan uniform, sin(tilt) uniform),
    reproducible from seed."""
    rng = np.random.default_rng(seed)
    p0, p1 = np.radians(pan_limits_deg)
    s0, s1 = np.sin(np.radians(tilt_limits_deg))
    pan = rng.uniform(p0, p1, max(n, 0))
    tilt = np.arcsin(np.clip(rng.uniform(s0, s1, max(n, 0)), -1.0, 1.0))
    return np.stack([pan, tilt], axis=-1)


def _first_hits(fixations, object_directions, radius: float) -> np.ndarray:
    """Per object, the 0-based index of the first fixation within radius (inclusive), or -1."""
    fx = np.asarray(fixations, dtype=float).reshape(-1, 2)
    ob = np.asarray(object_directions, dtype=float).reshape(-1, 2)
    if len(fx) == 0 or len(ob) == 0:
        return np.full(len(ob), -1)
    near = angular_distance(ob[:, None, 0], ob[:, None, 1], fx[None, :, 0], fx[None, :, 1]) <= radius
    return np.where(near.any(axis=1), np.argmax(near, axis=1), -1)


def objects_found(fixations, object_directions, radius: float) -> float:
    """Fraction of objects with a fixation within radius (rad) of their direction; 1.0 for no objects."""
    hits = _first_hits(fixations, object_directions, radius)
    return 1.0 if len(hits) == 0 else float(np.mean(hits >= 0))


def movements_until(fixations, object_directions, radius: float, fraction: float) -> int:
    """The number of fixations (movements) after which at least fraction of the objects have been fixated
    within radius (rad); len(fixations) + 1 when that never happens."""
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"fraction must be in [0, 1], got {fraction}")
    hits = _first_hits(fixations, object_directions, radius)
    n_fix = len(np.asarray(fixations, dtype=float).reshape(-1, 2))
    needed = math.ceil(fraction * len(hits) - 1e-9)  # the float product may land a hair above an integer
    if needed <= 0:
        return 0
    found = np.sort(hits[hits >= 0])
    return int(found[needed - 1]) + 1 if len(found) >= needed else n_fix + 1
