"""The bad-input corpus of the messages discovery and exploration read (hypothesis): camera images, CameraInfo,
depth images and joint states through discovery's frame inputs and pipeline; ObjectCandidateArray, LookTargets and
ExplorationCommand through exploration's gaze loop. Out-of-range, NaN, empty and oversized fields give a usable
result or the library's own one-line error, never another exception; what a refused message would have changed
(the head angle history, the explorer) stays as it was, and a good message afterwards is still taken."""

import math

import genpy
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import CameraInfo, Image, JointState

from apes_common.depth import region_range
from apes_common.fuzzing import FLOATS, UINT32, image_fields, joint_lists, messages
from apes_common.geometry import PinholeCamera
from apes_common.image_conversion import ImageEncodingError, image_to_numpy, numpy_to_image, to_rgb8
from apes_common.ros_msgs import HEAD_JOINTS, head_joints
from attentive_robot.discovery.frame_inputs import FrameInputAssembler, FrameInputs, SkippedFrame
from attentive_robot.discovery.pipeline import DiscoveryPipeline
from attentive_robot.exploration.explorer import Explorer, ExplorerParams
from attentive_robot.exploration.gaze_loop import CandidateSet, GazeLoop, GazeLoopParams
from attentive_robot.node_params import DiscoveryNodeParams

msg = messages("attentive_robot")
from attentive_robot.exploration_msgs import (  # noqa: E402 (after the message classes)
    MAX_LOOK_TARGETS,
    STATE_NAMES,
    candidates_from_msg,
    check_command,
    look_targets,
)
from attentive_robot.ros_msgs import candidate_msg  # noqa: E402

FUZZ = settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
W, H = 64, 48


def one_line(err: BaseException) -> None:
    assert str(err) and "\n" not in str(err), repr(err)


