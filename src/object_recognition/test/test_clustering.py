"""The incremental clustering of unknowns (object_recognition.clustering, thesis 4.1.1), by hand and against brute
force."""

import json
import math

import numpy as np
import pytest

from object_recognition.clustering import (
    IncrementalClusters,
    calibrate_threshold,
    normalised,
    pair_distances,
    purity,
)


def unit(deg):
    return [math.cos(math.radians(deg)), math.sin(math.radians(deg))]


def test_a_feature_joins_the_nearest_cluster_within_the_threshold_and_the_mean_runs():
    # chord distance of two unit vectors d deg apart: 2 sin(d / 2); 20 deg -> 0.347, 90 deg -> 1.414
    clusters = IncrementalClusters(threshold=0.4, min_size=10)
    assert clusters.add(unit(0), "a") == (0, False)
    assert clusters.add([3.0 * x for x in unit(20)], "b") == (0, False)  # the length does not matter
    assert clusters.add(unit(90), "c") == (1, False)  # 80 deg from the mean at 10: a new cluster
    np.testing.assert_allclose(clusters.clusters[0].mean, np.mean([unit(0), unit(20)], axis=0))
    assert clusters.clusters[0].members == ["a", "b"]
    # 100 deg lies 10 deg from cluster 1 and 90 from cluster 0: the nearest
    assert clusters.add(unit(100), "d")[0] == 1


def test_a_cluster_completes_at_min_size_and_then_takes_no_more():
    clusters = IncrementalClusters(threshold=0.3, min_size=3)
    got = [clusters.add(unit(d), k) for k, d in enumerate([0, 2, 4, 6])]
    assert got == [(0, False), (0, False), (0, True), (1, False)]  # the fourth view opens a cluster of its own
    assert clusters.complete() == [0] and clusters.clusters[0].size == 3


def test_the_state_comes_back_and_a_broken_one_is_a_one_line_error():
    clusters = IncrementalClusters(0.3, 3)
    for k, d in enumerate([0, 2, 4, 90]):
        clusters.add(unit(d), f"crop_{k}.png")
    back = IncrementalClusters.from_state(json.loads(json.dumps(clusters.state())))
    assert [c.members for c in back.clusters] == [c.members for c in clusters.clusters]
    assert back.complete() == [0]
    np.testing.assert_allclose(back.clusters[0].mean, clusters.clusters[0].mean)
    assert back.add(unit(91), "next") == clusters.add(unit(91), "next")
    for broken in ({}, {**clusters.state(), "complete": [True]}, {**clusters.state(), "means": [[math.nan]] * 2}):
        with pytest.raises(ValueError) as err:
            IncrementalClusters.from_state(broken)
        assert "\n" not in str(err.value)
    for bad in ((0.0, 3), (2.5, 3), (0.3, 1)):
        with pytest.raises(ValueError):
            IncrementalClusters(*bad)


def test_purity_by_hand():
    assert purity([0, 0, 0, 1, 1], ["cup", "cup", "mug", "mug", "mug"]) == pytest.approx(4 / 5)
    assert purity([], []) == 1.0


def test_the_calibrated_threshold_maximises_balanced_accuracy_as_brute_force_does():
    rng = np.random.default_rng(3)
    within, between = rng.normal(0.5, 0.1, 400), rng.normal(1.0, 0.15, 900)
    t = calibrate_threshold(within, between)
    grid = np.linspace(0.0, 2.0, 4001)
    score = [(np.mean(within <= g) + np.mean(between > g)) / 2 for g in grid]
    best = grid[int(np.argmax(score))]
    assert abs(t - best) < 0.01 and 0.6 < t < 0.9
    assert (np.mean(within <= t) + np.mean(between > t)) / 2 >= max(score) - 1e-9
    with pytest.raises(ValueError):
        calibrate_threshold([], between)


def test_views_of_objects_cluster_by_object_with_the_calibrated_threshold():
    # 6 objects, 40 noisy views each, in 32 dimensions: calibrated on views of other objects, then clustered
    rng = np.random.default_rng(5)

    def views(centres, n):
        feats = np.concatenate([c + rng.normal(0, 0.25, (n, c.size)) for c in centres])
        return feats, np.repeat(np.arange(len(centres)), n)

    train, groups = views(rng.normal(0, 1, (8, 32)), 40)
    t = calibrate_threshold(*pair_distances(train, groups))
    centres = rng.normal(0, 1, (6, 32))
    feats, truth = views(centres, 40)
    order = rng.permutation(len(feats))
    clusters = IncrementalClusters(t, min_size=1000)
    assigned = [clusters.add(feats[i], int(i))[0] for i in order]
    assert purity(assigned, truth[order]) >= 0.95
    assert 6 <= len(clusters.clusters) <= 12
    assert np.allclose(np.linalg.norm(normalised(feats), axis=1), 1.0)
