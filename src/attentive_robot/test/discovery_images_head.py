#!/usr/bin/env python3
"""rostest: with ~head_from_images the discovery node needs no joint states; a view turning across a scene gives
head angles that follow the turn, and candidates."""

import dataclasses
import math
import sys
import time
import unittest

import cv2
import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image

from apes_common.geometry import PinholeCamera, pixels_to_directions
from apes_common.image_conversion import numpy_to_image
from attentive_robot.msg import ObjectCandidateArray

W, H = 320, 240
STEP = 6  # px the view moves a frame


def scene(width):
    """A wide scene: a faint texture (for the motion) with three coloured squares (for the candidates)."""
    rng = np.random.default_rng(0)
    img = cv2.resize(rng.integers(150, 210, (H // 8, width // 8, 3), dtype=np.uint8), (width, H))
    for x0, colour in ((100, (220, 30, 30)), (250, (30, 40, 200)), (400, (30, 180, 40))):
        img[80:150, x0 : x0 + 70] = colour
    return img


class DiscoveryFromImages(unittest.TestCase):
    def test_head_angles_follow_the_image_motion_without_joint_states(self):
        received = []
        rospy.Subscriber("discovery/candidates", ObjectCandidateArray, received.append)
        pub = rospy.Publisher("camera/rgb/image_raw", Image, queue_size=5)
        deadline = time.time() + 20
        while pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.1)
        wide = scene(W + 30 * STEP)
        frames = 25
        for k in range(frames):  # the view slides right over the scene: content moves left, STEP px a frame
            view = np.ascontiguousarray(wide[:, k * STEP : k * STEP + W])
            msg = Image(**dataclasses.asdict(numpy_to_image(view, "rgb8")))
            msg.header.stamp = rospy.Time.now()
            pub.publish(msg)
            time.sleep(0.25)
        deadline = time.time() + 10  # the answers are waited for, not timed: a loaded machine may be slow
        while len(received) < frames - 3 and time.time() < deadline:
            time.sleep(0.1)
        self.assertGreaterEqual(len(received), frames - 3, "the node must answer without joint states")
        camera = PinholeCamera.xtion().scaled(W, H)
        # Content moving left by STEP px: the axis turns towards the pixel STEP px right of the centre.
        per_frame, _ = pixels_to_directions(camera, camera.cx + STEP, camera.cy, 0.0, 0.0)
        pans = [m.head_pan for m in received]
        self.assertAlmostEqual(pans[0], 0.0, places=6)
        turned = pans[-1] - pans[0]
        expected = per_frame * (len(received) - 1)
        self.assertGreater(turned * math.copysign(1.0, per_frame), 0.0)
        self.assertAlmostEqual(turned / expected, 1.0, delta=0.25)
        self.assertTrue(any(m.candidates for m in received), "a steady scene must give candidates")


if __name__ == "__main__":
    rospy.init_node("discovery_images_head_test", anonymous=True)
    rostest.rosrun("attentive_robot", "discovery_images_head", DiscoveryFromImages, sys.argv)
