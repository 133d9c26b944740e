"""The shipped default bundle on rendered views of the bundled scenes: it names a monitor, a chair and a table
seen from a base point it was not trained on, as ground-truth crops and as the recogniser node would crop them."""

import itertools
import math

import pytest

from apes_eval.recognition import HELD_OUT, TRAINING
from apes_sim.scene import load_scene
from apes_sim.world import SimWorld
from object_recognition.bundle import load_bundle
from object_recognition.crops import mask_bbox
from object_recognition.recognizer import DEFAULT_BUNDLE, Recognizer


@pytest.fixture(scope="module")
def recognizer():
    return Recognizer(DEFAULT_BUNDLE)


def whole_in_view(frame, ids):
    """The largest of the objects ids seen whole (their mask clear of the image border), and its area."""
    best, area = None, 0
    for i in ids:
        m = frame.instance == i
        if m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any():
            continue
        if m.sum() > area:
            best, area = i, int(m.sum())
    return best, area


def test_the_shipped_bundle_is_small_and_says_how_it_was_made():
    b = load_bundle(DEFAULT_BUNDLE)
    assert {"monitor", "chair", "table", "unknown"} <= set(b.labels)
    assert b.meta["training"]["seed"] == 0 and "./apes train" in b.meta["training"]["command"]
    assert len(b.meta["training"]["dataset_hash"]) == 64
    size = sum(f.stat().st_size for f in DEFAULT_BUNDLE.iterdir())
    # a few MB at most: the backbone comes from its package; the heads and the rehearsal set for learning
    # (object_recognition.learning: 1000 held-out features in float16) are each under 3 MB
    assert size < 6 * 2**20
    assert b.rehearsal is not None and len(b.rehearsal[1]) <= 40 * len(b.labels) + 160
    assert b.meta["class_sizes_m"] and set(b.meta["class_sizes_m"]) <= set(b.labels)
    assert set(HELD_OUT["lab"]).isdisjoint(TRAINING["lab"])


def test_a_monitor_a_chair_and_a_table_of_the_lab_seen_from_a_held_out_base_point(recognizer):
    world = SimWorld(load_scene("lab"))
    try:
        world.set_base_point(HELD_OUT["lab"][0])
        objects = world.objects()
        views: dict[str, list[str]] = {}
        # From the held-out base point (heading 35 deg), the views around a direction of each (pan +-10 deg, tilt
        # +-5 deg) where an instance is seen whole and covers 1 % of the image: most of them name it. (One view is
        # a borderline crop: the chair at (0, -20) deg is chair 0.54 < the threshold 0.6, so unknown.)
        for label, (pan_deg, tilt_deg) in {
            "monitor": (-30.0, -15.0),
            "chair": (0.0, -20.0),
            "table": (-10.0, -10.0),
        }.items():
            for dpan, dtilt in itertools.product((-10.0, -5.0, 0.0, 5.0, 10.0), (-5.0, 0.0, 5.0)):
                frame = world.render(math.radians(pan_deg + dpan), math.radians(tilt_deg + dtilt))
                oid, area = whole_in_view(frame, [o.id for o in objects if o.label == label])
                if oid is not None and area > 0.01 * frame.instance.size:
                    box = mask_bbox(frame.instance == oid)
                    views.setdefault(label, []).append(recognizer.recognize(frame.rgb, [box])[0].label)
    finally:
        world.close()
    for label in ("monitor", "chair", "table"):
        named = views.get(label, [])
        assert len(named) >= 5, (label, named)  # enough views to judge by
        assert named.count(label) > len(named) / 2, (label, named)
