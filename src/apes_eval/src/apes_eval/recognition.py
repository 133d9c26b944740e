"""Recognition against ground truth (thesis Table 3.2, docs/recognition.md), and its benchmark.

The robot explores a base point with its own gaze loop (apes_eval.exploration.explore_world); at each fixation the
candidates discovery produced are cropped and labelled in one batch by the recogniser, as the recogniser node does.
Each candidate's true object is the ground-truth object its mask overlaps with IoU >= 0.5 (else none). Room
surfaces (wall, floor, ceiling) and labels outside the bundle's classes are `unknown`: the classes are the objects
of a place.
- mean_precision: per-class precision (right labels / labels given) over the candidates with a true object, averaged
  over the object classes that occur and that the recogniser named at least once (Table 3.2's measure; a class
  never named has no precision: `unnamed` lists those, and mean_recall, averaged over every class that occurs,
  counts them as 0); per_class holds each class's precision, recall, support and predictions.
- precision_all_labels: every label given counts, on every candidate: a class's precision is the share of its
  labels, on candidates of objects, of parts of objects or of nothing, that name the candidate's true class,
  averaged over the classes named at least once (unknown excluded). A class named where it does not occur, or on a
  wall, counts against that class, which mean_precision cannot see; per_class_all_labels holds each class's
  precision and labels given. A candidate that shows no object whole but lies on one (PART_SHARE of its pixels: a
  table's top, a sofa's seat) is a part of it: the object's class is the right name for it, any other class is
  wrong; precision_all_labels_strict counts such names wrong too.
- gt_crop_precision: the same on crops of the ground-truth objects visible at the fixations (mask >= 0.5 % of the
  image), cut by the same crop function: what the classifier does when discovery is perfect.
- unknown_precision: of the candidates of nothing (neither an object nor a part of one; a room surface is nothing),
  the fraction labelled unknown.
By default every bundled scene is evaluated on the base points kept out of the default model's training (HELD_OUT);
a scene file the model has never seen is evaluated on all its base points.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from apes_eval.dataset import SURFACE_LABELS as ROOM_SURFACES
from apes_eval.exploration import RunParams, explore_world, explorer_params_for
from apes_sim.scene import load_scene
from apes_sim.world import SimWorld
from object_recognition.crops import crop, mask_bbox
from object_recognition.recognizer import DEFAULT_BUNDLE, Recognizer
from object_recognition.training import per_class_figures

# The bundled scenes' base points the default model is trained on, and those kept out for this evaluation.
TRAINING = {"lab": (0,), "lounge": (0, 1)}
HELD_OUT = {"lab": (1,), "lounge": (2,)}
# Beside them, the robot collects images at this many more places of each bundled scene (training_scene): a place
# seen from one or two base points only is learned from one or two viewpoints per object.
EXTRA_VIEWPOINTS = 8
# How densely the shipped model's training set is captured (apes_eval.dataset.capture): crops from every 2nd frame,
# at most 300 per class and place.
CAPTURE = {"every": 2, "per_class": 300}
# The shipped model also learns from this many random places (apes_sim.random_scene, seeds 0 to RANDOM_PLACES - 1,
# every base point, the capture's defaults): two rooms teach each class by one to four instances, which is not
# enough for a place never seen (docs/recognition.md). Evaluation seeds lie beyond (apes_eval.random_places).
RANDOM_PLACES = 27
VIEWPOINT_CLEARANCE_M = 1.0  # from any object's position and from the held-out base points
WALL_CLEARANCE_M = 1.5
IOU = 0.5
# A candidate with no whole object lies on one when this share of its pixels is that object's: discovery's segment
# of a table top or a sofa's seat. Three quarters keeps mixtures (a chair and the floor around it) out.
PART_SHARE = 0.75
MIN_VISIBLE_FRAC = 0.005


log = logging.getLogger(__name__)


def training_scene(name: str, extra: int = EXTRA_VIEWPOINTS, seed: int = 0):
    """The bundled scene with `extra` base points added at random free places (VIEWPOINT_CLEARANCE_M from every
    object's position and from the held-out base points, WALL_CLEARANCE_M inside the walls, heading within 60 deg
    of the room's x axis), and the indices of the base points to capture for training: TRAINING's and the added."""
    from dataclasses import replace

    from apes_sim.scene import BasePoint

    sc = load_scene(name)
    rng = np.random.default_rng(seed)
    half = np.asarray(sc.room.size_m[:2], dtype=float) / 2.0 - WALL_CLEARANCE_M
    keep_away = [(o.xyz[0], o.xyz[1]) for o in sc.objects]
    keep_away += [(sc.base_points[b].x, sc.base_points[b].y) for b in HELD_OUT.get(name, ())]
    added = []
    for _ in range(1000 * max(1, extra)):
        if len(added) == extra:
            break
        x, y = rng.uniform(-half, half)
        if all(math.hypot(x - ax, y - ay) >= VIEWPOINT_CLEARANCE_M for ax, ay in keep_away):
            added.append(BasePoint(float(x), float(y), float(rng.uniform(-60.0, 60.0))))
            keep_away.append((x, y))
    if len(added) < extra:
        raise ValueError(f"{name}: found {len(added)} free places for training views, wanted {extra}")
    n = len(sc.base_points)
    scene = replace(sc, base_points=tuple(sc.base_points) + tuple(added))
    return scene, [*TRAINING.get(name, ()), *range(n, n + extra)]


def training_scenes(folder: str | Path):
    """The scenes of the shipped model's training set, in capture order, as (Scene, base points to capture or None
    for all): the bundled TRAINING scenes with their added viewpoints (training_scene), then the random places 0 to
    RANDOM_PLACES - 1, whose scene files are written into folder."""
    from apes_sim.random_scene import write_random_scene

    for name in TRAINING:
        yield training_scene(name)
    for seed in range(RANDOM_PLACES):
        yield load_scene(write_random_scene(seed, Path(folder) / f"random_{seed}.yaml")["scene"]), None


def true_object(mask: np.ndarray, instance: np.ndarray, iou: float = IOU) -> int:
    """The id of the ground-truth object whose mask overlaps mask with IoU >= iou, or -1."""
    m = np.asarray(mask, dtype=bool)
    ids, counts = np.unique(instance[m], return_counts=True)
    area = int(m.sum())
    for i, inter in zip(ids, counts, strict=True):
        if i < 0:
            continue
        union = area + int(np.count_nonzero(instance == i)) - int(inter)
        if inter / union >= iou:
            return int(i)
    return -1


def object_under(
    mask: np.ndarray,
    instance: np.ndarray,
    iou: float = IOU,
    part_share: float = PART_SHARE,
    whole: int | None = None,
) -> int:
    """The object a candidate shows: the one it overlaps with IoU >= iou (true_object; whole: its result when the
    caller has it already), else the one holding at least part_share of its pixels (a part of it), else -1."""
    whole = true_object(mask, instance, iou) if whole is None else whole
    if whole >= 0:
        return whole
    m = np.asarray(mask, dtype=bool)
    ids, counts = np.unique(instance[m], return_counts=True)
    if not len(ids):
        return -1
    k = int(np.argmax(counts))
    return int(ids[k]) if ids[k] >= 0 and counts[k] >= part_share * int(m.sum()) else -1


def class_of(label: str, classes: Sequence[str], unknown: str = "unknown") -> str:
    """The recogniser's class of a ground-truth label: room surfaces and labels outside classes are unknown."""
    return label if label in classes and label not in ROOM_SURFACES else unknown


