"""Offline evaluation of a recorded mission (`./apes demo` records OUT/mission.bag; `demo.launch record:=true`), with
the pure-Python rosbags reader: no ROS master, no simulator.

The place model's figures (apes_eval.place_model) come from the bag's labelled candidates
(/recognition/labelled_candidates, with their candidates' masks), the instance image of each fixation's frame
(/ground_truth/instances at the same stamp: id + 1 per pixel, 0 = nothing), the objects' labels
(/ground_truth/objects) and the fixations' sources (/exploration/fixation, for the second looks). Base points are
scored in the order they first appear, each once all its labelled fixations are in, as the spm node merges them.
The same MissionScorer scores the live mission, so the figures are the mission's own.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from apes_common.image_conversion import image_to_numpy
from apes_eval.place_model import MissionScorer, score_labelled_message
from object_recognition.bundle import load_bundle
from object_recognition.recognizer import DEFAULT_BUNDLE
from spm.params import SpmParams

LABELLED = "/recognition/labelled_candidates"
INSTANCES = "/ground_truth/instances"
OBJECTS = "/ground_truth/objects"
FIXATIONS = "/exploration/fixation"
INFO = "/apes/mission_info"
STATE = "/exploration/state"
STATE_TYPE = "attentive_robot/msg/ExplorationState"
JOINTS = "/joint_states"
IMAGE = "/camera/rgb/image_raw"
DEPTH = "/camera/depth_registered/image_raw"
CANDIDATES = "/discovery/candidates"
CAMERA_INFO = "/camera/rgb/camera_info"


class BagError(ValueError):
    """A bag that cannot be evaluated: one line naming the file and what is missing."""

    def __init__(self, path, reason: str):
        super().__init__(f"{path}: {reason}")


def _reader(path: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    return AnyReader([path], default_typestore=get_typestore(Stores.ROS1_NOETIC))


def _stamp(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def stamp_s(msg) -> float:
    """A stamped message's header stamp in seconds."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def head_angles(msg) -> tuple[float, float] | None:
    """(pan, tilt) of a sensor_msgs/JointState, None when it lacks a head joint."""
    pos = dict(zip(msg.name, msg.position, strict=False))
    if "head_pan_joint" not in pos or "head_tilt_joint" not in pos:
        return None
    return float(pos["head_pan_joint"]), float(pos["head_tilt_joint"])


def camera_from_info(msg):
    """The apes_common PinholeCamera of a sensor_msgs/CameraInfo, None when its intrinsics are unusable."""
    from apes_common.geometry import PinholeCamera

    try:
        return PinholeCamera.from_camera_info(int(msg.width), int(msg.height), list(msg.K))
    except ValueError:
        return None


def exploring_base_point(msg) -> int | None:
    """The base point of an /exploration/state message (attentive_robot/ExplorationState) whose state is EXPLORING,
    None for any other state; compared with the message's own constants, as the reader builds its class from the
    bag's definition."""
    return int(msg.base_point) if msg.state == msg.EXPLORING else None


def open_bag(path: str | Path):
    """An opened rosbags reader of a bag (close it); BagError (one line) when it is missing, not a bag, or its
    exploration state is not the typed message."""
    path = Path(path)
    if not path.is_file():
        raise BagError(path, "no such bag")
    try:
        reader = _reader(path)
        reader.open()
    except Exception as err:  # rosbags raises its own errors for a file that is not a bag
        why = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise BagError(path, f"not a readable bag ({why})") from None
    state = [c.msgtype for c in reader.connections if c.topic == STATE and c.msgtype != STATE_TYPE]
    if state:
        reader.close()
        raise BagError(path, f"{STATE} is {state[0]}, not {STATE_TYPE}: recorded by an older release; record it again")
    return reader


