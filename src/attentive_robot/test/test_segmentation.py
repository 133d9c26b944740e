"""Felzenszwalb segmentation at the working resolution, and the adjusted Rand index used to check parity."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from attentive_robot.discovery.pipeline import DiscoveryParams, level_segmenters
from attentive_robot.discovery.segmentation import (
    SHADOW_WIDTH_FRAC,
    GraphSegmenter,
    adjusted_rand_index,
    compact_labels,
    felzenszwalb_skimage,
    fill_shadows,
    raster_order,
    scaled_min_size,
    split_at_range_jumps,
)


def test_ari_hand_computed_case():
    # Contingency [[2, 1, 0], [0, 1, 2]]: index 2, rows 3+3, columns 1+1+1, n=6 -> expected 6*3/15 = 1.2,
    # max (6+3)/2 = 4.5, ARI = (2 - 1.2) / (4.5 - 1.2) = 0.8 / 3.3.
    assert adjusted_rand_index([0, 0, 0, 1, 1, 1], [0, 0, 1, 1, 2, 2]) == pytest.approx(0.8 / 3.3)


def test_ari_is_one_for_renamed_partitions_and_symmetric():
    a = np.array([[0, 0, 1], [2, 2, 1]])
    assert adjusted_rand_index(a, a * 7 + 3) == pytest.approx(1.0)
    b = np.array([[0, 1, 1], [2, 2, 2]])
    assert adjusted_rand_index(a, b) == pytest.approx(adjusted_rand_index(b, a))
    assert adjusted_rand_index(a, b) < 1.0


def test_ari_near_zero_for_independent_partitions():
    rng = np.random.default_rng(0)
    assert abs(adjusted_rand_index(rng.integers(0, 5, 20000), rng.integers(0, 5, 20000))) < 0.01


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(0, 3), min_size=2, max_size=40), st.data())
def test_ari_matches_pair_counting_definition(a, data):
    b = data.draw(st.lists(st.integers(0, 3), min_size=len(a), max_size=len(a)))
    # Brute force over all pairs: agreements vs the Rand index expectation (Hubert & Arabie 1985).
    n = len(a)
    same_a = [(i, j) for i in range(n) for j in range(i + 1, n) if a[i] == a[j]]
    same_b = {(i, j) for i in range(n) for j in range(i + 1, n) if b[i] == b[j]}
    both = sum(1 for p in same_a if p in same_b)
    pairs = n * (n - 1) / 2
    expected = len(same_a) * len(same_b) / pairs
    maximum = (len(same_a) + len(same_b)) / 2
    want = 1.0 if maximum == expected else (both - expected) / (maximum - expected)
    assert adjusted_rand_index(a, b) == pytest.approx(want)


def test_min_size_scales_with_area():
    assert scaled_min_size(1000, 640, 480) == 1000
    assert scaled_min_size(1000, 320, 240) == 250
    assert scaled_min_size(1000, 256, 192) == 160
    assert scaled_min_size(1000, 8, 6) == 1


def test_compact_labels_renumbers_in_order():
    assert compact_labels(np.array([[5, 5, 9], [2, 9, 9]])).tolist() == [[1, 1, 2], [0, 2, 2]]


def _real_images():
    import skimage.data as data

    # Only images bundled in the scikit-image wheel (others are fetched at run time and fail offline).
    return {name: getattr(data, name)() for name in ("astronaut", "coffee", "chelsea")}


def test_segments_are_compact_and_at_least_min_size():
    # Every level of the shipped setting: level 0 (256x192, k 600) and the two 128x96 levels (k 600 and 200).
    img = cv2.resize(_real_images()["astronaut"], (640, 480))
    segmenters = level_segmenters(DiscoveryParams())
    assert [(s.width, s.height, s.k, s.min_size) for s in segmenters] == [
        (256, 192, 600.0, 160),  # 1000 px at 640x480, scaled by area
        (128, 96, 600.0, 80),
        (128, 96, 200.0, 40),
    ]
    for seg in segmenters:
        labels = seg.segment(img)
        assert labels.shape == (seg.height, seg.width) and labels.dtype == np.int32
        counts = np.bincount(labels.ravel())
        assert (counts > 0).all()
        assert counts.min() >= seg.min_size
    thesis = level_segmenters(DiscoveryParams.thesis())
    assert [(s.width, s.height, s.sigma, s.k, s.min_size) for s in thesis] == [(640, 480, 0.7, 150.0, 1000)]


def test_parity_with_scikit_image():
    """OpenCV's and scikit-image's implementations agree for the same sigma, k and min size.

    They differ in the smoothing kernel and float rounding, and the algorithm is chaotic (OpenCV against itself with
    +-2 grey levels of noise scores ARI ~0.48 on chelsea, ~0.8 on astronaut). Tolerance: ARI >= 0.4 on each photo,
    >= 0.55 on average, and at least 1.5 times a same-size grid partition's ARI; segment counts within 40%.
    """
    w, h = 320, 240
    seg = GraphSegmenter(0.7, 150, 1000, w, h)
    scores = []
    for name, img in _real_images().items():
        small = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        ours = seg.segment_working(small)
        ref = felzenszwalb_skimage(small, 0.7, 150, seg.min_size)
        ari = adjusted_rand_index(ours, ref)
        grid = (np.arange(h)[:, None] * 6 // h) * 8 + np.arange(w)[None, :] * 8 // w
        assert ari >= 0.4, name
        assert ari >= 1.5 * adjusted_rand_index(ours, grid), name
        n_ours, n_ref = ours.max() + 1, ref.max() + 1
        assert abs(n_ours - n_ref) <= 0.4 * n_ref, (name, n_ours, n_ref)
        scores.append(ari)
    assert np.mean(scores) >= 0.55


def test_resize_to_working_resolution_keeps_content():
    seg = level_segmenters(DiscoveryParams())[0]  # 256x192
    img = np.zeros((480, 640, 3), np.uint8)
    img[:, 320:] = (200, 10, 10)
    small = seg.resize(img)
    assert small.shape == (192, 256, 3)
    assert (small[:, :127] == 0).all() and (small[:, 129:] == (200, 10, 10)).all()
    assert seg.resize(small) is small


def test_two_flat_regions_give_two_segments():
    # The smoothed step makes 1-px columns of intermediate colour; min size (250 px here) folds them in.
    seg = GraphSegmenter(0.7, 150, 1000, 320, 240)
    img = np.full((240, 320, 3), 40, np.uint8)
    img[:, 160:] = 210
    labels = seg.segment_working(img)
    assert labels.max() == 1
    assert (labels[:, :158] == labels[0, 0]).all() and (labels[:, 162:] == labels[0, -1]).all()


def test_invalid_parameters_are_rejected():
    with pytest.raises(ValueError, match="working resolution"):
        GraphSegmenter(0.7, 600, 1000, 0, 192)
    with pytest.raises(ValueError, match="k=0"):
        GraphSegmenter(0.7, 0, 1000, 256, 192)
    with pytest.raises(ValueError, match="expected a 256x192"):
        GraphSegmenter(0.7, 600, 1000, 256, 192).segment_working(np.zeros((10, 10, 3), np.uint8))


def test_range_jumps_part_touching_things_of_one_colour_and_nothing_else():
    # One segment (label 0) over a 40 x 30 image: a chair at 2 m before a door at 3 m (left and right halves),
    # a floor strip along the bottom whose range grows 2 % a row (a slanted surface, no jump), a pixel without a
    # return on the chair, and a second segment (label 1) in one corner at the chair's range.
    labels = np.zeros((30, 40), np.int32)
    labels[:5, :5] = 1
    depth = np.full((30, 40), 2.0)
    depth[:, 20:] = 3.0
    depth[20:, :] = 1.5 * 1.02 ** np.arange(10)[:, None]
    depth[10, 8] = np.nan
    got = split_at_range_jumps(labels, depth, 0.1)
    assert got.min() == 0 and np.unique(got).size == got.max() + 1  # compact
    # every new segment lies inside one old one, and the old boundary stays
    for piece in np.unique(got):
        assert np.unique(labels[got == piece]).size == 1
    chair, door, floor = got[10, 5], got[10, 30], got[25, 20]
    assert len({chair, door, floor, got[2, 2]}) == 4
    left = np.zeros((30, 40), bool)
    left[:20, :20] = True
    left[:5, :5] = False  # the other segment
    assert (got[left] == chair).all() and (got[:20, 20:] == door).all()
    assert (got[20:, :] == floor).all()  # 2 % a row never cuts
    # a missing return never cuts (the chair stays whole around it), and a looser limit joins chair and door
    assert got[10, 8] == chair
    merged = split_at_range_jumps(labels, depth, 0.6)
    assert merged[10, 5] == merged[10, 30] and merged[2, 2] != merged[10, 5]
    with pytest.raises(ValueError, match="does not match"):
        split_at_range_jumps(labels, depth[:, :10], 0.1)
    with pytest.raises(ValueError, match="max_jump"):
        split_at_range_jumps(labels, depth, 0.0)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([(12, 16), (30, 40), (96, 128)]), st.floats(0.0, 0.3))
def test_range_jumps_match_scipys_connected_components_on_the_pixel_graph(seed, shape, holes):
    # The peer: scipy's connected components of the graph whose edges are the 4-neighbour pairs of one label whose
    # ranges differ by at most max_jump of the nearer (or either without a return), numbered by first appearance.
    import scipy.sparse as sparse
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(seed)
    h, w = shape
    labels = cv2.resize(rng.integers(0, 6, (4, 5)).astype(np.int32), (w, h), interpolation=cv2.INTER_NEAREST)
    depth = cv2.resize(rng.uniform(1, 5, (6, 8)), (w, h), interpolation=cv2.INTER_NEAREST)
    depth[rng.random((h, w)) < holes] = np.nan
    index = np.arange(h * w).reshape(h, w)
    known = np.isfinite(depth)
    rows, cols = [], []
    for a, b in (
        ((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
        ((slice(None, -1),), (slice(1, None),)),
    ):
        with np.errstate(invalid="ignore"):
            near = np.abs(depth[a] - depth[b]) <= 0.1 * np.minimum(depth[a], depth[b])
        keep = (labels[a] == labels[b]) & (~(known[a] & known[b]) | near)
        rows.append(index[a][keep])
        cols.append(index[b][keep])
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = sparse.csr_matrix((np.ones(r.size, np.int8), (r, c)), shape=(h * w, h * w))
    _, expected = connected_components(graph, directed=False)
    assert np.array_equal(split_at_range_jumps(labels, depth, 0.1), expected.reshape(h, w))


def test_raster_order_by_hand():
    assert raster_order(np.array([[2, 2, 0], [1, 0, 3]])).tolist() == [[0, 0, 1], [2, 1, 3]]
    already = np.array([[0, 1, 1], [2, 0, 3]])
    assert raster_order(already).tolist() == already.tolist()
    assert raster_order(np.array([[1, 0]])).tolist() == [[0, 1]]


def test_fill_shadows_gives_a_short_gap_of_a_row_its_farther_end_and_leaves_the_rest():
    nan, inf = np.nan, np.inf
    depth = np.array(
        [
            [2.0, 2.0, nan, nan, 3.0, 3.0],  # a gap of 2 between 2 m and 3 m: 3 m
            [3.0, 0.0, inf, 2.0, 2.0, 2.0],  # 0 and inf are no return too: the farther end again
            [nan, 2.0, 2.0, 2.0, 2.0, nan],  # runs at the image border stay
            [2.0, nan, nan, nan, 3.0, 3.0],  # wider than the gap: stays
        ]
    )
    got = fill_shadows(depth, 2)
    want = depth.copy()
    want[0, 2:4] = 3.0
    want[1, 1:3] = 3.0
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(fill_shadows(depth, 0), depth)
    assert np.isnan(depth[0, 2])  # the input is not changed
    with pytest.raises(ValueError, match="range image"):
        fill_shadows(depth[0], 2)


def test_a_shadow_strip_no_longer_joins_a_chair_and_the_door_behind_it():
    # one segment: a chair at 2 m (columns 0-27) before a door at 3 m (32-59), and between them the projector's
    # shadow, 4 columns without a return (the widest shadow at 60 px is 5): left alone it joins the two; filled,
    # the cut lies at the chair's edge
    labels = np.zeros((20, 60), np.int32)
    depth = np.full((20, 60), 3.0)
    depth[:, :28] = 2.0
    depth[:, 28:32] = np.nan
    joined = split_at_range_jumps(labels, depth, 0.1)
    assert np.unique(joined).size == 1
    parted = split_at_range_jumps(labels, fill_shadows(depth, int(SHADOW_WIDTH_FRAC * 60)), 0.1)
    assert np.unique(parted).size == 2
    assert (parted[:, :28] == parted[0, 0]).all() and (parted[:, 28:] == parted[0, 59]).all()