def score_fixation(recognizer: Recognizer, frame, result, labels_by_id: dict[int, str]) -> dict[str, list]:
    """Truth and prediction, as class names, for the candidates and the visible GT objects of one fixation's frame."""
    classes, unk = recognizer.labels, recognizer.bundle.unknown_label
    boxes, areas, truth, parts = [], [], [], []
    for c in result.candidates:
        mask = c.mask()
        oid = true_object(mask, frame.instance)
        boxes.append(c.bbox)
        areas.append(c.area_px)
        truth.append(class_of(labels_by_id[oid], classes, unk) if oid >= 0 else unk)
        parts.append(part_class(mask, frame.instance, oid, labels_by_id, classes, unk))
    got = [r.label for r in recognizer.recognize(frame.rgb, boxes, areas=areas)] if boxes else []
    gt_boxes, gt_truth = [], []
    ids, counts = np.unique(frame.instance, return_counts=True)
    for oid, n in zip(ids, counts, strict=True):
        label = labels_by_id.get(int(oid), "")
        if oid < 0 or label in ROOM_SURFACES or n < MIN_VISIBLE_FRAC * frame.instance.size:
            continue
        gt_boxes.append(mask_bbox(frame.instance == oid))
        gt_truth.append(class_of(label, classes, unk))
    gt_got = [r.label for r in recognizer.recognize_crops([crop(frame.rgb, b, recognizer.margin) for b in gt_boxes])]
    return {"truth": truth, "pred": got, "parts": parts, "gt_truth": gt_truth, "gt_pred": gt_got}


