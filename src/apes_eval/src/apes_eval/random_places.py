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
RECOGNITION_KEYS = ("precision_all_labels", "mean_precision", "mean_recall", "unknown_precision")
SPM_KEYS = ("label_accuracy", "duplicate_rate", "match_precision", "coverage")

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
