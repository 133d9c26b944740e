"""The shipped default bundle on rendered views of the bundled scenes: it names a monitor, a chair and a table
seen from a base point it was not trained on, as ground-truth crops and as the recogniser node would crop them."""

import math

import numpy as np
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


def largest_visible(frame, ids):
    areas = {i: int(np.count_nonzero(frame.instance == i)) for i in ids}
    best = max(areas, key=areas.get)
    return best, areas[best]


def test_the_shipped_bundle_is_small_and_says_how_it_was_made():
    b = load_bundle(DEFAULT_BUNDLE)
    assert {"monitor", "chair", "table", "unknown"} <= set(b.labels)
    assert b.meta["training"]["seed"] == 0 and "./apes train" in b.meta["training"]["command"]
    assert len(b.meta["training"]["dataset_hash"]) == 64
    size = sum(f.stat().st_size for f in DEFAULT_BUNDLE.iterdir())
    assert size < 3 * 2**20  # a few MB at most: the backbone comes from its package
    assert set(HELD_OUT["lab"]).isdisjoint(TRAINING["lab"])


def test_a_monitor_a_chair_and_a_table_of_the_lab_seen_from_a_held_out_base_point(recognizer):
    world = SimWorld(load_scene("lab"))
    try:
        world.set_base_point(HELD_OUT["lab"][0])
        objects = world.objects()
        got = {}
        # The desks with their monitors and chairs, from the held-out base point (its heading is 35 deg).
        for pan_deg, tilt_deg in ((-30.0, -15.0), (-20.0, -25.0), (-45.0, -20.0)):
            frame = world.render(math.radians(pan_deg), math.radians(tilt_deg))
            for label in ("monitor", "chair", "table"):
                ids = [o.id for o in objects if o.label == label and np.any(frame.instance == o.id)]
                if not ids or label in got:
                    continue
                oid, area = largest_visible(frame, ids)
                if area < 0.01 * frame.instance.size:
                    continue
                got[label] = recognizer.recognize(frame.rgb, [mask_bbox(frame.instance == oid)])[0].label
    finally:
        world.close()
    assert got == {"monitor": "monitor", "chair": "chair", "table": "table"}
