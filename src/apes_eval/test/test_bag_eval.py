"""The exploration state in recorded bags (apes_eval.bag_eval): a bag with attentive_robot/ExplorationState is read
with the message definition the bag carries; a bag whose state is another type (an older release's text lines) is a
one-line error."""

import math

import numpy as np
import pytest
from bag_types import typestore
from rosbags.rosbag1 import Writer

from apes_eval.bag_eval import BagError, canonical_topics, eval_exploration_bag, exploring_base_point, open_bag

# (bag time s, state name, base point, fixations)
STATES = [(1.0, "IDLE", 0, 0), (2.0, "EXPLORING", 1, 0), (2.5, "EXPLORING", 1, 1), (3.5, "DONE", 1, 2)]
START_PAN_DEG = 10.0  # the head's pan when base point 1 starts
FIXATION_PANS_DEG = (20.0, 30.0)


def _typestore():
    return typestore("attentive_robot/ObjectCandidate", "attentive_robot/Fixation", "attentive_robot/ExplorationState")


def _header(ts, t):
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    sec = int(t)
    return Header(seq=0, stamp=Time(sec=sec, nanosec=int(round((t - sec) * 1e9))), frame_id="base_link")


def _fixation(ts, t, index, pan_deg):
    Image, Info = ts.types["sensor_msgs/msg/Image"], ts.types["sensor_msgs/msg/CameraInfo"]
    Roi = ts.types["sensor_msgs/msg/RegionOfInterest"]
    empty = np.zeros(0, np.uint8)
    image = Image(header=_header(ts, t), height=0, width=0, encoding="", is_bigendian=0, step=0, data=empty)
    info = Info(
        header=_header(ts, t),
        height=0,
        width=0,
        distortion_model="",
        D=np.zeros(0),
        K=np.zeros(9),
        R=np.zeros(9),
        P=np.zeros(12),
        binning_x=0,
        binning_y=0,
        roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )
    return ts.types["attentive_robot/msg/Fixation"](
        header=_header(ts, t),
        index=index,
        base_point=1,
        pan=math.radians(pan_deg),
        tilt=0.0,
        source="apf",
        uninhibited_ids=np.zeros(0, np.uint32),
        candidates=[],
        image=image,
        camera_info=info,
    )


