"""Scene graphs <-> spm messages, and the SPM as markers on the sphere around the head. Message classes only, no
rospy: the node calls these at its edge.

Markers (namespace: what): ``nodes``: one SPHERE per node where the object is (the head centre plus its range along
its direction; marker_radius where the range is unknown), coloured by label (:func:`label_rgba`, a stable colour per
label); ``labels``: one TEXT_VIEW_FACING per node, "label xN" just above its sphere; ``edges``: one LINE_LIST of all
edges (absent when the graph has none). The array starts with a DELETEALL so a smaller SPM leaves no stale markers.
The SPM is drawn in the place frame, a base point's SSM in base_link; :func:`match_markers` draws a merge's matches
(thesis Fig. 3.7): the SSM registered into the place frame, and a line from each of its matched nodes to its SPM node.
"""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
from geometry_msgs.msg import Point, Pose2D, Quaternion, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from apes_common.geometry import direction_to_vector
from spm.display import label_rgba
from spm.graph import SceneGraph
from spm.msg import MergeMatches, SceneEdge, SceneNode
from spm.msg import SceneGraph as SceneGraphMsg
from spm.query import vote_shares
from spm.registration import base_pose

EDGE_RGBA = (0.9, 0.9, 0.9, 0.8)
TEXT_RGBA = (1.0, 1.0, 1.0, 1.0)


def graph_to_msg(graph: SceneGraph, place: str, kind: int, base_point: int, frame_id: str, stamp) -> SceneGraphMsg:
    """The graph as a spm/SceneGraph message; label_probability is each node's vote share of its label."""
    msg = SceneGraphMsg(place=place, kind=kind, base_point=int(base_point))
    msg.header.frame_id, msg.header.stamp = frame_id, stamp
    shares = vote_shares(graph)
    for k in range(len(graph)):
        msg.nodes.append(
            SceneNode(
                id=k,
                label=str(graph.labels[k]),
                label_probability=float(shares[k]),
                pan=float(graph.directions[k, 0]),
                tilt=float(graph.directions[k, 1]),
                observations=int(graph.counts[k]),
                range=float(graph.ranges[k]),
            )
        )
    d = graph.directions
    for i, j in sorted(graph.edges):
        # great-circle distance from the unit vectors (the same value spm.graph's edge rule measured)
        dot = float(np.clip(direction_to_vector(d[i, 0], d[i, 1]) @ direction_to_vector(d[j, 0], d[j, 1]), -1, 1))
        msg.edges.append(SceneEdge(source=i, target=j, angular_distance=float(np.arccos(dot))))
    return msg


def graph_from_msg(msg: SceneGraphMsg) -> SceneGraph:
    """A SceneGraph from a message (no features; each node's votes: its observations for its label). ValueError (one
    line) for a node whose direction is not finite or off the viewing sphere, or an edge naming no node."""
    n = len(msg.nodes)
    for k, x in enumerate(msg.nodes):  # SceneGraph takes any direction: registration and merges then give NaN
        if not (abs(x.pan) <= math.pi and abs(x.tilt) <= math.pi / 2):
            raise ValueError(f"node {k}: direction ({x.pan}, {x.tilt}) rad is off the viewing sphere")
    return SceneGraph(
        np.array([[x.pan, x.tilt] for x in msg.nodes], dtype=float).reshape(n, 2),
        [x.label for x in msg.nodes],
        [x.observations for x in msg.nodes],
        [Counter({x.label: int(x.observations)}) for x in msg.nodes],
        [x.label_probability for x in msg.nodes],
        None,
        {(int(e.source), int(e.target)) for e in msg.edges},
        [x.range for x in msg.nodes],
    )


def merged_count(msg: SceneGraphMsg) -> int:
    """The base points merged into the place of an spm/graph message (an SPM's base_point); ValueError (one line)
    for a graph of another kind (an SSM's base_point is its id, not a count)."""
    if msg.kind != SceneGraphMsg.SPM:
        raise ValueError(f"a scene graph of kind {msg.kind}, not an SPM ({SceneGraphMsg.SPM})")
    return int(msg.base_point)


def renamed_labels(data: str) -> tuple[str, str]:
    """(old, new) of a learning/renamed message's JSON, {"old": ..., "new": ...}: two different, non-empty class
    names; ValueError (one line) otherwise."""
    try:
        names = json.loads(data)
        old, new = names["old"], names["new"]
    except (ValueError, KeyError, TypeError, IndexError, RecursionError) as err:  # RecursionError: nested deep
        raise ValueError(f"not a JSON object with old and new: {type(err).__name__} {err}") from None
    if not (isinstance(old, str) and isinstance(new, str) and old and new and old != new):
        raise ValueError(f"old and new must be two different class names, got {repr(old)[:40]} and {repr(new)[:40]}")
    return old, new


