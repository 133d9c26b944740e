"""The per-frame inputs of discovery (FrameInputAssembler), shared by the discovery node and the bag replay:
head angles at the image stamp, the camera at the image's size, the depth image of the stamp in metres."""

import math

import numpy as np
import pytest

from apes_common.depth import DepthBuffer
from apes_common.geometry import PinholeCamera
from attentive_robot.discovery.frame_inputs import FrameInputAssembler, FrameInputs, SkippedFrame
from attentive_robot.node_params import DiscoveryNodeParams

W, H = 64, 48


def rgb(w=W, h=H):
    img = np.full((h, w, 3), 120, np.uint8)
    img[10:30, 20:40] = (200, 40, 40)
    return img


def assembler(params=None, depth_in_pipeline=True, **kw):
    """An assembler that does not wait for depth, told of depth problems in a list, with joint states at 10 and
    11 s (pan 0 to 1 rad, tilt 0.1 to 0.3)."""
    problems = []
    a = FrameInputAssembler(
        params or DiscoveryNodeParams(),
        depth_in_pipeline,
        wait_for_depth=False,
        on_depth_problem=lambda *p: problems.append(p),
        **kw,
    )
    a.history.add(10.0, 0.0, 0.1)
    a.history.add(11.0, 1.0, 0.3)
    return a, problems


def test_head_angles_are_interpolated_at_the_stamp_and_missing_past_max_extrapolation():
    a, _ = assembler()
    frame = a.assemble(rgb(), 10.25)
    assert isinstance(frame, FrameInputs)
    assert (frame.pan, frame.tilt, frame.stamp) == (pytest.approx(0.25), pytest.approx(0.15), 10.25)
    # the node's max_extrapolation_s (0.1 s by default) past the last joint state, and not beyond
    assert a.assemble(rgb(), 11.1).pan == 1.0
    assert a.assemble(rgb(), 11.11) == SkippedFrame("no head joint state at the image stamp")
    a, _ = assembler(DiscoveryNodeParams(max_extrapolation_s=0.5))
    assert a.assemble(rgb(), 11.4).pan == 1.0


def test_odd_sized_and_tiny_images_are_skipped():
    a, _ = assembler()
    assert a.assemble(rgb(63, 48), 10.5) == SkippedFrame("odd-sized or tiny image", "63x48")
    assert a.assemble(rgb(64, 47), 10.5) == SkippedFrame("odd-sized or tiny image", "64x47")
    assert a.assemble(rgb(14, 14), 10.5) == SkippedFrame("odd-sized or tiny image", "14x14")
    assert isinstance(a.assemble(rgb(16, 16), 10.5), FrameInputs)


def test_the_camera_is_camera_infos_at_the_images_size_or_the_xtions_before_one():
    a, _ = assembler()
    assert a.assemble(rgb(), 10.5).camera == PinholeCamera.xtion().scaled(W, H)
    a.camera = PinholeCamera(128, 96, 100.0, 90.0, 60.0, 50.0)  # camera_info at twice the image's size
    assert a.assemble(rgb(), 10.5).camera == PinholeCamera(W, H, 50.0, 45.0, 30.0, 25.0)


def test_the_depth_image_of_the_stamp_in_metres_or_none():
    depths = DepthBuffer(match_s=0.05)
    a, problems = assembler(depths=depths)
    mm = np.full((H, W), 1500, np.uint16)
    mm[0, 0] = 0  # no return
    depths.add(10.5, mm)
    frame = a.assemble(rgb(), 10.53)
    assert frame.depth.dtype == np.float32 and frame.depth[1, 1] == pytest.approx(1.5) and np.isnan(frame.depth[0, 0])
    assert a.assemble(rgb(), 10.6).depth is None  # none within depth_match_s: no depth, the frame goes on
    # The pipeline does not take depth (range_jump off): not looked up, but the ranges still get it.
    off, _ = assembler(depth_in_pipeline=False, depths=depths)
    frame = off.assemble(rgb(), 10.5)
    assert frame.depth is None and off.range_depth(frame)[1, 1] == pytest.approx(1.5)
    assert problems == []


def test_a_bad_depth_image_or_one_of_another_size_is_reported_and_the_frame_goes_on():
    depths = DepthBuffer(match_s=0.05)
    a, problems = assembler(depths=depths)
    depths.add(10.2, rgb())  # a colour image on the depth topic
    frame = a.assemble(rgb(), 10.2)
    assert isinstance(frame, FrameInputs) and frame.depth is None
    assert problems[0][0] == "bad depth image" and "2-D" in problems[0][1]
    half = np.full((H // 2, W // 2), 2.0, np.float32)
    depths.add(10.4, half)
    frame = a.assemble(rgb(), 10.4)
    assert frame.depth is None  # not given to the pipeline, whose cuts need the image's size ...
    assert problems[1] == ("depth image of another size", f"{W // 2}x{H // 2} for {W}x{H}")
    assert a.range_depth(frame).shape == (H // 2, W // 2)  # ... but the ranges scale the masks to it


def test_the_depth_lookup_waits_for_a_live_stream_only_when_asked():
    waits = []
    depths = DepthBuffer(match_s=0.05, clock=lambda: 0.0, wait=lambda t: (waits.append(t), depths.add(10.5, late)))
    late = np.full((H, W), 3.0, np.float32)
    depths.add(10.4, np.full((H, W), 9.0, np.float32))  # the stream is 0.1 s behind the image
    a = FrameInputAssembler(DiscoveryNodeParams(), True, depths=depths)  # the node's: it waits
    a.history.add(10.0, 0.0, 0.0)
    a.history.add(11.0, 0.0, 0.0)
    assert a.assemble(rgb(), 10.5).depth[0, 0] == 3.0 and waits == [0.05]
    replay = FrameInputAssembler(DiscoveryNodeParams(), True, history=a.history, depths=depths, wait_for_depth=False)
    assert replay.assemble(rgb(), 10.8).depth is None and waits == [0.05]


def test_head_angles_from_the_image_motion_restart_at_zero_after_reset():
    a, _ = assembler(DiscoveryNodeParams(head_from_images=True))  # its joint states are not read
    img = np.random.default_rng(0).integers(0, 255, (H, W, 3), dtype=np.uint8)
    first = a.assemble(img, 0.0)
    assert (first.pan, first.tilt) == (0.0, 0.0)
    moved = a.assemble(np.roll(img, -4, axis=1), 0.1)  # the view moved 4 px left: the head turned right
    assert moved.pan < -math.radians(1.0)  # about 4 deg: ImageMotionHead's own tests say how well
    a.reset()
    again = a.assemble(np.roll(img, -4, axis=1), 0.2)
    assert (again.pan, again.tilt) == (0.0, 0.0)


def test_the_depth_buffer_is_the_nodes_size():
    a = FrameInputAssembler(DiscoveryNodeParams(depth_buffer=2, depth_match_s=0.01), False)
    for t in (1.0, 2.0, 3.0):
        a.depths.add(t, np.ones((H, W), np.float32))
    assert a.depths.nearest(1.0, wait=False) is None and a.depths.nearest(2.0, wait=False) is not None
    with pytest.raises(ValueError, match="depth_buffer"):
        DiscoveryNodeParams(depth_buffer=0)
