"""Scoring object discovery against ground truth, and the evaluation runners.

Definitions (DESIGN.md, "Discovery", as in thesis Table 2.1):
- per frame, a GT object is visible when its instance mask covers >= min_visible_frac (0.5%) of the image;
- a candidate hits a GT object when IoU(candidate mask, object mask) >= 0.5 (walls, floor and ceiling are objects;
  pixels with GT id < 0 belong to no object); a candidate may hit an object too small to count as visible;
- recall = visible objects hit / visible objects, precision = candidates that hit / candidates;
- a run reports the mean over frames of the per-frame recall (frames with a visible object) and precision (frames
  with a candidate), the pooled ratios over all frames, and candidates per frame.

Video stability (`eval_video`: a real video, the head fixed or read as panning; `eval_bag`: a recorded mission's
camera images at their head angles; both without ground truth; `eval_scene` reports them too, for its sweep):
- mean_lifespan: mean over candidate ids of the largest lifespan (frames observed) each reached;
- id_switches_per_minute: an id switch is a candidate id reported for the first time at the place of a candidate
  that stopped being reported within the last track_window frames and has not come back (their masks overlap by
  at least half of the smaller, the lost one's moved to where its directions lie in the new image when the head
  turned in between; same segmentation level; each lost id replaced once), per minute of video (frames / fps);
- candidates_per_frame: mean number of candidates per frame.
On the scenes `track_purity` (TrackPurity) says whether the ids follow their objects: the share of candidate-frames
spent on their id's main GT object; `precision_breakdown` (PrecisionBreakdown) where the pooled precision goes.

The scene runs use a fixed serpentine head sweep (`serpentine_path`): rows at tilt +30, 0 and -30 deg sweeping pan
between +90 and -90 deg, joined by vertical moves, at 2 deg per frame (20 deg/s at 10 Hz); 300 frames cover it once.

Run: `python -m apes_eval.discovery --scene lab [--frames N] [--thesis]`,
`--video FILE [--pan-deg P --tilt-deg T] [--pan-speed-deg S | --pan-window-speed-deg S] [--estimate-motion]` or
`--bag FILE`: progress
on stderr, the JSON figures as the last stdout line. `--thesis` runs the literal thesis method (one 640x480
segmentation, no additions) for comparison.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from apes_common.geometry import PinholeCamera, directions_to_pixels, pixels_to_directions
from apes_sim.depth_sensor import with_projector_shadows
from apes_sim.scene import load_scene
from apes_sim.synthetic import SyntheticWorld
from attentive_robot.discovery.egomotion import ImageMotionHead
from attentive_robot.discovery.pipeline import (
    NESTED_MAX_SHARE,
    DiscoveryParams,
    DiscoveryPipeline,
    FrameResult,
    touches_border,
)

# ---------------------------------------------------------------------------------------------------------- scoring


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


# --------------------------------------------------------------------------------------------------- runners


def serpentine_path(
    frames: int,
    step_deg: float = 2.0,
    pan_deg: tuple[float, float] = (-90.0, 90.0),
    tilt_rows_deg: Sequence[float] = (30.0, 0.0, -30.0),
) -> np.ndarray:
    """(frames, 2) head angles (pan, tilt) in rad along a serpentine over the field, step_deg per frame.

    Rows sweep pan from left to right and back at the given tilts, joined by vertical moves; a run longer than the
    path goes back along it (ping-pong), so the head speed is constant and the motion smooth.
    """
    if frames < 1 or step_deg <= 0:
        raise ValueError("frames and step_deg must be positive")
    lo, hi = pan_deg
    corners = []
    for r, t in enumerate(tilt_rows_deg):
        a, b = (hi, lo) if r % 2 == 0 else (lo, hi)
        corners += [(a, t), (b, t)]
    pts = np.array(corners, float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    s = np.arange(frames) * step_deg
    s = np.abs((s + total) % (2 * total) - total)  # ping-pong along the path
    pan = np.interp(s, cum, pts[:, 0])
    tilt = np.interp(s, cum, pts[:, 1])
    return np.radians(np.stack([pan, tilt], axis=1))


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def open_world(scene: str):
    """A world with SimWorld's interface: 'synthetic' or an apes_sim scene name/path."""
    if scene == "synthetic":
        return SyntheticWorld(), "synthetic"

    from apes_sim.world import SimWorld  # here: pybullet loads (and prints its banner) only for a scene

    sc = load_scene(scene)
    return SimWorld(sc), str(getattr(sc, "name", scene))


