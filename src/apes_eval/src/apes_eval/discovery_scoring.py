"""Scoring object discovery against ground truth, as thesis Table 2.1 defines it.

- per frame, a GT object is visible when its instance mask covers >= min_visible_frac (0.5%) of the image;
- a candidate hits a GT object when IoU(candidate mask, object mask) >= 0.5 (walls, floor and ceiling are objects;
  pixels with GT id < 0 belong to no object); a candidate may hit an object too small to count as visible;
- recall = visible objects hit / visible objects, precision = candidates that hit / candidates;
- a run reports the mean over frames of the per-frame recall (frames with a visible object) and precision (frames
  with a candidate), the pooled ratios over all frames, and candidates per frame (summarise).
TrackPurity says whether the candidate ids follow their objects: the share of candidate-frames spent on their id's
main GT object; PrecisionBreakdown where the pooled precision goes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from attentive_robot.discovery.pipeline import NESTED_MAX_SHARE, FrameResult


@dataclass
class FrameScore:
    visible: int  # visible GT objects
    visible_hit: int  # visible GT objects hit by a candidate
    candidates: int
    candidates_hit: int
    hit_objects: list[int]  # GT ids hit (visible or not)
    dominant: list[int] = field(default_factory=list)  # score_regions: per candidate, the GT id of most of its pixels
    hit: list[int] = field(default_factory=list)  # score_regions: per candidate, the GT id it hits (best IoU), or -1

    @property
    def recall(self) -> float | None:
        return self.visible_hit / self.visible if self.visible else None

    @property
    def precision(self) -> float | None:
        return self.candidates_hit / self.candidates if self.candidates else None


def score_frame(
    candidate_masks, gt_instance: np.ndarray, min_visible_frac: float = 0.005, iou: float = 0.5
) -> FrameScore:
    """Score one frame's candidates against its GT instance image (H, W) int (-1: no object).

    candidate_masks: a sequence of bool (H, W) masks, an (n, H, W) bool array, or an (H, W) int label image of
    disjoint candidates (-1: none).
    """
    gt = np.asarray(gt_instance)
    if gt.ndim != 2:
        raise ValueError(f"gt_instance must be (H, W), got shape {gt.shape}")
    ids, gt_idx = np.unique(gt, return_inverse=True)
    gt_idx = gt_idx.reshape(gt.shape)
    valid_obj = ids >= 0
    gt_area = np.bincount(gt_idx.ravel(), minlength=ids.size)
    visible = valid_obj & (gt_area >= min_visible_frac * gt.size)

    masks = _as_masks(candidate_masks, gt.shape)
    hit_any = np.zeros(ids.size, bool)
    hits = 0
    for m in masks:
        area = int(m.sum())
        if area == 0:
            continue
        inter = np.bincount(gt_idx[m], minlength=ids.size)
        ratio = inter / (area + gt_area - inter)
        ratio[~valid_obj] = 0.0
        good = ratio >= iou
        if good.any():
            hits += 1
            hit_any |= good
    return FrameScore(
        visible=int(visible.sum()),
        visible_hit=int((visible & hit_any).sum()),
        candidates=len(masks),
        candidates_hit=hits,
        hit_objects=[int(i) for i in ids[hit_any]],
    )


def _as_masks(candidate_masks, shape: tuple[int, int]) -> list[np.ndarray]:
    if isinstance(candidate_masks, np.ndarray) and candidate_masks.ndim == 2 and candidate_masks.dtype != bool:
        if candidate_masks.shape != shape:
            raise ValueError(f"candidate label image {candidate_masks.shape} does not match GT {shape}")
        labels = candidate_masks
        return [labels == v for v in np.unique(labels) if v >= 0]
    masks = [np.asarray(m, dtype=bool) for m in candidate_masks]
    for m in masks:
        if m.shape != shape:
            raise ValueError(f"candidate mask {m.shape} does not match GT {shape}")
    return masks


def score_labels(
    candidate_labels: np.ndarray, gt_instance: np.ndarray, min_visible_frac: float = 0.005, iou: float = 0.5
) -> FrameScore:
    """score_frame for a label image of disjoint candidates (-1: none), in one contingency table."""
    cand = np.asarray(candidate_labels)
    values = np.unique(cand)
    return score_regions([(cand, values[values >= 0])], gt_instance, min_visible_frac, iou)


def score_regions(
    levels: Sequence[tuple[np.ndarray, np.ndarray]],
    gt_instance: np.ndarray,
    min_visible_frac: float = 0.005,
    iou: float = 0.5,
) -> FrameScore:
    """score_frame for candidates given as labels of label images: [(label image (H, W), candidate labels), ...].

    Candidates of different label images may overlap (segmentation levels); within one image they are disjoint,
    so each image costs one contingency table instead of one pass per candidate.
    """
    gt = np.asarray(gt_instance)
    gids, gi = np.unique(gt, return_inverse=True)
    gi = gi.ravel()
    gt_area = np.bincount(gi, minlength=gids.size)
    visible = (gids >= 0) & (gt_area >= min_visible_frac * gt.size)
    hit_any = np.zeros(gids.size, bool)
    n_cand = n_hit = 0
    dominant: list[int] = []
    hit: list[int] = []
    for labels, chosen in levels:
        labels = np.asarray(labels)
        if labels.shape != gt.shape:
            raise ValueError(f"candidate label image {labels.shape} does not match GT {gt.shape}")
        chosen = np.asarray(chosen, dtype=np.int64)
        if chosen.size == 0:
            continue
        cids, ci = np.unique(labels, return_inverse=True)
        table = np.bincount(ci.ravel() * gids.size + gi, minlength=cids.size * gids.size).reshape(cids.size, gids.size)
        rows = np.searchsorted(cids, chosen)
        if np.any(rows >= cids.size) or np.any(cids[np.minimum(rows, cids.size - 1)] != chosen):
            raise ValueError("a candidate label does not occur in its label image")
        t = table[rows]
        dominant.extend(int(g) for g in gids[np.argmax(t, axis=1)])
        ratio = t / (t.sum(axis=1)[:, None] + gt_area[None, :] - t)
        ratio[:, gids < 0] = 0.0
        good = ratio >= iou
        best = np.argmax(np.where(good, ratio, -1.0), axis=1)
        hit.extend(int(g) if ok else -1 for g, ok in zip(gids[best], good.any(axis=1), strict=True))
        n_cand += chosen.size
        n_hit += int(good.any(axis=1).sum())
        hit_any |= good.any(axis=0)
    return FrameScore(
        visible=int(visible.sum()),
        visible_hit=int((visible & hit_any).sum()),
        candidates=n_cand,
        candidates_hit=n_hit,
        hit_objects=[int(i) for i in gids[hit_any]],
        dominant=dominant,
        hit=hit,
    )


def score_result(
    result: FrameResult, gt_instance: np.ndarray, min_visible_frac: float = 0.005, iou: float = 0.5
) -> FrameScore:
    """Score a pipeline FrameResult's candidates (all levels) against the GT instance image."""
    levels = []
    for level in range(len(result.levels)):
        chosen = [c.label for c in result.candidates if c.level == level]  # the order of _level_order
        if chosen:
            levels.append((result.levels[level].graph.label_image(), np.array(chosen)))
    return score_regions(levels, gt_instance, min_visible_frac, iou)


