#!/usr/bin/env python3
"""rostest: LookAt goals succeed and settle within tolerance, joint_states follow at >= 50 Hz.

Parameters: ~pan_deg, ~tilt_deg, ~tolerance_deg; with the firmware head also the harness restart/garbage checks
live in their own tests.
"""

import math
import sys
import time
import unittest

import actionlib
import rospy
import rostest
from sensor_msgs.msg import JointState

from apes_head.msg import LookAtAction, LookAtGoal


class LookAt(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = actionlib.SimpleActionClient("look_at", LookAtAction)
        assert cls.client.wait_for_server(rospy.Duration(30.0)), "no look_at action server"
        cls.states = []
        cls.sub = rospy.Subscriber("joint_states", JointState, lambda m: cls.states.append((time.time(), m)))

    def look(self, pan_deg, tilt_deg, timeout=20.0):
        goal = LookAtGoal(pan=math.radians(pan_deg), tilt=math.radians(tilt_deg))
        self.client.send_goal(goal)
        self.assertTrue(self.client.wait_for_result(rospy.Duration(timeout)), "no result")
        return self.client.get_result()

    def test_goal_is_reached_settled_and_joint_states_follow(self):
        pan, tilt = rospy.get_param("~pan_deg", 30.0), rospy.get_param("~tilt_deg", -10.0)
        tol = math.radians(rospy.get_param("~tolerance_deg", 0.5))
        res = self.look(pan, tilt)
        self.assertTrue(res.reached and res.settled, res.reason)
        self.assertEqual(res.reason, "")
        self.assertLess(res.error, tol)
        self.assertAlmostEqual(res.pan, math.radians(pan), delta=tol)
        self.assertAlmostEqual(res.tilt, math.radians(tilt), delta=tol)
        time.sleep(1.0)
        last = self.states[-1][1]
        self.assertEqual(list(last.name), ["head_pan_joint", "head_tilt_joint"])
        self.assertAlmostEqual(last.position[0], math.radians(pan), delta=tol)
        recent = [t for t, _ in self.states if t > time.time() - 1.0]
        self.assertGreaterEqual(len(recent), 45, "joint_states below 50 Hz")

    def test_second_goal_back_to_centre(self):
        res = self.look(-20.0, 15.0)
        self.assertTrue(res.settled, res.reason)
        res = self.look(0.0, 0.0)
        self.assertTrue(res.settled, res.reason)
        self.assertLess(res.error, math.radians(0.5))


if __name__ == "__main__":
    rospy.init_node("look_at_client")
    rostest.rosrun("apes_head", "look_at", LookAt, sys.argv)
