"""System test on the simulator: `./apes demo` runs the whole mission (sim camera, head, discovery, exploration,
recognition, the place model) through roslaunch and writes its outputs."""

import json
import math
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from browser import broken_images

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("mission") / "demo"
    proc = subprocess.run(
        [
            str(ROOT / "apes"),
            "demo",
            "--head",
            "ideal",
            "--max-movements",
            "3",
            "--base-points",
            "[0, 1]",
            "--camera-width",
            "320",
            "--out",
            str(out),
            "--timeout",
            "240",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, json.loads(proc.stdout.strip().splitlines()[-1]), proc.stdout + proc.stderr


def test_demo_explores_two_base_points_and_writes_the_panorama_and_fixations(demo):
    out, summary, _ = demo
    assert summary["scene"] == "lab" and summary["movements"] == 3
    # Both base points, in order; the un-suffixed files are the first's.
    assert [b["base_point"] for b in summary["base_points"]] == [0, 1]
    assert all(b["movements"] == 3 for b in summary["base_points"])
    second = json.loads((out / "fixations_b1.json").read_text())
    assert second["base_point"] == 1 and len(second["fixations_deg"]) == 3
    assert summary == json.loads((out / "summary.json").read_text())
    fixations = json.loads((out / "fixations.json").read_text())["fixations_deg"]
    assert len(fixations) == 3
    assert all(-90 <= p <= 90 and -60 <= t <= 60 for p, t in fixations)
    # Consecutive fixations are distinct places (inhibition of return): at least a few degrees apart.
    for (p0, t0), (p1, t1) in zip(fixations, fixations[1:], strict=False):
        assert math.hypot(p1 - p0, t1 - t0) > 2.0
    # Every fixation was labelled by the recogniser, with the classes of the shipped model.
    labels = json.loads((out / "fixations.json").read_text())["labels"]
    assert sorted(f["fixation"] for f in labels) == [0, 1, 2]
    assert all(b["labelled_fixations"] == 3 for b in summary["base_points"])
    assert sum(summary["base_points"][0]["labels"].values()) == sum(len(f["candidates"]) for f in labels) > 0
    assert summary["path_ratio"] >= 1.0 - 1e-9
    assert 0.0 < summary["objects_found"] <= 1.0
    pano = cv2.imread(str(out / "panorama.png"))
    figure = cv2.imread(str(out / "panorama_scanpath.png"))
    assert pano is not None and figure is not None and pano.shape == figure.shape
    # The view of every fixation was stitched: the panorama has content at each fixated direction (0.25 deg/px over
    # the field of +-90 x +-60 deg plus half the 58 x 45 deg field of view).
    for p, t in fixations:
        x, y = round((119.0 - p) / 0.25 - 0.5), round((82.5 - t) / 0.25 - 0.5)
        assert pano[y, x].sum() > 0, (p, t)
    assert (pano.sum(axis=2) > 0).mean() > 0.1
    assert np.abs(figure.astype(int) - pano.astype(int)).sum() > 0  # the paths are drawn over it
    # The place model: both base points merged into the place of the scene, stored, exported and drawn. The .db
    # file alone holds it (a copy without the -wal beside it, as users copy it): the spm node closed it.
    import shutil
    import sqlite3

    from spm.database import PlaceDatabase

    copy = out.parent / "copied.db"
    shutil.copyfile(out / "places.db", copy)
    conn = sqlite3.connect(f"file:{copy}?mode=ro", uri=True)
    assert conn.execute("SELECT name FROM places").fetchall() == [("lab",)]
    conn.close()
    assert not any(name.endswith(("-wal", "-shm")) for name in summary["outputs"])

    with PlaceDatabase(out / "places.db") as db:
        (place,) = [p for p in db.places() if p["name"] == "lab"]
        assert place["scene_models"] == 2
        stored = db.load("lab")
    exported = json.loads((out / "spm.json").read_text())
    assert exported["place"] == "lab" and len(exported["nodes"]) == len(stored) == summary["spm"]["nodes"]
    assert sorted(summary["spm"]["labels"]) == sorted({str(x) for x in stored.labels})
    drawn = cv2.imread(str(out / "spm_panorama.png"))
    assert drawn is not None and drawn.shape == pano.shape
    # Its figures against ground truth, live: the scorer rebuilt the spm node's model from the same labels.
    live = summary["spm_figures"]
    assert live["nodes"] == summary["spm"]["nodes"] and live["fixations_without_instances"] == 0
    assert [b["base_point"] for b in live["base_points"]] == [0, 1]
    # The bag: the same figures offline, with no master (rosbags), and the mission's own description.
    proc = subprocess.run(
        [str(ROOT / "apes"), "eval", "spm", "--bag", str(out / "mission.bag")],
        capture_output=True,
        text=True,
        timeout=120,
        env={k: v for k, v in __import__("os").environ.items() if k != "ROS_MASTER_URI"},
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    offline = json.loads(proc.stdout.strip().splitlines()[-1])
    assert offline["scene"] == "lab" and offline["labelled_fixations"] == 6
    for key in ("label_accuracy", "duplicate_rate", "match_precision", "coverage", "nodes", "untracked_nodes"):
        assert offline[key] == live[key], key
    for what in ("exploration", "recognition"):  # the other evaluations read the bag too
        proc = subprocess.run(
            [str(ROOT / "apes"), "eval", what, "--bag", str(out / "mission.bag")],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        got = json.loads(proc.stdout.strip().splitlines()[-1])
        if what == "exploration":  # the mission report's own figures, from the bag
            keys = ("base_point", "movements", "second_looks", "path_ratio", "objects_found", "objects")
            assert [{k: b[k] for k in keys} for b in got["base_points"]] == [
                {k: b[k] for k in keys} for b in summary["base_points"]
            ]
        else:
            labelled = sum(sum(b["labels"].values()) for b in summary["base_points"])
            assert got["candidates"] == labelled and 0.0 <= got["mean_precision"] <= 1.0
    page = (out / "report.html").read_text()
    assert "spm_panorama.png" in page and "panorama_scanpath_b1.png" in page and "apf_b1.png" in page
    images, broken = broken_images(out / "report.html")  # opened in headless Chromium: every figure loads
    assert images >= 5 and broken == []
    disc = summary["spm_figures"]["discovery"]  # Table 2.1 at the explored fixations
    assert 0 < disc["frames"] <= sum(b["movements"] for b in summary["base_points"]) and disc["recall"] > 0.5
    assert "Table 2.1" in page
    for b in summary["base_points"]:  # the time of each stage, in the summary and on the page
        assert set(b["times_s"]) == {"move", "explore", "label", "merge"} and all(t >= 0 for t in b["times_s"].values())
        assert b["times_s"]["explore"] > 0
    assert "explore, s" in page
    # The report again, from the bag alone: the same figures, and the panoramas stitched from the recorded frames.
    again = out.parent / "from_bag"
    proc = subprocess.run(
        [str(ROOT / "apes"), "report", "--bag", str(out / "mission.bag"), "--out", str(again)],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    rebuilt = json.loads((again / "summary.json").read_text())
    keys = ("base_point", "movements", "path_ratio", "objects_found", "labelled_fixations")
    assert [{k: b[k] for k in keys} for b in rebuilt["base_points"]] == [
        {k: b[k] for k in keys} for b in summary["base_points"]
    ]
    assert rebuilt["spm"]["nodes"] == summary["spm"]["nodes"]
    assert rebuilt["spm_figures"]["label_accuracy"] == live["label_accuracy"]
    for name in ("report.html", "spm_panorama.png", "panorama_scanpath_b0.png", "panorama_scanpath_b1.png"):
        assert (again / name).is_file(), name
    assert rebuilt["spm_figures"]["discovery"] == disc
    assert broken_images(again / "report.html")[1] == []
    stitched = cv2.imread(str(again / "panorama_b0.png"))
    assert stitched is not None and (stitched.sum(axis=2) > 0).mean() > 0.1


@pytest.mark.parametrize(
    "given, error",
    [
        ("[7]", "--base-points 7: lab has base points 0..1, not 7"),
        ("[0, 99]", "--base-points 0, 99: lab has base points 0..1, not 99"),
    ],
)
def test_a_base_point_the_scene_lacks_is_a_one_line_error_before_anything_starts(tmp_path, given, error):
    out = tmp_path / "demo"
    proc = subprocess.run(
        [str(ROOT / "apes"), "demo", "--head", "ideal", "--base-points", given, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 2 and proc.stdout.strip() == ""
    assert proc.stderr.strip().splitlines() == [f"apes demo: error: {error}"]
    assert not out.exists() and "roslaunch" not in proc.stderr  # nothing launched, nothing written


def test_a_mission_that_ends_normally_ends_quietly(demo):
    # no red line of roslaunch's, no traceback, no lost serial link at the end: the mission ended the launch
    _, _, output = demo
    for alarm in ("has died", "Traceback", "reconnecting"):
        assert alarm not in output, output[output.find(alarm) - 500 : output.find(alarm) + 500]


def test_replay_of_the_bag_rebuilds_the_same_place_model(demo, tmp_path):
    """replay.launch: the recorded fixations through a fresh recogniser and spm node in simulated time give the
    mission's place model again (the same labels, so the same model)."""
    from apes_eval.replay import replay_bag

    out, summary, _ = demo
    stored, log = replay_bag(out / "mission.bag", tmp_path / "replay", merges=2)
    assert stored is not None, "the replay did not merge both base points: " + log.read_text()[-2000:]
    assert len(stored) == summary["spm"]["nodes"]
    assert sorted({str(x) for x in stored.labels}) == sorted(summary["spm"]["labels"])


def _kill(root: int, node: str) -> bool:
    """SIGKILL the node's process (its roslaunch name) among the processes under root, and no other (another launch
    on this machine keeps its nodes); whether one was found."""
    import os
    import signal

    from apes_eval.soak import descendants, process_name

    pids = [pid for pid in descendants(root) if process_name(pid) == node]
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    return bool(pids)


def test_nodes_killed_in_the_middle_of_a_mission_respawn_and_the_mission_goes_on(tmp_path):
    """The spm node dies (SIGKILL) once base point 0 is merged, and the exploration node in the middle of base point
    1's exploration: roslaunch respawns both, the mission restarts the exploration, base point 1 is merged into the
    mission's place, and base point 0's merge is still there."""
    import time

    from spm.database import DatabaseError, PlaceDatabase

    out = tmp_path / "demo"
    cmd = [str(ROOT / "apes"), "demo", "--head", "ideal", "--max-movements", "3", "--base-points", "[0, 1]"]
    cmd += ["--camera-width", "320", "--no-record", "--out", str(out), "--timeout", "240"]
    log = (tmp_path / "demo.log").open("w")
    demo = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log, text=True)
    killed: set[str] = set()
    deadline = time.time() + 200
    while demo.poll() is None and time.time() < deadline and len(killed) < 2:
        time.sleep(0.2)
        progress = (tmp_path / "demo.log").read_text()
        if "spm" not in killed:
            try:
                with PlaceDatabase(out / "places.db") as db:
                    merged = {p["name"]: p["scene_models"] for p in db.places()}
            except (DatabaseError, FileNotFoundError):
                continue
            if merged.get("lab") == 1 and _kill(demo.pid, "spm"):
                killed.add("spm")
        elif "base point 1: movement 1 " in progress and _kill(demo.pid, "exploration"):  # base point 1 half explored
            killed.add("exploration")
    stdout, _ = demo.communicate(timeout=240)
    log.close()
    assert killed == {"spm", "exploration"}, f"killed only {sorted(killed)}"
    assert demo.returncode == 0
    # the respawned exploration node started base point 1 again: on the latched start command, the mission's restart
    # or both (when both reach it, the second start begins the same base point afresh a moment later)
    assert (tmp_path / "demo.log").read_text().count("exploration: start at base point 1") >= 2
    summary = json.loads(stdout.strip().splitlines()[-1])
    with PlaceDatabase(out / "places.db") as db:
        (lab,) = [p for p in db.places() if p["name"] == "lab"]
    assert lab["scene_models"] == 2  # base point 0's merge kept, base point 1 merged after the respawns
    assert summary["spm"]["nodes"] == lab["nodes"]
    assert [b["base_point"] for b in summary["base_points"]] == [0, 1] and summary["base_points"][1]["movements"] > 0
