"""The outputs of a mission on the simulated robot: the stitched panorama, the scanpath against the shortest path
through the same fixations (thesis Fig. 2.6), the fixation list, and figures against ground truth.

Pure Python; the demo node feeds it what it recorded.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from apes_common.files import write_atomic
from apes_common.geometry import angular_distance
from apes_eval.report import write_html_report
from apes_eval.stitching import EquirectMosaic, save_rgb, scanpath_figure
from attentive_robot.exploration.apf import Candidates, PotentialField, usable_candidate
from attentive_robot.exploration.baselines import objects_found
from attentive_robot.exploration.scanpath import path_length, path_ratio, shortest_open_path
from spm.display import label_rgba


@dataclass
class BasePointRecord:
    """What one base point's exploration produced."""

    base_point: int
    mosaic: EquirectMosaic
    start: tuple[float, float] = (0.0, 0.0)  # gaze direction when the exploration started, rad
    fixations: list[tuple[float, float]] = field(default_factory=list)  # rad, in order
    sources: list[str] = field(default_factory=list)  # what chose each fixation (Fixation.source)
    candidates: list[int] = field(default_factory=list)  # candidates in view at each fixation
    # every candidate track seen at the fixations, at its latest view: id -> (pan, tilt, angular_radius, solid_angle)
    seen: dict[int, tuple[float, float, float, float]] = field(default_factory=dict)
    objects: list[tuple[int, str, tuple[float, float]]] = field(default_factory=list)  # ground truth in the field
    # per labelled fixation: (fixation index, [(candidate id, label, probability, pan, tilt), ...])
    labels: list[tuple[int, list[tuple[int, str, float, float, float]]]] = field(default_factory=list)
    # wall-clock seconds each stage took: move (the base to the base point), explore (start to done, second looks
    # included), label (the last labels after done), merge (into the place model)
    times_s: dict[str, float] = field(default_factory=dict)

    def add_fixation(self, msg) -> None:
        """Record an attentive_robot/Fixation (a rospy or a rosbags message: the fields are the same). ValueError
        (one line, nothing recorded) for a direction off the viewing sphere: the figures would fail at the end."""
        if not (abs(msg.pan) <= math.pi and abs(msg.tilt) <= math.pi / 2):  # NaN fails too
            raise ValueError(f"fixation {msg.index}: direction ({msg.pan}, {msg.tilt}) rad is off the viewing sphere")
        self.fixations.append((float(msg.pan), float(msg.tilt)))
        self.sources.append(str(getattr(msg, "source", "")))
        self.candidates.append(len(msg.candidates))
        for c in msg.candidates:
            if usable_candidate(c.pan, c.tilt, c.angular_radius, c.solid_angle):  # apf_figure's Candidates
                self.seen[int(c.id)] = (float(c.pan), float(c.tilt), float(c.angular_radius), float(c.solid_angle))

    @property
    def explored(self) -> list[tuple[float, float]]:
        """The explorer's fixations: the second looks after it left out (what the exploration figures measure)."""
        return [f for k, f in enumerate(self.fixations) if k >= len(self.sources) or self.sources[k] != "second_look"]

    @property
    def scanpath(self) -> np.ndarray:
        return np.array([self.start, *self.explored], dtype=float).reshape(-1, 2)


def base_point_figures(rec: BasePointRecord, inhibition_radius_deg: float) -> dict:
    scan = rec.scanpath
    fix = np.array(rec.explored, dtype=float).reshape(-1, 2)
    obj = np.array([d for _, _, d in rec.objects], dtype=float).reshape(-1, 2)
    eps = math.radians(inhibition_radius_deg)
    missed = sorted(
        {
            label
            for _, label, d in rec.objects
            if len(fix) == 0 or not np.any(angular_distance(d[0], d[1], fix[:, 0], fix[:, 1]) <= eps)
        }
    )
    return {
        "base_point": rec.base_point,
        "movements": len(fix),
        "second_looks": len(rec.fixations) - len(fix),
        "path_ratio": path_ratio(scan) if len(scan) > 1 else 1.0,
        "path_length_deg": math.degrees(path_length(scan)),
        "objects": len(obj),
        "objects_found": objects_found(fix, obj, eps) if len(obj) else 1.0,
        "missed": missed,
        "candidates_per_fixation": float(np.mean(rec.candidates)) if rec.candidates else 0.0,
        "labelled_fixations": len(rec.labels),
        "labels": dict(sorted(Counter(label for _, cands in rec.labels for _, label, *_ in cands).items())),
        "times_s": {k: round(v, 2) for k, v in rec.times_s.items()},
    }