def eval_scene(
    scene,
    frames: int = 300,
    params: DiscoveryParams | None = None,
    base_point: int = 0,
    step_deg: float = 2.0,
    progress: bool = False,
    world=None,
    depth_shadows: bool = False,
) -> dict:
    """Run the look-around sweep in a simulated scene and score coherent candidates per frame.

    scene: an apes_sim scene name or path, 'synthetic', or (with world=...) just a name for the report.
    depth_shadows: give discovery the range images with the projector shadows of the robot's depth camera
    (apes_sim.depth_sensor), as on the robot, instead of the simulator's exact ones.
    Returns {"recall", "precision", "candidates_per_frame", "frames", "scene", ...}.
    """
    own = world is None
    name = str(scene)
    if own:
        world, name = open_world(scene)
    try:
        if hasattr(world, "set_base_point"):
            world.set_base_point(base_point)
        path = serpentine_path(frames, step_deg)
        pipeline = None
        scores: list[FrameScore] = []
        ms: list[float] = []
        stability: VideoFigures | None = None
        purity = TrackPurity()
        breakdown = PrecisionBreakdown()
        t_start = time.perf_counter()
        for i, (pan, tilt) in enumerate(path):
            fr = world.render(float(pan), float(tilt))
            if pipeline is None:
                pipeline = DiscoveryPipeline(params, fr.camera)
                stability = VideoFigures(pipeline.params.track_window)
            depth = getattr(fr, "depth", None)
            if depth_shadows and depth is not None:
                depth = with_projector_shadows(depth, fr.camera.fx)
            res = pipeline.process(fr.rgb, fr.pan, fr.tilt, stamp=i * 0.1, depth=depth)
            ms.append(res.timings["total"])
            scores.append(score_result(res, fr.instance))
            purity.update(dominant_objects(res, fr.instance, scores[-1]))
            breakdown.update(res, scores[-1])
            stability.update(res)
            if progress and (i + 1) % 25 == 0:
                s = summarise(scores)
                _log(
                    f"[{name}] frame {i + 1}/{frames}: recall {s['recall']:.3f} precision {s['precision']:.3f} "
                    f"candidates/frame {s['candidates_per_frame']:.1f} ({time.perf_counter() - t_start:.0f} s)"
                )
    finally:
        if own:
            world.close()
    out = summarise(scores)
    out.update({"scene": name, "step_deg": step_deg, "pipeline_ms": float(np.mean(ms)) if ms else 0.0})
    out["track_purity"] = purity.purity
    out["precision_breakdown"] = breakdown.figures()
    if depth_shadows:
        out["depth_shadows"] = True
    if stability is not None:  # the video figures of the sweep, at the sim camera's 10 Hz
        fig = stability.figures(10.0)
        out.update({k: fig[k] for k in ("id_switches_per_minute", "mean_lifespan", "candidate_ids")})
    return out


def _overlap(a: np.ndarray, b: np.ndarray) -> float:
    inter = np.count_nonzero(a & b)
    return inter / max(1, min(np.count_nonzero(a), np.count_nonzero(b)))


