"""The place database (docs/design.md, "Storage"): semantic place models in SQLite, WAL mode.

One file holds every place: its SPM (nodes, edges, label votes = observations) and a log of the scene models merged
into it. The schema version is ``PRAGMA user_version``; :data:`MIGRATIONS` lists the functions that bring a file from
version k to k + 1 (``MIGRATIONS[0]`` creates schema 1), each applied in its own transaction.

Safety rules:
- A file is checked read-only before anything is written to it: the 16-byte header ``SQLite format 3\\0``, then
  ``PRAGMA quick_check`` and the schema version through a ``mode=ro`` URI. A file that is not SQLite, is corrupt, is a
  SQLite file of something else, or has a schema newer than this code raises :class:`DatabaseError` (one line naming
  the file) and is left byte-identical: never migrated, never overwritten.
- :meth:`PlaceDatabase.save` replaces a place's SPM in one ``BEGIN IMMEDIATE ... COMMIT`` transaction, so a process
  killed in the middle of a save (or merge) leaves the previous SPM intact and readable.

Features are stored as float32 blobs (one per node), so a loaded feature equals the saved one rounded to float32;
directions and probabilities are stored as float64 and come back exactly.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import time
from collections import Counter
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import quote

import networkx as nx
import numpy as np

from apes_common.files import write_atomic
from spm.graph import SceneGraph
from spm.graph_file import node_attrs, write_graph

DEFAULT_PATH = "~/.ros/apes/places.db"
SQLITE_HEADER = b"SQLite format 3\x00"


class DatabaseError(ValueError):
    """The place database file cannot be used (not SQLite, corrupt, foreign or newer schema); one-line message."""

    def __init__(self, path: str | Path, reason: str):
        self.path = str(path)
        self.reason = " ".join(str(reason).split())  # one line, whatever sqlite said
        super().__init__(f"place database {self.path}: {self.reason}")


class UnknownPlaceError(KeyError):
    """No place of that name is stored."""

    def __init__(self, place: str, known: Sequence[str] = ()):
        self.place = place
        self.message = f"unknown place {place!r}" + (
            f" (known: {', '.join(known)})" if known else " (no places stored)"
        )
        super().__init__(self.message)

    def __str__(self) -> str:  # KeyError would print the repr of its argument
        return self.message


def _execute_all(conn: sqlite3.Connection, script: str) -> None:
    """Run ;-separated statements inside the current transaction (executescript would commit it first)."""
    for statement in script.split(";"):
        if statement.strip():
            conn.execute(statement)


def _migrate_to_1(conn: sqlite3.Connection) -> None:
    _execute_all(
        conn,
        """
        CREATE TABLE places (
            id INTEGER PRIMARY KEY,
            name TEXT NOT NULL UNIQUE,
            feature_dim INTEGER,             -- NULL: the SPM has no features
            scene_models INTEGER NOT NULL DEFAULT 0,
            created REAL NOT NULL,
            updated REAL NOT NULL
        );
        CREATE TABLE scene_models (           -- one row per save: a log of the scene models merged into a place
            id INTEGER PRIMARY KEY,
            place_id INTEGER NOT NULL REFERENCES places(id) ON DELETE CASCADE,
            merged INTEGER NOT NULL,          -- scene models merged by this save
            nodes INTEGER NOT NULL,           -- SPM size after it
            edges INTEGER NOT NULL,
            time REAL NOT NULL
        );
        CREATE INDEX scene_models_place ON scene_models(place_id);
        CREATE TABLE nodes (
            place_id INTEGER NOT NULL REFERENCES places(id) ON DELETE CASCADE,
            idx INTEGER NOT NULL,
            pan REAL NOT NULL,                -- radians
            tilt REAL NOT NULL,
            label TEXT NOT NULL,
            count INTEGER NOT NULL,
            probability REAL NOT NULL,
            feature BLOB,                     -- float32, feature_dim values, or NULL
            PRIMARY KEY (place_id, idx)
        ) WITHOUT ROWID;
        CREATE TABLE edges (
            place_id INTEGER NOT NULL REFERENCES places(id) ON DELETE CASCADE,
            i INTEGER NOT NULL,
            j INTEGER NOT NULL,
            PRIMARY KEY (place_id, i, j)
        ) WITHOUT ROWID;
        CREATE TABLE observations (           -- label votes: node idx observed n times as label
            place_id INTEGER NOT NULL REFERENCES places(id) ON DELETE CASCADE,
            idx INTEGER NOT NULL,
            label TEXT NOT NULL,
            n INTEGER NOT NULL,
            PRIMARY KEY (place_id, idx, label)
        ) WITHOUT ROWID;
        """,
    )


def _migrate_to_2(conn: sqlite3.Connection) -> None:
    """Schema 2: each node's range from the depth camera (metres, NULL unknown; nodes of schema 1 have none)."""
    conn.execute("ALTER TABLE nodes ADD COLUMN range REAL")


