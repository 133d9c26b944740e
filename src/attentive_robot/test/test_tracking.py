"""Segment tracking: graph matching, the window, lifespans and coherence."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from apes_common.geometry import PinholeCamera, directions_to_pixels, pixels_to_directions
from attentive_robot.discovery.tracking import (
    NodeViews,
    SegmentTracker,
    Signatures,
    TrackSteadiness,
    _agreed,
    _common_motion,
    gated_assignment,
    signature_distance,
)

DEG = math.pi / 180.0


def _sig(rows):
    """Signatures from (pan_deg, tilt_deg, solid_angle, L, a, b) rows."""
    r = np.array(rows, float).reshape(-1, 6)
    return Signatures(r[:, 0] * DEG, r[:, 1] * DEG, r[:, 2], r[:, 3:6], np.zeros(len(r)))


SHAPES = [(-10, 0, 0.02, 50, 40, 20), (5, 5, 0.01, 70, -30, 10), (15, -8, 0.03, 30, 0, -40)]


def test_signature_distance_is_the_weighted_manhattan_of_normalised_terms():
    a = _sig([(0, 0, 0.02, 50, 0, 0)])
    b = _sig([(2, 1, 0.01, 60, 10, -20)])
    scale = 58 * DEG
    position = (2 * DEG * math.cos(0.5 * DEG) + 1 * DEG) / scale
    area = 0.5  # |0.02 - 0.01| / 0.02
    colour = (10 / 100 + 10 / 255 + 20 / 255) / 3
    want = 0.8 * position + 0.7 * area + 0.5 * colour
    assert signature_distance(a, b, (0.8, 0.7, 0.5, 0.0), scale)[0, 0] == pytest.approx(want)
    # Pan wraps: 179 and -179 deg are 2 deg apart.
    c, d = _sig([(179, 0, 0.02, 50, 0, 0)]), _sig([(-179, 0, 0.02, 50, 0, 0)])
    assert signature_distance(c, d, (1, 0, 0, 0), 1.0)[0, 0] == pytest.approx(2 * DEG)


def test_gated_assignment_is_optimal_and_gated():
    # Greedy would take (0, 0) at 0.1 and leave row 1 without a valid match; the optimum matches both.
    cost = np.array([[0.1, 0.2], [0.15, 0.9]])
    rows, cols = gated_assignment(cost, 0.25)
    assert sorted(zip(rows.tolist(), cols.tolist(), strict=True)) == [(0, 1), (1, 0)]
    rows, cols = gated_assignment(np.array([[0.5]]), 0.25)
    assert rows.size == 0


def test_gated_assignment_can_lock_mutual_best_pairs_first():
    # Rows: this frame's floor and a small piece; columns: the floor's track and a neighbour's. Most matches (2, at
    # 0.3 + 0.2) gives the floor's track to the piece; the floor and its track are each other's best (0.01), so the
    # lock keeps them together and the piece, valid for no other track, is left over.
    cost = np.array([[0.01, 0.3], [0.2, 0.9]])
    rows, cols = gated_assignment(cost, 0.5)
    assert sorted(zip(rows.tolist(), cols.tolist(), strict=True)) == [(0, 1), (1, 0)]
    rows, cols = gated_assignment(cost, 0.5, lock_mutual=True)
    assert list(zip(rows.tolist(), cols.tolist(), strict=True)) == [(0, 0)]
    # The rest is still assigned for the most matches, and a mutual best pair above the gate is no match.
    cost = np.array([[0.01, 0.3, 0.9], [0.2, 0.9, 0.1], [0.9, 0.4, 0.3]])
    rows, cols = gated_assignment(cost, 0.5, lock_mutual=True)
    assert list(zip(rows.tolist(), cols.tolist(), strict=True)) == [(0, 0), (1, 2), (2, 1)]
    rows, cols = gated_assignment(np.array([[0.6]]), 0.5, lock_mutual=True)
    assert rows.size == 0 and cols.size == 0


@pytest.mark.parametrize(
    "lock, partial, kept",
    [
        ("all", None, True),
        ("off", None, False),
        ("partial", True, True),
        ("partial", False, False),
        ("partial", None, False),
    ],
)
def test_a_segment_keeps_its_track_when_each_is_the_others_best_match(lock, partial, kept):
    # Position only, 0.5 of a 58 deg scale = 29 deg gate. Frame 1: the floor at 0 deg and a neighbour at 20 deg.
    # Frame 2: the floor at 0.5 deg and a piece at -20 deg, within the gate of the floor's track only.
    # "partial" locks only pairs with a node cut by the border while the head turns (partial None: no turn).
    tracker = SegmentTracker((1.0, 0.0, 0.0, 0.0), 0.5, window=10, position_scale=58 * DEG, lock_mutual=lock)

    def frame(rows):
        sig = _sig(rows)
        if partial is not None:
            sig.partial = np.full(sig.n, partial)
        return tracker.update_signatures(sig)[0]

    first = frame([(0, 0, 0.3, 40, -19, 34), (20, 0, 0.05, 40, -19, 34)])
    second = frame([(0.5, 0, 0.3, 40, -19, 34), (-20, 0, 0.01, 40, -19, 34)])
    if kept:
        assert second[0] == first[0] and second[1] not in first
    else:  # the most matches hands the floor's track to the piece
        assert second[1] == first[0] and second[0] == first[1]


def test_lock_mode_is_checked():
    with pytest.raises(ValueError, match="lock_mutual"):
        SegmentTracker(lock_mutual="sometimes")


def test_ids_survive_known_camera_pan_on_directions():
    tracker = SegmentTracker(window=10, coherence_lifespan=5)
    first, _ = tracker.update_signatures(_sig(SHAPES))
    for k in range(1, 20):
        # Directions are fixed in the world; the camera pans, so only tiny measurement noise changes them.
        noisy = [
            (p + 0.3 * math.sin(k + i), t, a * (1 + 0.05 * math.cos(k)), L, aa, bb)
            for i, (p, t, a, L, aa, bb) in enumerate(SHAPES)
        ]
        ids, _ = tracker.update_signatures(_sig(noisy[::-1]))  # node order changes between frames
        assert ids[::-1].tolist() == first.tolist()


# Seven segments unlike each other and a row of like ones 2.5 deg apart, seen between -20 and -5 deg of pan.
UNLIKE = [(-40 + 9 * i, 10 - 3 * i, 0.01 + 0.004 * i, 30 + 9 * i, -60 + 20 * i, 50 - 15 * i) for i in range(7)]


def _moving_view(k: int, step_deg: float):
    """Frame k of a view that moves by step_deg of pan a frame on the sphere (the head's angles wrong while it
    turns): the signatures and, per node, which member of the row it is (None: an unlike segment)."""
    rows = [(p + step_deg * k, *rest) for p, *rest in UNLIKE]
    members: list[int | None] = [None] * len(UNLIKE)
    for j in range(-40, 40):
        q = -20 + 2.5 * j + step_deg * k
        if -20 <= q <= -5:
            rows.append((q, -15, 0.004, 60, 0, 0))
            members.append(j)
    return _sig(rows), members


@pytest.mark.parametrize("drift_min_matches, handed_on", [(0, True), (5, False)])
def test_the_common_motion_of_the_view_keeps_like_neighbours_on_their_tracks(drift_min_matches, handed_on):
    # The row moves 2 deg a frame, one member entering and one leaving now and then: a member's old place lies 2 deg
    # behind it, its neighbour's 0.5 deg. A gate (0.03: about 2.2 deg of position alone) that admits both pairs,
    # and the assignment's most matches first, hand every track on to the next member unless the old places are
    # moved by the view's motion first: then the member's own lies where it is and its neighbour's beyond the gate.
    tracker = SegmentTracker(match_threshold=0.03, drift_min_matches=drift_min_matches)
    previous: dict[int, int] = {}
    handed = 0
    for k in range(12):
        sig, members = _moving_view(k, 2.0)
        ids, _ = tracker.update_signatures(sig)
        assert ids[: len(UNLIKE)].tolist() == list(range(len(UNLIKE)))  # the unlike ones keep theirs either way
        row = {m: i for m, i in zip(members, ids.tolist(), strict=True) if m is not None}
        if k >= 3:  # the first two moves are measured, not yet predicted
            handed += sum(previous[m] != i for m, i in row.items() if m in previous)
        previous = row
    assert (handed > 0) == handed_on
    want = (2.0 * DEG, 0.0) if drift_min_matches else (0.0, 0.0)
    assert tracker.drift == pytest.approx(want, abs=1e-9)


def test_a_still_view_jittering_has_no_common_motion_nor_one_of_too_few_or_cut_segments():
    # Hand-computed: a shift stands out when |median| > 4 * 1.2533 * 1.4826 * MAD / sqrt(n).
    assert _common_motion(np.array([2.0, 2.0, 2.0, 2.1, 1.9])) == pytest.approx(2.0)  # MAD 0
    # median 0.1, MAD 0.05: 4 standard errors are 0.166 > 0.1; with the MAD at 0.02, 0.066 < 0.1.
    assert _common_motion(np.array([0.1, 0.15, 0.05, 0.2, 0.0])) == 0.0
    assert _common_motion(np.array([0.1, 0.12, 0.08, 0.2, 0.09])) == pytest.approx(0.1)  # MAD 0.01
    # Two measurements in a row must agree: the smaller where they go the same way, else none.
    assert _agreed(0.3, 0.2) == 0.2 and _agreed(-0.1, -0.4) == -0.1
    assert _agreed(0.3, -0.2) == 0.0 and _agreed(0.3, 0.0) == 0.0 and _agreed(0.0, 0.3) == 0.0
    tracker = SegmentTracker(drift_min_matches=5)
    rng = np.random.default_rng(4)
    for _ in range(50):
        jitter = [(p + rng.normal(0, 0.2), t + rng.normal(0, 0.2), *rest) for p, t, *rest in UNLIKE]
        tracker.update_signatures(_sig(jitter))
        assert tracker.drift == (0.0, 0.0)
    # Four matches moving 2 deg a frame are fewer than 5: no motion.
    few = SegmentTracker(drift_min_matches=5)
    for k in range(4):
        few.update_signatures(_moving_view(k, 2.0)[0].subset(np.arange(4)))
        assert few.drift == (0.0, 0.0)
    # Segments cut by the border while the head pans move as they enter the view: they are left out.
    cut = SegmentTracker(drift_min_matches=5)
    for k in range(4):
        sig = _moving_view(k, 2.0)[0]
        sig.partial = np.ones(sig.n, bool)
        cut.update_signatures(sig)
        assert cut.drift == (0.0, 0.0)
    moving = SegmentTracker(drift_min_matches=5)
    for k in range(4):
        moving.update_signatures(_moving_view(k, 2.0)[0])
    assert moving.drift == pytest.approx((2.0 * DEG, 0.0))
    moving.reset()
    assert moving.drift == (0.0, 0.0)
    with pytest.raises(ValueError, match="drift_min_matches"):
        SegmentTracker(drift_min_matches=-1)


def test_lifespan_and_coherence_follow_the_parameters_exactly():
    for lifespan in (1, 3, 5):
        tracker = SegmentTracker(window=10, coherence_lifespan=lifespan)
        for frame in range(1, 9):
            ids, life = tracker.update_signatures(_sig(SHAPES[:1]))
            assert life.tolist() == [frame]
            # The candidate appears exactly at frame coherence_lifespan.
            assert tracker.coherent(life).tolist() == [frame >= lifespan]


def test_hidden_frames_do_not_count_and_do_not_reset_the_lifespan():
    tracker = SegmentTracker(window=10, coherence_lifespan=5)
    for _ in range(3):
        ids, life = tracker.update_signatures(_sig(SHAPES[:2]))
    keep = int(ids[1])
    for _ in range(2):
        tracker.update_signatures(_sig(SHAPES[:1]))
    ids, life = tracker.update_signatures(_sig(SHAPES[:2]))
    assert int(ids[1]) == keep and life.tolist() == [6, 4]


@pytest.mark.parametrize("window", [3, 10])
def test_hidden_fewer_than_window_frames_keeps_its_id_longer_gets_a_new_one(window):
    for hidden, same in ((window - 1, True), (window, False)):
        tracker = SegmentTracker(window=window, coherence_lifespan=5)
        for _ in range(4):
            ids, _ = tracker.update_signatures(_sig(SHAPES))
        old = int(ids[2])
        for _ in range(hidden):
            tracker.update_signatures(_sig(SHAPES[:2]))
        ids, life = tracker.update_signatures(_sig(SHAPES))
        assert (int(ids[2]) == old) is same
        assert int(life[2]) == (5 if same else 1)


def test_a_far_or_different_segment_is_not_matched():
    tracker = SegmentTracker(match_threshold=0.25)
    a, _ = tracker.update_signatures(_sig([(0, 0, 0.02, 50, 0, 0)]))
    b, _ = tracker.update_signatures(_sig([(25, 0, 0.02, 50, 0, 0)]))  # 25 deg away in one frame
    c, _ = tracker.update_signatures(_sig([(25, 0, 0.002, 90, 60, 60)]))  # same place, other size and colour
    assert len({int(a[0]), int(b[0]), int(c[0])}) == 3


def test_memory_is_bounded_by_the_window():
    tracker = SegmentTracker(window=10)
    rng = np.random.default_rng(0)
    for _ in range(300):
        # Every frame brings new, unmatched segments: tracks must still be forgotten after the window.
        rows = [(rng.uniform(-90, 90), rng.uniform(-30, 30), rng.uniform(0.001, 0.05), 50, 0, 0) for _ in range(12)]
        tracker.update_signatures(_sig(rows))
        assert tracker.history_length <= 10
        assert tracker.track_count <= 12 * 10
    frames, tracks, m = tracker.existence_matrix()
    assert m.shape[0] == 10 and frames.tolist() == list(range(290, 300))
    assert tracks.size <= 120


def test_existence_matrix_records_which_node_each_track_was():
    tracker = SegmentTracker(window=4)
    tracker.update_signatures(_sig(SHAPES))
    tracker.update_signatures(_sig([SHAPES[2], SHAPES[0]]))
    frames, tracks, m = tracker.existence_matrix()
    assert frames.tolist() == [0, 1]
    assert m[0].tolist() == [0, 1, 2]
    assert m[1].tolist() == [1, -1, 0]


def test_a_lost_track_is_reidentified_by_place_and_colour_whatever_its_size():
    # A segment that merged with a neighbour: 4x the solid angle, too different for the signature match (0.5).
    before, merged, other = (0, 0, 0.01, 50, 40, 20), (1, 0, 0.04, 52, 40, 20), (1, 0, 0.04, 80, -40, 60)
    for reid, row, same in [(1.0, merged, True), (0.0, merged, False), (1.0, other, False)]:
        tracker = SegmentTracker(match_threshold=0.5, reid_distance=reid, reid_colour=0.05)
        first = [tracker.update_signatures(_sig([before]))[0][0] for _ in range(3)][0]
        ids, lifespans = tracker.update_signatures(_sig([row]))
        assert (ids[0] == first) == same, (reid, row)
        assert lifespans[0] == (4 if same else 1)  # a re-identified track keeps its lifespan
    # Far from where it was (3 equivalent radii): a new track.
    tracker = SegmentTracker(match_threshold=0.5, reid_distance=1.0)
    first = [tracker.update_signatures(_sig([before]))[0][0] for _ in range(3)][0]
    r = math.degrees(math.sqrt(0.04 / math.pi))
    assert tracker.update_signatures(_sig([(3 * r, 0, 0.04, 50, 40, 20)]))[0][0] != first


class _Nodes:
    """The node attributes TrackSteadiness reads, for one node."""

    def __init__(self, omega, pan_deg=0.0, radius_deg=5.0):
        self.solid_angle = np.array([omega])
        self.pan = np.array([pan_deg * DEG])
        self.tilt = np.zeros(1)
        self.angular_radius = np.array([radius_deg * DEG])


def test_steadiness_rejects_a_flickering_segment_and_keeps_a_steady_one():
    steady = TrackSteadiness(0.05, 0.1, alpha=0.15)
    ids, no_border = np.array([1]), np.zeros(1, bool)
    flicker = [steady.update(ids, _Nodes(0.01 * (1 + k % 2)), no_border, (0.0, 0.0))[0] for k in range(8)]
    assert flicker[0] and not any(flicker[1:])  # unmeasured at first, then a size change of 0.5 a frame
    still = TrackSteadiness(0.05, 0.1)
    assert all(still.update(ids, _Nodes(0.01 * (1 + 0.01 * k)), no_border, (0.0, 0.0))[0] for k in range(8))
    jumping = TrackSteadiness(0.05, 0.1)  # the centroid jumps by a fifth of its radius a frame
    assert jumping.update(ids, _Nodes(0.01), no_border, (0.0, 0.0))[0]  # not measured yet
    assert not any(jumping.update(ids, _Nodes(0.01, pan_deg=k % 2), no_border, (0.0, 0.0))[0] for k in range(1, 6))


def test_steadiness_excuses_border_segments_only_while_the_head_turns_and_holds_a_confirmed_track():
    ids, border = np.array([7]), np.ones(1, bool)
    turning = TrackSteadiness(0.05, 0.1)
    # Entering the view at the border while the head pans: it grows, and that is no flicker.
    assert all(turning.update(ids, _Nodes(0.01 * (1 + k)), border, (k * DEG, 0.0))[0] for k in range(6))
    still = TrackSteadiness(0.05, 0.1)
    got = [still.update(ids, _Nodes(0.01 * (1 + k)), border, (0.0, 0.0))[0] for k in range(6)]
    assert got[0] and not any(got[1:])
    held = TrackSteadiness(0.05, 0.1)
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
    entering = TrackSteadiness(0.05, 0.1, max_edge_change=0.3)
    got = [
        entering.update(ids, _entering(u, h, camera), border, (h, 0.0), sides=left)[0]
        for u, h in zip(fixed, heads, strict=True)
    ]
    assert all(got)
    m = entering.measures(3)
    assert m.edge_change < 0.05 and m.area_change is None and entering.measures(4) is None
    # A segment that splits and merges at the border: its right edge jumps by half its width every other frame.
    flicker = TrackSteadiness(0.05, 0.1, max_edge_change=0.3)
    jumpy = [u * (1.0 if k % 2 else 0.5) for k, u in enumerate(fixed)]
    got = [
        flicker.update(ids, _entering(u, h, camera), border, (h, 0.0), sides=left)[0]
        for u, h in zip(jumpy, heads, strict=True)
    ]
    assert got[0] and not all(got[1:])
    # Without the sides the same flicker is excused while the head turns, as before.
    excused = TrackSteadiness(0.05, 0.1, max_edge_change=0.3)
    assert all(
        excused.update(ids, _entering(u, h, camera), border, (h, 0.0))[0] for u, h in zip(jumpy, heads, strict=True)
    )
    # An image that stays still while the head turns 2 deg a frame (22 px, the world turning with it): not steady.
    static = TrackSteadiness(0.05, 0.1, max_edge_change=0.3)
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
    shared = TrackSteadiness(0.05, 0.1, max_edge_change=0.3)
    alone = [TrackSteadiness(0.05, 0.1, max_edge_change=0.3) for _ in range(2)]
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


def test_border_sides():
    from attentive_robot.discovery.pipeline import border_sides, touches_border

    labels = np.array([[0, 0, 1], [2, 3, 1], [2, 2, 1]])
    sides = border_sides(labels, 5)
    assert sides.tolist() == [
        [True, False, True, False],
        [False, True, True, True],
        [True, False, False, True],
        [False, False, False, False],
        [False, False, False, False],
    ]
    assert touches_border(labels, 5).tolist() == [True, True, True, False, False]


def test_a_segment_cut_by_the_border_while_the_head_turns_keeps_its_track_whatever_its_size():
    whole = (20, 0, 0.02, 50, 40, 20)
    cut = (21, 0, 0.002, 50, 40, 20)  # a tenth of it still in view: area term 0.7 * 0.9 = 0.63 > 0.5
    a, b = _sig([whole]), _sig([cut])
    scale = 58 * DEG
    plain = signature_distance(a, b, (0.8, 0.7, 0.5, 0.0), scale)[0, 0]
    a.partial, b.partial = np.zeros(1, bool), np.ones(1, bool)
    excused = signature_distance(a, b, (0.8, 0.7, 0.5, 0.0), scale)[0, 0]
    assert plain - excused == pytest.approx(0.7 * 0.9)
    for flagged, same in ((False, False), (True, True)):
        tracker = SegmentTracker(match_threshold=0.5)
        first = tracker.update_signatures(_sig([whole]))[0][0]
        s = _sig([cut])
        s.partial = np.array([flagged])
        assert bool(tracker.update_signatures(s)[0][0] == first) == same
    # A partial node of an earlier frame is excused too, through the older frames' pool and subsets.
    tracker = SegmentTracker(match_threshold=0.5)
    s = _sig([cut, SHAPES[1]])
    s.partial = np.array([True, False])
    first = tracker.update_signatures(s)[0][0]
    tracker.update_signatures(_sig([SHAPES[1]]))  # the cut segment is hidden for a frame
    back = _sig([whole, SHAPES[1]])
    back.partial = np.zeros(2, bool)
    assert tracker.update_signatures(back)[0][0] == first