class VideoFigures:
    """The stability figures of a frame sequence without ground truth (module docstring), accumulated per frame, with
    a breakdown of where the candidates come from: per segmentation level, per size (fraction of the image), touching
    the image border or not, and the quantiles of the ids' largest lifespans."""

    SIZE_BINS = (0.01, 0.02, 0.05, 0.2)  # upper edges of the size classes; the last class is open

    def __init__(self, track_window: int):
        self.counter = SwitchCounter(track_window)
        self.frames = 0
        self.candidates = 0
        self.best_life: dict[int, int] = {}
        self.ms: list[float] = []
        self.per_level: dict[int, int] = {}
        self.per_size = [0] * (len(self.SIZE_BINS) + 1)
        self.at_border = 0

    def update(self, res: FrameResult) -> None:
        self.ms.append(res.timings["total"])
        self.frames += 1
        self.candidates += len(res.candidates)
        borders = [touches_border(lv.graph.labels, lv.graph.n) for lv in res.levels]
        for c in res.candidates:
            self.best_life[c.id] = max(self.best_life.get(c.id, 0), c.lifespan)
            self.per_level[c.level] = self.per_level.get(c.level, 0) + 1
            frac = c.area_px / float(c.graph.input_shape[0] * c.graph.input_shape[1])
            self.per_size[int(np.searchsorted(self.SIZE_BINS, frac, side="right"))] += 1
            self.at_border += int(borders[c.level][c.label])
        self.counter.update(res)

    def figures(self, fps: float) -> dict:
        if self.frames == 0:
            raise ValueError("no frames")
        minutes = self.frames / fps / 60.0
        n = float(self.frames)
        edges = (0.0, *self.SIZE_BINS)
        lives = np.array(list(self.best_life.values()), float)
        return {
            "frames": self.frames,
            "mean_lifespan": float(lives.mean()) if lives.size else 0.0,
            "id_switches": self.counter.switches,
            "id_switches_per_minute": self.counter.switches / minutes,
            "candidates_per_frame": self.candidates / n,
            "candidate_ids": len(self.best_life),
            "pipeline_ms": float(np.mean(self.ms)),
            "breakdown": {
                "per_level": {str(k): v / n for k, v in sorted(self.per_level.items())},
                "per_size": {
                    (f">={lo:g}" if i == len(edges) - 1 else f"{lo:g}-{edges[i + 1]:g}"): v / n
                    for i, (lo, v) in enumerate(zip(edges, self.per_size, strict=True))
                },
                "at_border": self.at_border / n,
                "lifespan_quantiles": {
                    q: float(np.percentile(lives, int(q[1:]))) if lives.size else 0.0 for q in ("p10", "p50", "p90")
                },
            },
        }


def panning_head(start_deg: float, speed_deg_s: float, t: float, limits_deg=(-90.0, 90.0)) -> float:
    """Head pan (rad) at time t of a head sweeping from start_deg at speed_deg_s, back and forth between the
    limits (a triangle wave)."""
    lo, hi = limits_deg
    span = hi - lo
    s = (min(max(start_deg, lo), hi) - lo + speed_deg_s * t) % (2.0 * span)
    return math.radians(lo + (s if s <= span else 2.0 * span - s))


# The window of a --pan-window-speed-deg reading: this share of the frame's width and height.
PAN_WINDOW_FRAC = 5.0 / 6.0


class PanningWindow:
    """The view of a camera with the frame's focal length and PAN_WINDOW_FRAC of its size whose head pans back
    and forth (a triangle wave from pan_deg, speed_deg_s) as far as its view stays inside the frame, the frame
    being the view at (pan_deg, tilt_deg): each window image is the frame warped by the homography of that
    rotation, so a static thing keeps its direction exactly while it moves in the image. (A sliding crop is not a
    rotation: at 5 deg it would misplace the window's edges by 1 deg.)"""

    def __init__(self, frame: PinholeCamera, speed_deg_s: float, pan_deg: float = 0.0, tilt_deg: float = 0.0):
        if not math.isfinite(speed_deg_s) or speed_deg_s < 0:
            raise ValueError(f"the window's speed must be >= 0 deg/s, got {speed_deg_s}")
        self.frame = frame
        w = 2 * int(frame.width * PAN_WINDOW_FRAC / 2)
        h = 2 * int(frame.height * PAN_WINDOW_FRAC / 2)
        self.camera = PinholeCamera(w, h, frame.fx, frame.fy, w / 2.0, h / 2.0)
        self.speed = float(speed_deg_s)
        self.head = (math.radians(pan_deg), math.radians(tilt_deg))
        self.corners = np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])
        step = 0.05
        amplitude = 0.0
        while self._inside(math.radians(amplitude + step)) and self._inside(-math.radians(amplitude + step)):
            amplitude += step
        self.amplitude_deg = amplitude

    def _to_frame(self, dpan: float) -> np.ndarray:
        """(4, 2) frame pixels of the window's corners with the head turned by dpan (rad) from the frame's."""
        pan, tilt = pixels_to_directions(
            self.camera, self.corners[:, 0], self.corners[:, 1], self.head[0] + dpan, self.head[1]
        )
        u, v, _ = directions_to_pixels(self.frame, pan, tilt, self.head[0], self.head[1])
        return np.stack([u, v], axis=1)

    def _inside(self, dpan: float) -> bool:
        uv = self._to_frame(dpan)
        f = self.frame
        return bool(np.all(np.isfinite(uv)) and uv.min() >= 0 and np.all(uv.max(axis=0) <= (f.width, f.height)))

    def pan_at(self, t: float) -> float:
        """The head's turn from the frame's (rad) at time t."""
        a = self.amplitude_deg
        return panning_head(0.0, self.speed, t, (-a, a)) if self.speed > 0 and a > 0 else 0.0

    def at(self, rgb: np.ndarray, t: float) -> tuple[np.ndarray, float, float]:
        """The window's image at time t (s) and its head (pan, tilt) in rad."""
        dpan = self.pan_at(t)
        homography = cv2.getPerspectiveTransform(
            self.corners.astype(np.float32), self._to_frame(dpan).astype(np.float32)
        )
        size = (self.camera.width, self.camera.height)
        view = cv2.warpPerspective(
            rgb, homography, size, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE
        )
        return view, self.head[0] + dpan, self.head[1]


