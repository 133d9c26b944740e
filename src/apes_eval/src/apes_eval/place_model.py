"""The semantic place model of a whole simulated mission against ground truth (issue figures of the SPM).

The mission is the robot's: at every base point of the scene in order, the gaze loop explores
(apes_eval.exploration.explore_world: sim camera, discovery, the explorer), at every fixation the candidates of the
fixation's frame are labelled in one batch (object_recognition.recognizer.Recognizer, as the recogniser node does)
and added to the place (spm.place_model.PlaceModel, the class the spm node runs); at the end of the base point its
SSM is merged into the SPM. The same run feeds a second PlaceModel without label tracking (every temporary label
taken as it comes), so both variants see exactly the same fixations and labels.

Ground truth (so that the figures mean one thing):
- a candidate's true object is the ground-truth object it shows: the one its mask overlaps with IoU >= 0.5, else
  the one holding at least 3/4 of its pixels (a part of it: a table's top, a window with a strip of wall; the
  recognition figures' part rule, apes_eval.recognition.object_under), else none;
- an SSM or SPM node's true object is the majority of its observations' true objects, over the observations that
  have one (none only when no observation has; a tie goes to the object observed first): a segment that covers
  less than half of an object is a view of it, not evidence against it; an SPM node's observations are those of
  every SSM node merged into it;
- room surfaces (wall, floor, ceiling) are not true objects: a node on one should be `unknown`;
- a node's true label is its true object's class (apes_eval.recognition.class_of: `unknown` for none, a surface or
  a label outside the bundle's classes).
Figures (on the final SPM unless said):
- label_accuracy: nodes whose label equals their true label / nodes labelled other than `unknown`;
- duplicate_rate: true objects with more than one node / true objects with at least one node (`duplicated` names
  them, with their node counts);
- match_precision: SSM-to-SPM matches whose two nodes (the SPM node as it was before the merge) have the same true
  object, none and room surfaces excluded / all matches (1.0 when there are none, with `matches` 0);
- coverage: true objects with a correctly labelled node / true objects in view of any base point, i.e. of the
  bundle's classes and visible (>= 0.5 % of the image) in at least one fixation's frame;
- nodes, true_objects (the coverage denominator), matches; the same with the prefix `untracked_` for the variant
  without label tracking; per base point the SSM's size and its match figures;
- label_accuracy_strict, match_precision_strict: the same with a candidate's true object by IoU >= 0.5 alone (no
  parts), the definition before the part rule, kept beside so the two compare.
"""

from __future__ import annotations

import logging
import math
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from apes_common.depth import region_range
from apes_eval.dataset import SURFACE_LABELS
from apes_eval.discovery_scoring import score_frame, summarise
from apes_eval.exploration import RunParams, explore_world, explorer_params_for
from apes_eval.recognition import IOU, MIN_VISIBLE_FRAC, class_of, object_under, true_object
from apes_eval.recognition import figures as recognition_figures
from apes_sim.scene import load_scene
from apes_sim.world import SimWorld
from object_recognition.bundle import class_sizes
from object_recognition.learning import NEW_CLASS
from object_recognition.recognizer import DEFAULT_BUNDLE, Recognizer
from spm.database import PlaceDatabase
from spm.graph_file import write_graph
from spm.params import SpmParams
from spm.place_model import BasePointMerge, PlaceModel, fixation_inputs
from spm.scene_model import candidate_extents

NONE = -1  # the true object of a candidate that overlaps no object with IoU >= IOU
VARIANTS = {"": False, "untracked_": True}  # figure prefix -> label_coherence_disabled


log = logging.getLogger(__name__)
NO_OBJECT = "(none)"  # the true label of a candidate on no object


def majority(observations: Sequence[int]) -> int:
    """The most frequent object among the observations that have one (NONE when none has); a tie goes to the object
    observed first."""
    objects = [o for o in observations if o != NONE]
    return Counter(objects).most_common(1)[0][0] if objects else NONE


class PendingTracks:
    """The gaze loop's SecondLookSource from a place model, as the exploration node gets it from the spm node: the
    tracks of the base point whose label is not coherent yet (synchronous here: every fixation is already in)."""

    def __init__(self, model: PlaceModel, base_point: int):
        self.model, self.base_point = model, base_point

    def pending(self, fixations: int) -> list[tuple[float, float]]:
        return [(float(p), float(t)) for p, t in self.model.pending(self.base_point)]


