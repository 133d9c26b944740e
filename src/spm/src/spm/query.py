"""Questions a user asks a place model: where is a label, and how sure is the model. Plain Python, no ROS."""

from __future__ import annotations

import numpy as np

from spm.graph import SceneGraph


def vote_shares(graph: SceneGraph) -> np.ndarray:
    """Each node's share of the votes for its own label, in [0, 1] (0 for a node without votes)."""
    out = np.zeros(len(graph))
    for k, votes in enumerate(graph.votes):
        total = sum(votes.values())
        out[k] = votes[str(graph.labels[k])] / total if total else 0.0
    return out


def where_is(graph: SceneGraph, label: str, label_coherence: int) -> tuple[list[float], ...]:
    """Directions (pan, tilt, radians) of the graph's nodes labelled label, with a confidence each: the node's vote
    share of its label times min(1, observations / label_coherence), and their ranges (m, NaN unknown). Most
    confident first: (pan, tilt, confidence, range) lists."""
    idx = np.flatnonzero(graph.labels == label) if len(graph) else np.zeros(0, dtype=np.int64)
    if len(idx) == 0:
        return [], [], [], []
    conf = vote_shares(graph)[idx] * np.minimum(1.0, graph.counts[idx] / float(label_coherence))
    order = np.argsort(-conf, kind="stable")
    idx, conf = idx[order], conf[order]
    return graph.pan[idx].tolist(), graph.tilt[idx].tolist(), conf.tolist(), graph.ranges[idx].tolist()