def eval_video(
    path: str,
    pan_deg: float = 0.0,
    tilt_deg: float = 0.0,
    params: DiscoveryParams | None = None,
    max_frames: int | None = None,
    hfov_deg: float = 58.0,
    progress: bool = False,
    pan_speed_deg: float = 0.0,
    pan_window_speed_deg: float | None = None,
    estimate_motion: bool = False,
) -> dict:
    """Candidate stability on a real video (camera: hfov_deg, square pixels), the head fixed at (pan_deg, tilt_deg)
    or, with pan_speed_deg, read as if it panned at that speed (deg/s, between -90 and +90 deg): the image stays
    what it is while the directions of its segments move, as a panning head's would if the world moved with it.
    With pan_window_speed_deg (not None) discovery sees the video through a PanningWindow instead, the head
    panning at that speed: the image moves and static things keep their direction, as on the robot. Compare with
    the window held still (speed 0): it is a smaller image than the whole frame.
    estimate_motion: discovery is given the head angles that ImageMotionHead estimates from the images (a moving
    camera that reports nothing) instead of the reading's own; with the window, the result also says how far the
    estimate strayed from the window's true pan (motion_error_deg: mean and largest)."""
    if pan_speed_deg and pan_window_speed_deg is not None:
        raise ValueError("choose one panning reading: pan_speed_deg or pan_window_speed_deg")
    if estimate_motion and pan_speed_deg:
        raise ValueError("estimate_motion reads the motion from the images: not with pan_speed_deg")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ValueError(f"cannot open video '{path}'")
    fps = cap.get(cv2.CAP_PROP_FPS)
    fps = fps if fps and math.isfinite(fps) and fps > 0 else 30.0
    tilt = math.radians(tilt_deg)
    pipeline = window = motion = None
    figures: VideoFigures | None = None
    motion_errors: list[float] = []
    try:
        while max_frames is None or (figures.frames if figures else 0) < max_frames:
            ok, bgr = cap.read()
            if not ok:
                break
            rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            if pipeline is None:
                h, w = rgb.shape[:2]
                vfov = 2.0 * math.degrees(math.atan(math.tan(math.radians(hfov_deg) / 2.0) * h / w))
                camera = PinholeCamera.from_fov(w, h, hfov_deg, vfov)
                if pan_window_speed_deg is not None:
                    window = PanningWindow(camera, pan_window_speed_deg, pan_deg, tilt_deg)
                    camera = window.camera
                pipeline = DiscoveryPipeline(params, camera)
                figures = VideoFigures(pipeline.params.track_window)
                if estimate_motion:
                    motion = ImageMotionHead(camera, math.radians(pan_deg), tilt)
            t = figures.frames / fps
            if window is not None:
                rgb, pan, tilt = window.at(rgb, t)
            else:
                pan = panning_head(pan_deg, pan_speed_deg, t) if pan_speed_deg else math.radians(pan_deg)
            if motion is not None:
                true_pan = pan
                pan, tilt = motion.update(rgb)
                if window is not None:
                    motion_errors.append(abs(math.degrees(pan - true_pan)))
            figures.update(pipeline.process(rgb, pan, tilt, stamp=t))
            if progress and figures.frames % 50 == 0:
                _log(
                    f"[video] frame {figures.frames}: candidates/frame {figures.candidates / figures.frames:.1f}, "
                    f"switches {figures.counter.switches}"
                )
    finally:
        cap.release()
    if figures is None or figures.frames == 0:
        raise ValueError(f"no frames could be read from '{path}'")
    out = {"video": str(path), "fps_video": fps, "pan_speed_deg": pan_speed_deg, "estimate_motion": estimate_motion}
    if window is not None and motion is not None:
        out["motion_error_deg"] = {"mean": float(np.mean(motion_errors)), "max": float(np.max(motion_errors))}
    if window is not None:
        out.update(
            pan_window_speed_deg=pan_window_speed_deg,
            window=[window.camera.width, window.camera.height],
            window_pan_amplitude_deg=window.amplitude_deg,
        )
    out.update(figures.figures(fps))
    return out


