"""From a complete cluster of unknown candidates to a new class of the recogniser (thesis 4.1.2), validated before
it may serve.

The thesis trains the classifier again on the old classes and the new one. Here the old classes' rows of both heads
stay exactly as they are, and the new class adds one row to each: to the linear head on the standardised features,
and to the hidden head's output layer on its hidden activations (the hidden layer itself frozen). The two rows are
fitted by softmax cross-entropy over all classes with everything else fixed, on the cluster's features (the new
class) and on the bundle's rehearsal features of the old classes (held-out crops of its training, which must keep
their labels), classes weighted as `./apes train` weights them. So an old class's decision changes only where the
new class now wins, the fit takes seconds on two cores whatever the size of the original training set, and no
training crop has to travel with the bundle (its rehearsal set: 40 features per class, 160 of `unknown`).

Validation: the rehearsal set and the cluster are each split (held_out_fraction, seeded); the rows are fitted on the
first parts. On the held-out old crops the new bundle's accuracy may fall below the old bundle's by at most
max_old_drop, and on the held-out members of the cluster its recall of the new class must reach min_new_recall;
otherwise the bundle is refused (kept aside by the caller, never swapped in). The new bundle's rehearsal set is the
old one and up to 40 of the new class's features, so the next class learned keeps this one too.

Names: a learned class is `new_object_<n>` (the smallest n not in use) until the user renames it
(:func:`rename_class`).
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from object_recognition.bundle import BundleError, ModelBundle, load_bundle, save_bundle
from object_recognition.training import REHEARSAL_PER_CLASS, TrainParams, class_weights

NEW_CLASS = re.compile(r"^new_object_(\d+)$")
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")  # a class name is also a dataset folder name


@dataclass(frozen=True)
class LearningParams:
    """held_out_fraction: share of the cluster and of each old class's rehearsal crops kept for validation;
    max_old_drop: how far the old classes' held-out accuracy may fall; min_new_recall: the held-out members of the
    cluster the new bundle must name as the new class; seed: the splits'; train: the weights of the classes, the
    L2 penalty and the iterations, as `./apes train` (TrainParams)."""

    held_out_fraction: float = 0.25
    max_old_drop: float = 0.02
    min_new_recall: float = 0.5
    seed: int = 0
    train: TrainParams = field(default_factory=TrainParams)

    def __post_init__(self):
        if not 0.0 < self.held_out_fraction < 1.0:
            raise ValueError(f"held_out_fraction must be in (0, 1), got {self.held_out_fraction}")
        if not 0.0 <= self.max_old_drop <= 1.0 or not 0.0 <= self.min_new_recall <= 1.0:
            raise ValueError(f"max_old_drop and min_new_recall are shares in [0, 1]: {self}")


@dataclass
class LearnedClass:
    """What learn_class gives: the new bundle (with the class), whether it passed validation, and the figures."""

    bundle: ModelBundle
    accepted: bool
    report: dict[str, Any]


def _rad_per_px(area_px, solid_angle) -> float:
    """The image scale at a candidate, rad per pixel: sqrt(solid_angle / area_px) (no camera model needed); NaN when
    the area or solid angle is unknown."""
    if not (area_px > 0 and solid_angle > 0 and np.isfinite(solid_angle)):
        return float("nan")
    return float(np.sqrt(solid_angle / area_px))


def candidate_size_m(width_px, height_px, area_px, solid_angle, range_m) -> float:
    """A candidate's metric size: its range times 2 tan of its larger angular half-extent, the image scale at the
    candidate being sqrt(solid_angle / area_px) rad per pixel (as spm.scene_model.candidate_extents); NaN when the
    range, area or solid angle is unknown. What the learner keeps walls and floors out with."""
    scale = _rad_per_px(area_px, solid_angle)
    if not (np.isfinite(scale) and np.isfinite(range_m) and range_m > 0):
        return float("nan")
    half = 0.5 * max(width_px, height_px) * scale
    return float(range_m * 2.0 * np.tan(min(half, 1.5)))


def angular_half_height(height_px, area_px, solid_angle) -> float:
    """A candidate's angular half-height, rad (its bbox height at the image scale of _rad_per_px); NaN unknown."""
    return float(0.5 * height_px * _rad_per_px(area_px, solid_angle))