def _migrate_to_3(conn: sqlite3.Connection) -> None:
    """Schema 3: the id of the base point each save merged and the base's pose there in the place frame as the
    registration estimated it (x, y metres, yaw radians; NULL: a save without one, or a row of schema 2), and the
    operator's missions, one per place name (spm.mission.MissionLedger): the base points planned, the one the
    operator last sent the robot to, and whether the mission is running, finished or ended by the operator."""
    for column in ("base_point INTEGER", "base_x REAL", "base_y REAL", "base_yaw REAL"):
        conn.execute(f"ALTER TABLE scene_models ADD COLUMN {column}")
    _execute_all(
        conn,
        """
        CREATE TABLE missions (
            place TEXT PRIMARY KEY,           -- a place name (its SPM may not be stored yet)
            base_points TEXT NOT NULL,        -- JSON list of base point ids, in visiting order
            arrived_at INTEGER,               -- the base point the operator last sent the robot to (NULL: none yet)
            status TEXT NOT NULL CHECK (status IN ('running', 'finished', 'ended')),
            started REAL NOT NULL,
            updated REAL NOT NULL
        );
        """,
    )


Migration = Callable[[sqlite3.Connection], None]
MIGRATIONS: list[Migration] = [_migrate_to_1, _migrate_to_2, _migrate_to_3]
MISSION_STATUSES = ("running", "finished", "ended")
SCHEMA_VERSION = len(MIGRATIONS)
MAX_FEATURE_DIM = 1 << 16  # more than any backbone's; a stored feature_dim above it is corrupt


def check_place_name(place) -> str:
    """A place name is also a file name (an export's default, a report's folder): non-empty, at most 200
    characters, no path separator, no control character, not . or ..; ValueError otherwise."""
    if not isinstance(place, str) or not place:
        raise ValueError(f"place name must be a non-empty string, got {place!r}")
    if len(place) > 200 or place in {".", ".."} or any(c in place for c in "/\\") or not place.isprintable():
        raise ValueError(f"place name {place[:60]!r} is not a plain name (no /, \\, control characters, . or ..)")
    return place


