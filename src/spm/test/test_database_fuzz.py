"""The bad-input corpus of place databases (hypothesis): a real database of two places with random bytes written over
it, truncated, a stored value replaced by one of any kind (SQLite keeps what it is given), or a table dropped, opens,
lists and loads, or is one DatabaseError line naming the file (UnknownPlaceError for a name no longer stored): never
another exception. Opened read-only, it is left byte for byte as it was, nothing created beside it; a corrupt row
of one place leaves the other place listed and loadable."""

import json
import shutil
import sqlite3
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apes_common.fuzzing import VALUES
from spm.database import DatabaseError, PlaceDatabase, UnknownPlaceError
from spm.graph import SceneGraph

FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
TABLES = ("places", "nodes", "edges", "observations", "scene_models", "missions")


def graph(n: int, feature_dim: int | None, seed: int) -> SceneGraph:
    rng = np.random.default_rng(seed)
    labels = [("chair", "table", "lamp")[k % 3] for k in range(n)]
    votes = [Counter({labels[k]: 2 + k % 3, "unknown": 1 + k % 2}) for k in range(n)]
    features = None if feature_dim is None else rng.normal(size=(n, feature_dim)).astype(np.float32).astype(float)
    ranges = np.where(np.arange(n) % 4 == 0, np.nan, rng.uniform(0.5, 4.0, n))
    return SceneGraph(
        np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-0.8, 0.8, n)]),
        labels,
        [sum(v.values()) for v in votes],
        votes,
        rng.uniform(0.3, 1.0, n),
        features,
        {(k, k + 1) for k in range(n - 1)},
        ranges,
    )


LAB, HALL = graph(60, 16, 0), graph(30, None, 1)
PLACE_NAMES = {1: "lab", 2: "hall"}  # the template's place ids


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    """places.db with lab (features, ranges, two logged merges, a mission) and hall (no features)."""
    path = tmp_path_factory.mktemp("template") / "places.db"
    with PlaceDatabase(path) as db:
        db.save("lab", LAB, base_point=3, base_pose=(0.5, -1.0, 0.3))
        db.save("lab", LAB, base_point=4, base_pose=(1.5, -1.0, 0.3))
        db.save("hall", HALL, base_point=0)
        db.set_mission("lab", [3, 4, 5], arrived_at=4)
    assert sorted(p.name for p in path.parent.iterdir()) == ["places.db"]
    conn = sqlite3.connect(path)
    assert dict(conn.execute("SELECT id, name FROM places")) == PLACE_NAMES
    conn.close()
    return path


def copy_of(template: Path, tmp_path_factory) -> Path:
    return Path(shutil.copy(template, tmp_path_factory.mktemp("db") / "places.db"))


def read_everything(path: Path, read_only: bool) -> dict:
    """Open path, list its places and read each one's SPM, exports (into a folder beside path's), merge log and
    mission: the place -> its SPM."""
    got = {}
    exports = path.parent.with_name(path.parent.name + "_exports")
    exports.mkdir(exist_ok=True)
    with PlaceDatabase(path, read_only=read_only) as db:
        for entry in db.places():
            name = entry["name"]
            if not isinstance(name, str):
                continue  # a name of another kind: listed as stored, and no place to ask for by name
            assert name in db
            got[name] = db.load(name)
            db.export_graphml(name, exports / "spm.graphml")
            db.export_json(name, exports / "spm.json")
            db.merged_base_points(name)
            db.last_base_pose(name)
            db.mission(name)
    return got


def assert_reads_or_one_line(path: Path, read_only: bool = True) -> dict | None:
    """read_everything or one line of the module's errors naming the file; read-only: the file is untouched and
    nothing is made beside it. Returns what was read, None on an error."""
    before, siblings = path.read_bytes(), sorted(p.name for p in path.parent.iterdir())
    got = None
    try:
        got = read_everything(path, read_only)
    except DatabaseError as err:
        assert "\n" not in str(err) and str(path) in str(err), str(err)
    except UnknownPlaceError as err:
        assert "\n" not in str(err)
    if read_only:
        assert path.read_bytes() == before
        assert sorted(p.name for p in path.parent.iterdir()) == siblings
    return got


