"""EquirectMosaic: landmarks land at their pan/tilt, paths follow great circles, files round-trip."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from apes_common.geometry import PinholeCamera, angular_distance, pixels_to_directions
from apes_eval.stitching import EquirectMosaic, scanpath_figure
from apes_sim.scene import parse_scene
from apes_sim.world import SimWorld

CAMERA = PinholeCamera.from_fov(160, 120, 58.0, 45.0)
SIGMA = math.radians(1.0)


def landmark_frame(camera, head_pan, head_tilt, landmarks):
    """A synthetic frame of Gaussian blobs on the viewing sphere: every pixel's brightness is a function of its
    own direction, so the frame is an exact projection of landmarks at known (pan, tilt)."""
    u, v = np.meshgrid(np.arange(camera.width), np.arange(camera.height))
    pans, tilts = pixels_to_directions(camera, u, v, head_pan, head_tilt)
    img = np.full((camera.height, camera.width, 3), 20.0)
    for channel, (lp, lt) in landmarks:
        d = angular_distance(pans, tilts, lp, lt)
        img[..., channel] += 230.0 * np.exp(-0.5 * (d / SIGMA) ** 2)
    return np.clip(img, 0, 255).astype(np.uint8)


def blob_centre(mosaic, channel):
    """Intensity-weighted centre of one channel's blob above the background (mosaic pixel coordinates)."""
    weight = np.clip(mosaic.image[..., channel].astype(float) - 60.0, 0.0, None)
    ys, xs = np.mgrid[0 : weight.shape[0], 0 : weight.shape[1]]
    return (weight * xs).sum() / weight.sum(), (weight * ys).sum() / weight.sum()


def test_mosaic_geometry():
    m = EquirectMosaic((-120, 120), (-60, 60), 0.25)
    assert (m.width, m.height) == (960, 480) and m.image.shape == (480, 960, 3)
    # Column 0 is the leftmost (largest) pan, row 0 the highest tilt; pixel centres at integers.
    assert m.direction_to_mosaic_px(math.radians(120), math.radians(60)) == pytest.approx((-0.5, -0.5))
    assert m.direction_to_mosaic_px(0.0, 0.0) == pytest.approx((479.5, 239.5))
    assert m.direction_to_mosaic_px(math.radians(-120), math.radians(-60)) == pytest.approx((959.5, 479.5))
    x, y = m.direction_to_mosaic_px(math.radians(30.0), math.radians(-10.0))
    assert m.mosaic_px_to_direction(x, y) == pytest.approx((math.radians(30.0), math.radians(-10.0)))
    # A full circle wraps pan: 190 deg is -170 deg.
    full = EquirectMosaic((-180, 180), (-90, 90), 1.0)
    assert full.direction_to_mosaic_px(math.radians(190), 0.0) == pytest.approx(
        full.direction_to_mosaic_px(math.radians(-170), 0.0)
    )


@pytest.mark.parametrize(
    ("landmark_deg", "heads_deg"),
    [
        ((0.0, 0.0), [(0.0, 0.0)]),
        ((35.0, 12.0), [(30.0, 10.0), (45.0, 20.0), (20.0, 0.0)]),
        ((-72.0, -38.0), [(-60.0, -30.0), (-80.0, -45.0)]),
        ((95.0, 48.0), [(100.0, 40.0), (85.0, 55.0)]),
    ],
    ids=["centre", "up-left", "down-right", "high"],
)
def test_synthetic_landmark_lands_at_its_direction(landmark_deg, heads_deg):
    landmark = tuple(math.radians(a) for a in landmark_deg)
    for deg_per_px in (0.25, 0.5):
        m = EquirectMosaic(deg_per_px=deg_per_px)
        for head in heads_deg:
            pan, tilt = (math.radians(a) for a in head)
            m.add(landmark_frame(CAMERA, pan, tilt, [(0, landmark)]), CAMERA, pan, tilt)
        expected = m.direction_to_mosaic_px(*landmark)
        assert blob_centre(m, 0) == pytest.approx(expected, abs=1.0)
        assert m.coverage[round(expected[1]), round(expected[0])]


def test_a_sweep_places_every_landmark_and_blending_agrees():
    landmarks = [
        (0, (math.radians(-50.0), math.radians(5.0))),
        (1, (math.radians(10.0), math.radians(-20.0))),
        (2, (math.radians(60.0), math.radians(25.0))),
    ]
    overwrite, blended = EquirectMosaic(), EquirectMosaic()
    for tilt in (-20.0, 0.0, 20.0):
        for pan in np.arange(-70.0, 71.0, 20.0):
            p, t = math.radians(pan), math.radians(tilt)
            frame = landmark_frame(CAMERA, p, t, landmarks)
            overwrite.add(frame, CAMERA, p, t)
            blended.add(frame, CAMERA, p, t, blend=True)
    for channel, landmark in landmarks:
        expected = overwrite.direction_to_mosaic_px(*landmark)
        assert blob_centre(overwrite, channel) == pytest.approx(expected, abs=1.0)
        assert blob_centre(blended, channel) == pytest.approx(expected, abs=1.0)
    # Both modes see the same scene; the blend only smooths interpolation differences.
    covered = overwrite.coverage
    assert np.array_equal(covered, blended.coverage)
    diff = np.abs(overwrite.image.astype(int) - blended.image.astype(int))[covered]
    assert diff.mean() < 2.0


