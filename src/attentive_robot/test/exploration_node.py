#!/usr/bin/env python3
"""rostest: the exploration node drives the ideal head over a scripted candidate stream.

A fixed set of candidates (pairwise further apart than the inhibition radius) is published at 10 Hz with a matching
image; the node must send LookAt goals, publish fixations 0, 1, 2, ... at the candidates' directions without
fixating one twice while others are uninhibited, end after ~max_movements with exploration/done and a DONE state,
and obey the START, PAUSE, RESUME and STOP commands (attentive_robot/ExplorationCommand), refusing any other.
"""

import math
import sys
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import UInt32
from visualization_msgs.msg import Marker, MarkerArray

from apes_common.geometry import PinholeCamera, angular_distance
from apes_head.msg import LookAtActionGoal
from attentive_robot.msg import (
    ExplorationCommand,
    ExplorationState,
    Fixation,
    ObjectCandidate,
    ObjectCandidateArray,
)
from attentive_robot.ros_msgs import image_msg

# (id, pan_deg, tilt_deg): > 25 deg from each other and from the start (0, 0)
SCRIPTED = [(11, 30.0, 0.0), (12, -35.0, 10.0), (13, 10.0, 35.0), (14, -20.0, -30.0)]
TOL = math.radians(3.0)


def dist(a, b):
    return float(angular_distance(a[0], a[1], b[0], b[1]))


