"""The simulated robot's description: the APES URDF with its head at the scene's height (scene head.height_m), so
that tf puts the head where the simulated camera renders from. The robot's own URDF stays the robot's."""

from __future__ import annotations

import xml.etree.ElementTree as ET

FLOOR_LINK = "base_footprint"
HEAD_LINK = "head_tilt_link"  # the pan and tilt axes: the centre of every viewing direction
MAST_JOINT = "head_pan_joint"  # the top of the mast: the joint that moves when the head sits higher or lower
MAST_LINK = "mast_link"


class DescriptionError(ValueError):
    """A URDF this module cannot put the head of at a height."""


def _xyz(element) -> list[float]:
    origin = element.find("origin")
    if origin is None:
        return [0.0, 0.0, 0.0]
    return [float(v) for v in origin.get("xyz", "0 0 0").split()]


def head_height_m(root: ET.Element, floor: str = FLOOR_LINK, head: str = HEAD_LINK) -> float:
    """The head link's origin above the floor link along the chain of joints (their origins' z: the joints between
    them turn about z or about horizontal axes through their origins, so no rotation lifts the head)."""
    parent_of = {j.find("child").get("link"): j for j in root.iter("joint")}
    z, link = 0.0, head
    while link != floor:
        joint = parent_of.get(link)
        if joint is None:
            raise DescriptionError(f"no chain of joints from {floor} to {head}")
        z += _xyz(joint)[2]
        link = joint.find("parent").get("link")
    return z


def with_head_height(urdf: str, height_m: float) -> str:
    """urdf with the mast's top joint (MAST_JOINT) raised or lowered so that the head stands height_m above the
    floor, the mast's drawn box lengthened to match; raises DescriptionError."""
    if not height_m > 0:
        raise DescriptionError(f"head height must be positive, got {height_m}")
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as err:
        raise DescriptionError(f"not a URDF: {err}") from None
    joints = {j.get("name"): j for j in root.iter("joint")}
    if MAST_JOINT not in joints:
        raise DescriptionError(f"no joint {MAST_JOINT}")
    delta = height_m - head_height_m(root)
    joint = joints[MAST_JOINT]
    xyz = _xyz(joint)
    if xyz[2] + delta <= 0:
        raise DescriptionError(f"a head {height_m:g} m above the floor is below the mast's foot")
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin", rpy="0 0 0")
    origin.set("xyz", f"{xyz[0]:g} {xyz[1]:g} {xyz[2] + delta:g}")
    for link in root.iter("link"):
        if link.get("name") != MAST_LINK:
            continue
        for visual in link.iter("visual"):
            box = visual.find("geometry/box")
            if box is None:
                continue
            size = [float(v) for v in box.get("size").split()]
            size[2] = max(size[2] + delta, 0.01)
            box.set("size", " ".join(f"{v:g}" for v in size))
            vo = visual.find("origin")
            if vo is not None:
                v = _xyz(visual)
                vo.set("xyz", f"{v[0]:g} {v[1]:g} {size[2] / 2:g}")
    return ET.tostring(root, encoding="unicode")
