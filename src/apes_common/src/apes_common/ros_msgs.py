"""Message helpers every node shares: Image and CameraInfo from arrays and cameras, head angles of a JointState.

Message classes only (sensor_msgs), no rospy: the functions run in tests without a master.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from sensor_msgs.msg import CameraInfo, Image

from apes_common.geometry import PinholeCamera
from apes_common.image_conversion import numpy_to_image

HEAD_JOINTS = ("head_pan_joint", "head_tilt_joint")  # apes_head/urdf/apes.urdf


def image_msg(array: np.ndarray, encoding: str, stamp=None, frame_id: str = "") -> Image:
    """A sensor_msgs/Image of array (see image_conversion.numpy_to_image) with that stamp and frame."""
    msg = Image(**dataclasses.asdict(numpy_to_image(array, encoding)))
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def camera_info_msg(camera: PinholeCamera, stamp=None, frame_id: str = "") -> CameraInfo:
    """The CameraInfo of a rectified pinhole camera without distortion (plumb_bob, D = 0, R = I, P = [K | 0])."""
    info = CameraInfo(
        width=camera.width,
        height=camera.height,
        distortion_model="plumb_bob",
        D=[0.0] * 5,
        K=camera.k,
        R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P=[camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
    )
    if stamp is not None:
        info.header.stamp = stamp
    info.header.frame_id = frame_id
    return info


def head_joints(msg, finite: bool = True) -> tuple[float, float] | None:
    """(pan, tilt) rad of a JointState's head joints; None when it lacks either joint or carries no positions
    (another part's joint states, efforts only). ValueError (one line) for a position list of another length than
    the names, or, with finite, a non-finite angle."""
    names, positions = list(msg.name), list(msg.position)
    if not positions or not all(j in names for j in HEAD_JOINTS):
        return None
    if len(positions) != len(names):
        raise ValueError(f"joint state with {len(names)} names and {len(positions)} positions")
    pan, tilt = (float(positions[names.index(j)]) for j in HEAD_JOINTS)
    if finite and not (math.isfinite(pan) and math.isfinite(tilt)):
        raise ValueError(f"non-finite head joint state (pan {pan}, tilt {tilt})")
    return pan, tilt


def head_angles(msg) -> tuple[float, float] | None:
    """(pan, tilt) rad of a JointState that carries both head joints with finite positions, else None (another
    part's joint states, a position list that does not fit the names, NaN)."""
    try:
        return head_joints(msg)
    except ValueError:
        return None
