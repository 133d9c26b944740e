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
- corrupt_bag: the mission's bag truncated and replayed offline (./apes eval spm --bag): a one-line error, exit 2.

A fault is recovered when what it hit is alive again (a killed node under a new pid) within recover_s, the mission
still ends with every base point merged, and, for the two refusals, the refusal is clean. Records: the base
points the reference stored in its place database; lost_records are those the faulted run's database lacks,
corrupted_records those it holds but cannot load, or 1 when its integrity check fails.
"""

from __future__ import annotations

import json
import os
import random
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
)
STALLS = {  # kind -> the node stopped
    "camera_stalled": "sim_camera",
    "recognizer_slow": "recognizer",
    "spm_stalled": "spm",
    "exploration_stalled": "exploration",
    "discovery_stalled": "discovery",
}
LIVE_KINDS = ("firmware_reset", "serial_port_vanished", "serial_garbage", "host_silent", "corrupt_bundle_reload")
KINDS = ("node_killed", *LIVE_KINDS, *STALLS, "corrupt_bag")
SIMULATOR = "simavr_head/pantilt_sim"  # the simulated Arduino: simavr running the firmware, under its node
GARBAGE = b"\x00\xffnoise!" + b"$PTTGT,-8000,80" + b"$PTTGT," + b"9" * 120 + b"\r\n" + b"$PTSTOP*00\r\n"


@dataclass
class Fault:
    at_s: float  # after the faulted mission's start
    kind: str
    target: str
    recovered: bool | None = None
    note: str = ""
    details: dict = field(default_factory=dict)


def schedule(seed: int, window_s: tuple[float, float], rounds: int = 2) -> list[Fault]:
    """The live faults of the faulted run, in time order: every node killed once per round (a round a mission)
    and every other live kind once, at seeded random moments within window_s (seconds after the start), at
    least 3 s apart."""
    rng = random.Random(seed)
    faults = [Fault(0.0, "node_killed", n) for _ in range(rounds) for n in NODES]
    faults += [Fault(0.0, kind, STALLS[kind]) for kind in STALLS]
    faults += [Fault(0.0, kind, kind) for kind in LIVE_KINDS]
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
    conn = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)
    try:
        ok = conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    except sqlite3.Error:
        ok = False
    finally:
        conn.close()
    records, broken = {}, {}
    try:
        with PlaceDatabase(db_path, read_only=True) as db:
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


def inject(launch: DemoLaunch, fault: Fault, recover_s: float, stall_s: float, work: Path) -> None:
    """Inject fault into the running launch and judge whether what it hit came back (fault.recovered); an error of
    the injection itself is not recovered, with its reason."""
    try:
        _inject(launch, fault, recover_s, stall_s, work)
    except Exception as err:  # the run goes on; the fault says what went wrong
        fault.recovered, fault.note = False, f"injection failed: {type(err).__name__}: {err}"


def _inject(launch: DemoLaunch, fault: Fault, recover_s: float, stall_s: float, work: Path) -> None:
    kind, target = fault.kind, fault.target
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
    ref = DemoLaunch(out / "reference", scene, missions, record=False)
    ref_status = ref.wait(timeout_s)
    ref.stop()
    ref_missions = ref.missions()
    if ref_status is None or len(ref_missions) < missions or any(m.get("errors") for m in ref_missions):
        raise RuntimeError(f"the fault-free reference did not end well: see {out / 'reference' / 'launch.log'}")
    mission_s = max(m["wall_s"] for m in ref_missions)
    faults = schedule(seed, (25.0, 25.0 + missions * mission_s * 0.85), rounds=missions)
    progress(f"faults: {len(faults)} live faults over ~{missions * mission_s:.0f} s, then the offline ones")
    work = out / "work"
    work.mkdir(exist_ok=True)
    run = DemoLaunch(out / "faulted", scene, missions, record=True)
    try:
        for fault in faults:
            while time.monotonic() - run.t0 < fault.at_s and run.alive():
                time.sleep(0.2)
            if not run.alive():
                fault.recovered, fault.note = False, "the launch had ended"
                continue
            progress(f"faults: {time.monotonic() - run.t0:6.1f} s {fault.kind} {fault.target}")
            worker = threading.Thread(target=inject, args=(run, fault, recover_s, stall_s, work))
            worker.start()
            worker.join(recover_s + stall_s + 30.0)
        status = run.wait(max(timeout_s - (time.monotonic() - run.t0), 1.0))
    finally:
        run.stop()
    got = run.missions()
    ended = status is not None and len(got) == missions and not any(m.get("errors") for m in got)
    if not ended:
        for fault in faults:
            fault.recovered = False
            fault.note = fault.note or "the faulted mission did not end with every base point merged"
    faults.append(corrupt_bag_fault(out / "faulted" / "mission.bag", work, root))
    figures = compare(out / "reference" / "places.db", out / "faulted" / "places.db")
    result = {
        "seed": seed,
        "scene": scene,
        "missions": missions,
        "injected": len(faults),
        "kinds": len({f.kind for f in faults}),
        "recovered": sum(bool(f.recovered) for f in faults),
        "lost_records": figures["lost_records"],
        "corrupted_records": figures["corrupted_records"],
        "faulted_missions_ended": ended,
        "records": {"reference": figures["reference"], "faulted": figures["faulted"]},
        "faults": [asdict(f) for f in faults],
        "wall_s": round(time.monotonic() - t_start, 1),
    }
    (out / "faults.json").write_text(json.dumps(result, indent=1) + "\n")
    return result
