"""The store of unknown candidates (object_recognition.unknown_store): crops on disk, clusters that survive a
restart and a kill at any moment, refused bad input."""

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from object_recognition.unknown_store import StoreError, UnknownStore


def unit(deg):
    return [math.cos(math.radians(deg)), math.sin(math.radians(deg))]


def crop(value):
    return np.full((8, 8, 3), value, np.uint8)


def test_crops_go_to_disk_and_the_clusters_come_back_after_a_restart(tmp_path):
    store = UnknownStore(tmp_path / "unknown", threshold=0.3, min_size=3)
    got = [store.add(crop(10 * k), unit(d), f"b0_f{k}") for k, d in enumerate([0, 2, 90, 4])]
    assert got == [(0, False), (0, False), (1, False), (0, True)]
    again = UnknownStore(tmp_path / "unknown", threshold=0.3, min_size=3)
    assert again.clusters.complete() == [0]
    for a, b in zip(again.clusters.clusters, store.clusters.clusters, strict=True):  # exactly as they were
        np.testing.assert_array_equal(a.mean, b.mean)
    assert [p.name for p in again.members(0)] == ["b0_f0.png", "b0_f1.png", "b0_f3.png"]
    assert all(p.is_file() for p in again.members(0))
    assert again.add(crop(1), unit(91), "b1_f0") == (1, False)


def test_bad_input_is_refused_and_changes_nothing(tmp_path):
    store = UnknownStore(tmp_path / "u", 0.3, 3)
    store.add(crop(1), unit(0), "a")
    before = (tmp_path / "u" / "journal.jsonl").read_bytes()
    for args, message in (
        ((crop(1), unit(1), "a"), "stored already"),
        ((crop(1), unit(1), "../evil"), "file name stem"),
        ((np.zeros((8, 8), np.uint8), unit(1), "b"), "RGB uint8"),
        ((np.zeros((8, 8, 3), np.float32), unit(1), "b"), "RGB uint8"),
    ):
        with pytest.raises(ValueError, match=message):
            store.add(*args)
    with pytest.raises(ValueError, match="non-finite"):
        store.add(crop(1), [math.nan, 0.0], "c")
    assert (tmp_path / "u" / "journal.jsonl").read_bytes() == before
    assert sorted(p.name for p in (tmp_path / "u" / "crops").iterdir()) == ["a.npy", "a.png"]
    with pytest.raises(StoreError, match="threshold 0.3"):
        UnknownStore(tmp_path / "u", 0.4, 3)  # never continued under other rules
    (tmp_path / "u" / "journal.jsonl").write_text("{not json\n")
    with pytest.raises(StoreError) as err:
        UnknownStore(tmp_path / "u", 0.3, 3)
    assert "left as it is" in str(err.value) and "\n" not in str(err.value)
    assert (tmp_path / "u" / "journal.jsonl").read_text() == "{not json\n"


CHILD = textwrap.dedent(
    """
    import math, sys
    import numpy as np
    sys.path[:0] = {path!r}
    from object_recognition.unknown_store import UnknownStore
    store = UnknownStore({folder!r}, 0.3, 1000)
    for k in range(100000):
        d = (k % 7) * 40.0
        feature = [math.cos(math.radians(d)), math.sin(math.radians(d))]
        store.add(np.full((16, 16, 3), k % 255, np.uint8), feature, f"c{{k}}")
        if k == 5:
            print("running", flush=True)
    """
)


def test_a_kill_at_any_moment_loses_no_stored_cluster(tmp_path):
    folder = tmp_path / "killed"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD.format(path=sys.path, folder=str(folder))], stdout=subprocess.PIPE, text=True
    )
    assert child.stdout.readline().strip() == "running"
    import time

    time.sleep(1.0)
    os.kill(child.pid, 9)
    child.wait()
    store = UnknownStore(folder, 0.3, 1000)  # the journal replays, whatever line the kill cut
    members = [m for c in store.clusters.clusters for m in c.members]
    assert len(members) >= 6 and len(store.clusters.clusters) == 7  # seven directions, seven clusters
    assert all(store.crop_path(m).is_file() and store.feature_path(m).is_file() for m in members)
    for c in store.clusters.clusters:  # each cluster holds one direction: k % 7 of its members' numbers
        assert len({int(m[1:]) % 7 for m in c.members}) == 1
    orphans = {p.stem for p in (folder / "crops").glob("*.png")} - set(members)
    assert len(orphans) <= 1  # at most the candidate written just before the kill
    assert [int(m[1:]) for m in sorted(members, key=lambda m: int(m[1:]))] == list(range(len(members)))
