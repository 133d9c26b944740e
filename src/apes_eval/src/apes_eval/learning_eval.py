"""Unsupervised learning measured (thesis Table 4.1): `./apes eval learning --scene S --novel LABEL[,LABEL...]`.

1. The first model is trained on the dataset (default out/dataset, the shipped model's) without the novel labels:
   their classes and every crop of their objects are left out (object_recognition.training.without_objects), so
   they are unseen by it, in no class, `unknown` included.
2. Missions over the scene's base points with the first model (apes_eval.place_model.eval_place_model; one, or
   `missions` from the starts of stream_starts) give the stream: every labelled candidate with its backbone feature
   and its true object (IoU >= 0.5, else the object it is a part of, else none). What the learner would store, the
   candidates the first model calls unknown, not larger than max_size_m, not lower than min_height_m above the
   floor nor reaching more than max_below_floor_m below it (the scene's head height, as tf gives the learner) and
   with at least min_unknown_probability for the unknown class, is clustered (object_recognition.clustering, the
   bundle's calibrated threshold, cluster_min_size), and each complete cluster is learned
   (object_recognition.learning.learn_class) when it completes, as the learner node does while it runs: a later
   candidate that a class learned already names is not unknown any more and is not stored (named_by_learned); a
   class that fails validation is not kept.
3. The same novel objects learned from ground-truth labels: for each novel label, as many of its candidates of the
   stream as the clusters mapped to it hold (cluster_min_size where none is), learned by the same method.
4. A second mission (the head starting elsewhere: other fixations, other views) gives the test views; both models'
   heads run on their features (the backbone is the same).

Figures (last stdout line): novel_to_unknown (the novel objects' candidates the first model calls unknown: all that
learning can see), unsupervised_precision (each learned class against the true label of its cluster's majority,
on the test views; the mean over learned classes), supervised_precision (the novel classes learned from labels),
novel_learned (the novel labels that are the majority of a learned class: a novel object not learned is missing
here and nowhere else), cluster_purity (the complete clusters' majority share, mean), surface_clusters (complete
clusters whose majority is no object), old_classes_precision_drop (the old classes' mean precision on the test
views, first model minus the model with the learned classes), learn_s (the longest: a cluster complete -> the new
bundle written and loaded).
"""

from __future__ import annotations

import logging
import math
import tempfile
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from apes_eval.dataset import SURFACE_LABELS
from apes_eval.place_model import NO_OBJECT, NONE, MissionScorer, eval_place_model
from apes_sim.scene import load_scene
from object_recognition.bundle import load_bundle, save_bundle
from object_recognition.clustering import IncrementalClusters
from object_recognition.learning import (
    LearningParams,
    StorageRules,
    height_above_floor_m,
    learn_class,
    left_out,
    lower_edge_height_m,
)
from object_recognition.node_params import LearnerNodeParams

log = logging.getLogger(__name__)
TEST_START_PAN_DEG = 45.0  # the test mission's head starts here: other fixations than the stream's


