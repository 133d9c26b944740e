"""apes_eval.sweep: the Fig. 3.5 grid of N_r (max_edges) and tau_d (edge_radius_deg) by replay of one mission's
recorded place-model calls, checked against what the edge rule implies, not against recorded results."""

import csv
import dataclasses
import json
import math

import numpy as np
import pytest
from tiny_scene import with_base_points

from apes_eval.sweep import RecordingScorer, degrees, grid_figure, replay, run_sweep, sweep_recorded, table_csv
from object_recognition.recognizer import Recognition
from spm.params import SpmParams

LABELS = ["chair", "table", "cup", "lamp", "sofa", "plant", "monitor", "door"]
STEP_DEG = 6.0  # the objects' spacing along one row, tilt 0
BASE = SpmParams(use_ranges=False)


def recorded_mission(base_points=(0, 1), fixations=3) -> RecordingScorer:
    """A synthetic mission: at each base point the same eight objects, STEP_DEG apart in pan at tilt 0, each seen
    with its own label in every fixation (label coherence: it persists)."""
    objects = dict(enumerate(LABELS))
    rec = RecordingScorer(objects, [*LABELS, "unknown"], "unknown", BASE)
    directions = [(math.radians(STEP_DEG * k), 0.0) for k in range(len(LABELS))]
    for b in base_points:
        for _ in range(fixations):
            n = len(LABELS)
            rec.fixation(b, directions, LABELS, [0.9] * n, None, list(range(n)), False, None, None, None)
        rec.end_base_point(b)
    rec.in_view.update(objects)
    return rec


def arc_deg(graph, i, j) -> float:
    a, b = graph.directions[i], graph.directions[j]
    c = math.sin(a[1]) * math.sin(b[1]) + math.cos(a[1]) * math.cos(b[1]) * math.cos(a[0] - b[0])
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def test_the_replay_of_the_recording_params_is_the_recorded_mission():
    rec = recorded_mission()
    again, ssms = replay(rec, rec.calls, BASE)
    assert again.figures() == rec.figures()
    assert len(ssms) == 2 and [c[0] for c in rec.calls].count("end_base_point") == 2
    # a fresh scorer: the recording's own model is not touched by the replay
    assert again.models[""] is not rec.models[""] and len(rec.models[""].spm) == len(LABELS)


def test_each_cell_keeps_the_edge_rule_of_its_n_r_and_tau_d():
    rec = recorded_mission()
    n_r, tau = (1, 2, 10), (5.0, 15.0, 45.0)
    rows, graphs = sweep_recorded(rec, rec.calls, n_r, tau, BASE)
    assert [(r["max_edges"], r["edge_radius_deg"]) for r in rows] == [(n, d) for n in n_r for d in tau]
    n = len(LABELS)
    for row in rows:
        cell = (row["max_edges"], row["edge_radius_deg"])
        _, ssms = replay(rec, rec.calls, dataclasses.replace(BASE, max_edges=cell[0], edge_radius_deg=cell[1]))
        for graph in (graphs[cell], *ssms):
            assert len(graph) == n  # one node per object whatever the edges
            assert degrees(graph).max(initial=0) <= cell[0]  # N_r: edges per node at most
            assert all(arc_deg(graph, i, j) <= cell[1] + 1e-6 for i, j in graph.edges)  # tau_d: no longer edge
        assert row["max_node_edges"] <= cell[0] and row["edges"] == len(graphs[cell].edges)
        assert row["edges_per_node"] == pytest.approx(2 * row["edges"] / n)
        if cell[1] < STEP_DEG:  # no two objects close enough
            assert row["edges"] == 0 and row["ssm_edges_per_node"] == 0
        if cell[0] >= n - 1 and cell[1] >= STEP_DEG * (n - 1):  # every pair within tau_d, room for all
            assert row["edges"] == n * (n - 1) // 2
        if cell[0] == 1:  # a matching: at most n / 2 edges
            assert row["edges"] <= n // 2
    # More room (N_r) or a wider radius (tau_d) never gives fewer edges on this row of objects.
    edges = {(r["max_edges"], r["edge_radius_deg"]): r["edges"] for r in rows}
    for a in n_r:
        assert [edges[(a, d)] for d in tau] == sorted(edges[(a, d)] for d in tau)
    for d in tau:
        assert [edges[(a, d)] for a in n_r] == sorted(edges[(a, d)] for a in n_r)
    assert edges[(1, 15.0)] < edges[(2, 15.0)] < edges[(10, 15.0)]  # the cells differ


