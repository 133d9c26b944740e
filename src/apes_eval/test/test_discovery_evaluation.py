"""Discovery scoring (thesis Table 2.1) on hand-made label images, and the evaluation runners: scene, video, bag."""

import math
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from apes_common.geometry import PinholeCamera, angular_distance, directions_to_pixels, pixels_to_directions
from apes_eval.discovery_bag import eval_bag
from apes_eval.discovery_scene import eval_scene, serpentine_path
from apes_eval.discovery_scoring import (
    PrecisionBreakdown,
    TrackPurity,
    dominant_objects,
    nesting,
    score_frame,
    score_labels,
    score_result,
    summarise,
)
from apes_eval.discovery_stability import VideoFigures, _Seen, warp_mask
from apes_eval.discovery_video import PanningWindow, eval_video, panning_head
from apes_sim.synthetic import SyntheticWorld
from attentive_robot.discovery import DiscoveryParams
from attentive_robot.discovery.pipeline import DiscoveryPipeline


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
    # 20 frames of the sweep; measured here: recall 0.86 (0.65 before range_jump and nested_min_share; the first
    # frames have no candidate yet: coherence), precision 0.94, 4.7 candidates and 5 visible objects per frame. The
    # floors are well below.
    out = eval_scene("lab", frames=20)
    assert out["frames"] == 20 and out["scene"] == "lab"
    assert out["visible_per_frame"] > 2  # walls, floor and objects are in view
    assert out["recall"] >= 0.35 and out["precision"] >= 0.5 and out["precision_pooled"] >= 0.5
    assert 1 <= out["candidates_per_frame"] <= 20


@pytest.mark.parametrize("shadows", [False, True])
def test_eval_scene_gives_discovery_the_depth_cameras_shadows_when_asked(monkeypatch, shadows):
    # the synthetic world with a range image: a wall 4 m away and a near box (1 m) in the middle columns
    cam = PinholeCamera.from_fov(160, 120, 58.0, 45.0)
    inner = SyntheticWorld(cam, n_objects=4, seed=2, resolution_deg=0.4)
    depth = np.full((120, 160), 4.0, np.float32)
    depth[:, 70:90] = 1.0

    class WithDepth:
        def render(self, pan, tilt):
            return SimpleNamespace(**vars(inner.render(pan, tilt)), depth=depth)

        def close(self):
            inner.close()

    seen = []
    real = DiscoveryPipeline.process

    def process(self, rgb, pan, tilt, stamp=None, depth=None):
        seen.append(None if depth is None else np.array(depth))
        return real(self, rgb, pan, tilt, stamp, depth)

    monkeypatch.setattr(DiscoveryPipeline, "process", process)
    params = DiscoveryParams(working_width=160, working_height=120, range_jump=0.1)
    out = eval_scene("synthetic-depth", frames=3, params=params, world=WithDepth(), depth_shadows=shadows)
    assert len(seen) == 3 and out.get("depth_shadows", False) == shadows
    # fx 144 px, baseline 7.5 cm: disparities 2.7 and 10.8 px, a strip of 7-8 columns left of the box
    nan_cols = np.flatnonzero(np.isnan(seen[0]).all(axis=0))
    if shadows:
        assert 62 <= nan_cols.min() and nan_cols.max() == 69 and 7 <= nan_cols.size <= 8
    else:
        assert nan_cols.size == 0


def _write_video(path, frames, size=(160, 120), fps=10.0):
    # Lossless (FFV1): the test controls every pixel; MJPG ringing would add its own segments.
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), fps, size)
    assert vw.isOpened()
    for f in frames:
        vw.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    vw.release()


def _static_video(tmp_path):
    """A 20-frame 160x120 video of a still synthetic scene, and discovery parameters at its size."""
    world = SyntheticWorld(
        PinholeCamera.from_fov(160, 120, 58.0, 45.0), n_objects=6, seed=4, resolution_deg=0.4, noise=1.0
    )
    path = tmp_path / "static.avi"
    _write_video(path, [world.render(0.1, 0.0).rgb for _ in range(20)])
    # A still head waits still_min_age_s for a candidate, a turning one steady_lifespan frames: the tests that
    # compare a still reading with a panning one ask for the same under both.
    return path, DiscoveryParams(working_width=160, working_height=120, still_min_age_s=0.0)


def test_eval_video_on_a_static_scene_is_stable(tmp_path):
    path, params = _static_video(tmp_path)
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


VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")  # Debian opencv-doc (tools/apt-packages.txt)


