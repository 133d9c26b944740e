"""The APES URDF: joints, limits, frames, and its kinematics agree with the shared viewing-direction geometry."""

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from apes_common.geometry import PinholeCamera, pixels_to_directions

URDF = Path(__file__).resolve().parents[1] / "urdf" / "apes.urdf"
ROOT = ET.parse(URDF).getroot()
JOINTS = {j.get("name"): j for j in ROOT.findall("joint")}


def _origin(joint):
    o = joint.find("origin")
    xyz = [float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    rpy = [float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
    t = np.eye(4)
    t[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # URDF rpy: fixed-axis roll, pitch, yaw
    t[:3, 3] = xyz
    return t


def _chain_transform(child_link, positions):
    """base_link -> child_link at the given joint positions, walking the URDF tree upward."""
    by_child = {j.find("child").get("link"): j for j in JOINTS.values()}
    t = np.eye(4)
    link = child_link
    while link != "base_link":
        j = by_child[link]
        local = _origin(j)
        if j.get("type") == "revolute":
            axis = [float(x) for x in j.find("axis").get("xyz").split()]
            rot = np.eye(4)
            rot[:3, :3] = Rotation.from_rotvec(np.array(axis) * positions[j.get("name")]).as_matrix()
            local = local @ rot
        t = local @ t
        link = j.find("parent").get("link")
    return t


def test_links_of_the_design_exist():
    links = {link.get("name") for link in ROOT.findall("link")}
    assert {"base_link", "head_pan_link", "head_tilt_link", "camera_link", "camera_optical_frame"} <= links


@pytest.mark.parametrize("name", ["head_pan_joint", "head_tilt_joint"])
def test_head_joints_are_revolute_with_limits_of_90_degrees(name):
    j = JOINTS[name]
    assert j.get("type") == "revolute"
    limit = j.find("limit")
    assert math.degrees(float(limit.get("lower"))) == pytest.approx(-90.0, abs=1e-5)
    assert math.degrees(float(limit.get("upper"))) == pytest.approx(90.0, abs=1e-5)


def test_chain_order_base_pan_tilt_camera_optical():
    parent = {j.find("child").get("link"): j.find("parent").get("link") for j in JOINTS.values()}
    chain, link = [], "camera_optical_frame"
    while link in parent:
        chain.append(link)
        link = parent[link]
    assert chain[:4] == ["camera_optical_frame", "camera_link", "head_tilt_link", "head_pan_link"]
    assert "base_link" in parent.values()


@pytest.mark.parametrize("pan_deg,tilt_deg", [(0, 0), (30, 0), (0, 20), (-45, -30), (80, 60)])
def test_optical_axis_of_the_urdf_points_where_geometry_says(pan_deg, tilt_deg):
    pos = {"head_pan_joint": math.radians(pan_deg), "head_tilt_joint": math.radians(tilt_deg)}
    t = _chain_transform("camera_optical_frame", pos)
    cam = PinholeCamera.xtion()
    # Optical z (forward) and x (right) axes in the base frame vs. the pixel geometry.
    for du, dv in [(0, 0), (200, 0), (0, -150)]:
        ray = np.array([du / cam.fx, dv / cam.fy, 1.0])
        v = t[:3, :3] @ ray
        pan, tilt = pixels_to_directions(cam, cam.cx + du, cam.cy + dv, pos["head_pan_joint"], pos["head_tilt_joint"])
        assert math.atan2(v[1], v[0]) == pytest.approx(float(pan), abs=1e-9)
        assert math.atan2(v[2], math.hypot(v[0], v[1])) == pytest.approx(float(tilt), abs=1e-9)
