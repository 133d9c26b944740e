"""Messages of the exploration node (message classes only, no rospy): candidates in, rviz markers out.

The geometry (points on the viewing sphere, great-circle arcs, disc orientations) comes from
exploration.display, which the evaluation's panorama shares, so rviz shows what the evaluation measures.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from apes_common.geometry import direction_to_vector
from attentive_robot.exploration.apf import Candidates, usable_candidate
from attentive_robot.exploration.display import (
    CANDIDATE_RGBA,
    FIXATION_RGBA,
    INHIBITED_CANDIDATE_RGBA,
    INHIBITED_RGBA,
    PLAN_RGBA,
    TARGET_RGBA,
    UNSEEN_RGBA,
    great_circle_path,
    sphere_points,
    z_to_direction_quaternion,
)
from attentive_robot.msg import ExplorationCommand, ExplorationState
from attentive_robot.ros_msgs import candidate_views

STATE_NAMES = {
    ExplorationState.IDLE: "idle",
    ExplorationState.EXPLORING: "exploring",
    ExplorationState.PAUSED: "paused",
    ExplorationState.DONE: "done",
}
MAX_LOOK_TARGETS = 1000  # directions of one LookTargets: the second looks compare every pair (cover_directions)


def candidates_from_msg(msg) -> Candidates:
    """The APF's view of an ObjectCandidateArray (directions in the base frame). Candidates with a field outside
    apf.CANDIDATE_RANGES (NaN included) are dropped: Candidates() would reject the whole set for one of them."""
    views = [
        v for v in candidate_views(msg.candidates) if usable_candidate(v.pan, v.tilt, v.angular_radius, v.solid_angle)
    ]
    return Candidates(
        np.array([(v.pan, v.tilt) for v in views], dtype=float).reshape(-1, 2),
        np.array([v.angular_radius for v in views], dtype=float),
        np.array([v.solid_angle for v in views], dtype=float),
        np.array([v.id for v in views], dtype=np.int64),
    )


def look_targets(msg) -> list[tuple[float, float]]:
    """The directions (pan, tilt) rad of an attentive_robot/LookTargets; ValueError (one line) for pan and tilt
    lists of different lengths, more than MAX_LOOK_TARGETS, or a non-finite direction (the head would be sent
    there)."""
    pan, tilt = list(msg.pan), list(msg.tilt)
    if len(pan) != len(tilt):
        raise ValueError(f"LookTargets with {len(pan)} pans and {len(tilt)} tilts")
    if len(pan) > MAX_LOOK_TARGETS:
        raise ValueError(f"LookTargets with {len(pan)} directions, more than {MAX_LOOK_TARGETS}")
    out = [(float(p), float(t)) for p, t in zip(pan, tilt, strict=True)]
    bad = next((k for k, d in enumerate(out) if not all(math.isfinite(a) for a in d)), None)
    if bad is not None:
        raise ValueError(f"LookTargets direction {bad} is not finite: {out[bad]}")
    return out


def check_command(state: int, command: int) -> None:
    """ValueError (one line) unless an attentive_robot/ExplorationCommand can be carried out in that
    ExplorationState: START and STOP always, PAUSE while exploring, RESUME while paused; any other value never."""
    c = ExplorationCommand
    if command not in (c.START, c.PAUSE, c.RESUME, c.STOP):
        raise ValueError(f"expected START ({c.START}), PAUSE ({c.PAUSE}), RESUME ({c.RESUME}), STOP ({c.STOP})")
    if command == c.PAUSE and state != ExplorationState.EXPLORING:
        raise ValueError(f"nothing to pause (state {STATE_NAMES.get(state, state)})")
    if command == c.RESUME and state != ExplorationState.PAUSED:
        raise ValueError(f"nothing to resume (state {STATE_NAMES.get(state, state)})")


def _colour(rgba) -> ColorRGBA:
    return ColorRGBA(*(float(c) for c in rgba))


def _points(xyz) -> list[Point]:
    return [Point(float(x), float(y), float(z)) for x, y, z in np.asarray(xyz, dtype=float).reshape(-1, 3)]


def _marker(ns: str, mid: int, kind: int, frame_id: str, stamp, scale, rgba) -> Marker:
    m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.header.frame_id, m.header.stamp = frame_id, stamp
    m.pose.orientation.w = 1.0
    m.scale = Vector3(*(float(s) for s in scale))
    m.color = _colour(rgba)
    return m


def exploration_markers(
    frame_id: str,
    stamp,
    centre,
    radius: float,
    inhibition_radius: float,
    fixations,
    start=None,
    target=None,
    candidates: Candidates | None = None,
    inhibited_ids=(),
    unseen=None,
    plan=None,
    clear: bool = False,
) -> MarkerArray:
    """The exploration of one base point on a sphere of `radius` m around the head at `centre` (base frame):
    fixations (blue spheres, numbered), the scanpath from start through them (blue line strip along great
    circles), the current target (magenta), the inhibited caps as translucent discs of inhibition_radius (rad)
    and the latest candidates (green, grey when inhibited); the coverage cells still unseen (white points) and the
    planned coverage tour from the target on (orange line strip; Explorer.plan), each removed when empty. clear
    prepends a DELETEALL (a new base point)."""
    out = MarkerArray()
    if clear:
        out.markers.append(Marker(action=Marker.DELETEALL, ns=""))
        out.markers[-1].header.frame_id, out.markers[-1].header.stamp = frame_id, stamp
    fx = np.asarray(fixations, dtype=float).reshape(-1, 2)
    dot = 0.04 * radius
    if len(fx):
        m = _marker("fixations", 0, Marker.SPHERE_LIST, frame_id, stamp, (dot, dot, dot), FIXATION_RGBA)
        m.points = _points(sphere_points(fx, radius, centre))
        out.markers.append(m)
        for k, p in enumerate(sphere_points(fx, 1.08 * radius, centre)):
            t = _marker(
                "fixation_index",
                k,
                Marker.TEXT_VIEW_FACING,
                frame_id,
                stamp,
                (0, 0, 0.05 * radius),
                (1.0, 1.0, 1.0, 1.0),
            )
            t.pose.position = Point(*(float(c) for c in p))
            t.text = str(k)
            out.markers.append(t)
        cap_r = radius * math.sin(inhibition_radius)
        for k, (pan, tilt) in enumerate(fx):
            d = Marker(ns="inhibited", id=k, type=Marker.CYLINDER, action=Marker.ADD)
            d.header.frame_id, d.header.stamp = frame_id, stamp
            # The cap's rim circle: inhibition_radius from the fixation on the sphere.
            pos = np.asarray(centre, dtype=float) + radius * math.cos(inhibition_radius) * direction_to_vector(
                pan, tilt
            )
            d.pose = Pose(Point(*(float(c) for c in pos)), Quaternion(*z_to_direction_quaternion(pan, tilt)))
            d.scale = Vector3(2.0 * cap_r, 2.0 * cap_r, 0.005 * radius)
            d.color = _colour(INHIBITED_RGBA)
            out.markers.append(d)
    path = fx if start is None else np.concatenate([np.asarray(start, dtype=float).reshape(1, 2), fx])
    if len(path) >= 2:
        m = _marker("scanpath", 0, Marker.LINE_STRIP, frame_id, stamp, (0.3 * dot, 0, 0), FIXATION_RGBA)
        m.points = _points(sphere_points(great_circle_path(path), radius, centre))
        out.markers.append(m)
    if target is not None:
        m = _marker("target", 0, Marker.SPHERE, frame_id, stamp, (2 * dot, 2 * dot, 2 * dot), TARGET_RGBA)
        m.pose.position = _points(sphere_points([target], radius, centre))[0]
        out.markers.append(m)
    else:
        out.markers.append(Marker(ns="target", id=0, action=Marker.DELETE))
        out.markers[-1].header.frame_id, out.markers[-1].header.stamp = frame_id, stamp
    for ns, points, kind, scale, rgba in (
        ("unseen", unseen, Marker.POINTS, (0.5 * dot, 0.5 * dot, 0), UNSEEN_RGBA),
        ("plan", plan, Marker.LINE_STRIP, (0.2 * dot, 0, 0), PLAN_RGBA),
    ):
        if points is None:
            continue
        d = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(d) >= (2 if kind == Marker.LINE_STRIP else 1):
            m = _marker(ns, 0, kind, frame_id, stamp, scale, rgba)
            path = great_circle_path(d) if kind == Marker.LINE_STRIP else d
            m.points = _points(sphere_points(path, 0.99 * radius, centre))
            out.markers.append(m)
        else:
            out.markers.append(Marker(ns=ns, id=0, action=Marker.DELETE))
            out.markers[-1].header.frame_id, out.markers[-1].header.stamp = frame_id, stamp
    if candidates is not None:
        m = _marker("candidates", 0, Marker.SPHERE_LIST, frame_id, stamp, (0.6 * dot,) * 3, CANDIDATE_RGBA)
        m.points = _points(sphere_points(candidates.directions, 0.98 * radius, centre))
        inhibited = {int(i) for i in inhibited_ids}
        m.colors = [
            _colour(INHIBITED_CANDIDATE_RGBA if int(i) in inhibited else CANDIDATE_RGBA) for i in candidates.ids
        ]
        out.markers.append(m)
    return out
