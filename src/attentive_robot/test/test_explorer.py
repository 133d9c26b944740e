"""The per-base-point exploration state machine: inhibition of return, fallbacks, end conditions, the APF image."""

import math

import numpy as np
import pytest

from apes_common.geometry import PinholeCamera, angular_distance
from attentive_robot.exploration.apf import Candidates
from attentive_robot.exploration.explorer import MEMORY_MAX_TRACKS, CoverageGrid, Explorer, ExplorerParams

R = math.radians


def cands(directions_deg, rho_deg=4.0, area=0.01, ids=None):
    n = len(directions_deg)
    return Candidates(
        np.radians(np.reshape(directions_deg, (-1, 2))),
        np.radians(np.broadcast_to(rho_deg, n)),
        np.broadcast_to(area, n),
        ids=ids,
    )


def dist(a, b):
    return float(angular_distance(a[0], a[1], b[0], b[1]))


def run(explorer, start=(0.0, 0.0), limit=500, refresh=None):
    """Drive the explorer as the node does: target, settle there, record; returns the targets."""
    targets, current = [], start
    for k in range(limit):
        if refresh is not None:
            explorer.update_candidates(refresh(k))
        target = explorer.next_fixation(current)
        if target is None:
            return targets
        targets.append(target)
        explorer.record_fixation(target.direction)
        current = target.direction
    raise AssertionError("explorer did not finish")


FIVE = [(60.0, 10.0), (20.0, -5.0), (-20.0, 30.0), (-60.0, 0.0), (0.0, -50.0)]


def test_params_hold_the_thesis_defaults_and_reject_nonsense():
    p = ExplorerParams()
    assert (p.inhibition_radius_deg, p.max_movements) == (25.0, 49)
    assert p.pan_limits_deg == (-90.0, 90.0) and p.tilt_limits_deg == (-90.0, 90.0)
    assert (p.hfov_deg, p.vfov_deg) == (58.0, 45.0)
    assert p.pan_limits == pytest.approx((-math.pi / 2, math.pi / 2))
    with pytest.raises(ValueError, match="inhibition_radius_deg"):
        ExplorerParams.thesis(inhibition_radius_deg=0.0)
    with pytest.raises(ValueError, match="tilt_limits_deg"):
        ExplorerParams.thesis(tilt_limits_deg=(-100.0, 90.0))
    with pytest.raises(ValueError, match="pan_limits_deg"):
        ExplorerParams.thesis(pan_limits_deg=(10.0, -10.0))
    # Beyond the thesis, on in the defaults (the configured robot), off in the literal variant.
    assert (p.memory_radius_deg, p.coverage_order, p.coverage_cell_deg) == (60.0, "tour", 40.0)
    thesis = ExplorerParams.thesis(max_movements=7)
    assert (thesis.memory_radius_deg, thesis.coverage_order, thesis.max_movements) == (0.0, "nearest", 7)
    assert thesis.inhibition_radius_deg == p.inhibition_radius_deg
    for bad in (-1.0, 181.0, math.inf):
        with pytest.raises(ValueError, match="memory_radius_deg"):
            ExplorerParams.thesis(memory_radius_deg=bad)


def test_five_separated_candidates_are_each_fixated_once_then_the_field_is_explored():
    e = Explorer(ExplorerParams.thesis())
    e.update_candidates(cands(FIVE, ids=[10, 11, 12, 13, 14]))
    targets = run(e)
    first = targets[:5]
    assert all(t.source == "apf" for t in first)
    # Each candidate exactly once, at its centroid (well separated: the critical point is the centroid).
    hit = [int(np.argmin([dist(t.direction, (R(p), R(q))) for p, q in FIVE])) for t in first]
    assert sorted(hit) == [0, 1, 2, 3, 4]
    for t, i in zip(first, hit, strict=True):
        assert dist(t.direction, (R(FIVE[i][0]), R(FIVE[i][1]))) < R(0.05)
    assert first[0].uninhibited_ids == (10, 11, 12, 13, 14)
    assert len(first[4].uninhibited_ids) == 1
    # From the start (0, 0), the nearest basin (20, -5) comes first.
    assert hit[0] == 1
    rest = targets[5:]
    assert rest and all(t.source == "coverage" for t in rest)
    assert e.inhibited_ids == [10, 11, 12, 13, 14] and e.uninhibited_ids == []
    # Done because the field is covered and nothing is uninhibited, well before max_movements.
    assert e.done and e.coverage.complete and len(e.fixations) < 49
    # Coverage targets are cell centres that were unseen when chosen, each a new one.
    assert len({t.direction for t in rest}) == len(rest)


