"""The thesis's Fig. 3.5: the place model over a grid of N_r (SpmParams.max_edges, the most spatial relations, i.e.
edges, per node) and tau_d (SpmParams.edge_radius_deg, the object candidate S^2 proximity threshold: the largest
angular distance of two nodes for an edge between them).

Thesis ch. 3.4: "We consider N_r in {1, 4, 5, 10} and tau_d in {5, 15, 30, 40} deg. The resulting SSMs are showed in
Figure 3.5. As expected, decreasing N_r makes the SSM graph structure sparse, whereas increasing N_r makes it
dense. The same evaluation applies to the tau_d as well. [...] a balanced graph is observed with N_r = 4 and tau_d =
15." Fig. 3.5 ("SPM with varying N_r and tau_d") draws the models, one per cell; the thesis gives no figures for
them. Here each cell has the place-model figures of apes_eval.place_model beside the graph's structure.

The mission runs once (eval_place_model with a RecordingScorer: the simulator, discovery, the explorer and the
recogniser once), and each cell replays its recorded fixation(...) and end_base_point(b) calls through a fresh
MissionScorer built with that cell's SpmParams: the place model is deterministic, so a cell's model is the one the
spm node would build from the same labelled candidates. What the replay keeps fixed is the fixations themselves:
the mission's second looks came from the recording run's tracked model (its pending tracks, which depend on label
tracking, not on N_r or tau_d), so the replay is exact for these two parameters; the cell of the recording run's
own parameters is checked against the mission's figures (replay_matches_mission).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import logging
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from apes_eval.place_model import MissionScorer, eval_place_model
from spm.params import SpmParams

log = logging.getLogger(__name__)

THESIS_MAX_EDGES = (1, 4, 5, 10)  # N_r of Fig. 3.5
THESIS_EDGE_RADII_DEG = (5.0, 15.0, 30.0, 40.0)  # tau_d of Fig. 3.5, deg
FIGURE_KEYS = ("label_accuracy", "duplicate_rate", "match_precision", "coverage", "nodes", "correct_nodes", "matches")
COLUMNS = (
    "max_edges",
    "edge_radius_deg",
    *FIGURE_KEYS,
    "edges",
    "edges_per_node",
    "max_node_edges",
    "ssm_edges_per_node",
)


class RecordingScorer(MissionScorer):
    """A MissionScorer that also records the calls that build the place model (fixation, end_base_point), in order,
    for replay() under other SpmParams."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.calls: list[tuple[str, tuple, dict]] = []

    def fixation(self, *args, **kwargs):
        self.calls.append(("fixation", args, kwargs))
        return super().fixation(*args, **kwargs)

    def end_base_point(self, base_point: int):
        self.calls.append(("end_base_point", (base_point,), {}))
        return super().end_base_point(base_point)


def replay(recorded: MissionScorer, calls: Sequence[tuple[str, tuple, dict]], params: SpmParams) -> tuple:
    """A fresh MissionScorer with params fed the recorded calls; (scorer, the tracked variant's SSMs, one per merged
    base point). What does not depend on the place model (the objects in view, the discovery frames) is the
    recording's."""
    scorer = MissionScorer(
        recorded.objects, recorded.classes, recorded.unknown, params, class_sizes=recorded.class_sizes
    )
    ssms = []
    for name, args, kwargs in calls:
        result = getattr(scorer, name)(*args, **kwargs)
        if name == "end_base_point" and result.get("") is not None:
            ssms.append(result[""].ssm)
    scorer.in_view = set(recorded.in_view)
    scorer.discovery_frames = list(recorded.discovery_frames)
    return scorer, ssms


def degrees(graph) -> np.ndarray:
    """Edges per node of a graph (spm.graph.SceneGraph)."""
    count = np.zeros(len(graph), dtype=int)
    for i, j in graph.edges:
        count[i] += 1
        count[j] += 1
    return count


