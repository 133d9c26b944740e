"""Fault injection over simulated missions (`./apes faults [--seed S]`).

A fault-free mission (demo.launch, the head's firmware in simavr) is the reference; then the same mission runs
again while the faults of a seeded schedule are injected from outside, as they happen on a robot:

- node_killed: SIGKILL of each node in turn, once per mission (the launch files respawn them);
- firmware_reset: SIGKILL of the simulated Arduino's simavr mid-movement (its node restarts the firmware);
- serial_port_vanished: SIGKILL of simavr_head, the pty goes and a new one comes (the bridge reconnects);
- serial_garbage: garbage, a truncated and an oversized frame written into the firmware's serial line;
- host_silent: the bridge muted for 2 s (head/mute): the firmware's watchdog stops the head, then it goes on;
- camera_stalled, recognizer_slow, spm_stalled, exploration_stalled, discovery_stalled: the process stopped
  (SIGSTOP) for a few seconds, then continued;
- corrupt_bundle_reload: recognizer/load_bundle asked to load a truncated bundle: refused, the old model serves;
- learner_killed_learning: the learner SIGKILLed as it takes up a complete cluster (its "learning" event) and
  trains: back, it learns that cluster again, once (one ledger line), and the recogniser serves on;
- database_full: the place database's disk filled up from before the next base point's end until 15 s after
  it, then freed: the base point's merge is stored, on the full disk where SQLite finds room, else once it has
  room (the faulted run's database lies on a small ext4 image of its own for this, so root and a loop device
  only; elsewhere the kind is reported as skipped, with why);
- database_read_only: the place database's disk fails into read-only (ext4 on an I/O error) before the next base
  point's end; once the spm node, its save refused, has let go of the file, the disk is unmounted, checked and
  mounted again (as an operator does): the merge must then be stored (the same volume, root and a loop device);
- corrupt_bag: the mission's bag truncated and replayed offline (./apes eval spm --bag): a one-line error, exit 2;
- clock_jump: the mission's bag replayed (replay.launch, simulated time) while /clock is set a minute back for a
  second, mid-replay (as a bag replayed with --loop does): the replay merges every base point the bag ends, and
  the recogniser and the spm node still publish /diagnostics after the jump (their timers go on).

A fault is recovered when what it hit is alive again (a killed node under a new pid) within recover_s, the mission
still ends with every base point merged, for the two refusals the refusal is clean, and for the full disk the
merge lands in the database. Records: the base points the reference stored in its place database; lost_records
are those the faulted run's database lacks, corrupted_records those it holds but cannot load, or 1 when its
integrity check fails, plus the learner's: clusters the faulted run's ledger holds twice and accepted bundles of it
that do not load (both runs learn, LEARNING_ARGS; "learning" in the result has each run's classes).
"""

from __future__ import annotations

import errno
import json
import os
import random
import shutil
import signal
import sqlite3
import subprocess
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from apes_eval.replay import DemoLaunch

NODES = (
    "discovery",
    "exploration",
    "recognizer",
    "spm",
    "sim_camera",
    "head_controller",
    "arduino_bridge",
    "robot_state_publisher",
    "learner",
)
STALLS = {  # kind -> the node stopped
    "camera_stalled": "sim_camera",
    "recognizer_slow": "recognizer",
    "spm_stalled": "spm",
    "exploration_stalled": "exploration",
    "discovery_stalled": "discovery",
}
LIVE_KINDS = ("firmware_reset", "serial_port_vanished", "serial_garbage", "host_silent", "corrupt_bundle_reload")
LEARNER_KIND = "learner_killed_learning"  # at the learner's first retraining, beside the schedule's faults
DISK_KINDS = ("database_full", "database_read_only")  # need a volume of their own for the database (DatabaseVolume)
OFFLINE_KINDS = ("corrupt_bag", "clock_jump")  # on the faulted mission's bag, after it
KINDS = ("node_killed", *LIVE_KINDS, LEARNER_KIND, *STALLS, *DISK_KINDS, *OFFLINE_KINDS)
SIMULATOR = "simavr_head/pantilt_sim"  # the simulated Arduino: simavr running the firmware, under its node
EXPLORE_AGAIN_S = 240.0  # a base point explored again: the mission's wait for its merge (60 s) and the exploration
FULL_AFTER_DONE_S = 15.0  # the disk stays full this long after a base point's end: its merge's save fails
VOLUME_MB = 64
CLOCK_BACK_S = 60  # the clock jump's size
# both runs learn (the learner among the nodes); clusters of 12 complete early in the lab's first mission, so the
# learner killed at its first retraining has the rest of the run to learn that cluster again
LEARNING_ARGS = ("learning:=true", "cluster_min_size:=12")
GARBAGE = b"\x00\xffnoise!" + b"$PTTGT,-8000,80" + b"$PTTGT," + b"9" * 120 + b"\r\n" + b"$PTSTOP*00\r\n"


