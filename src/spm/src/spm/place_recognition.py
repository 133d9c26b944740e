"""Place recognition (beyond the thesis): which stored place does a scene model come from?

A scene model (the SSM of one base point, or any scene graph) is registered on and matched with each stored SPM
exactly as a merge would do it (spm.registration.match_registered: the planar motion from labels and points, or
the consensus pan offset, gated assignment with the registered pan, robust offset; then the final assignment). Its
score against a place is

    score = sum over the final pairs whose labels agree of (1 - c_ij / match_threshold) s_ij  /  nodes of the SSM

    s_ij = clip((cos_ij - FEATURE_FLOOR) / (1 - FEATURE_FLOOR), 0, 1)   (1 where a node has no feature)

in [0, 1]: the share of the scene model that the place explains, each match weighted by how well it agrees (a
perfect match counts 1, one at the threshold 0) and by how alike the two objects look (cos_ij: the cosine of the
two nodes' mean CNN features). Why the features: places of the same classes differ by their arrangement and by
their objects' looks; with many same-label objects, a wrong place's registration finds a few pairs that agree in
place (P32, P33), and those look less alike than the right place's (median cosine 0.87 against 0.91).

The normaliser is the scene model's size, so the scores of one scene model against different places compare
directly, whatever the places' sizes; a large place cannot gain from its size, because every match must agree with
one registration.

The best place is named when its score is at least min_score; confidence is its score, margin its lead over the
second best (its whole score when only one place is stored).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from spm.graph import SceneGraph
from spm.params import SpmParams
from spm.registration import match_registered

MIN_SCORE = 0.1  # below this share of the scene model explained, no stored place is named
FEATURE_FLOOR = 0.6  # a match whose nodes' features have a cosine at or below this counts nothing (chosen on
# random places 990-993, docs/results.md P33)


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
    alike = feature_similarity(reg.ssm, spm, agree)
    total = sum(max(0.0, 1.0 - c / params.match_threshold) * s for (_, _, c), s in zip(agree, alike, strict=True))
    return PlaceScore(place, total / len(ssm), len(agree), reg.dpan, reg.dtilt)


def feature_similarity(ssm: SceneGraph, spm: SceneGraph, pairs) -> np.ndarray:
    """s_ij of the module docstring for each pair (i, j, ...): 1 for every pair when either graph has no features
    or their sizes differ (places stored with another backbone)."""
    if ssm.features is None or spm.features is None or ssm.features.shape[1] != spm.features.shape[1]:
        return np.ones(len(pairs))
    i = np.array([p[0] for p in pairs], dtype=np.int64)
    j = np.array([p[1] for p in pairs], dtype=np.int64)
    a, b = ssm.features[i], spm.features[j]
    norms = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    cos = np.where(norms > 0, (a * b).sum(axis=1) / np.maximum(norms, 1e-12), 0.0)
    return np.clip((cos - FEATURE_FLOOR) / (1.0 - FEATURE_FLOOR), 0.0, 1.0)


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