def test_without_candidates_the_fallback_stays_inside_the_limits_and_covers_the_field():
    p = ExplorerParams.thesis(pan_limits_deg=(-60.0, 60.0), tilt_limits_deg=(-30.0, 45.0), max_movements=1000)
    e = Explorer(p)
    targets = run(e)
    assert targets and all(t.source == "coverage" for t in targets)
    arr = np.array([t.direction for t in targets])
    assert np.all(np.isfinite(arr))
    assert np.all((arr[:, 0] >= R(-60)) & (arr[:, 0] <= R(60)) & (arr[:, 1] >= R(-30)) & (arr[:, 1] <= R(45)))
    assert e.coverage.complete and e.done
    assert len(targets) < len(e.coverage.centres)  # every view covers more than its own cell


def test_first_fallback_is_the_nearest_unseen_cell_beyond_the_current_view():
    e = Explorer(ExplorerParams.thesis())
    target = e.next_fixation((0.0, 0.0))
    assert target.source == "coverage"
    # The current view (58 x 45 deg at (0, 0)) counts as seen, so the target lies outside it, on a cell centre.
    assert dist(target.direction, (0.0, 0.0)) > R(22.5)
    centres = e.coverage.centres
    assert np.min(np.hypot(centres[:, 0] - target.pan, centres[:, 1] - target.tilt)) < 1e-12
    unseen = centres[~e.coverage.seen]
    assert dist(target.direction, (0.0, 0.0)) == pytest.approx(
        float(np.min(angular_distance(0.0, 0.0, unseen[:, 0], unseen[:, 1])))
    )


def test_the_explorer_ends_after_max_movements():
    # Discovery keeps finding new candidates and a small radius leaves some uninhibited, so only the movement
    # bound (the default 49) ends the base point.
    rng = np.random.default_rng(5)
    e = Explorer(ExplorerParams.thesis(inhibition_radius_deg=2.0))
    targets = run(e, refresh=lambda k: cands(rng.uniform(-80, 80, (6, 2)), ids=np.arange(6) + 6 * k))
    assert len(targets) == 49 and len(e.fixations) == 49 and e.done
    assert e.next_fixation((0.0, 0.0)) is None
    small = Explorer(ExplorerParams.thesis(max_movements=3))
    small.update_candidates(cands(FIVE))
    assert len(run(small)) == 3


def test_inhibited_ids_follow_the_radius_with_boundary_cases():
    e = Explorer(ExplorerParams.thesis())
    e.update_candidates(cands([(24.99, 0.0), (25.01, 0.0), (-10.0, 20.0), (70.0, 0.0)], ids=[1, 2, 3, 4]))
    assert e.inhibited_ids == []
    e.record_fixation((0.0, 0.0))
    assert e.inhibited_ids == [1, 3] and e.uninhibited_ids == [2, 4]
    # A new candidate set is judged against all past fixations, not only the last one.
    e.record_fixation((R(70), R(0)))
    e.update_candidates(cands([(0.0, 24.0), (70.0, -24.0), (-50.0, -50.0)], ids=[7, 8, 9]))
    assert e.inhibited_ids == [7, 8] and e.uninhibited_ids == [9]
    assert len(e.potential_field()) == 1


def test_already_at_a_maximum_takes_the_next_best_candidate():
    # The head rests on candidate A's centroid without having fixated it: the ascent goes nowhere.
    e = Explorer(ExplorerParams.thesis())
    e.update_candidates(cands([(0.0, 0.0), (50.0, 0.0), (-50.0, 40.0)], area=[0.01, 0.02, 0.01]))
    t = e.next_fixation((0.0, 0.0))
    assert t.source == "apf_alternative"
    # phi at B (50, 0) beats C (-50, 40): same area ratio aside, C is 40 deg off the horizon.
    phi = e.potential_field().value(np.radians([50.0, -50.0]), np.radians([0.0, 40.0]))
    best = (R(50), 0.0) if phi[0] > phi[1] else (R(-50), R(40))
    assert dist(t.direction, best) < R(0.05)