def _level_order(result: FrameResult) -> list:
    """The candidates in the order score_result scores them: level by level."""
    return [c for level in range(len(result.levels)) for c in result.candidates if c.level == level]


def dominant_objects(result: FrameResult, gt_instance: np.ndarray, score: FrameScore | None = None):
    """(candidate id, GT id covering most of its pixels, -1 for none) for each candidate of a frame; score: the
    frame's score_result, whose contingency tables give them (computed here when not given)."""
    score = score if score is not None else score_result(result, gt_instance)
    return [(c.id, obj) for c, obj in zip(_level_order(result), score.dominant, strict=True)]


class TrackPurity:
    """How faithfully candidate ids follow one object: the share of all candidate-frames whose dominant GT object is
    the main object of their id (the one it covered most often). 1.0: every id stays on one object (or on no object);
    an id handed from one surface to another lowers it, however long the id lives."""

    def __init__(self):
        self.per_id: dict[int, dict[int, int]] = {}

    def update(self, pairs: Sequence[tuple[int, int]]) -> None:
        for cid, obj in pairs:
            counts = self.per_id.setdefault(cid, {})
            counts[obj] = counts.get(obj, 0) + 1

    @property
    def purity(self) -> float:
        total = sum(sum(c.values()) for c in self.per_id.values())
        return sum(max(c.values()) for c in self.per_id.values()) / total if total else 0.0


