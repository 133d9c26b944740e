"""The SSM of one base point, built from the temporary SSMs of its fixations (thesis ch. 3).

Usage: ``model = BasePointModel(params)``; ``model.add(temporary)`` once per fixation, in fixation order, with the
temporary SSM of :func:`spm.graph.temporary_ssm`; ``model.ssm()`` at the end of the base point (it may be called any
time; it does not change the model). Angles of the constructor are in DEGREES, like :class:`spm.params.SpmParams`;
graph directions are (pan, tilt) in radians.

Rules
-----
1. Tracking. While the base stands, the head only turns, so an object keeps its direction: every track's reference
   is the mean on the sphere of its observations' directions (as rule 3's direction). The nodes of a new temporary
   SSM are assigned to the existing tracks one-to-one by :func:`scipy.optimize.linear_sum_assignment`, minimising
   the total cost in which a node that continues a track costs its angular (great-circle) distance to the track's
   reference, allowed only within ``track_radius_deg``, and a node that starts a new track costs the radius itself.
   No pair is forced: a node continues a track only where that lowers the total, i.e. always within the radius
   unless another node needs the track more. The radius is inclusive. Tracks are numbered in order of creation
   (new tracks of one fixation in the temporary SSM's node order). A track not observed in a fixation stays alive
   for the whole base point.
   Why ``track_radius_deg`` defaults to half the inhibition radius (12.5 deg): views of one object across
   fixations lie far closer together than views of two objects, and at the full 25 deg the tracks of neighbouring
   objects (a mug beside a monitor) swap and mix their labels (docs/place_models.md).
   Range gate (with ranges, ``params.use_ranges``; ``params.track_range_ratio``, 0 off): where the node and the
   track both have a range (the track's: rule 4's count-weighted mean), the node may not continue the track when
   the larger range is ``track_range_ratio`` times the smaller or more. One direction can hold two objects, one
   behind the other (a robot parked 0.75 m behind another, a box before a wall); their views then mixed in one
   track, whose node took the label of both and was matched to either at the next base point. Why 1.25: views of
   one object stay well within that ratio of their track's range, views of another object mostly outside it
   (docs/results.md, P10).
2. Label coherence (tau_j = ``params.label_coherence``). A track's observations are the temporary nodes assigned to
   it, in fixation order (a fixation that does not observe the track neither extends nor breaks its run). A label
   becomes coherent on a track when it is the label of ``label_coherence`` CONSECUTIVE observations of that track.
   A change of label resets the run; ``unknown`` never counts toward coherence: an ``unknown`` observation ends the
   run of the label before it and starts no run. A track enters the SSM only if at least one label became coherent
   on it; tracks whose label never became coherent do NOT enter the SSM (not even as ``unknown``).
3. Accumulation. Every observation of a track counts, before and after its label became coherent: observation count
   (sum of the temporary nodes' counts), label votes (a Counter of the observed labels, ``unknown`` and the
   non-coherent labels included, so sum(votes) == count as in temporary SSMs and merges), mean probability and mean
   feature (count-weighted over all observations), direction = the mean on the sphere of its observations (the
   count-weighted sum of their unit vectors, converted back to pan/tilt).
   The node's label is its coherent label. When several labels became coherent on one track (a later coherent run of
   another label), the label is the majority of the votes among the coherent labels only (``unknown`` and labels
   that never became coherent cannot win); a tie goes to the label that became coherent first when it is among the
   tied, else to the alphabetically first tied label (:func:`spm.merge.majority_label`).
4. Same-label merge. Two entering tracks with the same label are one object and become one node when the centre of
   one lies in the other's angular box: |pan difference| cos(mean tilt) < half-width and |tilt difference| <
   half-height of either (strictly). A track's box is the count-weighted mean of its observations' half-extents
   (:func:`candidate_extents`: the candidate's bbox in radians); a merged node's is the larger of its parts' in each
   dimension. Where a track has no box (candidates given without one) the pair's limit is ``merge_radius_deg``
   on the sphere (default 12.5 deg = half the inhibition radius). Repeatedly the closest such pair (ties by the
   lower indices) is merged, and distances are recomputed from the merged direction, until no pair qualifies.
   A merged node's counts and votes add, its direction is the count-weighted mean of the two unit vectors (as
   :mod:`spm.merge` does), its probability and feature are count-weighted means; its label is recomputed with rule
   3 over the union of the coherent labels (first coherent of the lower-indexed part wins ties). The merged node
   takes the position of its lowest-indexed member; nodes are ordered by track creation.
   Why boxes: a part of an object (a strip of a whiteboard, a second candidate of one object in one fixation, which
   one-to-one tracking must separate) lies within the object's extent, so its centre lies in the box of the larger
   segment however large the object; two objects of one class side by side (two monitors, two chairs, two
   bookshelves) each have their centre outside the other's box. A fixed radius cannot do both (it merged two
   monitors side by side, and kept a whiteboard seen from near as two nodes); the enclosing disks (angular_radius)
   merge tall neighbours (two bookshelves side by side). docs/place_models.md has the measurements' summary.
   Without boxes, 12.5 deg: the tracking radius; a chair about 0.5 m wide seen from 2 m subtends about 14 deg, so
   two touching chairs have centres at least ~14 deg apart.
   Ranges (metres, from the depth camera; NaN where a candidate has none): a track's range is the count-weighted
   mean of its observations' ranges that are known, a merged node's the count-weighted mean of its parts' (NaN
   when none is known).
5. Edges. The SSM's edges follow the module's edge rule of :mod:`spm.graph` on the final node directions (within
   ``params.edge_radius_deg``, at most ``params.max_edges`` per node, nearest first): the graph is built by
   :func:`spm.graph.temporary_ssm`, then given the accumulated counts and votes.
6. ``label_coherence_disabled=True`` (the issue's "without label tracking" comparison: every temporary label taken as
   it comes): tracking, accumulation, merge and edges are unchanged, but a track enters the SSM as soon as it has
   at least one non-``unknown`` observation, labelled with the majority of its non-``unknown`` votes (a tie goes to
   the first non-``unknown`` label observed when it is tied, else to the alphabetically first tied label).

7. Class sizes (with ranges, ``params.use_ranges``; ``params.min_size_fraction``, 0 off; ``class_sizes``: {label:
   typical view size, m}, the recognition bundle's class_sizes_m). After rule 4, a node whose size (its range times
   2 tan of the larger half-extent of its box, the measure apes_eval.dataset.view_size_m gives each training crop)
   is below ``min_size_fraction`` of its label's typical size does not enter the SSM: a fragment of an object named
   as the whole (a sofa's armrest seen as a sofa, 1.4 m from the sofa's node, which rule 4 cannot join to it and
   the SPM then counts twice). A node without a range or a box, or of a label without a size, is kept. The typical
   size is the median of single training crops, so a node (its box the larger of its parts', rule 4) is mostly
   larger. Why 0.5: on the validation places (random places 990-993) every fraction from 0.35 to 0.6 gives the same
   place models, 0.7 drops whole views seen partly (coverage falls) and splits a bookshelf; 0.5 is the middle of
   the range that changes nothing there (docs/results.md, P36).

Features: either every non-empty temporary SSM has features (of one size) or none has; a mix is a ValueError.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from apes_common.geometry import angular_distance, direction_to_vector, vector_to_direction
from spm.graph import SceneGraph, closest_same_label_pair, combine_ranges, temporary_ssm
from spm.merge import majority_label
from spm.params import SpmParams

UNKNOWN = "unknown"
INHIBITION_RADIUS_DEG = 25.0  # epsilon of docs/design.md's parameter table (exploration's inhibition_radius_deg)


@dataclass
class Track:
    """One object followed across the fixations of a base point (see the module docstring, rules 1-3)."""

    latest: np.ndarray  # (pan, tilt) radians of the latest observation
    count: int = 0
    votes: Counter = field(default_factory=Counter)
    vector_sum: np.ndarray = field(default_factory=lambda: np.zeros(3))  # count-weighted unit vectors
    probability_sum: float = 0.0
    feature_sum: np.ndarray | None = None
    run_label: str | None = None  # label of the current run of consecutive observations (None: no run)
    run_length: int = 0
    coherent: list[str] = field(default_factory=list)  # labels that became coherent, in the order they did
    first_known: str | None = None  # first non-unknown label observed
    extent_sum: np.ndarray = field(default_factory=lambda: np.zeros(2))  # count-weighted half-extents (rad)
    extent_weight: float = 0.0
    range_sum: float = 0.0  # count-weighted ranges of the observations that have one
    range_weight: float = 0.0

    @property
    def extent(self) -> np.ndarray:
        """(half-width, half-height) rad of its observations' boxes, count-weighted; NaN when none had one."""
        return self.extent_sum / self.extent_weight if self.extent_weight > 0 else np.full(2, np.nan)

    @property
    def range(self) -> float:
        return self.range_sum / self.range_weight if self.range_weight > 0 else math.nan

    def observe(
        self,
        direction,
        label: str,
        count: int,
        votes: Counter,
        probability: float,
        feature,
        tau: int,
        range_m: float = math.nan,
        extent=None,
    ):
        self.latest = np.asarray(direction, dtype=float).copy()
        if extent is not None and np.all(np.isfinite(extent)) and np.all(np.asarray(extent) > 0):
            self.extent_sum = self.extent_sum + count * np.asarray(extent, dtype=float)
            self.extent_weight += count
        if math.isfinite(range_m):
            self.range_sum += count * float(range_m)
            self.range_weight += count
        self.count += count
        self.votes.update(votes)
        self.vector_sum = self.vector_sum + count * direction_to_vector(direction[0], direction[1])
        self.probability_sum += count * float(probability)
        if feature is not None:
            f = count * np.asarray(feature, dtype=float)
            self.feature_sum = f if self.feature_sum is None else self.feature_sum + f
        if label == UNKNOWN:
            self.run_label, self.run_length = None, 0
            return
        if self.first_known is None:
            self.first_known = label
        if label == self.run_label:
            self.run_length += 1
        else:
            self.run_label, self.run_length = label, 1
        if self.run_length >= tau and label not in self.coherent:
            self.coherent.append(label)