def scene(w=W, h=H) -> np.ndarray:
    img = np.full((h, w, 3), 120, np.uint8)
    img[h // 5 : h // 2, w // 3 : 2 * w // 3] = (200, 40, 40)
    img[2 * h // 3 :, : w // 4] = (30, 160, 60)
    return img


def stamped(m, draw):
    m.header.stamp = genpy.Time(draw(st.integers(0, 2**31)), draw(st.integers(0, 999_999_999)))
    return m


@st.composite
def camera_infos(draw):
    kind = draw(st.sampled_from(["good", "good", "one entry", "any"]))
    k = list(PinholeCamera.xtion().k) if kind != "any" else draw(st.lists(FLOATS, min_size=9, max_size=9))
    if kind == "one entry":  # of a good matrix
        k[draw(st.sampled_from([0, 2, 4, 5]))] = draw(FLOATS)
    w, h = draw(st.sampled_from([(640, 480)] * 3 + [(W, H)]) | st.tuples(UINT32, UINT32))
    return CameraInfo(width=w, height=h, K=k)


@st.composite
def joint_states(draw):
    names, positions = draw(joint_lists(HEAD_JOINTS))
    return stamped(JointState(name=names, position=positions), draw)


@st.composite
def colour_images(draw):
    """The scene's image (right, or of another even or odd size) or an image with fields right or wrong."""
    if draw(st.sampled_from([True, False, False, False])):
        fields = draw(image_fields(st.sampled_from(["rgb8", "bgr8"]) | st.text(max_size=6)))
        return stamped(Image(**fields), draw)
    w, h = draw(st.sampled_from([(W, H)] * 4 + [(16, 16), (14, 16), (W + 1, H), (2, 2)]))
    return stamped(Image(**vars(numpy_to_image(scene(w, h), draw(st.sampled_from(["rgb8", "bgr8"]))))), draw)


@st.composite
def depth_images(draw):
    """A depth image of the scene's size (metres or millimetres, with NaN, inf, 0 and negative values) or an image
    with fields right or wrong."""
    if draw(st.sampled_from([True, False, False])):
        return stamped(Image(**draw(image_fields(st.sampled_from(["32FC1", "16UC1", "rgb8", "mono8"])))), draw)
    values = draw(st.lists(FLOATS, min_size=1, max_size=6))
    v = np.array(values)
    v = np.where(np.isfinite(v), v.clip(-3e38, 3e38), v).astype(np.float32)  # float32's range
    depth = np.resize(v, H * W).reshape(H, W)
    if draw(st.booleans()):
        return stamped(
            Image(**vars(numpy_to_image(np.nan_to_num(depth).clip(0, 65535).astype(np.uint16), "16UC1"))), draw
        )
    return stamped(Image(**vars(numpy_to_image(depth, "32FC1"))), draw)


class Discovery:
    """What the discovery node's callbacks do with each message (nodes/discovery), on the library alone."""

    def __init__(self, pipeline):
        self.pipeline = pipeline
        self.inputs = FrameInputAssembler(
            DiscoveryNodeParams(), pipeline.params.range_jump > 0, wait_for_depth=False, on_depth_problem=self.problem
        )
        self.skipped = []

    def problem(self, cause, detail=""):
        assert "\n" not in detail
        self.skipped.append(cause)

    def on_joints(self, m):
        try:
            angles = head_joints(m)
        except ValueError as err:
            one_line(err)
            return self.problem("invalid joint state", str(err))
        if angles is not None and not self.inputs.history.add(m.header.stamp.to_sec(), *angles):
            self.problem("invalid joint state", "out of order")

    def on_info(self, m):
        try:
            self.inputs.camera = PinholeCamera.from_camera_info(m.width, m.height, list(m.K))
        except ValueError as err:
            one_line(err)

    def on_depth(self, m):
        try:
            self.inputs.depths.add(m.header.stamp.to_sec(), image_to_numpy(m))
        except ImageEncodingError as err:
            one_line(err)

    def process(self, m):
        """The node's process(): the candidates message of one image, or None when it is skipped."""
        try:
            rgb = to_rgb8(m)
        except ImageEncodingError as err:
            return one_line(err)
        frame = self.inputs.assemble(rgb, m.header.stamp.to_sec())
        if isinstance(frame, SkippedFrame):
            return self.problem(frame.cause, frame.detail)
        assert isinstance(frame, FrameInputs) and math.isfinite(frame.pan) and math.isfinite(frame.tilt)
        assert (frame.camera.width, frame.camera.height) == rgb.shape[1::-1]
        self.pipeline.camera = frame.camera
        result = self.pipeline.process(rgb, frame.pan, frame.tilt, frame.stamp, depth=frame.depth)
        out = msg.ObjectCandidateArray(head_pan=frame.pan, head_tilt=frame.tilt, segments=result.graph.n)
        cands = result.candidates
        depth = self.inputs.range_depth(frame) if cands else None
        masks = [c.mask() for c in cands]
        ranges = [region_range(depth, m, frame.camera) if depth is not None else math.nan for m in masks]
        out.candidates = [candidate_msg(c, True, r, k) for c, r, k in zip(cands, ranges, masks, strict=True)]
        return out


def warmed_pipeline() -> DiscoveryPipeline:
    """A pipeline that has seen the scene long enough (coherence_lifespan) for its objects to be candidates."""
    pipeline = DiscoveryPipeline()
    for k in range(pipeline.params.coherence_lifespan + 1):
        result = pipeline.process(scene(), 0.0, 0.0, 100.0 + 0.1 * k)
    assert result.candidates
    return pipeline


@settings(max_examples=20, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    info=camera_infos(),
    joints=st.lists(joint_states(), max_size=3),
    depth=depth_images(),
    image=colour_images(),
    same_stamp=st.sampled_from([True, True, False]),
)
def test_discovery_frames_give_candidates_or_are_skipped_and_a_refused_joint_state_changes_no_history(
    info, joints, depth, image, same_stamp
):
    """The discovery node's callbacks in order: camera_info, joint states, a depth image, then the frame through
    the pipeline to its candidates message (ranges from the depth image, bbox-cropped masks)."""
    d = Discovery(warmed_pipeline())
    t0 = image.header.stamp.to_sec()
    d.inputs.history.add(t0 - 0.05, 0.1, -0.05)
    if same_stamp:
        depth.header.stamp = image.header.stamp
    d.on_info(info)
    for m in joints:
        before = (list(d.inputs.history._t), list(d.inputs.history._pan))
        n = len(d.skipped)
        d.on_joints(m)
        if len(d.skipped) > n:
            assert (d.inputs.history._t, d.inputs.history._pan) == before
    d.on_depth(depth)
    out = d.process(image)
    if out is not None:
        cands = candidates_from_msg(out)  # what exploration reads of it
        assert len(cands) <= len(out.candidates)
        for c in out.candidates:
            assert math.isnan(c.range) or (math.isfinite(c.range) and c.range > 0)
            if c.mask.width:
                assert (c.mask.width, c.mask.height) == (c.bbox.width, c.bbox.height)
    # a good joint state and image afterwards are still taken
    later = max(d.inputs.history._t[-1], t0) + 1.0
    good = JointState(name=list(HEAD_JOINTS), position=[0.0, 0.0])
    good.header.stamp = genpy.Time.from_sec(later)
    d.on_joints(good)
    d.inputs.camera = None
    frame = Image(**vars(numpy_to_image(scene(), "rgb8")))
    frame.header.stamp = good.header.stamp
    assert d.process(frame) is not None


@st.composite
def candidate_arrays(draw):
    """An ObjectCandidateArray of up to 60 candidates whose directions, extents and ids are right or wrong."""
    good = st.tuples(st.floats(-1.5, 1.5), st.floats(-1.0, 1.0), st.floats(0.01, 0.3), st.floats(1e-4, 0.1))
    bad = st.tuples(FLOATS, FLOATS, FLOATS, FLOATS)
    rows = draw(st.lists(good | bad, max_size=60))
    out = msg.ObjectCandidateArray(head_pan=draw(FLOATS), head_tilt=draw(FLOATS), segments=draw(UINT32))
    for pan, tilt, rho, a in rows:
        out.candidates.append(
            msg.ObjectCandidate(
                id=draw(UINT32), pan=pan, tilt=tilt, angular_radius=rho, solid_angle=a, area_px=draw(UINT32)
            )
        )
    return stamped(out, draw)


def explorer_state(e: Explorer):
    return (list(e.fixations), e.coverage.seen.copy(), e.candidates.directions.copy(), dict(e._memory))


def same_state(a, b) -> bool:
    return a[0] == b[0] and np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2]) and a[3] == b[3]


