"""Evaluation over random places (apes_eval.random_places): the seeds stay out of the training's range, each place
is a scene file the evaluation reads, and the means and spreads are those of the per-place figures."""

import math

import pytest

from apes_eval.random_places import TRAINING_SEEDS_END, eval_random_places, evaluation_seeds, spread
from apes_sim.scene import load_scene


def test_evaluation_seeds_stay_out_of_the_training_range():
    assert evaluation_seeds(3, TRAINING_SEEDS_END) == [1000, 1001, 1002]
    with pytest.raises(ValueError, match="the training's"):
        evaluation_seeds(2, TRAINING_SEEDS_END - 1)
    with pytest.raises(ValueError, match=">= 1"):
        evaluation_seeds(0, 2000)
    # The shipped model's random places are training seeds, and the figures are taken from the first seed beyond.
    from apes_eval.recognition import RANDOM_PLACES

    assert 0 < RANDOM_PLACES <= TRAINING_SEEDS_END


def test_spread_by_hand():
    per_place = [{"a": 0.5, "b": 1.0}, {"a": 1.0, "b": math.nan}, {"a": 0.0}]
    got = spread(per_place, ("a", "b", "c"))
    assert got["a"] == pytest.approx({"mean": 0.5, "std": math.sqrt(1 / 6), "min": 0.0, "max": 1.0, "places": 3})
    assert got["b"] == {"mean": 1.0, "std": 0.0, "min": 1.0, "max": 1.0, "places": 1}  # NaN left out
    assert "c" not in got


def test_each_place_is_a_scene_file_of_its_seed_and_the_means_are_the_places():
    seen = []

    def evaluate(path):  # stands for eval_recognition: reads the scene as the evaluation does
        scene = load_scene(path)
        seen.append(scene.name)
        return {"coverage": len(scene.objects) / 100.0, "label_accuracy": 1.0, "other": 5}

    out = eval_random_places(2, 1500, evaluate, ("coverage", "label_accuracy"))
    assert seen == ["random_1500", "random_1501"]
    assert [p["seed"] for p in out["per_place"]] == [1500, 1501] and "other" not in out["per_place"][0]
    covs = [p["coverage"] for p in out["per_place"]]
    assert out["coverage"] == pytest.approx(sum(covs) / 2) and out["label_accuracy"] == 1.0
    assert out["spread"]["coverage"]["max"] == max(covs) and out["seeds"] == [1500, 1501]
    assert out["training_seeds"] == [0, TRAINING_SEEDS_END - 1]


def test_place_recognition_names_each_left_out_base_point_among_the_stored_places():
    from apes_eval.random_places import eval_place_recognition

    missions = []

    def mission(path, base_points):  # stands for a mission: a place model and its base points' scene models
        name = load_scene(path).name
        missions.append((name, list(base_points)))
        return f"spm of {name}", {b: f"ssm of {name} at {b}" for b in base_points}

    def recognize(ssm, stored):  # random_2001's left-out base point is taken for random_2000's place
        assert set(stored) == {"random_2000", "random_2001"}
        own = ssm.split()[2]
        if own == "random_2001":
            return [("random_2000", 0.6), ("random_2001", 0.5)]
        return [(own, 0.8), ("random_2001", 0.3)]

    out = eval_place_recognition(2, 2000, mission, recognize)
    assert [m[0] for m in missions] == ["random_2000", "random_2000", "random_2001", "random_2001"]
    for (_, first), (_, last) in zip(missions[::2], missions[1::2], strict=True):
        assert last == [len(first)] and first == list(range(len(first)))  # all but the last, then the last alone
    assert out["top1_accuracy"] == 0.5
    assert [p["margin"] for p in out["per_place"]] == pytest.approx([0.5, -0.1])
    assert out["margin_min"] == pytest.approx(-0.1) and out["per_place"][1]["named"] == "random_2000"