def cell_figures(scorer: MissionScorer, ssms) -> dict[str, Any]:
    """One cell's row: the tracked place model's figures and its graph's structure (SPM edges, edges per node, the
    most at one node; the mean edges per node of the base points' SSMs)."""
    fig = scorer.figures()
    spm = scorer.models[""].spm
    deg = degrees(spm)
    ssm_edges = sum(len(g.edges) for g in ssms)
    ssm_nodes = sum(len(g) for g in ssms)
    return {
        **{k: fig[k] for k in FIGURE_KEYS},
        "edges": len(spm.edges),
        "edges_per_node": 2.0 * len(spm.edges) / len(spm) if len(spm) else 0.0,
        "max_node_edges": int(deg.max()) if len(deg) else 0,
        "ssm_edges_per_node": 2.0 * ssm_edges / ssm_nodes if ssm_nodes else 0.0,
    }


def sweep_recorded(
    recorded: MissionScorer,
    calls: Sequence[tuple[str, tuple, dict]],
    max_edges: Sequence[int] = THESIS_MAX_EDGES,
    edge_radii_deg: Sequence[float] = THESIS_EDGE_RADII_DEG,
    base: SpmParams | None = None,
) -> tuple[list[dict[str, Any]], dict[tuple[int, float], Any]]:
    """Every (N_r, tau_d) cell replayed on base (default the shipped SpmParams) with max_edges and edge_radius_deg
    replaced: (rows in grid order, N_r outer; {(N_r, tau_d): the cell's SPM}). ValueError for a value the params
    refuse (N_r < 1, tau_d <= 0)."""
    base = base or SpmParams()
    if not max_edges or not edge_radii_deg:
        raise ValueError("the sweep needs at least one N_r and one tau_d")
    cells = [(int(n), float(d)) for n in max_edges for d in edge_radii_deg]
    params = {c: dataclasses.replace(base, max_edges=c[0], edge_radius_deg=c[1]) for c in cells}  # all checked first
    rows, graphs = [], {}
    for cell in cells:
        scorer, ssms = replay(recorded, calls, params[cell])
        rows.append({"max_edges": cell[0], "edge_radius_deg": cell[1], **cell_figures(scorer, ssms)})
        graphs[cell] = scorer.models[""].spm
    return rows, graphs