def _write(path, legacy=False, joints="/joint_states", info=None):
    """A mission bag of base point 1: the exploration's states (typed, or an older release's text lines), the head's
    joint states on joints (pan START_PAN_DEG until the start, then at each fixation) and two fixations; info: a
    mission_info (JSON text) on /apes/mission_info. No ground truth: the robot's kind of bag."""
    ts = _typestore()
    State, String = ts.types["attentive_robot/msg/ExplorationState"], ts.types["std_msgs/msg/String"]
    Joints, Fixation = ts.types["sensor_msgs/msg/JointState"], ts.types["attentive_robot/msg/Fixation"]
    with Writer(path) as w:
        c_state = w.add_connection("/exploration/state", (String if legacy else State).__msgtype__, typestore=ts)
        c_js = w.add_connection(joints, Joints.__msgtype__, typestore=ts)
        c_fix = w.add_connection("/exploration/fixation", Fixation.__msgtype__, typestore=ts)
        messages = []
        if info is not None:
            c_info = w.add_connection("/apes/mission_info", String.__msgtype__, typestore=ts)
            messages.append((0.5, c_info, ts.serialize_ros1(String(data=info), String.__msgtype__)))
        for t, name, b, k in STATES:
            if legacy:
                msg, kind = String(data=f"{name.lower()} base_point={b} fixations={k}"), String.__msgtype__
            else:
                msg = State(header=_header(ts, t), state=getattr(State, name), base_point=b, fixations=k, reason="")
                kind = State.__msgtype__
            messages.append((t, c_state, ts.serialize_ros1(msg, kind)))
        for t, pan in [(1.5, START_PAN_DEG)] + [(2.4 + k, p) for k, p in enumerate(FIXATION_PANS_DEG)]:
            js = Joints(
                header=_header(ts, t),
                name=["head_pan_joint", "head_tilt_joint"],
                position=np.array([math.radians(pan), 0.0]),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            messages.append((t, c_js, ts.serialize_ros1(js, Joints.__msgtype__)))
        for k, pan in enumerate(FIXATION_PANS_DEG):
            t = 2.45 + k
            messages.append((t, c_fix, ts.serialize_ros1(_fixation(ts, t, k, pan), Fixation.__msgtype__)))
        for t, conn, raw in sorted(messages, key=lambda m: m[0]):
            w.write(conn, int(t * 1e9), raw)


def test_the_exploring_base_point_of_each_recorded_state(tmp_path):
    bag = tmp_path / "mission.bag"
    _write(bag)
    reader = open_bag(bag)
    try:
        (conn,) = [c for c in reader.connections if c.topic == "/exploration/state"]
        assert conn.msgtype == "attentive_robot/msg/ExplorationState"
        got = [exploring_base_point(reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages([conn])]
    finally:
        reader.close()
    assert got == [None, 1, 1, None]


def test_the_exploration_figures_start_where_the_head_was_when_the_base_point_started(tmp_path):
    bag = tmp_path / "mission.bag"
    _write(bag)
    (run,) = eval_exploration_bag(bag)["base_points"]
    assert (run["base_point"], run["movements"]) == (1, 2)
    # the scanpath from the head's pan at the start (10 deg) through the fixations at 20 and 30 deg
    assert run["path_length_deg"] == pytest.approx(FIXATION_PANS_DEG[-1] - START_PAN_DEG)


def test_a_bag_whose_state_is_text_is_a_one_line_error(tmp_path):
    bag = tmp_path / "old.bag"
    _write(bag, legacy=True)
    with pytest.raises(BagError) as err:
        open_bag(bag)
    assert "std_msgs/msg/String" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(BagError):
        eval_exploration_bag(bag)


def test_a_bag_of_remapped_topics_reads_as_the_recorded_names(tmp_path):
    # the head's joint states under another name: found by their type, or as mission_info names them
    for name, info in (
        ("/robot/joint_states", None),
        ("/robot/head/joints", '{"topics": {"joint_states": "/robot/head/joints"}}'),
    ):
        bag = tmp_path / f"{name.replace('/', '_')}.bag"
        _write(bag, joints=name, info=info)
        out = eval_exploration_bag(bag)
        (run,) = out["base_points"]
        assert run["path_length_deg"] == pytest.approx(FIXATION_PANS_DEG[-1] - START_PAN_DEG), name


def test_a_bag_without_ground_truth_gives_what_needs_none_and_names_the_rest(tmp_path):
    bag = tmp_path / "robot.bag"
    _write(bag)
    out = eval_exploration_bag(bag)
    assert out["ground_truth"] is False and out["needs_ground_truth"] == ["objects", "objects_found", "missed"]
    (run,) = out["base_points"]
    assert "objects_found" not in run and run["movements"] == 2


def test_camera_topics_of_another_driver_are_found_by_type_and_name():
    image, info = "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"
    bag = [
        ("/xtion/rgb/image_raw", image),
        ("/xtion/depth_registered/image_raw", image),
        ("/xtion/rgb/camera_info", info),
    ]
    assert canonical_topics(bag) == {
        "/xtion/rgb/image_raw": "/camera/rgb/image_raw",
        "/xtion/depth_registered/image_raw": "/camera/depth_registered/image_raw",
        "/xtion/rgb/camera_info": "/camera/rgb/camera_info",
    }
    # two colour images: mission_info says which one was recorded as the camera's; without it, neither
    two = [*bag, ("/webcam/image_raw", image)]
    assert "/camera/rgb/image_raw" not in canonical_topics(two).values()
    named = canonical_topics(two, {"camera/rgb/image_raw": "/webcam/image_raw"})
    assert named["/webcam/image_raw"] == "/camera/rgb/image_raw" and "/xtion/rgb/image_raw" not in named
    # a topic of the right name but another type is not taken for it
    assert canonical_topics([("/joint_states", "std_msgs/msg/String")]) == {}