@dataclass
class Fault:
    at_s: float  # after the faulted mission's start
    kind: str
    target: str
    recovered: bool | None = None
    note: str = ""
    details: dict = field(default_factory=dict)


def schedule(seed: int, window_s: tuple[float, float], rounds: int = 2, disk: bool = True) -> list[Fault]:
    """The live faults of the faulted run, in time order: every node killed once per round (a round a mission)
    and every other live kind once (the disk kinds only with disk), at seeded random moments within window_s
    (seconds after the start), at least 3 s apart."""
    rng = random.Random(seed)
    faults = [Fault(0.0, "node_killed", n) for _ in range(rounds) for n in NODES]
    faults += [Fault(0.0, kind, STALLS[kind]) for kind in STALLS]
    faults += [Fault(0.0, kind, kind) for kind in LIVE_KINDS + (DISK_KINDS if disk else ())]
    lo, hi = window_s
    if hi - lo < 4.0 * len(faults):
        raise ValueError(f"a window of {hi - lo:.0f} s holds no {len(faults)} faults 4 s apart")
    slots = sorted(rng.sample(range(int((hi - lo) // 4.0)), len(faults)))
    rng.shuffle(faults)
    for f, slot in zip(faults, slots, strict=True):
        f.at_s = lo + 4.0 * slot + rng.uniform(0.0, 1.0)
    return sorted(faults, key=lambda f: f.at_s)


def stored_records(db_path: Path) -> tuple[dict[str, list[int]], bool, dict[str, str]]:
    """({place: merged base points}, integrity ok, {place: why it does not load}) of a place database, read-only."""
    from spm.database import DatabaseError, PlaceDatabase

    if not db_path.is_file():
        return {}, True, {}
    records, broken = {}, {}
    try:
        with PlaceDatabase(db_path, read_only=True) as db:  # creates nothing beside the file
            ok = db.integrity_ok()
            for p in db.places():
                records[p["name"]] = db.merged_base_points(p["name"])
                try:
                    db.load(p["name"])
                except (DatabaseError, ValueError, sqlite3.Error) as err:
                    broken[p["name"]] = str(err)
    except (DatabaseError, sqlite3.Error) as err:
        return {}, False, {"*": str(err)}
    return records, ok, broken


def compare(reference: Path, faulted: Path) -> dict[str, Any]:
    """lost_records, corrupted_records of faulted's place database against reference's (module docstring)."""
    ref, _, _ = stored_records(reference)
    got, ok, broken = stored_records(faulted)
    lost = sum(len(set(bps) - set(got.get(place, []))) for place, bps in ref.items())
    corrupted = sum(len(got.get(place, [])) for place in broken) + (0 if ok else 1)
    return {"reference": ref, "faulted": got, "lost_records": lost, "corrupted_records": corrupted}


class DatabaseVolume:
    """A small ext4 file system of the faulted run's own (an image on a loop device) for its place database, so that
    its disk can be filled, or fail into read-only as ext4 does on an I/O error (errors=remount-ro), without
    touching the machine's. Mounting needs root and a loop device: mount() gives None and why where it cannot."""

    def __init__(self, folder: Path, image: Path, device: str):
        self.folder, self.image, self.device = folder, image, device
        self.filler = folder / "filler"

    @classmethod
    def mount(cls, folder: Path) -> tuple[DatabaseVolume | None, str]:
        folder.mkdir(parents=True, exist_ok=True)
        if os.geteuid() != 0:
            return None, "mounting a file system for the database needs root"
        image = folder.with_name(folder.name + ".img")
        with image.open("wb") as f:
            f.truncate(VOLUME_MB << 20)
        for cmd in (["mkfs.ext4", "-q", "-F", "-m", "0", str(image)], cls._mount_cmd(image, folder)):
            try:
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
            except (OSError, subprocess.TimeoutExpired) as err:
                return None, f"{cmd[0]}: {err}"
            if proc.returncode != 0:
                image.unlink(missing_ok=True)
                return None, f"{' '.join(cmd[:2])}: {proc.stderr.strip() or proc.returncode}"
        device = subprocess.run(["findmnt", "-n", "-o", "SOURCE", str(folder)], capture_output=True, text=True)
        return cls(folder, image, device.stdout.strip()), ""

    @staticmethod
    def _mount_cmd(image: Path, folder: Path) -> list[str]:
        return ["mount", "-o", "loop,errors=remount-ro", str(image), str(folder)]

    def read_only(self) -> None:
        """The file system fails as on an I/O error: ext4 makes it read-only at once (emergency_ro), open files
        included; only unmounting, repairing and mounting it again (repair) makes it writable."""
        Path("/sys/fs/ext4", Path(self.device).name, "trigger_fs_error").write_text("apes faults: read-only\n")

    def repair(self, timeout_s: float) -> float | None:
        """What an operator does for a failed disk: unmount it once no process holds a file on it (retried until
        timeout_s), check it (e2fsck) and mount it again. Seconds until it unmounted; None when it stayed busy."""
        t0 = time.monotonic()
        while subprocess.run(["umount", str(self.folder)], capture_output=True).returncode != 0:
            if time.monotonic() - t0 > timeout_s:
                return None
            time.sleep(0.5)
        unmounted_s = time.monotonic() - t0
        subprocess.run(["e2fsck", "-f", "-y", str(self.image)], capture_output=True)
        subprocess.run(self._mount_cmd(self.image, self.folder), capture_output=True, check=True)
        return unmounted_s

    def fill(self) -> int:
        """Write the volume full (until ENOSPC); returns the bytes written."""
        written, block = 0, b"\0" * (1 << 20)
        with self.filler.open("wb", buffering=0) as f:
            while True:
                try:
                    written += f.write(block)
                except OSError as err:
                    if err.errno != errno.ENOSPC:
                        raise
                    break
        for size in (1 << 16, 1 << 12, 1):  # the last pages too
            with self.filler.open("ab", buffering=0) as f:
                try:
                    while True:
                        written += f.write(b"\0" * size)
                except OSError as err:
                    if err.errno != errno.ENOSPC:
                        raise
        return written

    def free(self) -> None:
        self.filler.unlink(missing_ok=True)

    def unmount(self, keep: Path) -> None:
        """The database's files copied to keep (places.db and its -wal, -shm), then the volume unmounted."""
        try:
            self.free()
        except OSError:  # read-only: the filler stays on the image, which goes
            pass
        for f in self.folder.glob("places.db*"):
            shutil.copy2(f, keep.parent / f.name.replace("places.db", keep.name, 1))
        subprocess.run(["umount", str(self.folder)], capture_output=True)
        self.image.unlink(missing_ok=True)


def merged_count(db_path: Path) -> int:
    """The base points merged in every place of a place database (read-only), 0 without one."""
    records, _, _ = stored_records(db_path)
    return sum(len(bps) for bps in records.values())


def _next_done(launch: DemoLaunch, timeout_s: float) -> bool:
    """Wait until the exploration node ends a base point (exploration/done is latched: a message there already is
    the last one, so the next is the second)."""
    try:
        launch.ros("rostopic", "echo", "-n", "1", "/exploration/done", timeout=4.0)
        n = "2"
    except subprocess.TimeoutExpired:
        n = "1"
    try:
        return launch.ros("rostopic", "echo", "-n", n, "/exploration/done", timeout=timeout_s).returncode == 0
    except subprocess.TimeoutExpired:
        return False


def _disk_full(launch: DemoLaunch, fault: Fault, volume: DatabaseVolume, recover_s: float) -> None:
    db = volume.folder / "places.db"
    spm = launch.pids("spm")
    before = merged_count(db)
    t0 = time.monotonic()
    written = volume.fill()
    try:
        done = _next_done(launch, timeout_s=300.0)
        time.sleep(FULL_AFTER_DONE_S)
        during = merged_count(db)
    finally:
        volume.free()
    full_s = time.monotonic() - t0
    fault.details = {"filled_bytes": written, "full_s": round(full_s, 1), "base_point_ended": done}
    if not done:
        fault.recovered, fault.note = bool(spm) and launch.pids("spm") == spm, "no base point ended while full"
        return
    # SQLite may take a save on a full disk (its write-ahead log reuses its pages after a checkpoint): then the
    # merge is stored already; else it must be once the disk has room
    fault.details.update(saved_while_full=during > before)
    _await_merge_stored(launch, fault, db, before, spm, recover_s, "of room")


def _await_merge_stored(
    launch: DemoLaunch, fault: Fault, db: Path, before: int, spm: list[int], recover_s: float, since: str
) -> None:
    """fault recovered once db holds more merged base points than before, within recover_s plus the time to explore
    a base point again (a merge whose labels a restarted spm node lost is explored again: explore_again)."""
    wait_s = recover_s + EXPLORE_AGAIN_S
    t0 = time.monotonic()
    while True:
        ended = not launch.alive()
        if merged_count(db) > before:
            fault.details.update(stored_after_s=round(time.monotonic() - t0, 1))
            fault.details.update(spm_restarted=launch.pids("spm") != spm)
            fault.recovered = True
            return
        if ended or time.monotonic() - t0 > wait_s:
            break
        time.sleep(1.0)
    fault.recovered, fault.note = False, f"the base point's merge not stored within {wait_s:.0f} s {since}"


def _disk_read_only(launch: DemoLaunch, fault: Fault, volume: DatabaseVolume, recover_s: float) -> None:
    """The database's disk fails read-only before the next base point's end; once the spm node, refused, has let
    go of its files, the disk is repaired and mounted again: the merge must then land in the database."""
    db = volume.folder / "places.db"
    spm = launch.pids("spm")
    before = merged_count(db)
    t0 = time.monotonic()
    volume.read_only()
    done = _next_done(launch, timeout_s=300.0)
    unmounted_s = volume.repair(timeout_s=120.0)  # busy until the node's save failed and it released the file
    fault.details = {"base_point_ended": done, "read_only_s": round(time.monotonic() - t0, 1)}
    if unmounted_s is None:
        fault.recovered, fault.note = False, "the database's files still held 120 s after the base point's end"
        return
    if not done:
        fault.recovered, fault.note = bool(spm) and launch.pids("spm") == spm, "no base point ended while read-only"
        return
    fault.details.update(unmounted_after_s=round(unmounted_s, 1))
    _await_merge_stored(launch, fault, db, before, spm, recover_s, "of the repair")


def _learner_killed_learning(launch: DemoLaunch, fault: Fault, recover_s: float, wait_s: float = 400.0) -> None:
    """SIGKILL the learner at its next "learning" event (it trains a class then), then wait for it to be back and
    for the ledger to hold that cluster once."""
    from object_recognition.learning import read_ledger

    folder = launch.out / "learning"
    t0 = time.monotonic()
    while launch.alive() and time.monotonic() - t0 < 60.0:  # the launch's master up
        try:
            if launch.ros("rostopic", "list", timeout=5.0).returncode == 0:
                break
        except subprocess.TimeoutExpired:
            pass
        time.sleep(1.0)
    watch = subprocess.Popen(
        ["rostopic", "echo", "-p", "/learning/events"], env=launch.env, stdout=subprocess.PIPE, text=True
    )
    timer = threading.Timer(wait_s, watch.kill)
    timer.start()
    cluster, killed = None, []
    try:
        for line in watch.stdout:
            if '"event": "learning"' in line:
                killed = launch.pids("learner")
                for pid in killed:
                    _kill(pid)
                cluster = json.loads(line.split(",", 1)[1])["cluster"]  # -p: stamp,data
                fault.at_s = round(time.monotonic() - launch.t0, 1)
                break
    finally:
        timer.cancel()
        watch.kill()
        watch.wait()
    if cluster is None or not killed:
        fault.recovered, fault.note = False, f"the learner took up no cluster within {wait_s:.0f} s"
        return
    fault.target = f"learner (cluster {cluster})"
    # a training done before the kill landed would pass for one done again: say so
    learned_before = any(int(e["cluster"]) == int(cluster) for e in read_ledger(folder))
    t0 = time.monotonic()
    deadline = t0 + recover_s
    while time.monotonic() < deadline:
        back = launch.pids("learner")
        lines = [e for e in read_ledger(folder) if int(e["cluster"]) == int(cluster)]
        if back and not set(back) & set(killed) and lines:
            fault.details = {"learned_after_s": round(time.monotonic() - t0, 1), "ledger_lines": len(lines)}
            fault.details.update(accepted=bool(lines[0]["accepted"]), learned_before_the_kill=learned_before)
            fault.recovered = len(lines) == 1
            fault.note = "" if fault.recovered else f"cluster {cluster} in {len(lines)} ledger lines"
            return
        time.sleep(0.5)
    fault.recovered, fault.note = False, f"cluster {cluster} not learned again within {recover_s:.0f} s"


def learning_records(folder: Path) -> dict[str, Any]:
    """What a run's learner stored (its learning folder's ledger and bundles): classes learned and refused, clusters
    in more than one ledger line, accepted bundles that do not load."""
    from collections import Counter

    from object_recognition.bundle import BundleError, load_bundle
    from object_recognition.learning import read_ledger

    entries = read_ledger(folder)
    unloadable = 0
    for e in entries:
        if e["accepted"]:
            try:
                load_bundle(e["bundle"])
            except (BundleError, OSError, ValueError):
                unloadable += 1
    per_cluster = Counter(int(e["cluster"]) for e in entries)
    return {
        "learned": sum(bool(e["accepted"]) for e in entries),
        "refused": sum(not e["accepted"] for e in entries),
        "clusters_twice": sum(n > 1 for n in per_cluster.values()),
        "bundles_unloadable": unloadable,
    }


def _kill(pid: int) -> None:
    """SIGKILL pid, gone already or not."""
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _corrupt_bundle(folder: Path) -> Path:
    from object_recognition.bundle import DEFAULT_BUNDLE

    folder.mkdir(parents=True, exist_ok=True)
    for name in ("labels.txt", "meta.json"):
        (folder / name).write_bytes((Path(DEFAULT_BUNDLE) / name).read_bytes())
    weights = (Path(DEFAULT_BUNDLE) / "classifier.pt").read_bytes()
    (folder / "classifier.pt").write_bytes(weights[: len(weights) // 3])  # truncated, as by a full disk
    return folder


def inject(
    launch: DemoLaunch, fault: Fault, recover_s: float, stall_s: float, work: Path, volume: DatabaseVolume | None
) -> None:
    """Inject fault into the running launch and judge whether what it hit came back (fault.recovered); an error of
    the injection itself is not recovered, with its reason."""
    try:
        _inject(launch, fault, recover_s, stall_s, work, volume)
    except Exception as err:  # the run goes on; the fault says what went wrong
        fault.recovered, fault.note = False, f"injection failed: {type(err).__name__}: {err}"


def _inject(
    launch: DemoLaunch, fault: Fault, recover_s: float, stall_s: float, work: Path, volume: DatabaseVolume | None
) -> None:
    kind, target = fault.kind, fault.target
    if kind in DISK_KINDS:
        if volume is None:
            raise ValueError(f"{kind} needs the database's own volume")
        (_disk_full if kind == "database_full" else _disk_read_only)(launch, fault, volume, recover_s)
        return
    if kind in ("node_killed", "serial_port_vanished", "firmware_reset"):
        name = {"serial_port_vanished": "simavr_head", "firmware_reset": SIMULATOR}.get(kind, target)
        before = launch.pids(name)
        if not before:
            fault.recovered, fault.note = False, f"no process {name} to kill"
            return
        for pid in before:
            _kill(pid)
        back = name
        deadline = time.monotonic() + recover_s
        while time.monotonic() < deadline:
            now = launch.pids(back)
            if now and not set(now) & set(before):
                fault.recovered, fault.details = (
                    True,
                    {"back_after_s": round(recover_s - (deadline - time.monotonic()), 1)},
                )
                return
            time.sleep(0.5)
        fault.recovered, fault.note = False, f"{back} not back within {recover_s:.0f} s"
    elif kind in STALLS:
        pids = launch.pids(target)
        for pid in pids:
            os.kill(pid, signal.SIGSTOP)
        time.sleep(stall_s)
        for pid in pids:
            os.kill(pid, signal.SIGCONT)
        fault.recovered = bool(pids) and all(Path(f"/proc/{p}").exists() for p in pids)
        fault.note = "" if pids else f"no process {target}"
    elif kind == "serial_garbage":
        link = Path(launch.env.get("ROS_HOME", os.path.expanduser("~/.ros"))) / "apes_head_tty"
        try:
            fd = os.open(link, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
            try:
                os.write(fd, GARBAGE)
            finally:
                os.close(fd)
            fault.recovered = bool(launch.pids("arduino_bridge")) and bool(launch.pids("simavr_head"))
        except OSError as err:
            fault.recovered, fault.note = False, f"cannot write the serial line: {err}"
    elif kind == "host_silent":
        on = launch.ros("rostopic", "pub", "-1", "/head/mute", "std_msgs/Bool", "data: true")
        time.sleep(2.0)
        off = launch.ros("rostopic", "pub", "-1", "/head/mute", "std_msgs/Bool", "data: false")
        fault.recovered = on.returncode == 0 and off.returncode == 0
        fault.note = "" if fault.recovered else (on.stderr or off.stderr).strip()[-200:]
    elif kind == LEARNER_KIND:
        _learner_killed_learning(launch, fault, recover_s)
    elif kind == "corrupt_bundle_reload":
        bundle = _corrupt_bundle(work / "corrupt_bundle")
        reply = launch.ros("rosservice", "call", "/recognizer/load_bundle", f"bundle: '{bundle}'")
        refused = reply.returncode == 0 and "success: False" in reply.stdout
        served = launch.ros("rosservice", "call", "/recognizer/load_bundle", "bundle: ''")  # the one in service
        fault.recovered = refused and served.returncode == 0 and "success: True" in served.stdout
        fault.details = {"reply": " ".join(reply.stdout.split())[:200]}
    else:
        raise ValueError(f"unknown fault kind {kind}")


def corrupt_bag_fault(bag: Path, work: Path, root: Path) -> Fault:
    """The offline fault: a truncated copy of the faulted mission's bag replayed by ./apes eval spm --bag."""
    fault = Fault(0.0, "corrupt_bag", str(bag))
    if not bag.is_file():
        fault.recovered, fault.note = False, "no bag recorded"
        return fault
    cut = work / "truncated.bag"
    data = bag.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    before = sorted(p.name for p in work.iterdir())
    proc = subprocess.run([str(root / "apes"), "eval", "spm", "--bag", str(cut)], capture_output=True, text=True)
    lines = proc.stderr.strip().splitlines()
    clean = proc.returncode == 2 and proc.stdout == "" and lines and "Traceback" not in proc.stderr
    fault.recovered = bool(clean) and sorted(p.name for p in work.iterdir()) == before
    fault.details = {"exit": proc.returncode, "error": lines[-1] if lines else ""}
    return fault


def _clock_s(text: str) -> float | None:
    """The time of `rostopic echo -n 1 /clock`'s output (secs:, nsecs: lines), None without one."""
    lines = [line.strip() for line in text.splitlines()]
    fields = dict(line.split(":", 1) for line in lines if line.startswith(("secs:", "nsecs:")))
    try:
        return int(fields["secs"]) + int(fields["nsecs"]) * 1e-9
    except (KeyError, ValueError):
        return None


def _jump_clock(env: dict, seen: dict, settle_s: float = 8.0) -> None:
    """Once the replay's clock runs (and settle_s after), publish /clock CLOCK_BACK_S back for a second (the
    player's own ticks bring it forward again at once), then note which nodes' /diagnostics come after it."""

    def ros(*args: str, timeout: float) -> subprocess.CompletedProcess:
        return subprocess.run(list(args), env=env, capture_output=True, text=True, timeout=timeout)

    deadline = time.monotonic() + 120.0
    now = None
    while now is None and time.monotonic() < deadline:
        try:
            now = _clock_s(ros("rostopic", "echo", "-n", "1", "/clock", timeout=10.0).stdout)
        except subprocess.TimeoutExpired:
            pass
    if now is None:
        seen["error"] = "the replay's clock never ran"
        return
    time.sleep(settle_s)
    now = _clock_s(ros("rostopic", "echo", "-n", "1", "/clock", timeout=10.0).stdout) or now
    back = int(now) - CLOCK_BACK_S
    try:
        ros("rostopic", "pub", "-r", "20", "/clock", "rosgraph_msgs/Clock", f"clock: {{secs: {back}, nsecs: 0}}",
            timeout=1.5)  # fmt: skip
    except subprocess.TimeoutExpired:
        pass  # pub -r runs until stopped: a second of it
    seen["jumped_to_s"] = back
    time.sleep(5.0)
    try:
        out = ros("rostopic", "echo", "-n", "20", "/diagnostics", timeout=25.0).stdout
    except subprocess.TimeoutExpired as err:
        out = (err.stdout or b"").decode() if isinstance(err.stdout, bytes) else (err.stdout or "")
    names = {line.split(":", 1)[1].strip().strip('"') for line in out.splitlines() if line.strip().startswith("name:")}
    seen["diagnostics_after"] = sorted(names)


def clock_jump_fault(bag: Path, work: Path, timeout_s: float = 900.0) -> Fault:
    """The offline clock fault (module docstring): the faulted mission's bag replayed with a jump back in time."""
    from apes_eval.bag_eval import _read
    from apes_eval.replay import replay_bag

    fault = Fault(0.0, "clock_jump", str(bag))
    if not bag.is_file():
        fault.recovered, fault.note = False, "no bag recorded"
        return fault
    _, got = _read(bag, ["/exploration/done"])
    merges = len(got["/exploration/done"])
    seen: dict = {}
    stored, log_path = replay_bag(
        bag, work / "clock_jump", merges, timeout_s=timeout_s, while_playing=lambda env: _jump_clock(env, seen)
    )
    after = seen.get("diagnostics_after", [])
    timers = {node: any(name.startswith(f"{node}:") for name in after) for node in ("recognizer", "spm")}
    fault.details = {"merges": merges, "stored": stored is not None, "timers_alive": timers, **seen}
    fault.recovered = stored is not None and "jumped_to_s" in seen and all(timers.values())
    if not fault.recovered:
        fault.note = seen.get("error") or f"see {log_path}"
    return fault


def run_faults(
    out: Path,
    root: Path,
    seed: int = 0,
    scene: str = "lab",
    missions: int = 2,
    recover_s: float = 60.0,
    stall_s: float = 3.0,
    timeout_s: float = 1500.0,
    progress=print,
) -> dict[str, Any]:
    """The module docstring's run; the last stdout line's figures."""
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.monotonic()
    progress(f"faults: the fault-free reference ({missions} missions) in {out / 'reference'}")
    ref = DemoLaunch(out / "reference", scene, missions, record=False, args=LEARNING_ARGS)
    ref_status = ref.wait(timeout_s)
    ref.stop()
    ref_missions = ref.missions()
    if ref_status is None or len(ref_missions) < missions or any(m.get("errors") for m in ref_missions):
        raise RuntimeError(f"the fault-free reference did not end well: see {out / 'reference' / 'launch.log'}")
    mission_s = max(m["wall_s"] for m in ref_missions)
    work = out / "work"
    work.mkdir(exist_ok=True)
    volume, why_not = DatabaseVolume.mount(out / "faulted_db")
    skipped = [] if volume else [{"kind": k, "why": why_not} for k in DISK_KINDS]
    # the faulted missions may run faster than the reference's slowest: the faults end well before they do
    faults = schedule(seed, (25.0, 25.0 + missions * mission_s * 0.75), rounds=missions, disk=volume is not None)
    progress(f"faults: {len(faults)} live faults over ~{missions * mission_s:.0f} s, then the offline ones")
    for skip in skipped:
        progress(f"faults: {skip['kind']} skipped: {skip['why']}")
    faulted_db = out / "faulted" / "places.db"
    database = volume and volume.folder / "places.db"
    run = DemoLaunch(out / "faulted", scene, missions, record=True, database=database, args=LEARNING_ARGS)
    learner_fault = Fault(0.0, LEARNER_KIND, "learner")
    learner_worker = threading.Thread(target=inject, args=(run, learner_fault, recover_s, stall_s, work, volume))
    learner_worker.start()

    def inject_in_turn(kinds_here: list[Fault]) -> None:
        for fault in kinds_here:
            while time.monotonic() - run.t0 < fault.at_s and run.alive():
                time.sleep(0.2)
            if not run.alive():
                fault.recovered, fault.note = False, "the launch had ended"
                continue
            progress(f"faults: {time.monotonic() - run.t0:6.1f} s {fault.kind} {fault.target}")
            worker = threading.Thread(target=inject, args=(run, fault, recover_s, stall_s, work, volume))
            worker.start()
            worker.join(recover_s + stall_s + 330.0)

    # the disk faults last a base point or more: in turn on a thread of their own, so the others keep their moments
    disk_worker = threading.Thread(target=inject_in_turn, args=([f for f in faults if f.kind in DISK_KINDS],))
    disk_worker.start()
    try:
        inject_in_turn([f for f in faults if f.kind not in DISK_KINDS])
        status = run.wait(max(timeout_s - (time.monotonic() - run.t0), 1.0))
    finally:
        for worker in (learner_worker, disk_worker):  # their merge or cluster landed before the launch stops
            worker.join(recover_s)
        run.stop()
        learner_worker.join()
        disk_worker.join()
        faults.append(learner_fault)
        if volume:
            volume.unmount(keep=faulted_db)
    got = run.missions()
    ended = status is not None and len(got) == missions and not any(m.get("errors") for m in got)
    if not ended:
        for fault in faults:
            fault.recovered = False
            fault.note = fault.note or "the faulted mission did not end with every base point merged"
    faults.append(corrupt_bag_fault(out / "faulted" / "mission.bag", work, root))
    progress("faults: the bag replayed with a jump back in simulated time")
    faults.append(clock_jump_fault(out / "faulted" / "mission.bag", work))
    figures = compare(out / "reference" / "places.db", faulted_db)
    learning = {"reference": learning_records(out / "reference" / "learning")}
    learning["faulted"] = learning_records(out / "faulted" / "learning")
    broken_learning = learning["faulted"]["clusters_twice"] + learning["faulted"]["bundles_unloadable"]
    result = {
        "seed": seed,
        "scene": scene,
        "missions": missions,
        "injected": len(faults),
        "kinds": len({f.kind for f in faults}),
        "recovered": sum(bool(f.recovered) for f in faults),
        "lost_records": figures["lost_records"],
        "corrupted_records": figures["corrupted_records"] + broken_learning,
        "faulted_missions_ended": ended,
        "skipped": skipped,
        "records": {"reference": figures["reference"], "faulted": figures["faulted"]},
        "learning": learning,
        "faults": [asdict(f) for f in faults],
        "wall_s": round(time.monotonic() - t_start, 1),
    }
    (out / "faults.json").write_text(json.dumps(result, indent=1) + "\n")
    return result