def test_a_maximum_near_a_past_fixation_is_rejected_for_a_candidate_centroid():
    # Two broad uninhibited candidates 26 deg either side of a past fixation merge into one mode ON it.
    e = Explorer(ExplorerParams.thesis())
    e.record_fixation((0.0, 0.0))
    e.update_candidates(cands([(26.0, 0.0), (-26.0, 0.0)], rho_deg=30.0))
    assert e.inhibited_ids == []
    mode = e.potential_field().ascend((R(5), 0.0))
    assert dist(mode.direction, (0.0, 0.0)) < R(0.5)
    t = e.next_fixation((0.0, 0.0))
    assert t.source == "centroid"
    assert min(dist(t.direction, (R(26), 0.0)), dist(t.direction, (R(-26), 0.0))) < 1e-12
    e.record_fixation(t.direction)
    assert len(e.inhibited_ids) == 1  # progress: the fixated one is inhibited now


def test_a_candidate_beyond_the_limits_is_fixated_from_the_limit_and_then_inhibited():
    e = Explorer(ExplorerParams.thesis())
    e.update_candidates(cands([(118.0, 0.0)], rho_deg=10.0))
    t = e.next_fixation((0.0, 0.0))
    assert t.pan == pytest.approx(math.pi / 2) and abs(t.tilt) < R(0.1)
    e.record_fixation(t.direction)
    assert e.inhibited_ids == [0]


def test_record_view_counts_for_coverage_only_and_reset_clears_everything():
    e = Explorer(ExplorerParams.thesis())
    e.update_candidates(cands(FIVE))
    before = e.coverage.fraction
    e.record_view((R(60), R(10)))
    assert e.coverage.fraction > before and e.fixations == [] and e.inhibited_ids == []
    e.record_fixation((R(60), R(10)))
    assert e.fixations == [(pytest.approx(R(60)), pytest.approx(R(10)))]
    e.reset()
    assert e.fixations == [] and e.coverage.fraction == 0.0 and len(e.candidates) == 0


def test_recorded_fixations_are_clipped_into_the_field():
    e = Explorer(ExplorerParams.thesis())
    e.record_fixation((R(200), R(-95)))  # 200 deg wraps to -160, then clips to -90
    assert e.fixations[0] == pytest.approx((-math.pi / 2, -math.pi / 2))


def test_exploration_is_deterministic():
    def once():
        e = Explorer(ExplorerParams.thesis())
        areas = [0.01, 0.02, 0.03, 0.01, 0.2, 0.05, 0.01]
        e.update_candidates(cands(FIVE + [(40.0, 40.0), (-35.0, -20.0)], area=areas))
        return [t.direction for t in run(e, start=(R(5), R(5)))]

    assert once() == once()


def test_coverage_grid_marks_the_pinhole_footprint():
    cam = PinholeCamera.from_fov(640, 480, 50.0, 40.0)
    grid = CoverageGrid((R(-90), R(90)), (R(-90), R(90)), R(5.0), cam)
    assert len(grid.centres) == 36 * 36
    grid.mark_view(0.0, 0.0)
    seen = np.degrees(grid.centres[grid.seen])
    # At the horizon the image spans +-25 x +-20 deg: cell centres (odd multiples of 2.5) at pan 22.5 and
    # tilt 17.5 are in, 27.5 and 22.5 out; the corner (22.5, 17.5) too (tan 17.5 / cos 22.5 < tan 20).
    assert np.abs(seen[:, 0]).max() == pytest.approx(22.5)
    assert np.abs(seen[:, 1]).max() == pytest.approx(17.5)
    assert len(seen) == 10 * 8  # every centre of the 50 x 40 deg rectangle
    # Looking up at 60 deg, the footprint widens in pan (pan degrees shrink with cos tilt).
    grid.reset()
    grid.mark_view(0.0, R(60))
    high = np.degrees(grid.centres[grid.seen])
    assert np.abs(high[np.isclose(high[:, 1], 62.5), 0]).max() > 40.0
    assert grid.nearest_unseen(0.0, 0.0) is not None