def eval_bag(path: str, params: DiscoveryParams | None = None, max_frames: int | None = None, progress=False) -> dict:
    """The video figures of discovery rerun on a recorded mission's camera images (/camera/rgb/image_raw), each at
    the head angles of its stamp (/joint_states, interpolated) through the recorded camera (/camera/rgb/camera_info)
    and, as the discovery node does when range_jump is on, with the registered depth image nearest its stamp within
    the node's depth_match_s (/camera/depth_registered/image_raw, where recorded; frames_with_depth counts them).
    Tracks are reset when a base point's exploration starts (its first "exploring" on /exploration/state), as the
    exploration node resets the discovery node's. Frames whose head angles are not known within 0.1 s are skipped
    (counted in frames_skipped).

    Where the live node's /discovery/candidates were recorded, as_recorded counts the replayed frames that found
    the same candidates as the node at that stamp (as many, of the same pixel areas): how faithful the replay is
    (a frame the recorder lost, or a reset a frame earlier or later than the node's, parts them for a while)."""
    from apes_common.depth import DepthBuffer, depth_metres
    from apes_common.geometry import HeadAngleHistory
    from apes_common.image_conversion import ImageEncodingError, image_to_numpy, to_rgb8
    from apes_eval.bag_eval import (
        CAMERA_INFO,
        CANDIDATES,
        DEPTH,
        IMAGE,
        JOINTS,
        STATE,
        BagError,
        camera_from_info,
        exploring_base_point,
        head_angles,
        open_bag,
        stamp_s,
    )
    from attentive_robot.node_params import DiscoveryNodeParams

    params = params or DiscoveryParams()
    reader = open_bag(path)
    history = HeadAngleHistory(max_samples=10**7)
    camera = None
    resets: list[float] = []
    started: set[int | None] = set()
    pipeline = None
    figures: VideoFigures | None = None
    counts = {"skipped": 0, "with_depth": 0, "bad_depth": 0}
    stamps: list[float] = []
    # The node pairs each image with the depth image nearest its stamp; in a bag the depth image of a stamp may come
    # just after its colour image, so an image waits here until a depth image at or past its stamp is read.
    depths = DepthBuffer(DiscoveryNodeParams().depth_match_s, max_len=10)
    pending: list = []  # (bag time s, image message), oldest first
    latest_depth = -math.inf
    recorded: dict[int, list[int]] = {}  # the live node's candidate areas by stamp (us)
    as_recorded = {"frames": 0, "same_candidates": 0}

    def process(bag_s: float, msg) -> None:
        nonlocal pipeline, figures
        t = stamp_s(msg)
        live = recorded.pop(round(t * 1e6), None)
        head = history.at(t, max_extrapolation=0.1)
        try:
            rgb = to_rgb8(msg)
        except ImageEncodingError:
            head = None
        if head is None:
            counts["skipped"] += 1
            return
        if pipeline is None:
            h, w = rgb.shape[:2]
            cam = camera or PinholeCamera.from_fov(w, h, 58.0, 45.0)
            pipeline = DiscoveryPipeline(params, cam)
            figures = VideoFigures(pipeline.params.track_window)
        while resets and resets[0] <= bag_s:
            resets.pop(0)
            pipeline.reset()
        depth = None
        depth_msg = depths.nearest(t, wait=False) if params.range_jump > 0 else None
        if depth_msg is not None:
            try:
                depth = depth_metres(image_to_numpy(depth_msg))
            except ValueError:  # a bad depth image: the frame goes on without it, as in the node
                counts["bad_depth"] += 1
            if depth is not None and depth.shape != rgb.shape[:2]:
                depth = None
                counts["bad_depth"] += 1
        counts["with_depth"] += depth is not None
        result = pipeline.process(rgb, head[0], head[1], stamp=t, depth=depth)
        figures.update(result)
        stamps.append(t)
        if live is not None:
            as_recorded["frames"] += 1
            as_recorded["same_candidates"] += sorted(int(c.area_px) for c in result.candidates) == live
        if progress and figures.frames % 50 == 0:
            _log(f"[bag] frame {figures.frames}: candidates/frame {figures.candidates / figures.frames:.1f}")

    def flush(bag_s: float, everything: bool = False) -> None:
        while pending and (everything or stamp_s(pending[0][1]) <= latest_depth or pending[0][0] < bag_s - 1.0):
            if max_frames is not None and figures is not None and figures.frames >= max_frames:
                pending.clear()
                return
            process(*pending.pop(0))

    try:
        conns = {c.topic: c for c in reader.connections}
        for need in (IMAGE, JOINTS):
            if need not in conns:
                raise BagError(path, f"no {need} recorded")
        # First the head angles, the camera and the base points' starts; then the images at their stamps.
        first = [conns[t] for t in (JOINTS, CAMERA_INFO, STATE, CANDIDATES) if t in conns]
        for conn, bag_ns, raw in reader.messages(connections=first):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == JOINTS:
                head = head_angles(msg)
                if head is not None:
                    history.add(stamp_s(msg), *head)
            elif conn.topic == CANDIDATES:
                recorded[round(stamp_s(msg) * 1e6)] = sorted(int(c.area_px) for c in msg.candidates)
            elif conn.topic == CAMERA_INFO and camera is None:
                camera = camera_from_info(msg)
            elif conn.topic == STATE and msg.data.startswith("exploring"):
                base_point = exploring_base_point(msg.data)
                if base_point not in started:  # a base point's first "exploring": its exploration starts
                    started.add(base_point)
                    resets.append(bag_ns * 1e-9)
        with_depth = DEPTH in conns and params.range_jump > 0
        streams = [conns[IMAGE]] + ([conns[DEPTH]] if with_depth else [])
        for conn, bag_ns, raw in reader.messages(connections=streams):
            if max_frames is not None and figures is not None and figures.frames >= max_frames:
                break
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == DEPTH:
                latest_depth = max(latest_depth, stamp_s(msg))
                depths.add(stamp_s(msg), msg)
            else:
                pending.append((bag_ns * 1e-9, msg))
            flush(bag_ns * 1e-9, everything=not with_depth)
        flush(math.inf, everything=True)
    finally:
        reader.close()
    if figures is None or figures.frames == 0:
        raise BagError(path, f"no {IMAGE} frame with head angles at its stamp")
    span = stamps[-1] - stamps[0]
    fps = (len(stamps) - 1) / span if span > 0 else 10.0
    out = {"bag": str(path), "fps_video": fps, "frames_skipped": counts["skipped"]}
    out.update(frames_with_depth=counts["with_depth"], bad_depth_images=counts["bad_depth"])
    if as_recorded["frames"]:
        as_recorded["share"] = as_recorded["same_candidates"] / as_recorded["frames"]
        out["as_recorded"] = as_recorded
    out.update(figures.figures(fps))
    return out


