"""Place recognition: a scene model names the place it comes from, with a confidence and a margin."""

import math

import numpy as np
import pytest

from spm.graph import temporary_ssm
from spm.params import SpmParams
from spm.place_recognition import recognize_place, score_place

D = math.radians
P = SpmParams()


def place(objects, offset_deg=0.0, noise_deg=0.0, seed=0):
    rng = np.random.default_rng(seed)
    dirs = np.array([(D(p - offset_deg), D(t)) for p, t, _ in objects]) + rng.normal(0, D(noise_deg), (len(objects), 2))
    return temporary_ssm(dirs, [lab for *_, lab in objects], np.full(len(objects), 0.9), None, P)


LAB = [
    (-40, -10, "chair"),
    (-20, -10, "table"),
    (0, 5, "monitor"),
    (15, 5, "monitor"),
    (30, 25, "whiteboard"),
    (50, -5, "bin"),
    (70, 10, "bookshelf"),
]
LOUNGE = [
    (-50, -10, "sofa"),
    (-20, -15, "table"),
    (-5, -10, "chair"),
    (20, 5, "plant"),
    (45, 20, "picture"),
    (60, 0, "door"),
    (80, -5, "chair"),
]


def test_a_view_of_a_place_names_it_with_a_margin():
    places = {"lab": place(LAB), "lounge": place(LOUNGE)}
    ssm = place(LAB[1:6], offset_deg=30.0, noise_deg=1.0)  # another base point: turned 30 deg, part of the room
    result = recognize_place(ssm, places, P)
    assert result.best == "lab"
    assert [s.place for s in result.ranking] == ["lab", "lounge"]
    assert result.confidence > 0.8  # all five nodes explained, each nearly perfectly
    assert result.margin == pytest.approx(result.ranking[0].score - result.ranking[1].score)
    assert result.margin > 0.5
    assert math.degrees(result.ranking[0].dpan) == pytest.approx(30.0, abs=2.0)
    ssm = place(LOUNGE[2:], offset_deg=-20.0, noise_deg=1.0)
    assert recognize_place(ssm, places, P).best == "lounge"


def test_score_by_hand():
    spm = place([(0, 0, "a"), (30, 0, "b")])
    ssm = place([(0, 0, "a"), (30, 6, "b"), (60, 0, "c")])
    # a matches at cost 0; b: its tilt differs by 6 deg after the median registration (dtilt = 3 deg over the two
    # pairs, so each differs by 3 deg): cost 0.2 * 3 / 15 = 0.04 each; c has no partner. Neighbour terms: a and b
    # are 30 deg apart, beyond the edge radius, so no edges.
    s = score_place(ssm, spm, P)
    assert s.matches == 2
    assert s.score == pytest.approx(((1 - 0.04 / 1.0) + (1 - 0.04 / 1.0)) / 3)


def test_nothing_in_common_names_no_place():
    places = {"lab": place(LAB)}
    result = recognize_place(place([(0, 0, "plant"), (20, 0, "sofa")]), places, P)
    assert result.best == "" and result.confidence == 0.0 and result.ranking[0].matches == 0
    assert recognize_place(place(LAB), {}, P).best == ""


def test_two_places_of_one_arrangement_are_told_apart_by_their_objects_looks():
    # Two rooms with the same objects in the same places; the scene model's objects look like the second room's
    # (features: cosine 1 with them, 0.5 with the first room's, below FEATURE_FLOOR): it names the second room,
    # and without features the two rooms tie.
    def with_features(g, feats):
        g.features = np.asarray(feats, dtype=float)
        return g

    rng = np.random.default_rng(1)
    look_b = np.abs(rng.normal(size=(len(LAB), 8)))
    orth = np.abs(rng.normal(size=(len(LAB), 8)))
    orth -= (orth * look_b).sum(1, keepdims=True) / (look_b * look_b).sum(1, keepdims=True) * look_b
    unit_b = look_b / np.linalg.norm(look_b, axis=1, keepdims=True)
    unit_o = orth / np.linalg.norm(orth, axis=1, keepdims=True)
    look_a = 0.5 * unit_b + math.sqrt(0.75) * unit_o  # cosine 0.5 with look_b
    room_a, room_b = with_features(place(LAB), look_a), with_features(place(LAB), look_b)
    ssm = with_features(place(LAB[1:6], offset_deg=30.0), look_b[1:6])
    result = recognize_place(ssm, {"room_a": room_a, "room_b": room_b}, P)
    assert result.best == "room_b"
    assert result.ranking[1].score == pytest.approx(0.0)  # every match counts nothing: cosine 0.5 <= 0.6
    assert result.confidence > 0.8
    plain = recognize_place(place(LAB[1:6], offset_deg=30.0), {"room_a": place(LAB), "room_b": place(LAB)}, P)
    assert plain.ranking[0].score == pytest.approx(plain.ranking[1].score)
