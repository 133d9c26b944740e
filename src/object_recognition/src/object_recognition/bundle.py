"""Model bundles (docs/design.md, "Storage"): a folder with the classifier's tensors (classifier.pt: the linear
head's, and the hidden-layer head's when the bundle has one),
labels.txt (one class per line, `unknown` among them) and meta.json (backbone, input size, normalisation, feature
size, crop, unknown threshold, clustering threshold, each class's typical view size, training command, seed,
dataset hash, validation figures), and optionally rehearsal.npz: backbone features of held-out crops of each class
(float16, with their class names), what learning a new class keeps the old ones right with
(object_recognition.learning).

Loading reads tensors only (torch.load(weights_only=True)) and checks every part against the others before anything
is used: a missing, truncated or corrupt file, a class count that differs between the files, or a feature size that
the backbone does not produce is a BundleError with one line naming the problem. Saving writes a new folder beside
the target and renames it into place, so a bundle is never half-written and an existing one is replaced whole.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import softmax

DEFAULT_BUNDLE = Path(__file__).resolve().parents[2] / "models" / "default"  # the shipped model
FORMAT = "apes-recognition-bundle"
VERSION = 2  # 2: an optional hidden-layer head beside the linear one
READS = (1, 2)
FILES = ("classifier.pt", "labels.txt", "meta.json")
TENSORS = ("weight", "bias", "feature_mean", "feature_scale")
HIDDEN_TENSORS = ("hidden_weight", "hidden_bias", "hidden_out_weight", "hidden_out_bias")
REHEARSAL = "rehearsal.npz"


class BundleError(ValueError):
    """A model bundle that cannot be used (missing, corrupt, inconsistent)."""


@dataclass
class ModelBundle:
    """A classifier over standardised backbone features x = (f - mean) / scale: the linear head
    p = softmax(W x + b) or, with a hidden-layer head, the mean of the two heads' distributions
    p = (softmax(W x + b) + softmax(W2 relu(W1 x + b1) + b2)) / 2.

    labels: class names (C); weight (C, F), bias (C), feature_mean and feature_scale (F) float32; hidden: None or
    the hidden head's (W1 (H, F), b1 (H), W2 (C, H), b2 (C)); meta: the manifest (backbone, input_size, crop_margin,
    unknown_label, unknown_threshold, training, ...); rehearsal: None or (features (n, F) float32, class index (n,))
    of held-out crops, for learning (object_recognition.learning)."""

    labels: list[str]
    weight: np.ndarray
    bias: np.ndarray
    feature_mean: np.ndarray
    feature_scale: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    hidden: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    rehearsal: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self):
        c, f = np.shape(self.weight) if np.ndim(self.weight) == 2 else (None, None)
        if c is None:
            raise BundleError(f"classifier weight must be 2-D, got shape {np.shape(self.weight)}")
        if len(self.labels) != c:
            raise BundleError(f"{len(self.labels)} labels but the classifier has {c} classes")
        if len(set(self.labels)) != len(self.labels) or not all(self.labels):
            raise BundleError("labels must be distinct and non-empty")
        for name, want in (("bias", (c,)), ("feature_mean", (f,)), ("feature_scale", (f,))):
            if np.shape(getattr(self, name)) != want:
                raise BundleError(f"{name} has shape {np.shape(getattr(self, name))}, expected {want}")
        for name in TENSORS:
            arr = np.asarray(getattr(self, name), dtype=np.float32)
            if not np.all(np.isfinite(arr)):
                raise BundleError(f"{name} holds non-finite values")
            setattr(self, name, arr)
        if np.any(self.feature_scale <= 0):
            raise BundleError("feature_scale must be > 0")
        if self.hidden is not None:
            if len(self.hidden) != 4 or np.ndim(self.hidden[0]) != 2:
                raise BundleError("the hidden head must be (W1 (H, F), b1 (H), W2 (C, H), b2 (C))")
            h = np.shape(self.hidden[0])[0]
            shapes = ((h, f), (h,), (c, h), (c,))
            for name, arr, want in zip(HIDDEN_TENSORS, self.hidden, shapes, strict=True):
                if np.shape(arr) != want:
                    raise BundleError(f"{name} has shape {np.shape(arr)}, expected {want}")
                if not np.all(np.isfinite(arr)):
                    raise BundleError(f"{name} holds non-finite values")
            self.hidden = tuple(np.asarray(a, dtype=np.float32) for a in self.hidden)
        if self.rehearsal is not None:
            feats, idx = np.asarray(self.rehearsal[0], dtype=np.float32), np.asarray(self.rehearsal[1])
            if feats.ndim != 2 or feats.shape[1] != f or idx.shape != (len(feats),) or not np.all(np.isfinite(feats)):
                raise BundleError(f"rehearsal must be finite (n, {f}) features and n class indices")
            if idx.dtype.kind not in "iu" or (len(idx) and not (0 <= idx.min() and idx.max() < c)):
                raise BundleError(f"rehearsal class indices must lie in 0..{c - 1}")
            self.rehearsal = (feats, idx.astype(np.int64))
        unknown = self.meta.get("unknown_label", "unknown")
        if unknown not in self.labels:
            raise BundleError(f"the classes do not include the unknown class '{unknown}'")

    @property
    def feature_size(self) -> int:
        return int(self.weight.shape[1])

    @property
    def backbone(self) -> str:
        return str(self.meta.get("backbone", ""))

    @property
    def unknown_label(self) -> str:
        return str(self.meta.get("unknown_label", "unknown"))

    def decide(self, probabilities: np.ndarray, threshold: float | None = None) -> np.ndarray:
        """The class index of each row of (n, C) probabilities: the most probable class, or the unknown class when
        its probability is below threshold (None: the bundle's unknown_threshold)."""
        t = float(self.meta.get("unknown_threshold", 0.0)) if threshold is None else float(threshold)
        best = np.asarray(probabilities).argmax(axis=1)
        top = np.asarray(probabilities)[np.arange(len(best)), best]
        return np.where(top < t, self.labels.index(self.unknown_label), best)

    def probabilities(self, features: np.ndarray) -> np.ndarray:
        """(n, C) class probabilities of (n, F) backbone features (the class docstring)."""
        x = (np.asarray(features, dtype=np.float32) - self.feature_mean) / self.feature_scale
        p = softmax(x @ self.weight.T + self.bias, axis=1)
        if self.hidden is None:
            return p
        w1, b1, w2, b2 = self.hidden
        return 0.5 * (p + softmax(np.maximum(x @ w1.T + b1, 0.0) @ w2.T + b2, axis=1))


def save_bundle(bundle: ModelBundle, out_dir: str | Path) -> Path:
    """Write the bundle as the folder out_dir, replacing one that is there, atomically (see the module docstring)."""
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        mask = os.umask(0)
        os.umask(mask)
        tmp.chmod(0o777 & ~mask)  # mkdtemp makes 0700: give the folder the mode mkdir would
        tensors = {k: np.ascontiguousarray(getattr(bundle, k)) for k in TENSORS}
        if bundle.hidden is not None:
            tensors.update(zip(HIDDEN_TENSORS, (np.ascontiguousarray(a) for a in bundle.hidden), strict=True))
        import torch  # here, not at the top: read_class_sizes serves the spm node without torch

        torch.save({k: torch.from_numpy(v) for k, v in tensors.items()}, tmp / FILES[0])
        (tmp / "labels.txt").write_text("".join(f"{label}\n" for label in bundle.labels))
        if bundle.rehearsal is not None:
            feats, idx = bundle.rehearsal
            names = np.array([bundle.labels[int(k)] for k in idx], dtype=str)
            np.savez(tmp / REHEARSAL, features=feats.astype(np.float16), labels=names)
        meta = dict(bundle.meta, format=FORMAT, version=VERSION, classes=len(bundle.labels))
        meta["feature_size"] = bundle.feature_size
        (tmp / "meta.json").write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
        old = None
        if out.exists():
            old = out.with_name(f".{out.name}.old.{os.getpid()}")
            out.rename(old)
        tmp.rename(out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def class_sizes(meta: dict, source: str = "meta.json") -> dict[str, float]:
    """The bundle's typical view size of each class, m (meta's class_sizes_m, written by training: the place
    model's rule 7); {} when the bundle has none; BundleError when it is not {class: positive number}."""
    sizes = meta.get("class_sizes_m") or {}
    if not isinstance(sizes, dict) or not all(
        isinstance(k, str) and isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v > 0
        for k, v in sizes.items()
    ):
        raise BundleError(f"{source}: class_sizes_m must map class names to sizes > 0 m")
    return {k: float(v) for k, v in sizes.items()}


def read_class_sizes(path: str | Path) -> dict[str, float]:
    """class_sizes of the bundle in folder path from its meta.json alone (no tensors: the spm node reads it);
    BundleError when meta.json is missing, unreadable or not a bundle's."""
    meta_file = Path(path) / "meta.json"
    try:
        meta = json.loads(meta_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise BundleError(f"{meta_file}: cannot be read ({' '.join(str(err).split())})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise BundleError(f"{meta_file}: not an APES recognition bundle's")
    return class_sizes(meta, str(meta_file))


def _load_rehearsal(path: Path, labels: list[str]) -> tuple[np.ndarray, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as z:
            feats, names = z["features"], z["labels"]
    except Exception as err:  # truncated or not an npz: numpy and zipfile raise many kinds
        raise BundleError(f"{path}: cannot be read ({type(err).__name__}: {' '.join(str(err).split())})") from None
    if feats.dtype.kind != "f" or names.dtype.kind != "U" or feats.ndim != 2 or names.shape != (len(feats),):
        raise BundleError(
            f"{path}: expected (n, F) float features and n class names, got {feats.dtype} {feats.shape} and "
            f"{names.dtype} {names.shape}"
        )
    feats = feats.astype(np.float32)
    unknown = sorted(set(names.tolist()) - set(labels))
    if unknown:
        raise BundleError(f"{path}: names classes the bundle does not have: {', '.join(unknown[:5])}")
    index = {label: k for k, label in enumerate(labels)}
    return feats, np.array([index[n] for n in names.tolist()], dtype=np.int64)


def _check_meta(meta: dict, where: Path) -> None:
    """What the recogniser reads from meta.json is there and of its kind (BundleError naming the key)."""
    if not isinstance(meta.get("backbone"), str) or not meta["backbone"]:
        raise BundleError(f"{where}: backbone must name the backbone, got {meta.get('backbone')!r}")
    size = meta.get("input_size")
    if isinstance(size, bool) or not isinstance(size, int) or not 16 <= size <= 4096:
        raise BundleError(f"{where}: input_size must be the network's input in pixels (16-4096), got {size!r}")
    for key, lo, hi in (("unknown_threshold", 0.0, 1.0), ("crop_margin", 0.0, 10.0)):
        value = meta.get(key, lo)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
            raise BundleError(f"{where}: {key} must be a number in [{lo:g}, {hi:g}], got {value!r}")
    if not isinstance(meta.get("unknown_label", "unknown"), str):
        raise BundleError(f"{where}: unknown_label must be a class name, got {meta.get('unknown_label')!r}")


def load_bundle(path: str | Path) -> ModelBundle:
    """The bundle in folder path, checked (BundleError otherwise)."""
    root = Path(path)
    if not root.is_dir():
        raise BundleError(f"no model bundle at {root} (not a folder)")
    missing = [f for f in FILES if not (root / f).is_file()]
    if missing:
        raise BundleError(f"model bundle {root} lacks {', '.join(missing)}")
    try:
        meta = json.loads((root / "meta.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise BundleError(f"{root / 'meta.json'}: not valid JSON ({err})") from None
    if not isinstance(meta, dict):
        raise BundleError(f"{root / 'meta.json'}: not an APES recognition bundle (a JSON {type(meta).__name__})")
    if meta.get("format") != FORMAT:
        raise BundleError(f"{root / 'meta.json'}: not an APES recognition bundle (format {meta.get('format')!r})")
    _check_meta(meta, root / "meta.json")
    if meta.get("version") not in READS:
        raise BundleError(f"{root}: bundle version {meta.get('version')!r}, this software reads {list(READS)}")
    try:
        labels = [line.strip() for line in (root / "labels.txt").read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as err:
        raise BundleError(f"{root / 'labels.txt'}: unreadable ({err})") from None
    if meta.get("classes") != len(labels):
        raise BundleError(f"{root}: meta.json says {meta.get('classes')} classes, labels.txt has {len(labels)}")
    import torch

    try:
        tensors = torch.load(root / FILES[0], map_location="cpu", weights_only=True)
    except Exception as err:  # truncated, corrupt, or not a tensor file: torch raises many kinds
        first = str(err).strip().splitlines()[0] if str(err).strip() else ""
        raise BundleError(f"{root / FILES[0]}: cannot be read as tensors ({type(err).__name__}: {first})") from None
    if not isinstance(tensors, dict) or set(tensors) not in (set(TENSORS), set(TENSORS) | set(HIDDEN_TENSORS)):
        got = sorted(tensors) if isinstance(tensors, dict) else type(tensors).__name__
        raise BundleError(
            f"{root / FILES[0]}: expected the tensors {list(TENSORS)} (and {list(HIDDEN_TENSORS)} or none), got {got}"
        )
    if not all(isinstance(t, torch.Tensor) for t in tensors.values()):
        raise BundleError(f"{root / FILES[0]}: holds something that is not a tensor")
    for k, t in tensors.items():  # numpy() fails on bfloat16 and sparse tensors; ints, bools, complex are no weights
        if t.layout != torch.strided or not t.is_floating_point():
            raise BundleError(f"{root / FILES[0]}: {k} is a {t.dtype} {t.layout} tensor, not dense floating point")
    # float32 here, as ModelBundle keeps them: numpy has no bfloat16
    arrays = {k: tensors[k].detach().cpu().float().numpy() for k in TENSORS}
    hidden = None
    if HIDDEN_TENSORS[0] in tensors:
        hidden = tuple(tensors[k].detach().cpu().float().numpy() for k in HIDDEN_TENSORS)
    class_sizes(meta, str(root / "meta.json"))
    rehearsal = _load_rehearsal(root / REHEARSAL, labels) if (root / REHEARSAL).exists() else None
    try:
        bundle = ModelBundle(labels, meta=meta, hidden=hidden, rehearsal=rehearsal, **arrays)
    except BundleError as err:  # the parts do not fit together: say which bundle
        raise BundleError(f"{root}: {err}") from None
    if meta.get("feature_size") != bundle.feature_size:
        raise BundleError(
            f"{root}: meta.json says feature size {meta.get('feature_size')}, the classifier has {bundle.feature_size}"
        )
    return bundle
