"""The per-frame discovery pipeline: outputs, bounded memory, debug image, parameters."""

import math

import numpy as np
import pytest

from apes_common.geometry import PinholeCamera, pixels_to_directions
from apes_eval.discovery_bench import run_against, run_discovery_bench
from apes_sim.synthetic import SyntheticWorld
from attentive_robot.discovery import DiscoveryParams, DiscoveryPipeline, debug_image
from attentive_robot.discovery.pipeline import partly_nested, sprawling
from attentive_robot.discovery.rag import PixelGrid, build_rag

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def world():
    # Input at 320x240, segmentation at 160x120: attributes must come back at the input resolution.
    return SyntheticWorld(PinholeCamera.from_fov(320, 240, 58.0, 45.0), n_objects=10, seed=5, resolution_deg=0.2)


def _pipeline(world, **kw):
    return DiscoveryPipeline(DiscoveryParams(working_width=160, working_height=120, **kw), world.camera)


def test_thesis_defaults():
    p = DiscoveryParams()
    assert (p.seg_sigma, p.seg_k, p.seg_min_size) == (0.7, 150.0, 1000)
    assert p.sig_weights == (0.8, 0.7, 0.5, 0.0)
    assert (p.track_window, p.coherence_lifespan) == (10, 5)
    t = DiscoveryParams.thesis()
    assert (t.working_width, t.working_height, t.seg_k_working, t.extra_levels) == (640, 480, None, ())
    assert DiscoveryParams(extra_levels=[[64, 48, 100, 500]]).extra_levels == ((64, 48, 100.0, 500),)
    with pytest.raises(ValueError, match="extra level"):
        DiscoveryParams(extra_levels=[[64, 48, 100]])
    assert (p.track_lock_mutual, t.track_lock_mutual) == ("off", "off")
    # YAML 1.1 reads an unquoted off / on as a bool.
    assert DiscoveryParams(track_lock_mutual=False).track_lock_mutual == "off"
    assert DiscoveryParams(track_lock_mutual=True).track_lock_mutual == "all"
    with pytest.raises(ValueError, match="track_lock_mutual"):
        DiscoveryParams(track_lock_mutual="sometimes")
    # The view's common motion in tracking: on (5 matches), off in the thesis method, never negative.
    assert (p.track_drift_min_matches, t.track_drift_min_matches) == (5, 0)
    with pytest.raises(ValueError, match="track_drift_min_matches"):
        DiscoveryParams(track_drift_min_matches=-1)
    assert (p.sprawl_max_fill, p.sprawl_max_frac) == (0.0, 0.0)  # the sprawl rule is off, at any size
    with pytest.raises(ValueError, match="sprawl_max_frac"):
        DiscoveryParams(sprawl_max_frac=-0.01)


@pytest.mark.parametrize("textured", [False, True])
def test_sprawling_regions_are_sparse_in_their_box_and_textured(textured):
    # 24 x 24: an L of two 2-px strokes, 16 px long (60 px in a 16 x 16 box: fill 0.23), and a 6 x 6 square (fill 1).
    labels = np.zeros((24, 24), np.int32)
    labels[2:18, 2:4] = 1
    labels[16:18, 2:18] = 1
    labels[10:16, 12:18] = 2
    rgb = np.full((24, 24, 3), 120, np.uint8)  # one flat grey: no gradient anywhere
    if textured:  # noise over everything: a large gradient inside every region
        rgb = np.random.default_rng(0).integers(0, 256, (24, 24, 3), dtype=np.uint8)
    graph = build_rag(labels, rgb, PixelGrid(PinholeCamera.from_fov(24, 24, 58.0, 58.0), 24, 24), 0.0, 0.0)
    assert graph.area_px[1] == 60 and tuple(graph.bbox[1][2:]) == (16, 16)
    assert sprawling(graph, rgb, 0.3, 12.0).tolist() == [False, textured, False]
    assert not sprawling(graph, rgb, 0.2, 12.0).any()  # 0.23 is not below 0.2
    # The size ceiling: only regions under max_area_px count (the L covers 60 px).
    assert sprawling(graph, rgb, 0.3, 12.0, max_area_px=61).tolist() == [False, textured, False]
    assert not sprawling(graph, rgb, 0.3, 12.0, max_area_px=60).any()
    assert not DiscoveryParams.thesis().sprawl_max_fill  # the thesis has no such rule


