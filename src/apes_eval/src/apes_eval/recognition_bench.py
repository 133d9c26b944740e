"""Recogniser benchmark on rendered lab views: the candidates of one fixation labelled in one batch against the naive
baseline (eager torch, one crop at a time, the same model), and the time to train a 10-class model.

- crops_per_s: 25 candidate crops of one fixation (cropping, one ONNX Runtime forward pass, label + feature), per s;
- naive_crops_per_s: the same crops through the eager torch backbone one at a time; speedup = their ratio;
- train_s: `./apes train` on 150 crops per class of 10 classes (9 lab objects and unknown), feature extraction
  included, from a cold feature cache.
The thesis reported about 3 s per query (0.3 crops/s) and about 3 days of training on a GPU.

Run: `./apes bench recognition [--seconds S]`; progress is logged, the figures are one JSON object.
"""

from __future__ import annotations

import logging
import math
import tempfile
import time
from collections import Counter
from pathlib import Path

import cv2
import numpy as np

from apes_eval.dataset import SURFACE_LABELS as ROOM_SURFACES
from apes_sim.scene import load_scene
from apes_sim.world import SimWorld
from attentive_robot.discovery.pipeline import DiscoveryPipeline
from object_recognition.backbone import load_backbone
from object_recognition.crops import crop, mask_bbox
from object_recognition.params import RecognitionParams
from object_recognition.recognizer import DEFAULT_BUNDLE, Recognizer
from object_recognition.training import TrainParams, train

CROPS_PER_FIXATION = 25
TRAIN_CLASSES = 10
CROPS_PER_CLASS = 150


log = logging.getLogger(__name__)


def fixation_boxes(world: SimWorld, frames: int = 8) -> tuple[np.ndarray, list[tuple[int, int, int, int]]]:
    """A fixation's image and the boxes of its candidates: discovery over a few frames while the head dwells at a
    view of the desks, topped up (repeating them) to CROPS_PER_FIXATION."""
    pipeline = None
    for k in range(frames):
        fr = world.render(math.radians(10.0), math.radians(-10.0 + 0.2 * k))
        pipeline = pipeline or DiscoveryPipeline(None, fr.camera)
        res = pipeline.process(fr.rgb, fr.pan, fr.tilt, stamp=0.1 * k)
    boxes = [tuple(c.bbox) for c in res.candidates] or [(0, 0, fr.rgb.shape[1], fr.rgb.shape[0])]
    return fr.rgb, [boxes[i % len(boxes)] for i in range(CROPS_PER_FIXATION)]


def training_set(world: SimWorld, root: Path, seed: int = 0) -> dict[str, int]:
    """An ImageFolder tree of CROPS_PER_CLASS crops for each of the 9 most often visible lab objects and unknown
    (room surfaces), cut with jittered boxes from views at random head angles."""
    rng = np.random.default_rng(seed)
    labels = {o.id: o.label for o in world.objects()}
    views = []
    for _ in range(16):
        fr = world.render(math.radians(rng.uniform(-80, 80)), math.radians(rng.uniform(-40, 30)))
        views.append(fr)
    seen = Counter(labels[i] for fr in views for i in np.unique(fr.instance) if i >= 0)
    classes = [c for c, _ in seen.most_common() if c not in ROOM_SURFACES][: TRAIN_CLASSES - 1]
    boxes: dict[str, list] = {c: [] for c in [*classes, "unknown"]}
    for k, fr in enumerate(views):
        for i in np.unique(fr.instance):
            name = labels.get(int(i), "")
            target = "unknown" if name in ROOM_SURFACES else name
            if i >= 0 and target in boxes:
                b = mask_bbox(fr.instance == i)
                if b[2] * b[3] >= 400:
                    boxes[target].append((k, b))
    counts = {}
    for name, found in boxes.items():
        (root / name).mkdir(parents=True)
        for n in range(CROPS_PER_CLASS if found else 0):
            k, (x, y, w, h) = found[n % len(found)]
            jitter = rng.uniform(-0.15, 0.15, 4) * [w, h, w, h]
            box = (x + jitter[0], y + jitter[1], max(4.0, w + jitter[2]), max(4.0, h + jitter[3]))
            img = crop(views[k].rgb, box)
            cv2.imwrite(str(root / name / f"{n}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        counts[name] = CROPS_PER_CLASS if found else 0
    return counts


def _rate(fn, n_crops: int, seconds: float) -> float:
    fn()  # warm-up
    done, t0 = 0, time.perf_counter()
    while done == 0 or time.perf_counter() - t0 < seconds:
        fn()
        done += n_crops
    return done / (time.perf_counter() - t0)


def run_recognition_bench(seconds: float = 5.0, bundle=DEFAULT_BUNDLE) -> dict:
    cv2.setNumThreads(1)
    world = SimWorld(load_scene("lab"))
    try:
        rgb, boxes = fixation_boxes(world)
        fast = Recognizer(bundle, RecognitionParams(runtime="onnx"))
        crops_per_s = _rate(lambda: fast.recognize(rgb, boxes), len(boxes), seconds)
        log.info(f"bench: {crops_per_s:.0f} crops/s: {len(boxes)} crops of one fixation in one ONNX Runtime batch")
        eager = Recognizer(fast.bundle, backbone=load_backbone(fast.bundle.backbone, fast.backbone.input_size, "torch"))
        crops = [crop(rgb, b, fast.margin) for b in boxes]
        naive = _rate(lambda: [eager.recognize_crops([c]) for c in crops], len(crops), seconds)
        log.info(f"bench: {naive:.0f} crops/s: eager torch, one crop at a time")
        with tempfile.TemporaryDirectory(prefix="apes_bench_train_") as tmp:
            data = Path(tmp) / "data"
            counts = training_set(world, data)
            t0 = time.perf_counter()
            report = train(data, Path(tmp) / "bundle", fast.backbone, TrainParams())
            train_s = time.perf_counter() - t0
        log.info(
            f"bench: training {sum(counts.values())} crops of {len(counts)} classes: {train_s:.1f} s "
            f"(features {report['feature_s']:.1f} s)"
        )
    finally:
        world.close()
    return {
        "crops_per_s": crops_per_s,
        "naive_crops_per_s": naive,
        "speedup": crops_per_s / naive,
        "train_s": train_s,
        "train_feature_s": report["feature_s"],
        "train_classes": len(counts),
        "train_crops": sum(counts.values()),
        "train_val_accuracy": report["validation"]["accuracy"] if report["validation"] else None,
        "crops_per_fixation": len(boxes),
        "backbone": fast.bundle.backbone,
        "input_size": fast.backbone.input_size,
        "thesis_crops_per_s": 1.0 / 3.0,
    }
