"""Evaluation over many places never seen: K random places (apes_sim.random_scene) from seed S on, each evaluated
as a scene of its own, and each figure's mean and spread over them beside the per-place figures.

Seeds: 0 to TRAINING_SEEDS_END - 1 are for training, evaluation takes seeds from TRAINING_SEEDS_END on, so a model
trained on random places is never measured on one it saw.
`./apes eval recognition --random-places K --seed S`, `./apes eval spm --random-places K --seed S`.
"""

from __future__ import annotations

import logging
import math
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from apes_sim.random_scene import write_random_scene

TRAINING_SEEDS_END = 1000
RECOGNITION_KEYS = (
    "precision_all_labels",
    "precision_all_labels_strict",
    "mean_precision",
    "mean_recall",
    "unknown_precision",
)
SPM_KEYS = (
    "label_accuracy",
    "label_accuracy_strict",
    "duplicate_rate",
    "match_precision",
    "match_precision_strict",
    "coverage",
)

log = logging.getLogger(__name__)


def evaluation_seeds(places: int, seed: int) -> list[int]:
    """The seeds of `places` evaluation places from `seed` on; ValueError for a seed of the training's range."""
    if places < 1:
        raise ValueError(f"--random-places must be >= 1, got {places}")
    if seed < TRAINING_SEEDS_END:
        raise ValueError(f"--seed {seed}: seeds below {TRAINING_SEEDS_END} are the training's; evaluate from there on")
    return list(range(seed, seed + places))


def spread(per_place: Sequence[dict[str, Any]], keys: Sequence[str]) -> dict[str, dict[str, float]]:
    """Each key's mean, standard deviation (population), min and max over the places (NaN values left out)."""
    out = {}
    for key in keys:
        values = [float(p[key]) for p in per_place if key in p and not math.isnan(float(p[key]))]
        if not values:
            continue
        mean = sum(values) / len(values)
        std = math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))
        out[key] = {"mean": mean, "std": std, "min": min(values), "max": max(values), "places": len(values)}
    return out


def eval_random_places(
    places: int, seed: int, evaluate: Callable[[str], dict[str, Any]], keys: Sequence[str], progress: bool = False
) -> dict[str, Any]:
    """evaluate(scene_file) on each evaluation place (written to a temporary folder); the means of keys at the top
    level, their spread, and each place's figures."""
    seeds = evaluation_seeds(places, seed)
    per_place = []
    with tempfile.TemporaryDirectory(prefix="apes_places_") as tmp:
        for s in seeds:
            scene = write_random_scene(s, Path(tmp) / f"random_{s}.yaml")["scene"]
            figures = evaluate(scene)
            per_place.append({"seed": s, **{k: figures[k] for k in keys if k in figures}})
            if progress:
                shown = ", ".join(f"{k} {figures[k]:.3f}" for k in keys if k in figures)
                log.info(f"[places] random place {s}: {shown}")
    summary = spread(per_place, keys)
    return {
        **{k: v["mean"] for k, v in summary.items()},
        "spread": summary,
        "per_place": per_place,
        "seeds": [seeds[0], seeds[-1]],
        "training_seeds": [0, TRAINING_SEEDS_END - 1],
    }


def eval_place_recognition(
    places: int,
    seed: int,
    mission: Callable[[str, Sequence[int]], tuple[Any, dict[int, Any]]],
    recognize: Callable[[Any, dict[str, Any]], list[tuple[str, float]]],
    progress: bool = False,
) -> dict[str, Any]:
    """Place recognition among K random places: mission(scene_file, base_points) -> (the place model, {base point:
    its scene model}) stores each place from all its base points but the last; the last one's scene model, from a
    mission of its own, is recognised among all the stored places (recognize(ssm, {name: place model}) -> [(name,
    score)], best first). top1_accuracy: the share of places named right; margin: the right place's score less the
    best wrong one's (negative where a wrong place wins)."""
    seeds = evaluation_seeds(places, seed)
    stored: dict[str, Any] = {}
    left_out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="apes_places_") as tmp:
        for s in seeds:
            summary = write_random_scene(s, Path(tmp) / f"random_{s}.yaml")
            name, n = f"random_{s}", summary["base_points"]
            stored[name], _ = mission(summary["scene"], list(range(n - 1)))
            _, ssms = mission(summary["scene"], [n - 1])
            left_out[name] = ssms[n - 1]
            if progress:
                log.info(f"[places] {name}: stored from base points 0..{n - 2}, base point {n - 1} left out")
    per_place = []
    for name, ssm in left_out.items():
        ranking = recognize(ssm, stored)
        scores = dict(ranking)
        wrong = max((v for k, v in scores.items() if k != name), default=0.0)
        best = ranking[0][0] if ranking else ""
        per_place.append({"place": name, "named": best, "right": best == name, "margin": scores.get(name, 0.0) - wrong})
        if progress:
            log.info(
                f"[places] {name}'s left-out base point: {best or 'no place'} (margin {per_place[-1]['margin']:.3f})"
            )
    margins = [p["margin"] for p in per_place]
    return {
        "top1_accuracy": sum(p["right"] for p in per_place) / len(per_place),
        "margin_mean": sum(margins) / len(margins),
        "margin_min": min(margins),
        "per_place": per_place,
        "seeds": [seeds[0], seeds[-1]],
        "training_seeds": [0, TRAINING_SEEDS_END - 1],
    }


def place_model_mission(bundle: str | Path, quick: bool = False) -> Callable[[str, Sequence[int]], tuple[Any, dict]]:
    """The mission eval_place_recognition takes: apes_eval.place_model's simulated mission over the base points,
    its place model read back from the place database it wrote, each base point's scene model from its file."""

    def mission(scene: str, base_points: Sequence[int]) -> tuple[Any, dict[int, Any]]:
        from apes_eval.place_model import eval_place_model
        from spm.database import PlaceDatabase
        from spm.graph_file import read_graph

        with tempfile.TemporaryDirectory(prefix="apes_mission_") as tmp:
            out = Path(tmp)
            fig = eval_place_model(scene, bundle=bundle, base_points=base_points, quick=quick, out_dir=out)
            with PlaceDatabase(out / "places.db") as db:
                spm = db.load(fig["scene"])
            return spm, {b: read_graph(out / f"ssm_{b}.json")[0] for b in base_points}

    return mission


def rank_places(ssm, places: dict[str, Any]) -> list[tuple[str, float]]:
    """The recognition eval_place_recognition takes: spm.place_recognition's ranking as (place, score), best
    first."""
    from spm.place_recognition import recognize_place

    return [(s.place, s.score) for s in recognize_place(ssm, places).ranking]