def too_large(size_m: float, max_size_m: float) -> bool:
    """The learner's size rule: a candidate larger than max_size_m is a wall or a floor, not an object, and is not
    stored; a candidate without a size is kept, and max_size_m 0 keeps every one."""
    return bool(max_size_m and np.isfinite(size_m) and size_m > max_size_m)


def unsure(unknown_probability: float, min_unknown_probability: float) -> bool:
    """The learner's second rule: a candidate the model calls unknown with less than min_unknown_probability for its
    unknown class is not stored. It is unknown because the model hesitates between known classes (most often a
    part or an odd view of a known object), not because it looks like nothing the model knows, so it would spoil a
    new class or learn a known one again; 0 keeps every one. (For a candidate labelled unknown the recogniser's
    probability is the unknown class's: object_recognition.recognizer.)"""
    return bool(unknown_probability < min_unknown_probability)


def height_above_floor_m(range_m: float, tilt: float, head_height_m: float) -> float:
    """Height above the floor of a candidate's point, its range along its viewing direction (tilt: elevation, rad,
    from the head's centre, head_height_m above the floor); NaN without a range."""
    if not (np.isfinite(range_m) and range_m > 0 and np.isfinite(tilt) and np.isfinite(head_height_m)):
        return float("nan")
    return float(head_height_m + range_m * np.sin(tilt))


def lower_edge_height_m(range_m: float, tilt: float, half_height: float, head_height_m: float) -> float:
    """Height above the floor of a candidate's lower edge put upright at its range: the point at range_m along the
    direction half_height (rad) below its centre's tilt. An object standing on the floor, or on something, has it at
    or above the floor; a patch of the floor, which recedes from the camera, has it below (the lower rays meet the
    floor nearer than the range). NaN without a range or a half-height."""
    if not (np.isfinite(half_height) and half_height >= 0):
        return float("nan")
    return height_above_floor_m(range_m, tilt - half_height, head_height_m)


def on_floor(
    height_m: float, min_height_m: float, lower_edge_m: float = float("nan"), max_below_floor_m: float = 0.0
) -> bool:
    """The learner's floor rule: a candidate whose point lies less than min_height_m above the floor
    (height_above_floor_m), or whose lower edge put upright at its range lies more than max_below_floor_m below it
    (lower_edge_height_m), is a patch of the floor, or of floor and an object's foot together, not an object. A
    measure that is NaN keeps the candidate, and a bound of 0 is off."""
    low = bool(min_height_m and np.isfinite(height_m) and height_m < min_height_m)
    receding = bool(max_below_floor_m and np.isfinite(lower_edge_m) and lower_edge_m < -max_below_floor_m)
    return low or receding


def left_out(
    size_m: float,
    unknown_probability: float,
    max_size_m: float,
    min_unknown_probability: float,
    height_m: float = float("nan"),
    min_height_m: float = 0.0,
    lower_edge_m: float = float("nan"),
    max_below_floor_m: float = 0.0,
) -> str | None:
    """Why the learner does not store an unknown candidate: "too_large" (too_large), "on_floor" (on_floor, height_m
    from height_above_floor_m, lower_edge_m from lower_edge_height_m), "unsure" (unsure), or None when it stores it.
    The one rule of the learner node, a bag's clustering and the evaluation."""
    if too_large(size_m, max_size_m):
        return "too_large"
    if on_floor(height_m, min_height_m, lower_edge_m, max_below_floor_m):
        return "on_floor"
    if unsure(unknown_probability, min_unknown_probability):
        return "unsure"
    return None


@dataclass(frozen=True)
class StorageRules:
    """The learner's rules for which unknown candidates it stores (left_out; LearnerNodeParams documents each):
    max_size_m, min_unknown_probability, min_height_m, max_below_floor_m; 0 turns a rule off. The defaults are the
    node's (LearnerNodeParams.storage_rules). ValueError (one line) for a bound that is negative or not finite."""

    max_size_m: float
    min_unknown_probability: float
    min_height_m: float
    max_below_floor_m: float

    def __post_init__(self):
        for name in ("max_size_m", "min_height_m", "max_below_floor_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0 (0: off), got {value}")
        if not 0.0 <= self.min_unknown_probability <= 1.0:
            raise ValueError(f"min_unknown_probability is a probability in [0, 1], got {self.min_unknown_probability}")

    def why(
        self, width_px, height_px, area_px, solid_angle, range_m, tilt, unknown_probability, head_height_m
    ) -> str | None:
        """left_out of one candidate from what ObjectCandidate gives (bbox size px, area px, solid angle sr, range
        m, tilt rad), its unknown class's probability and the head's height above the floor (m)."""
        return left_out(
            candidate_size_m(width_px, height_px, area_px, solid_angle, range_m),
            unknown_probability,
            self.max_size_m,
            self.min_unknown_probability,
            height_above_floor_m(range_m, tilt, head_height_m),
            self.min_height_m,
            lower_edge_height_m(range_m, tilt, angular_half_height(height_px, area_px, solid_angle), head_height_m),
            self.max_below_floor_m,
        )


