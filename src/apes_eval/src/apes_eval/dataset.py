"""Dataset capture in simulation: the robot collects its own training images for the object recogniser.

At each base point of an apes_sim scene the head sweeps its reachable field (a serpentine, `sweep_path`) while the
discovery pipeline runs on every frame, as it would on the robot, so that its tracks become coherent. Every
`every`-th frame gives crops, all cut with `object_recognition.crops.crop` (the recogniser's own run-time crop):

- `gt`: each ground-truth object that is not a room surface (`wall`, `floor`, `ceiling`), whose instance mask
  covers at least `min_visible_frac` of the image (DESIGN's visibility threshold, 0.5%) and that is not mostly cut
  off by the image border, from its mask's bounding box -> folder = its label. "Cut off" (kept simple): the mask
  touches the border and covers less than `border_keep_frac` (60%) of the largest area the object has in any frame
  of the base point's sweep;
- `cand`: each discovery candidate of the frame, from its bounding box. Its true object is the GT object with
  IoU(candidate mask, object mask) >= 0.5 (DESIGN's definition) -> folder = that object's label, `unknown` when
  there is none or it is a room surface;
- `part` (`unknown`): a random sub-box of a visible object's mask bounding box covering 15-45% of it, with
  IoU(sub-box, object mask) < 0.5 and at least half of its pixels on the object: a piece, not the object;
- `surface` (`unknown`): a random box whose pixels are at least 90% one room surface (one wall, the floor, ...).

A label outside `classes` (default: every non-surface label of the scene) goes to `unknown`. At most `per_class`
crops per class and base point are kept, chosen with numpy's default_rng((seed, base point)), so big or always
visible classes do not swamp small ones; the same scene, arguments and seed give the same files.

Layout (docs/design.md, "Storage"): ImageFolder `<out>/<label>/<scene>_bp<b>_f<frame>_<source>_<n>.png`
(n: the crop's index among those of its source in that frame) and `<out>/manifest.json`, a list of records
{file (relative to out), scene, base_point, frame, pan, tilt (rad), source, label, object_id (-1: none),
object_label (the GT label before mapping, "" for none), bbox [x, y, w, h] px, and for `gt` and `cand` crops of an
object, size_m: the view's metric size (`view_size_m`; absent where the depth image has no range)}, sorted by file.
A capture adds to an existing folder (several scenes into one dataset); each base point is committed on its own
(its files, then the manifest, written atomically, then the files of the records it replaced that it did not
rewrite, and class folders left empty), so a recapture of a scene's base point replaces it and a failure keeps the
base points before it. Scenes are told apart by their `name`.

View sizes: `size_m` is the measure the place model's class-size rule compares a node with (spm.scene_model, rule
7); `./apes train` keeps each class's median over its `cand` crops in the bundle. `./apes dataset sizes --data DIR
[--scene S ...]` adds it to the records of a dataset captured before it existed, rendering each record's frame again
(default scenes: those of the shipped model's training set, apes_eval.recognition.training_scenes).

Run: `./apes dataset capture --scene S --out DIR [--base-points 0,1] [--frames N] [--per-class N] [--seed S]
[--every K] [--classes a,b]`: progress is logged, the summary is one JSON object; bad arguments or inputs are an
error before anything is written.
"""

from __future__ import annotations

import json
import logging
import math
import re
import tempfile
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from apes_common.depth import region_range
from apes_common.files import write_atomic
from apes_common.geometry import PinholeCamera
from apes_eval.discovery_scene import serpentine_path
from apes_sim.scene import Scene, load_scene
from apes_sim.world import SimWorld
from attentive_robot.discovery.pipeline import DiscoveryParams, DiscoveryPipeline, FrameResult
from object_recognition.crops import crop, mask_bbox

UNKNOWN = "unknown"
SURFACE_LABELS = frozenset({"wall", "floor", "ceiling"})
SOURCES = ("gt", "cand", "part", "surface")
MANIFEST = "manifest.json"
MIN_BOX_PX = 8  # smallest side of a part or surface box, px
ROW_OVERLAP = 0.25  # neighbouring sweep rows share this fraction of the vertical field of view
_ATTEMPTS = 12  # random boxes tried per part or surface patch


# ------------------------------------------------------------------------------------------------------- the sweep


