"""Incremental clustering of the features of what the recogniser calls unknown (thesis 4.1.1), and the threshold's
calibration for the backbone's feature space.

The thesis's clustering is a K-means whose number of clusters grows: a descriptor joins the nearest cluster when it
lies within tau_h of that cluster's mean (the mean moves: a running mean), and opens a new cluster otherwise; a
cluster that reaches tau_c members is complete and goes to learning. Here features are compared after L2
normalisation, and with the direction of a cluster's mean, so the distance is the chord between unit vectors
(sqrt(2 - 2 cos)): the backbone's pooled features differ in scale from crop to crop (brightness, size), and the
thesis's tau_h = 10 was for raw GoogLeNet pool5 vectors, meaningless for another network. The threshold is
calibrated instead (:func:`calibrate_threshold` on :func:`centroid_distances`) from views of known objects: the
distance to a centroid that best separates a view's distance to its own object's centroid from its distance to
another object's. Pairs of views are the wrong scale for it: a view lies nearer its object's centroid than another
view of it (a threshold taken from pairs chained the held-out objects into a handful of clusters).

Memory stays bounded: a cluster holds its running mean, its count and the keys of its members (what a caller uses to
find the crops on disk), never the features themselves. :meth:`IncrementalClusters.state` and
:meth:`IncrementalClusters.from_state` give it as plain arrays and lists, for a file written atomically.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field

import numpy as np


def normalised(features) -> np.ndarray:
    """(n, F) float64 rows scaled to unit length (a zero row stays zero)."""
    x = np.atleast_2d(np.asarray(features, dtype=float))
    norm = np.linalg.norm(x, axis=1, keepdims=True)
    return np.divide(x, norm, out=np.zeros_like(x), where=norm > 0)


@dataclass
class Cluster:
    """One cluster: its running mean of normalised features, its members' keys, and whether it is complete."""

    mean: np.ndarray
    members: list = field(default_factory=list)
    complete: bool = False

    @property
    def size(self) -> int:
        return len(self.members)


class IncrementalClusters:
    """Thesis 4.1.1's clustering (module docstring). threshold: the largest chord distance (0..2) from a feature to
    a cluster's mean for it to join; min_size: members that make a cluster complete (tau_c). A complete cluster
    takes no more members (it goes to learning; its objects are then named by the new class)."""

    def __init__(self, threshold: float, min_size: int):
        if not 0.0 < threshold <= 2.0:
            raise ValueError(f"threshold is a chord distance between unit vectors, in (0, 2]; got {threshold}")
        if min_size < 2:
            raise ValueError(f"min_size must be at least 2, got {min_size}")
        self.threshold, self.min_size = float(threshold), int(min_size)
        self.clusters: list[Cluster] = []

    def _open_means(self) -> tuple[np.ndarray, np.ndarray]:
        open_ = np.array([k for k, c in enumerate(self.clusters) if not c.complete], dtype=np.int64)
        means = np.array([self.clusters[k].mean for k in open_]) if len(open_) else np.zeros((0, 0))
        return open_, means

    def add(self, feature, key: Hashable) -> tuple[int, bool]:
        """Put one feature (its member key: a crop's name) into the nearest open cluster within the threshold, or a
        new one; returns (cluster index, whether this addition completed it)."""
        x = normalised(feature)[0]
        open_, means = self._open_means()
        k = len(self.clusters)
        if len(open_):
            d = np.linalg.norm(normalised(means) - x, axis=1)  # to each cluster's direction
            best = int(np.argmin(d))
            if d[best] <= self.threshold:
                k = int(open_[best])
        return k, self.put(k, feature, key)

    def put(self, k: int, feature, key: Hashable) -> bool:
        """Add a feature to cluster k (len(clusters): a new one), as add() decided; True when it completed it. A
        store replays its journal through this."""
        x = normalised(feature)[0]
        if k == len(self.clusters):
            self.clusters.append(Cluster(x.copy(), [key]))
            return False
        c = self.clusters[k]
        n = c.size
        c.mean = (n * c.mean + x) / (n + 1)  # the running mean of the thesis's modified K-means
        c.members.append(key)
        c.complete = c.size >= self.min_size
        return c.complete

    def complete(self) -> list[int]:
        return [k for k, c in enumerate(self.clusters) if c.complete]

    def state(self) -> dict:
        """The clusters as plain data (means as a list of lists, members, complete flags) and the parameters."""
        return {
            "threshold": self.threshold,
            "min_size": self.min_size,
            "means": [c.mean.tolist() for c in self.clusters],
            "members": [list(c.members) for c in self.clusters],
            "complete": [bool(c.complete) for c in self.clusters],
        }

    @classmethod
    def from_state(cls, state: dict) -> IncrementalClusters:
        """The clusters of state(); ValueError (one line) for a state that is not one."""
        try:
            out = cls(float(state["threshold"]), int(state["min_size"]))
            means, members, complete = state["means"], state["members"], state["complete"]
            if not len(means) == len(members) == len(complete):
                raise ValueError("means, members and complete differ in length")
            for m, keys, done in zip(means, members, complete, strict=True):
                mean = np.asarray(m, dtype=float)
                if mean.ndim != 1 or not np.all(np.isfinite(mean)):
                    raise ValueError("a cluster mean is not a finite vector")
                out.clusters.append(Cluster(mean, list(keys), bool(done)))
        except (KeyError, TypeError) as err:
            raise ValueError(f"not a clustering state ({err})") from None
        return out


