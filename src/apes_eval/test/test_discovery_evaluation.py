"""Discovery scoring (DESIGN.md "Discovery") on hand-made label images, and the evaluation runners."""

import json
import math
import os
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from apes_common.geometry import PinholeCamera, angular_distance
from apes_eval.discovery import (
    SyntheticWorld,
    eval_scene,
    eval_video,
    main,
    score_frame,
    score_labels,
    serpentine_path,
    summarise,
)
from attentive_robot.discovery import DiscoveryParams


def _gt():
    """100 x 100 GT: wall (id 0) everywhere, a 40x40 box (1), a 20x10 picture (2), a 4x4 mug (3, 0.16% < 0.5%)."""
    gt = np.zeros((100, 100), np.int32)
    gt[10:50, 10:50] = 1
    gt[60:70, 60:80] = 2
    gt[90:94, 0:4] = 3
    gt[95:, 95:] = -1  # nothing drawn there
    return gt


def _mask(y0, y1, x0, x1, shape=(100, 100)):
    m = np.zeros(shape, bool)
    m[y0:y1, x0:x1] = True
    return m


def test_score_frame_hand_computed():
    gt = _gt()
    box_exact = _mask(10, 50, 10, 50)  # IoU 1 with the box
    picture_half = _mask(60, 70, 60, 70)  # IoU 100/200 = 0.5 exactly: a hit (>=)
    mug = _mask(90, 94, 0, 4)  # hits the mug, which is too small to be visible
    junk = _mask(0, 10, 0, 100)  # a strip of wall: IoU ~0.13 with the wall
    s = score_frame([box_exact, picture_half, mug, junk], gt)
    assert (s.visible, s.visible_hit, s.candidates, s.candidates_hit) == (3, 2, 4, 3)
    assert s.recall == pytest.approx(2 / 3) and s.precision == pytest.approx(3 / 4)
    assert sorted(s.hit_objects) == [1, 2, 3]


def test_iou_just_below_half_misses_and_walls_count():
    gt = _gt()
    picture_less = _mask(60, 70, 60, 69)  # IoU 90/200 = 0.45
    wall = gt == 0
    s = score_frame([picture_less, wall], gt)
    assert s.candidates_hit == 1 and s.hit_objects == [0]
    # The "no object" pixels (-1) never count as an object.
    s = score_frame([gt == -1], gt)
    assert s.candidates_hit == 0


def test_visibility_threshold():
    gt = _gt()
    assert score_frame([], gt).visible == 3
    assert score_frame([], gt, min_visible_frac=0.0016).visible == 4  # the 16-px mug covers 0.16%
    s = score_frame([], gt)
    assert s.recall == 0.0 and s.precision is None


@settings(max_examples=40, deadline=None)
@given(arrays(np.int32, (12, 12), elements=st.integers(-1, 4)), arrays(np.int32, (12, 12), elements=st.integers(-1, 5)))
def test_label_image_fast_path_equals_masks(cand, gt):
    masks = [cand == v for v in np.unique(cand) if v >= 0]
    a = score_frame(masks, gt, min_visible_frac=0.02)
    b = score_labels(cand, gt, min_visible_frac=0.02)
    c = score_frame(cand, gt, min_visible_frac=0.02)

    def counts(s):
        return (s.visible, s.visible_hit, s.candidates, s.candidates_hit)

    assert counts(a) == counts(b) == counts(c)
    assert sorted(a.hit_objects) == sorted(b.hit_objects) == sorted(c.hit_objects)


def test_summarise_averages_per_frame():
    gt = _gt()
    s1 = score_frame([_mask(10, 50, 10, 50)], gt)  # recall 1/3, precision 1
    s2 = score_frame([], gt)  # recall 0, no precision
    out = summarise([s1, s2])
    assert out["recall"] == pytest.approx(1 / 6) and out["precision"] == 1.0
    assert out["candidates_per_frame"] == 0.5 and out["frames"] == 2


def test_serpentine_is_smooth_and_covers_the_field():
    path = np.degrees(serpentine_path(300, step_deg=2.0))
    steps = np.degrees(angular_distance(*np.radians(path[:-1]).T, *np.radians(path[1:]).T))
    assert steps.max() <= 2.0 + 1e-6 and np.median(steps) > 1.5
    assert path[:, 0].min() == pytest.approx(-90) and path[:, 0].max() == pytest.approx(90)
    assert path[:, 1].min() == pytest.approx(-30) and path[:, 1].max() == pytest.approx(30)
    # Longer than one sweep: it comes back along the path instead of jumping.
    longer = np.degrees(serpentine_path(700, step_deg=2.0))
    assert np.abs(np.diff(longer, axis=0)).max() <= 2.0 + 1e-6