def test_apf_image_is_the_field_seen_from_the_robot():
    e = Explorer(ExplorerParams.thesis())
    e.update_candidates(cands([(60.0, 45.0)], rho_deg=10.0))
    img = e.apf_image(90, 60)
    assert img.shape == (60, 90) and img.dtype == np.float32
    assert 0.0 <= img.min() and img.max() <= 1.0 and img.max() > 0.9
    row, col = np.unravel_index(np.argmax(img), img.shape)
    # Pan positive left: 60 deg left of centre is column 15 of 90; tilt 45 up is row 15 of 60.
    assert (row, col) == (pytest.approx(14.5, abs=1), pytest.approx(14.5, abs=1))
    e.record_fixation((R(60), R(45)))
    assert np.all(e.apf_image(9, 6) == 0)  # inhibited: the surface is empty
    with pytest.raises(ValueError):
        e.apf_image(0, 5)


# ------------------------------------------------------------------- remembered candidates (beyond the thesis)


def remembering(radius_deg=60.0, **kw):
    return Explorer(ExplorerParams.thesis(memory_radius_deg=radius_deg, **kw))


def look_right_then_exhaust(e):
    """At (0, 0) the set holds A (10, 0) and B (-45, 0); the ascent goes to A's nearer basin. At A the new set
    holds A only: B, 55 deg away, is outside that view (half hfov 29 deg). Returns the next decision."""
    e.update_candidates(cands([(10.0, 0.0), (-45.0, 0.0)], ids=[1, 2]))
    first = e.next_fixation((0.0, 0.0))
    assert first.source == "apf" and dist(first.direction, (R(10), 0.0)) < R(0.05)
    e.record_fixation(first.direction)
    e.update_candidates(cands([(10.0, 0.0)], ids=[1]))
    assert e.uninhibited_ids == []
    return e.next_fixation(first.direction)


def test_with_the_view_used_up_a_remembered_candidate_comes_before_coverage():
    e = remembering(60.0)
    t = look_right_then_exhaust(e)
    assert t.source == "memory" and t.uninhibited_ids == (2,)
    assert dist(t.direction, (R(-45), 0.0)) < R(0.05)  # an isolated candidate: its centroid is the maximum
    assert t.potential > 0.9
    assert [int(i) for i in e.remembered.ids] == [2]
    # At B the set holds B, now inhibited; A is remembered (55 deg away) but inhibited too: coverage.
    e.record_fixation(t.direction)
    e.update_candidates(cands([(-45.0, 0.0)], ids=[2]))
    after = e.next_fixation(t.direction)
    assert [int(i) for i in e.remembered.ids] == [1] and after.source == "coverage"


def test_the_thesis_switch_and_the_radius_give_the_coverage_fallback():
    thesis = Explorer(ExplorerParams.thesis())  # memory_radius_deg 0: the thesis's O(t) only
    assert thesis.params.memory_radius_deg == 0.0
    t = look_right_then_exhaust(thesis)
    assert t.source == "coverage" and len(thesis.remembered) == 0
    # The old choice exactly: the nearest unseen cell from A.
    unseen = thesis.coverage.centres[~thesis.coverage.seen]
    nearest = float(np.min(angular_distance(R(10), 0.0, unseen[:, 0], unseen[:, 1])))
    assert dist(t.direction, (R(10), 0.0)) == pytest.approx(nearest)
    # B is 55 deg from A: a 50 deg memory does not reach it, and the choice is the thesis's too.
    near = look_right_then_exhaust(remembering(50.0))
    assert near.source == "coverage" and near.direction == t.direction


