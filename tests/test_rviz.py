"""rviz with the shipped configuration (apes_head rviz/apes.rviz, fixed frame `place`) under Xvfb: during a short
simulated mission (`./apes demo --gui`), the rehearsal of the robot's own launch file (rehearse.launch rviz:=true)
and the replay of its bag (replay.launch rviz:=true), the screenshot is not blank and shows the place model's
markers in their labels' colours (spm.display.label_rgba)."""

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np

from apes_common.processes import interrupt
from spm.display import EXPLORATION_RGBAS, hue_deg, label_rgba

# the exploration's marker colours: a label of a hue near one of these would not tell the place model apart
OTHER_HUES = [hue_deg(c) for c in EXPLORATION_RGBAS]

ROOT = Path(__file__).resolve().parents[1]


def free_display() -> int:
    for n in range(90, 140):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists():
            return n
    raise RuntimeError("no free X display number")


def hue_mask(img_bgr: np.ndarray, rgba, tol_deg: float = 6.0) -> np.ndarray:
    """Saturated, not dark pixels whose hue is within tol of the colour's (rviz shades the spheres)."""
    hsv = cv2.cvtColor(img_bgr, cv2.COLOR_BGR2HSV).astype(float)
    h = hue_deg(rgba) / 2.0  # OpenCV hue: 0..180
    dh = np.abs(hsv[..., 0] - h)
    dh = np.minimum(dh, 180.0 - dh)
    return (dh <= tol_deg / 2.0) & (hsv[..., 1] > 120) & (hsv[..., 2] > 60)


def test_rviz_shows_the_place_model_during_a_mission(tmp_path):
    for tool in ("Xvfb", "rviz", "import"):
        assert shutil.which(tool), f"{tool} is not installed (tools/apt-packages.txt: rviz xvfb imagemagick)"
    n = free_display()
    xvfb = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
    env = dict(os.environ, DISPLAY=f":{n}")
    out = tmp_path / "demo"
    shots = []
    try:
        time.sleep(1.0)
        demo = subprocess.Popen(
            [str(ROOT / "apes"), "demo", "--gui", "--head", "ideal", "--max-movements", "3"]
            + ["--base-points", "[0, 1]", "--camera-width", "320", "--no-record", "--out", str(out)]
            # --hold: rviz stays up 15 s after the mission, so a slow first start still draws the final place model
            + ["--timeout", "240", "--hold", "15"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        deadline = time.time() + 300
        while demo.poll() is None and time.time() < deadline:
            time.sleep(1.5)
            shot = tmp_path / f"shot_{len(shots):03d}.png"
            subprocess.run(["import", "-display", f":{n}", "-window", "root", str(shot)], env=env, timeout=20)
            if shot.is_file():
                shots.append(shot)
        stdout, _ = demo.communicate(timeout=60)
        assert demo.returncode == 0, "the mission failed"
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)
    summary = json.loads(stdout.strip().splitlines()[-1])

    def apart(a, b):
        return min(abs(a - b), 360.0 - abs(a - b))

    labels = [
        lab
        for lab in summary["spm"]["labels"]
        if lab != "unknown" and all(apart(hue_deg(label_rgba(lab)), h) > 12.0 for h in OTHER_HUES)
    ]
    assert len(labels) >= 2, f"too few place-model labels of a distinctive colour: {summary['spm']['labels']}"
    images = [cv2.imread(str(s)) for s in shots]
    images = [im for im in images if im is not None]
    assert images, "no screenshot"
    # not blank: rviz drew its panels and the 3-D view
    assert max(float(im.std()) for im in images) > 10.0
    # the markers of the place model in their labels' colours: in some screenshot, at least two of its labels'
    # colours (none near an exploration marker's) each cover a sphere's worth of pixels
    shown = max(sum(int(hue_mask(im, label_rgba(lab)).sum()) >= 15 for lab in labels) for im in images)
    assert shown >= 2, (shown, labels)


def distinctive(labels) -> list[str]:
    """The labels whose colour no exploration marker's is near (so a pixel of it is the place model's)."""

    def apart(a, b):
        return min(abs(a - b), 360.0 - abs(a - b))

    return [
        lab for lab in labels if lab != "unknown" and all(apart(hue_deg(label_rgba(lab)), h) > 12.0 for h in OTHER_HUES)
    ]


def screenshots_while(cmd, env, tmp_path, name, timeout_s=240.0):
    """Run cmd (a launch with rviz) and take a screenshot of the display every 1.5 s until it ends; returns the
    images and its exit status."""
    log = (tmp_path / f"{name}.log").open("w")
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
    shots = []
    deadline = time.time() + timeout_s
    while proc.poll() is None and time.time() < deadline:
        time.sleep(1.5)
        shot = tmp_path / f"{name}_{len(shots):03d}.png"
        subprocess.run(["import", "-display", env["DISPLAY"], "-window", "root", str(shot)], env=env, timeout=20)
        if shot.is_file():
            shots.append(shot)
    interrupt(proc, timeout_s=30.0)
    log.close()
    images = [im for im in (cv2.imread(str(s)) for s in shots) if im is not None]
    return images, proc.returncode


def test_rviz_shows_the_place_model_in_the_rehearsal_and_its_replay(tmp_path):
    from apes_eval.replay import free_port
    from spm.database import PlaceDatabase

    n = free_display()
    xvfb = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
    out = tmp_path / "rehearsal"
    try:
        time.sleep(1.0)
        port = free_port()
        env = dict(os.environ, DISPLAY=f":{n}", ROS_MASTER_URI=f"http://localhost:{port}")
        rehearse = ["roslaunch", "-p", str(port), "apes_eval", "rehearse.launch", "rviz:=true", "head:=ideal"]
        rehearse += ["max_movements:=3", "camera_width:=320", "record:=true", f"out_dir:={out}", "settle_s:=12"]
        live, status = screenshots_while(rehearse, env, tmp_path, "rehearsal")
        assert status == 0 and (out / "mission.bag").is_file(), (tmp_path / "rehearsal.log").read_text()[-2000:]
        with PlaceDatabase(out / "places.db") as db:
            rehearsed = [str(x) for x in db.load("rehearsal").labels]
        port = free_port()
        env["ROS_MASTER_URI"] = f"http://localhost:{port}"
        replay = ["roslaunch", "-p", str(port), "apes_eval", "replay.launch", f"bag:={out / 'mission.bag'}"]
        replay += ["rviz:=true", f"out_dir:={tmp_path / 'replay'}"]
        replayed, _ = screenshots_while(replay, env, tmp_path, "replay", timeout_s=60.0)  # stopped by SIGINT
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)
    labels = distinctive(rehearsed)
    assert labels, f"no place-model label of a distinctive colour: {rehearsed}"
    for name, images in (("rehearsal", live), ("replay", replayed)):
        assert images and max(float(im.std()) for im in images) > 10.0, f"{name}: blank"
        shown = max(sum(int(hue_mask(im, label_rgba(lab)).sum()) >= 15 for lab in labels) for im in images)
        assert shown >= min(2, len(labels)), (name, shown, labels)
