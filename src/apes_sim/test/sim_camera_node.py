#!/usr/bin/env python3
"""rostest: the simulated camera publishes at its rate, renders what the world shows at the head's angles, follows a
LookAt goal, and moves the base on request."""

import math
import sys
import time
import unittest

import actionlib
import numpy as np
import rospy
import rostest
from geometry_msgs.msg import Pose2D
from sensor_msgs.msg import CameraInfo, Image

from apes_common.image_conversion import image_to_numpy
from apes_head.msg import LookAtAction, LookAtGoal
from apes_sim.msg import GroundTruthObjectArray
from apes_sim.srv import MoveToBasePoint
from apes_sim.world import SimWorld


class SimCamera(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.images, cls.infos, cls.depths = [], [], []
        rospy.Subscriber("camera/rgb/image_raw", Image, lambda m: cls.images.append((time.time(), m)), queue_size=50)
        rospy.Subscriber("camera/depth_registered/image_raw", Image, cls.depths.append, queue_size=50)
        rospy.Subscriber("camera/rgb/camera_info", CameraInfo, cls.infos.append, queue_size=50)
        cls.client = actionlib.SimpleActionClient("look_at", LookAtAction)
        assert cls.client.wait_for_server(rospy.Duration(60.0))
        deadline = time.time() + 60
        while not cls.images and time.time() < deadline:
            time.sleep(0.1)

    def look(self, pan_deg, tilt_deg):
        self.client.send_goal(LookAtGoal(pan=math.radians(pan_deg), tilt=math.radians(tilt_deg)))
        self.assertTrue(self.client.wait_for_result(rospy.Duration(30.0)))
        res = self.client.get_result()
        self.assertTrue(res.settled, res.reason)
        time.sleep(1.0)  # frames rendered after settling

    def test_1_publishes_at_its_rate(self):
        rate = rospy.get_param("/sim_camera/rate_hz")
        time.sleep(3.0)
        now = time.time()
        recent = [t for t, _ in self.images if t > now - 2.0]
        self.assertGreaterEqual(len(recent) / 2.0, 0.8 * rate)
        info = self.infos[-1]
        self.assertEqual((info.width, info.height), (320, 240))
        self.assertEqual(self.images[-1][1].encoding, "rgb8")

    def test_2_view_follows_a_look_at_goal(self):
        self.look(0.0, 0.0)
        before = image_to_numpy(self.images[-1][1])
        self.look(30.0, -10.0)
        msg = self.images[-1][1]
        after = image_to_numpy(msg)
        self.assertGreater(np.abs(after.astype(int) - before.astype(int)).mean(), 5.0)
        # Independently render the same scene at the goal: the published view is the world seen from there.
        world = SimWorld(rospy.get_param("/sim_camera/scene"))
        cam = world.camera.scaled(320, 240)
        expected = world.render(math.radians(30.0), math.radians(-10.0), camera=cam).rgb
        world.close()
        diff = np.abs(after.astype(int) - expected.astype(int))
        self.assertLess(np.mean(diff > 40), 0.02)
        # the registered depth image of that frame: same stamp and size, millimetres along the optical axis as the
        # Xtion's depth_registered/image_raw, 0 = nothing
        depth_msg = next(d for d in reversed(self.depths) if d.header.stamp == msg.header.stamp)
        self.assertEqual((depth_msg.encoding, depth_msg.width, depth_msg.height), ("16UC1", 320, 240))
        raw = image_to_numpy(depth_msg)
        self.assertEqual(raw.dtype, np.uint16)
        depth = raw.astype(np.float64) / 1000.0
        depth[raw == 0] = np.nan
        world = SimWorld(rospy.get_param("/sim_camera/scene"))
        truth = world.render(math.radians(30.0), math.radians(-10.0), camera=cam).depth
        world.close()
        seen = np.isfinite(truth)
        self.assertTrue(np.array_equal(np.isfinite(depth), seen))
        np.testing.assert_allclose(depth[seen], truth[seen], atol=0.0005 + 1e-6)

    def test_3_move_to_base_point(self):
        poses = []
        rospy.Subscriber("ground_truth/base_pose", Pose2D, poses.append)
        objects = []
        rospy.Subscriber("ground_truth/objects", GroundTruthObjectArray, objects.append)
        move = rospy.ServiceProxy("move_to_base_point", MoveToBasePoint)
        move.wait_for_service(10.0)
        res = move(1)
        self.assertTrue(res.success, res.message)
        deadline = time.time() + 5
        # The objects and the pose travel on two connections: wait for both.
        while time.time() < deadline and (
            not objects or objects[-1].base_point != 1 or not poses or abs(poses[-1].x - res.pose.x) > 1e-9
        ):
            time.sleep(0.05)
        self.assertEqual(objects[-1].base_point, 1)
        self.assertTrue(poses, "no base pose after the move")
        self.assertAlmostEqual(poses[-1].x, res.pose.x)
        self.assertFalse(move(99).success)


if __name__ == "__main__":
    rospy.init_node("sim_camera_test")
    rostest.rosrun("apes_sim", "sim_camera", SimCamera, sys.argv)