def part_class(mask, instance, whole: int, labels_by_id: dict[int, str], classes, unk: str = "unknown") -> str | None:
    """The class of the object a candidate with no whole object (whole < 0) is a part of (object_under), or None
    (a whole object, or nothing, or a room surface)."""
    if whole >= 0:
        return None
    on = object_under(mask, instance, whole=whole)
    name = class_of(labels_by_id.get(on, ""), classes, unk) if on >= 0 else unk
    return None if name == unk else name


def figures(
    truth: Sequence[str],
    pred: Sequence[str],
    labels: Sequence[str],
    unknown: str,
    parts: Sequence[str | None] | None = None,
) -> dict[str, Any]:
    """Mean precision over the object classes that occur in truth and were named, mean recall over those that occur
    (unknown excluded from both), per class, the precision of every label given (precision_all_labels, and _strict),
    and the fraction of the candidates of nothing labelled unknown. parts: per candidate of no object (truth
    unknown), the class of the object it is a part of, or None (module docstring; None everywhere when not given)."""
    index = {name: i for i, name in enumerate(labels)}
    t = np.array([index[x] for x in truth], dtype=np.int64)
    p = np.array([index[x] for x in pred], dtype=np.int64)
    obj = t != index[unknown]
    parts = list(parts) if parts is not None else [None] * len(t)
    if len(parts) != len(t):
        raise ValueError(f"{len(parts)} parts for {len(t)} candidates")
    part = np.array([index[x] if x is not None and not o else -1 for x, o in zip(parts, obj, strict=True)], np.int64)
    fig = per_class_figures(t[obj], p[obj], labels) if obj.any() else {"per_class": {}}
    per_class = {k: v for k, v in fig["per_class"].items() if v["support"] and k != unknown}
    named = [v["precision"] for v in per_class.values() if v["precision"] is not None]
    nothing = ~obj & (part < 0)
    unknown_ok = float(np.mean(p[nothing] == index[unknown])) if nothing.any() else math.nan
    all_labels, strict = {}, []  # every label given, on every candidate (module docstring: precision_all_labels)
    for name, i in index.items():
        given = p == i
        if name != unknown and given.any():
            right = (t[given] == i) | (part[given] == i)
            all_labels[name] = {"precision": float(np.mean(right)), "given": int(given.sum())}
            strict.append(float(np.mean(t[given] == i)))
    return {
        "mean_precision": float(np.mean(named)) if named else 0.0,
        "precision_all_labels": float(np.mean([v["precision"] for v in all_labels.values()])) if all_labels else 0.0,
        "precision_all_labels_strict": float(np.mean(strict)) if strict else 0.0,
        "per_class_all_labels": all_labels,
        "mean_recall": float(np.mean([v["recall"] for v in per_class.values()])) if per_class else 0.0,
        "unnamed": sorted(k for k, v in per_class.items() if v["precision"] is None),
        "per_class": per_class,
        "unknown_precision": unknown_ok,
        "objects": int(obj.sum()),
        "non_objects": int((~obj).sum()),
    }


