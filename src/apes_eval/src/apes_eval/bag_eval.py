"""Offline evaluation of a recorded mission (`./apes demo` records OUT/mission.bag; `demo.launch record:=true`), with
the pure-Python rosbags reader: no ROS master, no simulator.

The place model's figures (apes_eval.place_model) come from the bag's labelled candidates
(/recognition/labelled_candidates, with their candidates' masks), the instance image of each fixation's frame
(/ground_truth/instances at the same stamp: id + 1 per pixel, 0 = nothing), the objects' labels
(/ground_truth/objects) and the fixations' sources (/exploration/fixation, for the second looks). Base points are
scored in the order they first appear, each once all its labelled fixations are in, as the spm node merges them.
The same MissionScorer scores the live mission, so the figures are the mission's own.

Topics are found by name, then by the bag's mission_info (its ``topics``: each recorded name and the name it had,
as spm/record_mission resolved it with its remaps), then by message type (:func:`canonical_topics`): a bag of
remapped camera topics reads as any other. A bag without ground truth (the robot's) gives the figures that need
none and names those that do (``needs_ground_truth``).
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from apes_common.image_conversion import image_to_numpy
from apes_eval.place_model import MissionScorer, score_labelled_message
from object_recognition.bundle import BundleError, class_sizes, load_bundle, read_class_sizes
from object_recognition.recognizer import DEFAULT_BUNDLE
from spm.params import SpmParams

log = logging.getLogger(__name__)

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
SPM_GRAPH = "/spm/graph"
SSM = "/spm/ssm"
MATCHES = "/spm/matches"
# each topic the offline tools read -> its message type (rosbags' names)
TOPIC_TYPES = {
    LABELLED: "object_recognition/msg/LabelledCandidateArray",
    INSTANCES: "sensor_msgs/msg/Image",
    OBJECTS: "apes_sim/msg/GroundTruthObjectArray",
    FIXATIONS: "attentive_robot/msg/Fixation",
    INFO: "std_msgs/msg/String",
    STATE: STATE_TYPE,
    JOINTS: "sensor_msgs/msg/JointState",
    IMAGE: "sensor_msgs/msg/Image",
    DEPTH: "sensor_msgs/msg/Image",
    CANDIDATES: "attentive_robot/msg/ObjectCandidateArray",
    CAMERA_INFO: "sensor_msgs/msg/CameraInfo",
    SPM_GRAPH: "spm/msg/SceneGraph",
    SSM: "spm/msg/SceneGraph",
    MATCHES: "spm/msg/MergeMatches",
}
# topics of one type told apart by a word of their name (the first that matches; "" matches any)
NAME_HINTS = {INSTANCES: "instances", DEPTH: "depth", IMAGE: "", SSM: "ssm", SPM_GRAPH: "graph", INFO: "mission_info"}
GROUND_TRUTH = (INSTANCES, OBJECTS)


class BagError(ValueError):
    """A bag that cannot be evaluated: one line naming the file and what is missing."""

    def __init__(self, path, reason: str):
        super().__init__(f"{path}: {reason}")


def mission_info(path, text) -> dict:
    """A bag's /apes/mission_info (JSON: scene, revision, topics, parameters of each node), checked as far as the
    readers take it apart: an object whose topics, parameters and each node's parameters are objects (or null);
    BagError (one line) otherwise."""
    import json

    try:
        info = json.loads(text)
    except (ValueError, TypeError) as err:
        raise BagError(path, f"{INFO} is not JSON ({_why(err)})") from None
    params = info.get("parameters") if isinstance(info, dict) else None
    if (
        not isinstance(info, dict)
        or not isinstance(info.get("topics") or {}, dict)
        or not isinstance(params or {}, dict)
        or not all(isinstance(v or {}, dict) for v in (params or {}).values())
    ):
        raise BagError(path, f"{INFO} is not a mission_info (an object whose topics and parameters are objects)")
    return info


def _reader(path: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    return AnyReader([path], default_typestore=get_typestore(Stores.ROS1_NOETIC))


def bundle_of(info: dict, bundle: str | Path | None = None) -> str | Path:
    """The bundle to evaluate a bag with: the one given, else the recorded recogniser's (mission_info), else the
    shipped one."""
    return bundle or (info.get("parameters", {}).get("recognizer", {}) or {}).get("bundle") or DEFAULT_BUNDLE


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


def canonical_topics(connections: Sequence[tuple[str, str]], recorded: dict | None = None) -> dict[str, str]:
    """The bag's topic of each name of TOPIC_TYPES that it holds: bag topic -> the name the tools use. connections:
    (topic, message type) of the bag; recorded: mission_info's ``topics`` (recorded name -> the name it had).
    By name first; then as mission_info names it; then the one topic left of the type (for a name with a word in
    NAME_HINTS, of those whose name holds the word; the colour image is the Image that holds none of the others')."""
    types = {}
    for topic, msgtype in connections:
        types.setdefault(topic, msgtype)
    out: dict[str, str] = {}
    for name, msgtype in TOPIC_TYPES.items():
        if types.get(name) == msgtype:
            out[name] = name
    for relative, actual in (recorded or {}).items():
        name = "/" + str(relative).lstrip("/")
        if name in TOPIC_TYPES and name not in out.values() and types.get(actual) == TOPIC_TYPES[name]:
            out[actual] = name
    for name, msgtype in TOPIC_TYPES.items():
        if name in out.values():
            continue
        left = sorted(t for t, m in types.items() if m == msgtype and t not in out)
        rivals = [n for n, m in TOPIC_TYPES.items() if m == msgtype and n not in out.values()]
        word = NAME_HINTS.get(name)
        if word:  # a name with a word of its own is only taken where the topic's name holds it
            left = [t for t in left if word in t]
        elif word == "" and len(rivals) > 1:  # the catch-all of its type: none of the others' words
            left = [t for t in left if not any(NAME_HINTS.get(n) and NAME_HINTS[n] in t for n in rivals if n != name)]
        if len(left) == 1:
            out[left[0]] = name
    return out


class _Connection:
    """A bag connection under the name the tools use for its topic."""

    def __init__(self, conn, topic: str):
        self.original, self.topic = conn, topic

    def __getattr__(self, name):
        return getattr(self.original, name)


def _why(err: Exception) -> str:
    """The first line of an error, or its type's name."""
    return str(err).splitlines()[0] if str(err).strip() else type(err).__name__


class CanonicalBag:
    """A rosbags reader whose connections carry the names the tools use (canonical_topics): a remapped topic reads
    as the recorded name. messages() and deserialize() as the reader's, a damaged record a BagError naming path."""

    def __init__(self, reader, names: dict[str, str], path: str | Path = "bag"):
        self.reader, self.path = reader, path
        self.connections = [_Connection(c, names.get(c.topic, c.topic)) for c in reader.connections]
        self._by_original = {id(c.original): c for c in self.connections}
        self.renamed = {t: n for t, n in names.items() if t != n}

    def messages(self, connections=None):
        if connections is not None and not list(connections):
            return  # none asked for: none read (rosbags reads every message for an empty list)
        chosen = None if connections is None else [getattr(c, "original", c) for c in connections]
        records = iter(self.reader.messages(connections=chosen))
        while True:
            try:
                conn, t, raw = next(records)
            except StopIteration:
                return
            except Exception as err:  # a damaged record: rosbags' ReaderError, or a KeyError, UnicodeDecodeError, ...
                raise BagError(self.path, f"damaged: a record cannot be read ({_why(err)})") from None
            yield self._by_original.get(id(conn), conn), t, raw

    def deserialize(self, raw, msgtype):
        try:
            return self.reader.deserialize(raw, msgtype)
        except Exception as err:  # a damaged message: rosbags' AnyReaderError, or what its decoders raise
            raise BagError(self.path, f"a damaged {msgtype} message ({_why(err)})") from None

    def close(self):
        self.reader.close()


def open_bag(path: str | Path):
    """An opened reader of a bag (a CanonicalBag; close it); BagError (one line) when it is missing, not a bag, or
    its exploration state is not the typed message."""
    import json

    path = Path(path)
    if not path.is_file():
        raise BagError(path, "no such bag")
    try:
        reader = _reader(path)
        reader.open()
    except Exception as err:  # rosbags raises its own errors for a file that is not a bag
        raise BagError(path, f"not a readable bag ({_why(err)})") from None
    state = [c.msgtype for c in reader.connections if c.topic == STATE and c.msgtype != STATE_TYPE]
    if state:
        reader.close()
        raise BagError(path, f"{STATE} is {state[0]}, not {STATE_TYPE}: recorded by an older release; record it again")
    pairs = [(c.topic, c.msgtype) for c in reader.connections]
    recorded = {}
    info = [c for c in reader.connections if canonical_topics(pairs).get(c.topic) == INFO]
    if info:
        plain = CanonicalBag(reader, {}, path)  # a damaged record: a BagError (a ValueError), not rosbags' own
        try:
            for conn, _, raw in plain.messages(connections=info):
                recorded = json.loads(plain.deserialize(raw, conn.msgtype).data).get("topics") or {}
        except (ValueError, AttributeError):
            recorded = {}  # a mission_info that is not ours: found by type alone
        if not isinstance(recorded, dict):
            recorded = {}
    return CanonicalBag(reader, canonical_topics(pairs, recorded), path)


def eval_place_model_bag(
    path: str | Path, bundle: str | Path | None = None, params: SpmParams | None = None
) -> dict[str, Any]:
    """The place-model figures of apes_eval.place_model for the mission recorded in a bag (module docstring)."""
    path = Path(path)
    reader = open_bag(path)
    topics = {c.topic: c for c in reader.connections}
    if LABELLED not in topics or any(t not in topics for t in GROUND_TRUTH):
        reader.close()
        if LABELLED not in topics:
            raise BagError(path, f"no {LABELLED} recorded (record it, as spm/record_mission does)")
        return place_model_statistics_bag(path, params, bundle)
    try:
        info = {}
        if INFO in topics:
            for conn, _, raw in reader.messages(connections=[topics[INFO]]):
                info = mission_info(path, reader.deserialize(raw, conn.msgtype).data)
        bundle_path = bundle_of(info, bundle)
        loaded = load_bundle(bundle_path)
        labels, sizes = list(loaded.labels), class_sizes(loaded.meta)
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

    scorer = MissionScorer(objects, labels, unknown, spm_params, class_sizes=sizes)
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


PLACE_MODEL_TRUTH_FIGURES = ("label_accuracy", "duplicate_rate", "match_precision", "coverage")


def place_model_statistics_bag(
    path: str | Path, params: SpmParams | None = None, bundle: str | Path | None = None
) -> dict[str, Any]:
    """The place model a bag's labelled fixations build (spm.place_model.PlaceModel, as the spm node builds it, base
    points in the order they first appear, with the class sizes of bundle or of the recorded recogniser's) and its
    statistics, for a bag without ground truth (the robot's): nodes, edges, labels, and per merge the SSM's nodes
    and its matches. The figures that need the true objects are named in needs_ground_truth."""
    from spm.place_model import PlaceModel, fixation_inputs

    info, got = _read(Path(path), [LABELLED])
    if not got[LABELLED]:
        raise BagError(path, f"no {LABELLED} message recorded")
    bundle_path = bundle_of(info, bundle)
    try:
        sizes = read_class_sizes(bundle_path)
    except BundleError as err:
        log.warning(f"no class sizes for the place model (its rule 7 is off): {err}")
        sizes = {}
    model = PlaceModel(params or _spm_params(info), class_sizes=sizes)
    order = list(dict.fromkeys(int(m.base_point) for _, m in got[LABELLED]))
    merges = []
    for b in order:
        for _, msg in got[LABELLED]:
            if int(msg.base_point) == b:
                model.add_fixation(b, *fixation_inputs(msg))
        result = model.merge_base_point(b)
        if result is None:
            continue
        model.commit(result)
        pairs = 0 if result.registration is None else len(result.registration.pairs)
        merges.append({"base_point": b, "ssm_nodes": len(result.ssm), "matches": pairs, "spm_nodes": len(result.spm)})
    spm = model.spm
    return {
        "bag": str(path),
        "ground_truth": False,
        "place": (info.get("parameters", {}).get("spm", {}) or {}).get("place", info.get("place", "")),
        "base_points": len(merges),
        "nodes": len(spm),
        "edges": len(spm.edges),
        "labels": dict(sorted(Counter(str(x) for x in spm.labels).items())),
        "merges": merges,
        "labelled_fixations": len(got[LABELLED]),
        "needs_ground_truth": list(PLACE_MODEL_TRUTH_FIGURES),
    }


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

    reader = open_bag(path)
    out: dict[str, list] = {t: [] for t in topics}
    info = {}
    try:
        conns = [c for c in reader.connections if c.topic in out or c.topic == INFO]
        for conn, t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == INFO:
                info = mission_info(path, msg.data)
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
    if not got[LABELLED]:
        raise BagError(path, f"no {LABELLED} recorded (record it, as spm/record_mission does)")
    if not all(got[t] for t in GROUND_TRUTH):
        return _label_statistics(path, info, [m for _, m in got[LABELLED]])
    bundle_path = bundle_of(info, bundle)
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


RECOGNITION_TRUTH_FIGURES = ("mean_precision", "precision_all_labels", "unknown_precision", "mean_recall", "per_class")


def _label_statistics(path, info: dict, labelled: list) -> dict[str, Any]:
    """What the recogniser said, for a bag without ground truth: candidates, labels given, the share named unknown,
    the mean probability of the named ones."""
    labels = [str(c.label) for m in labelled for c in m.candidates]
    named = [float(c.probability) for m in labelled for c in m.candidates if str(c.label) != "unknown"]
    return {
        "bag": str(path),
        "ground_truth": False,
        "labelled_fixations": len(labelled),
        "candidates": len(labels),
        "labels": dict(sorted(Counter(labels).items())),
        "unknown_share": labels.count("unknown") / len(labels) if labels else 0.0,
        "named_mean_probability": float(np.mean(named)) if named else None,
        "needs_ground_truth": list(RECOGNITION_TRUTH_FIGURES),
    }


EXPLORATION_TRUTH_FIGURES = ("objects", "objects_found", "missed")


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
    truth = bool(got[OBJECTS])
    if not truth:  # without the true objects these say nothing: left out, and named
        runs = [{k: v for k, v in run.items() if k not in EXPLORATION_TRUTH_FIGURES} for run in runs]
    out = {"bag": str(path), "scene": info.get("scene", ""), "base_points": runs, "ground_truth": truth}
    if not truth:
        out["needs_ground_truth"] = list(EXPLORATION_TRUTH_FIGURES)
    return out
