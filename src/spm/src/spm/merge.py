"""Merging a (registered) SSM into an SPM (thesis 3.3, docs/design.md, gap 5). Pure: returns a new graph.

Node indices of the result: the SPM's nodes keep their indices 0..m-1; the unmatched SSM nodes follow in SSM order.
A matched pair (i in SSM, j in SPM) becomes node j with
- counts: c_j + c_i; votes: votes_j + votes_i; label: the majority vote, a tie keeps the SPM's label when it is
  among the tied labels (otherwise the lexicographically first of the tied labels);
- direction: the count-weighted mean of the two unit vectors on the sphere, converted back to (pan, tilt);
- probability and feature: count-weighted means; range: the count-weighted mean of the known ranges.
Edges: the SPM's edges and the SSM's edges mapped to the new indices, unioned, then re-limited to max_edges per node
by :func:`spm.graph.relimit_edges` (nearest first, both ends with room).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence

import numpy as np

from apes_common.geometry import direction_to_vector, vector_to_direction
from spm.graph import SceneGraph, closest_same_label_pair, closest_upright_pair, combine_ranges, relimit_edges
from spm.params import SpmParams


def majority_label(votes: Counter, preferred: str, unknown: str = "unknown") -> str:
    """The most voted label; a tie goes to preferred if it is tied, else to the first tied label in sort order.
    `unknown` votes count only when there is no other: a node entered the model because a label of it was coherent,
    and the times the recogniser was unsure of it must not relabel it unknown."""
    named = Counter({lab: v for lab, v in votes.items() if lab != unknown and v > 0})
    votes = named or votes
    if not votes:
        return preferred
    top = max(votes.values())
    tied = sorted(lab for lab, v in votes.items() if v == top)
    return preferred if preferred in tied else tied[0]


def merged_indices(n_ssm: int, n_spm: int, pairs: Iterable[Sequence]) -> np.ndarray:
    """(n_ssm,) int: the index in the merged graph of each SSM node (module docstring: a matched node becomes its
    SPM node, the unmatched follow the SPM's n_spm nodes in SSM order)."""
    si = np.array([int(p[0]) for p in pairs], dtype=np.int64)
    out = np.empty(n_ssm, dtype=np.int64)
    out[si] = np.array([int(p[1]) for p in pairs], dtype=np.int64)
    unmatched = np.setdiff1d(np.arange(n_ssm), si)
    out[unmatched] = n_spm + np.arange(len(unmatched))
    return out


def merge(spm: SceneGraph, ssm: SceneGraph, pairs: Iterable[Sequence], params: SpmParams | None = None) -> SceneGraph:
    """The SPM with the SSM merged in (module docstring). pairs: (i in SSM, j in SPM[, cost]), one-to-one.

    The SSM must already be in the SPM frame (see :func:`spm.registration.match_registered`).
    """
    params = params or SpmParams()
    pairs = [(int(p[0]), int(p[1])) for p in pairs]
    si = np.array([p[0] for p in pairs], dtype=np.int64)
    pj = np.array([p[1] for p in pairs], dtype=np.int64)
    if len(set(si.tolist())) != len(si) or len(set(pj.tolist())) != len(pj):
        raise ValueError("pairs must be one-to-one")
    if len(si) and (si.min() < 0 or si.max() >= len(ssm) or pj.min() < 0 or pj.max() >= len(spm)):
        raise ValueError("pair index out of range")

    m, n = len(spm), len(ssm)
    unmatched = np.setdiff1d(np.arange(n), si)
    new_index = merged_indices(n, m, pairs)

    # features: both graphs carry them, or neither; an empty graph adopts the other's
    if (spm.features is None) != (ssm.features is None):
        if m == 0 and ssm.features is not None:
            spm_feat = np.zeros((0, ssm.features.shape[1]))
        elif n == 0:
            spm_feat = spm.features
        else:
            raise ValueError("one graph has features and the other none")
    else:
        spm_feat = spm.features
    ssm_feat = ssm.features if n else None

    counts = np.concatenate([spm.counts, ssm.counts[unmatched]])
    probabilities = np.concatenate([spm.probabilities, ssm.probabilities[unmatched]])
    directions = np.concatenate([spm.directions, ssm.directions[unmatched]]).reshape(-1, 2).copy()
    ranges = np.concatenate([spm.ranges, ssm.ranges[unmatched]])
    features = None
    if spm_feat is not None:
        features = spm_feat if ssm_feat is None else np.concatenate([spm_feat, ssm_feat[unmatched]])
        features = features.copy()
    labels = [str(x) for x in spm.labels] + [str(x) for x in ssm.labels[unmatched]]
    votes = [Counter(v) for v in spm.votes] + [Counter(ssm.votes[k]) for k in unmatched]

    if len(si):
        wp = spm.counts[pj].astype(float)
        ws = ssm.counts[si].astype(float)
        tot = wp + ws
        counts[pj] = spm.counts[pj] + ssm.counts[si]
        probabilities[pj] = (wp * spm.probabilities[pj] + ws * ssm.probabilities[si]) / tot
        ranges[pj] = combine_ranges(spm.ranges[pj], wp, ssm.ranges[si], ws)
        vec = wp[:, None] * direction_to_vector(spm.pan[pj], spm.tilt[pj])
        vec += ws[:, None] * direction_to_vector(ssm.pan[si], ssm.tilt[si])
        pan, tilt = vector_to_direction(vec)  # atan2 needs no normalisation
        moved = np.any(spm.directions[pj] != ssm.directions[si], axis=1)  # equal directions stay bit-exact
        directions[pj[moved], 0] = pan[moved]
        directions[pj[moved], 1] = tilt[moved]
        if features is not None and ssm_feat is not None:
            features[pj] = (wp[:, None] * spm_feat[pj] + ws[:, None] * ssm_feat[si]) / tot[:, None]
        for i, j in pairs:
            votes[j].update(ssm.votes[i])
            labels[j] = majority_label(votes[j], str(spm.labels[j]))

    edges = set(spm.edges)
    for a, b in ssm.edges:
        x, y = int(new_index[a]), int(new_index[b])
        if x != y:
            edges.add((min(x, y), max(x, y)))
    merged = SceneGraph(directions, labels, counts, votes, probabilities, features, edges, ranges)
    return relimit_edges(merged, params)


def join_same_label(
    graph: SceneGraph, radius: float, params: SpmParams | None = None, upright_m: float | None = None
) -> tuple[SceneGraph, np.ndarray]:
    """Nodes of one label closer than radius (rad, strictly) are one object: the SSM's same-label rule
    (spm.scene_model, rule 4) applied to a merged SPM, where views of a large object from two base points (a
    whiteboard, a bookshelf) can land as two nodes a few degrees apart. Repeatedly the closest such pair (ties by
    the lower indices) joins into its lower-indexed node: counts and votes add, direction, probability and feature
    are count-weighted means, the label is the majority of the votes (a tie keeps the lower node's); the other node
    is removed and the later ones move down. Edges are remapped and re-limited. With upright_m (metres), when no
    pair is that close on the sphere, the closest pair of one label whose points lie less than upright_m apart
    horizontally joins the same way (spm.graph.closest_upright_pair): one tall object seen at two heights (a
    plant's pot and leaves, a bookshelf's shelves), which its directions alone keep apart.

    Returns the graph and (len(graph),) the new index of each old node."""
    params = params or SpmParams()
    g = graph.copy()
    index = np.arange(len(g), dtype=np.int64)  # old node -> current node
    while len(g) > 1:
        pair = closest_same_label_pair(g.directions, g.labels, radius)
        if pair is None and upright_m is not None:
            pair = closest_upright_pair(g.points, g.labels, upright_m)
        if pair is None:
            break
        i, j = pair
        wi, wj = float(g.counts[i]), float(g.counts[j])
        vec = wi * direction_to_vector(g.pan[i], g.tilt[i]) + wj * direction_to_vector(g.pan[j], g.tilt[j])
        pan, tilt = vector_to_direction(vec)
        directions = g.directions.copy()
        directions[i] = (float(pan), float(tilt))
        votes = [Counter(v) for v in g.votes]
        votes[i] = votes[i] + votes[j]
        counts = g.counts.copy()
        counts[i] += counts[j]
        probabilities = g.probabilities.copy()
        probabilities[i] = (wi * g.probabilities[i] + wj * g.probabilities[j]) / (wi + wj)
        ranges = g.ranges.copy()
        ranges[i] = combine_ranges(g.ranges[i], wi, g.ranges[j], wj)
        features = None if g.features is None else g.features.copy()
        if features is not None:
            features[i] = (wi * g.features[i] + wj * g.features[j]) / (wi + wj)
        labels = [str(x) for x in g.labels]
        labels[i] = majority_label(votes[i], labels[i])
        keep = np.array([k for k in range(len(g)) if k != j])
        renumber = np.full(len(g), -1, dtype=np.int64)
        renumber[keep] = np.arange(len(keep))
        renumber[j] = renumber[i]
        edges = {(min(renumber[a], renumber[b]), max(renumber[a], renumber[b])) for a, b in g.edges}
        edges = {(int(a), int(b)) for a, b in edges if a != b}
        g = SceneGraph(
            directions[keep],
            [labels[k] for k in keep],
            counts[keep],
            [votes[k] for k in keep],
            probabilities[keep],
            None if features is None else features[keep],
            edges,
            ranges[keep],
        )
        index = renumber[index]
    return relimit_edges(g, params), index