def test_the_sprawl_rule_holds_candidates_back(world):
    # Every region fills less than 1.01 of its box and has a gradient over -1: with those limits nothing is reported.
    plain, held = _pipeline(world), _pipeline(world, sprawl_max_fill=1.01, sprawl_min_gradient=-1.0)
    found = 0
    for k in range(6):
        fr = world.render(0.5 * k * DEG, 0.0)
        found += len(plain.process(fr.rgb, fr.pan, fr.tilt).candidates)
        assert not held.process(fr.rgb, fr.pan, fr.tilt).candidates
    assert found > 0
    # With a size ceiling of a millionth of the image no region is small enough to be held back.
    ceiling = _pipeline(world, sprawl_max_fill=1.01, sprawl_min_gradient=-1.0, sprawl_max_frac=1e-6)
    fr = world.render(0.0, 0.0)
    for _ in range(3):
        res = ceiling.process(fr.rgb, fr.pan, fr.tilt)
    assert res.candidates


def test_partly_nested_candidates_by_hand():
    # Level 0: A (100 px), B (20), G (220); level 1: C (30), D (10), E (200), F (40), H (60). Shares inside a larger
    # region of the other level: C 20/30 in A, D 10/10 in A, E 180/200 in G, F 10/40 in A and 30/40 in G, H 60/60 in
    # A, B 20/20 in E; A and G lie in nothing larger.
    table = np.array(
        [
            [20, 10, 0, 10, 60],  # A
            [0, 0, 20, 0, 0],  # B
            [10, 0, 180, 30, 0],  # G
        ]
    )
    every = np.ones(5, bool)
    # G not reported: C (0.67) goes; D, H and B (wholly inside: the same region at a finer level) and F stay
    got = partly_nested({(0, 1): table}, [np.array([True, True, False]), every], 0.5)
    assert got[0].tolist() == [False] * 3 and got[1].tolist() == [True, False, False, False, False]
    # G reported: E (0.9) and F (0.75) go too; from 0.7 on, C stays
    got = partly_nested({(0, 1): table}, [np.ones(3, bool), every], 0.5)
    assert got[1].tolist() == [True, False, True, True, False]
    got = partly_nested({(0, 1): table}, [np.ones(3, bool), every], 0.7)
    assert got[1].tolist() == [False, False, True, True, False]
    # an unreported region is never dropped, and judged by the same reported sets
    got = partly_nested({(0, 1): table}, [np.ones(3, bool), ~every], 0.5)
    assert not got[1].any() and not got[0].any()
    with pytest.raises(ValueError, match="nested_min_share"):
        DiscoveryParams(nested_min_share=0.95)
    assert DiscoveryParams().nested_min_share == 0.5 and DiscoveryParams.thesis().nested_min_share == 0.0


def test_params_from_dict_rejects_unknown_keys():
    assert DiscoveryParams.from_dict({"track_window": 4}).track_window == 4
    with pytest.raises(ValueError, match="seg_kk"):
        DiscoveryParams.from_dict({"seg_kk": 1})


def test_candidates_carry_consistent_attributes(world):
    pipe = _pipeline(world)
    for k in range(7):
        fr = world.render((10 + 1.5 * k) * DEG, -5 * DEG)
        res = pipe.process(fr.rgb, fr.pan, fr.tilt, stamp=0.1 * k)
    assert res.candidates, "a static textured room must give coherent candidates after 5 frames"
    assert set(res.timings) >= {"segment", "rag", "merge", "track", "total"}
    assert res.timings["total"] >= res.timings["segment"] > 0
    cam = world.camera
    for c in res.candidates:
        m = c.mask()
        assert m.shape == (240, 320) and m.dtype == bool
        assert m.sum() == c.area_px
        ys, xs = np.nonzero(m)
        assert c.bbox == (xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)
        assert c.centroid_px == pytest.approx((xs.mean(), ys.mean()))
        p, t = pixels_to_directions(cam, c.centroid_px[0], c.centroid_px[1], fr.pan, fr.tilt)
        assert (c.pan, c.tilt) == pytest.approx((float(p), float(t)))
        assert c.lifespan >= 5 and c.angular_radius > 0 and c.solid_angle > 0
        crop, cmask = c.crop(fr.rgb)
        assert crop.shape[:2] == cmask.shape == (c.bbox[3], c.bbox[2]) and cmask.any()
        assert np.allclose(c.mean_rgb, fr.rgb[m].mean(axis=0), atol=3.0)  # working-res mean vs input-res mean
    # Ids are unique across the segmentation levels; a later level's candidate never duplicates an earlier one's.
    ids = [c.id for c in res.candidates] + [s.id for s in res.segments]
    assert len(ids) == len(set(ids))
    assert len(res.levels) == 1 + len(DiscoveryParams().extra_levels)
    assert {c.level for c in res.candidates} <= set(range(len(res.levels)))
    fine = [c for c in res.candidates if c.level == 0]
    coarse = [c for c in res.candidates if c.level > 0]
    assert fine
    for c in coarse:
        for f in fine:
            inter = np.count_nonzero(c.mask() & f.mask())
            assert inter / np.count_nonzero(c.mask() | f.mask()) <= 0.7 + 0.05  # not a duplicate of a fine one