def candidate_extents(widths_px, heights_px, areas_px, solid_angles) -> np.ndarray:
    """(n, 2) angular (half-width, half-height) rad of candidates from their bbox (px), pixel area and solid angle
    (sr), as ObjectCandidate gives them: the image scale at the candidate is sqrt(solid_angle / area_px) rad per
    pixel, so no camera model is needed. NaN rows where the area or solid angle is not positive."""
    w = np.asarray(widths_px, dtype=float).reshape(-1)
    h = np.asarray(heights_px, dtype=float).reshape(-1)
    area = np.asarray(areas_px, dtype=float).reshape(-1)
    sa = np.asarray(solid_angles, dtype=float).reshape(-1)
    ok = (area > 0) & (sa > 0) & np.isfinite(sa)
    scale = np.where(ok, np.sqrt(np.where(ok, sa, 0.0) / np.where(ok, area, 1.0)), np.nan)
    return np.column_stack([0.5 * w * scale, 0.5 * h * scale])


def _direction(vector_sum: np.ndarray) -> np.ndarray:
    pan, tilt = vector_to_direction(vector_sum)
    return np.array([float(pan), float(tilt)])


@dataclass
class _Node:
    """An entering track (or several merged), before it becomes a node of the SSM."""

    order: int
    direction: np.ndarray
    count: int
    votes: Counter
    probability: float
    feature: np.ndarray | None
    candidates: list[str]  # labels that may win the majority, in tie-break order
    label: str = ""
    tracks: list[int] = field(default_factory=list)  # the tracks it is made of, ascending
    range: float = math.nan  # metres, NaN unknown
    extent: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))  # (half-width, half-height) rad

    def relabel(self):
        restricted = Counter({lab: self.votes[lab] for lab in self.candidates})
        self.label = majority_label(restricted, self.candidates[0])


