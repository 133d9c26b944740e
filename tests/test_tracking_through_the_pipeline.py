"""Segment tracking through the discovery pipeline on the synthetic world (apes_sim.synthetic): ids under a known
camera pan, and shapes hidden for fewer or more frames than the window."""

import math

import numpy as np
import pytest

from apes_common.geometry import PinholeCamera, angular_distance
from apes_sim.synthetic import SyntheticWorld
from attentive_robot.discovery.pipeline import DiscoveryParams, DiscoveryPipeline

DEG = math.pi / 180.0


def _world(hidden_shape_first=False):
    camera = PinholeCamera.from_fov(160, 120, 58.0, 45.0)
    shapes = [
        (-12.0, 4.0, 12.0, (200, 40, 40), "rect"),
        (10.0, -6.0, 11.0, (40, 160, 60), "ellipse"),
        (2.0, 12.0, 9.0, (40, 60, 200), "box"),
    ]
    return SyntheticWorld(camera, seed=3, resolution_deg=0.3, objects=shapes, noise=1.5), camera


def _params(**kw):
    # One segmentation level: these tests are about the tracker, not about the coarse level's extra candidates.
    return DiscoveryParams(working_width=160, working_height=120, extra_levels=(), **kw)


def _shape_candidates(result, world, ids=(6, 7, 8)):
    """Candidate id covering each shape's direction (by angular distance to the shape centre), or None."""
    out = {}
    objs = {o.id: o for o in world.objects()}
    for sid in ids:
        p, t = objs[sid].direction
        best = [c for c in result.candidates if angular_distance(c.pan, c.tilt, p, t) < 2.5 * DEG]
        out[sid] = best[0].id if len(best) == 1 else None
    return out


def test_shapes_keep_their_ids_under_a_known_camera_pan():
    world, camera = _world()
    params = _params()
    pipe = DiscoveryPipeline(params, camera)
    # A steady track is a candidate at steady_lifespan frames (the steadiness rule stands in for the lifespan count).
    first = params.steady_lifespan if params.steady_max_area_change > 0 else params.coherence_lifespan
    seen = []
    for k in range(16):
        fr = world.render((-6.0 + 0.8 * k) * DEG, 0.0)  # 0.8 deg per frame, 12 deg in all
        res = pipe.process(fr.rgb, fr.pan, fr.tilt)
        ids = _shape_candidates(res, world)
        if k < first - 1:
            assert all(v is None for v in ids.values())  # no candidate before that lifespan
        else:
            assert all(v is not None for v in ids.values()), (k, ids)
            seen.append(ids)
    assert all(s == seen[0] for s in seen)


@pytest.mark.parametrize("hidden, same", [(9, True), (10, False)])
def test_hidden_shape_comes_back_with_its_id_only_within_the_window(hidden, same):
    world, camera = _world()
    pipe = DiscoveryPipeline(_params(), camera)
    pan = 0.0
    for _ in range(6):
        fr = world.render(pan, 0.0)
        before = _shape_candidates(pipe.process(fr.rgb, fr.pan, fr.tilt), world)
    world.hidden = {6}
    for _ in range(hidden):
        fr = world.render(pan, 0.0)
        res = pipe.process(fr.rgb, fr.pan, fr.tilt)
        assert _shape_candidates(res, world, ids=(6,))[6] is None
    world.hidden = set()
    fr = world.render(pan, 0.0)
    res = pipe.process(fr.rgb, fr.pan, fr.tilt)
    after = _shape_candidates(res, world)
    assert after[7] == before[7] and after[8] == before[8]
    if same:
        assert after[6] == before[6]  # a returning track is a candidate at once: its lifespan was kept
    else:
        assert after[6] is None  # a new track, not coherent yet
        objs = {o.id: o for o in world.objects()}
        p, t = objs[6].direction
        j = int(np.argmin(angular_distance(res.graph.pan, res.graph.tilt, p, t)))
        assert int(res.lifespans[j]) == 1 and int(res.track_ids[j]) != before[6]


@pytest.mark.parametrize("rate, min_age, first", [(10.0, 0.0, 2), (10.0, 0.4, 5), (10.0, 0.8, 9), (5.0, 0.4, 3)])
def test_a_still_head_asks_a_track_to_have_been_seen_for_a_while(rate, min_age, first):
    world, camera = _world()
    pipe = DiscoveryPipeline(_params(still_min_age_s=min_age), camera)
    fr = world.render(0.0, 0.0)
    for k in range(first + 3):  # `first` frames at `rate` until the shapes are candidates
        ids = _shape_candidates(pipe.process(fr.rgb, fr.pan, fr.tilt, stamp=k / rate), world)
        found = [v is not None for v in ids.values()]
        assert all(found) if k >= first - 1 else not any(found), (k, ids)


def test_a_still_head_whose_time_goes_back_still_finds_the_shapes():
    # A bag replayed from its start: the stamps jump back by 100 s. The candidates keep their ids, and a shape that
    # appeared just before the jump is found 0.4 s after it by the new clock (not 100 s later).
    world, camera = _world()
    pipe = DiscoveryPipeline(_params(), camera)
    world.hidden = {8}
    for k in range(8):
        if k == 6:
            world.hidden = set()
        fr = world.render(0.0, 0.0)
        before = _shape_candidates(pipe.process(fr.rgb, fr.pan, fr.tilt, stamp=100.0 + 0.1 * k), world)
    assert before[6] is not None and before[8] is None
    for k in range(6):
        ids = _shape_candidates(pipe.process(fr.rgb, fr.pan, fr.tilt, stamp=0.1 * k), world)
        assert ids[6] == before[6] and ids[7] == before[7]
        assert (ids[8] is not None) == (k >= 4), (k, ids)


def test_without_stamps_a_still_head_asks_for_steady_lifespan_frames():
    world, camera = _world()
    params = _params(still_min_age_s=0.8)
    pipe = DiscoveryPipeline(params, camera)
    fr = world.render(0.0, 0.0)
    for k in range(params.steady_lifespan + 2):
        ids = _shape_candidates(pipe.process(fr.rgb, fr.pan, fr.tilt), world)
        found = [v is not None for v in ids.values()]
        assert all(found) if k >= params.steady_lifespan - 1 else not any(found), (k, ids)


def test_a_candidate_found_while_the_head_turns_stays_one_when_it_stops():
    world, camera = _world()
    params = _params(still_min_age_s=0.8)
    pipe = DiscoveryPipeline(params, camera)
    seen = []
    for k in range(10):
        pan = (-6.0 + 0.8 * min(k, params.steady_lifespan)) * DEG  # turns 0.8 deg a frame, then stops
        fr = world.render(pan, 0.0)
        ids = _shape_candidates(pipe.process(fr.rgb, fr.pan, fr.tilt, stamp=0.1 * k), world)
        if k >= params.steady_lifespan - 1:
            assert all(v is not None for v in ids.values()), (k, ids)
            seen.append(ids)
    assert all(s == seen[0] for s in seen)
