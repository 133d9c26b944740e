"""The place database: round trips, replacement, exports, refusal of bad files, and crash safety under SIGKILL."""

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from collections import Counter

import networkx as nx
import numpy as np
import pytest

from spm.database import SCHEMA_VERSION, DatabaseError, PlaceDatabase, UnknownPlaceError
from spm.graph import SceneGraph


def make_graph(n=5, feature_dim=3, seed=0, labels=("chair", "table", "lamp")):
    rng = np.random.default_rng(seed)
    directions = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-0.8, 0.8, n)])
    lab = [labels[k % len(labels)] for k in range(n)]
    votes = [Counter({lab[k]: 2 + k % 3, "unknown": k % 2}) for k in range(n)]
    for v in votes:
        v += Counter()  # drop zero counts
    counts = [sum(v.values()) for v in votes]
    features = None
    if feature_dim is not None:  # float32-representable, so the float32 blob round trip is exact
        features = rng.normal(size=(n, feature_dim)).astype(np.float32).astype(float)
    edges = {(k, k + 1) for k in range(n - 1)} | ({(0, n - 1)} if n > 2 else set())
    return SceneGraph(directions, lab, counts, votes, rng.uniform(0.3, 1.0, n), features, edges)


def assert_same(a: SceneGraph, b: SceneGraph):
    assert len(a) == len(b)
    np.testing.assert_array_equal(a.directions, b.directions)
    assert list(a.labels) == list(b.labels)
    np.testing.assert_array_equal(a.counts, b.counts)
    assert a.votes == b.votes
    np.testing.assert_array_equal(a.probabilities, b.probabilities)
    if a.features is None:
        assert b.features is None
    else:
        assert b.features is not None and b.features.shape == a.features.shape
        np.testing.assert_array_equal(a.features, b.features)
    assert a.edges == b.edges


@pytest.fixture
def db_path(tmp_path):
    return tmp_path / "places.db"


def test_round_trip_with_features_votes_and_edges(db_path):
    g = make_graph(7, feature_dim=4)
    with PlaceDatabase(db_path) as db:
        db.save("lab", g)
        assert_same(g, db.load("lab"))
    with PlaceDatabase(db_path) as db:  # and after reopening
        assert_same(g, db.load("lab"))
        [info] = db.places()
        assert info["name"] == "lab" and info["nodes"] == 7 and info["edges"] == len(g.edges)
        assert info["scene_models"] == 1 and info["updated"] <= time.time()


def test_file_is_wal_with_schema_version(db_path):
    PlaceDatabase(db_path).close()
    conn = sqlite3.connect(db_path)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION == 3
    conn.close()


def _tables_and_places(path) -> tuple[list, list]:
    """What plain SQLite reads from the file alone (a copy without its -wal beside it)."""
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        tables = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")]
        places = [r[0] for r in conn.execute("SELECT name FROM places")] if "places" in tables else []
    finally:
        conn.close()
    return tables, places


def test_the_db_file_alone_holds_every_saved_place_open_or_closed(db_path, tmp_path):
    db = PlaceDatabase(db_path)
    db.save("lab", make_graph(6))
    db.save("lounge", make_graph(4, seed=1))
    copy = tmp_path / "copy" / "places.db"
    copy.parent.mkdir()
    copy.write_bytes(db_path.read_bytes())  # as a user copies a live (or killed) node's database: the .db alone
    tables, places = _tables_and_places(copy)
    assert "nodes" in tables and places == ["lab", "lounge"]
    with PlaceDatabase(copy) as again:
        assert_same(make_graph(6), again.load("lab"))
    db.close()
    db.close()  # twice: nothing more
    wal = db_path.with_name("places.db-wal")
    assert not wal.exists() or wal.stat().st_size == 0  # checkpointed into the file and truncated
    with pytest.raises(DatabaseError, match="closed"):
        db.save("x", make_graph(2))


def test_graph_without_features_and_empty_graph(db_path):
    with PlaceDatabase(db_path) as db:
        g = make_graph(4, feature_dim=None)
        db.save("a", g)
        assert_same(g, db.load("a"))
        db.save("b", SceneGraph.empty(feature_dim=8))
        e = db.load("b")
        assert len(e) == 0 and e.features.shape == (0, 8) and e.edges == set()


def test_features_are_stored_as_float32(db_path):
    g = make_graph(3, feature_dim=2)
    g.features = g.features + 1e-12  # not float32-representable
    with PlaceDatabase(db_path) as db:
        db.save("lab", g)
        np.testing.assert_array_equal(db.load("lab").features, g.features.astype(np.float32))
        blob = db._conn.execute("SELECT feature FROM nodes LIMIT 1").fetchone()[0]
        assert len(blob) == 2 * 4