class BasePointModel:
    """The SSM of one base point from the temporary SSMs of its fixations (rules in the module docstring).

    params: SpmParams (label_coherence, edge_radius_deg, max_edges); track_radius_deg: tracking radius in degrees
    (default 12.5, half the inhibition radius); merge_radius_deg: same-label merge radius in degrees for tracks
    without boxes (default 12.5, half the inhibition radius; rule 4); label_coherence_disabled: every
    temporary label taken as it comes (rule 6); class_sizes: {label: typical view size, m} (rule 7; None: none).
    """

    def __init__(
        self,
        params: SpmParams | None = None,
        track_radius_deg: float = INHIBITION_RADIUS_DEG / 2.0,
        merge_radius_deg: float = INHIBITION_RADIUS_DEG / 2.0,
        label_coherence_disabled: bool = False,
        class_sizes: dict[str, float] | None = None,
    ):
        if track_radius_deg <= 0 or merge_radius_deg < 0:
            raise ValueError(f"invalid radii: track {track_radius_deg}, merge {merge_radius_deg}")
        self.params = params or SpmParams()
        self.track_radius = math.radians(track_radius_deg)
        self.merge_radius = math.radians(merge_radius_deg)
        self.label_coherence_disabled = label_coherence_disabled
        self.class_sizes = dict(class_sizes or {})
        self.tracks: list[Track] = []
        self._has_features: bool | None = None

    def add(self, temporary: SceneGraph, extents=None) -> list[int]:
        """Add the temporary SSM of the next fixation; returns the track index of each of its nodes. extents: (n, 2)
        angular (half-width, half-height) rad of each node's segment (:func:`candidate_extents`; NaN rows or None:
        unknown)."""
        n = len(temporary)
        if n == 0:
            return []
        if extents is not None:
            extents = np.asarray(extents, dtype=float)
            if extents.shape != (n, 2):
                raise ValueError(f"extents must be ({n}, 2), got {extents.shape}")
        has = temporary.features is not None
        if self._has_features is None:
            self._has_features = has
        elif self._has_features != has:
            raise ValueError("every temporary SSM must have features, or none")

        assigned = np.full(n, -1, dtype=np.int64)
        m = len(self.tracks)
        if m:
            ref = np.array([_direction(t.vector_sum) for t in self.tracks])
            d = angular_distance(temporary.pan[:, None], temporary.tilt[:, None], ref[None, :, 0], ref[None, :, 1])
            outside = d > self.track_radius
            ratio = self.params.track_range_ratio
            if self.params.use_ranges and ratio > 0:
                # ranges are positive or NaN (unknown); a NaN ratio compares False: no gate without both ranges
                track_range = np.array([t.range for t in self.tracks])
                outside |= np.abs(np.log(temporary.ranges[:, None] / track_range[None, :])) >= math.log(ratio)
            # columns m.. are "start a new track", one per node, at the cost of the radius
            cost = np.hstack([np.where(outside, 4.0 * math.pi, d), np.full((n, n), self.track_radius)])
            rows, cols = linear_sum_assignment(cost)
            for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
                if j < m and not outside[i, j]:
                    assigned[i] = j
        for i in range(n):
            if assigned[i] < 0:
                assigned[i] = len(self.tracks)
                self.tracks.append(Track(latest=temporary.directions[i].copy()))
            self.tracks[assigned[i]].observe(
                temporary.directions[i],
                str(temporary.labels[i]),
                int(temporary.counts[i]),
                temporary.votes[i],
                float(temporary.probabilities[i]),
                None if temporary.features is None else temporary.features[i],
                self.params.label_coherence,
                float(temporary.ranges[i]),
                None if extents is None else extents[i],
            )
        return assigned.tolist()

    def _entering(self) -> list[_Node]:
        nodes = []
        for k, t in enumerate(self.tracks):
            if self.label_coherence_disabled:
                if t.first_known is None:
                    continue
                known = [lab for lab in t.votes if lab != UNKNOWN]
                candidates = [t.first_known] + sorted(lab for lab in known if lab != t.first_known)
            else:
                if not t.coherent:
                    continue
                candidates = list(t.coherent)
            node = _Node(
                order=k,
                direction=_direction(t.vector_sum),
                count=t.count,
                votes=Counter(t.votes),
                probability=t.probability_sum / t.count,
                feature=None if t.feature_sum is None else t.feature_sum / t.count,
                candidates=candidates,
                tracks=[k],
                range=t.range,
                extent=t.extent,
            )
            node.relabel()
            nodes.append(node)
        return nodes

    @staticmethod
    def _join(a: _Node, b: _Node) -> _Node:
        wa, wb = float(a.count), float(b.count)
        vec = wa * direction_to_vector(*a.direction) + wb * direction_to_vector(*b.direction)
        feature = None if a.feature is None else (wa * a.feature + wb * b.feature) / (wa + wb)
        node = _Node(
            order=min(a.order, b.order),
            direction=_direction(vec),
            count=a.count + b.count,
            votes=a.votes + b.votes,
            probability=(wa * a.probability + wb * b.probability) / (wa + wb),
            feature=feature,
            candidates=a.candidates + [lab for lab in b.candidates if lab not in a.candidates],
            tracks=sorted(a.tracks + b.tracks),
            range=float(combine_ranges(a.range, wa, b.range, wb)),
            extent=np.fmax(a.extent, b.extent),
        )
        node.relabel()
        return node

    def _merge_same_label(self, nodes: list[_Node]) -> list[_Node]:
        nodes = sorted(nodes, key=lambda x: x.order)
        while len(nodes) > 1:
            pair = closest_same_label_pair(
                [x.direction for x in nodes], [x.label for x in nodes], self.merge_radius, [x.extent for x in nodes]
            )
            if pair is None:
                break
            i, j = pair
            joined = self._join(nodes[i], nodes[j])
            nodes = [x for k, x in enumerate(nodes) if k not in (i, j)] + [joined]
            nodes.sort(key=lambda x: x.order)
        return nodes

    def rename_label(self, old: str, new: str) -> None:
        """Call label old new in every track (votes, runs, coherent labels): a learned class the user named."""
        for t in self.tracks:
            if old in t.votes:
                t.votes[new] += t.votes.pop(old)
            t.coherent = list(dict.fromkeys(new if lab == old else lab for lab in t.coherent))
            t.run_label = new if t.run_label == old else t.run_label
            t.first_known = new if t.first_known == old else t.first_known

    def _whole_objects(self, nodes: list[_Node]) -> list[_Node]:
        """Rule 7: the nodes not far smaller than their class's typical view."""
        fraction = self.params.min_size_fraction
        if not (self.params.use_ranges and fraction > 0 and self.class_sizes):
            return nodes
        kept = []
        for x in nodes:
            typical = self.class_sizes.get(x.label)
            size = x.range * 2.0 * math.tan(float(np.max(x.extent))) if x.extent is not None else math.nan
            if typical is not None and math.isfinite(size) and size < fraction * typical:
                continue
            kept.append(x)
        return kept

    def pending(self) -> np.ndarray:
        """(k, 2) directions (pan, tilt) rad of the tracks seen with a label but on which no label has become
        coherent yet: what another look could name (unknown-only tracks are not pending; in
        label_coherence_disabled mode nothing is)."""
        if self.label_coherence_disabled:
            return np.zeros((0, 2))
        dirs = [_direction(t.vector_sum) for t in self.tracks if not t.coherent and t.first_known is not None]
        return np.array(dirs, dtype=float).reshape(-1, 2)

    def ssm(self) -> SceneGraph:
        """The SSM of the base point so far (module docstring): entering tracks, merged, with edges."""
        return self.build()[0]

    def build(self) -> tuple[SceneGraph, list[list[int]]]:
        """The SSM (as :meth:`ssm`) and, for each of its nodes, the indices of the tracks it is made of (the values
        :meth:`add` returned for its observations), ascending."""
        nodes = self._whole_objects(self._merge_same_label(self._entering()))
        if not nodes:
            return SceneGraph.empty(), []
        features = None if nodes[0].feature is None else np.array([x.feature for x in nodes])
        g = temporary_ssm(
            np.array([x.direction for x in nodes]),
            [x.label for x in nodes],
            [x.probability for x in nodes],
            features,
            self.params,
        )
        graph = SceneGraph(
            g.directions,
            g.labels,
            [x.count for x in nodes],
            [x.votes for x in nodes],
            g.probabilities,
            g.features,
            g.edges,
            [x.range for x in nodes],
        )
        return graph, [list(x.tracks) for x in nodes]