def eval_place_model_bag(
    path: str | Path, bundle: str | Path | None = None, params: SpmParams | None = None
) -> dict[str, Any]:
    """The place-model figures of apes_eval.place_model for the mission recorded in a bag (module docstring)."""
    path = Path(path)
    reader = open_bag(path)
    try:
        topics = {c.topic: c for c in reader.connections}
        for need in (LABELLED, INSTANCES, OBJECTS):
            if need not in topics:
                raise BagError(path, f"no {need} recorded (record it, as demo.launch record:=true does)")
        info = {}
        if INFO in topics:
            import json

            for conn, _, raw in reader.messages(connections=[topics[INFO]]):
                info = json.loads(reader.deserialize(raw, conn.msgtype).data)
        bundle_path = bundle or (info.get("parameters", {}).get("recognizer", {}) or {}).get("bundle") or DEFAULT_BUNDLE
        labels = list(load_bundle(bundle_path).labels)
        unknown = "unknown"
        spm_params = params or _spm_params(info)

        labelled, objects, sources = [], {}, {}
        for conn, _, raw in reader.messages(connections=[topics[LABELLED], topics[OBJECTS]]):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == OBJECTS:
                objects.update({int(o.id): str(o.label) for o in msg.objects})
            else:
                labelled.append(msg)
        if FIXATIONS in topics:
            for conn, _, raw in reader.messages(connections=[topics[FIXATIONS]]):
                msg = reader.deserialize(raw, conn.msgtype)
                sources[(int(msg.base_point), int(msg.index))] = str(getattr(msg, "source", ""))
        wanted = {_stamp(m.header) for m in labelled}
        instances = {}
        for conn, _, raw in reader.messages(connections=[topics[INSTANCES]]):
            msg = reader.deserialize(raw, conn.msgtype)
            s = _stamp(msg.header)
            if s in wanted:
                instances[s] = image_to_numpy(msg).astype(np.int64) - 1  # id + 1 in the image, 0 = nothing
    finally:
        reader.close()

    scorer = MissionScorer(objects, labels, unknown, spm_params)
    order = list(dict.fromkeys(int(m.base_point) for m in labelled))
    missing = 0
    for b in order:
        for msg in (m for m in labelled if int(m.base_point) == b):
            instance = instances.get(_stamp(msg.header))
            if instance is None:
                missing += 1
                continue
            look = sources.get((b, int(msg.fixation_index))) == "second_look"
            score_labelled_message(scorer, msg, instance, look)
        scorer.end_base_point(b)
    out = {"bag": str(path), "scene": info.get("scene", ""), **scorer.figures()}
    out.update(labelled_fixations=len(labelled), fixations_without_instances=missing, revision=info.get("revision"))
    return out


def _spm_params(info: dict) -> SpmParams:
    """The spm node's SpmParams as the bag's mission_info recorded them (the defaults for what it lacks)."""
    from dataclasses import fields

    given = (info.get("parameters", {}) or {}).get("spm", {}) or {}
    kw = {}
    for f in fields(SpmParams):
        if f.name in given:
            value = given[f.name]
            kw[f.name] = tuple(value) if isinstance(value, list) else value
    return SpmParams(**kw)


def _read(path: Path, topics: Sequence[str]) -> tuple[dict, dict[str, list]]:
    """(mission_info, topic -> [(bag time ns, message)]) of the given topics, in bag order."""
    import json

    reader = open_bag(path)
    out: dict[str, list] = {t: [] for t in topics}
    info = {}
    try:
        conns = [c for c in reader.connections if c.topic in out or c.topic == INFO]
        for conn, t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == INFO:
                info = json.loads(msg.data)
            else:
                out[conn.topic].append((t, msg))
    finally:
        reader.close()
    return info, out