@FUZZ
@given(arrays=st.lists(candidate_arrays(), min_size=1, max_size=3), memory=st.sampled_from([0.0, 5.0]))
def test_candidate_arrays_steer_the_gaze_or_give_one_error_line(arrays, memory):
    """discovery/candidates as exploration's on_candidates reads it (candidates_from_msg, GazeLoop.observe), then the
    next fixation the loop would choose over it (Explorer.update_candidates, next_fixation)."""
    explorer = Explorer(ExplorerParams())
    loop = GazeLoop(explorer, None, None, GazeLoopParams(candidate_memory_s=memory))
    for m in arrays:
        before = explorer_state(explorer)
        try:
            cands = candidates_from_msg(m)
        except ValueError as err:
            one_line(err)
            assert same_state(explorer_state(explorer), before)
            continue
        assert np.all(np.isfinite(cands.directions)) and np.all(cands.angular_radius > 0)
        latest = loop.observe(CandidateSet(m.header.stamp.to_sec(), (m.head_pan, m.head_tilt), cands, m))
        if not all(math.isfinite(a) for a in (m.head_pan, m.head_tilt)):
            assert np.array_equal(explorer.coverage.seen, before[1])  # an unknown view marks nothing seen
        explorer.update_candidates(latest.candidates)
        target = explorer.next_fixation((0.0, 0.0))
        if target is not None:
            lo, hi = explorer.params.pan_limits, explorer.params.tilt_limits
            assert lo[0] - 1e-9 <= target.pan <= lo[1] + 1e-9 and hi[0] - 1e-9 <= target.tilt <= hi[1] + 1e-9
            explorer.record_fixation(target.direction)


class Reports:
    """A SecondLookSource giving the directions of one LookTargets message (the node's pending())."""

    def __init__(self, directions):
        self.directions = directions

    def pending(self, fixations):
        return self.directions


@st.composite
def look_target_msgs(draw):
    n = draw(st.integers(0, 12) | st.just(MAX_LOOK_TARGETS + 1))
    pans = draw(st.lists(st.floats(-1.5, 1.5) | FLOATS, min_size=min(n, 12), max_size=min(n, 12)))
    pans = (pans * (n // max(len(pans), 1) + 1))[:n]
    tilts = pans[::-1] if draw(st.booleans()) else draw(st.lists(st.floats(-1.0, 1.0), max_size=14))
    return msg.LookTargets(base_point=draw(UINT32), fixations=draw(UINT32), pan=pans, tilt=tilts)


@FUZZ
@given(m=look_target_msgs())
def test_look_targets_become_second_looks_or_give_one_error_line(m):
    """spm/pending_looks as exploration's on_pending checks it and the gaze loop's second looks use it."""
    try:
        directions = look_targets(m)
    except ValueError as err:
        return one_line(err)
    assert len(directions) == len(m.pan) <= MAX_LOOK_TARGETS
    loop = GazeLoop(Explorer(ExplorerParams()), None, None, GazeLoopParams(), second_looks=Reports(directions))
    looks = []
    while (look := loop._second_look((0.0, 0.0))) is not None:
        looks.append(look.direction)
        loop.explorer.record_fixation(look.direction)
    assert all(math.isfinite(a) for d in looks for a in d)
    assert bool(looks) == bool(directions)


@settings(max_examples=400, deadline=None, suppress_health_check=list(HealthCheck))
@given(state=st.integers(0, 255), command=st.integers(0, 255))
def test_exploration_commands_are_carried_out_or_give_one_error_line(state, command):
    """exploration/command (uint8 command) in any state the node may be in (and some it cannot)."""
    c, s = msg.ExplorationCommand, msg.ExplorationState
    try:
        check_command(state, command)
    except ValueError as err:
        one_line(err)
        assert command not in (c.START, c.STOP)
    else:
        assert command in (c.START, c.STOP) or (command, state) in ((c.PAUSE, s.EXPLORING), (c.RESUME, s.PAUSED))
    assert set(STATE_NAMES) == {s.IDLE, s.EXPLORING, s.PAUSED, s.DONE}
