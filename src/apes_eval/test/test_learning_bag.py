"""./apes learn --bag (apes_eval.learning_bag): a bag's unknown candidates, cut from their fixations' images,
clustered as the learner clusters them, with montages; large ones left out; a second run adds nothing twice."""

import math
from pathlib import Path

import numpy as np
import pytest
from bag_types import typestore as bag_typestore
from rosbags.rosbag1 import Writer

from apes_eval.learning_bag import learn_from_bag
from object_recognition.bundle import DEFAULT_BUNDLE, load_bundle

F = load_bundle(DEFAULT_BUNDLE).feature_size


MESSAGES = (
    "attentive_robot/ObjectCandidate",
    "attentive_robot/Fixation",
    "object_recognition/LabelledCandidate",
    "object_recognition/LabelledCandidateArray",
)


def typestore():
    return bag_typestore(*MESSAGES)


def write_bag(path, n=12, big=2, unsure=3):
    """n fixations, each with one unknown candidate of one of two objects (features about two directions) and one
    named chair, then big fixations whose unknown candidate is 3 m wide (40 px of 1 mrad at 75 m: a wall); the first
    `unsure` fixations also call the chair unknown with probability 0.4."""
    ts = typestore()
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Roi, Image, Info = (
        T["sensor_msgs/msg/RegionOfInterest"],
        T["sensor_msgs/msg/Image"],
        T["sensor_msgs/msg/CameraInfo"],
    )
    Cand, Fix = T["attentive_robot/msg/ObjectCandidate"], T["attentive_robot/msg/Fixation"]
    LC, LCA = T["object_recognition/msg/LabelledCandidate"], T["object_recognition/msg/LabelledCandidateArray"]
    rng = np.random.default_rng(0)
    axes = np.eye(F, dtype=np.float32)[:2] * 5.0
    roi = Roi(x_offset=40, y_offset=30, height=40, width=40, do_rectify=False)

    def image(header, rgb=None):
        data = np.zeros(0, np.uint8) if rgb is None else rgb.ravel()
        h, w = (0, 0) if rgb is None else rgb.shape[:2]
        return Image(header=header, height=h, width=w, encoding="rgb8", is_bigendian=0, step=3 * w, data=data)

    def candidate(header, k, range_m):
        common = dict(pan=0.0, tilt=0.0, angular_radius=0.02, solid_angle=0.0016, area_px=1600, lifespan=1)
        return Cand(id=k, **common, mean_rgb=np.zeros(3, np.float32), range=range_m, bbox=roi, mask=image(header))

    with Writer(path) as w:
        c_fix = w.add_connection("/exploration/fixation", Fix.__msgtype__, typestore=ts)
        c_lab = w.add_connection("/recognition/labelled_candidates", LCA.__msgtype__, typestore=ts)
        for k in range(n + big):
            t = 1.0 + k
            header = Header(seq=k, stamp=Time(sec=int(t), nanosec=0), frame_id="base_link")
            cands = [candidate(header, k, 75.0 if k >= n else 1.0), candidate(header, 100 + k, 1.0)]
            info = Info(
                header=header, height=0, width=0, distortion_model="", D=np.zeros(0), K=np.zeros(9), R=np.zeros(9),
                P=np.zeros(12), binning_x=0, binning_y=0, roi=roi,
            )  # fmt: skip
            rgb = np.full((120, 160, 3), 100 + 10 * (k % 2), np.uint8)
            # the camera frame came a moment before the fixation; the recogniser stamps the labels with its stamp
            shot = Header(seq=k, stamp=Time(sec=int(t) - 1, nanosec=950_000_000), frame_id="camera_optical_frame")
            fix = Fix(
                header=header, index=k, base_point=0, pan=0.0, tilt=0.0, source="apf",
                uninhibited_ids=np.zeros(0, np.uint32), candidates=cands, image=image(shot, rgb), camera_info=info,
            )  # fmt: skip
            feature = axes[k % 2] + rng.normal(0, 0.05, F).astype(np.float32)
            labelled = [LC(candidate=cands[0], label="unknown", probability=0.9, feature=feature),
                        LC(candidate=cands[1], label="chair", probability=0.9, feature=feature)]  # fmt: skip
            if k < unsure:  # the chair called unknown, the model unsure between classes: not stored
                labelled.append(LC(candidate=cands[1], label="unknown", probability=0.4, feature=feature))
            msg = LCA(header=shot, fixation_index=k, base_point=0, backbone="mobilenet_v2", candidates=labelled)
            w.write(c_fix, int(t * 1e9), ts.serialize_ros1(fix, Fix.__msgtype__))
            w.write(c_lab, int(t * 1e9) + 1000, ts.serialize_ros1(msg, LCA.__msgtype__))


