"""World bounding boxes of what pybullet draws, for models loaded from files.

pybullet's getAABB bounds collision shapes, which can differ wildly from what is rendered (pybullet_data's
table.urdf collides only with its top), so ground truth and floor placement use the visual geometry instead.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np
import pybullet as p

_CUBE = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)


@functools.lru_cache(maxsize=256)
def mesh_vertices(path: str) -> np.ndarray | None:
    """Vertices (n, 3) of an OBJ or STL (ASCII or binary) file; None for formats not read here."""
    suffix = Path(path).suffix.lower()
    try:
        data = Path(path).read_bytes()
    except OSError:
        return None
    if suffix == ".obj":
        rows = [line.split()[1:4] for line in data.decode(errors="replace").splitlines() if line.startswith("v ")]
        return np.array(rows, dtype=float) if rows else None
    if suffix == ".stl":
        if data[:5].lower() == b"solid" and b"facet" in data[:1000]:
            rows = re.findall(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)", data)
            return np.array(rows, dtype=float) if rows else None
        count = int(np.frombuffer(data[80:84], dtype="<u4")[0])
        record = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        tris = np.frombuffer(data[84 : 84 + record.itemsize * count], dtype=record)
        return tris["v"].reshape(-1, 3).astype(float) if count else None
    return None


def _link_frame(client: int, body: int, link: int):
    """World pose of a link's own (URDF) frame; for the base pybullet reports the inertial frame instead."""
    if link >= 0:
        return p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)[4:6]
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
    inertial_pos, inertial_orn = p.getDynamicsInfo(body, -1, physicsClientId=client)[3:5]
    inv_pos, inv_orn = p.invertTransform(inertial_pos, inertial_orn)
    return p.multiplyTransforms(pos, orn, inv_pos, inv_orn)


def visual_aabb(client: int, body: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(min xyz, max xyz) of a body's visual shapes in the world; a shape whose mesh cannot be read counts with
    its link's collision bounds. None when the body draws nothing."""
    points = []
    for _, link, geom, dims, mesh_file, local_pos, local_orn, *_ in p.getVisualShapeData(body, physicsClientId=client):
        if geom == p.GEOM_BOX:
            local = _CUBE * np.asarray(dims) / 2.0
        elif geom == p.GEOM_SPHERE:
            local = _CUBE * dims[0]
        elif geom in (p.GEOM_CYLINDER, p.GEOM_CAPSULE):
            length, radius = dims[0], dims[1]
            half_z = length / 2.0 + (radius if geom == p.GEOM_CAPSULE else 0.0)
            local = _CUBE * (radius, radius, half_z)
        elif geom == p.GEOM_MESH:
            verts = mesh_vertices(mesh_file.decode() if isinstance(mesh_file, bytes) else mesh_file)
            local = None if verts is None else verts * np.asarray(dims)
        else:
            local = None
        if local is None:
            lo, hi = p.getAABB(body, link, physicsClientId=client)
            points.append(np.array([lo, hi]))
            continue
        frame_pos, frame_orn = _link_frame(client, body, link)
        pos, orn = p.multiplyTransforms(frame_pos, frame_orn, local_pos, local_orn)
        rot = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        points.append(local @ rot.T + np.asarray(pos))
    if not points:
        return None
    pts = np.concatenate(points)
    return pts.min(axis=0), pts.max(axis=0)