def purity(assigned: Sequence[int], truth: Sequence[Hashable]) -> float:
    """The share of the members that belong to their cluster's majority (the usual clustering purity); 1.0 when
    there are none."""
    by: dict[int, Counter] = {}
    for k, t in zip(assigned, truth, strict=True):
        by.setdefault(int(k), Counter())[t] += 1
    total = sum(sum(c.values()) for c in by.values())
    return 1.0 if total == 0 else sum(c.most_common(1)[0][1] for c in by.values()) / total


def pair_distances(features, groups, max_pairs: int = 200_000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Chord distances of (at most max_pairs, drawn at random) pairs of normalised features: (within, between),
    pairs of one group (views of one object) and of two groups."""
    x = normalised(features)
    groups = np.asarray(groups)
    rng = np.random.default_rng(seed)
    i = rng.integers(0, len(x), size=max_pairs)
    j = rng.integers(0, len(x), size=max_pairs)
    keep = i != j
    i, j = i[keep], j[keep]
    d = np.linalg.norm(x[i] - x[j], axis=1)
    same = groups[i] == groups[j]
    # within-object pairs are rare among random pairs: draw them from each group too
    extra = []
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        if len(idx) >= 2:
            a = rng.choice(idx, size=min(200, len(idx) * 4))
            b = rng.choice(idx, size=len(a))
            ok = a != b
            extra.append(np.linalg.norm(x[a[ok]] - x[b[ok]], axis=1))
    within = np.concatenate([d[same], *extra]) if extra else d[same]
    return within, d[~same]


def centroid_distances(features, groups, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Chord distances from each view (normalised) to the direction of its own object's other views' mean (within;
    objects of one view are left out) and to a random other object's centroid direction (between)."""
    x = normalised(features)
    groups = np.asarray(groups)
    names, inverse = np.unique(groups, return_inverse=True)
    sums = np.zeros((len(names), x.shape[1]))
    np.add.at(sums, inverse, x)
    counts = np.bincount(inverse, minlength=len(names))
    rest = sums[inverse] - x  # leave-one-out: the view's own object without it
    keep = counts[inverse] >= 2
    within = np.linalg.norm(normalised(rest[keep]) - x[keep], axis=1)
    rng = np.random.default_rng(seed)
    other = (inverse + rng.integers(1, len(names), size=len(x))) % len(names) if len(names) > 1 else inverse
    between = np.linalg.norm(normalised(sums[other]) - x, axis=1) if len(names) > 1 else np.zeros(0)
    return within, between


def calibrate_threshold(within: np.ndarray, between: np.ndarray) -> float:
    """The distance that best tells the within distances (of one object) from the between ones (of two objects):
    the threshold of the highest balanced accuracy, (share of within pairs at or below it + share of
    between pairs above it) / 2, over every distance observed."""
    within, between = np.sort(np.asarray(within, dtype=float)), np.sort(np.asarray(between, dtype=float))
    if not len(within) or not len(between):
        raise ValueError("calibration needs pairs of views of one object and of two objects")
    candidates = np.unique(np.concatenate([within, between]))
    tpr = np.searchsorted(within, candidates, side="right") / len(within)
    tnr = 1.0 - np.searchsorted(between, candidates, side="right") / len(between)
    return float(candidates[int(np.argmax(tpr + tnr))])
