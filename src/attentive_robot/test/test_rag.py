"""Region adjacency graph attributes against hand-computed values and brute force."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from apes_common.geometry import PinholeCamera, angular_radius, pixel_solid_angles, pixels_to_directions
from attentive_robot.discovery.rag import (
    PixelGrid,
    build_rag,
    edge_strengths,
    merge_similar,
    merge_slivers,
    merged_graph,
    rgb_to_lab,
)

# 8 x 6 image: label 0 = left 3 columns, label 1 = top right 5x3 block, label 2 = bottom right 5x3 block.
LABELS = np.array(
    [
        [0, 0, 0, 1, 1, 1, 1, 1],
        [0, 0, 0, 1, 1, 1, 1, 1],
        [0, 0, 0, 1, 1, 1, 1, 1],
        [0, 0, 0, 2, 2, 2, 2, 2],
        [0, 0, 0, 2, 2, 2, 2, 2],
        [0, 0, 0, 2, 2, 2, 2, 2],
    ],
    dtype=np.int32,
)
COLOURS = np.array([(200, 30, 30), (30, 200, 30), (30, 30, 200)], np.uint8)


def _camera(w=8, h=6):
    return PinholeCamera.from_fov(w, h, 58.0, 45.0)


def _graph(labels=LABELS, camera=None, pan=0.0, tilt=0.0):
    camera = camera or _camera(labels.shape[1], labels.shape[0])
    rgb = COLOURS[labels % len(COLOURS)]
    return build_rag(labels, rgb, PixelGrid(camera, labels.shape[1], labels.shape[0]), pan, tilt), camera


def test_hand_computed_attributes():
    g, camera = _graph(pan=0.3, tilt=-0.1)
    assert g.n == 3
    assert g.area_px.tolist() == [18, 15, 15]
    np.testing.assert_allclose(g.centroid, [[1.0, 2.5], [5.0, 1.0], [5.0, 4.0]])
    # Farthest pixel centres: label 0 a corner (1 +- 1, 2.5 +- 2.5); labels 1, 2 a corner (5 +- 2, c +- 1).
    np.testing.assert_allclose(g.radius_px, [math.sqrt(1 + 6.25), math.sqrt(5), math.sqrt(5)])
    assert g.bbox.tolist() == [[0, 0, 3, 6], [3, 0, 5, 3], [3, 3, 5, 3]]
    # Edges with boundary lengths: 0-1 and 0-2 share 3 horizontal neighbour pairs, 1-2 shares 5 vertical ones.
    assert g.edges.tolist() == [[0, 1], [0, 2], [1, 2]]
    assert g.boundary_len.tolist() == [3, 3, 5]
    assert g.neighbours(0) == {1, 2} and g.degree.tolist() == [2, 2, 2]
    np.testing.assert_allclose(g.rgb, COLOURS.astype(float))
    np.testing.assert_allclose(g.lab, rgb_to_lab(COLOURS.astype(float)), atol=1e-4)
    assert g.lab[0, 0] == pytest.approx(45.0, abs=3.0)  # a strong red is L ~ 45 in CIELAB


def test_directions_radii_and_solid_angles_through_the_camera():
    pan, tilt = 0.4, 0.2
    g, camera = _graph(pan=pan, tilt=tilt)
    p, t = pixels_to_directions(camera, g.centroid[:, 0], g.centroid[:, 1], pan, tilt)
    np.testing.assert_allclose(g.pan, p)
    np.testing.assert_allclose(g.tilt, t)
    for i in range(g.n):
        u, v = g.centroid[i]
        assert g.angular_radius[i] == pytest.approx(angular_radius(camera, u, v, g.radius_px[i]))
        ys, xs = np.nonzero(LABELS == i)
        assert g.solid_angle[i] == pytest.approx(pixel_solid_angles(camera, xs, ys).sum())
    # The whole image's solid angle: about hfov * vfov for this small field of view.
    assert g.solid_angle.sum() == pytest.approx(math.radians(58) * math.radians(45), rel=0.1)


def test_camera_motion_moves_directions_not_pixels():
    g0, _ = _graph(pan=0.0, tilt=0.0)
    g1, _ = _graph(pan=0.25, tilt=0.0)
    np.testing.assert_allclose(g1.centroid, g0.centroid)
    # At zero head tilt a pan of the head is a rotation about the vertical axis: every pixel's pan shifts by it.
    np.testing.assert_allclose(g1.pan - g0.pan, 0.25)
    np.testing.assert_allclose(g1.tilt, g0.tilt)


@pytest.mark.parametrize("camera_size", [(16, 12), (20, 15), (8, 6)])
def test_input_resolution_attributes_are_those_of_the_upsampled_masks(camera_size):
    camera = _camera(*camera_size)
    g, _ = _graph(camera=camera)
    full = g.label_image()
    assert full.shape == (camera.height, camera.width)
    for i in range(g.n):
        m = g.mask(i)
        np.testing.assert_array_equal(m, full == i)
        ys, xs = np.nonzero(m)
        assert g.area_px[i] == m.sum()
        np.testing.assert_allclose(g.centroid[i], [xs.mean(), ys.mean()])
        x, y, w, h = g.bbox[i]
        assert (x, y, w, h) == (xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)
        # The radius reaches the centres of the farthest working pixels' blocks, never less than the mask centroid
        # distance to them.
        assert g.radius_px[i] <= np.hypot(xs - g.centroid[i, 0], ys - g.centroid[i, 1]).max() + 1e-9


@settings(max_examples=40, deadline=None)
@given(arrays(np.int32, st.tuples(st.integers(2, 9), st.integers(2, 9)), elements=st.integers(0, 4)))
def test_adjacency_areas_and_radii_match_brute_force(raw):
    # Compact the labels (every label 0..n-1 present), as segmentation guarantees.
    _, labels = np.unique(raw, return_inverse=True)
    labels = labels.reshape(raw.shape).astype(np.int32)
    g, _ = _graph(labels=labels)
    h, w = labels.shape
    edges = {}
    for y in range(h):
        for x in range(w):
            for dy, dx in ((0, 1), (1, 0)):
                yy, xx = y + dy, x + dx
                if yy < h and xx < w and labels[y, x] != labels[yy, xx]:
                    key = tuple(sorted((int(labels[y, x]), int(labels[yy, xx]))))
                    edges[key] = edges.get(key, 0) + 1
    assert [tuple(e) for e in g.edges.tolist()] == sorted(edges)
    assert g.boundary_len.tolist() == [edges[k] for k in sorted(edges)]
    for i in range(g.n):
        ys, xs = np.nonzero(labels == i)
        assert g.area_px[i] == xs.size
        d = np.hypot(xs - g.centroid[i, 0], ys - g.centroid[i, 1]).max()
        assert g.radius_px[i] == pytest.approx(max(d, 0.5))


def test_merge_joins_similar_neighbours_only():
    labels = np.repeat(np.repeat(np.array([[0, 1, 2]], np.int32), 4, axis=0), 4, axis=1)  # three 4x4 columns
    rgb = np.zeros((4, 12, 3), np.uint8)
    rgb[:, 0:4] = (120, 120, 120)
    rgb[:, 4:8] = (124, 121, 119)  # Delta E ~1.5 from the first
    rgb[:, 8:12] = (30, 30, 200)
    grid = PixelGrid(_camera(12, 4), 12, 4)
    g = build_rag(labels, rgb, grid, 0.0, 0.0)
    lut = merge_similar(g, max_delta_e=5.0)
    assert lut.tolist() == [0, 0, 1]
    merged = merged_graph(g, lut, 0.0, 0.0)
    assert merged.n == 2 and merged.area_px.tolist() == [32, 16]
    np.testing.assert_allclose(merged.centroid[0], [3.5, 1.5])
    assert merged.edges.tolist() == [[0, 1]]
    # A strong edge between the two greys keeps them apart.
    strength = np.array([50.0, 0.0])
    assert merge_similar(g, 5.0, strength, max_edge_strength=10.0).tolist() == [0, 1, 2]
    assert merge_similar(g, 0.0).tolist() == [0, 1, 2]


def test_merge_does_not_chain_a_gradient_into_one_region():
    # Ten columns, each 4 Delta E brighter than the last: neighbours are within 5, the ends are ~36 apart.
    n = 10
    labels = np.repeat(np.arange(n, dtype=np.int32)[None, :], 3, axis=0).repeat(3, axis=1)
    rgb = np.zeros(labels.shape + (3,), np.uint8)
    for i in range(n):
        rgb[labels == i] = 60 + 10 * i
    g = build_rag(labels, rgb, PixelGrid(_camera(3 * n, 3), 3 * n, 3), 0.0, 0.0)
    lut = merge_similar(g, max_delta_e=5.0)
    # Updated merged colours stop the chain: more than one region remains, each a contiguous run of columns.
    assert 1 < lut.max() + 1 < n
    assert np.all(np.diff(lut) >= 0)


def test_slivers_join_their_closest_coloured_solid_neighbour():
    # Columns: 6 dark, a 1-px rim of mid-dark, 6 light; plus a 1-px rim along the top of the light block whose only
    # neighbours are the light block and the other rim.
    labels = np.zeros((8, 13), np.int32)
    labels[:, 6] = 1
    labels[:, 7:] = 2
    labels[0, 7:] = 3
    rgb = np.zeros((8, 13, 3), np.uint8)
    rgb[labels == 0] = 40
    rgb[labels == 1] = 70  # closer to the dark side
    rgb[labels == 2] = 200
    rgb[labels == 3] = 190
    g = build_rag(labels, rgb, PixelGrid(_camera(13, 8), 13, 8), 0.0, 0.0)
    assert (g.sums[:, 3] / g.boundary_px).round(2).tolist()[1] == 1.0  # every rim pixel is a boundary pixel
    lut = merge_slivers(g, 1.6)
    assert lut.tolist() == [0, 0, 1, 1]
    assert merge_slivers(g, 0.0).tolist() == [0, 1, 2, 3]


def test_edge_strength_is_the_mean_gradient_along_the_boundary():
    g, _ = _graph()
    grad = np.zeros(LABELS.shape, np.float32)
    grad[:, 2] = 4.0  # left side of the 0|1 and 0|2 boundaries
    s = edge_strengths(g, grad)
    np.testing.assert_allclose(s, [2.0, 2.0, 0.0])


def test_labels_with_gaps_are_renumbered_and_negative_ones_rejected():
    grid = PixelGrid(_camera(3, 1), 3, 1)
    g = build_rag(np.array([[0, 2, 2]], np.int32), np.zeros((1, 3, 3), np.uint8), grid, 0, 0)
    assert g.n == 2 and g.labels.tolist() == [[0, 1, 1]] and g.area_px.tolist() == [1, 2]
    with pytest.raises(ValueError, match="non-negative"):
        build_rag(np.array([[0, -1, 1]], np.int32), np.zeros((1, 3, 3), np.uint8), grid, 0, 0)


@settings(max_examples=30, deadline=None)
@given(arrays(np.int32, st.tuples(st.integers(2, 8), st.integers(2, 8)), elements=st.integers(0, 5)), st.data())
def test_merged_graph_equals_a_graph_built_from_the_merged_labels(raw, data):
    _, labels = np.unique(raw, return_inverse=True)
    labels = labels.reshape(raw.shape).astype(np.int32)
    n = int(labels.max()) + 1
    groups = data.draw(st.lists(st.integers(0, n - 1), min_size=n, max_size=n))
    _, lut = np.unique(groups, return_inverse=True)
    rgb = COLOURS[labels % 3]
    g, camera = _graph(labels=labels)
    merged = merged_graph(g, lut, 0.0, 0.0)
    direct = build_rag(lut[labels].astype(np.int32), rgb, g.grid, 0.0, 0.0)
    for name in (
        "area_px",
        "centroid",
        "radius_px",
        "bbox",
        "rgb",
        "edges",
        "boundary_len",
        "pan",
        "tilt",
        "angular_radius",
        "solid_angle",
    ):
        np.testing.assert_allclose(getattr(merged, name), getattr(direct, name), err_msg=name)
    np.testing.assert_array_equal(merged.labels, direct.labels)