def test_real_footage_regression_on_a_clip_of_vtest():
    # The first 10 s (100 frames, 768x576) of a real indoor video: sensor noise, compression, people walking.
    # The ceilings sit well above the shipped method's figures (docs/results.md, D12) and well below those of the
    # literal thesis method on the same clip.
    assert VTEST.is_file(), f"{VTEST} missing: install opencv-doc (tools/apt-packages.txt)"
    out = eval_video(str(VTEST), max_frames=100)
    assert out["frames"] == 100 and out["fps_video"] == pytest.approx(10.0)
    assert 3 <= out["candidates_per_frame"] <= 20
    assert out["id_switches_per_minute"] <= 60
    assert out["mean_lifespan"] >= 45


def test_real_footage_regression_with_the_head_panning():
    # The same 10 s seen by a head panning at 5 deg/s (a window warped across the frame, the robot's case on real
    # pixels). The ceilings sit between the shipped figures (D12) and those with border segments excused from the
    # steadiness rule and their size compared in tracking.
    assert VTEST.is_file(), f"{VTEST} missing: install opencv-doc (tools/apt-packages.txt)"
    out = eval_video(str(VTEST), max_frames=100, pan_window_speed_deg=5.0)
    assert out["frames"] == 100 and out["window"] == [640, 480]
    assert 3 <= out["candidates_per_frame"] <= 20
    assert out["id_switches_per_minute"] <= 100
    assert out["mean_lifespan"] >= 45


def test_real_footage_read_as_if_the_head_panned_keeps_its_ids_with_the_views_common_motion():
    # The same 10 s read with --pan-speed-deg 20: the image still while the head angle moves 2 deg a frame, so the
    # whole view moves on the sphere (as where joint states are late against the images). Measured with the shipped
    # parameters: 11.8 candidates per frame, 42 switches per minute (7 switches), lifespan 52.3; without moving the
    # previous segments by the view's common motion (track_drift_min_matches 0): 11.6, 54, 43.8. Before
    # nested_min_share (0): 15.0, 18, 52.5 against 14.2, 48, 44.2 (over the whole video 34 against 32 a minute).
    assert VTEST.is_file(), f"{VTEST} missing: install opencv-doc (tools/apt-packages.txt)"
    shipped = eval_video(str(VTEST), max_frames=100, pan_speed_deg=20.0)
    off = eval_video(str(VTEST), max_frames=100, pan_speed_deg=20.0, params=DiscoveryParams(track_drift_min_matches=0))
    assert 3 <= shipped["candidates_per_frame"] <= 20
    assert shipped["id_switches_per_minute"] <= 48 < off["id_switches_per_minute"]
    assert shipped["mean_lifespan"] > off["mean_lifespan"]


def test_head_motion_estimated_from_the_images_of_real_footage():
    # A moving camera that reports nothing: through the window panning at 5 deg/s, discovery given the estimated
    # angles must find about as many candidates as with the true ones (far more than with the angles withheld) and
    # the estimate must follow the true pan (D12). On the still clip the estimate must see no motion: the same
    # figures as without it.
    assert VTEST.is_file(), f"{VTEST} missing: install opencv-doc (tools/apt-packages.txt)"
    known = eval_video(str(VTEST), max_frames=100, pan_window_speed_deg=5.0)
    est = eval_video(str(VTEST), max_frames=100, pan_window_speed_deg=5.0, estimate_motion=True)
    assert est["estimate_motion"] and est["motion_error_deg"]["mean"] < 1.0 and est["motion_error_deg"]["max"] < 2.5
    assert est["candidates_per_frame"] >= 0.8 * known["candidates_per_frame"]
    assert est["id_switches_per_minute"] <= 100 and est["mean_lifespan"] >= 45
    keys = ("candidates_per_frame", "id_switches_per_minute", "mean_lifespan")
    still = eval_video(str(VTEST), max_frames=100, estimate_motion=True)
    plain = eval_video(str(VTEST), max_frames=100)
    assert [still[k] for k in keys] == [plain[k] for k in keys] and "motion_error_deg" not in still
    with pytest.raises(ValueError, match="estimate_motion"):
        eval_video(str(VTEST), max_frames=2, pan_speed_deg=5.0, estimate_motion=True)