class TruthLedger:
    """The true objects observed by the nodes of one variant's place model (module docstring). surfaces: the ids of
    room surfaces, which no match is right on."""

    def __init__(self, surfaces=()):
        self.surfaces = frozenset(int(s) for s in surfaces)
        self.tracks: dict[int, dict[int, list[int]]] = defaultdict(lambda: defaultdict(list))  # b -> track -> ids
        self.spm_nodes: list[list[int]] = []  # per SPM node: the true objects of its observations
        self.match_right = 0
        self.matches = 0

    def observe(self, base_point: int, tracks: Sequence[int], truth: Sequence[int]) -> None:
        for t, oid in zip(tracks, truth, strict=True):
            self.tracks[base_point][t].append(int(oid))

    def merged(self, result: BasePointMerge) -> dict[str, Any]:
        """Account for one committed merge; returns that base point's figures."""
        tracks = self.tracks.pop(result.base_point, {})
        ssm_obs = [[oid for t in members for oid in tracks.get(t, [])] for members in result.members]
        right = total = 0
        if result.registration is not None:
            for i, j, _ in result.registration.pairs:
                a, b = majority(ssm_obs[i]), majority(self.spm_nodes[j])
                total += 1
                right += int(a == b and a != NONE and a not in self.surfaces)
        self.match_right += right
        self.matches += total
        nodes: list[list[int]] = [[] for _ in range(len(result.spm))]
        for k, obs in zip(result.spm_index.tolist(), self.spm_nodes, strict=True):
            nodes[k].extend(obs)
        for i, k in enumerate(result.node_index.tolist()):
            nodes[k].extend(ssm_obs[i])
        self.spm_nodes = nodes
        return {"ssm_nodes": len(result.ssm), "matches": total, "match_precision": right / total if total else 1.0}


def place_figures(model: PlaceModel, ledger: TruthLedger, objects: dict[int, str], in_view: set[int], classes, unk):
    """label_accuracy, duplicate_rate, coverage, nodes, true_objects of a place (module docstring)."""
    spm = model.spm
    truth = [majority(obs) for obs in ledger.spm_nodes]
    true_label = [class_of(objects[o], classes, unk) if o != NONE else unk for o in truth]
    labelled = [k for k in range(len(spm)) if str(spm.labels[k]) != unk]
    correct = [k for k in labelled if str(spm.labels[k]) == true_label[k]]
    per_object = Counter(o for o in truth if o != NONE and objects[o] not in SURFACE_LABELS)
    countable = {o for o in in_view if class_of(objects[o], classes, unk) != unk}
    covered = {truth[k] for k in correct} & countable
    return {
        "label_accuracy": len(correct) / len(labelled) if labelled else 0.0,
        "duplicate_rate": sum(1 for n in per_object.values() if n > 1) / len(per_object) if per_object else 0.0,
        "match_precision": ledger.match_right / ledger.matches if ledger.matches else 1.0,
        "coverage": len(covered) / len(countable) if countable else 0.0,
        "nodes": len(spm),
        "correct_nodes": len(correct),
        "wrong_nodes": len(labelled) - len(correct),
        # What each wrong node was named and what it is ("none": its views overlap no object with IoU >= 0.5).
        "wrong": [
            f"{spm.labels[k]} on {objects[truth[k]] if truth[k] != NONE else 'none'}"
            for k in sorted(set(labelled) - set(correct))
        ],
        # Which true objects have more than one node, and how many ("chair x2"): what duplicate_rate counts.
        "duplicated": sorted(f"{objects[o]} x{n}" for o, n in per_object.items() if n > 1),
        "unknown_nodes": len(spm) - len(labelled),
        "true_objects": len(countable),
        "matches": ledger.matches,
    }


