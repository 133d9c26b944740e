"""The semantic place model of one place, built base point by base point (thesis ch. 3): what the spm node runs and
what the place-model evaluation runs, written once.

Usage::

    place = PlaceModel(params, spm=stored_graph, merged=stored_count)
    place.add_fixation(b, directions, labels, probabilities, features, ranges, extents)  # per fixation of b
    result = place.merge_base_point(b)     # the SSM of b merged into the SPM; nothing changes yet
    database.save(name, result.spm)        # persist first ...
    place.commit(result)                   # ... then make it current (a failed save keeps the old SPM)

Each base point has its own :class:`spm.scene_model.BasePointModel` fed with the temporary SSM of every fixation
(:func:`spm.graph.temporary_ssm`). At the end of the base point its SSM is merged: into an empty SPM it becomes the
SPM; otherwise it is matched with registration (:func:`spm.registration.match_registered`: by a planar motion of
the base when the nodes have ranges, else by an offset of viewing directions), merged
(:func:`spm.merge.merge`), and nodes of one label closer than the same-label radius of the SSM (12.5 deg) are joined
(:func:`spm.merge.join_same_label`: two base points' views of one large object), as are, with ranges, nodes of one
label whose points lie within upright_join_m of each other horizontally (one tall object seen at two heights;
also in the first base point's SSM).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from spm.graph import SceneGraph, temporary_ssm
from spm.merge import join_same_label, merge, merged_indices
from spm.params import SpmParams
from spm.registration import Registration, match_registered
from spm.scene_model import INHIBITION_RADIUS_DEG, BasePointModel, candidate_extents

SAME_LABEL_RADIUS_DEG = INHIBITION_RADIUS_DEG / 2.0  # BasePointModel's merge radius (rule 4)


class FixationInputs(NamedTuple):
    """What PlaceModel.add_fixation takes after the base point, in its order."""

    directions: list[tuple[float, float]]
    labels: list[str]
    probabilities: list[float]
    features: np.ndarray | None
    ranges: list[float]
    extents: np.ndarray


def fixation_inputs(msg) -> FixationInputs:
    """add_fixation's inputs from an object_recognition/LabelledCandidateArray (read by field name, so this module
    needs no message classes): features only when every candidate has one of one size; ranges NaN where a message
    recorded before ranges existed has none; extents from each candidate's bbox, area and solid angle. ValueError
    (one line) for a candidate whose direction is not finite or off the sphere (|pan| > pi, |tilt| > pi / 2)."""
    cands = msg.candidates
    for k, c in enumerate(cands):  # NaN or off-sphere directions spoil the tracks' means and the merge
        pan, tilt = c.candidate.pan, c.candidate.tilt
        if not (abs(pan) <= math.pi and abs(tilt) <= math.pi / 2):
            raise ValueError(f"candidate {k}: direction ({pan}, {tilt}) rad is off the viewing sphere")
    feats = [list(c.feature) for c in cands]
    features = np.array(feats, dtype=float) if cands and all(len(f) == len(feats[0]) > 0 for f in feats) else None
    return FixationInputs(
        [(c.candidate.pan, c.candidate.tilt) for c in cands],
        [c.label for c in cands],
        [c.probability for c in cands],
        features,
        [getattr(c.candidate, "range", math.nan) for c in cands],
        candidate_extents(
            [c.candidate.bbox.width for c in cands],
            [c.candidate.bbox.height for c in cands],
            [c.candidate.area_px for c in cands],
            [c.candidate.solid_angle for c in cands],
        ),
    )


@dataclass
class BasePointMerge:
    """One base point's SSM merged into the SPM (not yet committed).

    ssm: the base point's SSM in its own frame; members: per SSM node, the track indices it is made of (the values
    add_fixation returned); registration: the match (None when the SPM was empty); spm: the merged SPM; node_index:
    (len(ssm),) the index in spm of each SSM node; previous: the SPM it was merged into; spm_index:
    (len(previous),) the index in spm of each of its nodes (nodes move when same-label nodes join)."""

    base_point: int
    ssm: SceneGraph
    members: list[list[int]]
    registration: Registration | None
    spm: SceneGraph
    node_index: np.ndarray
    previous: SceneGraph
    spm_index: np.ndarray


class PlaceModel:
    """The SPM of a place and the open base points being explored (module docstring).

    params: SpmParams; spm: the stored SPM to continue (default empty); merged: how many base points it holds;
    label_coherence_disabled: each base point's model takes every temporary label as it comes (BasePointModel);
    class_sizes: {label: typical view size, m}, the recognition bundle's (object_recognition.bundle.class_sizes),
    for BasePointModel's rule 7 (None: the rule has nothing to compare with)."""

    def __init__(
        self,
        params: SpmParams | None = None,
        spm: SceneGraph | None = None,
        merged: int = 0,
        label_coherence_disabled: bool = False,
        class_sizes: dict[str, float] | None = None,
    ):
        self.params = params or SpmParams()
        self.class_sizes = dict(class_sizes or {})
        self.spm = spm if spm is not None else SceneGraph.empty()
        self.merged = int(merged)
        self.label_coherence_disabled = label_coherence_disabled
        self.open: dict[int, BasePointModel] = {}

    def add_fixation(
        self,
        base_point: int,
        directions,
        labels: Sequence[str],
        probabilities,
        features=None,
        ranges=None,
        extents=None,
    ) -> list[int]:
        """Add the labelled candidates of one fixation of base_point, in fixation order; returns the track index of
        each candidate in that base point's model. ranges: metres from the head to each candidate (the depth image's
        median over its mask; NaN or None where unknown); extents: (n, 2) each candidate's angular half-width and
        half-height, rad (spm.scene_model.candidate_extents; None where unknown), for the same-label rule of
        BasePointModel (rule 4). A fixation whose features differ in kind from the earlier ones
        of its base point (some with, some without) is a ValueError and changes nothing."""
        temp = temporary_ssm(directions, labels, probabilities, features, self.params, ranges)
        model = self.open.get(base_point)
        if model is None:
            model = BasePointModel(
                self.params, label_coherence_disabled=self.label_coherence_disabled, class_sizes=self.class_sizes
            )
        tracks = model.add(temp, extents)
        self.open[base_point] = model
        return tracks

    def rename_label(self, old: str, new: str) -> None:
        """Call label old new in the SPM (labels and votes) and in the open base points' tracks: a learned class the
        user named (the place database renames its copy: spm.database.PlaceDatabase.rename_label)."""
        g = self.spm
        votes = [Counter({(new if k == old else k): 0 for k in v}) for v in g.votes]
        for v, w in zip(votes, g.votes, strict=True):
            for k, n in w.items():
                v[new if k == old else k] += n
        self.spm = SceneGraph(
            g.directions,
            [new if lab == old else str(lab) for lab in g.labels],
            g.counts,
            votes,
            g.probabilities,
            g.features,
            g.edges,
            g.ranges,
        )
        for model in self.open.values():
            model.rename_label(old, new)

    def pending(self, base_point: int) -> np.ndarray:
        """(k, 2) directions (pan, tilt) rad worth another look at an open base point (BasePointModel.pending)."""
        model = self.open.get(base_point)
        return np.zeros((0, 2)) if model is None else model.pending()

    def merge_base_point(self, base_point: int) -> BasePointMerge | None:
        """The SSM of base_point merged into the current SPM, without changing anything (see commit); None when the
        base point has no fixation with candidates."""
        model = self.open.get(base_point)
        if model is None:
            return None
        ssm, members = model.build()
        m = len(self.spm)
        upright = self.params.upright_join_m if self.params.use_ranges and self.params.upright_join_m > 0 else None
        if m == 0:  # the SSM's same-label nodes are joined by direction already (BasePointModel), not upright
            new, index = join_same_label(ssm, math.radians(SAME_LABEL_RADIUS_DEG), self.params, upright)
            return BasePointMerge(base_point, ssm, members, None, new, index, self.spm, index[:0])
        reg = match_registered(ssm, self.spm, self.params)
        merged = merge(self.spm, reg.ssm, reg.pairs, self.params)
        new, joined = join_same_label(merged, math.radians(SAME_LABEL_RADIUS_DEG), self.params, upright)
        node_index = joined[merged_indices(len(ssm), m, reg.pairs)]
        return BasePointMerge(base_point, ssm, members, reg, new, node_index, self.spm, joined[:m])

    def commit(self, result: BasePointMerge) -> None:
        """Make a merge current: its SPM replaces the SPM it was merged into and its base point closes. A merge
        computed against another SPM than the current one is a ValueError (it would lose what came in between)."""
        if result.previous is not self.spm:
            raise ValueError(f"base point {result.base_point} was merged into an SPM that is no longer current")
        self.spm = result.spm
        self.merged += 1
        self.open.pop(result.base_point, None)

    def discard(self, base_point: int) -> bool:
        """Forget an open base point; False when it was not open."""
        return self.open.pop(base_point, None) is not None