def eval_recognition(
    scenes: Sequence[str] | None = None,
    bundle: str | Path = DEFAULT_BUNDLE,
    base_points: Sequence[int] | None = None,
    quick: bool = False,
    progress: bool = False,
    recognition_params=None,
    unknown_threshold: float | None = None,
) -> dict[str, Any]:
    """The figures of the module docstring over the fixations of the given scenes (default: the bundled ones on
    HELD_OUT; a scene not in HELD_OUT on all its base points, or on base_points when given). recognition_params,
    unknown_threshold: Recognizer(bundle)'s (None: the shipped ones, the bundle's threshold)."""
    recognizer = Recognizer(bundle, recognition_params, threshold=unknown_threshold)
    unk = recognizer.bundle.unknown_label
    scenes = list(scenes or HELD_OUT)
    run = RunParams(render_width=320 if quick else 0)
    truth, pred, parts, gt_truth, gt_pred = [], [], [], [], []
    runs = []
    t0 = time.perf_counter()
    for scene in scenes:
        sc = load_scene(scene)
        bps = (
            list(base_points) if base_points is not None else list(HELD_OUT.get(str(scene), range(len(sc.base_points))))
        )
        world = SimWorld(sc)
        try:
            labels_by_id = {o.id: o.label for o in world.objects()}
            for b in bps:
                n0 = len(truth)

                def on_movement(m, labels_by_id=labels_by_id):
                    if m.candidates is None:
                        return
                    frame, result = m.candidates.origin
                    s = score_fixation(recognizer, frame, result, labels_by_id)
                    truth.extend(s["truth"])
                    pred.extend(s["pred"])
                    parts.extend(s["parts"])
                    gt_truth.extend(s["gt_truth"])
                    gt_pred.extend(s["gt_pred"])

                explore_world(
                    world, explorer_params_for(sc, None), None, run, b, name=str(sc.name), on_movement=on_movement
                )
                runs.append({"scene": str(sc.name), "base_point": int(b), "candidates": len(truth) - n0})
                if progress:
                    log.info(
                        f"[recognition] {sc.name} base point {b}: {len(truth) - n0} candidates at fixations "
                        f"({time.perf_counter() - t0:.0f} s)"
                    )
        finally:
            world.close()
    labels = recognizer.labels
    cand = figures(truth, pred, labels, unk, parts)
    gt = figures(gt_truth, gt_pred, labels, unk)
    return {
        "mean_precision": cand["mean_precision"],
        "precision_all_labels": cand["precision_all_labels"],
        "precision_all_labels_strict": cand["precision_all_labels_strict"],
        "per_class_all_labels": cand["per_class_all_labels"],
        "gt_crop_precision": gt["mean_precision"],
        "unknown_precision": cand["unknown_precision"],
        "mean_recall": cand["mean_recall"],
        "gt_crop_recall": gt["mean_recall"],
        "unnamed": cand["unnamed"],
        "per_class": cand["per_class"],
        "gt_per_class": gt["per_class"],
        "candidates": len(truth),
        "object_candidates": cand["objects"],
        "gt_crops": len(gt_truth),
        "runs": runs,
        "bundle": str(bundle),
        "backbone": recognizer.bundle.backbone,
        "thesis_mean_precision": 0.56,
        "wall_s": time.perf_counter() - t0,
    }