def test_a_video_read_as_if_the_head_panned_moves_the_directions(tmp_path):
    # The head sweeps back and forth between -90 and +90 deg at the given speed.
    assert panning_head(0.0, 20.0, 0.0) == pytest.approx(0.0)
    assert math.degrees(panning_head(0.0, 20.0, 2.0)) == pytest.approx(40.0)
    assert math.degrees(panning_head(80.0, 20.0, 1.0)) == pytest.approx(80.0)  # 100 deg, back from the limit
    assert math.degrees(panning_head(0.0, 20.0, 18.0)) == pytest.approx(0.0)  # 360 deg of travel: back
    path, params = _static_video(tmp_path)
    still = eval_video(str(path), params=params)
    panned = eval_video(str(path), params=params, pan_speed_deg=20.0)
    assert panned["pan_speed_deg"] == 20.0 and panned["frames"] == 20
    # 2 deg a frame is well within what the tracker follows: about the same candidates, and ids mostly kept
    # (measured: 4.55 against 4.25 candidates per frame, 1 switch against 0, lifespan 16.5 against 19.8; border
    # segments are not held to the steadiness rule while the head turns).
    assert still["id_switches"] == 0 and still["mean_lifespan"] > 15
    assert panned["candidates_per_frame"] == pytest.approx(still["candidates_per_frame"], rel=0.3)
    assert panned["id_switches"] <= 2 and panned["mean_lifespan"] > 10


def _write_mission_bag(
    path,
    frames,
    angles,
    stamp0=100.0,
    rate=10.0,
    camera=None,
    depths=None,
    candidates=None,
    live_ranges=None,
    camera_ns="/camera",
):
    """A bag as ./apes demo records one, with the topics eval_bag reads: the camera's images and CameraInfo, the
    joint states at twice the image rate, the exploration's state when the base point starts and, given depths,
    the registered depth images (32FC1 metres or 16UC1 millimetres) of the images' stamps, each written after its
    image as a camera driver's second topic arrives, and, given candidates (each frame's candidate pixel areas;
    None: a frame the node dropped), /discovery/candidates as the live node published them, their ranges
    live_ranges[i] (default: 1.5 m with depth images, NaN without); camera_ns: the camera driver's namespace (its
    topics rgb/image_raw, rgb/camera_info, depth_registered/image_raw under it)."""
    from bag_types import typestore
    from rosbags.rosbag1 import Writer

    ts = typestore(
        "attentive_robot/ObjectCandidate", "attentive_robot/ObjectCandidateArray", "attentive_robot/ExplorationState"
    )
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    Image, Info = ts.types["sensor_msgs/msg/Image"], ts.types["sensor_msgs/msg/CameraInfo"]
    Joints = ts.types["sensor_msgs/msg/JointState"]
    Roi = ts.types["sensor_msgs/msg/RegionOfInterest"]
    State = ts.types["attentive_robot/msg/ExplorationState"]
    if candidates is not None:
        Cand, CandArray = (
            ts.types["attentive_robot/msg/ObjectCandidate"],
            ts.types["attentive_robot/msg/ObjectCandidateArray"],
        )

    def header(t):
        sec = int(t)
        return Header(seq=0, stamp=Time(sec=sec, nanosec=int(round((t - sec) * 1e9))), frame_id="camera")

    with Writer(path) as w:
        c_img = w.add_connection(f"{camera_ns}/rgb/image_raw", Image.__msgtype__, typestore=ts)
        c_info = w.add_connection(f"{camera_ns}/rgb/camera_info", Info.__msgtype__, typestore=ts)
        c_js = w.add_connection("/joint_states", Joints.__msgtype__, typestore=ts)
        c_state = w.add_connection("/exploration/state", State.__msgtype__, typestore=ts)

        def exploring(t, fixations):
            msg = State(header=header(t), state=State.EXPLORING, base_point=0, fixations=fixations, reason="")
            w.write(c_state, int(t * 1e9), ts.serialize_ros1(msg, State.__msgtype__))

        if depths is not None:
            c_depth = w.add_connection(f"{camera_ns}/depth_registered/image_raw", Image.__msgtype__, typestore=ts)
        if candidates is not None:
            c_cand = w.add_connection("/discovery/candidates", CandArray.__msgtype__, typestore=ts)
        exploring(stamp0, 0)
        for i, (rgb, (pan, tilt)) in enumerate(zip(frames, angles, strict=True)):
            t = stamp0 + i / rate
            if i == len(frames) // 2:  # a fixation of the same base point: tracks go on
                exploring(t, 1)
            for dt in (0.0, 0.5 / rate):  # joint states at twice the image rate; the head moves linearly
                nxt = angles[min(i + 1, len(angles) - 1)]
                p = pan + (nxt[0] - pan) * dt * rate
                js = Joints(
                    header=header(t + dt),
                    name=["head_pan_joint", "head_tilt_joint"],
                    position=np.array([p, tilt]),
                    velocity=np.zeros(0),
                    effort=np.zeros(0),
                )
                w.write(c_js, int((t + dt) * 1e9), ts.serialize_ros1(js, Joints.__msgtype__))
            if camera is not None:
                k = np.array([camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0])
                info = Info(
                    header=header(t),
                    height=camera.height,
                    width=camera.width,
                    distortion_model="plumb_bob",
                    D=np.zeros(5),
                    K=k,
                    R=np.eye(3).ravel(),
                    P=np.concatenate([k.reshape(3, 3), np.zeros((3, 1))], axis=1).ravel(),
                    binning_x=0,
                    binning_y=0,
                    roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
                )
                w.write(c_info, int(t * 1e9), ts.serialize_ros1(info, Info.__msgtype__))
            h, wd = rgb.shape[:2]
            img = Image(
                header=header(t),
                height=h,
                width=wd,
                encoding="rgb8",
                is_bigendian=0,
                step=wd * 3,
                data=np.ascontiguousarray(rgb).ravel(),
            )
            w.write(c_img, int(t * 1e9) + 1, ts.serialize_ros1(img, Image.__msgtype__))
            if depths is not None:
                d = np.ascontiguousarray(depths[i])
                enc = "16UC1" if d.dtype == np.uint16 else "32FC1"
                dimg = Image(
                    header=header(t),
                    height=d.shape[0],
                    width=d.shape[1],
                    encoding=enc,
                    is_bigendian=0,
                    step=d.shape[1] * d.itemsize,
                    data=d.view(np.uint8).ravel(),
                )
                w.write(c_depth, int(t * 1e9) + 2, ts.serialize_ros1(dimg, Image.__msgtype__))
            if candidates is not None and candidates[i] is not None:
                live_range = (1.5 if depths is not None else math.nan) if live_ranges is None else live_ranges[i]
                roi = Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
                empty = Image(
                    header=header(t),
                    height=0,
                    width=0,
                    encoding="mono8",
                    is_bigendian=0,
                    step=0,
                    data=np.zeros(0, np.uint8),
                )
                cands = [
                    Cand(
                        id=k,
                        pan=0.0,
                        tilt=0.0,
                        angular_radius=0.0,
                        solid_angle=0.0,
                        area_px=area,
                        mean_rgb=np.zeros(3, np.float32),
                        lifespan=1,
                        range=live_range,
                        bbox=roi,
                        mask=empty,
                    )
                    for k, area in enumerate(candidates[i])
                ]
                arr = CandArray(header=header(t), head_pan=pan, head_tilt=tilt, segments=len(cands), candidates=cands)
                w.write(c_cand, int(t * 1e9) + 3, ts.serialize_ros1(arr, CandArray.__msgtype__))


