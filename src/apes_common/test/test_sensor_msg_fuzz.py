"""The bad-input corpus of the messages every node reads through apes_common: sensor_msgs/Image (colour and depth),
CameraInfo and JointState with out-of-range, NaN, empty and oversized fields (hypothesis), through the library path
of the nodes' callbacks. Each gives a usable result or the library's own one-line error, never another exception,
and a refused joint state leaves the head angle history as it was."""

import math

import genpy
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import CameraInfo, Image, JointState

from apes_common.depth import DepthBuffer, depth_metres, region_range
from apes_common.fuzzing import ENCODING, FLOATS, UINT32, image_fields, joint_lists
from apes_common.geometry import HeadAngleHistory, PinholeCamera
from apes_common.image_conversion import ENCODINGS, ImageEncodingError, image_to_numpy, to_rgb8
from apes_common.ros_msgs import HEAD_JOINTS, head_angles, head_joints

FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))


def one_line(err: BaseException) -> None:
    assert str(err) and "\n" not in str(err), repr(err)


def images(encodings=ENCODING):
    return image_fields(encodings).map(lambda fields: Image(**fields))


@FUZZ
@given(msg=images())
def test_images_convert_or_give_one_error_line(msg):
    """camera/rgb/image_raw: discovery, the recogniser and the learner (to_rgb8), the depth image (image_to_numpy)."""
    try:
        arr = image_to_numpy(msg)
    except ImageEncodingError as err:
        one_line(err)
    else:
        dtype, channels = ENCODINGS[msg.encoding]
        assert arr.dtype == dtype and arr.shape == (msg.height, msg.width, 3)[: 3 if channels == 3 else 2]
    try:
        rgb = to_rgb8(msg)
    except ImageEncodingError as err:
        one_line(err)
    else:
        assert rgb.dtype == np.uint8 and rgb.shape == (msg.height, msg.width, 3)


@FUZZ
@given(
    msg=images(st.sampled_from(["32FC1", "16UC1"]) | ENCODING),
    mask_shape=st.tuples(st.integers(1, 40), st.integers(1, 40)),
    seed=st.integers(0, 2**32 - 1),
    stamp=FLOATS,
)
def test_depth_images_give_a_range_or_one_error_line(msg, mask_shape, seed, stamp):
    """camera/depth_registered/image_raw as discovery reads it: decoded, buffered by stamp, converted to metres and
    the range of a mask of the colour image (of any size) taken from it."""
    buffer = DepthBuffer(0.05)
    try:
        buffer.add(stamp, image_to_numpy(msg))
    except ImageEncodingError as err:
        one_line(err)
        return
    image = buffer.nearest(stamp, wait=False)
    if image is None:
        assert not math.isfinite(stamp)  # only a stamp that matches nothing, itself included
        return
    try:
        depth = depth_metres(image)
    except ValueError as err:
        one_line(err)
        return
    assert depth.dtype == np.float32 and not np.any(depth <= 0)
    mask = np.random.default_rng(seed).random(mask_shape) < 0.5
    r = region_range(depth, mask, PinholeCamera.xtion().scaled(mask_shape[1], mask_shape[0]))
    assert math.isnan(r) or (math.isfinite(r) and r > 0)


K_ENTRIES = st.lists(FLOATS, min_size=9, max_size=9) | st.lists(FLOATS, max_size=12)


@FUZZ
@given(width=UINT32, height=UINT32, k=K_ENTRIES)
def test_camera_info_gives_a_usable_camera_or_one_error_line(width, height, k):
    """camera/rgb/camera_info: discovery's camera model, scaled to each image's size (FrameInputAssembler)."""
    msg = CameraInfo(width=width, height=height)
    msg.K = k
    try:
        camera = PinholeCamera.from_camera_info(msg.width, msg.height, list(msg.K))
    except ValueError as err:
        one_line(err)
        return
    assert camera.width > 0 and camera.height > 0
    assert camera.fx > 0 and camera.fy > 0 and math.isfinite(camera.fx) and math.isfinite(camera.fy)
    assert math.isfinite(camera.cx) and math.isfinite(camera.cy)
    scaled = camera.scaled(64, 48)
    assert (scaled.width, scaled.height) == (64, 48) and 0 <= scaled.hfov <= math.pi


@st.composite
def joint_states(draw):
    names, positions = draw(joint_lists(HEAD_JOINTS))
    msg = JointState(name=names, position=positions)
    msg.header.stamp = genpy.Time(draw(UINT32), draw(st.integers(0, 999_999_999)))
    return msg


@FUZZ
@given(msg=joint_states())
def test_joint_states_give_head_angles_or_one_error_line_and_a_refused_one_changes_no_history(msg):
    """joint_states as discovery reads it (head_joints, then the head angle history) and head/setpoint, exploration,
    the simulated camera and the demo (head_angles: finite angles or None)."""
    history = HeadAngleHistory()
    history.add(1.0, 0.1, -0.1)
    history.add(2.0, 0.2, -0.2)
    before = (list(history._t), list(history._pan), list(history._tilt))
    angles = head_angles(msg)
    assert angles is None or all(math.isfinite(a) for a in angles)
    try:
        got = head_joints(msg)
    except ValueError as err:
        one_line(err)
        assert angles is None
        got = None
    else:
        assert got == angles
    stamp = msg.header.stamp.to_sec()
    if got is None or not history.add(stamp, *got):
        assert (history._t, history._pan, history._tilt) == before
    later = max(stamp, 2.0) + 1.0
    assert history.add(later, 0.3, -0.3)  # a good one afterwards is taken
    assert history.at(later) == (0.3, -0.3)