class ExplorationNode(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.lock = threading.RLock()  # wait_for() predicates take it again
        cls.fixations, cls.goals, cls.states, cls.done, cls.markers, cls.apf = [], [], [], [], [], []
        cls.stamps = []
        cls.gaze = (0.0, 0.0)
        counted = [
            rospy.Subscriber("exploration/fixation", Fixation, cls.keep(cls.fixations)),
            rospy.Subscriber("look_at/goal", LookAtActionGoal, cls.keep(cls.goals)),
            rospy.Subscriber("exploration/state", ExplorationState, cls.keep(cls.states)),
            rospy.Subscriber("exploration/done", UInt32, cls.keep(cls.done)),
        ]
        rospy.Subscriber("exploration/markers", MarkerArray, cls.keep(cls.markers))
        rospy.Subscriber("exploration/apf_image", rospy.AnyMsg, cls.keep(cls.apf))
        rospy.Subscriber("joint_states", JointState, cls.on_joints)
        cls.cmd = rospy.Publisher("exploration/command", ExplorationCommand, queue_size=5)
        cls.cand_pub = rospy.Publisher("discovery/candidates", ObjectCandidateArray, queue_size=5)
        cls.img_pub = rospy.Publisher("camera/rgb/image_raw", Image, queue_size=5)
        cls.info_pub = rospy.Publisher("camera/rgb/camera_info", CameraInfo, queue_size=5)
        threading.Thread(target=cls.stream, daemon=True).start()
        deadline = time.time() + 30
        # The tests count goals and fixations from the first one: every topic they count must be connected first.
        while time.time() < deadline and (
            cls.cmd.get_num_connections() == 0 or any(sub.get_num_connections() == 0 for sub in counted)
        ):
            time.sleep(0.1)

    @classmethod
    def keep(cls, store):
        def cb(msg):
            with cls.lock:
                store.append(msg)

        return cb

    @classmethod
    def on_joints(cls, msg):
        cls.gaze = tuple(msg.position[:2])

    @classmethod
    def stream(cls):
        """Discovery's stand-in: the scripted candidates and a matching image + camera_info at 10 Hz."""
        cam = PinholeCamera.xtion().scaled(64, 48)
        frame = np.full((48, 64, 3), 120, np.uint8)
        while not rospy.is_shutdown():
            stamp = rospy.Time.now()
            arr = ObjectCandidateArray(head_pan=cls.gaze[0], head_tilt=cls.gaze[1], segments=len(SCRIPTED))
            arr.header.stamp, arr.header.frame_id = stamp, "base_link"
            for cid, pan, tilt in SCRIPTED:
                rho = math.radians(5.0)
                arr.candidates.append(
                    ObjectCandidate(
                        id=cid,
                        pan=math.radians(pan),
                        tilt=math.radians(tilt),
                        angular_radius=rho,
                        solid_angle=math.pi * rho * rho,
                        area_px=100,
                        lifespan=10,
                    )
                )
            info = CameraInfo(width=64, height=48, K=cam.k)
            info.header.stamp = stamp
            cls.img_pub.publish(image_msg(frame, "rgb8", stamp, "camera_optical_frame"))
            cls.info_pub.publish(info)
            cls.cand_pub.publish(arr)
            with cls.lock:
                cls.stamps.append(stamp)
            time.sleep(0.1)

    def command(self, command, base_point=0):
        self.cmd.publish(ExplorationCommand(command=command, base_point=base_point))

    def last_state(self):
        with self.lock:
            s = self.states[-1] if self.states else None
        return (None, None, None, None) if s is None else (s.state, s.base_point, s.fixations, s.reason)

    def wait_for(self, what, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline:
            with self.lock:
                if what():
                    return True
            time.sleep(0.05)
        return False

    def run_of(self, base_point, since):
        with self.lock:
            return [f for f in self.fixations[since:] if f.base_point == base_point]

    def test_explores_scripted_candidates_in_order_then_ends(self):
        n_max = rospy.get_param("/exploration/max_movements")
        with self.lock:
            since, goals0, done0 = len(self.fixations), len(self.goals), len(self.done)
        self.command(ExplorationCommand.START, 2)
        self.assertTrue(self.wait_for(lambda: len(self.done) > done0, 60.0), "no exploration/done")
        # The state topic is another connection: its DONE may arrive a moment after exploration/done.
        final = (ExplorationState.DONE, 2, n_max, "max_movements")
        self.assertTrue(self.wait_for(lambda: self.last_state() == final, 5.0), self.last_state())
        fx = self.run_of(2, since)
        self.assertEqual([f.index for f in fx], list(range(n_max)))
        with self.lock:
            self.assertEqual(self.done[-1].data, 2)
            goals = [g.goal for g in self.goals[goals0:]]
            stamps = list(self.stamps)
        # One goal per movement, each fixation where its goal pointed (the ideal head gets there).
        self.assertEqual(len(goals), n_max)
        for f, g in zip(fx, goals, strict=True):
            self.assertLess(dist((f.pan, f.tilt), (g.pan, g.tilt)), math.radians(1.0))
        # While uninhibited candidates remain, each fixation lands on a new one and the APF used exactly the rest.
        by_id = {cid: (math.radians(p), math.radians(t)) for cid, p, t in SCRIPTED}
        seen = []
        for f in fx[: len(SCRIPTED)]:
            near = [cid for cid, d in by_id.items() if dist((f.pan, f.tilt), d) < TOL]
            self.assertEqual(
                len(near),
                1,
                f"fixation {f.index} at ({math.degrees(f.pan):.1f}, "
                f"{math.degrees(f.tilt):.1f}) deg is on no scripted candidate",
            )
            self.assertNotIn(near[0], seen, "a candidate fixated twice while others were uninhibited")
            self.assertEqual(sorted(f.uninhibited_ids), sorted(set(by_id) - set(seen)))
            seen.append(near[0])
            # The fixation carries the frame its candidates came from.
            self.assertEqual(len(f.candidates), len(SCRIPTED))
            self.assertEqual((f.image.width, f.image.height, f.image.encoding), (64, 48, "rgb8"))
            self.assertIn(f.image.header.stamp, stamps)
            self.assertEqual(f.camera_info.width, 64)
            self.assertGreater(f.image.header.stamp, f.header.stamp)  # taken after the head settled
        self.assertEqual(sorted(seen), sorted(by_id))
        # Then nothing is uninhibited: the remaining movements look at unseen parts of the field, within limits.
        for f in fx[len(SCRIPTED) :]:
            self.assertEqual(list(f.uninhibited_ids), [])
            self.assertLessEqual(abs(f.pan), math.pi / 2 + 1e-6)
            self.assertLessEqual(abs(f.tilt), math.pi / 2 + 1e-6)
        # rviz: the fixations on the marker sphere, the scanpath, the APF image.
        with self.lock:
            last = self.markers[-1]
            apf = self.apf[-1] if self.apf else None
        spheres = [m for m in last.markers if m.ns == "fixations"]
        self.assertEqual(len(spheres[0].points), n_max)
        self.assertTrue(any(m.ns == "scanpath" and len(m.points) > n_max for m in last.markers))
        self.assertEqual(sum(m.ns == "inhibited" for m in last.markers), n_max)
        self.assertIsNotNone(apf, "no exploration/apf_image")
        # The coverage movements show the cells still unseen and the planned tour (coverage_order tour), on the
        # sphere; once the base point is done there is no plan left.
        with self.lock:
            sent = [m for arr in self.markers for m in arr.markers]
        unseen = [m for m in sent if m.ns == "unseen" and m.action == Marker.ADD]
        plans = [m for m in sent if m.ns == "plan" and m.action == Marker.ADD]
        self.assertTrue(unseen and plans, "no unseen cells or plan markers")
        radius = 0.99 * rospy.get_param("/exploration/marker_radius_m")
        height = rospy.get_param("/exploration/head_height_m")
        for m in unseen[-1:] + plans[-1:]:
            self.assertGreaterEqual(len(m.points), 2 if m.type == Marker.LINE_STRIP else 1)
            for p in m.points:
                self.assertAlmostEqual(math.sqrt(p.x**2 + p.y**2 + (p.z - height) ** 2), radius, places=6)
        self.assertTrue(any(m.ns == "plan" and m.action == Marker.DELETE for m in last.markers))

    def test_pause_resume_and_restart_reset_the_base_point(self):
        with self.lock:
            since, done0 = len(self.fixations), len(self.done)
        self.command(ExplorationCommand.START, 3)
        self.assertTrue(self.wait_for(lambda: len(self.run_of(3, since)) >= 1, 20.0), "no first fixation")
        self.command(ExplorationCommand.PAUSE)
        self.assertTrue(self.wait_for(lambda: self.last_state()[:2] == (ExplorationState.PAUSED, 3), 5.0))
        time.sleep(0.3)  # a fixation already past its movement may still be published
        n_paused = len(self.run_of(3, since))
        time.sleep(2.0)
        self.assertEqual(len(self.run_of(3, since)), n_paused, "fixations while paused")
        self.command(ExplorationCommand.RESUME)
        self.assertTrue(self.wait_for(lambda: len(self.done) > done0, 60.0), "no exploration/done after resume")
        fx = self.run_of(3, since)
        # A fresh base point: indices from 0 again, no index lost or repeated across the pause.
        self.assertEqual([f.index for f in fx], list(range(rospy.get_param("/exploration/max_movements"))))
        self.assertEqual(self.done[-1].data, 3)

    def test_stop_ends_the_base_point_and_an_unknown_command_is_refused(self):
        with self.lock:
            since, done0 = len(self.fixations), len(self.done)
        self.command(ExplorationCommand.START, 4)
        self.assertTrue(self.wait_for(lambda: len(self.run_of(4, since)) >= 1, 20.0), "no first fixation")
        self.command(0)  # no such command: the exploration goes on
        self.command(ExplorationCommand.STOP)
        self.assertTrue(self.wait_for(lambda: self.last_state()[0] == ExplorationState.IDLE, 5.0), self.last_state())
        state, base_point, _, reason = self.last_state()
        self.assertEqual((base_point, reason), (4, "stopped"))
        with self.lock:  # the refused command changed nothing: EXPLORING until STOP's IDLE
            states = [s.state for s in self.states if s.base_point == 4]
        stopped = states.index(ExplorationState.IDLE)
        self.assertEqual(set(states[:stopped]), {ExplorationState.EXPLORING})
        self.assertEqual(set(states[stopped:]), {ExplorationState.IDLE})
        time.sleep(0.3)  # a fixation already past its movement may still be published
        n_stopped = len(self.run_of(4, since))
        time.sleep(2.0)
        self.assertEqual(len(self.run_of(4, since)), n_stopped, "fixations after STOP")
        self.assertLess(n_stopped, rospy.get_param("/exploration/max_movements"))
        with self.lock:
            self.assertEqual(len(self.done), done0, "exploration/done after STOP")


if __name__ == "__main__":
    rospy.init_node("exploration_node_test")
    rostest.rosrun("attentive_robot", "exploration_node", ExplorationNode, sys.argv)
