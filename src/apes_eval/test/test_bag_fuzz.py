"""The bad-input corpus of recorded bags (hypothesis): a small mission bag truncated at any length or with random
bytes written over it, a file that is no bag, an empty file and a folder are read by every offline bag reader
(apes_eval.bag_eval's, discovery_bag, learning_bag, bag_report), or are one BagError line naming the bag: never
another exception, and the bag is left as it was."""

import json
import math
import pkgutil
from pathlib import Path

import numpy as np
import pytest
from bag_types import typestore as bag_typestore
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.rosbag1 import Writer

import spm
from apes_eval.bag_eval import (
    BagError,
    eval_exploration_bag,
    eval_place_model_bag,
    eval_recognition_bag,
    open_bag,
)
from apes_eval.bag_report import report_from_bag
from apes_eval.discovery_bag import eval_bag
from apes_eval.learning_bag import learn_from_bag
from attentive_robot.discovery.pipeline import DiscoveryParams

# bag_report reads spm/SceneGraph through spm.msg, in the devel space: the conftest's src path hides that half of spm
spm.__path__ = pkgutil.extend_path(spm.__path__, "spm")

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
W, H = 40, 30  # the camera images, px
INFO = {"scene": "lab", "topics": {}, "parameters": {"exploration": {"inhibition_radius_deg": 25.0}}}


def typestore():
    return bag_typestore(
        "attentive_robot/ObjectCandidate", "attentive_robot/Fixation", "attentive_robot/ExplorationState"
    )


def write_bag(path: Path, mission_info: str = json.dumps(INFO)) -> None:
    """A mission of base point 0: mission_info (JSON text), the exploration's states, four camera frames with their
    CameraInfo and head joint states, and two fixations, as ./apes demo records them."""
    ts = typestore()
    T = ts.types
    State = T["attentive_robot/msg/ExplorationState"]
    rng = np.random.default_rng(0)

    def header(t):
        stamp = T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t % 1) * 1e9)))
        return T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="camera")

    def image(t):
        rgb = rng.integers(0, 255, (H, W, 3), dtype=np.uint8).ravel()
        return T["sensor_msgs/msg/Image"](
            header=header(t), height=H, width=W, encoding="rgb8", is_bigendian=0, step=3 * W, data=rgb
        )

    def camera_info(t):
        k = np.array([40.0, 0.0, W / 2, 0.0, 40.0, H / 2, 0.0, 0.0, 1.0])
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        p = np.concatenate([k.reshape(3, 3), np.zeros((3, 1))], axis=1).ravel()
        return T["sensor_msgs/msg/CameraInfo"](
            header=header(t), height=H, width=W, distortion_model="plumb_bob", D=np.zeros(5), K=k,
            R=np.eye(3).ravel(), P=p, binning_x=0, binning_y=0, roi=roi,
        )  # fmt: skip

    def state(t, s, fixations):
        return State(header=header(t), state=s, base_point=0, fixations=fixations, reason="")

    messages = [(0.5, "/apes/mission_info", T["std_msgs/msg/String"](data=mission_info))]
    messages += [(1.0, "/exploration/state", state(1.0, State.EXPLORING, 0))]
    messages += [(2.0, "/exploration/state", state(2.0, State.DONE, 2))]
    for k in range(4):
        t = 1.1 + 0.1 * k
        js = T["sensor_msgs/msg/JointState"](
            header=header(t), name=["head_pan_joint", "head_tilt_joint"], position=np.array([0.1 * k, 0.0]),
            velocity=np.zeros(0), effort=np.zeros(0),
        )  # fmt: skip
        messages += [(t, "/joint_states", js), (t, "/camera/rgb/camera_info", camera_info(t))]
        messages += [(t + 1e-6, "/camera/rgb/image_raw", image(t))]
    for k in range(2):
        t = 1.15 + 0.2 * k
        fix = T["attentive_robot/msg/Fixation"](
            header=header(t), index=k, base_point=0, pan=math.radians(10.0 * k), tilt=0.0, source="apf",
            uninhibited_ids=np.zeros(0, np.uint32), candidates=[], image=image(t), camera_info=camera_info(t),
        )  # fmt: skip
        messages += [(t, "/exploration/fixation", fix)]
    with Writer(path) as w:
        conns = {}
        for t, topic, msg in sorted(messages, key=lambda m: m[0]):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msg.__msgtype__, typestore=ts)
            w.write(conns[topic], int(t * 1e9), ts.serialize_ros1(msg, msg.__msgtype__))


def read_all(path: Path) -> int:
    """Every message of the bag, deserialised through open_bag's reader: how many."""
    reader = open_bag(path)
    try:
        return sum(1 for conn, _, raw in reader.messages() if reader.deserialize(raw, conn.msgtype) is not None)
    finally:
        reader.close()


def readers(out: Path):
    """Each offline bag reader, as a function of the bag's path."""
    small = DiscoveryParams(working_width=W, working_height=H)
    return {
        "messages": read_all,
        "exploration": eval_exploration_bag,
        "recognition": eval_recognition_bag,
        "place_model": eval_place_model_bag,
        "discovery": lambda p: eval_bag(str(p), params=small),
        "learning": lambda p: learn_from_bag(p, out / "learned"),
        "report": lambda p: report_from_bag(p, out / "report"),
    }


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("template") / "mission.bag"
    write_bag(path)
    return path


