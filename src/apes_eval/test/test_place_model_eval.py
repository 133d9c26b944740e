"""./apes eval spm's harness: the ground-truth bookkeeping by hand, and a whole mission on a tiny scene of plain
objects with a recogniser that names them by colour (independent of the shipped model), so the figures are known."""

import math
from collections import Counter
from types import SimpleNamespace

import numpy as np
import pytest
from tiny_scene import with_base_points

from apes_eval.place_model import NONE, MissionScorer, TruthLedger, eval_place_model, majority, place_figures
from object_recognition.recognizer import Recognition
from spm.graph import SceneGraph
from spm.graph_file import read_graph
from spm.params import SpmParams
from spm.place_model import BasePointMerge
from spm.registration import Registration


def test_majority_ignores_candidates_without_an_object():
    assert majority([NONE, NONE, 4, NONE]) == 4
    assert majority([3, 4, 4, 3]) == 3  # a tie: the first observed
    assert majority([NONE, NONE]) == NONE and majority([]) == NONE


def g(n):
    return SceneGraph(np.zeros((n, 2)), ["a"] * n, [1] * n, [Counter(a=1)] * n, [1.0] * n)


def test_ledger_by_hand():
    led = TruthLedger()
    # base point 0: tracks 0, 1, 2 saw objects 7, 7/NONE, 8; its SSM's nodes are tracks [0, 1] and [2]
    led.observe(0, [0, 1, 2], [7, NONE, 8])
    led.observe(0, [0, 1], [7, 7])
    first = BasePointMerge(0, g(2), [[0, 1], [2]], None, g(2), np.array([0, 1]), g(0), np.array([], dtype=int))
    assert led.merged(first) == {"ssm_nodes": 2, "matches": 0, "match_precision": 1.0}
    assert led.spm_nodes == [[7, 7, NONE, 7], [8]]
    # base point 1: its node 0 (object 8) matches SPM node 1 (right), node 1 (object 7) matches node 0 (right),
    # node 2 (object 9) matches nothing and is appended
    led.observe(1, [0, 1, 2], [8, 7, 9])
    reg = Registration([(0, 1, 0.1), (1, 0, 0.2)], 0.0, 0.0, g(3), [])
    second = BasePointMerge(1, g(3), [[0], [1], [2]], reg, g(3), np.array([1, 0, 2]), g(2), np.array([0, 1]))
    assert led.merged(second) == {"ssm_nodes": 3, "matches": 2, "match_precision": 1.0}
    assert led.spm_nodes == [[7, 7, NONE, 7, 7], [8, 8], [9]]
    # a wrong match: object 9's node onto the node of object 8
    led.observe(2, [0], [9])
    reg = Registration([(0, 1, 0.3)], 0.0, 0.0, g(1), [])
    third = BasePointMerge(2, g(1), [[0]], reg, g(3), np.array([1]), g(3), np.array([0, 1, 2]))
    assert led.merged(third)["match_precision"] == 0.0
    assert (led.match_right, led.matches) == (2, 3)
    assert led.spm_nodes == [[7, 7, NONE, 7, 7], [8, 8, 9], [9]]
    # a join: SPM nodes 1 and 2 became one (node 1), and the new SSM node 0 was appended as node 2
    led.observe(3, [0], [5])
    fourth = BasePointMerge(3, g(1), [[0]], None, g(3), np.array([2]), g(3), np.array([0, 1, 1]))
    led.merged(fourth)
    assert led.spm_nodes == [[7, 7, NONE, 7, 7], [8, 8, 9, 9], [5]]


def test_place_figures_name_each_wrong_node_on_what_it_is():
    # Nodes: red on object 1 (red: right), green on views of no object, blue on object 2 (red: wrong), unknown.
    spm = SceneGraph(np.zeros((4, 2)), ["red", "green", "blue", "unknown"], [2, 1, 2, 1], [Counter(a=1)] * 4, [1.0] * 4)
    ledger = TruthLedger()
    ledger.spm_nodes = [[1, 1], [NONE], [2, 2], [3]]
    objects = {1: "red", 2: "red", 3: "green"}
    fig = place_figures(SimpleNamespace(spm=spm), ledger, objects, {1, 2, 3}, ["red", "green", "blue"], "unknown")
    assert fig["wrong"] == ["green on none", "blue on red"]
    assert (fig["correct_nodes"], fig["wrong_nodes"], fig["unknown_nodes"]) == (1, 2, 1)
    assert fig["label_accuracy"] == pytest.approx(1 / 3)