def test_eval_bag_reruns_discovery_on_the_recorded_frames(tmp_path):
    cam = PinholeCamera.from_fov(160, 120, 58.0, 45.0)
    world = SyntheticWorld(cam, n_objects=6, seed=4, resolution_deg=0.4, noise=1.0)
    angles = [(math.radians(-10.0 + 1.0 * i), 0.0) for i in range(24)]  # the head panning at 10 deg/s
    frames = [world.render(p, t).rgb for p, t in angles]
    bag = tmp_path / "mission.bag"
    _write_mission_bag(bag, frames, angles, camera=cam)
    params = DiscoveryParams(working_width=160, working_height=120)
    out = eval_bag(str(bag), params=params)
    assert out["frames"] == 24 and out["frames_skipped"] == 0
    assert out["fps_video"] == pytest.approx(10.0)
    # The same figures as discovery run directly on those frames at those head angles.
    pipe = DiscoveryPipeline(params, cam)
    direct = VideoFigures(params.track_window)
    for i, (rgb, (p, t)) in enumerate(zip(frames, angles, strict=True)):
        direct.update(pipe.process(rgb, p, t, stamp=100.0 + i / 10.0))
    want = direct.figures(10.0)
    for key in ("candidates_per_frame", "id_switches", "mean_lifespan", "candidate_ids"):
        assert out[key] == pytest.approx(want[key]), key
    assert out["candidates_per_frame"] > 1


