"""Signed robust registration (docs/design.md, gap 5): known offsets under noise and 20% outlier pairs, the +-180
seam."""

import math

import numpy as np
import pytest

from apes_common.geometry import wrap_angle
from spm.graph import SceneGraph, temporary_ssm
from spm.params import SpmParams
from spm.registration import circular_median, match_registered, register, shift

D = math.radians


def synthetic(rng, offset_deg, n=30, outlier_frac=0.2, noise_deg=0.5, centre_pan_deg=0.0):
    """SPM directions, SSM = SPM - offset + noise, and pairs of which outlier_frac are wrong."""
    spm = np.stack([D(centre_pan_deg) + rng.uniform(-D(50), D(50), n), rng.uniform(-D(25), D(25), n)], axis=1)
    spm[:, 0] = wrap_angle(spm[:, 0])
    ssm = spm - np.array([D(offset_deg[0]), D(offset_deg[1])]) + rng.normal(0.0, D(noise_deg), (n, 2))
    ssm[:, 0] = wrap_angle(ssm[:, 0])
    j = np.arange(n)
    bad = rng.choice(n, int(round(outlier_frac * n)), replace=False)
    j[bad] = np.roll(j[bad], 1)  # wrong partners, still one-to-one
    pairs = [(int(i), int(jj), 0.0) for i, jj in zip(range(n), j, strict=True)]
    return ssm, spm, pairs


@pytest.mark.parametrize("seed", range(10))
def test_recovers_a_known_offset_under_noise_and_outliers(seed):
    rng = np.random.default_rng(seed)
    ssm, spm, pairs = synthetic(rng, (7.0, -3.0))
    dpan, dtilt = register(ssm, spm, pairs)
    assert math.degrees(dpan) == pytest.approx(7.0, abs=0.5)
    assert math.degrees(dtilt) == pytest.approx(-3.0, abs=0.5)


@pytest.mark.parametrize("centre,offset", [(178.0, 7.0), (-175.0, -9.0), (0.0, 179.8), (90.0, -179.7)])
def test_pan_offset_across_the_seam(centre, offset):
    rng = np.random.default_rng(1)
    ssm, spm, pairs = synthetic(rng, (offset, 2.0), centre_pan_deg=centre)
    dpan, dtilt = register(ssm, spm, pairs)
    assert abs(math.degrees(float(wrap_angle(dpan - D(offset))))) < 0.5
    assert math.degrees(dtilt) == pytest.approx(2.0, abs=0.5)
    # the shifted SSM lies on the SPM (inliers) across the seam
    moved = ssm.copy()
    moved[:, 0] = wrap_angle(moved[:, 0] + dpan)
    err = np.abs(wrap_angle(moved[:, 0] - spm[:, 0]))
    assert np.median(err) < D(1.0)


def test_circular_median():
    assert math.degrees(circular_median(np.radians([179.0, -179.0, 178.5]))) == pytest.approx(179.0)
    assert circular_median([0.1, 0.2, 0.3, 3.0]) == pytest.approx(0.25)
    with pytest.raises(ValueError):
        circular_median([])


def test_no_pairs_no_offset():
    assert register(np.zeros((2, 2)), np.zeros((3, 2)), []) == (0.0, 0.0)


def test_shift_wraps_pan_and_clips_tilt():
    g = temporary_ssm(np.array([[D(175), D(85)], [D(-10), 0.0]]), ["a", "b"], [1, 1], None, SpmParams())
    s = shift(g, D(10), D(10))
    np.testing.assert_allclose(np.degrees(s.directions), [[-175.0, 90.0], [0.0, 10.0]], atol=1e-9)
    np.testing.assert_allclose(np.degrees(g.directions[0]), [175.0, 85.0])  # the input is untouched
    assert s.edges == g.edges


def test_match_registered_recovers_the_offset_and_the_correspondences():
    rng = np.random.default_rng(4)
    p = SpmParams()
    n = 40
    dirs = np.stack([rng.uniform(-D(40), D(40), n), rng.uniform(-D(20), D(20), n)], axis=1)
    labels = [f"l{k}" for k in rng.integers(0, 12, n)]
    spm = temporary_ssm(dirs, labels, np.ones(n), None, p)
    ssm_dirs = dirs - np.array([D(7.0), D(-3.0)]) + rng.normal(0, D(0.5), (n, 2))
    ssm = temporary_ssm(ssm_dirs, labels, np.ones(n), None, p)
    reg = match_registered(ssm, spm, p)
    assert math.degrees(reg.dpan) == pytest.approx(7.0, abs=0.5)
    assert math.degrees(reg.dtilt) == pytest.approx(-3.0, abs=0.5)
    correct = sum(i == j for i, j, _ in reg.pairs)
    assert correct >= 0.8 * n
    np.testing.assert_allclose(reg.ssm.directions[:, 1], np.clip(ssm_dirs[:, 1] + reg.dtilt, -np.pi / 2, np.pi / 2))


def test_the_base_pose_is_the_registrations_motion_and_tf_carries_its_inverse():
    from spm.registration import Registration, base_pose, move_planar, place_in_base

    ssm = SceneGraph([[0.3, 0.0], [-0.4, 0.1]], ["a", "b"], [1, 1], [{"a": 1}, {"b": 1}], [0.9, 0.9], ranges=[2.0, 3.0])
    yaw, t = math.radians(30.0), (1.5, -0.5)
    moved = move_planar(ssm, yaw, t)
    reg = Registration([(0, 0, 0.0), (1, 1, 0.0)], yaw, 0.0, moved, [], t)
    x, y, turn, planar = base_pose(reg)
    assert (x, y, turn, planar) == (1.5, -0.5, yaw, True)
    # the base's own origin, moved by the motion, lands at the pose; the inverse brings it back
    bx, by, byaw = place_in_base(x, y, turn)
    c, s = math.cos(byaw), math.sin(byaw)
    back = (c * x - s * y + bx, s * x + c * y + by)  # the base's position in the place, seen from the base
    np.testing.assert_allclose(back, (0.0, 0.0), atol=1e-12)
    assert byaw == -yaw
    assert base_pose(None) == (0.0, 0.0, 0.0, True)  # the first base point: the place frame itself
    turn_only = Registration([], 0.2, 0.0, ssm, [], None)
    assert base_pose(turn_only) == (0.0, 0.0, 0.2, False)