def test_blend_averages_and_overwrite_replaces():
    m = EquirectMosaic((-40, 40), (-30, 30), 0.5)
    grey = lambda level: np.full((CAMERA.height, CAMERA.width, 3), level, np.uint8)  # noqa: E731
    m.add(grey(100), CAMERA, 0.0, 0.0)
    m.add(grey(200), CAMERA, 0.0, 0.0, blend=True)
    x, y = (round(c) for c in m.direction_to_mosaic_px(0.0, 0.0))
    assert m.image[y, x].tolist() == [150, 150, 150]
    m.add(grey(30), CAMERA, 0.0, 0.0)
    assert m.image[y, x].tolist() == [30, 30, 30]
    # Outside the frame's field stays background and uncovered.
    fx, fy = (round(c) for c in m.direction_to_mosaic_px(math.radians(39.0), 0.0))
    assert not m.coverage[fy, fx] and m.image[fy, fx].tolist() == [0, 0, 0]


def test_frame_holding_a_pole_covers_every_pan_near_it():
    m = EquirectMosaic((-180, 180), (-90, 90), 1.0)
    m.add(np.full((CAMERA.height, CAMERA.width, 3), 255, np.uint8), CAMERA, 0.3, math.radians(85.0))
    assert m.coverage[0].all()  # the top row (tilt 89.5 deg) at every pan
    assert not m.coverage[m.height // 2].any()


def test_rendered_frames_stitch_a_marker_to_its_direction():
    # A world of its own: a small bright box seen in several frames, then found by its colour in the mosaic.
    doc = {
        "name": "stitch",
        "room": {"size_m": [6.0, 6.0, 3.0], "wall_texture": "none", "floor_texture": "none"},
        "objects": [
            {"label": "m", "model": "builtin:plain_box", "xyz": [2.0, 0.7, 0.85], "size_m": [0.1, 0.1, 0.1]},
        ],
        "base_points": [[0.0, 0.0, 0.0]],
        "camera": {"width": 160, "height": 120},
        "head": {"height_m": 0.9},
    }
    with SimWorld(parse_scene(doc, "stitch")) as world:
        marker = world.objects()[0]
        m = EquirectMosaic(deg_per_px=0.25)
        for pan_deg, tilt_deg in [(0.0, 0.0), (30.0, 10.0), (15.0, -15.0)]:
            frame = world.render(math.radians(pan_deg), math.radians(tilt_deg))
            mask = (frame.instance == marker.id).astype(np.uint8) * 255
            m.add(np.dstack([mask, mask, mask]), frame.camera, frame.pan, frame.tilt)
    expected = m.direction_to_mosaic_px(*marker.direction)
    assert blob_centre(m, 0) == pytest.approx(expected, abs=1.0)


def test_draw_path_follows_great_circles():
    m = EquirectMosaic((-120, 120), (-60, 60), 0.25)
    a, b = (math.radians(-60.0), math.radians(30.0)), (math.radians(60.0), math.radians(30.0))
    m.draw_path([a, b], (0, 255, 0), thickness=2)
    # The arc between two points at tilt 30 deg, 120 deg apart in pan, peaks at pan 0 above them.
    peak = math.atan(math.tan(math.radians(30.0)) / math.cos(math.radians(60.0)))
    x, y = (round(c) for c in m.direction_to_mosaic_px(0.0, peak))
    assert m.image[y - 2 : y + 3, x, 1].max() > 200
    x30, y30 = (round(c) for c in m.direction_to_mosaic_px(0.0, math.radians(30.0)))
    assert m.image[y30 - 2 : y30 + 3, x30, 1].max() == 0
    # Ends are drawn, the other channels untouched.
    xa, ya = (round(c) for c in m.direction_to_mosaic_px(*a))
    assert m.image[ya - 2 : ya + 3, xa - 2 : xa + 3, 1].max() > 200
    assert m.image[..., 0].max() == 0 and m.image[..., 2].max() == 0
    # Fixation marks.
    m.draw_path([a], (255, 0, 0), thickness=1, mark_radius=8)
    assert m.image[ya, xa + 8, 0] > 100 and m.image[ya, xa, 0] == 0


def test_save_round_trips_and_bad_input_is_refused(tmp_path):
    m = EquirectMosaic((-60, 60), (-30, 30), 0.5)
    m.add(landmark_frame(CAMERA, 0.0, 0.0, [(0, (0.1, 0.05)), (2, (-0.2, -0.1))]), CAMERA, 0.0, 0.0)
    out = m.save(tmp_path / "mosaic.png")
    back = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB)
    assert np.array_equal(back, m.image)
    assert not m.image.flags.writeable
    with pytest.raises(ValueError):
        m.add(np.zeros((10, 10, 3), np.uint8), CAMERA, 0.0, 0.0)
    with pytest.raises(ValueError):
        m.save(tmp_path / "mosaic.unknownformat")
    with pytest.raises(ValueError):
        EquirectMosaic((30, -30))
    with pytest.raises(ValueError):
        EquirectMosaic(tilt_range_deg=(-100, 10))
    with pytest.raises(ValueError):
        EquirectMosaic(deg_per_px=0)


def test_scanpath_figure_draws_both_paths_on_a_copy():
    m = EquirectMosaic((-60, 60), (-30, 30), 0.5, background=(10, 10, 10))
    scan = np.radians([[0.0, 0.0], [40.0, 0.0], [-40.0, 0.0]])
    fig = scanpath_figure(m, scan, [0, 2, 1])  # the shortest visits -40 first... from 0 either way: both are drawn
    assert (m.image == 10).all()  # the mosaic itself is untouched
    x, y = (int(round(c)) for c in m.direction_to_mosaic_px(np.radians(20.0), 0.0))
    # Between 0 and 40 deg on the horizon both paths pass: blue (scanpath, drawn last) on top.
    assert fig[y, x, 2] > 200 and fig[y, x, 0] < 100
    x2, y2 = (int(round(c)) for c in m.direction_to_mosaic_px(np.radians(0.0), np.radians(20.0)))
    assert (fig[y2, x2] == 10).all()  # nothing drawn away from the paths