def test_the_template_reads_back(template):
    got = read_everything(template, read_only=True)
    assert sorted(got) == ["hall", "lab"] and len(got["lab"]) == len(LAB) and got["hall"].features is None
    with PlaceDatabase(template, read_only=True) as db:
        assert db.mission("lab")["base_points"] == [3, 4, 5] and db.merged_base_points("lab") == [3, 4]


PATCHES = st.lists(
    st.tuples(st.floats(0, 1, exclude_max=True), st.binary(min_size=1, max_size=64)), min_size=1, max_size=4
)


@FUZZ
@given(patches=PATCHES, read_only=st.booleans())
def test_random_bytes_written_over_the_file_read_or_are_one_error_line(template, tmp_path_factory, patches, read_only):
    path = copy_of(template, tmp_path_factory)
    data = bytearray(path.read_bytes())
    for at, junk in patches:  # past the 16-byte magic (test_database covers that): the pages and their header
        k = 16 + int(at * (len(data) - 16))
        data[k : k + len(junk)] = junk[: len(data) - k]
    path.write_bytes(bytes(data))
    assert_reads_or_one_line(path, read_only)


@settings(FUZZ, max_examples=100)
@given(keep=st.floats(0, 1, exclude_max=True), read_only=st.booleans())
def test_a_truncated_file_reads_or_is_one_error_line(template, tmp_path_factory, keep, read_only):
    path = copy_of(template, tmp_path_factory)
    data = path.read_bytes()
    path.write_bytes(data[: int(keep * len(data))])
    assert_reads_or_one_line(path, read_only)


def columns(path: Path) -> list[tuple[str, str]]:
    conn = sqlite3.connect(path)
    try:
        return [(t, r[1]) for t in TABLES for r in conn.execute(f"PRAGMA table_info({t})")]
    finally:
        conn.close()


SQL_VALUES = st.one_of(
    st.none(),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=False),  # SQLite stores NaN as NULL
    st.text(max_size=8),
    st.binary(max_size=80),
    VALUES.map(json.dumps),  # JSON of any kind, where a column holds JSON (a mission's base points)
)


@FUZZ
@given(data=st.data())
def test_a_stored_value_of_any_kind_reads_or_is_one_error_line(template, tmp_path_factory, data):
    path = copy_of(template, tmp_path_factory)
    table, column = data.draw(st.sampled_from(columns(template)), "column")
    value = data.draw(SQL_VALUES, "value")
    conn = sqlite3.connect(path)
    conn.execute("PRAGMA synchronous=OFF")  # a scratch copy: no need to wait for the disk
    try:
        rows = conn.execute(f"SELECT * FROM {table}").fetchall()
        names = [d[0] for d in conn.execute(f"SELECT * FROM {table} LIMIT 0").description]
        row = rows[data.draw(st.integers(0, len(rows) - 1), "row")]
        where = " AND ".join(f"{n} IS ?" for n in names)
        conn.execute(f"UPDATE {table} SET {column} = ? WHERE {where}", (value, *row))
        conn.commit()
    except sqlite3.IntegrityError:
        return  # a NOT NULL, key or CHECK constraint: SQLite refuses to store it
    finally:
        conn.close()
    assert sorted(p.name for p in path.parent.iterdir()) == ["places.db"]
    assert_reads_or_one_line(path)
    if column in ("id", "place_id", "name", "place"):
        return  # the row may now be the other place's: both are at stake
    if table == "places":
        place = row[names.index("name")]
    else:
        place = row[names.index("place")] if table == "missions" else PLACE_NAMES[row[names.index("place_id")]]
    other, want = ("hall", HALL) if place == "lab" else ("lab", LAB)
    with PlaceDatabase(path, read_only=True) as db:  # the other place: listed and read as saved
        assert other in [p["name"] for p in db.places()]
        got = db.load(other)
    assert list(got.labels) == list(want.labels) and got.edges == want.edges and got.votes == want.votes


@pytest.mark.parametrize("table", TABLES)
@pytest.mark.parametrize("read_only", [True, False])
def test_a_dropped_table_is_one_error_line(template, tmp_path_factory, table, read_only):
    path = copy_of(template, tmp_path_factory)
    conn = sqlite3.connect(path)
    conn.execute(f"DROP TABLE {table}")
    conn.commit()
    conn.close()
    assert assert_reads_or_one_line(path, read_only) is None
