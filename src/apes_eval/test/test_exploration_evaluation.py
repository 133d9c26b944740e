"""The closed-loop exploration evaluation on a tiny scene, and the display geometry it shares with the node."""

import json
import math
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest
from tiny_scene import TINY_SCENE, with_base_points

from apes_common.geometry import angular_distance, direction_to_vector
from apes_eval.exploration import (
    SPREAD_KEYS,
    eval_exploration_all,
    run_exploration,
)
from attentive_robot.discovery.pipeline import DiscoveryParams
from attentive_robot.exploration.apf import Candidates
from attentive_robot.exploration.baselines import raster_scan
from attentive_robot.exploration.display import (
    apf_rgb,
    field_pixel,
    great_circle_path,
    sphere_points,
    z_to_direction_quaternion,
)
from attentive_robot.exploration.explorer import CandidateMemory, Explorer, ExplorerParams
from attentive_robot.exploration.scanpath import path_length

R = math.radians


def dist(a, b):
    return float(angular_distance(a[0], a[1], b[0], b[1]))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("exploration")
    scene = folder / "tiny.yaml"
    scene.write_text(TINY_SCENE)
    # Segment at the camera's own size (below the default working size): a fast run.
    params = DiscoveryParams(working_width=160, working_height=120)
    run, figures = run_exploration(
        scene, out_dir=folder / "out", explorer_overrides={"max_movements": 6}, discovery_params=params
    )
    return run, figures, folder / "out"


def test_the_loop_fixates_within_limits_and_reports_what_it_did(tiny_run):
    run, fig, _ = tiny_run
    assert fig["scene"] == "tiny"
    assert fig["movements"] == len(run.fixations) <= 6
    if fig["movements"] < 6:  # only the end condition stops a run early: the field covered, nothing uninhibited
        assert fig["coverage"] == 1.0
    assert fig["pan_limits_deg"] == [-60.0, 60.0] and fig["tilt_limits_deg"] == [-40.0, 40.0]
    for pan, tilt in run.fixations:
        assert -R(60) - 1e-9 <= pan <= R(60) + 1e-9 and -R(40) - 1e-9 <= tilt <= R(40) + 1e-9
    # The head settles where it was sent (the ideal head, limits already respected by the explorer).
    for f, t in zip(run.fixations, run.targets, strict=True):
        assert dist(f, t) < R(1.0)
    assert fig["look_failures"] == 0
    # Discovery saw a video: the dwell frames at each fixation plus the frames of each movement.
    assert fig["frames"] >= fig["movements"] * 5
    # The first movement goes to a discovered candidate (an APF ascent), not to blank coverage.
    assert run.sources[0].startswith("apf")
    assert fig["fixations"] == [[round(math.degrees(a), 2), round(math.degrees(b), 2)] for a, b in run.fixations]


def test_objects_found_matches_a_hand_check(tiny_run):
    run, fig, _ = tiny_run
    # Reachable field (+-60 pan, +-40 tilt): the three objects and the front wall; floor (-90 tilt), ceiling
    # (+90), the side walls (+-90 pan) and the back wall (180) are outside.
    labels = sorted(label for _, label, _ in run.objects)
    assert labels == ["blue", "green", "red", "wall"]
    assert fig["objects"] == 4
    eps = R(25.0)
    hit = [any(dist(d, f) <= eps for f in run.fixations) for _, _, d in run.objects]
    assert fig["objects_found"] == pytest.approx(sum(hit) / 4)
    assert sorted(fig["missed"]) == sorted(label for (_, label, _), h in zip(run.objects, hit, strict=True) if not h)
    # The first two movements climb onto discovered objects (salient, near the start): at least those are found.
    assert fig["objects_found"] >= 0.5
    # The raster baseline, counted by hand over as many movements as the run made.
    raster = raster_scan(6, hfov_deg=58.0, vfov_deg=45.0, pan_limits_deg=(-60.0, 60.0), tilt_limits_deg=(-40.0, 40.0))
    n = fig["movements"]
    raster_hit = [any(dist(d, f) <= eps for f in raster[:n]) for _, _, d in run.objects]
    assert fig["raster_objects_found"] == pytest.approx(sum(raster_hit) / 4)


def _movements_to_80_by_hand(fixations, objects, n_max):
    """The first k at which 80 % of the objects have one of the first k fixations within 25 deg; n_max + 1 if none."""
    for k in range(1, len(fixations) + 1):
        found = sum(any(dist(d, f) <= R(25.0) for f in fixations[:k]) for _, _, d in objects)
        if found >= 0.8 * len(objects):
            return k
    return n_max + 1