def test_eval_bag_reads_a_camera_driver_of_another_name_as_the_recorded_camera(tmp_path):
    # an Xtion driver in its own namespace, recorded without mission_info: found by type and name
    cam, angles, frames, metres, params = _panning_sweep_with_depth()
    figures = {}
    for ns in ("/camera", "/xtion"):
        bag = tmp_path / f"{ns.strip('/')}.bag"
        _write_mission_bag(bag, frames, angles, camera=cam, depths=metres, camera_ns=ns)
        figures[ns] = eval_bag(str(bag), params=params)
    assert figures["/xtion"]["frames"] == 16 and figures["/xtion"]["frames_with_depth"] == 16
    for key in ("candidates_per_frame", "id_switches", "mean_lifespan", "candidate_ids"):
        assert figures["/xtion"][key] == pytest.approx(figures["/camera"][key]), key


def _panning_sweep_with_depth():
    """16 frames of a synthetic room panned at 10 deg/s, with depth images: objects at 1.5 m before a wall at 4 m,
    the image's right half twice as far (a cut down every segment there), and discovery cutting at range jumps."""
    cam = PinholeCamera.from_fov(160, 120, 58.0, 45.0)
    world = SyntheticWorld(cam, n_objects=6, seed=4, resolution_deg=0.4, noise=1.0)
    angles = [(math.radians(-10.0 + 1.0 * i), 0.0) for i in range(16)]
    rendered = [world.render(p, t) for p, t in angles]
    step = np.where(np.arange(160) >= 80, 2.0, 1.0)[None, :]
    metres = [(np.where(f.instance > 0, 1.5, 4.0) * step).astype(np.float32) for f in rendered]
    params = DiscoveryParams(working_width=160, working_height=120, range_jump=0.1)
    return cam, angles, [f.rgb for f in rendered], metres, params


def test_eval_bag_gives_discovery_the_recorded_depth_images_as_the_node_does(tmp_path):
    """With range_jump on, each frame is cut where its recorded depth image jumps, as the live node cuts it: the
    bag's figures are those of the pipeline given the same depth images, and differ from those without them."""
    cam, angles, frames, metres, params = _panning_sweep_with_depth()

    def direct(depths):
        pipe = DiscoveryPipeline(params, cam)
        figures, areas = VideoFigures(params.track_window), []
        for i, (rgb, (p, t)) in enumerate(zip(frames, angles, strict=True)):
            res = pipe.process(rgb, p, t, stamp=100.0 + i / 10.0, depth=None if depths is None else depths[i])
            figures.update(res)
            areas.append([int(c.area_px) for c in res.candidates])
        return figures.figures(10.0), areas

    (with_depth, live), (without, _) = direct(metres), direct(None)
    assert with_depth["candidate_ids"] != without["candidate_ids"]  # the depth images change what is found
    keys = ("candidates_per_frame", "id_switches", "mean_lifespan", "candidate_ids")
    for name, depths in (("metres", metres), ("millimetres", [np.rint(d * 1000).astype(np.uint16) for d in metres])):
        bag = tmp_path / f"{name}.bag"
        _write_mission_bag(bag, frames, angles, camera=cam, depths=depths, candidates=live)
        out = eval_bag(str(bag), params=params)
        assert (out["frames"], out["frames_with_depth"], out["bad_depth_images"]) == (16, 16, 0), name
        assert out["as_recorded"] == {"frames": 16, "same_candidates": 16, "share": 1.0}  # the node's candidates
        for key in keys:
            assert out[key] == pytest.approx(with_depth[key]), (name, key)
    # range_jump off, as the node: the depth images are not read.
    off = eval_bag(str(tmp_path / "metres.bag"), params=replace(params, range_jump=0.0))
    assert off["frames_with_depth"] == 0
    # Depth images of another size are counted and the frames go on without them.
    bag = tmp_path / "small.bag"
    _write_mission_bag(bag, frames, angles, camera=cam, depths=[d[::2, ::2] for d in metres], candidates=live)
    out = eval_bag(str(bag), params=params)
    assert (out["frames"], out["frames_with_depth"], out["bad_depth_images"]) == (16, 0, 16)
    assert out["as_recorded"]["frames"] == 16 and out["as_recorded"]["same_candidates"] < 16  # not the node's
    for key in keys:
        assert out[key] == pytest.approx(without[key]), key