@dataclass
class _Seen:
    """A reported candidate's last mask (working resolution) and where the head looked then."""

    level: int
    mask: np.ndarray
    head: tuple[float, float]
    grid: object  # attentive_robot.discovery.rag.PixelGrid of its level
    frame: int = -1  # the frame it was lost in (lost candidates)


def warp_mask(seen: _Seen, head: tuple[float, float], grid) -> np.ndarray:
    """A mask seen at another head direction, moved to where its pixels' directions lie in an image taken at `head`
    through `grid` (same working resolution): pixels out of that view drop out. Unchanged when the head did not move.
    """
    if seen.head == head and seen.grid is grid:
        return seen.mask
    ys, xs = np.nonzero(seen.mask)
    cam_old, cam_new = seen.grid.camera, grid.camera
    pan, tilt = pixels_to_directions(cam_old, seen.grid.centre_x[xs], seen.grid.centre_y[ys], *seen.head)
    u, v, in_front = directions_to_pixels(cam_new, pan, tilt, *head)
    ok = in_front & (u > -0.5) & (u < cam_new.width - 0.5) & (v > -0.5) & (v < cam_new.height - 0.5)
    # Input pixel X belongs to working pixel floor(X * w / W) (the masks' convention, rag.py).
    cols = (np.round(u[ok]).astype(np.int64) * grid.width) // cam_new.width
    rows = (np.round(v[ok]).astype(np.int64) * grid.height) // cam_new.height
    out = np.zeros((grid.height, grid.width), bool)
    out[np.clip(rows, 0, grid.height - 1), np.clip(cols, 0, grid.width - 1)] = True
    return out


