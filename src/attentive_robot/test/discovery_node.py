#!/usr/bin/env python3
"""rostest: the discovery node turns a scripted image stream into candidates and survives bad input."""

import dataclasses
import math
import sys
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image, JointState

from apes_common.image_conversion import numpy_to_image
from attentive_robot.msg import ObjectCandidateArray

W, H = 320, 240


def scene_image():
    img = np.full((H, W, 3), 200, np.uint8)
    img[:, :, 2] = 90
    img[90:150, 130:190] = (220, 30, 30)  # a red square centred on the optical axis
    img[20:70, 20:90] = (30, 40, 200)
    return img


class DiscoveryNode(unittest.TestCase):
    def setUp(self):
        self.received = []
        rospy.Subscriber("discovery/candidates", ObjectCandidateArray, self.received.append)
        self.img_pub = rospy.Publisher("camera/rgb/image_raw", Image, queue_size=5)
        self.js_pub = rospy.Publisher("joint_states", JointState, queue_size=50)
        self.head = [0.0, 0.0]
        self.stop = False
        threading.Thread(target=self.joint_loop, daemon=True).start()
        deadline = time.time() + 20
        while self.img_pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.1)

    def tearDown(self):
        self.stop = True

    def joint_loop(self):
        while not self.stop and not rospy.is_shutdown():
            js = JointState(name=["head_pan_joint", "head_tilt_joint"], position=list(self.head))
            js.header.stamp = rospy.Time.now()
            self.js_pub.publish(js)
            time.sleep(0.02)

    def send(self, array, enc="rgb8", **override):
        msg = Image(**dataclasses.asdict(numpy_to_image(array, enc)))
        for k, v in override.items():
            setattr(msg, k, v)
        msg.header.stamp = rospy.Time.now() - rospy.Duration(0.03)
        self.img_pub.publish(msg)
        time.sleep(0.15)

    def test_bad_input_is_skipped_then_good_frames_give_candidates(self):
        time.sleep(0.5)
        img = scene_image()
        self.send(img, data=numpy_to_image(img, "rgb8").data[:100])  # short buffer
        self.send(img, encoding="yuv422")  # unsupported encoding
        self.send(img[:, :, 0].copy(), enc="mono8")  # not a colour image
        self.send(np.ascontiguousarray(img[:239, :319]))  # odd-sized
        self.send(img, width=0, height=0, step=0, data=b"")  # empty
        self.head = [float("nan"), 0.0]  # NaN joint states: rejected, and soon no head state at the stamp
        time.sleep(0.5)
        self.send(img)
        self.head = [0.0, 0.0]
        time.sleep(0.3)
        n_bad = len(self.received)
        self.assertLessEqual(n_bad, 1)
        for _ in range(12):
            self.send(img)
        deadline = time.time() + 10
        while time.time() < deadline and not any(m.candidates for m in self.received):
            time.sleep(0.1)
        time.sleep(1.0)  # candidates come from the second frame on (steadiness rule): let the other frames in
        good = [m for m in self.received if m.candidates]
        self.assertTrue(good, "no candidates after good frames")
        last = good[-1]
        # The red square at the image centre is a candidate straight ahead.
        centre = min(last.candidates, key=lambda c: math.hypot(c.pan, c.tilt))
        self.assertLess(math.degrees(math.hypot(centre.pan, centre.tilt)), 3.0)
        self.assertGreater(centre.mean_rgb[0], 0.6)
        self.assertGreaterEqual(centre.lifespan, 5)
        self.assertEqual(centre.mask.encoding, "mono8")
        self.assertEqual((centre.mask.width, centre.mask.height), (centre.bbox.width, centre.bbox.height))
        self.assertTrue(math.isnan(centre.range))  # no depth camera yet: no range

    def test_depth_image_of_the_stamp_gives_ranges(self):
        depth_pub = rospy.Publisher("camera/depth_registered/image_raw", Image, queue_size=5)
        deadline = time.time() + 20
        while depth_pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.1)
        img = scene_image()
        depth = np.full((H // 2, W // 2), 3000, np.uint16)  # the Xtion's 16UC1 millimetres, at half resolution
        depth[45:75, 65:95] = 1500  # the red square is 1.5 m away, the rest 3 m
        self.received.clear()
        for k in range(14):
            stamp = rospy.Time.now() - rospy.Duration(0.03)
            bad = k < 2  # a depth image that is no depth (colour): skipped, its frame's candidates without range
            d = Image(**dataclasses.asdict(numpy_to_image(img if bad else depth, "rgb8" if bad else "16UC1")))
            d.header.stamp = stamp
            depth_pub.publish(d)
            msg = Image(**dataclasses.asdict(numpy_to_image(img, "rgb8")))
            msg.header.stamp = stamp
            time.sleep(0.02)  # the depth image arrives first, as the camera driver's usually does
            self.img_pub.publish(msg)
            time.sleep(0.15)
        deadline = time.time() + 10
        while time.time() < deadline and not any(m.candidates for m in self.received):
            time.sleep(0.1)
        good = [m for m in self.received if m.candidates]
        self.assertTrue(good, "no candidates with depth")
        centre = min(good[-1].candidates, key=lambda c: math.hypot(c.pan, c.tilt))
        self.assertAlmostEqual(centre.range, 1.5, delta=0.05)  # within 6 deg of the axis: rays under 0.6 % longer


if __name__ == "__main__":
    rospy.init_node("discovery_node_test")
    rostest.rosrun("attentive_robot", "discovery_node", DiscoveryNode, sys.argv)