def test_save_replaces_whole_spm_and_counts_scene_models(db_path):
    with PlaceDatabase(db_path) as db:
        db.save("lab", make_graph(9, feature_dim=3, seed=1))
        small = make_graph(3, feature_dim=None, seed=2, labels=("sofa",))
        db.save("lab", small, scene_models=2)
        assert_same(small, db.load("lab"))
        [info] = db.places()
        assert info["nodes"] == 3 and info["edges"] == len(small.edges) and info["scene_models"] == 3
        # no stale rows of the 9-node SPM remain
        assert db._conn.execute("SELECT count(*) FROM observations").fetchone()[0] == sum(len(v) for v in small.votes)
        assert db._conn.execute("SELECT max(idx) FROM nodes").fetchone()[0] == 2


def test_two_places_are_independent_and_reset(db_path):
    with PlaceDatabase(db_path) as db:
        lab, lounge = make_graph(5, seed=3), make_graph(6, seed=4, labels=("sofa", "tv"))
        db.save("lab", lab)
        db.save("lounge", lounge)
        db.save("lab", make_graph(2, seed=5))
        assert_same(lounge, db.load("lounge"))
        assert [p["name"] for p in db.places()] == ["lab", "lounge"]
        assert db.reset("lab") is True
        assert db.reset("lab") is False
        assert [p["name"] for p in db.places()] == ["lounge"]
        assert "lab" not in db and "lounge" in db
        assert_same(lounge, db.load("lounge"))
        with pytest.raises(UnknownPlaceError):
            db.load("lab")
        db.save("lab", lab)  # a reset place starts again from zero
        assert [p["scene_models"] for p in db.places()] == [1, 1]


def test_unknown_place_is_a_clear_key_error(db_path):
    with PlaceDatabase(db_path) as db:
        with pytest.raises(KeyError) as e:
            db.load("kitchen")
        assert str(e.value) == "unknown place 'kitchen' (no places stored)"
        db.save("lab", make_graph())
        with pytest.raises(UnknownPlaceError, match=r"unknown place 'kitchen' \(known: lab\)"):
            db.load("kitchen")
        with pytest.raises(KeyError):
            db.export_json("kitchen", db_path.parent / "k.json")
        assert not (db_path.parent / "k.json").exists()


def test_export_graphml_readable_by_networkx(db_path, tmp_path):
    g = make_graph(5, feature_dim=3)
    with PlaceDatabase(db_path) as db:
        db.save("lab", g)
        out = db.export_graphml("lab", tmp_path / "lab.graphml")
    r = nx.read_graphml(out, node_type=int)
    assert sorted(r.nodes) == list(range(5))
    assert {tuple(sorted(e)) for e in r.edges} == g.edges
    for k in range(5):
        a = r.nodes[k]
        assert a["label"] == g.labels[k]
        assert a["pan_deg"] == pytest.approx(math.degrees(g.directions[k, 0]))
        assert a["tilt_deg"] == pytest.approx(math.degrees(g.directions[k, 1]))
        assert a["count"] == g.counts[k] and isinstance(a["count"], int)
        assert a["probability"] == pytest.approx(g.probabilities[k])
        assert Counter(json.loads(a["votes"])) == g.votes[k]
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_export_json(db_path, tmp_path):
    g = make_graph(4, feature_dim=2)
    with PlaceDatabase(db_path) as db:
        db.save("lab", g)
        out = db.export_json("lab", tmp_path / "lab.json")
    doc = json.loads(out.read_text())
    assert doc["place"] == "lab" and doc["scene_models"] == 1 and doc["feature_dim"] == 2
    assert [n["id"] for n in doc["nodes"]] == [0, 1, 2, 3]
    assert [n["label"] for n in doc["nodes"]] == list(g.labels)
    assert [n["count"] for n in doc["nodes"]] == list(g.counts)
    assert [Counter(n["votes"]) for n in doc["nodes"]] == g.votes
    np.testing.assert_array_equal([n["feature"] for n in doc["nodes"]], g.features)
    assert doc["nodes"][2]["pan_deg"] == pytest.approx(math.degrees(g.directions[2, 0]))
    assert {tuple(e) for e in doc["edges"]} == g.edges


