"""Merges the database did not take are saved again in order once it takes them (spm.pending_saves): a real
PlaceDatabase behind a disk that is full for the first saves."""

import sqlite3
from collections import Counter

import numpy as np
import pytest

from spm.database import PlaceDatabase
from spm.graph import SceneGraph
from spm.pending_saves import PendingSaves


def graph(n: int) -> SceneGraph:
    directions = np.column_stack([np.linspace(-1, 1, n), np.zeros(n)])
    labels = [f"l{k}" for k in range(n)]
    return SceneGraph(directions, labels, [1] * n, [Counter({x: 1}) for x in labels], [0.9] * n, None, set())


class FullDisk:
    """A PlaceDatabase whose first `fails` saves meet a full disk (SQLite's own error), then work."""

    def __init__(self, db, fails):
        self.db, self.fails, self.calls = db, fails, 0

    def save(self, *args, **kwargs):
        self.calls += 1
        if self.calls <= self.fails:
            raise sqlite3.OperationalError("database or disk is full")
        return self.db.save(*args, **kwargs)


def test_merges_a_full_disk_refused_are_stored_in_order_once_it_takes_them(tmp_path):
    with PlaceDatabase(tmp_path / "places.db") as real:
        db = FullDisk(real, fails=3)
        pending = PendingSaves()
        errors = (ValueError, OSError, sqlite3.Error)
        pending.add("lab", graph(2), 0, (0.0, 0.0, 0.0))
        assert pending.flush(db, errors) == [] and "disk is full" in pending.last_error and len(pending) == 1
        pending.add("lab", graph(3), 1, (1.0, 0.0, 0.5))  # the next merge waits behind the first
        assert pending.flush(db, errors) == [] and len(pending) == 2
        assert "lab" not in real  # nothing stored yet
        saved = pending.flush(db, errors)  # the third call fails, then the disk has room again
        assert saved == [] and len(pending) == 2
        saved = pending.flush(db, errors)
        assert [p.base_point for p in saved] == [0, 1] and len(pending) == 0 and pending.last_error is None
        assert real.merged_base_points("lab") == [0, 1]  # both, in order: nothing lost
        assert len(real.load("lab")) == 3 and real.last_base_pose("lab") == pytest.approx((1.0, 0.0, 0.5))
        [info] = real.places()
        assert info["scene_models"] == 2


def test_a_pending_merge_keeps_the_model_it_produced():
    pending = PendingSaves()
    g = graph(2)
    pending.add("lab", g, 0, (0.0, 0.0, 0.0))
    g.labels[0] = "changed later"  # the live model moves on
    assert pending.items[0].graph.labels[0] == "l0"