def apf_figure(mosaic: EquirectMosaic, rec: BasePointRecord, deg_per_sample: float = 1.0) -> np.ndarray:
    """The APF (eq. 2.2) of every candidate the base point's fixations saw, before any inhibition, over the mosaic's
    field (thesis Fig. 2.3a): jet colours scaled by the surface's own maximum, blended half over the panorama, with
    the scanpath in white. phi is sampled every deg_per_sample degrees and resized to the mosaic."""
    step = max(1, round(deg_per_sample / mosaic.deg_per_px))
    xs, ys = np.arange(0, mosaic.width, step) + (step - 1) / 2, np.arange(0, mosaic.height, step) + (step - 1) / 2
    pan, tilt = mosaic.mosaic_px_to_direction(*np.meshgrid(xs, ys))
    seen = np.array(list(rec.seen.values()), dtype=float).reshape(-1, 4)
    phi = PotentialField(Candidates(seen[:, :2], seen[:, 2], seen[:, 3])).value(pan, tilt)
    peak = float(phi.max()) if phi.size else 0.0
    grey = np.zeros(phi.shape, np.uint8) if peak <= 0 else np.clip(phi / peak * 255.0, 0, 255).astype(np.uint8)
    grey = cv2.resize(grey, (mosaic.width, mosaic.height), interpolation=cv2.INTER_LINEAR)
    colours = cv2.cvtColor(cv2.applyColorMap(grey, cv2.COLORMAP_JET), cv2.COLOR_BGR2RGB)
    figure = mosaic.copy()
    figure._image[:] = cv2.addWeighted(np.asarray(mosaic.image), 0.5, colours, 0.5, 0.0)
    if len(rec.scanpath) > 1:
        thick = max(1, figure.width // 500)
        figure.draw_path(rec.scanpath, (255, 255, 255), thick, mark_radius=thick + 1)
    return figure._image


def spm_figure(mosaic: EquirectMosaic, graph, unknown: str = "unknown") -> np.ndarray:
    """An RGB copy of the mosaic with a place model drawn over it (thesis Figs. 3.7-3.9): edges as great-circle arcs
    (white), each node a disc in its label's colour (spm.display.label_rgba, as in rviz) with "label xN" beside it.
    graph: an spm.graph.SceneGraph in the mosaic's frame (the SPM's is its first base point's)."""
    figure = mosaic.copy()
    thick = max(1, figure.width // 600)
    for i, j in sorted(graph.edges):
        figure.draw_path(graph.directions[[i, j]], (255, 255, 255), thick)
    img = figure._image
    for k in range(len(graph)):
        x, y = (int(round(float(c))) for c in figure.direction_to_mosaic_px(graph.pan[k], graph.tilt[k]))
        label = str(graph.labels[k])
        colour = tuple(int(255 * c) for c in label_rgba(label, unknown)[:3])
        cv2.circle(img, (x, y), 5 * thick + 2, colour, -1, cv2.LINE_AA)
        cv2.circle(img, (x, y), 5 * thick + 2, (0, 0, 0), 1, cv2.LINE_AA)
        text = f"{label} x{int(graph.counts[k])}"
        for c, w in (((0, 0, 0), 3), (colour, 1)):  # outlined, readable on any background
            cv2.putText(img, text, (x + 8, y - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4 * thick, c, w, cv2.LINE_AA)
    return img


MATCH_BGR = (40, 230, 255)  # the match lines' colour: spm.ros_msgs.MATCH_RGBA, as rviz draws them


def merge_records(ssms: dict, spms: dict, matches: list) -> list[dict]:
    """The merges of a mission for the report's Fig. 3.7, from what the spm node published: ssms, base point -> its
    SSM (spm/ssm); spms, count of merged base points -> the SPM then (spm/graph); matches, in merge order, one
    (base point, SSM nodes matched, merged node of each SSM node) per merge (spm/matches). The k-th merge went into
    the SPM of k base points and made the SPM of k + 1. A merge whose graphs are missing is left out."""
    out = []
    for k, (b, matched, merged) in enumerate(matches):
        ssm, spm = ssms.get(int(b)), spms.get(k + 1)
        if ssm is None or spm is None or len(merged) != len(ssm):
            continue
        # only pairs of nodes both graphs have: the figure indexes them
        pairs = [(int(i), int(merged[int(i)])) for i in matched if int(i) < len(merged) and merged[int(i)] < len(spm)]
        out.append({"base_point": int(b), "ssm": ssm, "spm": spm, "pairs": pairs})
    return out


def merge_figure(ssm_mosaic: EquirectMosaic, ssm, spm_mosaic: EquirectMosaic, spm, pairs) -> np.ndarray:
    """Thesis Fig. 3.7: a base point's SSM over its own panorama (top) and the place model it was merged into
    over the first base point's (bottom), a line from each matched SSM node to the place-model node it became."""
    top, bottom = spm_figure(ssm_mosaic, ssm), spm_figure(spm_mosaic, spm)
    width = max(top.shape[1], bottom.shape[1])
    pad = [np.pad(im, ((0, 0), (0, width - im.shape[1]), (0, 0))) for im in (top, bottom)]
    gap = np.full((12, width, 3), 255, np.uint8)
    img = np.ascontiguousarray(np.vstack([pad[0], gap, pad[1]]))
    dy = top.shape[0] + gap.shape[0]
    thick = max(1, width // 600)
    for i, j in pairs:
        x0, y0 = (int(round(float(c))) for c in ssm_mosaic.direction_to_mosaic_px(ssm.pan[i], ssm.tilt[i]))
        x1, y1 = (int(round(float(c))) for c in spm_mosaic.direction_to_mosaic_px(spm.pan[j], spm.tilt[j]))
        cv2.line(img, (x0, y0), (x1, y1 + dy), MATCH_BGR[::-1], thick, cv2.LINE_AA)  # img is RGB
    return img


def write_report(
    out_dir: Path,
    scene: str,
    records: list[BasePointRecord],
    inhibition_radius_deg: float,
    extra: dict | None = None,
    spm=None,
    merges: list[dict] | None = None,
) -> dict:
    """Write, per base point b: panorama_b<b>.png, panorama_scanpath_b<b>.png (scanpath blue, shortest red),
    apf_b<b>.png (apf_figure, when candidates were seen), fixations_b<b>.json; the first base point also as
    panorama.png / panorama_scanpath.png / fixations.json; with spm (the place model, an spm.graph.SceneGraph in the
    first base point's frame) spm_panorama.png (spm_figure) and its figures in the summary; per merge of merges
    (merge_records) merge_b<b>.png (merge_figure; its matches in the summary's "merges"); summary.json; and
    report.html (apes_eval.report). Every file is written whole or not at all. Returns the summary."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary: dict = {"scene": scene, "base_points": [], **(extra or {})}
    for i, rec in enumerate(records):
        scan = rec.scanpath
        order, _ = shortest_open_path(scan, start_fixed=True) if len(scan) > 1 else ([0], 0.0)
        names = [f"_b{rec.base_point}"] + ([""] if i == 0 else [])
        fixations = {
            "scene": scene,
            "base_point": rec.base_point,
            "start_deg": [round(math.degrees(a), 3) for a in rec.start],
            "fixations_deg": [[round(math.degrees(p), 3), round(math.degrees(t), 3)] for p, t in rec.explored],
            "second_looks_deg": [
                [round(math.degrees(p), 3), round(math.degrees(t), 3)]
                for (p, t), src in zip(rec.fixations, rec.sources, strict=False)
                if src == "second_look"
            ],
            "shortest_order": [int(k) for k in order],
            "labels": [
                {
                    "fixation": k,
                    "candidates": [
                        {
                            "id": i,
                            "label": label,
                            "probability": round(p, 4),
                            "pan_deg": round(math.degrees(pan), 3),
                            "tilt_deg": round(math.degrees(tilt), 3),
                        }
                        for i, label, p, pan, tilt in cands
                    ],
                }
                for k, cands in rec.labels
            ],
        }
        figure = scanpath_figure(rec.mosaic, scan, order)
        if rec.seen:
            save_rgb(out_dir / f"apf_b{rec.base_point}.png", apf_figure(rec.mosaic, rec))
        for suffix in names:
            rec.mosaic.save(out_dir / f"panorama{suffix}.png")
            save_rgb(out_dir / f"panorama_scanpath{suffix}.png", figure)
            write_atomic(out_dir / f"fixations{suffix}.json", json.dumps(fixations, indent=1).encode())
        summary["base_points"].append(base_point_figures(rec, inhibition_radius_deg))
    if summary["base_points"]:
        first = summary["base_points"][0]
        summary.update({k: first[k] for k in ("movements", "path_ratio", "objects_found")})
    if spm is not None:
        summary["spm"] = {
            "nodes": len(spm),
            "edges": len(spm.edges),
            "labels": dict(sorted(Counter(str(x) for x in spm.labels).items())),
        }
        if records:
            save_rgb(out_dir / "spm_panorama.png", spm_figure(records[0].mosaic, spm))
    mosaics = {rec.base_point: rec.mosaic for rec in records}
    summary["merges"] = []
    for m in merges or []:
        if m["base_point"] not in mosaics or not records:
            continue
        figure = merge_figure(mosaics[m["base_point"]], m["ssm"], records[0].mosaic, m["spm"], m["pairs"])
        save_rgb(out_dir / f"merge_b{m['base_point']}.png", figure)
        row = {"base_point": m["base_point"], "ssm_nodes": len(m["ssm"]), "matches": len(m["pairs"])}
        summary["merges"].append(row)
    # a bag still being closed by rosbag record is listed under the name it will have; a live database's log files
    # are not (the spm node folds them into the .db file when it closes)
    transient = ("-wal", "-shm", "-journal")
    names = {p.name.removesuffix(".active") for p in out_dir.iterdir() if not p.name.startswith(".")}
    names = {n for n in names if not n.endswith(transient)}
    names |= {"summary.json", "report.html"}
    summary["outputs"] = sorted(names)
    write_atomic(out_dir / "summary.json", json.dumps(summary, indent=1).encode())
    write_html_report(out_dir, summary)
    return summary