def test_eval_bag_follows_the_frames_the_node_dropped_and_those_it_had_no_depth_for(tmp_path):
    """Where the live node's candidates are recorded, the replay leaves out the frames the node dropped (no
    candidates message at their stamp) and runs without the depth image a frame's candidates have no range from
    (it came too late for the node): the figures are those of the pipeline given what the node had."""
    cam, angles, frames, metres, params = _panning_sweep_with_depth()
    dropped, late = {5, 6}, {9, 10}
    pipe = DiscoveryPipeline(params, cam)
    figures, live = VideoFigures(params.track_window), []
    for i, (rgb, (p, t)) in enumerate(zip(frames, angles, strict=True)):
        if i in dropped:
            live.append(None)
            continue
        res = pipe.process(rgb, p, t, stamp=100.0 + i / 10.0, depth=None if i in late else metres[i])
        figures.update(res)
        live.append([int(c.area_px) for c in res.candidates])
    assert all(live[i] for i in late)  # each late frame has candidates, whose missing ranges tell the replay
    ranges = [math.nan if i in late else 1.5 for i in range(16)]
    bag = tmp_path / "mission.bag"
    _write_mission_bag(bag, frames, angles, camera=cam, depths=metres, candidates=live, live_ranges=ranges)
    out = eval_bag(str(bag), params=params)
    assert (out["frames"], out["frames_not_processed_live"], out["frames_depth_late_live"]) == (14, 2, 2)
    assert out["frames_with_depth"] == 12
    assert out["as_recorded"] == {"frames": 14, "same_candidates": 14, "share": 1.0}
    want = figures.figures(10.0)
    for key in ("candidates_per_frame", "id_switches", "mean_lifespan", "candidate_ids"):
        assert out[key] == pytest.approx(want[key]), key


def test_eval_bag_without_images_is_a_one_line_error(tmp_path):
    from apes_eval.bag_eval import BagError

    bag = tmp_path / "empty.bag"
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    String = ts.types["std_msgs/msg/String"]
    with Writer(bag) as w:
        c = w.add_connection("/apes/mission_info", String.__msgtype__, typestore=ts)
        w.write(c, 1, ts.serialize_ros1(String(data="{}"), String.__msgtype__))
    with pytest.raises(BagError, match="no /camera/rgb/image_raw recorded"):
        eval_bag(str(bag))
    with pytest.raises(BagError, match="no such bag"):
        eval_bag(str(tmp_path / "missing.bag"))


def test_a_lost_mask_is_compared_where_its_directions_lie_after_a_head_turn():
    from attentive_robot.discovery.rag import PixelGrid

    cam = PinholeCamera.from_fov(160, 120, 58.0, 45.0)
    grid = PixelGrid(cam, 80, 60)  # a working resolution of half the input
    mask = np.zeros((60, 80), bool)
    mask[25:35, 30:40] = True
    seen = _Seen(0, mask, (0.0, 0.0), grid)
    assert warp_mask(seen, (0.0, 0.0), grid) is mask  # a still head: the image overlap
    # The head turns 5 deg to the left (pan +): what was seen moves right in the image by about fx tan(5 deg).
    moved = warp_mask(seen, (math.radians(5.0), 0.0), grid)
    shift = cam.fx * math.tan(math.radians(5.0)) * 80 / 160  # in working pixels
    ys, xs = np.nonzero(moved)
    assert xs.mean() - 34.5 == pytest.approx(shift, abs=0.6) and ys.mean() == pytest.approx(29.5, abs=0.6)
    assert moved.sum() == pytest.approx(mask.sum(), rel=0.15)
    # Turned away by more than the field of view: nothing of it is left in the image.
    assert not warp_mask(seen, (math.radians(70.0), 0.0), grid).any()


