"""The steadiness rule: a track becomes a candidate while its size and place on the sphere stay steady, border
segments measured by their edges while the head turns, the state of every level in one update. The rule runs with
the shipped DiscoveryParams (the limits steady_max_area_change 0.05, steady_max_position_change 0.1, steady_alpha
0.15, steady_max_edge_change 0.6)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from apes_common.geometry import PinholeCamera, directions_to_pixels, pixels_to_directions
from attentive_robot.discovery.pipeline import DiscoveryParams
from attentive_robot.discovery.steadiness import NodeViews, TrackSteadiness

DEG = math.pi / 180.0
SHIPPED = DiscoveryParams()


class _Nodes:
    """The node attributes TrackSteadiness reads, for one node."""

    def __init__(self, omega, pan_deg=0.0, radius_deg=5.0):
        self.solid_angle = np.array([omega])
        self.pan = np.array([pan_deg * DEG])
        self.tilt = np.zeros(1)
        self.angular_radius = np.array([radius_deg * DEG])


def test_steadiness_rejects_a_flickering_segment_and_keeps_a_steady_one():
    steady = TrackSteadiness(SHIPPED)
    ids, no_border = np.array([1]), np.zeros(1, bool)
    flicker = [steady.update(ids, _Nodes(0.01 * (1 + k % 2)), no_border, (0.0, 0.0))[0] for k in range(8)]
    assert flicker[0] and not any(flicker[1:])  # unmeasured at first, then a size change of 0.5 a frame
    still = TrackSteadiness(SHIPPED)
    assert all(still.update(ids, _Nodes(0.01 * (1 + 0.01 * k)), no_border, (0.0, 0.0))[0] for k in range(8))
    jumping = TrackSteadiness(SHIPPED)  # the centroid jumps by a fifth of its radius a frame
    assert jumping.update(ids, _Nodes(0.01), no_border, (0.0, 0.0))[0]  # not measured yet
    assert not any(jumping.update(ids, _Nodes(0.01, pan_deg=k % 2), no_border, (0.0, 0.0))[0] for k in range(1, 6))


def test_steadiness_excuses_border_segments_only_while_the_head_turns_and_holds_a_confirmed_track():
    ids, border = np.array([7]), np.ones(1, bool)
    turning = TrackSteadiness(SHIPPED)
    # Entering the view at the border while the head pans: it grows, and that is no flicker.
    assert all(turning.update(ids, _Nodes(0.01 * (1 + k)), border, (k * DEG, 0.0))[0] for k in range(6))
    still = TrackSteadiness(SHIPPED)
    got = [still.update(ids, _Nodes(0.01 * (1 + k)), border, (0.0, 0.0))[0] for k in range(6)]
    assert got[0] and not any(got[1:])
    held = TrackSteadiness(SHIPPED)
    assert held.update(ids, _Nodes(0.01), border, (0.0, 0.0))[0]
    held.confirm(ids)  # reported once: it stays a candidate while tracked
    assert all(held.update(ids, _Nodes(0.01 * (1 + k % 2)), border, (0.0, 0.0))[0] for k in range(1, 6))
    # A track the tracker has forgotten loses its state.
    held.update(np.array([8]), _Nodes(0.01), border, (0.0, 0.0), alive={8})
    assert 7 not in held and 8 in held


def _entering(right_u: float, head_pan: float, camera: PinholeCamera):
    """A node touching the left image border whose right box edge is at right_u px (rows 200-280)."""
    w = max(1, int(round(right_u)))
    pan, tilt = pixels_to_directions(camera, np.array([w / 2.0]), np.array([240.0]), head_pan, 0.0)
    return SimpleNamespace(
        solid_angle=np.array([1e-4 * w]),
        pan=pan,
        tilt=tilt,
        angular_radius=np.array([0.5 * w / camera.fx]),
        bbox=np.array([[0, 200, w, 80]]),
        centroid=np.array([[w / 2.0, 240.0]]),
        radius_px=np.array([0.5 * w]),
        grid=SimpleNamespace(camera=camera),
        labels=np.zeros((192, 256), np.int32),
    )


def test_steadiness_measures_the_far_edge_of_a_border_segment_while_the_head_turns():
    camera = PinholeCamera.from_fov(640, 480, 58.0, 45.0)
    ids, border = np.array([3]), np.ones(1, bool)
    left = np.array([[True, False, False, False]])
    # A surface enters from the left while the head pans: its right edge stays where it is on the sphere.
    edge_pan, _ = pixels_to_directions(camera, np.array([120.0]), np.array([240.0]), 0.0, 0.0)
    heads = [k * 2.0 * DEG for k in range(8)]  # positive pan: the view turns left, the scene moves right
    fixed = [float(directions_to_pixels(camera, edge_pan, np.zeros(1), h, 0.0)[0][0]) for h in heads]
    assert fixed[-1] > fixed[0] + 100  # it grows by 20 px a frame
    entering = TrackSteadiness(SHIPPED)
    got = [
        entering.update(ids, _entering(u, h, camera), border, (h, 0.0), sides=left)[0]
        for u, h in zip(fixed, heads, strict=True)
    ]
    assert all(got)
    m = entering.measures(3)
    assert m.edge_change < 0.05 and m.area_change is None and entering.measures(4) is None
    # A segment that splits and merges at the border: its right edge jumps by half its width every other frame.
    flicker = TrackSteadiness(SHIPPED)
    jumpy = [u * (1.0 if k % 2 else 0.5) for k, u in enumerate(fixed)]
    got = [
        flicker.update(ids, _entering(u, h, camera), border, (h, 0.0), sides=left)[0]
        for u, h in zip(jumpy, heads, strict=True)
    ]
    assert got[0] and not all(got[1:])
    # Without the sides the same flicker is excused while the head turns, as before.
    excused = TrackSteadiness(SHIPPED)
    assert all(
        excused.update(ids, _entering(u, h, camera), border, (h, 0.0))[0] for u, h in zip(jumpy, heads, strict=True)
    )
    # An image that stays still while the head turns 2 deg a frame (22 px, the world turning with it): not steady.
    static = TrackSteadiness(SHIPPED)
    got = [static.update(ids, _entering(60.0, h, camera), border, (h, 0.0), sides=left)[0] for h in heads]
    assert got[0] and not any(got[2:])


def _random_level(rng, n: int, quantum_cols: int, head_pan: float, camera: PinholeCamera):
    """n random nodes of one level seen at head_pan: boxes, centroids, radii, directions of their centroids."""
    x = rng.uniform(0, 500, n)
    y = rng.uniform(0, 380, n)
    w, h = rng.uniform(20, 140, n), rng.uniform(20, 100, n)
    x[: n // 2] = 0.0  # half of them touch the left border
    cu, cv = x + w / 2, y + h / 2
    pan, tilt = pixels_to_directions(camera, cu, cv, head_pan, 0.0)
    return SimpleNamespace(
        solid_angle=rng.uniform(0.005, 0.02, n),
        pan=pan,
        tilt=tilt,
        angular_radius=rng.uniform(0.05, 0.1, n),
        bbox=np.stack([x, y, w, h], axis=1).round().astype(np.int64),
        centroid=np.stack([cu, cv], axis=1),
        radius_px=0.5 * np.hypot(w, h),
        grid=SimpleNamespace(camera=camera),
        labels=np.zeros((quantum_cols * 3 // 4, quantum_cols), np.int32),
    )


def test_steadiness_of_several_levels_at_once_is_that_of_each_level_alone():
    # The pipeline measures every level's nodes in one update (ids unique across levels): the same as one
    # TrackSteadiness per level, node for node, with edges measured while the head turns and states dropped.
    camera = PinholeCamera.from_fov(640, 480, 58.0, 45.0)
    rng = np.random.default_rng(3)
    shared = TrackSteadiness(SHIPPED)
    alone = [TrackSteadiness(SHIPPED) for _ in range(2)]
    id_sets = [np.arange(0, 6), np.arange(100, 105)]
    checked_edges = False
    for frame in range(12):
        head = (0.01 * min(frame, 6), 0.0)  # pans, then holds still
        levels = [
            _random_level(rng, ids.size, cols, head[0], camera) for ids, cols in zip(id_sets, (256, 128), strict=True)
        ]
        sides = [np.zeros((ids.size, 4), bool) for ids in id_sets]
        for sd, lv in zip(sides, levels, strict=True):
            sd[:, 0] = lv.bbox[:, 0] == 0
        alive = {int(t) for ids in id_sets for t in ids[: 4 + frame % 3]}  # some tracks forgotten, for a while
        ids = np.concatenate(id_sets)
        together = shared.update(
            ids,
            NodeViews.concat([NodeViews.of(lv) for lv in levels]),
            np.concatenate(sides).any(axis=1),
            head,
            alive,
            np.concatenate(sides),
            stamp=0.1 * frame,
        )
        apart = np.concatenate(
            [
                st.update(i, lv, sd.any(axis=1), head, alive, sd, stamp=0.1 * frame)
                for st, i, lv, sd in zip(alone, id_sets, levels, sides, strict=True)
            ]
        )
        assert together.tolist() == apart.tolist(), frame
        for st, level_ids in zip(alone, id_sets, strict=True):
            for t in level_ids.tolist():
                assert shared.measures(t) == st.measures(t)
                checked_edges |= st.measures(t) is not None and st.measures(t).edge_change is not None
        assert (
            shared.ages(ids, 2.0).tolist()
            == np.concatenate([st.ages(i, 2.0) for st, i in zip(alone, id_sets, strict=True)]).tolist()
        )
    assert checked_edges  # the border nodes were measured by their edges while the head turned


def test_the_limits_come_from_the_discovery_parameters():
    steady = TrackSteadiness(SHIPPED)
    assert (steady.max_area_change, steady.max_position_change, steady.alpha, steady.max_edge_change) == (
        SHIPPED.steady_max_area_change,
        SHIPPED.steady_max_position_change,
        SHIPPED.steady_alpha,
        SHIPPED.steady_max_edge_change,
    )
    with pytest.raises(ValueError, match="steadiness rule is off"):
        TrackSteadiness(DiscoveryParams(steady_max_area_change=0.0))
    for bad in ({"steady_max_position_change": 0.0}, {"steady_alpha": 0.0}, {"steady_alpha": 1.5}):
        with pytest.raises(ValueError, match="steady_"):
            DiscoveryParams(**bad)
