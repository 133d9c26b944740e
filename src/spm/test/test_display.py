"""spm.display: label colours are stable, spread over the hue circle, and never near an exploration marker's."""

import colorsys
import hashlib
import subprocess
import sys

import pytest

from attentive_robot.exploration.display import CANDIDATE_RGBA, FIXATION_RGBA, PLAN_RGBA, TARGET_RGBA
from spm.display import FREE_HUE_ARCS, MARKER_HUE_MARGIN_DEG, UNKNOWN_RGBA, hue_deg, label_rgba

MARKER_HUES = [17.0, 36.0, 128.0, 227.0, 300.0]  # by hand: inhibited, plan, candidate, fixation, target


def circular_gap(a: float, b: float) -> float:
    d = abs(a - b) % 360.0
    return min(d, 360.0 - d)


def test_marker_hues_by_hand():
    assert round(hue_deg(CANDIDATE_RGBA)) == 128
    assert round(hue_deg(FIXATION_RGBA)) == 227
    assert round(hue_deg(PLAN_RGBA)) == 36
    assert round(hue_deg(TARGET_RGBA)) == 300


def test_free_arcs_leave_out_the_markers_and_cover_the_rest():
    # blocked by hand: [2, 51] (17 and 36 overlap), [113, 143], [212, 242], [285, 315]: 49 + 3 * 30 = 139 deg
    total = sum(hi - lo for lo, hi in FREE_HUE_ARCS)
    assert total == pytest.approx(360.0 - 139.0, abs=0.5)
    assert len(FREE_HUE_ARCS) == 4
    for lo, hi in FREE_HUE_ARCS:
        for h in MARKER_HUES:
            for x in (lo, hi, 0.5 * (lo + hi)):
                assert circular_gap(x, h) >= MARKER_HUE_MARGIN_DEG - 0.5


def test_label_colours_keep_off_the_marker_hues_and_spread():
    labels = [f"label{k}" for k in range(400)] + ["chair", "monitor", "person", "bin", "table", "bookshelf"]
    hues = [hue_deg(label_rgba(lab)) for lab in labels]
    for lab, h in zip(labels, hues, strict=True):
        assert min(circular_gap(h, m) for m in MARKER_HUES) >= MARKER_HUE_MARGIN_DEG - 1e-6, (lab, h)
    # spread: every free arc gets labels, in proportion to its length (+-40 %)
    total = sum(hi - lo for lo, hi in FREE_HUE_ARCS)
    for lo, hi in FREE_HUE_ARCS:
        inside = sum(circular_gap(h, 0.5 * (lo + hi)) <= 0.5 * (hi - lo) + 1e-9 for h in hues)
        expected = len(hues) * (hi - lo) / total
        assert 0.6 * expected <= inside <= 1.4 * expected, (lo, hi, inside, expected)


def test_label_colour_is_a_saturated_colour_from_the_hash_and_unknown_is_grey():
    rgba = label_rgba("chair")
    h, s, v = colorsys.rgb_to_hsv(*rgba[:3])
    assert (round(s, 6), round(v, 6), rgba[3]) == (0.75, 0.95, 1.0)
    assert label_rgba("unknown") == UNKNOWN_RGBA
    assert label_rgba("nothing", unknown="nothing") == UNKNOWN_RGBA
    # two names whose hashes differ get different colours
    assert hashlib.sha1(b"chair").digest()[:4] != hashlib.sha1(b"table").digest()[:4]
    assert label_rgba("chair") != label_rgba("table")


def test_label_colour_is_the_same_in_another_process():
    code = "from spm.display import label_rgba; print(repr(label_rgba('monitor')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == repr(label_rgba("monitor"))