def test_memory_stays_bounded_over_many_frames(world):
    pipe = _pipeline(world, track_window=6)
    max_nodes = [0] * len(pipe.levels)
    for k in range(80):
        # Ping-pong pan sweep: segments keep entering and leaving the view.
        pan = (-40 + abs((k * 3) % 120 - 60) * 1.3) * DEG
        fr = world.render(pan, 0.0)
        res = pipe.process(fr.rgb, fr.pan, fr.tilt)
        for i, (lv, lres) in enumerate(zip(pipe.levels, res.levels, strict=True)):
            max_nodes[i] = max(max_nodes[i], lres.graph.n)
            # Every level's history is a ring buffer of the window, and only tracks seen within it are kept.
            assert lv.tracker.history_length <= 6
            assert lv.tracker.track_count <= 6 * max_nodes[i]
            frames, tracks, m = lv.tracker.existence_matrix()
            assert m.shape[0] <= 6 and m.shape[1] == tracks.size <= 6 * max_nodes[i]
    assert all(lv.tracker.history_length == 6 for lv in pipe.levels)
    assert len(pipe.levels) == 3


def test_head_motion_is_compensated_in_directions():
    # The same object seen at two head pans has the same direction, not the same pixel.
    world = SyntheticWorld(
        PinholeCamera.from_fov(320, 240, 58.0, 45.0),
        resolution_deg=0.2,
        objects=[(3.0, 2.0, 12.0, (200, 40, 40), "rect")],
    )
    pipe = _pipeline(world)
    found = []
    for pan in (0.0, 6 * DEG):
        fr = world.render(pan, 0.0)
        g = pipe.process(fr.rgb, fr.pan, fr.tilt).graph
        red = int(np.argmax(g.rgb[:, 0] - g.rgb[:, 1]))
        found.append((g.pan[red], g.tilt[red], g.centroid[red, 0], g.area_px[red]))
    (p0, t0, u0, a0), (p1, t1, u1, a1) = found
    assert a1 == pytest.approx(a0, rel=0.05)
    # Within half a degree: the pixel centroid of a perspective image is not exactly the image of the centre.
    assert p1 == pytest.approx(p0, abs=0.5 * DEG) and p0 == pytest.approx(3 * DEG, abs=0.5 * DEG)
    assert t1 == pytest.approx(t0, abs=0.5 * DEG) and t0 == pytest.approx(2 * DEG, abs=0.5 * DEG)
    assert u1 - u0 == pytest.approx(33, abs=3)  # pan is positive to the left: the object moved ~33 px right


def test_debug_image_draws_green_candidates_and_red_segments(world):
    pipe = _pipeline(world)
    for _ in range(5):
        fr = world.render(0.0, 0.0)
        res = pipe.process(fr.rgb, fr.pan, fr.tilt)
    img = debug_image(fr.rgb, res)
    assert img.shape == fr.rgb.shape and img.dtype == np.uint8
    assert fr.rgb is not img
    for c in res.candidates:
        u, v = (int(round(x)) for x in c.centroid_px)
        assert tuple(img[v, u]) == (0, 255, 0)
    for s in res.segments:
        u, v = (int(round(x)) for x in s.centroid_px)
        assert tuple(img[v, u]) in {(255, 0, 0), (0, 255, 0)}  # a green cross may be drawn over it


def test_thesis_parameters_run_at_full_resolution(world):
    pipe = DiscoveryPipeline(DiscoveryParams.thesis(320, 240), world.camera)
    fr = world.render(0.0, 0.0)
    res = pipe.process(fr.rgb, fr.pan, fr.tilt)
    assert res.graph.labels.shape == (240, 320)
    assert res.graph.area_px.min() >= 250  # min size 1000 at 640x480 is 250 at 320x240


def test_a_camera_info_at_another_binning_is_scaled():
    cam = PinholeCamera.xtion()
    pipe = DiscoveryPipeline(DiscoveryParams(working_width=80, working_height=60), cam)
    rgb = np.zeros((240, 320, 3), np.uint8)
    rgb[:, 160:] = 200
    res = pipe.process(rgb, 0.0, 0.0)
    assert res.graph.input_shape == (240, 320)
    # The right half's centroid is ~14.5 deg right of the axis (pan is positive to the left).
    right = int(np.argmax(res.graph.centroid[:, 0]))
    assert math.degrees(res.graph.pan[right]) == pytest.approx(-14.5, abs=1.0)