def test_a_view_that_no_longer_shows_a_remembered_track_forgets_it():
    e = remembering(90.0)
    e.update_candidates(cands([(10.0, 0.0), (-45.0, 0.0), (60.0, 0.0)], ids=[1, 2, 3]))
    e.next_fixation((0.0, 0.0))
    assert len(e.remembered) == 0  # all three are in the current set
    # Looking at (-40, 0), discovery reports only track 1's successor 4: track 2 (in this view) is gone, track 3
    # (100 deg away, outside it) and track 1 (50 deg, outside) are remembered.
    e.record_fixation((R(-40), 0.0))
    e.update_candidates(cands([(-30.0, 10.0)], ids=[4]))
    e.next_fixation((R(-40), 0.0))
    assert sorted(int(i) for i in e.remembered.ids) == [1, 3]
    e.reset()
    assert len(e.remembered) == 0


def test_inhibited_remembered_candidates_do_not_pull():
    e = remembering(90.0)
    e.record_fixation((R(-40), 0.0))  # B at (-45, 0) is within 25 deg of this past fixation
    t = look_right_then_exhaust(e)
    assert t.source == "coverage"


def test_the_memory_is_bounded_oldest_first():
    e = remembering(60.0)
    n = MEMORY_MAX_TRACKS
    # Two sets of 0.6 n tracks each, both outside the view at (0, 0): nothing is forgotten for being out of sight.
    first = np.column_stack([np.linspace(50.0, 80.0, int(0.6 * n)), np.zeros(int(0.6 * n))])
    second = np.column_stack([np.linspace(-80.0, -50.0, int(0.6 * n)), np.zeros(int(0.6 * n))])
    e.update_candidates(cands(first, ids=np.arange(len(first))))
    e.next_fixation((0.0, 0.0))
    e.update_candidates(cands(second, ids=np.arange(len(second)) + 10_000))
    e.next_fixation((0.0, 0.0))
    kept = sorted(int(i) for i in e.remembered.ids)  # the first set's survivors (the second is current)
    assert len(kept) == n - len(second) and kept == list(range(len(first) - len(kept), len(first)))


def test_exploration_with_memory_still_ends_and_fixates_each_candidate_once():
    e = remembering(60.0)
    e.update_candidates(cands(FIVE, ids=[10, 11, 12, 13, 14]))
    targets = run(e)
    assert e.done and e.coverage.complete and len(targets) < 49
    fixated = [int(np.argmin([dist(t.direction, (R(p), R(q))) for p, q in FIVE])) for t in targets[:5]]
    assert sorted(fixated) == [0, 1, 2, 3, 4]  # the current set holds all five: the memory never had to act
    assert {t.source for t in targets[5:]} == {"coverage"}


def test_coverage_in_view_is_the_footprint_of_mark_view():
    cam = PinholeCamera.from_fov(640, 480, 50.0, 40.0)
    grid = CoverageGrid((R(-90), R(90)), (R(-90), R(90)), R(5.0), cam)
    grid.mark_view(R(30), R(-20))
    inside = grid.in_view(grid.centres[:, 0], grid.centres[:, 1], R(30), R(-20))
    assert np.array_equal(inside, grid.seen) and inside.sum() > 0
    # At the horizon the image spans +-25 deg of pan: 24 off-axis is in, 26 out.
    assert grid.in_view(np.radians([54.0, 56.0]), np.zeros(2), R(30), 0.0).tolist() == [True, False]


def line_of_cells(order: str, unseen_deg, memory_radius_deg=0.0) -> Explorer:
    """A one-row field of 15 deg cells (centres -82.5, -67.5, ..., 82.5) seen by a 2 x 2 deg camera: each view
    sees only the cell it is centred on. Every cell is marked seen except unseen_deg."""
    p = ExplorerParams.thesis(
        pan_limits_deg=(-90.0, 90.0),
        tilt_limits_deg=(-5.0, 5.0),
        hfov_deg=2.0,
        vfov_deg=2.0,
        coverage_cell_deg=15.0,
        coverage_order=order,
        memory_radius_deg=memory_radius_deg,
    )
    e = Explorer(p)
    centres = np.degrees(e.coverage.centres[:, 0])
    assert np.allclose(centres, np.arange(-82.5, 90.0, 15.0)) and len(e.coverage.centres) == 12
    e.coverage.seen[:] = ~np.isin(np.round(centres, 6), unseen_deg)
    return e


def test_coverage_order_is_validated():
    assert ExplorerParams.thesis().coverage_order == "nearest"  # the thesis's rule (docs/design.md, gap 3)
    with pytest.raises(ValueError, match="coverage_order"):
        ExplorerParams.thesis(coverage_order="spiral")


