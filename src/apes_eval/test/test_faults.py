"""The fault-injection run's schedule and its record comparison (apes_eval.faults), by hand on real databases."""

from collections import Counter

import numpy as np
import pytest

from apes_eval.faults import (
    DISK_KINDS,
    KINDS,
    LEARNER_KIND,
    NODES,
    OFFLINE_KINDS,
    STALLS,
    DatabaseVolume,
    _clock_s,
    compare,
    learning_records,
    schedule,
)
from spm.database import PlaceDatabase
from spm.graph import SceneGraph


def graph(n):
    d = np.column_stack([np.linspace(-1, 1, n), np.zeros(n)])
    labels = [f"l{k}" for k in range(n)]
    return SceneGraph(d, labels, [1] * n, [Counter({x: 1}) for x in labels], [0.9] * n, None, set())


def test_the_schedule_holds_every_live_kind_and_node_once_seeded_and_spaced():
    faults = schedule(3, (25.0, 300.0))
    assert faults == schedule(3, (25.0, 300.0)) and faults != schedule(4, (25.0, 300.0))
    kinds = Counter(f.kind for f in faults)
    assert kinds["node_killed"] == 2 * len(NODES)  # every node once in each of the two rounds
    assert Counter(f.target for f in faults if f.kind == "node_killed") == Counter({n: 2 for n in NODES})
    scheduled = set(KINDS) - set(OFFLINE_KINDS) - {LEARNER_KIND}  # the learner's waits for its first retraining
    assert set(kinds) == scheduled and all(kinds[k] == 1 for k in STALLS)
    times = [f.at_s for f in faults]
    assert times == sorted(times) and 25.0 <= times[0] and times[-1] <= 300.0
    assert min(b - a for a, b in zip(times, times[1:], strict=False)) >= 3.0  # 4 s slots, up to 1 s jitter
    assert len(faults) + 1 >= 20 and len(KINDS) >= 12  # with the offline corrupt bag: the minimums
    assert len(schedule(3, (25.0, 300.0), rounds=1)) == len(faults) - len(NODES)
    with pytest.raises(ValueError, match="holds no"):
        schedule(0, (0.0, 30.0))


def test_lost_and_corrupted_records_against_the_reference(tmp_path):
    ref, same, short = tmp_path / "ref.db", tmp_path / "same.db", tmp_path / "short.db"
    for path, base_points in ((ref, [0, 1]), (same, [0, 1]), (short, [0])):
        with PlaceDatabase(path) as db:
            for b in base_points:
                db.save("lab", graph(3 + b), base_point=b)
    assert compare(ref, same)["lost_records"] == 0 and compare(ref, same)["corrupted_records"] == 0
    assert compare(ref, short)["lost_records"] == 1  # base point 1 merged in the reference, not here
    assert compare(ref, tmp_path / "none.db")["lost_records"] == 2  # no database at all: both lost
    # pages of the file overwritten: the integrity check fails, the place does not load
    data = bytearray(same.read_bytes())
    data[4096:8192] = b"\xa5" * 4096
    same.write_bytes(bytes(data))
    assert compare(ref, same)["corrupted_records"] >= 1


def test_the_disk_kinds_are_scheduled_only_with_a_volume_for_them():
    with_disk = {f.kind for f in schedule(3, (25.0, 300.0))}
    without = {f.kind for f in schedule(3, (25.0, 300.0), disk=False)}
    assert with_disk - without == set(DISK_KINDS)