class ColourRecogniser:
    """Names a crop red, green or blue when one channel dominates its centre, else unknown (the Recognizer API)."""

    labels = ["blue", "green", "red", "unknown"]

    class bundle:
        unknown_label = "unknown"

    def recognize(self, rgb, boxes, masks=None, areas=None):  # areas: the fill rule is the real recogniser's
        out = []
        for x, y, w, h in boxes:
            c = rgb[y + h // 4 : y + max(h // 4 + 1, 3 * h // 4), x + w // 4 : x + max(w // 4 + 1, 3 * w // 4)]
            mean = c.reshape(-1, 3).mean(axis=0)
            k = int(np.argmax(mean))
            strong = mean[k] > 1.6 * np.delete(mean, k).max()
            label = ("red", "green", "blue")[k] if strong else "unknown"
            dist = np.zeros(4)
            dist[self.labels.index(label)] = 1.0
            out.append(Recognition(label, 1.0, dist, mean / 255.0))
        return out


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    from attentive_robot.discovery.pipeline import DiscoveryParams

    folder = tmp_path_factory.mktemp("spm")
    scene = folder / "tiny.yaml"
    scene.write_text(with_base_points("[[0.0, 0.0, 0], [0.0, 0.3, 20]]"))
    fig = eval_place_model(
        scene,
        recognizer=ColourRecogniser(),
        out_dir=folder / "out",
        explorer_overrides={"max_movements": 8},
        discovery_params=DiscoveryParams(working_width=160, working_height=120),
    )
    return fig, folder / "out"


def test_tiny_mission_figures(mission):
    fig, _ = mission
    assert fig["scene"] == "tiny" and fig["true_objects"] == 3  # the three boxes; walls and floor are no objects
    # every box has a correctly named node, none has two
    assert fig["coverage"] == 1.0 and fig["duplicate_rate"] == 0.0
    # a segment of a box (less than half of it: no true object) may be named by its colour and count as wrong
    assert fig["label_accuracy"] >= 0.7 and 3 <= fig["nodes"] <= 4
    # the second base point turned 20 deg and moved 0.3 m: its three boxes' nodes match the first's (counted in
    # test_tiny_mission_outputs). One match may be judged wrong: a node made of parts of a box (segments of less
    # than half of it, no true object) that holds one view of the wall behind takes the wall as its true object
    assert fig["matches"] >= 3 and fig["match_precision"] >= 2 / 3
    assert [r["base_point"] for r in fig["base_points"]] == [0, 1]
    assert all(0 < r["fixations"] <= 8 for r in fig["base_points"])
    for k in ("label_accuracy", "duplicate_rate", "match_precision", "coverage", "nodes", "true_objects"):
        assert "untracked_" + k in fig


def test_tiny_mission_outputs(mission):
    fig, out = mission
    ssm, meta = read_graph(out / "ssm_1.json")
    assert meta == {"scene": "tiny", "base_point": 1} and {"blue", "green", "red"} <= set(ssm.labels)
    from spm.database import PlaceDatabase

    with PlaceDatabase(out / "places.db") as db:
        names = {p["name"]: p for p in db.places()}
        assert set(names) == {"tiny", "tiny-untracked"} and names["tiny"]["scene_models"] == 2
        spm = db.load("tiny")
        assert len(spm) == fig["nodes"]
    # each box is one SPM node holding the views of both base points (its SSM nodes matched or joined into it)
    ssm0, _ = read_graph(out / "ssm_0.json")
    for colour in ("blue", "green", "red"):
        seen = [int(g.counts[k]) for g in (ssm0, ssm) for k in range(len(g)) if g.labels[k] == colour]
        assert [int(spm.counts[k]) for k in range(len(spm)) if spm.labels[k] == colour] == [sum(seen)]
    # the second base point's directions, registered: each SPM node within the match radius of one SSM node
    most = {}  # each box's main node: the most observed of its label
    for k in range(len(spm)):
        if spm.counts[k] > most.get(str(spm.labels[k]), (0, 0))[0]:
            most[str(spm.labels[k])] = (spm.counts[k], spm.pan[k])
    first = {lab: pan for lab, (_, pan) in most.items()}
    for lab, p in zip(ssm.labels, ssm.pan, strict=True):
        if str(lab) in first:  # the SSM is in its own frame: about the base's 20 deg turn apart
            assert abs(math.degrees(first[str(lab)] - p) - 20.0) < 15.0
    # the depth image gave every node a range: the main nodes are points in base point 0's head frame, on the boxes'
    # visible faces (within 0.4 m of their centres in the floor plane: a box is 0.4 m deep, the sphere 0.6 m)
    assert np.isfinite(spm.ranges).all() and np.isfinite(ssm.ranges).all()
    centres = {"red": (2.5, 0.9), "blue": (2.5, -1.0), "green": (2.2, 0.0)}
    for k in range(len(spm)):
        lab = str(spm.labels[k])
        if lab in most and spm.counts[k] == most[lab][0]:
            assert np.hypot(*(spm.points[k, :2] - centres[lab])) < 0.4, (lab, spm.points[k])


def test_the_scorer_scores_the_explored_fixations_candidates_as_discovery_does():
    from apes_eval.place_model import MissionScorer

    instance = np.full((40, 60), -1)
    instance[0:10, 0:10] = 3  # an object: 100 px
    instance[20:40, 30:60] = 4  # another: 600 px
    hit = np.zeros(instance.shape, bool)
    hit[0:10, 0:9] = True  # IoU 0.9 with object 3
    miss = np.zeros(instance.shape, bool)
    miss[20:30, 30:40] = True  # IoU 1/6 with object 4
    scorer = MissionScorer({3: "chair", 4: "table"}, ["chair", "table", "unknown"])
    scorer.candidates_at_fixation([hit, miss], instance)
    scorer.candidates_at_fixation([hit], instance, second_look=True)  # not the exploration's: left out
    disc = scorer.figures()["discovery"]
    assert disc["frames"] == 1 and disc["candidates_per_frame"] == 2
    assert disc["recall"] == 0.5 and disc["precision"] == 0.5


def test_place_figures_name_the_duplicated_objects():
    spm = SceneGraph(np.zeros((4, 2)), ["red", "red", "blue", "green"], [2, 1, 2, 1], [Counter(a=1)] * 4, [1.0] * 4)
    ledger = TruthLedger()
    ledger.spm_nodes = [[1, 1], [1, 2, 1], [2, 2], [3]]  # objects 1 (two nodes), 2 and 3
    objects = {1: "red", 2: "blue", 3: "green"}
    fig = place_figures(SimpleNamespace(spm=spm), ledger, objects, {1, 2, 3}, ["red", "green", "blue"], "unknown")
    assert fig["duplicated"] == ["red x2"]
    assert fig["duplicate_rate"] == pytest.approx(1 / 3)
    ledger.spm_nodes = [[1, 1], [2], [3, 3], [2, 2]]  # object 2 twice, object 3 once
    fig = place_figures(SimpleNamespace(spm=spm), ledger, objects, {1, 2, 3}, ["red", "green", "blue"], "unknown")
    assert fig["duplicated"] == ["blue x2"]


def test_the_spread_over_start_pans_by_hand(monkeypatch):
    import apes_eval.place_model as pm

    # three missions' figures, as eval_place_model would give them (correct / wrong nodes, matches and their precision)
    keys = (
        "label_accuracy",
        "duplicate_rate",
        "match_precision",
        "coverage",
        "correct_nodes",
        "wrong_nodes",
        "matches",
    )
    given = {
        -30.0: dict(zip(keys, (0.9, 0.0, 1.0, 0.6, 9, 1, 4), strict=True)),
        0.0: dict(zip(keys, (0.75, 0.1, 0.5, 0.4, 6, 2, 2), strict=True)),
        30.0: dict(zip(keys, (1.0, 0.0, 1.0, 0.5, 5, 0, 0), strict=True)),
    }
    calls = []

    def fake(scene, start_pan_deg=0.0, **kwargs):
        calls.append((scene, start_pan_deg, kwargs))
        return {"scene": "lab", "nodes": 10, "duplicated": [], "wrong": [], "wall_s": 1.0, **given[start_pan_deg]}

    monkeypatch.setattr(pm, "eval_place_model", fake)
    out = pm.eval_place_model_spread("lab", (-30, 0, 30), quick=True)
    assert [c[1] for c in calls] == [-30.0, 0.0, 30.0] and all(c[2] == {"quick": True} for c in calls)
    assert [r["start_pan_deg"] for r in out["runs"]] == [-30.0, 0.0, 30.0]
    assert out["coverage_mean"] == pytest.approx(0.5) and out["coverage_min"] == 0.4 and out["coverage_max"] == 0.6
    assert out["duplicate_rate_mean"] == pytest.approx(0.1 / 3)
    assert out["label_accuracy_pooled"] == pytest.approx(20 / 23)  # (9 + 6 + 5) / (10 + 8 + 5)
    assert out["match_precision_pooled"] == pytest.approx(5 / 6)  # (4 + 1 + 0) right of 6
    with pytest.raises(ValueError, match="no start pan"):
        pm.eval_place_model_spread("lab", ())


def test_the_mission_starts_where_the_head_is_told(monkeypatch, tmp_path):
    import apes_eval.place_model as pm

    scene = tmp_path / "tiny.yaml"
    scene.write_text(with_base_points("[[0.0, 0.0, 0], [0.0, 0.3, 20]]"))
    starts = []

    def explore(world, explorer, discovery, run, b, **kwargs):
        starts.append(run.start)

    monkeypatch.setattr(pm, "explore_world", explore)
    fig = eval_place_model(scene, recognizer=ColourRecogniser(), start_pan_deg=-30.0)
    assert len(starts) == 2 and all(s == pytest.approx((math.radians(-30.0), 0.0)) for s in starts)
    assert fig["start_pan_deg"] == -30.0 and fig["nodes"] == 0


def test_parts_count_as_their_object_and_no_match_on_a_wall_is_right():
    # Two base points each see a table only by its top (a part: no IoU >= 0.5, 3/4 of its pixels on the table) and
    # a picture whose segment takes in the wall. By IoU alone the table's nodes are of no object (the match wrong,
    # the node's "table" wrong); by the part rule they are the table. The picture's views are of the wall (object 9,
    # a surface): the match between them is wrong either way.
    objects = {1: "table", 9: "wall"}
    scorer = MissionScorer(objects, ["table", "picture"], "unknown", SpmParams(use_ranges=False))
    for b, pan in ((0, 0.0), (1, 0.0)):
        for _ in range(3):  # label coherence: a label must persist
            scorer.fixation(
                b,
                [(pan, -0.3), (pan + 0.6, 0.2)],
                ["table", "picture"],
                [0.9, 0.9],
                None,
                [NONE, 9],
                False,
                None,
                None,
                [1, 9],
            )
        scorer.end_base_point(b)
    fig = scorer.figures()
    assert fig["matches"] == 2
    assert fig["match_precision"] == pytest.approx(0.5)  # the table's right, the wall's wrong
    assert fig["match_precision_strict"] == 0.0  # no true object at all by IoU alone
    assert fig["label_accuracy"] == pytest.approx(0.5)  # table right, picture (on the wall) wrong
    assert fig["label_accuracy_strict"] == 0.0


def test_a_learned_class_is_scored_on_what_it_names():
    # new_object_1 names a sofa (no class of the bundle: it counts as the sofa, not unknown) twice, its part once
    # and the wall once: the sofa is its majority, precision 3/4; a known class's figures are untouched
    objects = {1: "sofa", 2: "chair", 9: "wall"}
    scorer = MissionScorer(objects, ["chair", "unknown"], "unknown", SpmParams(use_ranges=False))
    labels = ["new_object_1", "new_object_1", "new_object_1", "new_object_1", "chair"]
    truth, under = [1, 1, NONE, 9, 2], [1, 1, 1, 9, 2]
    directions = [(0.1 * k, 0.0) for k in range(5)]
    scorer.fixation(0, directions, labels, [0.9] * 5, None, truth, False, None, None, under)
    rec = scorer.figures()["recognition"]
    assert rec["learned"] == {"new_object_1": {"majority": "sofa", "precision": 0.75, "named": 4}}
    assert rec["per_class"]["chair"]["recall"] == 1.0
    plain = MissionScorer(objects, ["chair", "unknown"], "unknown", SpmParams(use_ranges=False))
    plain.fixation(0, directions[:1], ["chair"], [0.9], None, [2], False, None, None, [2])
    assert "learned" not in plain.figures()["recognition"]  # no class learned: no such figure
