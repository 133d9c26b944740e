"""Scanpath measures (path length, shortest open path, path ratio) and the baseline strategies they compare with."""

import itertools
import math

import numpy as np
import pytest

from apes_common.geometry import PinholeCamera, angular_distance
from attentive_robot.exploration.baselines import (
    movements_until,
    objects_found,
    random_saccades,
    raster_grid,
    raster_scan,
)
from attentive_robot.exploration.explorer import CoverageGrid
from attentive_robot.exploration.scanpath import distance_matrix, path_length, path_ratio, shortest_open_path

R = math.radians


def random_directions(rng, n):
    return np.stack([rng.uniform(-math.pi / 2, math.pi / 2, n), rng.uniform(-1.3, 1.3, n)], axis=-1)


def brute_force(directions, start_fixed):
    dist = distance_matrix(directions)
    n = len(directions)
    best = math.inf
    perms = ((0,) + p for p in itertools.permutations(range(1, n))) if start_fixed else itertools.permutations(range(n))
    for order in perms:
        best = min(best, sum(dist[a, b] for a, b in zip(order[:-1], order[1:], strict=True)))
    return best


def check_order(order, directions, length, start_fixed):
    assert sorted(order) == list(range(len(directions)))
    if start_fixed:
        assert order[0] == 0
    assert path_length(np.asarray(directions)[order]) == pytest.approx(length, rel=1e-12)


# -- path length ---------------------------------------------------------------------------------------------------
def test_path_length_of_hand_computed_sequences():
    # Along the equator, 3 points 10 deg apart: 20 deg.
    assert path_length(np.radians([[0, 0], [10, 0], [20, 0]])) == pytest.approx(R(20))
    # Up a meridian and back: 30 + 30.
    assert path_length(np.radians([[40, 0], [40, 30], [40, 0]])) == pytest.approx(R(60))
    # Over the pole: (0, 80) -> (180, 80) is 20 deg on the sphere, not 180 deg of pan.
    assert path_length(np.radians([[0, 80], [180, 80]])) == pytest.approx(R(20))
    # At tilt 60, 10 deg of pan is ~5 deg: the great circle, a hair shorter than the parallel.
    d = path_length(np.radians([[0, 60], [10, 60]]))
    assert d == pytest.approx(2 * math.asin(math.cos(R(60)) * math.sin(R(5))))
    assert path_length([]) == 0.0 and path_length([[0.1, 0.2]]) == 0.0


# -- shortest open path --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("start_fixed", [True, False])
@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7])
def test_exact_matches_brute_force_on_random_small_sets(n, start_fixed):
    rng = np.random.default_rng(100 + n)
    for _ in range(3):
        d = random_directions(rng, n)
        order, length = shortest_open_path(d, start_fixed=start_fixed, method="exact")
        check_order(order, d, length, start_fixed)
        assert length == pytest.approx(brute_force(d, start_fixed), rel=1e-12)


@pytest.mark.parametrize("start_fixed", [True, False])
@pytest.mark.parametrize("n", [10, 11, 12])
def test_lkh_matches_exact_on_ten_to_twelve(n, start_fixed):
    rng = np.random.default_rng(200 + n)
    for _ in range(2):
        d = random_directions(rng, n)
        exact_order, exact = shortest_open_path(d, start_fixed=start_fixed, method="exact")
        lkh_order, lkh = shortest_open_path(d, start_fixed=start_fixed, method="lkh")
        check_order(lkh_order, d, lkh, start_fixed)
        # Integer scaling (1e-5 rad) may let LKH pick a tie-equivalent path; never a longer one beyond that.
        assert lkh == pytest.approx(exact, abs=n * 1e-5)


def test_auto_uses_lkh_beyond_twelve_and_stays_optimal_where_checkable():
    rng = np.random.default_rng(9)
    d = random_directions(rng, 14)
    order, length = shortest_open_path(d)  # 14 > 12: LKH
    check_order(order, d, length, True)
    assert length == pytest.approx(shortest_open_path(d, method="exact")[1], abs=1e-4)
    big = random_directions(rng, 49)
    order, length = shortest_open_path(big)
    check_order(order, big, length, True)
    assert length < path_length(big)  # random order is far from shortest


def test_shortest_path_of_a_shuffled_line_is_the_line():
    # Points along the equator at 0, 10, ..., 50 deg given out of order, starting at 0: the answer walks the line.
    pans = [0, 30, 10, 50, 20, 40]
    d = np.radians([[p, 0] for p in pans])
    order, length = shortest_open_path(d)
    assert [pans[i] for i in order] == [0, 10, 20, 30, 40, 50]
    assert length == pytest.approx(R(50))
    # Starting in the middle (20) it must go to one end and come back over part of the line: 20 + 50.
    mid = np.radians([[p, 0] for p in [20, 0, 10, 30, 40, 50]])
    assert shortest_open_path(mid)[1] == pytest.approx(R(20 + 50))
    assert shortest_open_path(mid, start_fixed=False)[1] == pytest.approx(R(50))


