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