def test_the_table_and_the_figure_have_a_row_and_a_panel_per_cell(tmp_path):
    rec = recorded_mission()
    rows, graphs = sweep_recorded(rec, rec.calls, (1, 4, 5), (5.0, 15.0, 30.0), BASE)
    lines = list(csv.DictReader(table_csv(rows).splitlines()))
    assert len(lines) == 9 and {int(x["max_edges"]) for x in lines} == {1, 4, 5}
    assert all(int(x["edges"]) == r["edges"] for x, r in zip(lines, rows, strict=True))
    one = grid_figure(rows[:1], {k: v for k, v in graphs.items() if k == (1, 5.0)}, "one")
    nine = grid_figure(rows, graphs, "nine")
    assert nine.dtype == np.uint8 and nine.shape[2] == 3
    assert nine.shape[1] > 2.9 * one.shape[1] and nine.shape[0] > 2.5 * one.shape[0]  # 3 x 3 panels


def test_bad_grid_values_fail_before_any_replay():
    rec = recorded_mission()
    with pytest.raises(ValueError, match="invalid SPM parameters"):
        sweep_recorded(rec, rec.calls, (0, 4), (15.0,), BASE)
    with pytest.raises(ValueError, match="invalid SPM parameters"):
        run_sweep("lab", None, (4,), (0.0,))  # before the mission starts
    with pytest.raises(ValueError, match="at least one"):
        run_sweep("lab", None, (), (15.0,))


class ColourRecogniser:
    """Names a crop red, green or blue when one channel dominates its centre, else unknown (the Recognizer API)."""

    labels = ["blue", "green", "red", "unknown"]

    class bundle:
        unknown_label = "unknown"

    def recognize(self, rgb, boxes, masks=None, areas=None):
        out = []
        for x, y, w, h in boxes:
            c = rgb[y + h // 4 : y + max(h // 4 + 1, 3 * h // 4), x + w // 4 : x + max(w // 4 + 1, 3 * w // 4)]
            mean = c.reshape(-1, 3).mean(axis=0)
            k = int(np.argmax(mean))
            label = ("red", "green", "blue")[k] if mean[k] > 1.6 * np.delete(mean, k).max() else "unknown"
            dist = np.zeros(4)
            dist[self.labels.index(label)] = 1.0
            out.append(Recognition(label, 1.0, dist, mean / 255.0))
        return out


def test_a_sweep_of_a_tiny_mission_writes_its_figure_and_table(tmp_path):
    from attentive_robot.discovery.pipeline import DiscoveryParams

    scene = tmp_path / "tiny.yaml"
    scene.write_text(with_base_points("[[0.0, 0.0, 0], [0.0, 0.3, 20]]"))
    summary = run_sweep(
        scene,
        tmp_path / "out",
        (1, 4),
        (5.0, 40.0),
        recognizer=ColourRecogniser(),
        explorer_overrides={"max_movements": 6},
        discovery_params=DiscoveryParams(working_width=160, working_height=120),
    )
    assert summary["replay_matches_mission"] and len(summary["cells"]) == 4
    assert all(c["max_node_edges"] <= c["max_edges"] for c in summary["cells"])
    for name in ("png", "csv", "json"):
        assert (tmp_path / "out" / f"sweep.{name}").stat().st_size > 0
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["cells"] == summary["cells"]
    import cv2

    assert cv2.imread(str(tmp_path / "out" / "sweep.png")).shape[2] == 3
