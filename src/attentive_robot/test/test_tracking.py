"""Segment tracking: graph matching, the window, lifespans and coherence. Trackers run the shipped DiscoveryParams
seen by the shipped camera (the Xtion: the position scale is its 58 deg field of view); a test that changes a field
says why."""

import math

import numpy as np
import pytest

from apes_common.geometry import PinholeCamera
from attentive_robot.discovery.pipeline import DiscoveryParams
from attentive_robot.discovery.tracking import (
    SegmentTracker,
    Signatures,
    _agreed,
    _common_motion,
    gated_assignment,
    signature_distance,
)

DEG = math.pi / 180.0
XTION = PinholeCamera.xtion()


def make_tracker(**changes) -> SegmentTracker:
    """A tracker of the shipped DiscoveryParams with the given fields changed."""
    return SegmentTracker(DiscoveryParams(**changes), XTION)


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
    # Position only (so that the costs are plain angles): the shipped gate 0.5 of the 58 deg scale is 29 deg.
    # Frame 1: the floor at 0 deg and a neighbour at 20 deg. Frame 2: the floor at 0.5 deg and a piece at -20 deg,
    # within the gate of the floor's track only. "partial" locks only pairs with a node cut by the border while the
    # head turns (partial None: no turn).
    tracker = make_tracker(sig_weights=(1.0, 0.0, 0.0, 0.0), track_lock_mutual=lock)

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


def test_the_tracker_runs_the_discovery_parameters_which_are_checked():
    shipped = DiscoveryParams()
    tr = SegmentTracker(shipped, XTION)
    assert tr.weights == shipped.sig_weights and tr.match_threshold == shipped.seg_match_threshold
    assert (tr.window, tr.coherence_lifespan) == (shipped.track_window, shipped.coherence_lifespan)
    assert (tr.reid_distance, tr.reid_colour) == (shipped.reid_distance, shipped.reid_colour)
    assert (tr.lock_mutual, tr.drift_min_matches) == (shipped.track_lock_mutual, shipped.track_drift_min_matches)
    assert tr.position_scale == pytest.approx(58 * DEG)  # position_scale_deg None: the camera's field of view
    assert make_tracker(position_scale_deg=30.0).position_scale == pytest.approx(30 * DEG)
    bad = [
        ("track_lock_mutual", "sometimes"),
        ("track_drift_min_matches", -1),
        ("track_window", 0),
        ("coherence_lifespan", 0),
        ("sig_weights", (0.8, -0.7, 0.5, 0.0)),
        ("seg_match_threshold", 0.0),
        ("position_scale_deg", 0.0),
        ("reid_distance", -1.0),
        ("reid_colour", -0.1),
    ]
    for name, value in bad:
        with pytest.raises(ValueError, match=name):
            DiscoveryParams(**{name: value})


def test_ids_survive_known_camera_pan_on_directions():
    tracker = make_tracker()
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


@pytest.mark.parametrize("drift_min_matches, handed_on", [(0, True), (5, False)])  # 5 shipped, 0 off
def test_the_common_motion_of_the_view_keeps_like_neighbours_on_their_tracks(drift_min_matches, handed_on):
    # The row moves 2 deg a frame, one member entering and one leaving now and then: a member's old place lies 2 deg
    # behind it, its neighbour's 0.5 deg. A gate (0.03: about 2.2 deg of position alone) that admits both pairs,
    # and the assignment's most matches first, hand every track on to the next member unless the old places are
    # moved by the view's motion first: then the member's own lies where it is and its neighbour's beyond the gate.
    tracker = make_tracker(seg_match_threshold=0.03, track_drift_min_matches=drift_min_matches)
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
    tracker = make_tracker()  # track_drift_min_matches 5
    rng = np.random.default_rng(4)
    for _ in range(50):
        jitter = [(p + rng.normal(0, 0.2), t + rng.normal(0, 0.2), *rest) for p, t, *rest in UNLIKE]
        tracker.update_signatures(_sig(jitter))
        assert tracker.drift == (0.0, 0.0)
    # Four matches moving 2 deg a frame are fewer than 5: no motion.
    few = make_tracker()
    for k in range(4):
        few.update_signatures(_moving_view(k, 2.0)[0].subset(np.arange(4)))
        assert few.drift == (0.0, 0.0)
    # Segments cut by the border while the head pans move as they enter the view: they are left out.
    cut = make_tracker()
    for k in range(4):
        sig = _moving_view(k, 2.0)[0]
        sig.partial = np.ones(sig.n, bool)
        cut.update_signatures(sig)
        assert cut.drift == (0.0, 0.0)
    moving = make_tracker()
    for k in range(4):
        moving.update_signatures(_moving_view(k, 2.0)[0])
    assert moving.drift == pytest.approx((2.0 * DEG, 0.0))
    moving.reset()
    assert moving.drift == (0.0, 0.0)


def test_lifespan_and_coherence_follow_the_parameters_exactly():
    for lifespan in (1, 3, 5):  # 5 shipped; the others show that it is the parameter
        tracker = make_tracker(coherence_lifespan=lifespan)
        for frame in range(1, 9):
            ids, life = tracker.update_signatures(_sig(SHAPES[:1]))
            assert life.tolist() == [frame]
            # The candidate appears exactly at frame coherence_lifespan.
            assert tracker.coherent(life).tolist() == [frame >= lifespan]