class _Recorder(MissionScorer):
    """A MissionScorer that keeps every labelled candidate: label, feature, true label, metric size, range, tilt and
    angular half-height (the learner's storage rules)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.views: list[dict] = []

    def fixation(self, base_point, directions, labels, probabilities, features, truth, *rest, **kwargs):
        names = ("second_look", "ranges", "extents", "under")
        given = dict(zip(names, rest, strict=False)) | kwargs
        ranges, extents, under = given.get("ranges"), given.get("extents"), given.get("under")
        for i, label in enumerate(labels):
            whole = int(truth[i])
            on = whole if under is None else int(under[i])
            name = self.objects.get(whole) if whole != NONE else self.objects.get(on) if on != NONE else None
            truth_label = NO_OBJECT if name is None or name in SURFACE_LABELS else name
            size = math.nan
            if ranges is not None and extents is not None:
                size = float(ranges[i]) * 2.0 * math.tan(float(np.max(extents[i])))
            self.views.append(
                {
                    "label": str(label),
                    "probability": float(probabilities[i]),
                    "feature": np.asarray(features[i], dtype=np.float32),
                    "truth": truth_label,
                    "whole": whole != NONE,
                    "size_m": size,
                    "range_m": float(ranges[i]) if ranges is not None else math.nan,
                    "tilt": float(directions[i][1]),
                    "half_height": float(extents[i][1]) if extents is not None else math.nan,
                }
            )
        return super().fixation(base_point, directions, labels, probabilities, features, truth, *rest, **kwargs)


def record_views(scene, bundle, start_pan_deg: float, quick: bool, progress: bool) -> list[dict]:
    """Every labelled candidate of one mission over the scene with bundle (the _Recorder's views)."""
    recorder: dict[str, _Recorder] = {}

    def factory(*args, **kwargs):
        recorder["r"] = _Recorder(*args, **kwargs)
        return recorder["r"]

    eval_place_model(scene, bundle, quick=quick, start_pan_deg=start_pan_deg, scorer_factory=factory, progress=progress)
    return recorder["r"].views


def stream_starts(pan_limits_deg: Sequence[float], missions: int) -> list[float]:
    """Where the head starts in each of the stream's missions, degrees: 0 first, then the nearest of 2 * missions + 1
    pans spread evenly over the pan limits, none within 20 degrees of the test mission's start (its views stay
    other views)."""
    if missions < 1:
        raise ValueError(f"missions must be at least 1, got {missions}")
    lo, hi = (float(a) for a in pan_limits_deg)
    grid = sorted(np.linspace(lo, hi, 2 * missions + 1), key=lambda a: (abs(a), a))
    starts = [0.0] + [float(a) for a in grid if a != 0.0 and abs(a - TEST_START_PAN_DEG) >= 20.0]
    if len(starts) < missions:
        raise ValueError(f"pan limits [{lo:g}, {hi:g}] deg leave no {missions} starts away from the test's")
    return starts[:missions]


def _precision(pred: np.ndarray, truth: np.ndarray, cls: int, label: str) -> float | None:
    named = pred == cls
    return float(np.mean(truth[named] == label)) if named.any() else None


def eval_learning(
    scene,
    novel: Sequence[str],
    data_dir: str | Path,
    cluster_min_size: int = LearnerNodeParams.cluster_min_size,
    max_size_m: float = LearnerNodeParams.max_size_m,
    min_unknown_probability: float = LearnerNodeParams.min_unknown_probability,
    min_height_m: float = LearnerNodeParams.min_height_m,
    max_below_floor_m: float = LearnerNodeParams.max_below_floor_m,
    quick: bool = False,
    progress: bool = False,
    first_bundle: str | Path | None = None,
    missions: int = 1,
) -> dict[str, Any]:
    """The module docstring's figures; missions: how many missions make the stream (stream_starts), the robot
    exploring again until clusters form. first_bundle: a first model trained already without the novel labels, or
    where to keep the one trained here from data_dir (None: trained here, not kept)."""
    from object_recognition.backbone import load_backbone
    from object_recognition.params import RecognitionParams
    from object_recognition.training import train

    novel = sorted({str(n) for n in novel})
    if not novel:
        raise ValueError("--novel needs at least one label")
    if cluster_min_size < 2:
        raise ValueError(f"cluster_min_size must be at least 2, got {cluster_min_size}")
    StorageRules(max_size_m, min_unknown_probability, min_height_m, max_below_floor_m)  # ValueError for a bad bound
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="apes_learning_") as tmp:
        if first_bundle is None or not Path(first_bundle).exists():
            rec = RecognitionParams()
            backbone = load_backbone(rec.backbone, input_size=rec.input_size)
            log.info(f"[learning] the first model, without {', '.join(novel)}, from {data_dir}")
            first_bundle = Path(tmp) / "first" if first_bundle is None else Path(first_bundle)
            train(data_dir, first_bundle, backbone, exclude_objects=novel, progress=progress)
        first = load_bundle(first_bundle)
        present = [n for n in novel if n in first.labels]
        if present:
            raise ValueError(f"{first_bundle}: the first model knows {', '.join(present)}: not unseen")
        head = load_scene(scene).head
        starts = stream_starts(head.pan_limits_deg, missions)
        stream = []
        for pan in starts:
            log.info(f"[learning] the stream: a mission with the first model, the head starting at {pan:g} deg")
            stream += record_views(scene, first_bundle, pan, quick, progress)
        log.info("[learning] the test views: a mission starting elsewhere")
        test = record_views(scene, first_bundle, TEST_START_PAN_DEG, quick, progress)
        rules = {
            "min_unknown_probability": min_unknown_probability,
            "min_height_m": min_height_m,
            "max_below_floor_m": max_below_floor_m,
        }
        out = learn_and_score(
            first, stream, test, novel, cluster_min_size, max_size_m, tmp, head_height_m=head.height_m, **rules
        )
    out = {"evaluation": "learning", "scene": str(scene), "stream_starts_deg": starts, **out}
    return {**out, "wall_s": round(time.perf_counter() - t_start, 1)}


