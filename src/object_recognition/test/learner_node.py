#!/usr/bin/env python3
"""rostest: the learner turns a scripted stream of an object no class knows (concentric rings, varied in place,
size, colour and noise) into new_object_1 once 12 of its candidates are stored; the recogniser then names the
object; a rename through learner/rename reaches the recogniser and learning/renamed."""

import json
import shutil
import sys
import threading
import time
import unittest
from pathlib import Path

import cv2
import numpy as np
import rospy
import rostest
from sensor_msgs.msg import RegionOfInterest
from std_msgs.msg import String

from apes_common.ros_msgs import image_msg
from attentive_robot.msg import Fixation, ObjectCandidate
from object_recognition.msg import LabelledCandidateArray
from object_recognition.srv import RenameClass


def novel_image(i):
    """Concentric magenta and cyan rings on grey, varied in place, size, colour and noise."""
    rng = np.random.default_rng(i)
    img = np.full((240, 320, 3), 175, np.uint8)
    s = int(rng.integers(80, 121))
    x, y = int(rng.integers(40, 320 - s - 40)), int(rng.integers(20, 240 - s - 20))
    a, b = (np.clip(np.array(c) + rng.integers(-25, 26, 3), 0, 255).tolist() for c in ((255, 0, 255), (0, 230, 230)))
    for k, rad in enumerate(np.linspace(s / 2, s / 10, 5)):
        cv2.circle(img, (x + s // 2, y + s // 2), int(rad), a if k % 2 == 0 else b, -1)
    img = np.clip(img.astype(int) + rng.integers(-12, 13, img.shape), 0, 255).astype(np.uint8)
    return img, (x, y, s, s)


def fixation(i):
    img, (x, y, w, h) = novel_image(i)
    msg = Fixation(index=i, base_point=0, pan=0.0, tilt=0.0)
    msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "base_link"
    # the camera frame came a moment before the fixation, as in the exploration node's (the labels carry its stamp)
    msg.image = image_msg(img, "rgb8", msg.header.stamp - rospy.Duration(0.05), "camera_optical_frame")
    # no range: the size rule keeps it (a candidate without depth)
    cand = ObjectCandidate(id=i, bbox=RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h), range=float("nan"))
    msg.candidates.append(cand)
    return msg


class LearnerNode(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.labels, cls.events, cls.renamed = [], [], []
        cls.cond = threading.Condition()
        rospy.Subscriber("recognition/labelled_candidates", LabelledCandidateArray, cls.on_labelled)
        rospy.Subscriber("learning/events", String, cls.on_event)
        rospy.Subscriber("learning/renamed", String, cls.on_renamed)
        cls.pub = rospy.Publisher("exploration/fixation", Fixation, queue_size=20)
        rospy.wait_for_service("learner/rename", timeout=60.0)
        rospy.wait_for_service("recognizer/load_bundle", timeout=60.0)
        deadline = time.time() + 120
        while cls.pub.get_num_connections() < 2 and time.time() < deadline:  # the recogniser and the learner
            time.sleep(0.1)
        assert cls.pub.get_num_connections() >= 2, "the recogniser and the learner do not take fixations"
        # a loaded machine: fixations without candidates until the recogniser answers one (the learner stores none)
        while not cls.labels and time.time() < deadline:
            probe = Fixation(index=10_000, base_point=0)
            probe.header.stamp, probe.header.frame_id = rospy.Time.now(), "base_link"
            probe.image = image_msg(
                np.full((240, 320, 3), 175, np.uint8), "rgb8", probe.header.stamp, "camera_optical_frame"
            )
            cls.pub.publish(probe)
            with cls.cond:
                cls.cond.wait_for(lambda: cls.labels, 1.0)
        assert cls.labels, "the recogniser answers no fixation"
        time.sleep(1.0)  # its labels' connection to the learner
        with cls.cond:
            cls.labels.clear()

    @classmethod
    def tearDownClass(cls):
        work = Path(rospy.get_param("learner/store")).parent
        if work.name.startswith("apes_learner_test_"):
            shutil.rmtree(work, ignore_errors=True)

    @classmethod
    def on_labelled(cls, msg):
        with cls.cond:
            cls.labels.append([c.label for c in msg.candidates])
            cls.cond.notify_all()

    @classmethod
    def on_event(cls, msg):
        with cls.cond:
            cls.events.append(json.loads(msg.data))
            cls.cond.notify_all()

    @classmethod
    def on_renamed(cls, msg):
        with cls.cond:
            cls.renamed.append(json.loads(msg.data))
            cls.cond.notify_all()

    def look(self, i, timeout=60.0):
        """Publish fixation i and wait for its labels."""
        with self.cond:
            n = len(self.labels)
        self.pub.publish(fixation(i))
        with self.cond:
            self.assertTrue(self.cond.wait_for(lambda: len(self.labels) > n, timeout), f"no labels for fixation {i}")
            return self.labels[n]

    def test_the_object_is_learned_named_and_renamed(self):
        for i in range(12):
            self.assertEqual(self.look(i), ["unknown"])  # no class knows it: the learner stores it
            time.sleep(0.1)  # the learner pairs the labels with the fixation's image
        with self.cond:
            swapped = self.cond.wait_for(lambda: any(e["event"] == "swapped" for e in self.events), 120.0)
        self.assertTrue(swapped, f"no new class served: {self.events}")
        learned = [e for e in self.events if e["event"] == "learned"]
        self.assertEqual([e["name"] for e in learned], ["new_object_1"])
        self.assertGreaterEqual(learned[0]["report"]["members"], 12)
        named = [self.look(100 + i)[0] for i in range(5)]
        self.assertGreaterEqual(named.count("new_object_1"), 4, named)
        res = rospy.ServiceProxy("learner/rename", RenameClass)(old_name="new_object_1", new_name="rings")
        self.assertTrue(res.success, res.message)
        named = [self.look(200 + i)[0] for i in range(3)]
        self.assertGreaterEqual(named.count("rings"), 2, named)
        with self.cond:
            self.assertTrue(self.cond.wait_for(lambda: self.renamed, 10.0))
        self.assertEqual(self.renamed[-1], {"old": "new_object_1", "new": "rings"})
        bad = rospy.ServiceProxy("learner/rename", RenameClass)(old_name="chair", new_name="rings")
        self.assertFalse(bad.success)  # a name in use


if __name__ == "__main__":
    rospy.init_node("learner_test")
    rostest.rosrun("object_recognition", "learner_node", LearnerNode, sys.argv)