def _marker(ns: str, mid: int, kind: int, frame_id: str, stamp, scale, rgba) -> Marker:
    m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.header.frame_id, m.header.stamp = frame_id, stamp
    m.pose.orientation = Quaternion(0.0, 0.0, 0.0, 1.0)
    m.scale = Vector3(*(float(s) for s in scale))
    m.color = ColorRGBA(*(float(c) for c in rgba))
    return m


MATCH_RGBA = (1.0, 1.0, 0.2, 0.9)


def node_positions(graph: SceneGraph, head_height_m: float, radius_m: float) -> np.ndarray:
    """(n, 3) marker positions: the head centre (0, 0, head_height) plus each node's range (radius where unknown)
    times its direction."""
    if len(graph) == 0:
        return np.zeros((0, 3))
    reach = np.where(np.isfinite(graph.ranges), graph.ranges, radius_m)
    return np.array([0.0, 0.0, head_height_m]) + reach[:, None] * direction_to_vector(graph.pan, graph.tilt)


def spm_markers(
    graph: SceneGraph, frame_id: str, stamp, head_height_m: float, radius_m: float, size_m: float | None = None
) -> MarkerArray:
    """The graph as markers where its objects are (module docstring); size_m: the spheres' diameter (default
    0.06 marker_radius)."""
    out = MarkerArray()
    out.markers.append(Marker(action=Marker.DELETEALL, ns=""))
    xyz = node_positions(graph, head_height_m, radius_m)
    size = 0.06 * radius_m if size_m is None else float(size_m)
    for k in range(len(graph)):
        label = str(graph.labels[k])
        m = _marker("nodes", k, Marker.SPHERE, frame_id, stamp, (size, size, size), label_rgba(label))
        m.pose.position = Point(*(float(v) for v in xyz[k]))
        out.markers.append(m)
        t = _marker("labels", k, Marker.TEXT_VIEW_FACING, frame_id, stamp, (0, 0, 0.8 * size), TEXT_RGBA)
        t.pose.position = Point(float(xyz[k, 0]), float(xyz[k, 1]), float(xyz[k, 2]) + 1.2 * size)
        t.text = f"{label} x{int(graph.counts[k])}"
        out.markers.append(t)
    if graph.edges:
        e = _marker("edges", 0, Marker.LINE_LIST, frame_id, stamp, (0.15 * size, 0, 0), EDGE_RGBA)
        for i, j in sorted(graph.edges):
            e.points.append(Point(*(float(v) for v in xyz[i])))
            e.points.append(Point(*(float(v) for v in xyz[j])))
        out.markers.append(e)
    return out


def matches_msg(result, place: str, frame_id: str, stamp) -> MergeMatches:
    """A merge (spm.place_model.BasePointMerge) as a spm/MergeMatches message: its pairs and the base's pose."""
    reg = result.registration
    pairs = [] if reg is None else reg.pairs
    x, y, yaw, planar = base_pose(reg)
    msg = MergeMatches(place=place, base_point=int(result.base_point), planar=bool(planar))
    msg.header.frame_id, msg.header.stamp = frame_id, stamp
    msg.ssm_nodes = [int(p[0]) for p in pairs]
    msg.spm_nodes = [int(p[1]) for p in pairs]
    msg.costs = [float(p[2]) if len(p) > 2 else 0.0 for p in pairs]
    msg.merged_nodes = [int(k) for k in result.node_index]
    msg.base_pose = Pose2D(x=x, y=y, theta=yaw)
    return msg


def match_markers(result, frame_id: str, stamp, head_height_m: float, radius_m: float) -> MarkerArray:
    """A merge's matches in the place frame (module docstring): the SSM as registered (small cubes, its labels'
    colours) and one LINE_LIST from each matched SSM node to the SPM node it was matched with."""
    out = MarkerArray()
    out.markers.append(Marker(action=Marker.DELETEALL, ns=""))
    reg = result.registration
    if reg is None:
        return out
    ssm_xyz = node_positions(reg.ssm, head_height_m, radius_m)
    spm_xyz = node_positions(result.previous, head_height_m, radius_m)
    size = 0.04 * radius_m
    for k in range(len(reg.ssm)):
        m = _marker("ssm", k, Marker.CUBE, frame_id, stamp, (size, size, size), label_rgba(str(reg.ssm.labels[k])))
        m.pose.position = Point(*(float(v) for v in ssm_xyz[k]))
        out.markers.append(m)
    if reg.pairs:
        lines = _marker("matches", 0, Marker.LINE_LIST, frame_id, stamp, (0.2 * size, 0, 0), MATCH_RGBA)
        for p in reg.pairs:
            lines.points.append(Point(*(float(v) for v in ssm_xyz[int(p[0])])))
            lines.points.append(Point(*(float(v) for v in spm_xyz[int(p[1])])))
        out.markers.append(lines)
    return out
