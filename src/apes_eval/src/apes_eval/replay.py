"""Replay a recorded mission through replay.launch (a private master) and read back the place model it builds.

replay.launch plays the bag's fixations into a fresh recogniser and spm node, in simulated time, and the spm node
stores the replayed place (``replay``) in a database of its own under out_dir. :func:`replay_bag` runs it until that
place holds as many base points as the mission merged, then stops it (SIGINT, as Ctrl-C). `./apes rehearse --record`
and the demo's system test both check a bag this way: a bag from which the same place model comes back is a
complete record of the mission.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import threading
import time
from collections.abc import Callable, Sequence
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


class DemoLaunch:
    """demo.launch on a private master (private_ros_env), its output in out/log_name; its processes found by node
    name (apes_eval.soak), its missions read from out/missions.jsonl (./apes soak, ./apes faults)."""

    def __init__(
        self,
        out: Path,
        scene: str,
        missions: int,
        record: bool,
        head: str = "simavr",
        log_name="launch.log",
        database: Path | None = None,
        args: Sequence[str] = (),
    ):
        """database: the place database (None: out/places.db); args: more of demo.launch's (name:=value)."""
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        port = free_port()
        self.env = private_ros_env(port)
        self.cmd = ["roslaunch", "-p", str(port), "apes_eval", "demo.launch", f"scene:={scene}", f"out_dir:={self.out}"]
        self.cmd += [f"missions:={missions}", f"record:={'true' if record else 'false'}", f"head:={head}"]
        if database is not None:
            self.cmd.append(f"database:={database}")
        self.cmd += list(args)
        self.log = open(self.out / log_name, "w")  # noqa: SIM115 (closed in stop)
        self.proc = subprocess.Popen(self.cmd, stdout=self.log, stderr=subprocess.STDOUT, env=self.env)
        self.t0 = time.monotonic()

    def pids(self, name: str) -> list[int]:
        from apes_eval.soak import descendants, process_name

        return [p for p in descendants(self.proc.pid) if process_name(p) == name]

    def alive(self) -> bool:
        return self.proc.poll() is None

    def ros(self, *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
        """A ROS command-line tool (rostopic, rosservice) on this launch's master."""
        return subprocess.run(list(args), env=self.env, capture_output=True, text=True, timeout=timeout)

    def wait(self, timeout_s: float) -> int | None:
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self) -> None:
        """Stopped as by Ctrl-C (roslaunch stops its nodes), then the log closed."""
        interrupt(self.proc, timeout_s=40.0)
        self.log.close()

    def missions(self) -> list[dict]:
        """The missions demo_mission has ended so far, one line each of missions.jsonl."""
        path = self.out / "missions.jsonl"
        if not path.is_file():
            return []
        return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def replay_bag(
    bag: str | Path,
    out_dir: str | Path,
    merges: int,
    timeout_s: float = 150.0,
    rate: float = 2.0,
    while_playing: Callable[[dict], None] | None = None,
):
    """Replay bag into out_dir until the replayed place holds merges base points (or timeout_s passes, or the
    launch ends); returns (the stored SceneGraph or None, the path of the launch's log). while_playing(env): run
    in a thread beside the replay, with the environment of its master (./apes faults's clock jump)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    port = free_port()
    env = private_ros_env(port)
    cmd = ["roslaunch", "-p", str(port), "apes_eval", "replay.launch", f"bag:={Path(bag).resolve()}"]
    cmd += [f"out_dir:={out.resolve()}", f"rate:={rate}"]
    log_path = out / "replay.log"
    with log_path.open("w") as log:  # a file, not a pipe: a full pipe would stall roslaunch
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        if while_playing is not None:
            threading.Thread(target=while_playing, args=(env,), daemon=True).start()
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