def test_the_small_bag_reads(bag, tmp_path):
    run = readers(tmp_path)
    assert run["messages"](bag) == 17
    (point,) = run["exploration"](bag)["base_points"]
    assert point["movements"] == 2
    assert run["discovery"](bag)["frames"] == 4
    run["report"](bag)
    assert (tmp_path / "report" / "report.html").is_file()
    for name in ("recognition", "place_model", "learning"):  # no labelled candidates in it: that, in one line
        with pytest.raises(BagError, match="labelled_candidates"):
            run[name](bag)


# The readers that replay (discovery) or draw (report) take longest: hypothesis runs the others, each of its cases
# reaching the same reading of records and messages; those two read the fixed damages of DAMAGES.
QUICK = ("messages", "exploration", "recognition", "place_model", "learning")


def assert_read_or_one_line(path: Path, names=QUICK) -> None:
    """Each reader named reads path or raises one BagError line naming it; the bag is unchanged."""
    before = path.read_bytes() if path.is_file() else None
    for name, read in readers(path.parent / "out").items():
        if name not in names:
            continue
        try:
            read(path)
        except BagError as err:
            assert "\n" not in str(err) and str(path) in str(err), (name, str(err))
    assert (path.read_bytes() if path.is_file() else None) == before


def damaged(bag: Path, folder: Path, keep: float = 1.0, patches=()) -> Path:
    """A copy of bag in folder cut to keep of its length, then with each (where, bytes) of patches written over it
    at where (a share of its length)."""
    data = bytearray(bag.read_bytes())
    data = data[: int(keep * len(data))]
    for at, junk in patches:
        k = int(at * len(data))
        data[k : k + len(junk)] = junk[: len(data) - k]
    path = folder / "mission.bag"
    path.write_bytes(bytes(data))
    return path


@FUZZ
@given(keep=st.floats(0, 1, exclude_max=True))
def test_a_truncated_bag_is_read_or_one_error_line(bag, tmp_path_factory, keep):
    assert_read_or_one_line(damaged(bag, tmp_path_factory.mktemp("bag"), keep))


PATCHES = st.lists(
    st.tuples(st.floats(0, 1, exclude_max=True), st.binary(min_size=1, max_size=16)), min_size=1, max_size=3
)


@FUZZ
@given(patches=PATCHES)
def test_random_bytes_written_over_a_bag_read_or_are_one_error_line(bag, tmp_path_factory, patches):
    assert_read_or_one_line(damaged(bag, tmp_path_factory.mktemp("bag"), patches=patches))


def patched(data: bytes, at: int, junk: bytes) -> bytes:
    return data[:at] + junk + data[at + len(junk) :]


DAMAGES = {  # what each does to the bag's bytes
    "cut in the middle": lambda d: d[: len(d) // 2],
    "cut before the index": lambda d: d[: int(0.97 * len(d))],
    "pixels overwritten": lambda d: patched(d, int(0.3 * len(d)), b"\xff" * 16),
    "a chunk of an unknown kind": lambda d: patched(d, d.index(b"op=\x05") + 3, b"\x09"),
    "a message data record of an unknown kind": lambda d: patched(d, d.index(b"op=\x02") + 3, b"\x09"),
    "a string longer than its message": lambda d: patched(d, d.index(b"head_pan_joint") - 4, b"\xff\xff\xff\x7f"),
    "bytes here and there": lambda d: patched(patched(d, len(d) // 10, b"\x80\x81"), len(d) // 2, b"\xfe" * 5),
}


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_bag_is_replayed_and_reported_or_one_error_line(bag, tmp_path, damage):
    path = tmp_path / "mission.bag"
    path.write_bytes(DAMAGES[damage](bag.read_bytes()))
    assert_read_or_one_line(path, names=("discovery", "report"))


def test_a_mission_info_damaged_in_place_is_one_error_line(bag, tmp_path):
    data = bag.read_bytes()
    at = data.index(json.dumps(INFO).encode())
    path = tmp_path / "mission.bag"
    path.write_bytes(data[:at] + b"#" + data[at + 1 :])  # same length: a record that reads, a text that is no JSON
    assert read_all(path) == 17
    for name, read in readers(tmp_path / "out").items():
        if name != "messages":  # place_model misses the labelled candidates first
            want = "labelled_candidates" if name == "place_model" else "mission_info is not JSON"
            with pytest.raises(BagError, match=want) as err:
                read(path)
            assert "\n" not in str(err.value) and str(path) in str(err.value), name


@pytest.mark.parametrize("kind", ["empty", "text", "random", "bag_header_only", "folder", "missing"])
def test_what_is_no_bag_is_one_error_line(tmp_path, kind):
    path = tmp_path / "mission.bag"
    if kind == "empty":
        path.touch()
    elif kind == "text":
        path.write_text("this is not a bag\n")
    elif kind == "random":
        path.write_bytes(np.random.default_rng(0).bytes(5000))
    elif kind == "bag_header_only":
        path.write_bytes(b"#ROSBAG V2.0\n")
    elif kind == "folder":
        path.mkdir()
    for name, read in readers(tmp_path).items():
        with pytest.raises(BagError) as err:
            read(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value), name


@pytest.mark.parametrize(
    "info",
    [
        "{not json",
        '{"scene": "lab", "topics": {}',
        "[1, 2]",
        '{"parameters": 5}',
        '{"parameters": {"exploration": [1], "discovery": {}}}',
        '{"topics": "camera"}',
    ],
)
def test_a_mission_info_that_is_no_json_object_of_objects_is_one_error_line(tmp_path, info):
    path = tmp_path / "mission.bag"
    write_bag(path, info)
    for name, read in readers(tmp_path).items():
        if name == "messages":  # reads the messages, not what they say
            continue
        with pytest.raises(BagError, match="mission_info") as err:
            read(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value), name
