"""The projector shadows of a structured-light depth camera, on hand-computed range images."""

import numpy as np
import pytest

from apes_sim.depth_sensor import projector_shadows, with_projector_shadows


def _box_before_wall():
    # one row per case: a wall 4 m away, a box 1 m away over columns 10-19; fx 100 px, baseline 7.5 cm
    depth = np.full((3, 30), 4.0)
    depth[:, 10:20] = 1.0
    return depth


def test_a_near_box_shadows_the_wall_on_the_side_away_from_the_projector():
    # disparities 100 * 0.075 / z: wall 1.875 px, box 7.5 px. The box's left edge (column 10) lands on projector
    # column 2.5; a wall pixel u lands on u - 1.875 and is hidden where that is beyond 2.5 (+ half a pixel): 5-9,
    # the 5.6 px the disparity difference predicts.
    shadow = projector_shadows(_box_before_wall(), 100.0, 0.075)
    want = np.zeros((3, 30), bool)
    want[:, 5:10] = True
    np.testing.assert_array_equal(shadow, want)
    # a projector to the left shadows the other side
    want = np.zeros((3, 30), bool)
    want[:, 20:25] = True
    np.testing.assert_array_equal(projector_shadows(_box_before_wall(), 100.0, -0.075), want)


def test_no_shadow_without_a_nearer_surface_and_nothing_is_no_occluder():
    flat = np.full((4, 20), 2.0)
    assert not projector_shadows(flat, 100.0).any()
    slanted = np.tile(np.linspace(1.0, 3.0, 20), (4, 1))  # a wall receding to the right
    assert not projector_shadows(slanted, 100.0).any()
    depth = _box_before_wall()
    depth[:, 10:20] = np.inf  # nothing where the box was
    assert not projector_shadows(depth, 100.0).any()


def test_with_projector_shadows_gives_no_return_there_and_keeps_the_rest():
    depth = _box_before_wall()
    got = with_projector_shadows(depth, 100.0, 0.075)
    assert got.dtype == np.float32 and np.isnan(got[:, 5:10]).all()
    np.testing.assert_array_equal(got[:, :5], depth[:, :5])
    np.testing.assert_array_equal(got[:, 10:], depth[:, 10:])
    assert not np.isnan(depth).any()  # the input is not changed
    with pytest.raises(ValueError, match="range image"):
        projector_shadows(depth[0], 100.0)
