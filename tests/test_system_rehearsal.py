"""System tests on the simulator: the robot's own launch file (spm explore_place.launch) rehearsed on the simulated
robot with a scripted operator (`./apes rehearse`, apes_eval rehearse.launch): the whole mission, a place_mission
node that dies in the middle of it and respawns, and a Ctrl-C that ends the launch and every node of it."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

from spm.database import PlaceDatabase

ROOT = Path(__file__).resolve().parents[1]
FAST = ["--head", "ideal", "--max-movements", "3", "--camera-width", "320"]  # the shortest mission that is one


def _processes() -> dict[int, tuple[int, str]]:
    """{pid: (parent pid, start time)} of every process (/proc/PID/stat; the start time tells a reused pid)."""
    table = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue  # gone meanwhile
        fields = stat[stat.rindex(")") + 2 :].split()  # after "pid (comm) ": state, ppid, ...; starttime is 22nd
        if fields[0] != "Z":
            table[int(entry.name)] = (int(fields[1]), fields[19])
    return table


def _descendants(pid: int) -> set[tuple[int, str]]:
    """(pid, start time) of every process under pid."""
    table = _processes()
    found, todo = set(), [pid]
    while todo:
        parent = todo.pop()
        for child, (ppid, start) in table.items():
            if ppid == parent and (child, start) not in found:
                found.add((child, start))
                todo.append(child)
    return found


def _alive(processes: set[tuple[int, str]]) -> set[tuple[int, str]]:
    table = _processes()
    return {(pid, start) for pid, start in processes if table.get(pid, (None, None))[1] == start}


def _kill(root: int, node: str) -> bool:
    """SIGKILL the node (its roslaunch name) among the processes under root, and no other; whether one was found."""
    pids = []
    for pid, _ in _descendants(root):
        try:
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if f"__name:={node}".encode() in argv:
            pids.append(pid)
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    return bool(pids)


def _wait_for(text: str, log: Path, proc: subprocess.Popen, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        if text in log.read_text(errors="replace"):
            return True
        time.sleep(0.1)
    return False


def _stored_mission(out: Path) -> tuple[dict, list[int]]:
    with PlaceDatabase(out / "places.db") as db:
        return db.mission("rehearsal"), db.merged_base_points("rehearsal")


def test_rehearse_runs_the_robot_launch_file_to_its_end_and_the_bag_replays_to_the_same_place(tmp_path):
    out = tmp_path / "rehearsal"
    proc = subprocess.run(
        [str(ROOT / "apes"), "rehearse", *FAST, "--record", "--out", str(out), "--timeout", "150"],
        capture_output=True,
        text=True,
        timeout=200,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["base_points"] == [0, 1] and result["base_points_merged"] == 2
    assert result["place_mission_starts"] == 1 and result["explored_without_go"] == 0
    assert result["explorations_started"] == [0, 1] and result["gos"] == [1]  # the robot stood at 0 at launch
    assert result["bag_replayable"] is True and result["place_nodes"] == result["replay_nodes"] > 0
    assert result["mission_status"] == "finished"
    assert result["rehearsal_wall_s"] > 0 and result["wall_s"] > 0  # both reported (times belong in benchmarks)
    summary = json.loads((out / "rehearsal.json").read_text())
    assert {k: result[k] for k in summary if k != "wall_s"} == {k: v for k, v in summary.items() if k != "wall_s"}
    mission, merged = _stored_mission(out)
    assert mission["status"] == "finished" and mission["base_points"] == [0, 1] and mission["arrived_at"] == 1
    assert merged == [0, 1]


def test_a_place_mission_node_killed_mid_mission_respawns_and_resumes_where_the_operator_sent_the_robot(tmp_path):
    """SIGKILL place_mission once base point 1's exploration has started: roslaunch respawns it, the new node finds
    the stored mission running at base point 1 (the operator's go was given) and explores it without a new go;
    base point 0, merged already, is not explored again."""
    out, log = tmp_path / "rehearsal", tmp_path / "rehearse.log"
    cmd = [str(ROOT / "apes"), "rehearse", *FAST, "--out", str(out), "--timeout", "150"]
    with log.open("w") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
        try:
            started = _wait_for("mission: base point 1: exploring", log, proc, timeout=150)
            killed = started and _kill(proc.pid, "place_mission")
            stdout, _ = proc.communicate(timeout=180)
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)  # ./apes stops its roslaunch as Ctrl-C does
                proc.wait(timeout=60)
    text = log.read_text(errors="replace")
    assert started and killed, text[-3000:]
    assert proc.returncode == 0, text[-3000:]
    assert "resuming the stored mission; base points merged already: [0]; going on with [1]" in text
    result = json.loads(stdout.strip().splitlines()[-1])
    print(f"respawn: {result}")
    assert result["base_points_merged"] == 2 and result["place_mission_starts"] == 2
    assert result["explored_without_go"] == 0 and result["gos"] == [1]
    assert result["explorations_started"].count(0) == 1  # base point 0 not explored again
    assert result["explorations_started"][:2] == [0, 1] and set(result["explorations_started"]) == {0, 1}
    mission, merged = _stored_mission(out)
    assert merged == [0, 1] and mission["status"] == "finished" and result["mission_status"] == "finished"


def test_ctrl_c_ends_the_rehearsal_launch_and_every_node_and_leaves_the_mission_running(tmp_path):
    """SIGINT to roslaunch while base point 0 is being explored: roslaunch and every process under it are gone
    within 20 s (a functional bound), and the stored mission is still running (a Ctrl-C is not its end: a relaunch
    resumes it)."""
    from apes_eval.replay import free_port

    out, log = tmp_path / "rehearsal", tmp_path / "roslaunch.log"
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}")
    cmd = ["roslaunch", "-p", str(port), "apes_eval", "rehearse.launch", f"out_dir:={out}", "head:=ideal"]
    cmd += ["max_movements:=3", "camera_width:=320"]
    with log.open("w") as output:
        proc = subprocess.Popen(cmd, stdout=output, stderr=subprocess.STDOUT, env=env)
        try:
            exploring = _wait_for("mission: base point 0: exploring", log, proc, timeout=120)
            assert exploring, log.read_text(errors="replace")[-3000:]
            children = _descendants(proc.pid)
            assert len(children) >= 8  # the master, rosout and the nodes
            t0 = time.monotonic()
            proc.send_signal(signal.SIGINT)
            while time.monotonic() - t0 < 20 and (proc.poll() is None or _alive(children)):
                time.sleep(0.1)
            ended_s = time.monotonic() - t0
            left = _alive(children)
            print(f"Ctrl-C: roslaunch and {len(children)} processes under it ended in {ended_s:.1f} s")
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    for pid, _ in _alive(children):  # what outlived the bound: not left behind for the next test
        os.kill(pid, signal.SIGKILL)
    assert proc.returncode is not None and not left, f"after {ended_s:.1f} s still up: roslaunch, {sorted(left)}"
    if (out / "rehearsal.json").exists():  # the operator, stopped, writes what it saw
        assert json.loads((out / "rehearsal.json").read_text())["base_points_merged"] < 2
    mission, merged = _stored_mission(out)
    assert mission["status"] == "running" and mission["base_points"] == [0, 1] and mission["arrived_at"] == 0
    assert 1 not in merged