def test_a_full_database_volume_refuses_a_save_and_takes_it_once_freed(tmp_path):
    from spm.database import DatabaseError

    volume, why = DatabaseVolume.mount(tmp_path / "vol")
    if volume is None:
        pytest.skip(why)
    rng = np.random.default_rng(0)

    def big(n):  # nodes with 1280-d features: a save far larger than the write-ahead log's free pages
        g = graph(n)
        return SceneGraph(g.directions, g.labels, g.counts, g.votes, g.probabilities, rng.standard_normal((n, 1280)))

    try:
        db_path = volume.folder / "places.db"
        with PlaceDatabase(db_path) as db:
            db.save("lab", graph(3), base_point=0)
        assert volume.fill() > 0
        with pytest.raises(DatabaseError, match="places.db") as err:  # no room to open it: one line
            PlaceDatabase(db_path)
        assert "\n" not in str(err.value)
        volume.free()
        with PlaceDatabase(db_path) as db:
            volume.fill()
            with pytest.raises(DatabaseError):
                db.save("lab", big(400), base_point=1)
            volume.free()
            db.save("lab", big(400), base_point=1)
        keep = tmp_path / "kept" / "places.db"
        keep.parent.mkdir()
        volume.unmount(keep=keep)
        volume = None
        assert PlaceDatabase(keep, read_only=True).merged_base_points("lab") == [0, 1]  # nothing lost
    finally:
        if volume is not None:
            volume.unmount(keep=tmp_path / "lost.db")


def test_a_database_on_a_disk_that_fails_read_only_saves_again_once_it_is_repaired(tmp_path):
    from spm.database import DatabaseError

    volume, why = DatabaseVolume.mount(tmp_path / "vol")
    if volume is None:
        pytest.skip(why)
    try:
        db_path = volume.folder / "places.db"
        db = PlaceDatabase(db_path)
        db.save("lab", graph(3), base_point=0)
        volume.read_only()
        with pytest.raises(DatabaseError, match="not written") as err:
            db.save("lab", graph(4), base_point=1)
        assert "\n" not in str(err.value)
        # the refused write let go of the files: the disk unmounts (a held file would keep it busy)
        assert volume.repair(timeout_s=5.0) is not None
        db.save("lab", graph(4), base_point=1)  # opened again on the repaired disk
        assert db.merged_base_points("lab") == [0, 1]
        db.close()
        volume.read_only()
        with pytest.raises(DatabaseError, match="not opened for writing") as err:  # a read-only disk: one line
            PlaceDatabase(db_path)
        assert "\n" not in str(err.value)
    finally:
        keep = tmp_path / "kept" / "places.db"
        keep.parent.mkdir()
        volume.unmount(keep=keep)
    assert PlaceDatabase(keep, read_only=True).merged_base_points("lab") == [0, 1]  # nothing lost


def test_a_released_database_whose_file_went_is_not_created_again(tmp_path):
    from spm.database import DatabaseError

    db = PlaceDatabase(tmp_path / "places.db")
    db.save("lab", graph(3), base_point=0)
    db.release()
    assert db.merged_base_points("lab") == [0]  # opened again at the next use
    db.release()
    for f in tmp_path.glob("places.db*"):  # as a disk unmounted leaves its empty mount point
        f.unlink()
    with pytest.raises(DatabaseError, match="not created again"):
        db.save("lab", graph(3), base_point=1)
    assert not (tmp_path / "places.db").exists()
    db.close()


def test_the_clock_read_from_rostopic_echo():
    assert _clock_s("clock: \n  secs: 1766649600\n  nsecs: 500000000\n---\n") == 1766649600.5
    assert _clock_s("") is None and _clock_s("clock:\n  secs: x\n  nsecs: 0\n") is None


def test_the_learners_records_count_a_cluster_learned_twice_and_a_bundle_that_does_not_load(tmp_path):
    import json

    from object_recognition.bundle import DEFAULT_BUNDLE

    lines = [
        {"cluster": 0, "name": "new_object_1", "accepted": True, "bundle": str(DEFAULT_BUNDLE)},
        {"cluster": 1, "name": "new_object_2", "accepted": False, "bundle": str(tmp_path / "rejected")},
        {"cluster": 2, "name": "new_object_2", "accepted": True, "bundle": str(tmp_path / "gone")},
        {"cluster": 0, "name": "new_object_3", "accepted": True, "bundle": str(DEFAULT_BUNDLE)},
    ]
    (tmp_path / "ledger.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines) + '{"cluster": 3, "na')
    assert learning_records(tmp_path) == {"learned": 3, "refused": 1, "clusters_twice": 1, "bundles_unloadable": 1}
    assert learning_records(tmp_path / "none") == {
        "learned": 0,
        "refused": 0,
        "clusters_twice": 0,
        "bundles_unloadable": 0,
    }