def nesting(result: FrameResult) -> np.ndarray:
    """Per candidate (in the order of score_result): the largest share of its pixels that lies inside one larger
    candidate of another segmentation level (0: none). Between 0.5 and 0.95 the two levels disagree on a boundary:
    one of the two crosses it. One contingency table per pair of levels at the input resolution."""
    cands = _level_order(result)
    images = {lv: result.levels[lv].graph.label_image().astype(np.int64) for lv in {c.level for c in cands}}
    tables = {}
    for a in images:
        for b in images:
            if a < b:
                nb = int(images[b].max()) + 1
                flat = np.bincount((images[a] * nb + images[b]).ravel(), minlength=(int(images[a].max()) + 1) * nb)
                tables[(a, b)] = flat.reshape(-1, nb)
    area = {lv: np.bincount(img.ravel()) for lv, img in images.items()}
    out = np.zeros(len(cands))
    for i, c in enumerate(cands):
        own = area[c.level][c.label]
        for d in cands:
            if d.level == c.level or area[d.level][d.label] <= own:
                continue
            if c.level < d.level:
                inter = tables[(c.level, d.level)][c.label, d.label]
            else:
                inter = tables[(d.level, c.level)][d.label, c.label]
            out[i] = max(out[i], inter / own)
    return out


class PrecisionBreakdown:
    """Where the precision of a scene run goes: per segmentation level, per size (share of the image) and per
    nesting (`nesting`: below 0.5, 0.5-0.95, from 0.95), the candidates and the share of them that hit an object;
    and the hit object-frames (an object hit in a frame) that only candidates nested 0.5-0.95 hit, which dropping
    those would cost the recall."""

    SIZE_BINS = (0.01, 0.02, 0.05, 0.2)
    NEST_BINS = (0.5, NESTED_MAX_SHARE)  # from NESTED_MAX_SHARE: the same region at a finer level

    def __init__(self):
        self.tally: dict[str, dict[str, list[int]]] = {"per_level": {}, "per_size": {}, "nested_in_other_level": {}}
        self.hit_object_frames = 0
        self.hit_only_by_partly_nested = 0

    @staticmethod
    def _bin(edges: tuple[float, ...], value: float) -> str:
        k = int(np.searchsorted(edges, value, side="right"))
        if k == 0:
            return f"<{edges[0]:g}"
        return f">={edges[-1]:g}" if k == len(edges) else f"{edges[k - 1]:g}-{edges[k]:g}"

    def update(self, result: FrameResult, score: FrameScore) -> None:
        cands = _level_order(result)
        if not cands:
            return
        if len(score.hit) != len(cands):
            raise ValueError(f"{len(score.hit)} hits for {len(cands)} candidates: score the frame with score_result")
        nest = nesting(result)
        partly = []
        for c, obj, ns in zip(cands, score.hit, nest, strict=True):
            frac = c.area_px / float(c.graph.input_shape[0] * c.graph.input_shape[1])
            for group, key in (
                ("per_level", str(c.level)),
                ("per_size", self._bin(self.SIZE_BINS, frac)),
                ("nested_in_other_level", self._bin(self.NEST_BINS, ns)),
            ):
                n_hit = self.tally[group].setdefault(key, [0, 0])
                n_hit[0] += 1
                n_hit[1] += int(obj >= 0)
            partly.append(self.NEST_BINS[0] <= ns < self.NEST_BINS[1])
        hit = {obj for obj in score.hit if obj >= 0}
        others = {obj for obj, p in zip(score.hit, partly, strict=True) if obj >= 0 and not p}
        self.hit_object_frames += len(hit)
        self.hit_only_by_partly_nested += len(hit - others)

    def figures(self) -> dict:
        def order(key: str) -> float:  # bins from the smallest up; "<x" before "x-y" before ">=y"
            if key.startswith("<"):
                return -1.0
            return float(key[2:]) + 1.0 if key.startswith(">=") else float(key.split("-")[0])

        out = {
            group: {
                key: {"candidates": bins[key][0], "precision": bins[key][1] / bins[key][0]}
                for key in sorted(bins, key=order)
            }
            for group, bins in self.tally.items()
        }
        out["hit_object_frames"] = self.hit_object_frames
        out["hit_only_by_partly_nested"] = self.hit_only_by_partly_nested
        return out


def summarise(scores: Sequence[FrameScore]) -> dict:
    recalls = [s.recall for s in scores if s.recall is not None]
    precisions = [s.precision for s in scores if s.precision is not None]
    vis = sum(s.visible for s in scores)
    cand = sum(s.candidates for s in scores)
    return {
        "recall": float(np.mean(recalls)) if recalls else 0.0,
        "precision": float(np.mean(precisions)) if precisions else 0.0,
        "recall_pooled": sum(s.visible_hit for s in scores) / vis if vis else 0.0,
        "precision_pooled": sum(s.candidates_hit for s in scores) / cand if cand else 0.0,
        "candidates_per_frame": cand / len(scores) if scores else 0.0,
        "visible_per_frame": vis / len(scores) if scores else 0.0,
        "frames": len(scores),
    }