def sweep_rows_deg(tilt_limits_deg: Sequence[float], vfov_deg: float, overlap: float = ROW_OVERLAP) -> list[float]:
    """Tilts (deg, top row first) of the sweep rows: the images of the rows cover the tilt range of the limits, one
    row's image overlapping the next by `overlap` of the vertical field of view; the rows lie within the limits."""
    lo, hi = (float(a) for a in tilt_limits_deg)
    top, bottom = hi - vfov_deg / 2.0, lo + vfov_deg / 2.0
    if top <= bottom:  # the limits span less than one image: one row in the middle
        return [(lo + hi) / 2.0]
    n = math.ceil((top - bottom) / (vfov_deg * (1.0 - overlap)) - 1e-9) + 1
    return [float(t) for t in np.linspace(top, bottom, n)]


def sweep_path(scene: Scene, frames: int | None = None, step_deg: float = 2.0) -> np.ndarray:
    """(frames, 2) head angles (pan, tilt) in rad: the serpentine (apes_eval.discovery_scene.serpentine_path) over
    the scene's pan limits at the rows of `sweep_rows_deg`, step_deg per frame. frames None: one pass of the path."""
    if step_deg <= 0 or not math.isfinite(step_deg):
        raise ValueError(f"step_deg must be a positive number, got {step_deg}")
    rows = sweep_rows_deg(scene.head.tilt_limits_deg, scene.camera.vfov_deg)
    pan_lo, pan_hi = (float(a) for a in scene.head.pan_limits_deg)
    length = len(rows) * (pan_hi - pan_lo) + abs(rows[0] - rows[-1])
    if frames is None:
        frames = int(length // step_deg + 1e-9) + 1
    if frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    if length <= 0:  # a head that cannot move: one direction
        return np.tile(np.radians([[pan_lo, rows[0]]]), (frames, 1))
    return serpentine_path(frames, step_deg, (pan_lo, pan_hi), rows)


# ------------------------------------------------------------------------------------------------------- crops


@dataclass
class _Item:
    """One crop to be: where it comes from, its box and its labels."""

    frame: int
    pan: float
    tilt: float
    source: str
    n: int
    bbox: tuple[int, int, int, int]
    object_id: int
    object_label: str
    area: int = 0  # gt: mask pixels in this frame
    touches_border: bool = False  # gt
    label: str = UNKNOWN
    size_m: float = math.nan  # gt and cand of an object: view_size_m

    def name(self, scene: str, bp: int) -> str:
        return f"{scene}_bp{bp}_f{self.frame:04d}_{self.source}_{self.n}.png"


def view_size_m(depth: np.ndarray, instance: np.ndarray, object_id: int, bbox, camera: PinholeCamera) -> float:
    """The metric size (m) of one view of an object: its range (apes_common.depth.region_range over the object's
    pixels inside bbox, as the spm node ranges a candidate) times 2 tan of the larger angular half-extent of bbox,
    the measure of spm.scene_model's rule 7. NaN when the range is unknown."""
    x, y, w, h = (int(v) for v in bbox)
    mask = np.zeros(instance.shape, dtype=bool)
    mask[y : y + h, x : x + w] = instance[y : y + h, x : x + w] == object_id
    rng = region_range(depth, mask, camera)
    half_w = (math.atan((x + w - camera.cx) / camera.fx) - math.atan((x - camera.cx) / camera.fx)) / 2.0
    half_h = (math.atan((y + h - camera.cy) / camera.fy) - math.atan((y - camera.cy) / camera.fy)) / 2.0
    return float(rng * 2.0 * math.tan(max(half_w, half_h)))


def _sized(record: dict) -> bool:
    """Whether a record is of the kind that carries size_m (a gt or cand crop of an object, not a surface)."""
    return (
        record.get("source") in ("gt", "cand")
        and int(record.get("object_id", -1)) >= 0
        and record.get("object_label", "") not in SURFACE_LABELS
    )


def _touches_border(bbox, width: int, height: int) -> bool:
    x, y, w, h = bbox
    return x <= 0 or y <= 0 or x + w >= width or y + h >= height


def _candidate_objects(result: FrameResult, gt_ids: np.ndarray, n_ids: int, iou: float) -> dict[int, int]:
    """{candidate index: GT id with IoU >= iou, or -1}, from one contingency table per segmentation level.

    gt_ids: (H*W,) GT id + 1 per pixel (0: nothing drawn)."""
    gt_area = np.bincount(gt_ids, minlength=n_ids + 1)
    by_level: dict[int, list[int]] = defaultdict(list)
    for i, c in enumerate(result.candidates):
        by_level[c.level].append(i)
    out: dict[int, int] = {}
    for level, members in by_level.items():
        graph = result.levels[level].graph
        labels = graph.label_image().ravel().astype(np.int64)
        table = np.bincount(labels * (n_ids + 1) + gt_ids, minlength=graph.n * (n_ids + 1)).reshape(graph.n, -1)
        for i in members:
            row = table[result.candidates[i].label]
            ratio = row / np.maximum(row.sum() + gt_area - row, 1)
            ratio[0] = 0.0  # pixels of no object
            best = int(np.argmax(ratio))
            out[i] = best - 1 if ratio[best] >= iou else -1
    return out


def _part_box(rng, mask: np.ndarray, bbox, area_frac: tuple[float, float], iou: float):
    """A random sub-box of bbox covering area_frac of it, at least half on the mask, IoU with the mask < iou."""
    x, y, w, h = bbox
    mask_area = int(mask.sum())
    for _ in range(_ATTEMPTS):
        a = rng.uniform(*area_frac)
        fw = rng.uniform(a, 1.0)  # fh = a / fw <= 1
        bw, bh = int(round(fw * w)), int(round(a / fw * h))
        if min(bw, bh) < MIN_BOX_PX or not area_frac[0] <= bw * bh / (w * h) <= area_frac[1]:
            continue
        bx, by = x + int(rng.integers(0, w - bw + 1)), y + int(rng.integers(0, h - bh + 1))
        inter = int(mask[by : by + bh, bx : bx + bw].sum())
        if inter >= 0.5 * bw * bh and inter / (bw * bh + mask_area - inter) < iou:
            return bx, by, bw, bh
    return None


def _surface_box(rng, instance: np.ndarray, surface_ids: np.ndarray, purity: float):
    """(box, surface id) of a random box whose pixels are >= purity one surface, or None."""
    height, width = instance.shape
    for _ in range(_ATTEMPTS):
        bw = int(round(rng.uniform(0.08, 0.25) * width))
        bh = min(height, int(round(bw * rng.uniform(0.7, 1.4))))
        if min(bw, bh) < MIN_BOX_PX or bw > width:
            continue
        bx, by = int(rng.integers(0, width - bw + 1)), int(rng.integers(0, height - bh + 1))
        ids, counts = np.unique(instance[by : by + bh, bx : bx + bw], return_counts=True)
        best = int(np.argmax(counts))
        if ids[best] in surface_ids and counts[best] >= purity * bw * bh:
            return (bx, by, bw, bh), int(ids[best])
    return None


# ------------------------------------------------------------------------------------------------------- manifest


def read_manifest(out_dir: str | Path) -> list[dict]:
    """The records of `<out_dir>/manifest.json` ([] when there is none); ValueError when it is not a manifest."""
    path = Path(out_dir) / MANIFEST
    if not path.exists():
        return []
    try:
        records = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read the manifest: {' '.join(str(exc).split())}") from None
    if not isinstance(records, list) or not all(
        isinstance(r, dict) and isinstance(r.get("file"), str) and "scene" in r and "base_point" in r for r in records
    ):
        raise ValueError(f"{path}: not a capture manifest (a list of records with file, scene, base_point)")
    return records


def _inside(root: Path, rel: str) -> Path | None:
    """root / rel when it names a .png inside root (a manifest is data: never delete outside the dataset)."""
    path = (root / rel).resolve()
    return path if path.suffix == ".png" and root.resolve() in path.parents else None


def _commit(out: Path, scene: str, bp: int, files: list[tuple[str, bytes]], records: list[dict]) -> list[dict]:
    """Write one base point's crops and the merged manifest; remove what the replaced records left behind."""
    old = read_manifest(out)
    replaced = [r for r in old if r["scene"] == scene and r["base_point"] == bp]
    merged = sorted(
        [r for r in old if not (r["scene"] == scene and r["base_point"] == bp)] + records, key=lambda r: r["file"]
    )
    fresh: list[Path] = []  # files this commit creates: removed again if it fails before the manifest is written
    try:
        for rel, data in files:
            path = out / rel
            path.parent.mkdir(exist_ok=True)
            if not path.exists():
                fresh.append(path)
            write_atomic(path, data)
        write_atomic(out / MANIFEST, json.dumps(merged, indent=1) + "\n")
    except BaseException:
        for path in fresh:
            path.unlink(missing_ok=True)
            _remove_if_empty(path.parent)
        raise
    written = {rel for rel, _ in files}
    for r in replaced:
        path = _inside(out, r["file"])
        if path is not None and r["file"] not in written:
            path.unlink(missing_ok=True)
            _remove_if_empty(path.parent)  # a class folder left empty (ImageFolder refuses empty classes)
    return merged


# ------------------------------------------------------------------------------------------------------- capture


log = logging.getLogger(__name__)


def _prepare_out(out: Path) -> bool:
    """Create out (True when this call created it) and check it is a writable folder with a readable manifest."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: exists and is not a folder")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        if created:
            _remove_if_empty(out)
        raise ValueError(f"{out}: cannot write there: {exc.strerror or exc}") from None
    try:
        read_manifest(out)
    except ValueError:
        if created:
            _remove_if_empty(out)
        raise
    return created


def _remove_if_empty(path: Path) -> None:
    try:
        path.rmdir()
    except OSError:
        pass


def _check_args(scene: Scene, base_points, classes, frames, every, per_class, min_visible_frac, border_keep_frac):
    n = len(scene.base_points)
    bps = list(range(n)) if base_points is None else [int(b) for b in base_points]
    if not bps:
        raise ValueError("no base points given")
    for b in bps:
        if not 0 <= b < n:
            raise ValueError(f"base point {b} is not in scene {scene.name!r} (it has {n}: 0..{n - 1})")
    if len(set(bps)) != len(bps):
        raise ValueError(f"base points repeat: {bps}")
    if classes is not None:
        classes = [str(c) for c in classes]
        if not classes:
            raise ValueError("classes is empty (None: the scene's object labels)")
        for c in classes:
            if not re.fullmatch(r"[A-Za-z0-9_.+-]+", c) or c in (".", ".."):
                raise ValueError(f"class {c!r} is not a usable folder name")
    if frames is not None and frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    if per_class < 1:
        raise ValueError(f"per_class must be >= 1, got {per_class}")
    if not 0.0 <= min_visible_frac < 1.0:
        raise ValueError(f"min_visible_frac must be in [0, 1), got {min_visible_frac}")
    if not 0.0 <= border_keep_frac <= 1.0:
        raise ValueError(f"border_keep_frac must be in [0, 1], got {border_keep_frac}")
    return bps, classes


def capture(
    scene: Scene | str | Path,
    out_dir: str | Path,
    base_points: Sequence[int] | None = None,
    *,
    classes: Sequence[str] | None = None,
    frames: int | None = None,
    step_deg: float = 2.0,
    every: int = 4,
    per_class: int = 150,
    seed: int = 0,
    min_visible_frac: float = 0.005,
    border_keep_frac: float = 0.6,
    iou: float = 0.5,
    parts_per_frame: int = 2,
    surfaces_per_frame: int = 2,
    part_area: tuple[float, float] = (0.15, 0.45),
    surface_purity: float = 0.9,
    discovery_params: DiscoveryParams | None = None,
    progress: bool = False,
) -> dict:
    """Capture crops at the given base points of a scene (None: all) into the ImageFolder dataset at out_dir.

    frames: per base point (None: one pass of `sweep_path` at step_deg per frame); crops come from every `every`-th
    frame. Returns {"scene", "base_points", "frames" (per base point), "crops", "per_class": {label: crops written
    by this call}, "out", "wall_s", "dataset_per_class" (the whole dataset afterwards), ...}. Raises SceneError or
    ValueError before anything is written when an argument or input is bad.
    """
    t_start = time.perf_counter()
    sc = scene if isinstance(scene, Scene) else load_scene(scene)
    bps, classes = _check_args(sc, base_points, classes, frames, every, per_class, min_visible_frac, border_keep_frac)
    path = sweep_path(sc, frames, step_deg)
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", sc.name)
    out = Path(out_dir)
    created = _prepare_out(out)
    per_class_total: Counter = Counter()
    merged: list[dict] = read_manifest(out)
    committed = False
    try:
        with SimWorld(sc) as world:
            keep = (
                set(classes)
                if classes is not None
                else {o.label for o in world.objects() if o.label not in SURFACE_LABELS}
            )
            keep.discard(UNKNOWN)
            for bp in bps:
                files, records = _capture_base_point(
                    world,
                    name,
                    bp,
                    path,
                    keep,
                    every,
                    per_class,
                    seed,
                    min_visible_frac,
                    border_keep_frac,
                    iou,
                    parts_per_frame,
                    surfaces_per_frame,
                    part_area,
                    surface_purity,
                    discovery_params,
                    progress,
                )
                merged = _commit(out, name, bp, files, records)
                committed = True
                per_class_total.update(r["label"] for r in records)
                if progress:
                    log.info(f"[{name} bp{bp}] wrote {len(records)} crops ({time.perf_counter() - t_start:.0f} s)")
    except BaseException:
        if created and not committed:
            _remove_if_empty(out)
        raise
    return {
        "scene": name,
        "base_points": bps,
        "frames": int(len(path)),
        "every": every,
        "crops": int(sum(per_class_total.values())),
        "per_class": dict(sorted(per_class_total.items())),
        "per_class_cap": per_class,
        "seed": seed,
        "out": str(out),
        "dataset_crops": len(merged),
        "dataset_per_class": dict(sorted(Counter(r.get("label", UNKNOWN) for r in merged).items())),
        "wall_s": round(time.perf_counter() - t_start, 2),
    }


def _capture_base_point(
    world: SimWorld,
    name: str,
    bp: int,
    path: np.ndarray,
    keep: set[str],
    every: int,
    per_class: int,
    seed: int,
    min_visible_frac: float,
    border_keep_frac: float,
    iou: float,
    parts_per_frame: int,
    surfaces_per_frame: int,
    part_area,
    surface_purity: float,
    params: DiscoveryParams | None,
    progress: bool,
) -> tuple[list[tuple[str, bytes]], list[dict]]:
    """Sweep one base point; (files [(relative path, PNG bytes)], manifest records) of the crops it keeps."""
    world.set_base_point(bp)
    rng = np.random.default_rng((seed, bp))
    objects = {o.id: o for o in world.objects()}
    n_ids = max(objects) + 1
    labels = [objects[i].label if i in objects else "" for i in range(n_ids)]
    surface_ids = np.array([i for i in range(n_ids) if labels[i] in SURFACE_LABELS], dtype=np.int64)
    cam = world.camera
    min_px = min_visible_frac * cam.width * cam.height
    rate = world.scene.camera.rate_hz
    pipeline = DiscoveryPipeline(params, cam)
    max_area = np.zeros(n_ids, np.int64)
    items: list[_Item] = []
    images: dict[int, np.ndarray] = {}
    t0 = time.perf_counter()
    for i, (pan, tilt) in enumerate(path):
        fr = world.render(float(pan), float(tilt))
        res = pipeline.process(fr.rgb, fr.pan, fr.tilt, stamp=i / rate, depth=getattr(fr, "depth", None))
        gt_ids = fr.instance.ravel().astype(np.int64) + 1
        area = np.bincount(gt_ids, minlength=n_ids + 1)[1:]
        np.maximum(max_area, area, out=max_area)
        if progress and (i + 1) % 50 == 0:
            log.info(f"[{name} bp{bp}] frame {i + 1}/{len(path)} ({time.perf_counter() - t0:.0f} s)")
        if i % every:
            continue
        new: list[_Item] = []
        visible = [j for j in range(n_ids) if area[j] >= max(min_px, 1) and labels[j] not in SURFACE_LABELS]
        masks = {j: fr.instance == j for j in visible}
        for n, j in enumerate(visible):
            box = mask_bbox(masks[j])
            new.append(
                _Item(
                    i,
                    fr.pan,
                    fr.tilt,
                    "gt",
                    n,
                    box,
                    j,
                    labels[j],
                    int(area[j]),
                    _touches_border(box, cam.width, cam.height),
                )
            )
        for n, (k, j) in enumerate(sorted(_candidate_objects(res, gt_ids, n_ids, iou).items())):
            new.append(
                _Item(i, fr.pan, fr.tilt, "cand", n, tuple(res.candidates[k].bbox), j, labels[j] if j >= 0 else "")
            )
        for it in new:
            if it.object_id >= 0 and it.object_label not in SURFACE_LABELS:
                it.size_m = view_size_m(fr.depth, fr.instance, it.object_id, it.bbox, fr.camera)
        n = 0
        for _ in range(parts_per_frame if visible else 0):
            j = visible[int(rng.integers(len(visible)))]
            box = _part_box(rng, masks[j], mask_bbox(masks[j]), part_area, iou)
            if box is not None:
                new.append(_Item(i, fr.pan, fr.tilt, "part", n, box, j, labels[j]))
                n += 1
        n = 0
        for _ in range(surfaces_per_frame if surface_ids.size else 0):
            found = _surface_box(rng, fr.instance, surface_ids, surface_purity)
            if found is not None:
                new.append(_Item(i, fr.pan, fr.tilt, "surface", n, found[0], found[1], labels[found[1]]))
                n += 1
        if new:
            items += new
            images[i] = fr.rgb
    # Labels, then the cap per class.
    kept: list[_Item] = []
    for it in items:
        if it.source == "gt" and it.touches_border and it.area < border_keep_frac * max_area[it.object_id]:
            continue  # mostly cut off by the image border
        whole = it.source in ("gt", "cand") and it.object_label not in SURFACE_LABELS
        it.label = it.object_label if whole and it.object_label in keep else UNKNOWN
        kept.append(it)
    by_class: dict[str, list[_Item]] = defaultdict(list)
    for it in kept:
        by_class[it.label].append(it)
    chosen: list[_Item] = []
    for label in sorted(by_class):
        group = by_class[label]
        if len(group) > per_class:
            group = [group[k] for k in sorted(rng.choice(len(group), per_class, replace=False))]
        chosen += group
    files: list[tuple[str, bytes]] = []
    records: list[dict] = []
    for it in chosen:
        rel = f"{it.label}/{it.name(name, bp)}"
        ok, png = cv2.imencode(".png", cv2.cvtColor(crop(images[it.frame], it.bbox), cv2.COLOR_RGB2BGR))
        if not ok:
            raise RuntimeError(f"cannot encode {rel} as PNG")
        files.append((rel, png.tobytes()))
        records.append(
            {
                "file": rel,
                "scene": name,
                "base_point": bp,
                "frame": it.frame,
                "pan": round(float(it.pan), 6),
                "tilt": round(float(it.tilt), 6),
                "source": it.source,
                "label": it.label,
                "object_id": int(it.object_id),
                "object_label": it.object_label,
                "bbox": [int(v) for v in it.bbox],
            }
        )
        if math.isfinite(it.size_m):
            records[-1]["size_m"] = round(it.size_m, 4)
    return files, records


def add_view_sizes(data_dir: str | Path, scenes, progress: bool = False) -> dict:
    """Add size_m to the records of the dataset at data_dir that should carry it and do not (a dataset captured
    before view sizes existed), rendering each such record's frame again in its scene. scenes: Scene objects,
    matched to records by name (a record of another scene is left as it is). The manifest is rewritten atomically
    after each scene, so an interruption keeps the scenes done. Returns {"sized", "frames", "unranged" (records
    whose view has no range), "scenes", "scenes_missing" (names of records left without a scene)}."""
    out = Path(data_dir)
    records = read_manifest(out)
    if not records:
        raise ValueError(f"{out}: no capture manifest with records")
    todo: dict[str, dict[tuple[int, int], list[int]]] = defaultdict(lambda: defaultdict(list))
    for k, r in enumerate(records):
        if _sized(r) and "size_m" not in r:
            todo[str(r["scene"])][(int(r["base_point"]), int(r["frame"]))].append(k)
    by_name = {re.sub(r"[^A-Za-z0-9_.-]+", "_", sc.name): sc for sc in scenes}
    sized = frames = unranged = 0
    done = []
    for name in sorted(set(todo) & set(by_name)):
        t0 = time.perf_counter()
        with SimWorld(by_name[name]) as world:
            for (bp, _frame), ks in sorted(todo[name].items()):
                world.set_base_point(bp)
                fr = world.render(float(records[ks[0]]["pan"]), float(records[ks[0]]["tilt"]))
                frames += 1
                for k in ks:
                    r = records[k]
                    size = view_size_m(fr.depth, fr.instance, int(r["object_id"]), r["bbox"], fr.camera)
                    if math.isfinite(size):
                        r["size_m"] = round(size, 4)
                        sized += 1
                    else:
                        unranged += 1
        write_atomic(out / MANIFEST, json.dumps(records, indent=1) + "\n")
        done.append(name)
        if progress:
            log.info(f"[sizes] {name}: {len(todo[name])} frames ({time.perf_counter() - t0:.0f} s)")
    return {
        "sized": sized,
        "frames": frames,
        "unranged": unranged,
        "scenes": done,
        "scenes_missing": sorted(set(todo) - set(by_name)),
    }