def test_path_ratio_and_raster_ratio_are_what_they_say(tiny_run):
    run, fig, _ = tiny_run
    scan = run.scanpath
    assert np.allclose(scan[0], (0.0, 0.0)) and len(scan) == fig["movements"] + 1
    assert fig["path_length_deg"] == pytest.approx(math.degrees(path_length(scan)))
    assert fig["path_ratio"] >= 1.0
    assert fig["path_ratio"] == pytest.approx(fig["path_length_deg"] / fig["shortest_path_deg"])
    order = fig["shortest_order"]
    assert order[0] == 0 and sorted(order) == list(range(len(scan)))
    assert fig["shortest_path_deg"] == pytest.approx(math.degrees(path_length(scan[order])), rel=1e-9)
    assert fig["raster_ratio"] == pytest.approx(fig["movements_to_80"] / fig["raster_movements_to_80"])
    assert fig["movements_to_80"] == _movements_to_80_by_hand(list(run.fixations), run.objects, 6)
    raster = raster_scan(6, hfov_deg=58.0, vfov_deg=45.0, pan_limits_deg=(-60.0, 60.0), tilt_limits_deg=(-40.0, 40.0))
    assert fig["raster_movements_to_80"] == _movements_to_80_by_hand(list(raster), run.objects, 6)


def test_out_dir_holds_the_panorama_and_the_fixation_list(tiny_run):
    run, fig, out = tiny_run
    saved = json.loads((out / "fixations.json").read_text())
    assert saved["fixations"] == fig["fixations"] and saved["path_ratio"] == fig["path_ratio"]
    img = cv2.imread(str(out / "panorama_scanpath.png"))
    # Field +-60 x +-40 plus half a field of view each side, at 0.25 deg per pixel.
    assert img.shape == (int(math.ceil((80 + 45) / 0.25)), int(math.ceil((120 + 58) / 0.25)), 3)
    assert (img.reshape(-1, 3).max(axis=1) > 0).mean() > 0.3  # the views cover a good part of it
    bgr = img.reshape(-1, 3).astype(int)
    assert np.any((bgr[:, 0] > 200) & (bgr[:, 1] < 60) & (bgr[:, 2] < 60))  # the blue scanpath
    assert sorted(f.name for f in out.iterdir()) == ["fixations.json", "panorama_scanpath.png"]  # no temporaries


def test_every_base_point_and_the_spread_of_the_figures(tmp_path):
    scene = tmp_path / "tiny2.yaml"
    scene.write_text(with_base_points("[[0.0, 0.0, 0], [0.5, 0.5, 40]]"))
    params = DiscoveryParams(working_width=160, working_height=120)
    out = eval_exploration_all(scene, explorer_overrides={"max_movements": 3}, discovery_params=params)
    assert out["scene"] == "tiny" and [r["base_point"] for r in out["runs"]] == [0, 1]
    # Each run is the single-base-point evaluation of that base point (the loop is deterministic).
    for b, r in enumerate(out["runs"]):
        _, fig = run_exploration(scene, base_point=b, explorer_overrides={"max_movements": 3}, discovery_params=params)
        assert r == {"base_point": b, **{k: fig[k] for k in SPREAD_KEYS}}
    for k in SPREAD_KEYS:
        values = [r[k] for r in out["runs"]]
        assert out[f"{k}_mean"] == pytest.approx(sum(values) / 2)
        assert (out[f"{k}_min"], out[f"{k}_max"]) == (min(values), max(values))


def test_the_evaluation_runs_the_shipped_configuration(tiny_run):
    """The explorer of the run is ExplorerParams() (what config/exploration.yaml holds) with only the scene's limits
    and field of view and the explicit override changed."""
    run, _, _ = tiny_run
    scene_given = dict(pan_limits_deg=(-60.0, 60.0), tilt_limits_deg=(-40.0, 40.0), hfov_deg=58.0, vfov_deg=45.0)
    assert run.explorer_params == ExplorerParams(max_movements=6, **scene_given)


def test_candidate_memory_keeps_recent_tracks_at_their_latest_direction():
    mem = CandidateMemory(max_age_s=3.0)
    mem.update(Candidates(np.radians([[10.0, 0.0], [20.0, 5.0]]), [0.1, 0.1], [0.01, 0.02], ids=[1, 2]), 0.0)
    out = mem.update(Candidates(np.radians([[12.0, 1.0]]), [0.2], [0.03], ids=[1]), 2.0)
    assert sorted(out.ids) == [1, 2]
    assert np.allclose(out.directions[list(out.ids).index(1)], np.radians([12.0, 1.0]))  # the latest observation
    out = mem.update(Candidates.empty(), 4.0)  # track 2 (seen at 0 s) is now older than 3 s
    assert list(out.ids) == [1]
    mem.reset()
    assert len(mem.update(Candidates.empty(), 5.0)) == 0
    with pytest.raises(ValueError):
        CandidateMemory(0.0)