class MissionScorer:
    """The ground-truth figures of a mission from what its fixations gave: per fixation the labelled candidates
    (directions, labels, probabilities, features), each candidate's true object and the objects in view. It builds
    the place model itself, with and without label tracking (PlaceModel is deterministic: from the same labelled
    candidates it is the spm node's model), and keeps the ledgers. One class for the simulated mission of
    eval_place_model, the live demo mission and a recorded bag (apes_eval.bag_eval), so the three count alike.

    objects: ground-truth id -> label; classes, unknown, class_sizes: the recogniser's (its bundle's class sizes,
    object_recognition.bundle.class_sizes: the place model's rule 7)."""

    def __init__(
        self,
        objects: dict[int, str],
        classes,
        unknown: str = "unknown",
        params: SpmParams | None = None,
        class_sizes: dict[str, float] | None = None,
    ):
        self.objects = dict(objects)
        self.classes, self.unknown = list(classes), unknown
        self.class_sizes = dict(class_sizes or {})
        self.models = {
            v: PlaceModel(params, label_coherence_disabled=off, class_sizes=self.class_sizes)
            for v, off in VARIANTS.items()
        }
        surfaces = [o for o, label in self.objects.items() if label in SURFACE_LABELS]
        self.ledgers = {v: TruthLedger(surfaces) for v in VARIANTS}  # true objects with parts (module docstring)
        self.strict_ledgers = {v: TruthLedger(surfaces) for v in VARIANTS}  # by IoU alone
        self.in_view: set[int] = set()
        self.rows: list[dict[str, Any]] = []
        self._fixations: dict[int, list[int]] = {}  # base point -> [fixations, second looks]
        # (true class, label, class of the object it is a part of or None) of every labelled candidate
        self.labelled: list[tuple[str, str, str | None]] = []
        self.learned_named: dict[str, Counter] = defaultdict(Counter)  # a learned class -> what it named, truly
        self.discovery_frames = []  # discovery_scoring.FrameScore of each explored fixation's candidates

    def view(self, instance: np.ndarray) -> None:
        """An instance image of a fixation (id per pixel, -1 none): the objects covering >= 0.5 % are in view."""
        ids, counts = np.unique(instance, return_counts=True)
        self.in_view.update(
            int(i) for i, n in zip(ids, counts, strict=True) if i >= 0 and n >= MIN_VISIBLE_FRAC * instance.size
        )

    def candidates_at_fixation(self, masks, instance: np.ndarray, second_look: bool = False) -> None:
        """The candidates of a fixation (full-image bool masks) against its instance image, scored as object
        discovery is (apes_eval.discovery_scoring.score_frame: thesis Table 2.1 at the fixations). Second looks are
        not the exploration's: they are left out."""
        if not second_look:
            self.discovery_frames.append(score_frame(masks, instance))

    def fixation(
        self,
        base_point: int,
        directions,
        labels,
        probabilities,
        features,
        truth,
        second_look=False,
        ranges=None,
        extents=None,
        under=None,
    ):
        """One fixation's labelled candidates and their true objects (NONE where none); ranges: metres (the depth
        image's, NaN or None where unknown); extents: their angular half-extents (PlaceModel.add_fixation); under:
        the object each candidate shows whole or is a part of (apes_eval.recognition.object_under; None: truth),
        for the recognition figures."""
        if not len(labels):
            return
        count = self._fixations.setdefault(base_point, [0, 0])
        count[0] += 1
        count[1] += bool(second_look)
        for oid, on, label in zip(truth, truth if under is None else under, labels, strict=True):
            true_class = class_of(self.objects[oid], self.classes, self.unknown) if oid != NONE else self.unknown
            part = class_of(self.objects[on], self.classes, self.unknown) if oid == NONE and on != NONE else None
            self.labelled.append((true_class, str(label), None if part == self.unknown else part))
            if NEW_CLASS.match(str(label)):  # a class the learner made: what it names, whatever the classes
                name = self.objects[oid] if oid != NONE else self.objects[on] if on != NONE else None
                self.learned_named[str(label)][NO_OBJECT if name is None or name in SURFACE_LABELS else name] += 1
        for v, model in self.models.items():
            tracks = model.add_fixation(base_point, directions, labels, probabilities, features, ranges, extents)
            self.ledgers[v].observe(base_point, tracks, truth if under is None else under)
            self.strict_ledgers[v].observe(base_point, tracks, truth)

    def end_base_point(self, base_point: int) -> dict[str, BasePointMerge | None]:
        """Merge the base point into each variant's place (committed); its figures go to rows. Returns the merges."""
        fixations, looks = self._fixations.pop(base_point, [0, 0])
        row: dict[str, Any] = {"base_point": base_point, "fixations": fixations, "second_looks": looks}
        results = {}
        for v, model in self.models.items():
            result = results[v] = model.merge_base_point(base_point)
            if result is None:
                continue
            model.commit(result)
            row.update({v + k: x for k, x in self.ledgers[v].merged(result).items()})
            row[v + "match_precision_strict"] = self.strict_ledgers[v].merged(result)["match_precision"]
        self.rows.append(row)
        return results

    def figures(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for v, model in self.models.items():
            truth = (self.objects, self.in_view, self.classes, self.unknown)
            fig = place_figures(model, self.ledgers[v], *truth)
            out.update({v + k: x for k, x in fig.items()})
            strict = place_figures(model, self.strict_ledgers[v], *truth)
            out[v + "label_accuracy_strict"] = strict["label_accuracy"]
            out[v + "match_precision_strict"] = strict["match_precision"]
        out["base_points"] = list(self.rows)
        out["recognition"] = self.recognition()
        if self.discovery_frames:
            out["discovery"] = summarise(self.discovery_frames)
        return out

    def recognition(self) -> dict[str, Any]:
        """The recognition figures of the labelled candidates (apes_eval.recognition.figures: thesis Table 3.2)."""
        if not self.labelled:
            return {}
        truth, pred, parts = zip(*self.labelled, strict=True)
        labels = sorted(set(self.classes) | set(truth) | set(pred))
        fig = recognition_figures(truth, pred, labels, self.unknown, parts)
        keep = ("mean_precision", "precision_all_labels", "precision_all_labels_strict", "per_class_all_labels")
        keep += ("mean_recall", "unknown_precision")
        keep += ("per_class", "objects", "non_objects")
        return {k: fig[k] for k in keep} | ({"learned": self.learned()} if self.learned_named else {})

    def learned(self) -> dict[str, dict[str, Any]]:
        """Each class the learner made that named candidates of the mission: the true label of the most it named
        (its object, part or whole, or (none)), its precision (that label's share) and how many it named: thesis
        Table 4.1's figure, measured on the views after it was learned."""
        out = {}
        for name, named in sorted(self.learned_named.items()):
            majority, n = named.most_common(1)[0]
            total = sum(named.values())
            out[name] = {"majority": majority, "precision": n / total, "named": total}
        return out


def mask_of(candidate, shape) -> np.ndarray:
    """The full-image mask of an ObjectCandidate message (its bbox-cropped mono8 mask; the whole bbox when the
    message carries no mask)."""
    from apes_common.image_conversion import image_to_numpy, paste_mask

    b = candidate.bbox
    if candidate.mask.width == 0 or candidate.mask.height == 0:
        # no larger than the image: a uint32 bbox would allocate gigabytes
        crop = np.ones((min(int(b.height), shape[0]), min(int(b.width), shape[1])), dtype=bool)
    else:
        crop = image_to_numpy(candidate.mask) > 0
        if crop.ndim != 2:  # paste_mask would fail to broadcast it
            raise ValueError(f"candidate mask {candidate.mask.encoding!r} is not a single-channel image")
    return paste_mask(crop, b.x_offset, b.y_offset, shape)


def score_labelled_message(scorer: MissionScorer, msg, instance: np.ndarray, second_look: bool = False) -> None:
    """One recognition/labelled_candidates message and the instance image of its fixation's frame (ids, -1 none).
    ValueError (one line) for a message fixation_inputs refuses, a mask that does not decode, or an instance image
    naming objects the scorer does not know; the scorer is then unchanged (everything is checked first)."""
    if instance.ndim != 2:
        raise ValueError(f"an instance image must be 2-D, got shape {instance.shape}")
    unknown_ids = sorted(set(np.unique(instance[instance >= 0]).tolist()) - set(scorer.objects))
    if unknown_ids:
        raise ValueError(f"the instance image names objects {unknown_ids[:5]} the ground truth lacks")
    cands = msg.candidates
    masks = [mask_of(c.candidate, instance.shape) for c in cands]
    f = fixation_inputs(msg) if cands else None
    scorer.view(instance)
    scorer.candidates_at_fixation(masks, instance, second_look)
    if not cands:
        return
    truth = [true_object(m, instance, IOU) for m in masks]
    under = [object_under(m, instance, IOU, whole=t) for m, t in zip(masks, truth, strict=True)]
    scorer.fixation(int(msg.base_point), *f[:4], truth, second_look, f.ranges, f.extents, under)


def eval_place_model(
    scene="lab",
    bundle: str | Path = DEFAULT_BUNDLE,
    base_points: Sequence[int] | None = None,
    params: SpmParams | None = None,
    quick: bool = False,
    out_dir: str | Path | None = None,
    progress: bool = False,
    recognizer=None,
    second_looks: bool = True,
    explorer_overrides: dict | None = None,
    discovery_params=None,
    use_depth: bool = True,
    start_pan_deg: float = 0.0,
    recognition_params=None,
    unknown_threshold: float | None = None,
    scorer_factory=None,
) -> dict[str, Any]:
    """The figures of the module docstring for a mission over base_points (default all) of a scene (an apes_sim
    name or a YAML path). out_dir: write there places.db (the place as `<scene>` and `<scene>-untracked`) and each
    base point's SSM as ssm_<b>.json (spm.graph_file). recognizer: one with Recognizer's interface (labels,
    bundle.unknown_label, recognize) instead of Recognizer(bundle). second_looks: the mission's second looks at the
    tracks whose label is not coherent yet (the gaze loop's, fed by the tracked place model as the spm node feeds
    the exploration node); False: the explorer's fixations only. explorer_overrides, discovery_params: as
    apes_eval.exploration's (None: the shipped configuration). use_depth: give the place model each candidate's
    range from the sim camera's depth image (apes_common.depth.region_range), as the spm node does from the depth
    camera; False: directions only. start_pan_deg: where the head looks (pan, at tilt 0) when each base point
    begins. recognition_params, unknown_threshold: Recognizer(bundle)'s (None: the shipped ones, the bundle's
    threshold). scorer_factory: MissionScorer or a subclass with its constructor (apes_eval.sweep records the
    mission's calls with one)."""
    params = params or SpmParams()
    bundle_name = "" if recognizer is not None else str(bundle)
    recognizer = recognizer or Recognizer(bundle, recognition_params, threshold=unknown_threshold)
    classes, unk = recognizer.labels, recognizer.bundle.unknown_label
    sc = load_scene(scene)
    name = str(sc.name)
    bps = list(range(len(sc.base_points))) if base_points is None else [int(b) for b in base_points]
    for b in bps:
        if not 0 <= b < len(sc.base_points):
            raise ValueError(f"{name} has base points 0..{len(sc.base_points) - 1}, not {b}")
    check_start_pan(sc, start_pan_deg)
    out = Path(out_dir) if out_dir is not None else None
    db = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        db = PlaceDatabase(out / "places.db")
    run = RunParams(render_width=320 if quick else 0, start=(math.radians(start_pan_deg), 0.0))
    t0 = time.perf_counter()
    world = SimWorld(sc)
    try:
        sizes = class_sizes(recognizer.bundle.meta) if getattr(recognizer.bundle, "meta", None) else {}
        objects = {o.id: o.label for o in world.objects()}
        scorer = (scorer_factory or MissionScorer)(objects, classes, unk, params, class_sizes=sizes)
        for b in bps:

            def on_movement(m, b=b):
                if m.candidates is None:
                    return
                frame, result = m.candidates.origin
                scorer.view(frame.instance)
                cands = [c for c in result.candidates if math.isfinite(c.pan) and math.isfinite(c.tilt)]
                masks = [c.mask() for c in cands]
                scorer.candidates_at_fixation(masks, frame.instance, m.target.source == "second_look")
                if not cands:
                    return
                truth = [true_object(mk, frame.instance, IOU) for mk in masks]
                under = [object_under(mk, frame.instance, IOU, whole=t) for mk, t in zip(masks, truth, strict=True)]
                ranges = [region_range(frame.depth, mk, frame.camera) if use_depth else math.nan for mk in masks]
                recs = recognizer.recognize(frame.rgb, [c.bbox for c in cands], areas=[c.area_px for c in cands])
                scorer.fixation(
                    b,
                    [(c.pan, c.tilt) for c in cands],
                    [r.label for r in recs],
                    [r.probability for r in recs],
                    np.array([r.feature for r in recs]),
                    truth,
                    m.target.source == "second_look",
                    ranges,
                    candidate_extents(
                        [c.bbox[2] for c in cands],
                        [c.bbox[3] for c in cands],
                        [c.area_px for c in cands],
                        [c.solid_angle for c in cands],
                    ),
                    under,
                )

            explore_world(
                world,
                explorer_params_for(sc, explorer_overrides),
                discovery_params,
                run,
                b,
                name=name,
                on_movement=on_movement,
                second_looks=PendingTracks(scorer.models[""], b) if second_looks else None,
            )
            results = scorer.end_base_point(b)
            for v, result in results.items():
                if result is None:
                    continue
                if db is not None:
                    db.save(name + ("-untracked" if v else ""), result.spm)
                if out is not None and not v:
                    write_graph(out / f"ssm_{b}.json", result.ssm, scene=name, base_point=b)
            if progress:
                row = scorer.rows[-1]
                log.info(
                    f"[spm] {name} base point {b}: {row['fixations']} fixations, SSM {row.get('ssm_nodes', 0)} "
                    f"nodes, {row.get('matches', 0)} matches, SPM {len(scorer.models[''].spm)} nodes "
                    f"({time.perf_counter() - t0:.0f} s)"
                )
    finally:
        world.close()
        if db is not None:
            db.close()
    figures: dict[str, Any] = {"scene": name, **scorer.figures()}
    figures.update(
        bundle=bundle_name,
        start_pan_deg=float(start_pan_deg),
        thesis_correct_nodes=[61, 81],
        wall_s=time.perf_counter() - t0,
    )
    return figures


def check_start_pan(sc, pan_deg: float) -> None:
    """ValueError unless pan_deg lies within the pan limits of scene sc (an apes_sim Scene)."""
    lo, hi = (float(a) for a in sc.head.pan_limits_deg)
    if not lo <= pan_deg <= hi:
        raise ValueError(f"start pan {pan_deg:g} deg lies outside {sc.name}'s pan limits [{lo:g}, {hi:g}] deg")


SPREAD_KEYS = ("label_accuracy", "duplicate_rate", "match_precision", "coverage")


def eval_place_model_spread(scene="lab", start_pans_deg: Sequence[float] = (-30.0, 0.0, 30.0), **kwargs) -> dict:
    """eval_place_model once per start pan of the head (kwargs: eval_place_model's), and the spread of the figures:
    one early fixation elsewhere reorders a whole mission, so one mission's figure moves by a node or two (0.05-0.1
    of a place's figure) with any change; the mean over several starts says more about the method.

    Returns {"scene", "runs": [per start: start_pan_deg, SPREAD_KEYS, nodes, correct_nodes, wrong_nodes, matches,
    duplicated, wrong], per key of SPREAD_KEYS "<key>_mean", "<key>_min", "<key>_max", and the pooled
    "label_accuracy_pooled" (correct / labelled nodes) and "match_precision_pooled" (right / all matches)}."""
    if not start_pans_deg:
        raise ValueError("eval_place_model_spread: no start pan given")
    sc = load_scene(scene)
    for pan in start_pans_deg:  # before the first mission, not after it
        check_start_pan(sc, pan)
    keep = (*SPREAD_KEYS, "nodes", "correct_nodes", "wrong_nodes", "matches", "duplicated", "wrong", "wall_s")
    runs = []
    for pan in start_pans_deg:
        fig = eval_place_model(scene, start_pan_deg=float(pan), **kwargs)
        runs.append({"start_pan_deg": float(pan), **{k: fig[k] for k in keep}})
        if kwargs.get("progress"):
            log.info(
                f"[spm] {fig['scene']} from pan {pan:g} deg: " + ", ".join(f"{k} {fig[k]:.3f}" for k in SPREAD_KEYS)
            )
    out: dict[str, Any] = {"scene": fig["scene"], "runs": runs}
    for k in SPREAD_KEYS:
        values = [r[k] for r in runs]
        out.update({f"{k}_mean": float(np.mean(values)), f"{k}_min": min(values), f"{k}_max": max(values)})
    labelled = sum(r["correct_nodes"] + r["wrong_nodes"] for r in runs)
    matches = sum(r["matches"] for r in runs)
    out["label_accuracy_pooled"] = sum(r["correct_nodes"] for r in runs) / labelled if labelled else 0.0
    out["match_precision_pooled"] = sum(r["match_precision"] * r["matches"] for r in runs) / matches if matches else 1.0
    return out