def test_the_tour_heads_for_the_nearer_end_where_nearest_turns_back():
    # Gaze at 0, unseen cells at -22.5, 7.5, 37.5, 67.5 on a line. Greedy nearest: 7.5, -22.5, 37.5, 67.5 =
    # 7.5 + 30 + 60 + 30 = 127.5 deg. The shortest open path goes to the nearer end first: -22.5 then rightwards,
    # 22.5 + 90 = 112.5 deg.
    unseen = [-22.5, 7.5, 37.5, 67.5]
    paths = {}
    for order in ("nearest", "tour"):
        e = line_of_cells(order, unseen)
        targets = run(e)
        assert all(t.source == "coverage" for t in targets) and e.coverage.complete
        paths[order] = [round(math.degrees(t.pan), 6) for t in targets]
        assert all(abs(t.tilt) < 1e-12 for t in targets)
    assert paths["nearest"] == [7.5, -22.5, 37.5, 67.5]
    # The plan of the tour's first decision is the whole sweep, target first; nearest plans nothing.
    e = line_of_cells("tour", unseen)
    e.next_fixation((0.0, 0.0))
    assert np.allclose(np.degrees(e.plan), [[-22.5, 0.0], [7.5, 0.0], [37.5, 0.0], [67.5, 0.0]])
    near = line_of_cells("nearest", unseen)
    near.next_fixation((0.0, 0.0))
    assert near.plan.shape == (0, 2)
    assert paths["tour"] == [-22.5, 7.5, 37.5, 67.5]
    length = {k: sum(abs(b - a) for a, b in zip([0.0] + v[:-1], v, strict=True)) for k, v in paths.items()}
    assert length == {"nearest": pytest.approx(127.5), "tour": pytest.approx(112.5)}


def test_the_tour_plans_through_remembered_candidates_too():
    # The same line, one unseen cell at 37.5, and a remembered uninhibited candidate at -20 that is outside the
    # current view: from 0 the shortest path is -20 (20) then 37.5 (57.5) = 77.5 against 37.5 + 57.5 = 95.
    e = line_of_cells("tour", [37.5], memory_radius_deg=60.0)
    e.update_candidates(cands([(-20.0, 0.0)], rho_deg=1.0, ids=[7]))
    e.record_fixation((R(60.0), 0.0))  # one past fixation, far from the candidate: it stays uninhibited
    e.next_fixation((R(60.0), 0.0))  # remembers candidate 7 (seen from 60 it is outside the 2 deg view)
    e.update_candidates(None)
    t = e.next_fixation((0.0, 0.0))
    assert t.source == "memory" and t.uninhibited_ids == (7,)
    assert dist(t.direction, (R(-20.0), 0.0)) < 1e-9
    assert t.potential == pytest.approx(1.0)
    # Beyond the memory radius the candidate is no part of the plan: the cell comes first.
    far = line_of_cells("tour", [37.5], memory_radius_deg=10.0)
    far.update_candidates(cands([(-20.0, 0.0)], rho_deg=1.0, ids=[7]))
    far.record_fixation((R(60.0), 0.0))
    far.next_fixation((R(60.0), 0.0))
    far.update_candidates(None)
    assert far.next_fixation((0.0, 0.0)).direction == pytest.approx((R(37.5), 0.0))


def test_the_tour_on_a_fine_grid_plans_through_the_nearest_cells_only_and_still_covers_the_field():
    p = ExplorerParams.thesis(
        pan_limits_deg=(-60.0, 60.0), tilt_limits_deg=(-30.0, 30.0), coverage_cell_deg=3.0, coverage_order="tour"
    )
    e = Explorer(p)
    assert len(e.coverage.centres) == 40 * 20  # far more than the tour takes
    targets = run(e)
    assert targets and all(t.source == "coverage" for t in targets) and e.coverage.complete
    arr = np.array([t.direction for t in targets])
    assert np.all((np.abs(arr[:, 0]) <= R(60)) & (np.abs(arr[:, 1]) <= R(30)))
    assert len({t.direction for t in targets}) == len(targets)