def table_csv(rows: list[dict[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: round(v, 4) if isinstance(v, float) else v for k, v in row.items() if k in COLUMNS})
    return out.getvalue()


def grid_figure(rows: list[dict[str, Any]], graphs: dict, title: str, panel_width: int = 640) -> np.ndarray:
    """The Fig. 3.5 image (RGB): one panel per cell, N_r down and tau_d across, each the cell's place model on the
    viewing sphere (apes_eval.mission_report.spm_figure: edges white, nodes in their labels' colours) over one
    common pan/tilt window, with N_r, tau_d and the cell's nodes, edges and edges per node above it."""
    import cv2

    from apes_eval.mission_report import spm_figure
    from apes_eval.stitching import EquirectMosaic

    pans = [math.degrees(p) for g in graphs.values() for p in g.pan] or [0.0]
    tilts = [math.degrees(t) for g in graphs.values() for t in g.tilt] or [0.0]
    margin = 15.0
    pan_range = (max(-180.0, min(pans) - margin), min(180.0, max(pans) + margin))
    tilt_range = (max(-90.0, min(tilts) - margin), min(90.0, max(tilts) + margin))
    deg_per_px = max((pan_range[1] - pan_range[0]) / panel_width, 0.05)
    n_r = sorted({r["max_edges"] for r in rows})
    tau = sorted({r["edge_radius_deg"] for r in rows})
    header, gap, top = 44, 6, 40
    panels = {}
    for row in rows:
        cell = (row["max_edges"], row["edge_radius_deg"])
        img = spm_figure(EquirectMosaic(pan_range, tilt_range, deg_per_px, background=(40, 40, 40)), graphs[cell])
        head = np.full((header, img.shape[1], 3), 255, np.uint8)
        lines = (
            f"N_r = {cell[0]}, tau_d = {cell[1]:g} deg",
            f"{row['nodes']} nodes, {row['edges']} edges, {row['edges_per_node']:.2f} per node (max "
            f"{row['max_node_edges']}), label acc. {row['label_accuracy']:.2f}",
        )
        for k, text in enumerate(lines):
            cv2.putText(head, text, (6, 18 + 20 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        panels[cell] = np.vstack([head, img])
    h, w = next(iter(panels.values())).shape[:2]
    canvas = np.full((top + len(n_r) * (h + gap), len(tau) * (w + gap) + gap, 3), 255, np.uint8)
    cv2.putText(canvas, title, (gap, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 0), 2, cv2.LINE_AA)
    for i, n in enumerate(n_r):
        for j, d in enumerate(tau):
            y, x = top + i * (h + gap), gap + j * (w + gap)
            canvas[y : y + h, x : x + w] = panels[(n, d)]
    return canvas


def run_sweep(
    scene="lab",
    out_dir: str | Path | None = None,
    max_edges: Sequence[int] = THESIS_MAX_EDGES,
    edge_radii_deg: Sequence[float] = THESIS_EDGE_RADII_DEG,
    spm_params: SpmParams | None = None,
    progress: bool = False,
    **mission,
) -> dict[str, Any]:
    """The Fig. 3.5 sweep of a scene: the mission once (eval_place_model, mission: its keyword arguments, e.g.
    bundle, quick, discovery_params, explorer_overrides), every cell replayed (sweep_recorded) on spm_params
    (default the shipped SpmParams); with out_dir, writes there sweep.png (grid_figure), sweep.csv (the table, one
    row per cell) and sweep.json (this summary with the rows). Returns {scene, max_edges, edge_radius_deg, cells
    (the rows), mission (the recording run's figures), replay_matches_mission, mission_s, replay_s, files}."""
    from apes_common.files import write_atomic
    from apes_eval.stitching import save_rgb

    base = spm_params or SpmParams()
    if not max_edges or not edge_radii_deg:
        raise ValueError("the sweep needs at least one N_r and one tau_d")
    for n in max_edges:  # a bad N_r or tau_d fails here, before the mission
        for d in edge_radii_deg:
            dataclasses.replace(base, max_edges=int(n), edge_radius_deg=float(d))
    recorder: list[RecordingScorer] = []

    def factory(*args, **kwargs):
        recorder.append(RecordingScorer(*args, **kwargs))
        return recorder[-1]

    t0 = time.perf_counter()
    mission_fig = eval_place_model(scene, params=base, progress=progress, scorer_factory=factory, **mission)
    mission_s = time.perf_counter() - t0
    recorded = recorder[-1]
    t1 = time.perf_counter()
    rows, graphs = sweep_recorded(recorded, recorded.calls, max_edges, edge_radii_deg, base)
    replay_s = time.perf_counter() - t1
    check, _ = replay(recorded, recorded.calls, base)
    again = check.figures()
    same = all(again[k] == mission_fig[k] for k in FIGURE_KEYS) and again["base_points"] == mission_fig["base_points"]
    if progress:
        log.info(f"[sweep] {len(rows)} cells replayed in {replay_s:.1f} s (the mission: {mission_s:.0f} s)")
    summary: dict[str, Any] = {
        "scene": mission_fig["scene"],
        "max_edges": [int(n) for n in max_edges],
        "edge_radius_deg": [float(d) for d in edge_radii_deg],
        "base": {"max_edges": base.max_edges, "edge_radius_deg": base.edge_radius_deg},
        "cells": rows,
        "mission": {k: mission_fig[k] for k in FIGURE_KEYS},
        "replay_matches_mission": bool(same),
        "mission_s": round(mission_s, 1),
        "replay_s": round(replay_s, 1),
    }
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        title = f"{summary['scene']}: the place model over N_r (rows) and tau_d (columns), thesis Fig. 3.5"
        files = {
            "png": save_rgb(out / "sweep.png", grid_figure(rows, graphs, title)),
            "csv": write_atomic(out / "sweep.csv", table_csv(rows)),
        }
        summary["files"] = {k: str(Path(v).resolve()) for k, v in files.items()}
        summary["files"]["json"] = str((out / "sweep.json").resolve())
        write_atomic(out / "sweep.json", json.dumps(summary, indent=1) + "\n")
    return summary