def test_bad_inputs_are_rejected(world):
    pipe = _pipeline(world)
    with pytest.raises(ValueError, match="uint8"):
        pipe.process(np.zeros((240, 320, 3), np.float32), 0.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        pipe.process(np.zeros((240, 320, 3), np.uint8), float("nan"), 0.0)


def test_bench_reports_pipeline_against_segmentation_alone():
    # What the figures are, not how fast they come out (that is the benchmark's job: ./apes bench discovery).
    out = run_discovery_bench(seconds=0.2, frames=6, baseline_frames=1)
    assert (out["width"], out["height"]) == (640, 480) and out["threads"] == 1
    assert out["frames_timed"] >= 6 and out["source"] == "apes_sim:lab"
    # the sim's range images, as the depth camera's on the robot, go to a second pipeline timed in the same loop
    depth = out["with_depth"]
    assert depth["fps"] == pytest.approx(1000.0 / depth["pipeline_ms"]) and depth["candidates_per_frame"] > 0
    assert depth["speedup_vs_thesis"] == pytest.approx(1000.0 / out["thesis_fps"] / depth["pipeline_ms"])
    # the baseline is timed inside the loop: one thesis frame per BASELINE_EVERY pipeline frames, at least one
    assert out["thesis_frames_timed"] >= max(1, out["frames_timed"] // 4)
    assert out["fps"] == pytest.approx(1000.0 / out["pipeline_ms"])
    assert out["segmentation_fps"] == pytest.approx(1000.0 / out["segmentation_ms"])
    assert out["overhead_pct"] == pytest.approx(100 * (1 - out["segmentation_ms"] / out["pipeline_ms"]))
    assert out["speedup_vs_thesis"] == pytest.approx(1000.0 / out["thesis_fps"] / out["pipeline_ms"])
    assert out["levels"] == ["256x192", "128x96", "128x96"]  # the configured levels were timed


def test_bench_against_a_git_revision_runs_both_codes_alternately_and_cleans_up():
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    out = run_against("HEAD", runs=1, seconds=0.2)
    assert out["against_commit"] == head.stdout.strip() and len(out["pairs"]) == 1
    pair = out["pairs"][0]
    assert pair["this"]["candidates_per_frame"] > 0 and pair["against"]["candidates_per_frame"] > 0
    clean = subprocess.run(["git", "-C", str(root), "diff", "--quiet", "HEAD", "--", "src/attentive_robot"]).returncode
    if clean == 0:  # HEAD's discovery is this checkout's: it finds the same on the same frames
        assert pair["this"]["candidates_per_frame"] == pair["against"]["candidates_per_frame"]
    assert out["pipeline_ms_ratio"] == pytest.approx(pair["this"]["pipeline_ms"] / pair["against"]["pipeline_ms"])
    assert out["with_depth_pipeline_ms_ratio"] == pytest.approx(
        pair["this"]["with_depth"]["pipeline_ms"] / pair["against"]["with_depth"]["pipeline_ms"]
    )
    listed = subprocess.run(["git", "-C", str(root), "worktree", "list"], capture_output=True, text=True).stdout
    assert "apes-bench-" not in listed  # the revision's worktree is gone
    with pytest.raises(ValueError, match="no such git revision"):
        run_against("no-such-revision-here", runs=1, seconds=0.2)


def test_range_jumps_cut_a_segment_of_one_colour_only_with_depth_and_the_rule_on():
    rgb = np.full((480, 640, 3), 120, np.uint8)
    depth = np.full((480, 640), 2.0, np.float32)
    depth[:, 320:] = 3.0  # two surfaces of one grey, 1 m apart
    on = DiscoveryPipeline(DiscoveryParams())  # shipped: 0.1
    off = DiscoveryPipeline(DiscoveryParams(range_jump=0.0))
    assert DiscoveryParams.thesis().range_jump == 0.0
    assert [lv.graph.n for lv in on.process(rgb, 0.0, 0.0, 0.0, depth=depth).levels] == [2, 2, 2]
    assert [lv.graph.n for lv in on.process(rgb, 0.0, 0.0, 0.1).levels] == [1, 1, 1]  # no depth: no rule
    assert [lv.graph.n for lv in off.process(rgb, 0.0, 0.0, 0.0, depth=depth).levels] == [1, 1, 1]
    with pytest.raises(ValueError, match="does not match"):
        on.process(rgb, 0.0, 0.0, 0.2, depth=depth[:240])
    with pytest.raises(ValueError, match="range_jump"):
        DiscoveryParams(range_jump=-0.1)