def test_hidden_frames_do_not_count_and_do_not_reset_the_lifespan():
    tracker = make_tracker()
    for _ in range(3):
        ids, life = tracker.update_signatures(_sig(SHAPES[:2]))
    keep = int(ids[1])
    for _ in range(2):
        tracker.update_signatures(_sig(SHAPES[:1]))
    ids, life = tracker.update_signatures(_sig(SHAPES[:2]))
    assert int(ids[1]) == keep and life.tolist() == [6, 4]


@pytest.mark.parametrize("window", [3, 10])  # 10 shipped; 3 shows that it is the parameter
def test_hidden_fewer_than_window_frames_keeps_its_id_longer_gets_a_new_one(window):
    for hidden, same in ((window - 1, True), (window, False)):
        tracker = make_tracker(track_window=window)
        for _ in range(4):
            ids, _ = tracker.update_signatures(_sig(SHAPES))
        old = int(ids[2])
        for _ in range(hidden):
            tracker.update_signatures(_sig(SHAPES[:2]))
        ids, life = tracker.update_signatures(_sig(SHAPES))
        assert (int(ids[2]) == old) is same
        assert int(life[2]) == (5 if same else 1)


def test_a_far_or_different_segment_is_not_matched():
    # The shipped gate is 0.5: 45 deg of position alone costs 0.8 * 45 / 58 = 0.62; the same place with a tenth of
    # the solid angle and another colour costs 0.7 * 0.9 + 0.5 * 0.29 = 0.78. Neither is near enough to be
    # re-identified either (9.8 equivalent radii away; a colour difference of 0.29 against reid_colour 0.05).
    tracker = make_tracker()
    a, _ = tracker.update_signatures(_sig([(0, 0, 0.02, 50, 0, 0)]))
    b, _ = tracker.update_signatures(_sig([(45, 0, 0.02, 50, 0, 0)]))  # 45 deg away in one frame
    c, _ = tracker.update_signatures(_sig([(45, 0, 0.002, 90, 60, 60)]))  # same place, other size and colour
    assert len({int(a[0]), int(b[0]), int(c[0])}) == 3


def test_memory_is_bounded_by_the_window():
    tracker = make_tracker()  # track_window 10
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
    tracker = make_tracker()
    tracker.update_signatures(_sig(SHAPES))
    tracker.update_signatures(_sig([SHAPES[2], SHAPES[0]]))
    frames, tracks, m = tracker.existence_matrix()
    assert frames.tolist() == [0, 1]
    assert m[0].tolist() == [0, 1, 2]
    assert m[1].tolist() == [1, -1, 0]


def test_a_lost_track_is_reidentified_by_place_and_colour_whatever_its_size():
    # A segment that merged with a neighbour: 4x the solid angle, too different for the signature match (0.5).
    # reid_distance 1.0 shipped; 0 turns re-identification off.
    before, merged, other = (0, 0, 0.01, 50, 40, 20), (1, 0, 0.04, 52, 40, 20), (1, 0, 0.04, 80, -40, 60)
    for reid, row, same in [(1.0, merged, True), (0.0, merged, False), (1.0, other, False)]:
        tracker = make_tracker(reid_distance=reid)
        first = [tracker.update_signatures(_sig([before]))[0][0] for _ in range(3)][0]
        ids, lifespans = tracker.update_signatures(_sig([row]))
        assert (ids[0] == first) == same, (reid, row)
        assert lifespans[0] == (4 if same else 1)  # a re-identified track keeps its lifespan
    # Far from where it was (3 equivalent radii): a new track.
    tracker = make_tracker()
    first = [tracker.update_signatures(_sig([before]))[0][0] for _ in range(3)][0]
    r = math.degrees(math.sqrt(0.04 / math.pi))
    assert tracker.update_signatures(_sig([(3 * r, 0, 0.04, 50, 40, 20)]))[0][0] != first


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
    # A tenth of it still in view: the area term 0.7 * 0.9 = 0.63 alone exceeds the gate 0.5. Its mean colour moved
    # by 0.086 (mean normalised CIELAB), more than the shipped reid_colour 0.05: re-identification, which ignores
    # sizes, does not take the track back, so only the partial flag can keep it.
    whole = (20, 0, 0.02, 50, 40, 20)
    cut = (21, 0, 0.002, 60, 60, 40)
    a, b = _sig([whole]), _sig([cut])
    scale = 58 * DEG
    plain = signature_distance(a, b, (0.8, 0.7, 0.5, 0.0), scale)[0, 0]
    a.partial, b.partial = np.zeros(1, bool), np.ones(1, bool)
    excused = signature_distance(a, b, (0.8, 0.7, 0.5, 0.0), scale)[0, 0]
    assert plain - excused == pytest.approx(0.7 * 0.9)
    for flagged, same in ((False, False), (True, True)):
        tracker = make_tracker()
        first = tracker.update_signatures(_sig([whole]))[0][0]
        s = _sig([cut])
        s.partial = np.array([flagged])
        assert bool(tracker.update_signatures(s)[0][0] == first) == same
    # A partial node of an earlier frame is excused too, through the older frames' pool and subsets.
    tracker = make_tracker()
    s = _sig([cut, SHAPES[1]])
    s.partial = np.array([True, False])
    first = tracker.update_signatures(s)[0][0]
    tracker.update_signatures(_sig([SHAPES[1]]))  # the cut segment is hidden for a frame
    back = _sig([whole, SHAPES[1]])
    back.partial = np.zeros(2, bool)
    assert tracker.update_signatures(back)[0][0] == first