def eval_recognition_bag(path: str | Path, bundle: str | Path | None = None) -> dict[str, Any]:
    """apes_eval.recognition's candidate figures (mean_precision, unknown_precision, per_class, mean_recall) for
    the labelled fixations of a recorded mission, each candidate's true object from the instance image of its frame.
    (The ground-truth crops' figures need the simulator's renders: ./apes eval recognition.)"""
    from apes_eval.place_model import mask_of, true_object
    from apes_eval.recognition import class_of, figures, part_class

    info, got = _read(Path(path), [LABELLED, INSTANCES, OBJECTS])
    for need in (LABELLED, INSTANCES, OBJECTS):
        if not got[need]:
            raise BagError(path, f"no {need} recorded (record it, as demo.launch record:=true does)")
    bundle_path = bundle or (info.get("parameters", {}).get("recognizer", {}) or {}).get("bundle") or DEFAULT_BUNDLE
    labels = list(load_bundle(bundle_path).labels)
    objects = {int(o.id): str(o.label) for _, m in got[OBJECTS] for o in m.objects}
    instances = {_stamp(m.header): m for _, m in got[INSTANCES]}
    truth, pred, parts, missing = [], [], [], 0
    for _, msg in got[LABELLED]:
        inst = instances.get(_stamp(msg.header))
        if inst is None:
            missing += 1
            continue
        instance = image_to_numpy(inst).astype(np.int64) - 1
        for c in msg.candidates:
            mask = mask_of(c.candidate, instance.shape)
            oid = true_object(mask, instance)
            truth.append(class_of(objects[oid], labels) if oid >= 0 else "unknown")
            parts.append(part_class(mask, instance, oid, objects, labels))
            pred.append(str(c.label))
    fig = figures(truth, pred, labels, "unknown", parts)
    return {
        "bag": str(path),
        "scene": info.get("scene", ""),
        "mean_precision": fig["mean_precision"],
        "precision_all_labels": fig["precision_all_labels"],
        "precision_all_labels_strict": fig["precision_all_labels_strict"],
        "per_class_all_labels": fig["per_class_all_labels"],
        "unknown_precision": fig["unknown_precision"],
        "mean_recall": fig["mean_recall"],
        "unnamed": fig["unnamed"],
        "per_class": fig["per_class"],
        "candidates": len(truth),
        "object_candidates": fig["objects"],
        "fixations_without_instances": missing,
        "thesis_mean_precision": 0.56,
    }


def eval_exploration_bag(path: str | Path) -> dict[str, Any]:
    """The mission report's exploration figures per base point (apes_eval.mission_report.base_point_figures: path
    ratio of the explorer's scanpath, objects found within the inhibition radius, ...) from a recorded mission: the
    fixations with their sources, the head's direction when each base point started, the ground-truth objects in the
    field, and the exploration's limits and inhibition radius as mission_info recorded them."""
    import math

    from apes_eval.mission_report import BasePointRecord, base_point_figures
    from apes_eval.stitching import EquirectMosaic

    info, got = _read(Path(path), [FIXATIONS, OBJECTS, STATE, JOINTS])
    if not got[FIXATIONS]:
        raise BagError(path, f"no {FIXATIONS} recorded")
    params = (info.get("parameters", {}) or {}).get("exploration", {}) or {}
    pan_lim = [math.radians(a) for a in params.get("pan_limits_deg", [-90.0, 90.0])]
    tilt_lim = [math.radians(a) for a in params.get("tilt_limits_deg", [-90.0, 90.0])]
    eps = float(params.get("inhibition_radius_deg", 25.0))
    starts, joints = {}, got[JOINTS]
    for t, msg in got[STATE]:
        b = exploring_base_point(msg)
        before = [m for tj, m in joints if tj <= t]
        if b is not None and b not in starts and before:
            starts[b] = head_angles(before[-1]) or (0.0, 0.0)
    objects_at = {}
    for _, msg in got[OBJECTS]:
        objects_at[int(msg.base_point)] = [
            (int(o.id), str(o.label), (float(o.pan), float(o.tilt)))
            for o in msg.objects
            if pan_lim[0] <= o.pan <= pan_lim[1] and tilt_lim[0] <= o.tilt <= tilt_lim[1]
        ]
    records: dict[int, BasePointRecord] = {}
    for _, msg in got[FIXATIONS]:
        b = int(msg.base_point)
        rec = records.get(b)
        if rec is None:
            rec = records[b] = BasePointRecord(
                b, EquirectMosaic((-1.0, 1.0), (-1.0, 1.0), 1.0), start=starts.get(b, (0.0, 0.0))
            )
            rec.objects = objects_at.get(b, [])
        rec.add_fixation(msg)
    runs = [base_point_figures(r, eps) for r in records.values()]
    return {"bag": str(path), "scene": info.get("scene", ""), "base_points": runs}
