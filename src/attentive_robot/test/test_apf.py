"""The APF of eq. 2.3 (docs/design.md, gap 3): value, weights, exact gradient, the ascent and inhibition of return."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from apes_common.geometry import angular_distance
from attentive_robot.exploration.apf import Candidates, PotentialField, candidate_weights, inhibited_mask

R = math.radians
TOL = R(0.05)  # the ascent tolerance the tests use (the explorer's default)


def field(directions_deg, rho_deg, area):
    n = len(directions_deg)
    return PotentialField(
        Candidates(np.radians(directions_deg), np.radians(np.broadcast_to(rho_deg, n)), np.broadcast_to(area, n))
    )


def dist(a, b):
    return float(angular_distance(a[0], a[1], b[0], b[1]))


# -- value and weights ---------------------------------------------------------------------------------------------
def test_single_candidate_peaks_at_one_and_decays_as_a_gaussian_of_the_great_circle_distance():
    f = field([[30.0, 60.0]], 5.0, 0.01)
    assert f.value(R(30), R(60)) == pytest.approx(1.0)
    # 5 deg along the meridian and along the great circle through pan are both d = rho: exp(-1/2).
    assert f.value(R(30), R(65)) == pytest.approx(math.exp(-0.5), rel=1e-9)
    # At tilt 60 a pan offset of x lies (nearly) x * cos(60) away on the sphere, not x.
    p = R(30) + 2.0 * R(5)
    d = float(angular_distance(p, R(60), R(30), R(60)))
    assert d == pytest.approx(R(5), rel=0.01)
    assert f.value(p, R(60)) == pytest.approx(math.exp(-0.5 * (d / R(5)) ** 2), rel=1e-9)


def test_weights_prefer_the_horizon_and_small_candidates_with_the_hand_computed_ratios():
    assert candidate_weights(0.5, 0.02) == pytest.approx(1.0 / (math.exp(0.5) * 0.02))
    assert candidate_weights(-0.5, 0.02) == candidate_weights(0.5, 0.02)  # |tilt|: below the horizon alike
    # Three well-separated candidates (60+ deg apart, rho 3 deg: cross terms ~exp(-200) = 0), so phi at a centre
    # is that candidate's normalised weight: horizon/small A, raised B (tilt 0.5 rad), large C (twice A's area).
    a_dir, b_dir, c_dir = (0.0, 0.0), (60.0, math.degrees(0.5)), (-80.0, 0.0)
    f = field([a_dir, b_dir, c_dir], 3.0, [0.01, 0.01, 0.02])
    pa, pb, pc = (float(f.value(R(p), R(t))) for p, t in (a_dir, b_dir, c_dir))
    assert pa / pb == pytest.approx(math.exp(0.5), rel=1e-9)
    assert pa / pc == pytest.approx(2.0, rel=1e-9)
    total = 1.0 + math.exp(-0.5) + 0.5
    assert pa == pytest.approx(1.0 / total, rel=1e-9)  # normalised by the weight sum


def test_phi_stays_in_unit_interval_and_is_zero_without_candidates():
    rng = np.random.default_rng(3)
    n = 8
    f = PotentialField(Candidates(rng.uniform(-1.2, 1.2, (n, 2)), rng.uniform(0.05, 0.8, n), rng.uniform(1e-4, 1, n)))
    pp, tt = np.meshgrid(np.linspace(-math.pi / 2, math.pi / 2, 61), np.linspace(-math.pi / 2, math.pi / 2, 61))
    v = f.value(pp, tt)
    assert v.shape == pp.shape and np.all(v >= 0) and np.all(v <= 1)
    # Coincident candidates are the only way to reach 1.
    same = field([[10.0, 10.0]] * 3, [5.0, 9.0, 20.0], [0.1, 0.01, 1.0])
    assert same.value(R(10), R(10)) == pytest.approx(1.0)
    empty = PotentialField(Candidates.empty())
    assert np.all(empty.value(pp, tt) == 0) and np.all(empty.gradient(pp, tt) == 0)


def test_huge_weight_ranges_neither_overflow_nor_underflow():
    f = field([[0.0, 0.0], [40.0, 0.0]], 5.0, [1e-300, 1.0])
    assert f.value(0.0, 0.0) == pytest.approx(1.0)
    assert np.all(np.isfinite(f.weights)) and f.weights.sum() == pytest.approx(1.0)


# -- gradient ------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_analytic_gradient_matches_central_differences(seed):
    rng = np.random.default_rng(seed)
    n = 6
    mu = np.stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-1.4, 1.4, n)], axis=-1)
    f = PotentialField(Candidates(mu, rng.uniform(0.05, 0.6, n), rng.uniform(1e-3, 0.5, n)))
    pts = np.stack([rng.uniform(-1.5, 1.5, 300), rng.uniform(-1.45, 1.45, 300)], axis=-1)
    pts = np.concatenate([pts, mu + 1e-7])  # right at the centroids, where d -> 0
    h = 1e-6
    p, t = pts[:, 0], pts[:, 1]
    fd = np.stack(
        [(f.value(p + h, t) - f.value(p - h, t)) / (2 * h), (f.value(p, t + h) - f.value(p, t - h)) / (2 * h)], axis=-1
    )
    g = f.gradient(p, t)
    assert g.shape == (len(pts), 2)
    np.testing.assert_allclose(g, fd, atol=1e-7)
    assert np.abs(g).max() > 0.1  # not trivially zero


def test_gradient_vanishes_at_an_isolated_centroid_and_points_to_it():
    f = field([[20.0, -10.0]], 6.0, 0.05)
    np.testing.assert_allclose(f.gradient(R(20), R(-10)), [0.0, 0.0], atol=1e-15)
    g = f.gradient(R(14), R(-10))
    assert g[0] > 0 and abs(g[1]) < abs(g[0])  # pan increases toward the centroid


# -- ascent --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("tilt_deg", [0.0, 45.0, -70.0])
@pytest.mark.parametrize("scaled,gain", [(True, 1.0), (True, 0.5), (False, 0.02)])
def test_one_gaussian_ascent_ends_at_its_centroid(tilt_deg, scaled, gain):
    centre = (R(25), R(tilt_deg))
    f = field([[25.0, tilt_deg]], 8.0, 0.02)
    r = f.ascend((R(15), R(tilt_deg - 6)), gain=gain, scaled=scaled, tol=TOL, max_iterations=2000)
    assert r.reason == "step" and r.converged
    # The plain coordinate-gradient step shrinks near the peak (and in pan by cos^2 tilt more), so it stops
    # once gain * curvature * error < tol: the reason the scaled step is the default.
    allowed = TOL if scaled else TOL / (gain * math.cos(R(tilt_deg)) ** 2 / R(8) ** 2)
    assert dist(r.direction, centre) < allowed
    assert r.value == pytest.approx(float(f.value(*r.direction)))
    np.testing.assert_allclose(r.path[0], [R(15), R(tilt_deg - 6)])
    np.testing.assert_allclose(r.path[-1], r.direction)
    assert len(r.path) == r.iterations + 1


def test_two_separated_gaussians_ascent_ends_at_the_nearer_basins_centroid():
    f = field([[-40.0, 0.0], [40.0, 10.0]], 6.0, 0.02)
    left = f.ascend((R(-30), R(5)), tol=TOL)
    right = f.ascend((R(30), R(0)), tol=TOL)
    assert dist(left.direction, (R(-40), 0.0)) < TOL
    assert dist(right.direction, (R(40), R(10))) < TOL
    # Even far out, where phi underflows, the log-domain step still heads for the nearer one.
    far = f.ascend((R(85), R(-80)), tol=TOL)
    assert far.converged and dist(far.direction, (R(40), R(10))) < TOL


def _equator_profile_max(pans, rhos, weights, bracket):
    """The maximum of phi along the equator, computed independently of the module: on the equator d = |dpan|."""
    pans, rhos, weights = (np.asarray(x, dtype=float) for x in (pans, rhos, weights))

    def neg(p):
        return -float(np.sum(weights * np.exp(-((p - pans) ** 2) / (2 * rhos**2))))

    return minimize_scalar(neg, bounds=bracket, method="bounded", options={"xatol": 1e-10}).x


def test_overlapping_equal_pair_ends_between_at_the_analytic_maximum():
    # Two equal Gaussians 1.2 rho apart (< 2 rho: one mode, midway by symmetry).
    rho = 10.0
    f = field([[-6.0, 0.0], [6.0, 0.0]], rho, 0.02)
    expected = _equator_profile_max(np.radians([-6, 6]), np.radians([rho, rho]), [1, 1], (R(-6), R(6)))
    assert expected == pytest.approx(0.0, abs=1e-8)
    r = f.ascend((R(-20), R(0)), tol=TOL)
    assert dist(r.direction, (expected, 0.0)) < TOL
    assert abs(r.tilt) < 1e-12  # symmetric about the equator: no drift off it


def test_overlapping_unequal_pair_ends_at_the_analytic_maximum_not_at_a_centroid():
    # Same tilt, areas 0.01 and 0.02: weights 2:1; 1.2 rho apart, the single mode is pulled off both centres.
    rho = 10.0
    f = field([[-6.0, 0.0], [6.0, 0.0]], rho, [0.01, 0.02])
    expected = _equator_profile_max(np.radians([-6, 6]), np.radians([rho, rho]), [2.0, 1.0], (R(-6), R(6)))
    assert R(-6) + R(1) < expected < -R(0.5)
    for start in ((R(25), R(0)), (R(-25), R(0))):
        r = f.ascend(start, tol=TOL)
        assert dist(r.direction, (expected, 0.0)) < TOL


def test_ascent_respects_the_field_limits_and_stops_against_them():
    # The centroid lies beyond the pan limit: the projected ascent slides to the limit and stops there.
    f = field([[110.0, 20.0]], 15.0, 0.05)
    r = f.ascend((0.0, 0.0), tol=TOL)
    assert r.converged
    assert r.pan == pytest.approx(math.pi / 2)
    # The nearest point of the meridian pan = 90 deg to the centroid (not tilt 20: great circles bend).
    expected_tilt = math.atan2(math.sin(R(20)), math.cos(R(20)) * math.sin(R(110)))
    assert abs(r.tilt - expected_tilt) < TOL
    assert np.all(np.abs(r.path) <= math.pi / 2 + 1e-15)
    narrow = f.ascend((0.0, 0.0), pan_limits=(R(-30), R(30)), tilt_limits=(R(-10), R(10)), tol=TOL)
    assert (narrow.pan, narrow.tilt) == pytest.approx((R(30), R(10)))


def test_step_bound_limits_every_iteration():
    f = field([[80.0, 0.0]], 20.0, 0.05)
    r = f.ascend((R(-80), 0.0), max_step=R(2.0), tol=TOL)
    steps = angular_distance(r.path[:-1, 0], r.path[:-1, 1], r.path[1:, 0], r.path[1:, 1])
    assert np.all(steps <= R(2.0) + 1e-12)
    assert r.iterations >= 80  # 160 deg at <= 2 deg a step


def test_ascent_without_candidates_returns_the_clipped_start_without_nan():
    r = PotentialField(Candidates.empty()).ascend((R(120), R(-100)))
    assert r.reason == "empty" and r.iterations == 0
    assert (r.pan, r.tilt) == pytest.approx((math.pi / 2, -math.pi / 2))
    assert r.value == 0.0


def test_the_ascent_takes_its_settings_from_the_explorer_params():
    from attentive_robot.exploration.explorer import ExplorerParams

    f = field([[110.0, 20.0]], 15.0, 0.05)
    narrow = ExplorerParams(pan_limits_deg=(-30.0, 30.0), tilt_limits_deg=(-10.0, 10.0))
    r = f.ascend((0.0, 0.0), narrow)
    assert (r.pan, r.tilt) == pytest.approx((R(30), R(10)))
    # A keyword replaces its setting: the pan limit is 90 deg again, the tilt limit still the params'.
    wide = f.ascend((0.0, 0.0), narrow, pan_limits=(-math.pi / 2, math.pi / 2))
    assert wide.pan == pytest.approx(math.pi / 2) and wide.tilt == pytest.approx(R(10))
    r = field([[80.0, 0.0]], 20.0, 0.05).ascend((R(-80), 0.0), ExplorerParams(max_step_deg=2.0))
    steps = angular_distance(r.path[:-1, 0], r.path[:-1, 1], r.path[1:, 0], r.path[1:, 1])
    assert np.all(steps <= R(2.0) + 1e-12) and r.iterations >= 80
    assert f.ascend((0.0, 0.0), ExplorerParams(max_iterations=3)).iterations == 3
    # Without params: the shipped explorer's settings.
    shipped, default = f.ascend((0.1, 0.2), ExplorerParams()), f.ascend((0.1, 0.2))
    assert np.array_equal(shipped.path, default.path)


def test_ascent_is_deterministic():
    rng = np.random.default_rng(7)
    f = PotentialField(Candidates(rng.uniform(-1, 1, (10, 2)), rng.uniform(0.05, 0.4, 10), rng.uniform(0.01, 1, 10)))
    a, b = f.ascend((0.1, 0.2)), f.ascend((0.1, 0.2))
    assert a.direction == b.direction and np.array_equal(a.path, b.path)


@settings(max_examples=60, deadline=None)
@given(
    data=st.lists(
        st.tuples(st.floats(-100, 100), st.floats(-90, 90), st.floats(0.5, 60), st.floats(1e-5, 2.0)),
        min_size=0,
        max_size=12,
    ),
    start=st.tuples(st.floats(-180, 180), st.floats(-90, 90)),
    gain=st.floats(0.05, 3.0),
    scaled=st.booleans(),
)
def test_ascent_from_anywhere_terminates_within_the_bound_inside_the_limits(data, start, gain, scaled):
    arr = np.array(data, dtype=float).reshape(-1, 4)
    f = PotentialField(Candidates(np.radians(arr[:, :2]), np.radians(arr[:, 2]), arr[:, 3]))
    r = f.ascend(np.radians(start), gain=gain, scaled=scaled, max_iterations=150)
    assert r.iterations <= 150
    assert np.all(np.isfinite(r.path)) and math.isfinite(r.value)
    assert np.all(np.abs(r.path[:, 0]) <= math.pi / 2) and np.all(np.abs(r.path[:, 1]) <= math.pi / 2)
    assert 0.0 <= r.value <= 1.0
    if scaled and gain <= 1.0 and r.converged:
        # The mean-shift step never descends (up to float noise in flat regions).
        v = f.value(r.path[:, 0], r.path[:, 1])
        assert v[-1] >= v[0] - 1e-9


# -- inhibition of return (eq. 2.2) ----------------------------------------------------------------------------------
def test_inhibition_takes_exactly_the_candidates_within_the_radius_of_any_past_fixation():
    eps = R(25)
    fixations = [(0.0, 0.0), (R(60), R(30))]
    cands = np.array(
        [
            (R(24.99), 0.0),  # just inside the first
            (R(25.01), 0.0),  # just outside the first
            (0.0, R(-24.99)),  # inside, along the meridian
            (R(60), R(30 + 24.99)),  # just inside the second
            (R(60), R(30 - 25.01)),  # just outside the second
            (R(-60), 0.0),  # far from both
        ]
    )
    assert inhibited_mask(cands, fixations, eps).tolist() == [True, False, True, True, False, False]
    # At tilt 60 a pan offset of 40 deg is less than 25 deg on the sphere: distances are great-circle ones.
    assert inhibited_mask([(R(40), R(60))], [(0.0, R(60))], eps).tolist() == [True]
    assert inhibited_mask(cands, [], eps).tolist() == [False] * 6
    assert inhibited_mask(np.zeros((0, 2)), fixations, eps).shape == (0,)


def test_candidates_validate_their_arrays():
    c = Candidates([[0.1, 0.2], [0.3, 0.4]], [0.1, 0.2], [0.01, 0.02], ids=[7, 9])
    assert len(c) == 2 and c.ids.tolist() == [7, 9]
    assert c.subset([False, True]).ids.tolist() == [9]
    assert Candidates([[0.1, 0.2]], [0.1], [0.01]).ids.tolist() == [0]
    with pytest.raises(ValueError, match="length"):
        Candidates([[0.1, 0.2]], [0.1, 0.2], [0.01])
    with pytest.raises(ValueError, match="angular_radius"):
        Candidates([[0.1, 0.2]], [0.0], [0.01])
    with pytest.raises(ValueError, match="solid_angle"):
        Candidates([[0.1, 0.2]], [0.1], [-1.0])
    with pytest.raises(ValueError, match="finite"):
        Candidates([[np.nan, 0.2]], [0.1], [0.01])
    with pytest.raises(ValueError):
        field([[0.0, 0.0]], 5.0, 0.01).ascend((0.0, 0.0), gain=0.0)
