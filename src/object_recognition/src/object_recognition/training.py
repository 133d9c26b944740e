"""Training that replaces DIGITS (thesis ch. 3.1): backbone features of an ImageFolder tree, cached on disk, and a
linear classifier with an `unknown` class fitted on them; a held-out validation split, per-class precision and
recall, a confusion matrix, and a model bundle. Deterministic for a seed. Plain Python, no ROS.

The classifier is multinomial logistic regression on standardised features (full-batch L-BFGS, L2 penalty, classes
weighted by inverse frequency so that a class with few crops counts as much as a big one) and, beside it, a head
with one hidden layer (ReLU, dropout, AdamW with a one-cycle schedule, the same class weights); the bundle averages
the two heads' distributions (object_recognition.bundle). Why both: on places never trained on the hidden head
names more objects and the linear one is surer of what it names; their mean beat either alone on the validation
places, at every threshold (docs/results.md R18). The backbone stays
frozen: fine-tuning its last block would need the images in every epoch instead of the cached features, and on the
simulated scenes the linear classifier already separates the classes (docs/recognition.md).
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from apes_common.files import write_atomic
from object_recognition.bundle import ModelBundle, save_bundle

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
UNKNOWN = "unknown"


@dataclass(frozen=True)
class TrainParams:
    """epochs: L-BFGS iterations; weight_decay: L2 penalty on the weights (per sample); val_fraction: share of each
    class held out for validation (at least one crop of a class with two or more); unknown_threshold: a crop whose
    best probability is below this is `unknown` (stored in the bundle); flip: the training split also holds every
    crop mirrored left to right (a chair seen from its other side; the validation split stays as captured);
    unknown_weight: the unknown class counts this many times a class of its size (the classes are otherwise
    weighted by inverse frequency). unknown_weight 8 labels most candidates that are no object `unknown` on the lab's
    held-out base point and on the lounge's, at the same mean precision; weight_decay 1e-2 adds to that. Tuned on
    the lab, checked on the lounge and on a scene never trained on (docs/results.md, R6 and R7). hidden: units of the
    hidden-layer head (0: the linear head alone); hidden_epochs, hidden_weight_decay: its passes over the training
    split and its AdamW decay. The heads and unknown_threshold 0.65 (the highest mean recall whose precision of
    every label is at least 0.87) were chosen on random places 990-993, which no model trains on (R18)."""

    epochs: int = 200
    seed: int = 0
    weight_decay: float = 1e-2
    unknown_weight: float = 8.0
    val_fraction: float = 0.2
    unknown_threshold: float = 0.65
    batch: int = 32
    unknown_class: int | None = None  # index of the unknown class (train() sets it from the class list)
    flip: bool = True
    hidden: int = 512
    hidden_epochs: int = 20
    hidden_weight_decay: float = 1e-4

    def __post_init__(self):
        if self.epochs < 1 or self.batch < 1 or not 0.0 <= self.val_fraction < 1.0 or self.weight_decay < 0:
            raise ValueError(f"invalid training parameters: {self}")
        if self.hidden < 0 or self.hidden_epochs < 1 or self.hidden_weight_decay < 0:
            raise ValueError(f"invalid hidden-head parameters: {self}")
        if not 0.0 <= self.unknown_threshold < 1.0:
            raise ValueError(f"unknown_threshold must be in [0, 1), got {self.unknown_threshold}")


def _log(msg: str) -> None:
    logging.getLogger(__name__).info(msg)


def scan_imagefolder(root: str | Path) -> tuple[list[Path], np.ndarray, list[str]]:
    """(files, class index per file, class names) of an ImageFolder tree <root>/<class>/*.png; classes sorted, and
    the tree must hold an `unknown` class (the recogniser's reject class) and at least one other."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"no dataset folder {root}")
    classes = sorted(d.name for d in root.iterdir() if d.is_dir() and not d.name.startswith("."))
    files, labels = [], []
    for i, name in enumerate(classes):
        for f in sorted((root / name).iterdir()):
            if f.suffix.lower() in IMAGE_SUFFIXES and f.is_file():
                files.append(f)
                labels.append(i)
    if UNKNOWN not in classes:
        raise ValueError(f"{root}: the dataset needs an '{UNKNOWN}/' class folder")
    present = sorted({classes[i] for i in labels})
    if len(present) < 2 or present != classes:
        empty = sorted(set(classes) - set(present))
        raise ValueError(f"{root}: needs images in at least two classes; empty: {', '.join(empty) or 'none'}")
    return files, np.array(labels, dtype=np.int64), classes


def manifest_records(root: Path) -> list[dict]:
    """The records of root/manifest.json (`./apes dataset capture`), read once per version of the file (training
    asks for them three times); [] when there is none or it is not a list of records with a file name."""
    path = Path(root) / "manifest.json"
    try:
        stat = path.stat()
    except OSError:
        return []
    return _manifest_records(str(path), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=2)
def _manifest_records(path: str, _mtime_ns: int, _size: int) -> list[dict]:
    try:
        records = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return []
    ok = isinstance(records, list) and all(isinstance(m, dict) and isinstance(m.get("file"), str) for m in records)
    return records if ok else []


def without_objects(root: Path, files, labels: np.ndarray, classes: Sequence[str], excluded: set[str]):
    """(files, labels, classes) without the classes in excluded and without every crop whose object (the manifest's
    object_label) is one of them; ValueError when nothing of them is in the dataset or too little is left."""
    of_object = {m["file"]: m.get("object_label", "") for m in manifest_records(root)}
    missing = sorted(excluded - set(classes) - set(of_object.values()))
    if missing:
        raise ValueError(f"{root}: no crops of {', '.join(missing)} to leave out")
    keep = [
        i
        for i, f in enumerate(files)
        if classes[int(labels[i])] not in excluded and of_object.get(str(f.relative_to(root))) not in excluded
    ]
    kept_classes = [c for c in classes if c not in excluded]
    index = {c: k for k, c in enumerate(kept_classes)}
    new_labels = np.array([index[classes[int(labels[i])]] for i in keep], dtype=np.int64)
    if len(set(new_labels.tolist())) < 2:
        raise ValueError(f"{root}: fewer than two classes left without {', '.join(sorted(excluded))}")
    return [files[i] for i in keep], new_labels, kept_classes


def file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def dataset_hash(root: Path, files: Sequence[Path], digests: Sequence[str]) -> str:
    """sha256 over the relative paths and the contents of every image: any change to the data changes it."""
    h = hashlib.sha256()
    for f, d in zip(files, digests, strict=True):
        h.update(f"{f.relative_to(root).as_posix()}\0{d}\n".encode())
    return h.hexdigest()


def read_rgb(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot read the image {path}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def cached_features(
    backbone,
    root: Path,
    files: Sequence[Path],
    digests: Sequence[str],
    batch: int = 32,
    progress: Callable[[int, int], None] | None = None,
    flipped: bool = False,
) -> np.ndarray:
    """(n, F) backbone features of files (mirrored left to right with flipped), from the cache
    <root>/.features/<backbone>-<size>.npz where the file's content digest is there, computed (batched) and added to
    the cache otherwise."""
    digests = [d + (":flip" if flipped else "") for d in digests]
    cache = root / ".features" / f"{backbone.name}-{backbone.input_size}.npz"
    known: dict[str, np.ndarray] = {}
    if cache.is_file():
        try:
            with np.load(cache) as z:
                if z["features"].shape[1] == backbone.feature_size:
                    known = dict(zip(z["digests"].tolist(), z["features"], strict=True))
        except (OSError, ValueError, KeyError):
            known = {}  # a corrupt cache is only a cache: recompute
    todo = [i for i, d in enumerate(digests) if d not in known]
    for start in range(0, len(todo), batch):
        idx = todo[start : start + batch]
        images = [read_rgb(files[i]) for i in idx]
        feats = backbone.features([np.ascontiguousarray(im[:, ::-1]) for im in images] if flipped else images)
        for i, f in zip(idx, feats, strict=True):
            known[digests[i]] = np.asarray(f, dtype=np.float32)
        if progress is not None:
            progress(min(start + batch, len(todo)), len(todo))
    if todo:
        cache.parent.mkdir(exist_ok=True)
        keys = sorted(known)
        tmp = cache.with_name(f".{cache.name}.tmp.npz")
        np.savez(tmp, digests=np.array(keys), features=np.stack([known[k] for k in keys]))
        tmp.replace(cache)
    return np.stack([known[d] for d in digests]).astype(np.float32)


def object_groups(
    root: Path, files: Sequence[Path], labels: np.ndarray, classes: Sequence[str]
) -> tuple[np.ndarray, str]:
    """(the physical object of each crop, "objects") from the dataset's manifest.json (its scene and object_id, as
    `./apes dataset capture` writes them), or (each crop's class, "classes") where a crop has none: what the
    clustering threshold is calibrated on (calibrate_cluster_threshold)."""
    by_file = {}
    try:
        for m in manifest_records(root):
            if m.get("object_id", -1) is not None and int(m.get("object_id", -1)) >= 0:
                by_file[m["file"]] = f"{m.get('scene', '')}:{m['object_id']}"
    except (ValueError, TypeError):
        by_file = {}  # a manifest of another kind: the classes stand in for the objects
    names = [by_file.get(str(f.relative_to(root))) for f in files]
    if all(n is not None for n in names) and names:
        return np.array(names), "objects"
    return np.array([classes[int(k)] for k in labels]), "classes"


REHEARSAL_PER_CLASS = 40  # held-out features per class kept in the bundle for learning new classes
REHEARSAL_UNKNOWN = 160  # the unknown class is many things: more of it


def rehearsal_set(
    features: np.ndarray, labels: np.ndarray, held_out: np.ndarray, unknown: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """(features, class index) of up to REHEARSAL_PER_CLASS held-out crops per class (REHEARSAL_UNKNOWN of the
    unknown class), chosen with default_rng(seed): what object_recognition.learning keeps the old classes right
    with and validates them on, crops the bundle was not trained on."""
    rng = np.random.default_rng(seed)
    keep = []
    for c in np.unique(labels[held_out]):
        members = held_out[labels[held_out] == c]
        n = REHEARSAL_UNKNOWN if int(c) == unknown else REHEARSAL_PER_CLASS
        keep += sorted(rng.choice(members, min(n, len(members)), replace=False).tolist())
    idx = np.array(sorted(keep), dtype=np.int64)
    return features[idx].astype(np.float32), labels[idx].astype(np.int64)


MIN_SIZE_VIEWS = 5  # a class's typical view size needs at least this many views


def class_view_sizes(root: Path, files: Sequence[Path], labels: np.ndarray, classes: Sequence[str]) -> dict:
    """{class: median size_m (m) of its `cand` crops} from the dataset's manifest.json (`./apes dataset capture`
    writes size_m: apes_eval.dataset.view_size_m), for the classes other than unknown with MIN_SIZE_VIEWS views or
    more; {} where the manifest has no sizes. The place model drops nodes far smaller than their class's typical
    view (spm.scene_model, rule 7): a fragment of an object named as the whole."""
    sizes = {
        m["file"]: float(m["size_m"])
        for m in manifest_records(root)
        if m.get("source") == "cand" and isinstance(m.get("size_m"), (int, float))
    }
    views: dict[str, list[float]] = {}
    for f, k in zip(files, labels, strict=True):
        size = sizes.get(str(f.relative_to(root)))
        if size is not None and math.isfinite(size) and size > 0 and classes[int(k)] != UNKNOWN:
            views.setdefault(classes[int(k)], []).append(size)
    return {c: round(float(np.median(v)), 4) for c, v in sorted(views.items()) if len(v) >= MIN_SIZE_VIEWS}


def calibrate_cluster_threshold(features: np.ndarray, groups: np.ndarray) -> dict[str, float]:
    """The clustering threshold for this backbone's features (object_recognition.clustering): the chord distance
    to a centroid that best tells a view's own object's centroid from another object's, with the two
    distributions' medians and the balanced accuracy it reaches."""
    from object_recognition.clustering import calibrate_threshold, centroid_distances

    within, between = centroid_distances(features, groups)
    t = calibrate_threshold(within, between)
    accuracy = (np.mean(within <= t) + np.mean(between > t)) / 2.0
    return {
        "threshold": round(t, 4),
        "within_median": round(float(np.median(within)), 4),
        "between_median": round(float(np.median(between)), 4),
        "balanced_accuracy": round(float(accuracy), 4),
    }


def stratified_split(labels: np.ndarray, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (train, val): from each class round(val_fraction * n) crops (at least one when it has two or more)."""
    rng = np.random.default_rng(seed)
    train, val = [], []
    for c in np.unique(labels):
        idx = np.flatnonzero(labels == c)
        idx = idx[rng.permutation(len(idx))]
        k = int(round(val_fraction * len(idx)))
        k = max(k, 1) if val_fraction > 0 and len(idx) >= 2 else k
        val.extend(idx[:k].tolist())
        train.extend(idx[k:].tolist())
    return np.sort(np.array(train, dtype=np.int64)), np.sort(np.array(val, dtype=np.int64))


def class_weights(y: np.ndarray, n_classes: int, params: TrainParams) -> np.ndarray:
    """(n_classes,) float32 loss weights: inverse class frequency (0 for an absent class), the unknown class's
    times params.unknown_weight (module docstring); both heads train with them."""
    counts = np.bincount(y, minlength=n_classes).astype(np.float32)
    cw = np.where(counts > 0, len(y) / (n_classes * np.maximum(counts, 1)), 0.0).astype(np.float32)
    if params.unknown_class is not None:
        cw[params.unknown_class] *= params.unknown_weight
    return cw


def fit_linear(x: np.ndarray, y: np.ndarray, n_classes: int, params: TrainParams) -> tuple[np.ndarray, ...]:
    """(weight, bias, feature_mean, feature_scale) of the logistic regression of the module docstring."""
    torch.manual_seed(params.seed)
    mean = x.mean(axis=0)
    scale = x.std(axis=0) + 1e-6
    xs = torch.from_numpy(((x - mean) / scale).astype(np.float32))
    yt = torch.from_numpy(y)
    cw = class_weights(y, n_classes, params)
    loss_fn = torch.nn.CrossEntropyLoss(weight=torch.from_numpy(cw))
    lin = torch.nn.Linear(x.shape[1], n_classes)
    torch.nn.init.zeros_(lin.weight)
    torch.nn.init.zeros_(lin.bias)
    opt = torch.optim.LBFGS(
        lin.parameters(),
        lr=1.0,
        max_iter=params.epochs,
        history_size=20,
        line_search_fn="strong_wolfe",
        tolerance_grad=1e-9,
        tolerance_change=1e-12,
    )

    def closure():
        opt.zero_grad()
        loss = loss_fn(lin(xs), yt) + params.weight_decay * lin.weight.pow(2).sum()
        loss.backward()
        return loss

    opt.step(closure)
    w = lin.weight.detach().numpy().copy()
    b = lin.bias.detach().numpy().copy()
    return w, b, mean.astype(np.float32), scale.astype(np.float32)


HIDDEN_BATCH = 512
INPUT_DROPOUT, HIDDEN_DROPOUT = 0.2, 0.3
HIDDEN_LR = 2e-3  # the one-cycle schedule's peak
MIN_HIDDEN_STEPS = 400  # at least this many optimiser steps, however small the dataset


def fit_hidden(
    x: np.ndarray, y: np.ndarray, n_classes: int, params: TrainParams, mean: np.ndarray, scale: np.ndarray
) -> tuple[np.ndarray, ...]:
    """(W1, b1, W2, b2) of the hidden-layer head (module docstring) on features standardised by mean and scale."""
    torch.manual_seed(params.seed)
    xs = torch.from_numpy(((x - mean) / scale).astype(np.float32))
    yt = torch.from_numpy(y)
    cw = class_weights(y, n_classes, params)
    first, last = torch.nn.Linear(x.shape[1], params.hidden), torch.nn.Linear(params.hidden, n_classes)
    net = torch.nn.Sequential(
        torch.nn.Dropout(INPUT_DROPOUT), first, torch.nn.ReLU(), torch.nn.Dropout(HIDDEN_DROPOUT), last
    )
    opt = torch.optim.AdamW(net.parameters(), lr=HIDDEN_LR / 2, weight_decay=params.hidden_weight_decay)
    per_epoch = (len(y) + HIDDEN_BATCH - 1) // HIDDEN_BATCH
    epochs = max(params.hidden_epochs, -(-MIN_HIDDEN_STEPS // per_epoch))  # a small dataset gets more passes
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=HIDDEN_LR, total_steps=epochs * per_epoch)
    loss_fn = torch.nn.CrossEntropyLoss(weight=torch.from_numpy(cw))
    order = torch.Generator().manual_seed(params.seed)
    net.train()
    for _ in range(epochs):
        perm = torch.randperm(len(y), generator=order)
        for k in range(0, len(y), HIDDEN_BATCH):
            idx = perm[k : k + HIDDEN_BATCH]
            opt.zero_grad()
            loss_fn(net(xs[idx]), yt[idx]).backward()
            opt.step()
            sched.step()
    return tuple(t.detach().numpy().copy() for t in (first.weight, first.bias, last.weight, last.bias))


def predict(bundle: ModelBundle, features: np.ndarray, threshold: float | None = None) -> tuple[np.ndarray, ...]:
    """(class index, probability, distribution) per row; below the threshold the index is the unknown class's."""
    probs = bundle.probabilities(features)
    return bundle.decide(probs, threshold), probs.max(axis=1), probs


def per_class_figures(truth: np.ndarray, pred: np.ndarray, labels: Sequence[str]) -> dict[str, Any]:
    """Confusion matrix (rows truth, columns prediction), per-class precision and recall, and accuracy.
    mean_recall averages over the classes that occur in truth; mean_precision over those of them that were
    predicted at least once (a class never predicted has no precision; `unnamed` lists them, and their recall of 0
    is in mean_recall)."""
    n = len(labels)
    conf = np.zeros((n, n), dtype=np.int64)
    np.add.at(conf, (truth, pred), 1)
    out: dict[str, Any] = {"per_class": {}, "confusion": conf.tolist(), "labels": list(labels)}
    precisions, recalls, unnamed = [], [], []
    for i, name in enumerate(labels):
        tp, npred, ntrue = int(conf[i, i]), int(conf[:, i].sum()), int(conf[i].sum())
        p = tp / npred if npred else None
        r = tp / ntrue if ntrue else 0.0
        out["per_class"][name] = {"precision": p, "recall": r, "support": ntrue, "predicted": npred}
        if ntrue:
            recalls.append(r)
            if p is None:
                unnamed.append(name)
            else:
                precisions.append(p)
    out["unnamed"] = unnamed
    out["mean_precision"] = float(np.mean(precisions)) if precisions else 0.0
    out["mean_recall"] = float(np.mean(recalls)) if recalls else 0.0
    out["accuracy"] = float(np.trace(conf) / conf.sum()) if conf.sum() else 0.0
    return out


def confusion_png(confusion, labels: Sequence[str], cell: int = 28) -> np.ndarray:
    """An RGB image of a confusion matrix: rows truth ("k name" on the left), columns prediction (k on top); each
    row shaded by its share (the diagonal green, the rest red), the counts written in."""
    conf = np.asarray(confusion, dtype=float)
    n = len(labels)
    font, ink = cv2.FONT_HERSHEY_PLAIN, (0, 0, 0)
    left = 12 + 8 * max((len(f"{k} {s}") for k, s in enumerate(labels)), default=1)
    top = 24
    img = np.full((top + n * cell + 4, left + n * cell + 4, 3), 255, np.uint8)
    share = conf / np.maximum(conf.sum(axis=1, keepdims=True), 1)
    for i in range(n):
        y0 = top + i * cell
        cv2.putText(img, f"{i} {labels[i]}", (4, y0 + cell - 9), font, 0.9, ink, 1, cv2.LINE_AA)
        cv2.putText(img, str(i), (left + i * cell + 4, top - 6), font, 0.9, ink, 1, cv2.LINE_AA)
        for j in range(n):
            x0 = left + j * cell
            fade = int(255 - 200 * share[i, j])
            img[y0 : y0 + cell - 1, x0 : x0 + cell - 1] = (fade, 255, fade) if i == j else (255, fade, fade)
            if conf[i, j]:
                cv2.putText(img, str(int(conf[i, j])), (x0 + 2, y0 + cell - 9), font, 0.8, ink, 1, cv2.LINE_AA)
    return img


def _progress_bar(what: str) -> Callable[[int, int], None]:
    t0 = time.perf_counter()

    shown = [-1]

    def show(done: int, total: int) -> None:
        step = int(20 * done / max(1, total))
        if step == shown[0] and done < total:
            return  # every 5 %: a log file gets a line, not thousands
        shown[0] = step
        bar = "#" * int(30 * done / max(1, total))
        rate = done / max(1e-9, time.perf_counter() - t0)
        _log(f"[train] {what} [{bar:<30}] {done}/{total} ({rate:.0f}/s)")

    return show


def train(
    data_dir: str | Path,
    out_dir: str | Path,
    backbone,
    params: TrainParams | None = None,
    command: str = "",
    crop_margin: float | None = None,
    progress: bool = False,
    exclude_objects: Sequence[str] = (),
) -> dict[str, Any]:
    """Train a bundle on the ImageFolder tree data_dir with the (loaded) backbone and write it to out_dir with
    confusion.png and report.json beside its files. Returns the report (validation figures, sizes, times).
    exclude_objects: labels whose objects the bundle must never have seen (./apes eval learning): their classes
    and every crop of their objects (the manifest's object_label, parts and unknown crops of them included) are
    left out."""
    from object_recognition.crops import CONTEXT_MARGIN

    params = params or TrainParams()
    root = Path(data_dir)
    t0 = time.perf_counter()
    files, labels, classes = scan_imagefolder(root)
    if exclude_objects:
        files, labels, classes = without_objects(root, files, labels, classes, set(exclude_objects))
    digests = [file_digest(f) for f in files]
    if progress:
        _log(f"[train] {len(files)} images in {len(classes)} classes under {root}")
    feats = cached_features(
        backbone, root, files, digests, params.batch, _progress_bar("features") if progress else None
    )
    tr, va = stratified_split(labels, params.val_fraction, params.seed)
    x, y = feats[tr], labels[tr]
    if params.flip:
        show = _progress_bar("mirrored") if progress else None
        sub = [files[i] for i in tr], [digests[i] for i in tr]
        mirrored = cached_features(backbone, root, *sub, params.batch, show, flipped=True)
        x, y = np.concatenate([x, mirrored]), np.concatenate([y, y])
    t_feat = time.perf_counter() - t0
    fit_params = replace(params, unknown_class=classes.index(UNKNOWN))
    w, b, mean, scale = fit_linear(x, y, len(classes), fit_params)
    hidden = fit_hidden(x, y, len(classes), fit_params, mean, scale) if params.hidden else None
    known = [i for i in tr if classes[int(labels[i])] != UNKNOWN]  # the unknown class is many objects
    groups, grouped_by = object_groups(root, [files[i] for i in known], labels[known], classes)
    calibration = calibrate_cluster_threshold(feats[known], groups) if len(set(groups)) > 1 else None
    meta = {
        "backbone": backbone.name,
        "input_size": int(backbone.input_size),
        "normalisation": getattr(backbone, "normalisation", {}),
        "crop_margin": CONTEXT_MARGIN if crop_margin is None else float(crop_margin),
        "unknown_label": UNKNOWN,
        "unknown_threshold": params.unknown_threshold,
        "cluster_threshold": None if calibration is None else calibration["threshold"],
        "cluster_calibration": None if calibration is None else {**calibration, "groups": grouped_by},
        "class_sizes_m": class_view_sizes(root, files, labels, classes),
        "training": {
            "command": command,
            "seed": params.seed,
            "epochs": params.epochs,
            "weight_decay": params.weight_decay,
            "unknown_weight": params.unknown_weight,
            "val_fraction": params.val_fraction,
            "flip": params.flip,
            "hidden": params.hidden,
            "hidden_epochs": params.hidden_epochs,
            "hidden_weight_decay": params.hidden_weight_decay,
            "dataset_hash": dataset_hash(root, files, digests),
            "excluded_objects": sorted(exclude_objects),
            "train_crops": int(len(tr)),
            "val_crops": int(len(va)),
        },
    }
    rehearsal = rehearsal_set(feats, labels, va, classes.index(UNKNOWN), params.seed) if len(va) else None
    bundle = ModelBundle(list(classes), w, b, mean, scale, meta, hidden, rehearsal)
    train_fig = per_class_figures(labels[tr], predict(bundle, feats[tr])[0], classes)
    val_fig = per_class_figures(labels[va], predict(bundle, feats[va])[0], classes) if len(va) else None
    bundle.meta["training"]["train_accuracy"] = train_fig["accuracy"]
    if val_fig is not None:
        bundle.meta["training"].update(val_accuracy=val_fig["accuracy"], val_mean_precision=val_fig["mean_precision"])
    out = save_bundle(bundle, out_dir)
    report = {
        "bundle": str(out),
        "classes": len(classes),
        "images": len(files),
        "train_crops": int(len(tr)),
        "val_crops": int(len(va)),
        "feature_s": t_feat,
        "train_s": time.perf_counter() - t0,
        "train_accuracy": train_fig["accuracy"],
        "validation": val_fig,
        "dataset_hash": meta["training"]["dataset_hash"],
    }
    shown = val_fig or train_fig
    ok, png = cv2.imencode(".png", cv2.cvtColor(confusion_png(shown["confusion"], classes), cv2.COLOR_RGB2BGR))
    if ok:
        write_atomic(out / "confusion.png", png.tobytes())
    write_atomic(out / "report.json", json.dumps(report, indent=1) + "\n")
    if progress:
        for name, f in shown["per_class"].items():
            p = "  -  " if f["precision"] is None else f"{f['precision']:.2f}"
            _log(f"[train] {name:>12}: precision {p} recall {f['recall']:.2f} (n={f['support']})")
        _log(
            f"[train] validation accuracy {shown['accuracy']:.3f}, mean precision {shown['mean_precision']:.3f}; "
            f"bundle {out} ({report['train_s']:.0f} s)"
        )
    return report