def next_class_name(labels) -> str:
    """new_object_<n> with the smallest n >= 1 that no label has."""
    used = {int(m.group(1)) for m in (NEW_CLASS.match(str(label)) for label in labels) if m}
    n = 1
    while n in used:
        n += 1
    return f"new_object_{n}"


def _split(n: int, fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(fit, held out) indices of n items: round(fraction * n) held out, at least one of two or more."""
    perm = rng.permutation(n)
    k = min(n - 1, max(1, round(fraction * n))) if n >= 2 else 0
    return np.sort(perm[k:]), np.sort(perm[:k])


def _fit_row(z: np.ndarray, fixed_logits: np.ndarray, y: np.ndarray, weights: np.ndarray, params: TrainParams):
    """(w, b) of one more class's logit z @ w + b beside fixed logits, by weighted softmax cross-entropy over all
    classes (the new class is the last) with an L2 penalty on w, by L-BFGS as fit_linear."""
    import torch

    torch.manual_seed(params.seed)
    zt, fixed = torch.from_numpy(z.astype(np.float32)), torch.from_numpy(fixed_logits.astype(np.float32))
    yt = torch.from_numpy(y.astype(np.int64))
    w = torch.zeros(z.shape[1], requires_grad=True)
    b = torch.zeros(1, requires_grad=True)
    loss_fn = torch.nn.CrossEntropyLoss(weight=torch.from_numpy(weights.astype(np.float32)))
    opt = torch.optim.LBFGS(
        [w, b], lr=1.0, max_iter=params.epochs, history_size=20, line_search_fn="strong_wolfe", tolerance_grad=1e-9
    )

    def closure():
        opt.zero_grad()
        logits = torch.cat([fixed, (zt @ w + b)[:, None]], dim=1)
        loss = loss_fn(logits, yt) + params.weight_decay * w.pow(2).sum()
        loss.backward()
        return loss

    opt.step(closure)
    return w.detach().numpy().copy(), b.detach().numpy().copy()


def add_class(
    bundle: ModelBundle,
    features: np.ndarray,
    name: str,
    params: LearningParams,
    rehearsal_fit: np.ndarray | None = None,
) -> ModelBundle:
    """bundle with one more class, `name`, fitted on features (n, F) of its crops and on bundle's rehearsal features
    (those at rehearsal_fit; None: all), as the module docstring says; the old rows are unchanged. BundleError when
    the bundle cannot learn (no rehearsal set) or the name is in use or unusable."""
    if bundle.rehearsal is None:
        raise BundleError("the bundle has no rehearsal set (train it again with this version): it cannot learn")
    if not NAME.match(name) or name in bundle.labels:
        raise BundleError(f"class name {name!r} is in use or not a plain name (letters, digits, _ . + -)")
    if features.ndim != 2 or features.shape[1] != bundle.feature_size or len(features) < 2:
        raise BundleError(f"a new class needs (n >= 2, {bundle.feature_size}) features, got {features.shape}")
    old_x, old_y = bundle.rehearsal
    if rehearsal_fit is not None:
        old_x, old_y = old_x[rehearsal_fit], old_y[rehearsal_fit]
    c = len(bundle.labels)
    x = np.concatenate([old_x, features])
    y = np.concatenate([old_y, np.full(len(features), c)])
    tp = replace(params.train, unknown_class=bundle.labels.index(bundle.unknown_label))
    weights = class_weights(y, c + 1, tp)
    xs = (x - bundle.feature_mean) / bundle.feature_scale
    w, b = _fit_row(xs, xs @ bundle.weight.T + bundle.bias, y, weights, tp)
    hidden = None
    if bundle.hidden is not None:
        w1, b1, w2, b2 = bundle.hidden
        act = np.maximum(xs @ w1.T + b1, 0.0)
        hw, hb = _fit_row(act, act @ w2.T + b2, y, weights, tp)
        hidden = (w1, b1, np.vstack([w2, hw[None, :]]), np.concatenate([b2, hb]))
    keep_new = features[:REHEARSAL_PER_CLASS]
    rehearsal = (
        np.concatenate([bundle.rehearsal[0], keep_new]),
        np.concatenate([bundle.rehearsal[1], np.full(len(keep_new), c)]),
    )
    meta = dict(bundle.meta)
    meta["class_sizes_m"] = dict(meta.get("class_sizes_m") or {})
    return ModelBundle(
        [*bundle.labels, name],
        np.vstack([bundle.weight, w[None, :]]),
        np.concatenate([bundle.bias, b]),
        bundle.feature_mean,
        bundle.feature_scale,
        meta,
        hidden,
        rehearsal,
    )


def _accuracy(bundle: ModelBundle, x: np.ndarray, y: np.ndarray) -> float:
    return float(np.mean(bundle.decide(bundle.probabilities(x)) == y)) if len(y) else float("nan")


def learn_class(
    bundle: ModelBundle,
    features,
    name: str | None = None,
    params: LearningParams | None = None,
    source: dict | None = None,
) -> LearnedClass:
    """A new class from a complete cluster's features (n, F): fitted, validated (the module docstring) and recorded
    in the new bundle's meta (learned_classes: name, members, source, the figures). name None: next_class_name."""
    params = params or LearningParams()
    feats = np.asarray(features, dtype=np.float32)
    name = name or next_class_name(bundle.labels)
    if bundle.rehearsal is None:
        raise BundleError("the bundle has no rehearsal set (train it again with this version): it cannot learn")
    rng = np.random.default_rng(params.seed)
    old_x, old_y = bundle.rehearsal
    fit_old, check_old = [], []
    for k in np.unique(old_y):
        members = np.flatnonzero(old_y == k)
        a, b = _split(len(members), params.held_out_fraction, rng)
        fit_old += members[a].tolist()
        check_old += members[b].tolist()
    fit_new, check_new = _split(len(feats), params.held_out_fraction, rng)
    new = add_class(bundle, feats[fit_new], name, params, np.array(sorted(fit_old), dtype=np.int64))
    check_old = np.array(sorted(check_old), dtype=np.int64)
    before = _accuracy(bundle, old_x[check_old], old_y[check_old])
    after = _accuracy(new, old_x[check_old], old_y[check_old])
    c = len(bundle.labels)
    pred_new = new.decide(new.probabilities(feats[check_new])) if len(check_new) else np.zeros(0, dtype=int)
    recall = float(np.mean(pred_new == c)) if len(check_new) else float("nan")
    took = new.decide(new.probabilities(old_x[check_old])) == c
    report = {
        "name": name,
        "members": int(len(feats)),
        "fit": {"new": int(len(fit_new)), "old": int(len(fit_old))},
        "held_out": {"new": int(len(check_new)), "old": int(len(check_old))},
        "old_accuracy_before": round(before, 4),
        "old_accuracy_after": round(after, 4),
        "old_drop": round(before - after, 4),
        "old_taken": {
            bundle.labels[int(k)]: int(took[old_y[check_old] == k].sum())
            for k in np.unique(old_y[check_old])
            if took[old_y[check_old] == k].any()
        },
        "new_recall": round(recall, 4),
        "max_old_drop": params.max_old_drop,
        "min_new_recall": params.min_new_recall,
        "source": dict(source or {}),
    }
    accepted = bool(before - after <= params.max_old_drop + 1e-12 and recall >= params.min_new_recall)
    report["accepted"] = accepted
    new.meta["learned_classes"] = [*list(bundle.meta.get("learned_classes") or []), report]
    return LearnedClass(new, accepted, report)


def rename_class(bundle: ModelBundle, old: str, new: str) -> ModelBundle:
    """The bundle with class old called new (labels, the rehearsal set follows by index, learned_classes and
    class_sizes_m renamed); BundleError when old is not a class, is the unknown class, or new is in use or not a
    plain name."""
    if old not in bundle.labels or old == bundle.unknown_label:
        raise BundleError(f"no class {old!r} to rename (classes: {', '.join(bundle.labels)})")
    if not NAME.match(new) or new in bundle.labels:
        raise BundleError(f"class name {new!r} is in use or not a plain name (letters, digits, _ . + -)")
    meta = dict(bundle.meta)
    meta["learned_classes"] = [
        {**entry, "name": new} if entry.get("name") == old else entry for entry in meta.get("learned_classes") or []
    ]
    sizes = dict(meta.get("class_sizes_m") or {})
    if old in sizes:
        sizes[new] = sizes.pop(old)
    meta["class_sizes_m"] = sizes
    labels = [new if label == old else label for label in bundle.labels]
    return ModelBundle(
        labels,
        bundle.weight,
        bundle.bias,
        bundle.feature_mean,
        bundle.feature_scale,
        meta,
        bundle.hidden,
        bundle.rehearsal,
    )


LEDGER = "ledger.jsonl"


def read_ledger(folder) -> list[dict]:
    """The lines of a learning folder's ledger (LearningLoop), those cut short by a kill left out; [] when none."""
    path = Path(folder) / LEDGER
    entries = []
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                entry = json.loads(line)
                int(entry["cluster"]), str(entry["name"]), bool(entry["accepted"]), str(entry["bundle"])
            except (ValueError, KeyError, TypeError):
                continue  # a line cut short by a kill: that cluster is learned again
            entries.append(entry)
    return entries


def serving_bundle(folder) -> str | None:
    """The bundle of the last class a learning folder accepted that still loads (None: none)."""
    last = _last_accepted(read_ledger(folder))
    return last[0] if last else None


def _last_accepted(entries: list[dict]) -> tuple[str, ModelBundle] | None:
    """The newest accepted entry's bundle that loads, with the bundle loaded: one corrupted or deleted since leaves
    the one before serving."""
    for e in reversed(entries):
        if not e["accepted"]:
            continue
        try:
            return e["bundle"], load_bundle(e["bundle"])
        except (BundleError, OSError, ValueError):
            continue
    return None


class LearningLoop:
    """A store's complete clusters (object_recognition.unknown_store) turned into classes, one at a time.

    folder: learned/<name>-c<cluster>/ (bundles that passed validation), rejected/<name>-c<cluster>/ (kept aside,
    never served) and ledger.jsonl, one line per cluster learned or refused ({cluster, name, accepted, bundle,
    report}), appended and flushed to the disk after its bundle is written whole. A restart reads the ledger, so a
    cluster is learned once; the bundle of the last accepted line is what the recogniser should serve
    (:meth:`serving`). A line cut short by a kill is dropped (its cluster is learned again)."""

    def __init__(self, store, folder, params: LearningParams | None = None):
        self.store, self.folder = store, Path(folder)
        self.params = params or LearningParams()
        self.folder.mkdir(parents=True, exist_ok=True)
        self.ledger = self.folder / LEDGER
        self.entries: list[dict] = read_ledger(self.folder)

    def pending(self) -> list[int]:
        """The complete clusters not learned or refused yet, oldest first."""
        done = {int(e["cluster"]) for e in self.entries}
        return [k for k in self.store.clusters.complete() if k not in done]

    def serving(self) -> str | None:
        """The bundle of the last class accepted that loads (None: none, the one the recogniser started with)."""
        last = self.serving_loaded()
        return last[0] if last else None

    def serving_loaded(self) -> tuple[str, ModelBundle] | None:
        """serving's bundle and the bundle itself, loaded once."""
        return _last_accepted(self.entries)

    def learn(self, cluster: int, bundle: ModelBundle) -> dict:
        """Learn cluster's members as a new class of bundle (learn_class), write the bundle (learned/ or rejected/)
        and the ledger line; returns the line."""
        members = list(self.store.clusters.clusters[cluster].members)
        feats = np.stack([np.load(self.store.feature_path(m)) for m in members]).astype(np.float32)
        source = {"cluster": int(cluster), "store": str(self.store.folder), "first": members[0], "last": members[-1]}
        result = learn_class(bundle, feats, params=self.params, source=source)
        name = result.report["name"]
        where = self.folder / ("learned" if result.accepted else "rejected") / f"{name}-c{cluster}"
        save_bundle(result.bundle, where)
        entry = {
            "cluster": int(cluster),
            "name": name,
            "accepted": result.accepted,
            "bundle": str(where),
            "report": result.report,
        }
        with self.ledger.open("a") as f:
            f.write(json.dumps(entry) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.entries.append(entry)
        return entry