class SwitchCounter:
    """Counts candidate id switches: a candidate id reported for the first time whose mask overlaps, by at least half
    of the smaller mask, the last mask of a candidate of the same level that stopped being reported within the last
    `window` frames and has not come back. Each lost id is replaced at most once. Memory: the lost candidates of the
    last `window` frames only.

    Masks are compared in the world: when the head turned between the two frames, the lost candidate's mask is moved
    to where its directions lie in the new image (`warp_mask`), so a new candidate where the image shows something
    else after a head movement is no switch, and one where the lost candidate's surface now lies is one. With a
    still head this is the plain image overlap.
    """

    def __init__(self, window: int):
        self.window = window
        self.frame = -1
        self.switches = 0
        self._reported: set[int] = set()  # ever reported (candidate ids never repeat once dropped from here)
        self._last: dict[int, _Seen] = {}  # id -> its mask of the last frame
        self._lost: dict[int, _Seen] = {}  # id -> its last mask, with the frame it was lost in

    def update(self, result: FrameResult) -> int:
        self.frame += 1
        head = (result.head_pan, result.head_tilt)
        now = {c.id: c for c in result.candidates}
        for cid, seen in self._last.items():
            if cid not in now:
                seen.frame = self.frame
                self._lost[cid] = seen
        new = 0
        for cid, c in now.items():
            self._lost.pop(cid, None)  # back within the window: no switch
            if cid in self._reported:
                continue
            self._reported.add(cid)
            mask = c.graph.labels == c.label
            for lid, old in list(self._lost.items()):
                if old.level == c.level and _overlap(warp_mask(old, head, c.graph.grid), mask) >= 0.5:
                    del self._lost[lid]
                    new += 1
                    break
        self._last = {cid: _Seen(c.level, c.graph.labels == c.label, head, c.graph.grid) for cid, c in now.items()}
        self._lost = {k: v for k, v in self._lost.items() if self.frame - v.frame < self.window}
        self.switches += new
        return new


# ------------------------------------------------------------------------------------------------------ CLI


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="apes_eval.discovery", description=__doc__.split("\n")[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--scene", help="apes_sim scene name or path, or 'synthetic'")
    src.add_argument("--video", help="a video file for the stability evaluation")
    src.add_argument("--bag", help="a recorded mission: discovery rerun on its camera images")
    ap.add_argument(
        "--frames",
        type=int,
        default=None,
        help="frames to run (scene: default 300, one sweep at 2 deg/frame; video: default all)",
    )
    ap.add_argument("--step-deg", type=float, default=2.0, help="head motion per frame along the sweep")
    ap.add_argument("--pan-deg", type=float, default=0.0)
    ap.add_argument("--tilt-deg", type=float, default=0.0)
    ap.add_argument("--pan-speed-deg", type=float, default=0.0, help="video: read as if the head panned (deg/s)")
    ap.add_argument(
        "--pan-window-speed-deg",
        type=float,
        default=None,
        help="video: seen through a window panning across it (deg/s; 0: held still), the head to match",
    )
    ap.add_argument(
        "--estimate-motion",
        action="store_true",
        help="video: the head angles estimated from the image motion (a moving camera that reports none)",
    )
    ap.add_argument("--thesis", action="store_true", help="the literal thesis parameters (640x480, no merging)")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    params = DiscoveryParams.thesis() if args.thesis else DiscoveryParams()
    try:
        if args.frames is not None and args.frames < 1:
            raise ValueError(f"--frames must be >= 1, got {args.frames}")
        if args.scene is not None:
            out = eval_scene(
                args.scene, frames=args.frames or 300, params=params, step_deg=args.step_deg, progress=True
            )
        elif args.bag is not None:
            out = eval_bag(args.bag, params=params, max_frames=args.frames, progress=True)
        else:
            out = eval_video(
                args.video,
                args.pan_deg,
                args.tilt_deg,
                params=params,
                max_frames=args.frames,
                progress=True,
                pan_speed_deg=args.pan_speed_deg,
                pan_window_speed_deg=args.pan_window_speed_deg,
                estimate_motion=args.estimate_motion,
            )
    except Exception as exc:  # one-line error, non-zero exit (DESIGN: CLI contract)
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    out["params"] = "thesis" if args.thesis else "default"
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
