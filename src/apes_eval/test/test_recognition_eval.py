"""The recognition evaluation's definitions by hand, and the training viewpoints of the shipped model."""

import math

import numpy as np
import pytest

from apes_eval.recognition import (
    HELD_OUT,
    TRAINING,
    VIEWPOINT_CLEARANCE_M,
    class_of,
    figures,
    object_under,
    part_class,
    training_scene,
    true_object,
)


def test_true_object_is_the_object_overlapped_with_iou_at_least_half():
    inst = np.full((10, 10), -1)
    inst[0:4, 0:4] = 3  # 16 px
    inst[5:10, 5:10] = 7  # 25 px
    m = np.zeros((10, 10), bool)
    m[0:4, 0:3] = True  # 12 px inside object 3: IoU 12/16
    assert true_object(m, inst) == 3
    m = np.zeros((10, 10), bool)
    m[5:10, 5:7] = True  # 10 of object 7's 25 px: IoU 0.4
    assert true_object(m, inst) == -1
    m[5:10, 7] = True  # 15 px: IoU 0.6
    assert true_object(m, inst) == 7


def test_room_surfaces_and_labels_outside_the_classes_are_unknown():
    classes = ["chair", "table", "unknown"]
    assert [class_of(x, classes) for x in ("chair", "wall", "floor", "sofa")] == ["chair"] + ["unknown"] * 3


def test_figures_by_hand():
    labels = ["chair", "table", "unknown"]
    truth = ["chair", "chair", "table", "table", "unknown", "unknown", "unknown"]
    pred = ["chair", "unknown", "chair", "table", "unknown", "table", "unknown"]
    f = figures(truth, pred, labels, "unknown")
    # Among the four object candidates chair is given twice (once to a table): 1/2; table once, right: 1. The chair
    # labelled unknown lowers chair's recall only. Of the three non-objects, two are labelled unknown.
    assert f["per_class"]["chair"]["precision"] == pytest.approx(1 / 2)
    assert f["per_class"]["table"]["precision"] == 1.0
    assert f["mean_precision"] == pytest.approx((0.5 + 1.0) / 2)
    assert f["mean_recall"] == pytest.approx((0.5 + 0.5) / 2) and f["unnamed"] == []
    assert f["unknown_precision"] == pytest.approx(2 / 3)
    # A class never named has no precision: it leaves the mean precision, and its recall of 0 lowers mean_recall.
    g = figures(["chair", "table"], ["chair", "unknown"], labels, "unknown")
    assert g["mean_precision"] == 1.0 and g["mean_recall"] == 0.5 and g["unnamed"] == ["table"]
    assert g["per_class"]["table"]["precision"] is None
    assert (f["objects"], f["non_objects"]) == (4, 3)


def test_every_label_given_counts_by_hand():
    labels = ["chair", "sofa", "table", "unknown"]
    # A place without sofas: a chair named sofa, a wall (unknown) named table, the rest right or unknown.
    truth = ["chair", "chair", "chair", "table", "unknown", "unknown"]
    pred = ["chair", "sofa", "chair", "table", "table", "unknown"]
    f = figures(truth, pred, labels, "unknown")
    # Over the object candidates only, sofa does not occur and table is right once: both look perfect.
    assert f["mean_precision"] == pytest.approx((1.0 + 1.0) / 2)
    # Every label given: chair 2 of 2, sofa 0 of 1 (named where it does not occur), table 1 of 2 (one on a wall).
    assert f["per_class_all_labels"] == {
        "chair": {"precision": 1.0, "given": 2},
        "sofa": {"precision": 0.0, "given": 1},
        "table": {"precision": 0.5, "given": 2},
    }
    assert f["precision_all_labels"] == pytest.approx((1.0 + 0.0 + 0.5) / 3)
    # Nothing named but unknown: no class has a precision.
    g = figures(["chair"], ["unknown"], labels, "unknown")
    assert g["per_class_all_labels"] == {} and g["precision_all_labels"] == 0.0


def test_a_candidate_lying_on_an_object_is_a_part_of_it():
    inst = np.full((10, 10), -1)
    inst[0:10, 0:6] = 4  # 60 px: a table
    inst[0:10, 6:10] = 9  # a wall
    m = np.zeros((10, 10), bool)
    m[0:2, 0:6] = True  # 12 of the table's 60 px: IoU 0.2, every pixel on it
    assert true_object(m, inst) == -1 and object_under(m, inst) == 4
    assert part_class(m, inst, -1, {4: "table", 9: "wall"}, ["table", "unknown"]) == "table"
    m[0:2, 6:8] = True  # 12 px on the table, 4 on the wall: 0.75 of its pixels on the table
    assert object_under(m, inst) == 4
    m[2, 6:8] = True  # 12 of 18: no longer a part, a mixture
    assert object_under(m, inst) == -1
    m = np.zeros((10, 10), bool)
    m[0:3, 7:10] = True  # on the wall: a room surface is nothing, not a part
    assert object_under(m, inst) == 9 and part_class(m, inst, -1, {4: "table", 9: "wall"}, ["table", "unknown"]) is None
    m[:, :] = True  # IoU 0.6 with the table: shown whole
    assert part_class(m, inst, true_object(m, inst), {4: "table", 9: "wall"}, ["table", "unknown"]) is None


def test_a_part_named_after_its_object_is_right_and_any_other_name_wrong():
    labels = ["chair", "table", "unknown"]
    # Two table tops (parts), one named table, one named chair; a wall named table; a table shown whole, right.
    truth = ["unknown", "unknown", "unknown", "table"]
    parts = ["table", "table", None, None]
    pred = ["table", "chair", "table", "table"]
    f = figures(truth, pred, labels, "unknown", parts)
    # table: 3 labels, right on the part and on the whole table, wrong on the wall; chair: its one label wrong.
    assert f["per_class_all_labels"]["table"] == {"precision": pytest.approx(2 / 3), "given": 3}
    assert f["per_class_all_labels"]["chair"] == {"precision": 0.0, "given": 1}
    assert f["precision_all_labels"] == pytest.approx((2 / 3 + 0.0) / 2)
    # Strict: the part named table is wrong too (table 1 of 3).
    assert f["precision_all_labels_strict"] == pytest.approx((1 / 3 + 0.0) / 2)
    # Parts are neither objects (recall) nor nothing (unknown_precision: the wall only, named table: 0).
    assert f["objects"] == 1 and f["mean_recall"] == 1.0 and f["unknown_precision"] == 0.0
    with pytest.raises(ValueError, match="parts"):
        figures(truth, pred, labels, "unknown", parts[:2])


@pytest.mark.parametrize("name", sorted(TRAINING))
def test_training_viewpoints_keep_away_from_the_held_out_base_points(name):
    scene, bps = training_scene(name)
    assert list(bps[: len(TRAINING[name])]) == list(TRAINING[name])
    assert not set(bps) & set(HELD_OUT[name])
    added = [scene.base_points[b] for b in bps[len(TRAINING[name]) :]]
    assert len(added) >= 4
    for p in added:
        for h in HELD_OUT[name]:
            q = scene.base_points[h]
            assert math.hypot(p.x - q.x, p.y - q.y) >= VIEWPOINT_CLEARANCE_M
        for o in scene.objects:
            assert math.hypot(p.x - o.xyz[0], p.y - o.xyz[1]) >= VIEWPOINT_CLEARANCE_M
        assert abs(p.x) <= scene.room.size_m[0] / 2 - 1.0 and abs(p.y) <= scene.room.size_m[1] / 2 - 1.0
    assert training_scene(name)[0].base_points == scene.base_points  # seeded
