"""The simulated robot's description follows the scene's head height (apes_sim.description, scene_description)."""

import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from apes_sim.description import DescriptionError, head_height_m, with_head_height

ROOT = Path(__file__).resolve().parents[3]
URDF = (ROOT / "src/apes_head/urdf/apes.urdf").read_text()
NODE = ROOT / "src/apes_sim/scripts/scene_description"


def _head_in_floor(urdf: str, pan: float, tilt: float) -> np.ndarray:
    """head_tilt_link's origin in base_footprint by composing every joint's transform (rpy and axis rotations), an
    independent forward kinematics of the whole chain."""
    root = ET.fromstring(urdf)
    parent_of = {j.find("child").get("link"): j for j in root.iter("joint")}
    chain, link = [], "head_tilt_link"
    while link != "base_footprint":
        chain.append(parent_of[link])
        link = parent_of[link].find("parent").get("link")
    t = np.eye(4)
    for joint in reversed(chain):
        origin = joint.find("origin")
        xyz = [float(v) for v in origin.get("xyz").split()]
        assert [float(v) for v in origin.get("rpy", "0 0 0").split()] == [0.0, 0.0, 0.0]
        step = np.eye(4)
        step[:3, 3] = xyz
        angle = {"head_pan_joint": pan, "head_tilt_joint": tilt}.get(joint.get("name"), 0.0)
        if angle:
            axis = np.array([float(v) for v in joint.find("axis").get("xyz").split()])
            k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            step[:3, :3] = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
        t = t @ step
    return t[:3, 3]


def test_the_robots_urdf_puts_the_head_0_6_m_above_the_floor():
    assert head_height_m(ET.fromstring(URDF)) == pytest.approx(0.0102 + 0.0398 + 0.5 + 0.05)
    assert _head_in_floor(URDF, 0.0, 0.0)[2] == pytest.approx(0.6)


@pytest.mark.parametrize("height", [0.35, 0.9, 1.0, 1.6])
@pytest.mark.parametrize("pan,tilt", [(0.0, 0.0), (1.2, -0.8), (-1.5, 1.0)])
def test_the_head_stands_at_the_asked_height_whatever_its_angles(height, pan, tilt):
    urdf = with_head_height(URDF, height)
    assert _head_in_floor(urdf, pan, tilt)[2] == pytest.approx(height)
    mast = [link for link in ET.fromstring(urdf).iter("link") if link.get("name") == "mast_link"][0]
    box = [float(v) for v in mast.find("visual/geometry/box").get("size").split()]
    assert box[2] == pytest.approx(0.5 + height - 0.6)  # the drawn mast reaches the head


def test_a_head_below_the_mast_foot_or_a_bad_urdf_is_refused():
    with pytest.raises(DescriptionError, match="below the mast"):
        with_head_height(URDF, 0.05)
    with pytest.raises(DescriptionError, match="positive"):
        with_head_height(URDF, float("nan"))
    with pytest.raises(DescriptionError, match="not a URDF"):
        with_head_height("<robot", 1.0)
    with pytest.raises(DescriptionError, match="no joint head_pan_joint"):
        with_head_height('<robot name="r"><link name="a"/></robot>', 1.0)


def test_scene_description_prints_the_scenes_robot_and_names_a_bad_scene(tmp_path):
    scene = ROOT / "src/apes_sim/scenes/lounge.yaml"
    out = subprocess.run(
        [sys.executable, str(NODE), str(ROOT / "src/apes_head/urdf/apes.urdf"), str(scene)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert _head_in_floor(out, 0.3, 0.2)[2] == pytest.approx(1.0)  # lounge.yaml: head height_m 1.0
    bad = subprocess.run(
        [sys.executable, str(NODE), str(ROOT / "src/apes_head/urdf/apes.urdf"), str(tmp_path / "x.yaml")],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 1 and bad.stdout == ""
    assert bad.stderr.startswith("scene_description: ") and len(bad.stderr.strip().splitlines()) == 1