def test_eval_scene_on_the_synthetic_world():
    cam = PinholeCamera.from_fov(320, 240, 58.0, 45.0)
    world = SyntheticWorld(cam, n_objects=12, seed=2, resolution_deg=0.2)
    params = DiscoveryParams(working_width=160, working_height=120)
    out = eval_scene("synthetic-small", frames=40, params=params, world=world, step_deg=3.0)
    assert out["scene"] == "synthetic-small" and out["frames"] == 40
    assert set(out) >= {"recall", "precision", "candidates_per_frame"}
    # Clean, flat-coloured shapes: most are found, and candidates are mostly right.
    assert out["recall"] > 0.5 and out["precision"] > 0.5
    assert 0 < out["candidates_per_frame"] < 25


def test_eval_scene_on_a_few_frames_of_the_simulated_lab():
    # 20 frames of the sweep; measured here: recall 0.65 (the first 4 frames have no candidate yet: coherence),
    # precision 0.94, 4 candidates and 5 visible objects per frame. The floors are well below.
    out = eval_scene("lab", frames=20)
    assert out["frames"] == 20 and out["scene"] == "lab"
    assert out["visible_per_frame"] > 2  # walls, floor and objects are in view
    assert out["recall"] >= 0.35 and out["precision"] >= 0.5 and out["precision_pooled"] >= 0.5
    assert 1 <= out["candidates_per_frame"] <= 20


def _write_video(path, frames, size=(160, 120), fps=10.0):
    # Lossless (FFV1): the test controls every pixel; MJPG ringing would add its own segments.
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), fps, size)
    assert vw.isOpened()
    for f in frames:
        vw.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    vw.release()


def test_eval_video_on_a_static_scene_is_stable(tmp_path):
    cam = PinholeCamera.from_fov(160, 120, 58.0, 45.0)
    world = SyntheticWorld(cam, n_objects=6, seed=4, resolution_deg=0.4, noise=1.0)
    frames = [world.render(0.1, 0.0).rgb for _ in range(20)]
    path = tmp_path / "static.avi"
    _write_video(path, frames)
    params = DiscoveryParams(working_width=160, working_height=120)
    out = eval_video(str(path), params=params)
    assert out["frames"] == 20 and out["fps_video"] == pytest.approx(10.0)
    assert out["candidates_per_frame"] > 1
    # Nothing moves: candidates live from frame 5 to the end, and ids do not switch.
    assert out["mean_lifespan"] > 15
    assert out["id_switches"] == 0


def _square_video(tmp_path, name, sizes):
    frames = []
    for half in sizes:
        f = np.full((120, 160, 3), 90, np.uint8)
        if half:
            f[60 - half : 60 + half, 80 - half : 80 + half] = (220, 30, 30)
        frames.append(f)
    path = tmp_path / name
    _write_video(path, frames)
    return path


def test_eval_video_counts_an_id_switch(tmp_path):
    # The square shrinks to a quarter of its area: too different to match, so a new track starts in its place and
    # becomes a candidate 5 frames later, within the window: one switch. (The re-identification of a lost track,
    # which would keep the id here, and the steadiness rule are off: this is about the counter.)
    path = _square_video(tmp_path, "switch.avi", [30] * 8 + [15] * 12)
    params = DiscoveryParams(
        working_width=160, working_height=120, extra_levels=(), reid_distance=0.0, steady_max_area_change=0.0
    )
    out = eval_video(str(path), params=params)
    assert out["frames"] == 20
    assert out["id_switches"] == 1
    assert out["id_switches_per_minute"] == pytest.approx(1 / (20 / 10.0 / 60.0))


def test_a_candidate_gone_longer_than_the_window_is_not_a_switch(tmp_path):
    # The square vanishes for 12 frames (> track_window): its return is a new object, not a switch.
    path = _square_video(tmp_path, "gone.avi", [30] * 8 + [0] * 12 + [30] * 8)
    out = eval_video(str(path), params=DiscoveryParams(working_width=160, working_height=120, extra_levels=()))
    assert out["frames"] == 28 and out["id_switches"] == 0
    assert out["candidate_ids"] >= 3  # background, the square, the square again


def _opencv_doc_video():
    for name in ("vtest.avi", "Megamind.avi", "tree.avi"):
        p = Path("/usr/share/doc/opencv-doc/examples/data") / name
        if p.is_file():
            return p
    return None


@pytest.mark.skipif(_opencv_doc_video() is None, reason="Debian opencv-doc videos not installed")
def test_eval_video_on_a_real_video():
    out = eval_video(str(_opencv_doc_video()), max_frames=25)
    assert out["frames"] == 25 and out["candidates_per_frame"] > 0
    assert math.isfinite(out["id_switches_per_minute"])


def test_cli_prints_json_last_and_fails_cleanly(capsys):
    assert main(["--scene", "synthetic", "--frames", "6"]) == 0
    out = capsys.readouterr()
    result = json.loads(out.out.strip().splitlines()[-1])
    assert result["frames"] == 6 and result["scene"] == "synthetic"
    assert main(["--video", os.devnull + "/missing.avi"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.avi" in err[0]