def test_a_panning_window_keeps_static_things_at_their_direction():
    frame = PinholeCamera.from_fov(768, 576, 58.0, 45.0)
    window = PanningWindow(frame, 20.0)
    cam = window.camera
    assert (cam.width, cam.height) == (640, 480) and cam.fx == frame.fx
    # Half the frame's view less half the window's (29 - 24.8 deg), a little less for the corners.
    assert 3.0 < window.amplitude_deg <= 4.2
    # A frame whose every pixel holds its own coordinates: the window shows each direction's frame pixel.
    vv, uu = np.mgrid[0:576, 0:768]
    coded = np.stack([uu // 4, vv // 4, np.zeros_like(uu)], axis=-1).astype(np.uint8)
    pans = []
    for k in range(30):
        view, pan, tilt = window.at(coded, k / 10.0)
        pans.append(math.degrees(pan))
        assert view.shape == (480, 640, 3)
        for u, v in ((5, 5), (634, 474), (320, 240), (100, 400)):
            p, t = pixels_to_directions(cam, u + 0.5, v + 0.5, pan, tilt)
            fu, fv, _ = directions_to_pixels(frame, p, t, 0.0, 0.0)
            assert abs(int(view[v, u, 0]) - float(fu) / 4) <= 1.0 and abs(int(view[v, u, 1]) - float(fv) / 4) <= 1.0
    steps = np.diff(pans)
    # 20 deg/s at 10 frames/s: 2 deg a frame, back and forth within the amplitude, from the frame's own view.
    assert pans[0] == 0.0 and max(np.abs(pans)) <= window.amplitude_deg + 1e-9
    assert np.median(np.abs(steps)) == pytest.approx(2.0, abs=1e-6) and (steps > 0).any() and (steps < 0).any()
    still = PanningWindow(frame, 0.0)
    assert still.at(coded, 3.0)[1] == 0.0
    with pytest.raises(ValueError):
        PanningWindow(frame, -1.0)


def test_a_static_video_seen_through_a_panning_window_keeps_its_ids(tmp_path):
    path, _ = _static_video(tmp_path)
    params = DiscoveryParams(working_width=132, working_height=100, still_min_age_s=0.0)
    still = eval_video(str(path), params=params, pan_window_speed_deg=0.0)
    panned = eval_video(str(path), params=params, pan_window_speed_deg=20.0)
    assert panned["window"] == [132, 100] and panned["pan_window_speed_deg"] == 20.0
    # The window moves 5 px a frame across the still scene: its things keep their directions, so their ids.
    assert still["id_switches"] == 0 and still["mean_lifespan"] > 15
    assert panned["candidates_per_frame"] == pytest.approx(still["candidates_per_frame"], rel=0.35)
    assert panned["id_switches"] <= 2 and panned["mean_lifespan"] > 10
    with pytest.raises(ValueError, match="one panning reading"):
        eval_video(str(path), params=params, pan_speed_deg=5.0, pan_window_speed_deg=5.0)


def test_sizes_of_border_segments_are_left_out_only_while_the_head_pans():
    from attentive_robot.discovery.pipeline import DiscoveryPipeline

    camera = PinholeCamera.from_fov(160, 120, 58.0, 45.0)
    world = SyntheticWorld(camera, n_objects=6, seed=4, resolution_deg=0.4, noise=1.0)
    pipe = DiscoveryPipeline(DiscoveryParams(working_width=160, working_height=120), camera)
    seen = []
    tracker = pipe.levels[0].tracker
    update = tracker.update
    tracker.update = lambda graph, partial=None: (seen.append(partial), update(graph, partial))[1]
    # Still, a pan of 2 deg a frame, a saccade of 20 deg (more than a tenth of the 58 deg view), a pan again.
    for pan_deg in (0.0, 0.0, 2.0, 22.0, 24.0):
        frame = world.render(math.radians(pan_deg), 0.0)
        pipe.process(frame.rgb, math.radians(pan_deg), 0.0)
    flagged = [int(np.count_nonzero(p)) for p in seen]
    assert flagged[0] == 0 and flagged[1] == 0 and flagged[3] == 0
    assert flagged[2] > 0 and flagged[4] > 0
    # Off (0), nothing is flagged whatever the head does.
    off = DiscoveryPipeline(DiscoveryParams(working_width=160, working_height=120, track_partial_max_turn=0.0), camera)
    got = []
    update_off = off.levels[0].tracker.update
    off.levels[0].tracker.update = lambda graph, partial=None: (got.append(partial), update_off(graph, partial))[1]
    for pan_deg in (0.0, 2.0):
        off.process(world.render(math.radians(pan_deg), 0.0).rgb, math.radians(pan_deg), 0.0)
    assert got == [None, None]
    with pytest.raises(ValueError):
        DiscoveryParams(track_partial_max_turn=-0.1)


def test_dominant_objects_and_track_purity_by_hand():
    from types import SimpleNamespace

    gt = np.full((4, 6), -1)
    gt[:, :3] = 5  # object 5 on the left half, nothing on the right
    labels = np.zeros((4, 6), int)
    labels[:, 2:] = 1  # node 0: 2 columns of object 5; node 1: 1 column of 5 and 3 of nothing
    graph = SimpleNamespace(n=2, label_image=lambda: labels)
    cands = [SimpleNamespace(id=10, level=0, label=0), SimpleNamespace(id=11, level=0, label=1)]
    result = SimpleNamespace(levels=[SimpleNamespace(graph=graph)], candidates=cands)
    assert sorted(dominant_objects(result, gt)) == [(10, 5), (11, -1)]
    purity = TrackPurity()
    assert purity.purity == 0.0
    # id 1: three frames on object 5, one on object 7; id 2: twice on no object.
    purity.update([(1, 5), (2, -1)])
    purity.update([(1, 5), (2, -1)])
    purity.update([(1, 5)])
    purity.update([(1, 7)])
    assert purity.purity == pytest.approx((3 + 2) / 6)


def _two_level_result(level_images, chosen):
    """A FrameResult stand-in: label images per level and the candidate labels reported on each."""
    from types import SimpleNamespace

    levels, cands = [], []
    for lv, (img, labels) in enumerate(zip(level_images, chosen, strict=True)):
        graph = SimpleNamespace(n=int(img.max()) + 1, label_image=lambda img=img: img, input_shape=img.shape)
        levels.append(SimpleNamespace(graph=graph))
        cands += [
            SimpleNamespace(id=10 * lv + k, level=lv, label=k, area_px=int((img == k).sum()), graph=graph)
            for k in labels
        ]
    return SimpleNamespace(levels=levels, candidates=cands)


def test_nesting_and_the_precision_breakdown_by_hand():
    # Frame 1 (10 x 10): object 1 the top half, object 2 the bottom half.
    gt = np.zeros((10, 10), int)
    gt[:5], gt[5:] = 1, 2
    fine = np.zeros((10, 10), int)
    fine[5:, :4], fine[5:, 4:] = 1, 2  # 0: object 1 exactly; 1: 20 px of object 2 (IoU 0.4); 2: 30 px (IoU 0.6)
    coarse = np.zeros((10, 10), int)
    coarse[6:] = 1  # 0: rows 0-5 (60 px, object 1 IoU 0.83); 1: rows 6-9 (40 px, object 2 IoU 0.8)
    first = _two_level_result([fine, coarse], [[0, 1, 2], [0, 1]])
    # fine 0 lies wholly in coarse 0 (larger); fine 1 and 2 lie 16/20 and 24/30 in coarse 1: the levels disagree.
    assert nesting(first).tolist() == pytest.approx([1.0, 0.8, 0.8, 0.0, 0.0])
    # Frame 2: object 1 the 4 left columns, nothing drawn elsewhere; a fine candidate of 32 px on it (IoU 0.8), 24 px
    # of it inside a coarse candidate of 90 px that straddles (IoU 0.3): object 1 is hit only by a partly nested one.
    gt2 = np.full((10, 10), -1)
    gt2[:, :4] = 1
    fine2 = np.ones((10, 10), int)
    fine2[:8, :4] = 0
    coarse2 = np.zeros((10, 10), int)
    coarse2[:, 0] = 1
    second = _two_level_result([fine2, coarse2], [[0], [0]])
    assert nesting(second).tolist() == pytest.approx([0.75, 0.0])
    breakdown = PrecisionBreakdown()
    for result, truth in ((first, gt), (second, gt2)):
        score = score_result(result, truth)
        breakdown.update(result, score)
    assert score_result(first, gt).hit == [1, -1, 2, 1, 2]
    fig = breakdown.figures()
    assert fig["per_level"] == {
        "0": {"candidates": 4, "precision": 0.75},
        "1": {"candidates": 3, "precision": pytest.approx(2 / 3)},
    }
    assert fig["nested_in_other_level"] == {
        "<0.5": {"candidates": 3, "precision": pytest.approx(2 / 3)},
        "0.5-0.95": {"candidates": 3, "precision": pytest.approx(2 / 3)},
        ">=0.95": {"candidates": 1, "precision": 1.0},
    }
    assert fig["per_size"] == {">=0.2": {"candidates": 7, "precision": pytest.approx(5 / 7)}}
    assert (fig["hit_object_frames"], fig["hit_only_by_partly_nested"]) == (3, 1)


def test_the_replay_takes_the_discovery_nodes_parameters_that_the_bag_recorded():
    from apes_common.params import ParameterError
    from apes_eval.discovery_bag import recorded_node_params
    from attentive_robot.node_params import DiscoveryNodeParams

    # mission_info's "discovery" holds the node's ~private parameters: DiscoveryParams' and the node's own.
    info = {"parameters": {"discovery": {"max_extrapolation_s": 0.3, "depth_buffer": 4, "range_jump": 0.2}}}
    assert recorded_node_params(info) == DiscoveryNodeParams(max_extrapolation_s=0.3, depth_buffer=4)
    assert recorded_node_params({}) == DiscoveryNodeParams()  # a bag without mission_info: the defaults
    with pytest.raises(ParameterError, match="depth_match_s"):
        recorded_node_params({"parameters": {"discovery": {"depth_match_s": "soon"}}})
