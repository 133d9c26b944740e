"""Replay a recorded mission through replay.launch (a private master) and read back the place model it builds.

replay.launch plays the bag's fixations into a fresh recogniser and spm node, in simulated time, and the spm node
stores the replayed place (``replay``) in a database of its own under out_dir. :func:`replay_bag` runs it until that
place holds as many base points as the mission merged, then stops it (SIGINT, as Ctrl-C). `./apes rehearse --record`
and the demo's system test both check a bag this way: a bag from which the same place model comes back is a
complete record of the mission.
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

from apes_common.processes import interrupt
from spm.database import DatabaseError, PlaceDatabase
from spm.graph import SceneGraph

REPLAY_PLACE = "replay"  # replay.launch's default place


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("localhost", 0))
        return sock.getsockname()[1]


def private_ros_env(port: int) -> dict:
    """The environment of a private ROS graph on this machine: its master on localhost:port, and every node and the
    master bound to the loopback interface only (ROS_HOSTNAME=localhost; rosgraph then binds to 127.0.0.1), so a
    simulated mission is not reachable from the network."""
    env = {k: v for k, v in os.environ.items() if k != "ROS_IP"}
    return env | {"ROS_MASTER_URI": f"http://localhost:{port}", "ROS_HOSTNAME": "localhost"}


def replay_bag(bag: str | Path, out_dir: str | Path, merges: int, timeout_s: float = 150.0, rate: float = 2.0):
    """Replay bag into out_dir until the replayed place holds merges base points (or timeout_s passes, or the
    launch ends); returns (the stored SceneGraph or None, the path of the launch's log)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    port = free_port()
    env = private_ros_env(port)
    cmd = ["roslaunch", "-p", str(port), "apes_eval", "replay.launch", f"bag:={Path(bag).resolve()}"]
    cmd += [f"out_dir:={out.resolve()}", f"rate:={rate}"]
    log_path = out / "replay.log"
    with log_path.open("w") as log:  # a file, not a pipe: a full pipe would stall roslaunch
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        stored = None
        try:
            deadline = time.time() + timeout_s
            while time.time() < deadline and proc.poll() is None:
                time.sleep(1.0)
                stored = _stored(out / "places.db", merges)
                if stored is not None:
                    break
        finally:
            interrupt(proc, timeout_s=30.0)
    return stored, log_path


def _stored(db_path: Path, merges: int) -> SceneGraph | None:
    if not db_path.is_file():
        return None  # the spm node creates it
    try:
        with PlaceDatabase(db_path) as db:
            places = {p["name"]: p for p in db.places()}
            if places.get(REPLAY_PLACE, {}).get("scene_models") == merges:
                return db.load(REPLAY_PLACE)
    except DatabaseError:
        return None  # being created
    return None


def same_place_model(a: SceneGraph, b: SceneGraph) -> bool:
    """The same place model as a replay can give it: as many nodes, with the same labels (the replay's recogniser
    labels the recorded fixations again, so directions and probabilities may differ in the last bits)."""
    return len(a) == len(b) and sorted(str(x) for x in a.labels) == sorted(str(x) for x in b.labels)
