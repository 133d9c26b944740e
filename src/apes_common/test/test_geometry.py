"""Viewing-direction geometry against hand-computed cases (docs/design.md, "Frames and units")."""

import math

import numpy as np
import pytest

from apes_common.geometry import (
    HeadAngleHistory,
    PinholeCamera,
    angle_between_vectors,
    angular_distance,
    angular_radius,
    direction_to_vector,
    directions_to_pixels,
    pixel_solid_angles,
    pixels_to_directions,
)

CAM = PinholeCamera.xtion()
D = math.radians


def test_xtion_intrinsics_match_the_field_of_view():
    assert CAM.fx == pytest.approx(320.0 / math.tan(D(29.0)))
    assert CAM.fy == pytest.approx(240.0 / math.tan(D(22.5)))
    assert math.degrees(CAM.hfov) == pytest.approx(58.0)
    assert math.degrees(CAM.vfov) == pytest.approx(45.0)


@pytest.mark.parametrize("pan,tilt", [(0.0, 0.0), (0.5, 0.0), (-1.2, 0.3), (0.7, -0.9)])
def test_optical_axis_pixel_maps_to_the_head_angles(pan, tilt):
    p, t = pixels_to_directions(CAM, CAM.cx, CAM.cy, pan, tilt)
    assert float(p) == pytest.approx(pan, abs=1e-12)
    assert float(t) == pytest.approx(tilt, abs=1e-12)


def test_image_edges_map_to_half_the_field_of_view():
    # Left edge is +pan (pan is positive to the left), top edge is +tilt (up).
    p, t = pixels_to_directions(CAM, 0.0, CAM.cy, 0.0, 0.0)
    assert math.degrees(float(p)) == pytest.approx(29.0)
    assert float(t) == pytest.approx(0.0, abs=1e-12)
    p, t = pixels_to_directions(CAM, CAM.width, CAM.cy, 0.0, 0.0)
    assert math.degrees(float(p)) == pytest.approx(-29.0)
    p, t = pixels_to_directions(CAM, CAM.cx, 0.0, 0.0, 0.0)
    assert math.degrees(float(t)) == pytest.approx(22.5)
    assert float(p) == pytest.approx(0.0, abs=1e-12)
    p, t = pixels_to_directions(CAM, CAM.cx, CAM.height, 0.0, 0.0)
    assert math.degrees(float(t)) == pytest.approx(-22.5)


def test_horizontal_edge_pixel_adds_to_the_pan_of_a_level_head():
    p, t = pixels_to_directions(CAM, 0.0, CAM.cy, D(40.0), 0.0)
    assert math.degrees(float(p)) == pytest.approx(69.0)


def test_sign_conventions_of_direction_vectors():
    # REP 103 base frame: x forward, y left, z up.
    np.testing.assert_allclose(direction_to_vector(0.0, 0.0), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(direction_to_vector(D(90), 0.0), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(direction_to_vector(0.0, D(90)), [0, 0, 1], atol=1e-12)


def test_pixels_and_directions_round_trip():
    rng = np.random.default_rng(3)
    u = rng.uniform(0, CAM.width, 200)
    v = rng.uniform(0, CAM.height, 200)
    for pan, tilt in [(0.3, -0.4), (-1.4, 1.1), (0.0, 1.5)]:
        p, t = pixels_to_directions(CAM, u, v, pan, tilt)
        u2, v2, ok = directions_to_pixels(CAM, p, t, pan, tilt)
        assert ok.all()
        np.testing.assert_allclose(u2, u, atol=1e-6)
        np.testing.assert_allclose(v2, v, atol=1e-6)


def test_directions_behind_the_camera_are_flagged():
    u, v, ok = directions_to_pixels(CAM, np.array([math.pi, 0.1]), np.array([0.0, 0.0]), 0.0, 0.0)
    assert not ok[0] and ok[1]
    assert math.isnan(u[0])


def test_angular_distance_hand_computed():
    assert float(angular_distance(0, 0, D(90), 0)) == pytest.approx(D(90))
    assert float(angular_distance(0, D(45), D(180), D(45))) == pytest.approx(D(90))
    assert float(angular_distance(D(10), D(-90), D(170), D(-90))) == pytest.approx(0.0, abs=1e-7)
    # Along a meridian the distance is the tilt difference.
    assert float(angular_distance(D(30), D(-10), D(30), D(20))) == pytest.approx(D(30))
    a, b = direction_to_vector(D(12), D(34)), direction_to_vector(D(-56), D(7))
    assert float(angular_distance(D(12), D(34), D(-56), D(7))) == pytest.approx(angle_between_vectors(a, b))


def test_pixel_solid_angles_sum_to_the_image_solid_angle():
    # Solid angle of a rectangular pyramid with half-angles a, b: 4 asin(sin a sin b).
    cam = PinholeCamera.xtion().scaled(160, 120)
    u, v = np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5)
    total = pixel_solid_angles(cam, u, v).sum()
    expected = 4.0 * math.asin(math.sin(cam.hfov / 2) * math.sin(cam.vfov / 2))
    assert total == pytest.approx(expected, rel=1e-3)


def test_angular_radius_on_axis():
    r = angular_radius(CAM, CAM.cx, CAM.cy, 100.0)
    assert r == pytest.approx(math.atan(100.0 / CAM.fx), rel=1e-9)


def test_camera_info_round_trip_and_bad_matrix():
    cam = PinholeCamera.from_camera_info(640, 480, CAM.k)
    assert cam == CAM
    with pytest.raises(ValueError):
        PinholeCamera.from_camera_info(640, 480, [0.0] * 9)


def test_head_angle_history_interpolates_and_rejects_bad_samples():
    h = HeadAngleHistory(max_samples=4)
    assert h.at(1.0) is None
    assert h.add(1.0, 0.0, 0.0) and h.add(2.0, 1.0, -1.0)
    assert h.at(1.25) == pytest.approx((0.25, -0.25))
    assert not h.add(3.0, float("nan"), 0.0)
    assert not h.add(1.5, 0.0, 0.0)  # out of order
    assert h.at(2.05) == pytest.approx((1.0, -1.0))
    assert h.at(5.0) is None
    for i in range(10):
        h.add(3.0 + i, 0.0, 0.0)
    assert len(h) == 4