def check_file(path: str | Path, schema_version: int = SCHEMA_VERSION) -> int:
    """Check an existing database file without writing to it; returns its schema version (0: empty file).

    Raises DatabaseError when it is not SQLite, fails quick_check, is newer than schema_version, or is a SQLite
    database of something else (tables but no schema version)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            header = f.read(len(SQLITE_HEADER))
    except OSError as e:
        raise DatabaseError(path, f"cannot read: {e.strerror or e}") from None
    if not header:
        return 0  # an empty file is an empty database
    if header != SQLITE_HEADER:
        raise DatabaseError(path, "not a SQLite database (bad file header)")
    # Without a -wal beside it, read it as immutable: a read-only connection would otherwise create -wal and -shm
    # files it cannot remove. With a -wal (a live or crashed writer), read through it so its commits are seen.
    immutable = "" if Path(f"{path}-wal").exists() else "&immutable=1"
    try:
        conn = sqlite3.connect(f"file:{quote(str(path.resolve()))}?mode=ro{immutable}", uri=True)
    except sqlite3.Error as e:
        raise DatabaseError(path, f"cannot open read-only: {e}") from None
    try:
        result = [row[0] for row in conn.execute("PRAGMA quick_check")]
        if result != ["ok"]:
            raise DatabaseError(path, f"corrupt (quick_check: {'; '.join(map(str, result[:3]))})")
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        tables = conn.execute("SELECT count(*) FROM sqlite_master").fetchone()[0]
    except (sqlite3.Error, UnicodeDecodeError) as e:  # a damaged schema or message text is not UTF-8
        raise DatabaseError(path, f"corrupt ({e})") from None
    finally:
        conn.close()
    if version > schema_version:
        raise DatabaseError(path, f"schema version {version} is newer than this code ({schema_version}); not opened")
    if version == 0 and tables:
        raise DatabaseError(path, "a SQLite database but not an APES place database (no schema version)")
    if version > 0 and not {"places", "nodes", "edges"} <= names:
        raise DatabaseError(path, "a SQLite database but not an APES place database (no places, nodes, edges tables)")
    return version


# SQLite's primary result codes after which a write connection lets go of its files (PlaceDatabase.release):
# SQLITE_READONLY, SQLITE_IOERR, SQLITE_CANTOPEN
RELEASE_ON = (8, 10, 14)


class PlaceDatabase:
    """Semantic place models stored in one SQLite file (WAL). Use as a context manager or call close()."""

    def __init__(
        self, path: str | Path = DEFAULT_PATH, migrations: Sequence[Migration] | None = None, read_only: bool = False
    ):
        """read_only: open an existing database of this schema version without writing anything to it or beside
        it (a listing, an export); an empty or older file is then an error, not a database to create or upgrade."""
        self.path = Path(os.path.expanduser(str(path)))
        self.migrations = list(MIGRATIONS if migrations is None else migrations)
        self.schema_version = len(self.migrations)
        self.read_only = read_only
        self._handle: sqlite3.Connection | None = None
        self._released = False  # let go of after a write the disk refused: opened again at the next use
        if read_only:
            self._handle = self._open_read_only()
            return
        self._open_for_writing(create=True)

    def _open_for_writing(self, create: bool) -> None:
        if self.path.exists():
            check_file(self.path, self.schema_version)  # raises before anything is written
            # SQLite opens a file it cannot write read-only without a word: a read-only disk or file said here
            # instead (opened for writing and closed, nothing written: ext4 failed into read-only shows only so)
            try:
                os.close(os.open(self.path, os.O_WRONLY))
            except OSError as e:
                raise DatabaseError(self.path, f"not opened for writing: {e.strerror}") from None
        elif not create:  # a disk unmounted meanwhile leaves its mount point: a new database there hides the places
            raise DatabaseError(self.path, "no such file any more: not created again")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            conn = sqlite3.connect(str(self.path), isolation_level=None, check_same_thread=False)
        except sqlite3.Error as e:
            raise DatabaseError(self.path, f"cannot open: {e}") from None
        self._handle = conn
        try:
            mode = conn.execute("PRAGMA journal_mode=WAL").fetchone()[0]
            if str(mode).lower() != "wal":
                raise DatabaseError(self.path, f"cannot switch to WAL mode (journal_mode={mode})")
            conn.execute("PRAGMA synchronous=FULL")
            conn.execute("PRAGMA foreign_keys=ON")
            conn.execute("PRAGMA busy_timeout=5000")
            self._migrate()
        except sqlite3.DatabaseError as e:  # damage quick_check let through shows when the schema is first parsed
            conn.close()
            self._handle = None
            raise DatabaseError(self.path, f"cannot open: {e}") from None
        except BaseException:
            conn.close()
            self._handle = None
            raise

    @property
    def _conn(self) -> sqlite3.Connection | None:
        """The connection; one released after a refused write is opened again first (DatabaseError while the disk
        still refuses)."""
        if self._handle is None and self._released:
            self._open_for_writing(create=False)
            self._released = False
        return self._handle

    def release(self) -> None:
        """Let go of the database's files without a checkpoint, after a write the disk refused (an I/O error, a
        read-only disk): a disk that failed can then be unmounted, repaired and mounted again, and the next use
        opens the file again. Nothing committed is lost: the file and its -wal hold every commit."""
        if self._handle is not None:
            try:
                self._handle.close()
            except sqlite3.Error:
                pass
            self._handle = None
            self._released = True

    def _open_read_only(self) -> sqlite3.Connection:
        if not self.path.is_file():
            raise DatabaseError(self.path, "no such file")
        version = check_file(self.path, self.schema_version)
        if version == 0:
            raise DatabaseError(self.path, "an empty file: no place database in it")
        if version < self.schema_version:
            raise DatabaseError(
                self.path,
                f"schema version {version} is older than this code's ({self.schema_version}): "
                "open it for writing once (the spm node, ./apes demo) to upgrade it",
            )
        # as check_file: immutable without a -wal beside it (nothing created next to it), through the -wal with one
        immutable = "" if Path(f"{self.path}-wal").exists() else "&immutable=1"
        try:
            return sqlite3.connect(
                f"file:{quote(str(self.path.resolve()))}?mode=ro{immutable}", uri=True, check_same_thread=False
            )
        except sqlite3.Error as e:
            raise DatabaseError(self.path, f"cannot open read-only: {e}") from None

    # ----------------------------------------------------------------- lifecycle
    @contextmanager
    def _immediate(self):
        """One write transaction (BEGIN IMMEDIATE): committed when the block ends, rolled back when it raises. The
        commit is then checkpointed into the database file (as far as no reader holds the log), so that the file
        alone holds it even when the process is killed before close."""
        conn = self._conn
        if conn is None:
            raise DatabaseError(self.path, "closed")
        if self.read_only:
            raise DatabaseError(self.path, "opened read-only: not written")
        try:
            conn.execute("BEGIN IMMEDIATE")
            yield conn
            conn.execute("COMMIT")
        except BaseException as e:
            if conn.in_transaction:
                try:
                    conn.execute("ROLLBACK")
                except sqlite3.Error:  # a failed disk: SQLite rolls back itself when it opens the file again
                    pass
            if isinstance(e, sqlite3.Error):  # disk full, I/O error, locked: one line, nothing written
                if getattr(e, "sqlite_errorcode", 0) & 0xFF in RELEASE_ON:
                    self.release()
                raise DatabaseError(self.path, f"not written: {e}") from None
            raise
        try:
            conn.execute("PRAGMA wal_checkpoint(PASSIVE)")
        except sqlite3.Error:  # busy: the next checkpoint or the close carries it
            pass

    def _migrate(self) -> None:
        conn = self._conn
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        if version > self.schema_version:  # another process may have upgraded it since the check
            raise DatabaseError(self.path, f"schema version {version} is newer than this code ({self.schema_version})")
        for target in range(version + 1, self.schema_version + 1):
            with self._immediate():
                if conn.execute("PRAGMA user_version").fetchone()[0] >= target:  # done by a concurrent opener
                    continue
                migrate = self.migrations[target - 1]
                migrate(conn)  # must not commit: the schema change and the version bump are one transaction
                conn.execute(f"PRAGMA user_version = {int(target)}")

    def close(self) -> None:
        """Checkpoint the write-ahead log into the database file and close: the .db file alone then holds every
        place (a copy of it is whole). Closing twice does nothing."""
        self._released = False
        conn, self._handle = self._handle, None
        if conn is None:
            return
        if not self.read_only:
            try:
                conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            except sqlite3.Error:  # a reader holds the log: SQLite checkpoints it when the last connection closes
                pass
        conn.close()

    def __enter__(self) -> PlaceDatabase:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ queries
    @contextmanager
    def _reading(self, what: str):
        """Reads of stored rows: a damaged file that quick_check let through or a table gone (sqlite3.Error), or a
        stored value not of its column's kind (SQLite keeps a value of any type), is a DatabaseError naming the file,
        not a traceback."""
        try:
            yield
        except DatabaseError:
            raise
        except sqlite3.Error as e:
            raise DatabaseError(self.path, f"{what}: cannot be read ({e})") from None
        except (TypeError, ValueError, IndexError, OverflowError) as e:
            raise DatabaseError(
                self.path, f"{what}: a stored value is not of its kind ({type(e).__name__}: {e})"
            ) from None

    def _place_row(self, place: str) -> tuple:
        with self._reading(f"place {place!r}"):
            row = self._conn.execute(
                "SELECT id, feature_dim, scene_models, updated FROM places WHERE name = ?", (place,)
            ).fetchone()
            if row is None:
                known = [str(r[0]) for r in self._conn.execute("SELECT name FROM places ORDER BY name")]
        if row is None:
            raise UnknownPlaceError(place, known)
        return row

    def integrity_ok(self) -> bool:
        """SQLite's full integrity check of the file (slower than the quick check at open)."""
        try:
            return self._conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        except sqlite3.Error:
            return False

    def places(self) -> list[dict]:
        """Every stored place: name, nodes, edges, scene_models (merged into it), updated (Unix time), by name."""
        with self._reading("the places"):
            rows = self._conn.execute(
                """SELECT name,
                          (SELECT count(*) FROM nodes n WHERE n.place_id = p.id),
                          (SELECT count(*) FROM edges e WHERE e.place_id = p.id),
                          scene_models, updated
                   FROM places p ORDER BY name"""
            ).fetchall()
        return [dict(name=r[0], nodes=r[1], edges=r[2], scene_models=r[3], updated=r[4]) for r in rows]

    def __contains__(self, place: str) -> bool:
        with self._reading("the places"):
            return self._conn.execute("SELECT 1 FROM places WHERE name = ?", (place,)).fetchone() is not None

    def load(self, place: str) -> SceneGraph:
        """The stored SPM of a place; UnknownPlaceError (a KeyError) when there is none."""
        conn = self._conn
        with self._reading(f"place {place!r}"):
            conn.execute("BEGIN")  # one snapshot for all the reads
            try:
                place_id, feature_dim, _, _ = self._place_row(place)
                nodes = conn.execute(
                    "SELECT idx, pan, tilt, label, count, probability, feature, range FROM nodes WHERE place_id = ?"
                    " ORDER BY idx",
                    (place_id,),
                ).fetchall()
                edges = conn.execute("SELECT i, j FROM edges WHERE place_id = ?", (place_id,)).fetchall()
                obs = conn.execute("SELECT idx, label, n FROM observations WHERE place_id = ?", (place_id,))
                obs = obs.fetchall()
            finally:
                if conn.in_transaction:
                    conn.execute("COMMIT")
            n = len(nodes)
            if any(row[0] != k for k, row in enumerate(nodes)):
                raise DatabaseError(self.path, f"place {place!r}: node indices are not 0..{n - 1}")
            votes = [Counter() for _ in range(n)]
            for idx, label, count in obs:
                if not (isinstance(idx, int) and 0 <= idx < n):  # votes[-1] would take another node's
                    raise DatabaseError(self.path, f"place {place!r}: label votes of node {idx!r}, not one of {n}")
                votes[idx][str(label)] = int(count)
            features = None
            if feature_dim is not None:
                # checked before the array is made: a corrupt feature_dim must not allocate without bound
                if not isinstance(feature_dim, int) or not 0 <= feature_dim <= MAX_FEATURE_DIM:
                    raise DatabaseError(self.path, f"place {place!r}: feature size {feature_dim!r}")
                features = np.zeros((n, feature_dim))
                for k, row in enumerate(nodes):
                    if row[6] is None:
                        continue
                    if not isinstance(row[6], bytes) or len(row[6]) != 4 * feature_dim:
                        raise DatabaseError(
                            self.path, f"place {place!r}: node {k}'s feature is not {feature_dim} floats"
                        )
                    features[k] = np.frombuffer(row[6], dtype="<f4")
            return SceneGraph(
                np.array([[r[1], r[2]] for r in nodes], dtype=float).reshape(n, 2),
                np.array([r[3] for r in nodes], dtype=str),
                np.array([r[4] for r in nodes], dtype=np.int64),
                votes,
                np.array([r[5] for r in nodes], dtype=float),
                features,
                {(int(i), int(j)) for i, j in edges},
                np.array([math.nan if r[7] is None else r[7] for r in nodes], dtype=float),
            )

    # ------------------------------------------------------------------- writes
    def save(
        self,
        place: str,
        graph: SceneGraph,
        scene_models: int = 1,
        base_point: int | None = None,
        base_pose: Sequence[float] | None = None,
    ) -> None:
        """Replace the stored SPM of a place (creating the place) by graph, in one transaction.

        scene_models: how many scene models this save merges into the place (added to its count and logged);
        base_point: the id of the base point whose scene model it merges (logged; merged_base_points); base_pose:
        (x, y, yaw) of the base there in the place frame (logged; last_base_pose)."""
        pose = (None, None, None) if base_pose is None else tuple(float(v) for v in base_pose)
        if len(pose) != 3:
            raise ValueError(f"base_pose must be (x, y, yaw), got {base_pose!r}")
        check_place_name(place)
        n = len(graph)
        feature_dim = None if graph.features is None else int(graph.features.shape[1])
        feats = None if graph.features is None else np.ascontiguousarray(graph.features, dtype="<f4")
        node_rows = [
            (
                float(graph.directions[k, 0]),
                float(graph.directions[k, 1]),
                str(graph.labels[k]),
                int(graph.counts[k]),
                float(graph.probabilities[k]),
                None if feats is None else feats[k].tobytes(),
                float(graph.ranges[k]) if math.isfinite(graph.ranges[k]) else None,
                k,
            )
            for k in range(n)
        ]
        vote_rows = [(k, str(label), int(c)) for k, v in enumerate(graph.votes) for label, c in v.items()]
        edge_rows = sorted(graph.edges)
        now = time.time()
        with self._immediate() as conn:
            row = conn.execute("SELECT id FROM places WHERE name = ?", (place,)).fetchone()
            if row is None:
                place_id = conn.execute(
                    "INSERT INTO places (name, feature_dim, scene_models, created, updated) VALUES (?, ?, 0, ?, ?)",
                    (place, feature_dim, now, now),
                ).lastrowid
            else:
                place_id = row[0]
                for table in ("observations", "edges", "nodes"):
                    conn.execute(f"DELETE FROM {table} WHERE place_id = ?", (place_id,))
            conn.executemany(
                "INSERT INTO nodes (place_id, pan, tilt, label, count, probability, feature, range, idx)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [(place_id, *r) for r in node_rows],
            )
            conn.executemany(
                "INSERT INTO edges (place_id, i, j) VALUES (?, ?, ?)", [(place_id, i, j) for i, j in edge_rows]
            )
            conn.executemany(
                "INSERT INTO observations (place_id, idx, label, n) VALUES (?, ?, ?, ?)",
                [(place_id, *r) for r in vote_rows],
            )
            conn.execute(
                "UPDATE places SET feature_dim = ?, scene_models = scene_models + ?, updated = ? WHERE id = ?",
                (feature_dim, int(scene_models), now, place_id),
            )
            conn.execute(
                "INSERT INTO scene_models (place_id, merged, nodes, edges, time, base_point, base_x, base_y, base_yaw)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (place_id, int(scene_models), n, len(edge_rows), now, None if base_point is None else int(base_point))
                + pose,
            )

    def reset(self, place: str) -> bool:
        """Forget a place (its SPM and its log), in one transaction; False when it was not stored."""
        with self._immediate() as conn:
            row = conn.execute("SELECT id FROM places WHERE name = ?", (place,)).fetchone()
            if row is not None:
                for table in ("observations", "edges", "nodes", "scene_models"):
                    conn.execute(f"DELETE FROM {table} WHERE place_id = ?", (row[0],))
                conn.execute("DELETE FROM places WHERE id = ?", (row[0],))
            conn.execute("DELETE FROM missions WHERE place = ?", (place,))
        return row is not None

    def rename_label(self, old: str, new: str) -> int:
        """Call every node labelled old, in every place, new (a learned class the user named), and move old's
        label votes to new (added to new's where a node has both), in one transaction; returns the nodes renamed."""
        if not old or not new or old == new:
            raise ValueError(f"rename needs two different labels, got {old!r} and {new!r}")
        with self._immediate() as conn:
            renamed = conn.execute("UPDATE nodes SET label = ? WHERE label = ?", (new, old)).rowcount
            conn.execute(
                "INSERT INTO observations (place_id, idx, label, n) SELECT place_id, idx, ?, n FROM observations "
                "WHERE label = ? ON CONFLICT (place_id, idx, label) DO UPDATE SET n = n + excluded.n",
                (new, old),
            )
            conn.execute("DELETE FROM observations WHERE label = ?", (old,))
        return int(renamed)

    def merged_base_points(self, place: str) -> list[int]:
        """The ids of the base points merged into a place, in the order they were merged (saves logged without an
        id are left out); [] for a place not stored."""
        with self._reading(f"the scene models of place {place!r}"):
            rows = self._conn.execute(
                "SELECT s.base_point FROM scene_models s JOIN places p ON p.id = s.place_id"
                " WHERE p.name = ? AND s.base_point IS NOT NULL AND s.merged > 0 ORDER BY s.id",
                (place,),
            ).fetchall()
            return [int(r[0]) for r in rows]

    def last_base_pose(self, place: str) -> tuple[float, float, float] | None:
        """(x, y, yaw) of the base in the place frame at the last merge that logged one; None when none did."""
        with self._reading(f"the scene models of place {place!r}"):
            row = self._conn.execute(
                "SELECT s.base_x, s.base_y, s.base_yaw FROM scene_models s JOIN places p ON p.id = s.place_id"
                " WHERE p.name = ? AND s.base_x IS NOT NULL ORDER BY s.id DESC LIMIT 1",
                (place,),
            ).fetchone()
            return None if row is None else (float(row[0]), float(row[1]), float(row[2]))

    # ----------------------------------------------------------------- missions
    def mission(self, place: str) -> dict | None:
        """The operator's mission over a place: base_points (list), arrived_at (int or None), status, started,
        updated; None when no mission was started there."""
        with self._reading(f"the mission of place {place!r}"):
            row = self._conn.execute(
                "SELECT base_points, arrived_at, status, started, updated FROM missions WHERE place = ?", (place,)
            ).fetchone()
        if row is None:
            return None
        try:
            base_points = json.loads(row[0])
        except (ValueError, TypeError) as e:
            reason = f"mission of place {place!r}: base_points is not a list of ids ({e})"
            raise DatabaseError(self.path, reason) from None
        # set_mission stores a list of ints: anything else (a float, inf, a dict) is corrupt, not an id to round
        if not isinstance(base_points, list) or not all(type(b) is int for b in base_points):
            reason = f"mission of place {place!r}: base_points is not a list of ids ({str(base_points)[:60]})"
            raise DatabaseError(self.path, reason)
        if (row[1] is not None and type(row[1]) is not int) or row[2] not in MISSION_STATUSES:
            reason = f"mission of place {place!r}: arrived_at {row[1]!r} or status {row[2]!r} is not of its kind"
            raise DatabaseError(self.path, reason)
        return dict(base_points=base_points, arrived_at=row[1], status=row[2], started=row[3], updated=row[4])

    def set_mission(
        self,
        place: str,
        base_points: Sequence[int] | None = None,
        status: str | None = None,
        arrived_at: int | None = None,
        new: bool = False,
    ) -> dict:
        """Create or update a place's mission in one transaction: base_points replaces the plan (required when
        there is no mission yet or with new), status one of MISSION_STATUSES (default: unchanged, 'running' for a
        new one), arrived_at a base point id (default: unchanged); new: start a new mission over base_points in
        place of the stored one (arrived_at and started start again). Returns the mission as mission() does."""
        if status is not None and status not in MISSION_STATUSES:
            raise ValueError(f"mission status must be one of {', '.join(MISSION_STATUSES)}, got {status!r}")
        now = time.time()
        with self._immediate() as conn:
            row = conn.execute("SELECT base_points, arrived_at, status FROM missions WHERE place = ?", (place,))
            row = row.fetchone()
            if row is None or new:
                if base_points is None:
                    raise ValueError(f"place {place!r} has no mission: its base points are needed to start one")
                conn.execute(
                    "INSERT OR REPLACE INTO missions (place, base_points, arrived_at, status, started, updated)"
                    " VALUES (?, ?, ?, ?, ?, ?)",
                    (place, json.dumps([int(b) for b in base_points]), arrived_at, status or "running", now, now),
                )
            else:
                plan = row[0] if base_points is None else json.dumps([int(b) for b in base_points])
                conn.execute(
                    "UPDATE missions SET base_points = ?, arrived_at = ?, status = ?, updated = ? WHERE place = ?",
                    (plan, row[1] if arrived_at is None else int(arrived_at), status or row[2], now, place),
                )
        return self.mission(place)

    # ------------------------------------------------------------------ exports
    def to_networkx(self, place: str) -> nx.Graph:
        """The SPM as a networkx Graph: node k with label, pan_deg, tilt_deg, count, probability, votes (JSON)."""
        graph = self.load(place)
        g = nx.Graph(place=place)
        for k in range(len(graph)):
            votes = json.dumps(dict(sorted(graph.votes[k].items())), sort_keys=True)
            g.add_node(k, **node_attrs(graph, k), votes=votes)
        g.add_edges_from(sorted(graph.edges))
        return g

    def export_graphml(self, place: str, path: str | Path) -> Path:
        """Write the SPM as GraphML (readable by networkx.read_graphml, node ids "0".."n-1"), atomically."""
        text = "\n".join(nx.generate_graphml(self.to_networkx(place))) + "\n"
        return write_atomic(path, text)

    def export_json(self, place: str, path: str | Path) -> Path:
        """Write the SPM as JSON {place, scene_models, feature_dim, nodes: [...], edges: [[i, j], ...]}, atomically."""
        graph = self.load(place)
        _, feature_dim, scene_models, updated = self._place_row(place)
        if not all(isinstance(v, (int, float)) for v in (scene_models, updated)):  # not JSON's otherwise
            raise DatabaseError(self.path, f"place {place!r}: scene_models {scene_models!r} or updated {updated!r}")
        meta = dict(place=place, scene_models=scene_models, updated=updated, feature_dim=feature_dim)
        return write_graph(path, graph, **meta)
