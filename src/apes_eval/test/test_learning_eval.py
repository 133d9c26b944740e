"""The learning evaluation's scoring (apes_eval.learning_eval.learn_and_score) on views drawn from known Gaussians:
a novel object's unknown candidates become one pure class that names its test views, walls become a no-object
cluster, the same object learned from labels is the baseline, the size rule keeps the walls out and the unsure rule
a known object's odd views."""

import numpy as np
import pytest

from apes_eval.learning_eval import NO_OBJECT, learn_and_score
from object_recognition.bundle import ModelBundle
from object_recognition.training import TrainParams, fit_linear, rehearsal_set, stratified_split

F = 16
LABELS = ["chair", "table", "unknown"]


def draw(rng, centre, n, spread=0.5):
    return (4.0 * np.eye(F)[centre] + spread * rng.standard_normal((n, F))).astype(np.float32)


@pytest.fixture(scope="module")
def first():
    rng = np.random.default_rng(0)
    x = np.concatenate([draw(rng, 0, 150), draw(rng, 1, 150), draw(rng, 2, 300, spread=1.0)])
    y = np.repeat(np.arange(3), [150, 150, 300])
    tr, va = stratified_split(y, 0.2, 0)
    w, b, mean, scale = fit_linear(x[tr], y[tr], 3, TrainParams(unknown_class=2))
    meta = {"backbone": "gauss", "input_size": 224, "unknown_threshold": 0.6, "cluster_threshold": 0.6}
    return ModelBundle(LABELS, w, b, mean, scale, meta, None, rehearsal_set(x, y, va, 2, 0))


def views(rng, centre, n, label, truth, size_m=0.5, probability=0.9):
    return [
        {"label": label, "probability": probability, "feature": f, "truth": truth, "whole": truth != NO_OBJECT,
         "size_m": size_m}
        for f in draw(rng, centre, n, spread=0.3)
    ]  # fmt: skip


def test_a_novel_object_becomes_a_pure_class_that_names_its_views(first, tmp_path):
    rng = np.random.default_rng(1)
    stream = views(rng, 5, 30, "unknown", "kettle") + views(rng, 0, 20, "chair", "chair")
    stream += views(rng, 9, 30, "unknown", NO_OBJECT, size_m=3.0)  # a wall, 3 m wide
    stream += views(rng, 0, 25, "unknown", "chair", probability=0.4)  # odd views of a chair: unsure unknowns
    test = views(rng, 5, 40, "unknown", "kettle") + views(rng, 0, 40, "chair", "chair")
    out = learn_and_score(first, stream, test, ["kettle"], 20, 1.5, tmp_path)
    assert out["novel_to_unknown"] == 1.0 and out["stored_unknown"] == 20  # the wall is too large to store
    assert out["named_by_learned"] == 10  # the kettle's views after its cluster completed: named new_object_1
    assert out["cluster_purity"] == 1.0 and out["surface_clusters"] == 0 and out["novel_learned"] == ["kettle"]
    (learned,) = out["learned"].values()
    assert learned["majority"] == "kettle" and learned["precision"] == 1.0 and learned["named"] >= 36
    assert out["supervised"]["kettle"]["precision"] == 1.0
    assert out["unsupervised_precision"] == 1.0 and abs(out["old_classes_precision_drop"]) <= 0.02
    walls = learn_and_score(first, stream, test, ["kettle"], 20, 0.0, tmp_path / "all")  # no size rule
    assert walls["surface_clusters"] == 1 and walls["stored_unknown"] + walls["named_by_learned"] == 60
    assert out["min_unknown_probability"] == 0.7  # the learner's default: the chair's unsure views are left out
    unsure_too = learn_and_score(first, stream, test, ["kettle"], 20, 1.5, tmp_path / "u", min_unknown_probability=0.0)
    assert unsure_too["stored_unknown"] + unsure_too["named_by_learned"] == 55
    assert "chair" in [c["majority"] for c in unsure_too["clusters"]]  # a known class learned again
    kettle_and_kiwi = learn_and_score(first, stream, test, ["kettle", "kiwi"], 20, 1.5, tmp_path / "two")
    assert kettle_and_kiwi["novel_learned"] == ["kettle"]  # no class stands for the kiwi (none was seen)


def test_the_streams_missions_start_spread_over_the_pan_range_away_from_the_tests():
    from apes_eval.learning_eval import stream_starts

    assert stream_starts([-90, 90], 1) == [0.0]
    assert stream_starts([-90, 90], 2) == [0.0, -45.0]  # 45 is the test mission's start
    assert stream_starts([-90, 90], 3) == [0.0, -30.0, -60.0]  # 30 and 60 lie within 20 degrees of it
    assert stream_starts([-10, 10], 3) == pytest.approx([0.0, -10 / 3, 10 / 3])
    with pytest.raises(ValueError, match="at least 1"):
        stream_starts([-90, 90], 0)