def test_shortest_open_path_degenerate_inputs():
    assert shortest_open_path([]) == ([], 0.0)
    assert shortest_open_path([[0.1, 0.2]]) == ([0], 0.0)
    order, length = shortest_open_path([[0.0, 0.0], [R(10), 0.0]], method="lkh")
    assert order == [0, 1] and length == pytest.approx(R(10))
    with pytest.raises(ValueError, match="method"):
        shortest_open_path([[0.0, 0.0]], method="greedy")
    with pytest.raises(ValueError, match="limited"):
        shortest_open_path(np.zeros((17, 2)), method="exact")
    with pytest.raises(ValueError, match="finite"):
        path_length([[np.nan, 0.0], [0.0, 0.0]])


def test_path_ratio_by_hand():
    # A zig-zag on the equator 0 -> 20 -> 10 -> 30: 20 + 10 + 20 = 50 against 0 -> 10 -> 20 -> 30 = 30.
    assert path_ratio(np.radians([[0, 0], [20, 0], [10, 0], [30, 0]])) == pytest.approx(50 / 30)
    assert path_ratio(np.radians([[0, 0], [10, 0], [20, 0]])) == pytest.approx(1.0)
    assert path_ratio([[0.1, 0.1], [0.1, 0.1]]) == 1.0 and path_ratio([]) == 1.0
    rng = np.random.default_rng(4)
    for n in (5, 20):
        assert path_ratio(random_directions(rng, n)) >= 1.0


# -- baselines -----------------------------------------------------------------------------------------------------
def test_raster_grid_is_a_boustrophedon_inside_the_limits_that_covers_the_field():
    grid = raster_grid()
    deg = np.degrees(grid)
    assert np.all(np.abs(deg) <= 90 + 1e-9)
    # 180 deg at <= 0.8 * 58 = 46.4 deg spacing: 5 columns; at <= 36 deg: 6 rows.
    assert len(grid) == 30
    assert deg[0] == pytest.approx([90, 90])  # top-left: pan positive left
    rows = deg.reshape(6, 5, 2)
    assert np.all(np.diff(rows[:, 0, 1]) < 0)  # rows go down
    np.testing.assert_allclose(rows[0, :, 0], [90, 45, 0, -45, -90])
    np.testing.assert_allclose(rows[1, :, 0], [-90, -45, 0, 45, 90])  # the next row turns back
    steps = angular_distance(grid[:-1, 0], grid[:-1, 1], grid[1:, 0], grid[1:, 1])
    assert steps.max() <= R(46.4) + 1e-9  # never a jump across the field
    cover = CoverageGrid((R(-90), R(90)), (R(-90), R(90)), R(5), PinholeCamera.from_fov(640, 480, 58.0, 45.0))
    for p, t in grid:
        cover.mark_view(p, t)
    assert cover.complete


def test_raster_scan_yields_the_first_n_and_turns_back_after_a_pass():
    grid = raster_grid()
    scan = raster_scan(49)
    assert scan.shape == (49, 2)
    np.testing.assert_array_equal(scan[:30], grid)
    np.testing.assert_array_equal(scan[30:], grid[::-1][:19])
    assert raster_scan(0).shape == (0, 2)
    small = raster_scan(4, pan_limits_deg=(-20.0, 20.0), tilt_limits_deg=(0.0, 0.0))
    np.testing.assert_allclose(np.degrees(small), [[20, 0], [-20, 0], [-20, 0], [20, 0]])


def test_random_saccades_are_seeded_and_inside_the_limits():
    a = random_saccades(49, seed=3)
    assert a.shape == (49, 2)
    np.testing.assert_array_equal(a, random_saccades(49, seed=3))
    assert not np.array_equal(a, random_saccades(49, seed=4))
    b = random_saccades(2000, seed=1, pan_limits_deg=(-30.0, 60.0), tilt_limits_deg=(-10.0, 45.0))
    deg = np.degrees(b)
    assert deg[:, 0].min() >= -30 and deg[:, 0].max() <= 60 and deg[:, 1].min() >= -10 and deg[:, 1].max() <= 45
    # Uniform over the area: sin(tilt) is uniform, so its mean sits midway between the limits' sines.
    assert np.mean(np.sin(b[:, 1])) == pytest.approx((math.sin(R(-10)) + math.sin(R(45))) / 2, abs=0.02)


def test_objects_found_and_movements_until_by_hand():
    objects = np.radians([[0, 0], [40, 0], [-40, 20], [80, 80]])
    fixations = np.radians([[1, 0], [-39, 20], [-40, 21], [40, 24.99], [0, 0]])
    eps = R(25)
    # Objects 0, 1 (24.99 deg from fixation 3) and 2 are hit; 3 never.
    assert objects_found(fixations, objects, eps) == pytest.approx(0.75)
    assert objects_found(fixations[:1], objects, eps) == pytest.approx(0.25)
    assert objects_found([], objects, eps) == 0.0
    assert objects_found(fixations, [], eps) == 1.0
    assert movements_until(fixations, objects, eps, 0.25) == 1
    assert movements_until(fixations, objects, eps, 0.5) == 2
    assert movements_until(fixations, objects, eps, 0.75) == 4
    assert movements_until(fixations, objects, eps, 1.0) == 6  # never: len + 1
    assert movements_until(fixations, objects, eps, 0.0) == 0
    # 0.07 of 100 objects is 7 even though 0.07 * 100 = 7.000000000000001 in floats.
    line = np.radians([[-90 + 1.8 * k, 0] for k in range(100)])
    assert movements_until(line, line, R(0.5), 0.07) == 7
    with pytest.raises(ValueError):
        movements_until(fixations, objects, eps, 1.5)