# --------------------------------------------------------------------------------------------- display geometry


def test_great_circle_path_follows_the_arcs():
    d = np.radians([[0.0, 0.0], [80.0, 30.0], [-40.0, 60.0]])
    pts = great_circle_path(d, R(2.0))
    assert np.allclose(pts[0], d[0]) and np.allclose(pts[-1], d[-1])
    steps = angular_distance(pts[:-1, 0], pts[:-1, 1], pts[1:, 0], pts[1:, 1])
    assert steps.max() <= R(2.0) + 1e-9
    # Along great circles the interpolated path is exactly as long as the measured scanpath.
    assert path_length(pts) == pytest.approx(path_length(d), rel=1e-9)
    assert len(great_circle_path(d[:1])) == 1


def test_disc_quaternion_turns_z_onto_the_direction():
    for pan, tilt in ((0.0, 0.0), (R(70), R(-20)), (R(-120), R(45)), (0.3, R(89))):
        x, y, z, w = z_to_direction_quaternion(pan, tilt)
        assert x * x + y * y + z * z + w * w == pytest.approx(1.0)
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        assert np.allclose(rot @ [0.0, 0.0, 1.0], direction_to_vector(pan, tilt), atol=1e-12)
    assert np.allclose(sphere_points([(0.0, R(90))], 2.0, (1.0, 0.0, 0.5)), [[1.0, 0.0, 2.5]])


def test_field_pixel_agrees_with_the_apf_image():
    ex = Explorer(ExplorerParams(pan_limits_deg=(-60.0, 60.0), tilt_limits_deg=(-40.0, 40.0)))
    ex.update_candidates(Candidates(np.radians([[35.0, -12.0]]), [R(5.0)], [0.01]))
    img = ex.apf_image(121, 81)
    row, col = np.unravel_index(np.argmax(img), img.shape)
    x, y = field_pixel(R(35.0), R(-12.0), ex.params.pan_limits, ex.params.tilt_limits, 121, 81)
    assert (col, row) == (int(round(float(x))), int(round(float(y))))
    assert col < 60  # pan positive left: a candidate at +35 deg is left of the centre column


def test_apf_rgb_draws_the_field_the_fixations_the_gaze_and_the_target():
    ex = Explorer(ExplorerParams(pan_limits_deg=(-60.0, 60.0), tilt_limits_deg=(-40.0, 40.0)))
    ex.update_candidates(Candidates(np.radians([[35.0, -12.0]]), [R(5.0)], [0.01]))
    ex.record_fixation((R(-30.0), R(10.0)))
    w, h = 121, 81
    rgb = apf_rgb(ex, w, h, current=(R(-30.0), R(10.0)), target=(R(35.0), R(-12.0)))
    assert rgb.shape == (h, w, 3) and rgb.dtype == np.uint8

    def px(pan_deg, tilt_deg):
        x, y = field_pixel(R(pan_deg), R(tilt_deg), ex.params.pan_limits, ex.params.tilt_limits, w, h)
        return int(round(float(y))), int(round(float(x)))

    assert tuple(rgb[px(35.0, -12.0)]) == (255, 0, 255)  # the target dot, over the APF's peak
    row, col = px(-30.0, 10.0)
    assert tuple(rgb[row, col]) == (255, 255, 255)  # the gaze cross
    radius = int(R(25.0) * w / R(120.0))  # the inhibition circle: 25 deg at w / 120 px per deg
    assert tuple(rgb[row - radius, col]) == (255, 255, 255)
    assert tuple(rgb[px(-55.0, 35.0)]) == (0, 0, 128)  # far from the candidate: jet's colour of 0
    assert tuple(rgb[px(35.0, -16.0)])[0] > 200  # phi 0.73 of the peak, 4 deg off: jet is red there


def test_the_node_side_modules_do_not_load_the_evaluation():
    """The node imports display and explorer: neither may pull in the evaluation (its head model, the sim)."""
    code = (
        "import sys, attentive_robot.exploration.display, attentive_robot.exploration.explorer, "
        "attentive_robot.exploration.gaze_loop; "
        "print(sorted(m for m in ('apes_eval.exploration', 'apes_head.gaze') if m in sys.modules))"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))  # this test's import path
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.strip() == "[]"
