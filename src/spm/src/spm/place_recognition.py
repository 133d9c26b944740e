"""Place recognition (beyond the thesis): which stored place does a scene model come from?

A scene model (the SSM of one base point, or any scene graph) is registered on and matched with each stored SPM
exactly as a merge would do it (spm.registration.match_registered: consensus pan offset, gated assignment with the
registered pan, robust offset, final assignment). Its score against a place is

    score = sum over the final pairs whose labels agree of (1 - c_ij / match_threshold)  /  nodes of the scene model

in [0, 1]: the share of the scene model that the place explains, each match weighted by how well it agrees (a
perfect match counts 1, one at the threshold 0). The normaliser is the scene model's size, so the scores of one
scene model against different places compare directly, whatever the places' sizes; a large place cannot gain
from its size, because every match must agree with one registration on the sphere.

The best place is named when its score is at least min_score; confidence is its score, margin its lead over the
second best (its whole score when only one place is stored).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from spm.graph import SceneGraph
from spm.params import SpmParams
from spm.registration import match_registered

MIN_SCORE = 0.1  # below this share of the scene model explained, no stored place is named


@dataclass(frozen=True)
class PlaceScore:
    place: str
    score: float
    matches: int  # final pairs with agreeing labels
    dpan: float  # registration offset, rad
    dtilt: float


def score_place(ssm: SceneGraph, spm: SceneGraph, params: SpmParams, place: str = "") -> PlaceScore:
    """The score of the module docstring of a scene model against one SPM."""
    if len(ssm) == 0 or len(spm) == 0:
        return PlaceScore(place, 0.0, 0, 0.0, 0.0)
    reg = match_registered(ssm, spm, params)
    agree = [(i, j, c) for i, j, c in reg.pairs if reg.ssm.labels[i] == spm.labels[j]]
    total = sum(max(0.0, 1.0 - c / params.match_threshold) for _, _, c in agree)
    return PlaceScore(place, total / len(ssm), len(agree), reg.dpan, reg.dtilt)


@dataclass(frozen=True)
class PlaceRecognition:
    """best: the named place ('' when none scores min_score); ranking: every place, best first."""

    best: str
    confidence: float
    margin: float
    ranking: list[PlaceScore]

    def as_dict(self) -> dict:
        return {
            "place": self.best,
            "confidence": self.confidence,
            "margin": self.margin,
            "scores": [{"place": s.place, "score": s.score, "matches": s.matches} for s in self.ranking],
        }


def recognize_place(
    ssm: SceneGraph, places: Mapping[str, SceneGraph], params: SpmParams | None = None, min_score: float = MIN_SCORE
) -> PlaceRecognition:
    """Score ssm against every place (name -> SPM) and name the best (module docstring); ties go to the name that
    sorts first."""
    params = params or SpmParams()
    ranking = sorted(
        (score_place(ssm, g, params, name) for name, g in places.items()), key=lambda s: (-s.score, s.place)
    )
    if not ranking:
        return PlaceRecognition("", 0.0, 0.0, [])
    top = ranking[0]
    second = ranking[1].score if len(ranking) > 1 else 0.0
    best = top.place if top.score >= min_score else ""
    return PlaceRecognition(best, top.score, top.score - second, ranking)