def learn_and_score(
    first,
    stream: list[dict],
    test: list[dict],
    novel: Sequence[str],
    cluster_min_size: int,
    max_size_m: float,
    tmp,
    min_unknown_probability: float = LearnerNodeParams.min_unknown_probability,
    min_height_m: float = LearnerNodeParams.min_height_m,
    head_height_m: float = LearnerNodeParams.head_height_m,
    max_below_floor_m: float = LearnerNodeParams.max_below_floor_m,
) -> dict[str, Any]:
    """Steps 2-4 of the module docstring on recorded views (record_views) with the first model; tmp: a folder for
    the learned bundles (written and loaded, as the learner does); the learner's storage rules (learning.left_out):
    min_unknown_probability (0: every one), min_height_m above the floor with the head head_height_m above it and
    the lower edge at most max_below_floor_m below it (0: off; views without range_m, tilt or half_height have no
    height or lower edge and are kept)."""
    novel = sorted(novel)
    unk = first.unknown_label
    novel_views = [v for v in stream if v["truth"] in novel and v["whole"]]
    novel_to_unknown = float(np.mean([v["label"] == unk for v in novel_views])) if novel_views else None
    clusters = IncrementalClusters(float(first.meta["cluster_threshold"]), cluster_min_size)
    params = LearningParams()
    current, learned, learn_s, complete_info = first, [], 0.0, []
    stored: list[dict] = []
    named_by_learned = 0
    for v in stream:  # in the order the mission saw them, learning as the learner does while it runs
        range_m, tilt = v.get("range_m", math.nan), v.get("tilt", math.nan)
        if v["label"] != unk or left_out(
            v["size_m"],
            v["probability"],
            max_size_m,
            min_unknown_probability,
            height_above_floor_m(range_m, tilt, head_height_m),
            min_height_m,
            lower_edge_height_m(range_m, tilt, v.get("half_height", math.nan), head_height_m),
            max_below_floor_m,
        ):
            continue
        if current is not first:  # a class learned earlier in the stream names it now: it is not unknown any more
            if int(current.decide(current.probabilities(v["feature"][None]))[0]) >= len(first.labels):
                named_by_learned += 1
                continue
        stored.append(v)
        k, complete = clusters.add(v["feature"], len(stored) - 1)
        if not complete:
            continue
        members = clusters.clusters[k].members
        truths = Counter(stored[i]["truth"] for i in members)
        majority, n_major = truths.most_common(1)[0]
        info = {"cluster": k, "size": len(members), "majority": majority, "purity": n_major / len(members)}
        complete_info.append({**info, "truths": dict(truths)})
        t0 = time.perf_counter()
        result = learn_class(current, np.stack([stored[i]["feature"] for i in members]), params=params)
        path = save_bundle(result.bundle, Path(tmp) / f"learned_{k}")
        load_bundle(path)
        learn_s = max(learn_s, time.perf_counter() - t0)
        report = result.report
        complete_info[-1].update(
            name=report["name"],
            accepted=result.accepted,
            old_drop=report["old_drop"],
            new_recall=report["new_recall"],
        )
        if result.accepted:
            current = result.bundle
            learned.append((result.report["name"], majority, len(members)))
    # the same objects learned from labels, as many crops as the clusters mapped to them hold
    supervised = first
    for label in novel:
        n = sum(size for _, major, size in learned if major == label) or cluster_min_size
        feats = [v["feature"] for v in stream if v["truth"] == label and v["whole"]][:n]
        if len(feats) >= 2:
            supervised = learn_class(supervised, np.stack(feats), name=label, params=params).bundle

    x = np.stack([v["feature"] for v in test]) if test else np.zeros((0, first.feature_size), np.float32)
    truth = np.array([v["truth"] for v in test])  # a part counts as its object, as in the place model

    def predictions(bundle):
        return bundle.decide(bundle.probabilities(x)) if len(x) else np.zeros(0, dtype=int)

    pred_u, pred_s, pred_0 = predictions(current), predictions(supervised), predictions(first)
    unsup = {}
    for name, major, _ in learned:
        k = current.labels.index(name)
        unsup[name] = {
            "majority": major,
            "precision": _precision(pred_u, truth, k, major),
            "named": int(np.sum(pred_u == k)),
        }
    sup = {}
    for label in novel:
        if label in supervised.labels:
            k = supervised.labels.index(label)
            sup[label] = {"precision": _precision(pred_s, truth, k, label), "named": int(np.sum(pred_s == k))}
    old = [k for k, c in enumerate(first.labels) if c != unk]
    before = [_precision(pred_0, truth, k, first.labels[k]) for k in old]
    after = [_precision(pred_u, truth, current.labels.index(first.labels[k]), first.labels[k]) for k in old]
    pairs = [(b, a) for b, a in zip(before, after, strict=True) if b is not None and a is not None]

    def mean(values):
        values = [v for v in values if v is not None]
        return float(np.mean(values)) if values else None

    return {
        "novel": novel,
        "cluster_min_size": cluster_min_size,
        "max_size_m": max_size_m,
        "min_unknown_probability": min_unknown_probability,
        "min_height_m": min_height_m,
        "max_below_floor_m": max_below_floor_m,
        "novel_to_unknown": novel_to_unknown,
        "unsupervised_precision": mean(c["precision"] for c in unsup.values()),
        "supervised_precision": mean(c["precision"] for c in sup.values()),
        # a novel label no learned class stands for: the precisions above cannot see it
        "novel_learned": sorted({major for _, major, _ in learned if major in novel}),
        "cluster_purity": mean(c["purity"] for c in complete_info),
        "surface_clusters": sum(c["majority"] == NO_OBJECT for c in complete_info),
        "old_classes_precision_drop": (float(np.mean([b - a for b, a in pairs])) if pairs else None),
        "learn_s": round(learn_s, 2),
        "learned": unsup,
        "supervised": sup,
        "clusters": complete_info,
        "stream_candidates": len(stream),
        "stored_unknown": len(stored),
        "named_by_learned": named_by_learned,
        "novel_candidates": len(novel_views),
        "test_candidates": len(test),
    }
