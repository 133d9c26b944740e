#!/usr/bin/env python3
"""rostest: description.launch publishes the URDF and robot_state_publisher turns joint states into TF."""

import math
import sys
import unittest

import rospy
import rostest
import tf2_ros
from sensor_msgs.msg import JointState


class DescriptionTf(unittest.TestCase):
    def test_camera_frame_follows_the_head_joints(self):
        self.assertIn("head_pan_joint", rospy.get_param("/robot_description"))
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        pub = rospy.Publisher("/joint_states", JointState, queue_size=1)
        pan, tilt = math.radians(30.0), math.radians(-10.0)
        deadline = rospy.Time.now() + rospy.Duration(20.0)
        tf = None
        while rospy.Time.now() < deadline and not rospy.is_shutdown():
            js = JointState(name=["head_pan_joint", "head_tilt_joint"], position=[pan, tilt])
            js.header.stamp = rospy.Time.now()
            pub.publish(js)
            try:
                tf = buf.lookup_transform("base_link", "camera_link", rospy.Time(0))
                q = tf.transform.rotation
                # camera_link x axis in the base frame.
                x = 1 - 2 * (q.y * q.y + q.z * q.z)
                y = 2 * (q.x * q.y + q.w * q.z)
                z = 2 * (q.x * q.z - q.w * q.y)
                if abs(math.atan2(y, x) - pan) < 1e-3:
                    break
            except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException):
                pass
            rospy.sleep(0.1)
        self.assertIsNotNone(tf, "no TF base_link -> camera_link")
        self.assertAlmostEqual(math.atan2(y, x), pan, places=3)
        self.assertAlmostEqual(math.atan2(z, math.hypot(x, y)), tilt, places=3)
        buf.lookup_transform("camera_link", "camera_optical_frame", rospy.Time(0))


if __name__ == "__main__":
    rospy.init_node("description_tf")
    rostest.rosrun("apes_head", "description_tf", DescriptionTf, sys.argv)
