#!/usr/bin/env python3
"""rostest: a Fixation with an image and candidates gives labelled candidates with features of the bundle's size; a
reload with a corrupt bundle keeps the old model serving; recognize_image labels regions and refuses bad images."""

import sys
import tempfile
import threading
import time
import unittest
from pathlib import Path

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import RegionOfInterest

from apes_common.ros_msgs import image_msg
from attentive_robot.msg import Fixation, ObjectCandidate
from object_recognition.bundle import load_bundle
from object_recognition.msg import LabelledCandidateArray
from object_recognition.recognizer import DEFAULT_BUNDLE
from object_recognition.srv import LoadBundle, RecognizeImage

BOXES = [(20, 30, 60, 50), (150, 40, 80, 90), (100, 150, 120, 60)]


def fixation(index):
    rng = np.random.default_rng(index)
    img = np.full((240, 320, 3), 200, np.uint8)
    for x, y, w, h in BOXES:
        img[y : y + h, x : x + w] = rng.integers(0, 255, 3)
    msg = Fixation(index=index, base_point=0, pan=0.1, tilt=0.0)
    msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "base_link"
    msg.image = image_msg(img, "rgb8", msg.header.stamp, "camera_optical_frame")
    for k, (x, y, w, h) in enumerate(BOXES):
        msg.candidates.append(
            ObjectCandidate(
                id=10 + k, pan=0.1 * k, tilt=0.0, bbox=RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h)
            )
        )
    return msg


class RecognizerNode(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.got = []
        cls.cond = threading.Condition()
        rospy.Subscriber("recognition/labelled_candidates", LabelledCandidateArray, cls.on_labelled)
        cls.pub = rospy.Publisher("exploration/fixation", Fixation, queue_size=5)
        rospy.wait_for_service("recognize_image", timeout=60.0)
        deadline = time.time() + 30
        while cls.pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.1)
        cls.bundle = load_bundle(DEFAULT_BUNDLE)

    @classmethod
    def on_labelled(cls, msg):
        with cls.cond:
            cls.got.append(msg)
            cls.cond.notify_all()

    def labelled(self, index, timeout=20.0):
        self.pub.publish(fixation(index))
        deadline = time.time() + timeout
        with self.cond:
            while not any(m.fixation_index == index for m in self.got) and time.time() < deadline:
                self.cond.wait(0.1)
            found = [m for m in self.got if m.fixation_index == index]
        self.assertTrue(found, f"no labelled candidates for fixation {index}")
        return found[-1]

    def test_1_a_fixation_gives_labelled_candidates_with_features(self):
        out = self.labelled(1)
        self.assertEqual([c.candidate.id for c in out.candidates], [10, 11, 12])
        self.assertEqual(out.backbone, self.bundle.backbone)
        for c in out.candidates:
            self.assertIn(c.label, self.bundle.labels)
            self.assertTrue(0.0 <= c.probability <= 1.0)
            self.assertEqual(len(c.feature), self.bundle.feature_size)  # documented: the backbone's pooled layer
            self.assertTrue(np.all(np.isfinite(c.feature)))

    def test_2_a_corrupt_bundle_keeps_the_old_model_serving(self):
        load = rospy.ServiceProxy("recognizer/load_bundle", LoadBundle)
        with tempfile.TemporaryDirectory() as tmp:
            bad = Path(tmp) / "bad"
            bad.mkdir()
            for name in ("classifier.pt", "labels.txt", "meta.json"):
                (bad / name).write_bytes(b"\x00corrupt")
            res = load(str(bad))
        self.assertFalse(res.success)
        self.assertIn("meta.json", res.message)
        self.assertEqual(list(res.labels), self.bundle.labels)
        out = self.labelled(2)
        self.assertEqual(len(out.candidates), 3)
        ok = load(str(DEFAULT_BUNDLE))
        self.assertTrue(ok.success, ok.message)

    def test_3_recognize_image_labels_regions_and_refuses_bad_images(self):
        srv = rospy.ServiceProxy("recognize_image", RecognizeImage)
        fx = fixation(3)
        res = srv(fx.image, [RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h) for x, y, w, h in BOXES])
        self.assertTrue(res.success, res.message)
        self.assertEqual(len(res.labels), 3)
        self.assertEqual(res.feature_size, self.bundle.feature_size)
        self.assertEqual(len(res.features), 3 * self.bundle.feature_size)
        whole = srv(fx.image, [])
        self.assertTrue(whole.success and len(whole.labels) == 1)
        bad = image_msg(np.zeros((4, 4), np.uint16), "mono16")
        res = srv(bad, [])
        self.assertFalse(res.success)
        self.assertIn("colour", res.message)


if __name__ == "__main__":
    rospy.init_node("recognizer_test")
    rostest.rosrun("object_recognition", "recognizer_node", RecognizerNode, sys.argv)