def test_a_bags_unknown_candidates_become_clusters_with_montages(tmp_path):
    bag = tmp_path / "mission.bag"
    write_bag(bag)
    out = learn_from_bag(bag, tmp_path / "out", cluster_min_size=6)
    assert out["unknown"] == 17 and out["too_large"] == 2 and out["unsure"] == 3 and out["stored"] == 12
    assert [(c["size"], c["status"]) for c in out["clusters"]] == [(6, "complete"), (6, "complete")]
    assert all(Path(c["montage"]).is_file() for c in out["clusters"]) and out["complete"] == 2
    again = learn_from_bag(bag, tmp_path / "out", cluster_min_size=6)
    assert again["stored"] == 0 and again["stored_before"] == 12 and len(again["clusters"]) == 2
    assert math.isclose(out["threshold"], load_bundle(DEFAULT_BUNDLE).meta["cluster_threshold"])


def test_a_bags_candidates_on_the_floor_are_not_clustered(tmp_path):
    bag = tmp_path / "mission.bag"
    write_bag(bag)
    # a head 3 cm above the floor: every candidate (straight ahead, 1 m away) lies 3 cm up, on the floor
    out = learn_from_bag(bag, tmp_path / "out", cluster_min_size=6, head_height_m=0.03)
    assert out["unknown"] == 17 and out["too_large"] == 2 and out["on_floor"] == 15 and out["stored"] == 0
    kept = learn_from_bag(bag, tmp_path / "kept", cluster_min_size=6, head_height_m=0.03, min_height_m=0.0)
    assert kept["on_floor"] == 0 and kept["stored"] == 12
    # the head at the floor's height, the centre rule off: each candidate's lower edge (0.02 rad below its centre,
    # 1 m away) lies 2 cm under the floor: left out below a margin of 1 cm, kept at 3 cm
    low = dict(cluster_min_size=6, head_height_m=0.0, min_height_m=0.0)
    below = learn_from_bag(bag, tmp_path / "below", max_below_floor_m=0.01, **low)
    assert below["on_floor"] == 15 and below["stored"] == 0
    assert learn_from_bag(bag, tmp_path / "above", max_below_floor_m=0.03, **low)["stored"] == 12


def test_a_bag_without_labelled_candidates_is_a_one_line_error(tmp_path):
    from apes_eval.bag_eval import BagError

    bag = tmp_path / "empty.bag"
    ts = typestore()
    with Writer(bag) as w:
        w.add_connection("/exploration/fixation", ts.types["attentive_robot/msg/Fixation"].__msgtype__, typestore=ts)
    with pytest.raises(BagError, match="labelled_candidates"):
        learn_from_bag(bag, tmp_path / "out")


def test_a_bag_without_any_expected_topic_is_a_one_line_error(tmp_path):
    # a bag of another robot: nothing of ours on it (rosbags would read every message for an empty topic list)
    from apes_eval.bag_eval import BagError, open_bag

    ts = typestore()
    String = ts.types["std_msgs/msg/String"]
    bag = tmp_path / "other.bag"
    with Writer(bag) as w:
        conn = w.add_connection("/chatter", String.__msgtype__, typestore=ts)
        w.write(conn, 1_000_000_000, ts.serialize_ros1(String(data="hello"), String.__msgtype__))
    reader = open_bag(bag)
    try:
        assert list(reader.messages(connections=[])) == []
        assert len(list(reader.messages())) == 1
    finally:
        reader.close()
    with pytest.raises(BagError, match="no /recognition/labelled_candidates recorded") as err:
        learn_from_bag(bag, tmp_path / "out")
    assert "\n" not in str(err.value) and not (tmp_path / "out").exists()