def assert_refused(path, match):
    before = path.read_bytes()
    siblings = sorted(p.name for p in path.parent.iterdir())
    with pytest.raises(DatabaseError, match=match) as e:
        PlaceDatabase(path)
    message = str(e.value)
    assert "\n" not in message and str(path) in message
    assert isinstance(e.value, ValueError)
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == siblings  # no -wal/-shm/journal left behind
    return message


def test_random_bytes_file_is_refused_and_untouched(tmp_path):
    path = tmp_path / "places.db"
    path.write_bytes(np.random.default_rng(0).bytes(8192))
    assert_refused(path, "not a SQLite database")


def test_truncated_database_is_refused_and_untouched(db_path):
    with PlaceDatabase(db_path) as db:
        for k in range(4):
            db.save(f"place{k}", make_graph(300, feature_dim=16, seed=k))
    assert not db_path.with_name("places.db-wal").exists()  # closing checkpointed everything into the file
    data = db_path.read_bytes()
    assert len(data) > 100_000
    db_path.write_bytes(data[: len(data) // 2])
    assert_refused(db_path, "corrupt")


def test_corrupted_pages_are_refused_and_untouched(db_path):
    with PlaceDatabase(db_path) as db:
        db.save("lab", make_graph(500, feature_dim=16))
    data = bytearray(db_path.read_bytes())
    page = 4096
    data[3 * page : 6 * page] = np.random.default_rng(1).bytes(3 * page)
    db_path.write_bytes(bytes(data))
    assert_refused(db_path, "corrupt")


def test_newer_schema_is_refused_and_untouched(db_path):
    with PlaceDatabase(db_path) as db:
        db.save("lab", make_graph())
    conn = sqlite3.connect(db_path)
    conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    conn.close()
    assert_refused(db_path, f"schema version {SCHEMA_VERSION + 1} is newer")


def test_foreign_sqlite_database_is_refused(db_path):
    conn = sqlite3.connect(db_path)
    conn.execute("CREATE TABLE something (x)")
    conn.commit()
    conn.close()
    assert_refused(db_path, "not an APES place database")


def test_migrations_are_applied_in_order_and_keep_data(db_path):
    with PlaceDatabase(db_path) as db:
        db.save("lab", make_graph())
    applied = []

    def to_next(conn):
        applied.append(SCHEMA_VERSION + 1)
        conn.execute("ALTER TABLE places ADD COLUMN note TEXT")

    from spm.database import MIGRATIONS

    with PlaceDatabase(db_path, migrations=[*MIGRATIONS, to_next]) as db:
        assert applied == [SCHEMA_VERSION + 1]
        assert db._conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION + 1
        assert_same(make_graph(), db.load("lab"))
    with PlaceDatabase(db_path, migrations=[*MIGRATIONS, to_next]):
        assert applied == [SCHEMA_VERSION + 1]  # not applied twice
    with pytest.raises(DatabaseError, match="newer"):  # the old code now refuses it
        PlaceDatabase(db_path)


def test_failing_migration_rolls_back(db_path):
    with PlaceDatabase(db_path) as db:
        db.save("lab", make_graph())

    def broken(conn):
        conn.execute("ALTER TABLE places ADD COLUMN note TEXT")
        raise RuntimeError("boom")

    from spm.database import MIGRATIONS

    with pytest.raises(RuntimeError):
        PlaceDatabase(db_path, migrations=[*MIGRATIONS, broken])
    with PlaceDatabase(db_path) as db:
        assert db._conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        cols = [r[1] for r in db._conn.execute("PRAGMA table_info(places)")]
        assert "note" not in cols
        assert_same(make_graph(), db.load("lab"))


def test_empty_file_is_an_empty_database(db_path):
    db_path.touch()
    with PlaceDatabase(db_path) as db:
        assert db.places() == []
        db.save("lab", make_graph())
        assert_same(make_graph(), db.load("lab"))


def test_creates_parent_folder(tmp_path):
    with PlaceDatabase(tmp_path / "a" / "b" / "places.db") as db:
        assert db.places() == []


CHILD = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    sys.path[:0] = {sys_path!r}
    from test_database import make_graph
    from spm.database import PlaceDatabase

    db = PlaceDatabase({db!r})
    db.save("lab", make_graph(20, feature_dim=8, seed=7))
    big = make_graph(20000, feature_dim=64, seed=8)
    calls = [0]

    def progress():
        # inside the second save's transaction, well into its inserts: announce it and wait to be killed
        if db._conn.in_transaction:
            calls[0] += 1
            if calls[0] == 3000:
                Path({marker!r}).write_text("in transaction")
                time.sleep(60)
        return 0

    db._conn.set_progress_handler(progress, 100)
    db.save("lab", big, scene_models=5)
    Path({marker!r} + ".finished").write_text("save finished: not killed in time")
    """
)


def test_sigkill_in_the_middle_of_a_save_leaves_previous_spm_intact(tmp_path):
    db, marker = tmp_path / "places.db", tmp_path / "marker"
    here = os.path.dirname(os.path.abspath(__file__))
    script = CHILD.format(sys_path=[here, *sys.path], db=str(db), marker=str(marker))
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while not marker.exists():
            assert child.poll() is None, f"child ended early: {child.stderr.read().decode()}"
            assert time.monotonic() < deadline, "child never reached the middle of the save"
            time.sleep(0.01)
        os.kill(child.pid, signal.SIGKILL)
        child.wait(10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        child.stderr.close()
    assert child.returncode == -signal.SIGKILL
    wal = db.with_name("places.db-wal")
    assert wal.exists() and wal.stat().st_size > 200_000  # the killed save had spilled uncommitted pages to the WAL
    assert not marker.with_name("marker.finished").exists()
    with PlaceDatabase(db) as reopened:
        assert_same(make_graph(20, feature_dim=8, seed=7), reopened.load("lab"))
        [info] = reopened.places()
        assert info["nodes"] == 20 and info["scene_models"] == 1
        assert reopened._conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        # and the database is writable again (no lock left behind)
        g = make_graph(30, feature_dim=8, seed=9)
        reopened.save("lab", g)
        assert_same(g, reopened.load("lab"))


def test_schema_1_file_gains_ranges_and_keeps_its_places(db_path):
    from spm.database import MIGRATIONS

    PlaceDatabase(db_path, migrations=MIGRATIONS[:1]).close()  # a file of the schema before ranges, as it wrote it
    conn = sqlite3.connect(db_path)
    conn.execute(
        "INSERT INTO places (id, name, feature_dim, scene_models, created, updated) VALUES (1, 'lab', NULL, 1, 0, 0)"
    )
    conn.executemany(
        "INSERT INTO nodes (place_id, idx, pan, tilt, label, count, probability, feature)"
        " VALUES (1, ?, ?, ?, ?, ?, ?, NULL)",
        [(0, 0.5, 0.1, "chair", 3, 0.8), (1, -0.25, 0.0, "mug", 2, 0.9)],
    )
    conn.execute("INSERT INTO edges (place_id, i, j) VALUES (1, 0, 1)")
    conn.execute("INSERT INTO observations (place_id, idx, label, n) VALUES (1, 0, 'chair', 3), (1, 1, 'mug', 2)")
    conn.commit()
    conn.close()
    with PlaceDatabase(db_path) as db:
        assert db._conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        assert db.merged_base_points("lab") == []  # saved before base point ids were logged
        old = db.load("lab")
        assert list(old.labels) == ["chair", "mug"] and old.edges == {(0, 1)} and old.votes[0] == Counter(chair=3)
        np.testing.assert_array_equal(old.directions, [[0.5, 0.1], [-0.25, 0.0]])
        assert np.isnan(old.ranges).all()
        ranged = old.copy()
        ranged.ranges[0] = 2.25
        db.save("lab", ranged)
        back = db.load("lab")
    assert back.ranges[0] == 2.25 and np.isnan(back.ranges[1])


def test_base_point_ids_are_logged_in_merge_order(db_path):
    with PlaceDatabase(db_path) as db:
        assert db.merged_base_points("lab") == []
        db.save("lab", make_graph(), base_point=3)
        db.save("lab", make_graph(), scene_models=0)  # an operator's save merges nothing
        db.save("lab", make_graph(), base_point=1)
        db.save("office", make_graph(), base_point=7, base_pose=(1.5, -0.5, 0.25))
        assert db.merged_base_points("lab") == [3, 1]
        assert db.last_base_pose("office") == (1.5, -0.5, 0.25) and db.last_base_pose("lab") is None
        with pytest.raises(ValueError, match="base_pose"):
            db.save("office", make_graph(), base_pose=(1.0, 2.0))
        assert db.merged_base_points("office") == [7]  # the refused save changed nothing
        assert db.merged_base_points("office") == [7]
        assert db.places()[0]["scene_models"] == 2


def test_mission_is_stored_updated_and_forgotten_with_its_place(db_path):
    with PlaceDatabase(db_path) as db:
        assert db.mission("lab") is None
        with pytest.raises(ValueError, match="base points are needed"):
            db.set_mission("lab", status="ended")
        m = db.set_mission("lab", [0, 2, 5])
        assert (m["base_points"], m["arrived_at"], m["status"]) == ([0, 2, 5], None, "running")
        db.set_mission("lab", arrived_at=2)
        assert db.mission("lab")["arrived_at"] == 2 and db.mission("lab")["status"] == "running"
        with pytest.raises(ValueError, match="one of running, finished, ended"):
            db.set_mission("lab", status="paused")
        assert db.mission("lab")["status"] == "running"  # the refused update changed nothing
        db.set_mission("lab", status="ended")
    with PlaceDatabase(db_path) as db:  # survives a restart
        assert db.mission("lab")["status"] == "ended" and db.mission("lab")["base_points"] == [0, 2, 5]
        db.save("lab", make_graph(), base_point=0)
        assert db.reset("lab")
        assert db.mission("lab") is None and db.merged_base_points("lab") == []


def test_a_label_renamed_in_every_place_with_its_votes(db_path):
    g = make_graph(6, labels=("new_object_1", "table", "kettle"))
    g.votes[0]["kettle"] += 3  # node 0 (new_object_1) also had votes for kettle: they add up
    other = make_graph(3, labels=("new_object_1",), seed=1)
    with PlaceDatabase(db_path) as db:
        db.save("kitchen", g)
        db.save("hall", other)
        assert db.rename_label("new_object_1", "kettle") == 2 + 3
        k, h = db.load("kitchen"), db.load("hall")
        assert list(k.labels) == ["kettle", "table", "kettle", "kettle", "table", "kettle"]
        assert k.votes[0] == Counter({"kettle": g.votes[0]["new_object_1"] + 3, "unknown": g.votes[0]["unknown"]})
        assert all("new_object_1" not in v for v in k.votes + h.votes) and set(h.labels) == {"kettle"}
        assert list(k.counts) == list(g.counts)  # a rename changes names, not counts
        assert db.rename_label("new_object_1", "kettle") == 0  # nothing left of it
        with pytest.raises(ValueError, match="two different labels"):
            db.rename_label("kettle", "kettle")


def test_read_only_opens_write_nothing_and_refuse_what_is_no_place_database(tmp_path):
    path = tmp_path / "places.db"
    with PlaceDatabase(path) as db:
        db.save("lab", make_graph(5))
    before = path.read_bytes()
    with PlaceDatabase(path, read_only=True) as db:
        assert [p["name"] for p in db.places()] == ["lab"]
        assert_same(make_graph(5), db.load("lab"))
        with pytest.raises(DatabaseError, match="read-only"):
            db.save("lounge", make_graph(3))
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["places.db"]
    # another application's SQLite file with a schema version of its own: refused, byte for byte unchanged
    foreign = tmp_path / "other.sqlite"
    conn = sqlite3.connect(foreign)
    conn.execute("CREATE TABLE songs (title TEXT)")
    conn.execute("PRAGMA user_version = 2")
    conn.commit()
    conn.close()
    kept = foreign.read_bytes()
    for read_only in (True, False):
        with pytest.raises(DatabaseError, match="not an APES place database"):
            PlaceDatabase(foreign, read_only=read_only)
    assert foreign.read_bytes() == kept and not (tmp_path / "other.sqlite-wal").exists()
    empty = tmp_path / "empty.db"
    empty.touch()
    with pytest.raises(DatabaseError, match="an empty file"):
        PlaceDatabase(empty, read_only=True)
    assert empty.stat().st_size == 0
    with pytest.raises(DatabaseError, match="no such file"):
        PlaceDatabase(tmp_path / "missing.db", read_only=True)
    assert not (tmp_path / "missing.db").exists()


@pytest.mark.parametrize("name", ["", "../etc", "a/b", "a\\b", ".", "..", "tab\there", "x" * 201, 3])
def test_a_place_name_that_is_no_plain_name_is_refused_and_nothing_is_written(db_path, name):
    with PlaceDatabase(db_path) as db:
        with pytest.raises(ValueError, match="place name"):
            db.save(name, make_graph(3))
        assert db.places() == []


def test_plain_place_names_are_kept_as_given(db_path):
    with PlaceDatabase(db_path) as db:
        for name in ("lab", "Küche 2", "room-3.b", "x" * 200):
            db.save(name, make_graph(2))
        assert sorted(p["name"] for p in db.places()) == sorted(["lab", "Küche 2", "room-3.b", "x" * 200])
