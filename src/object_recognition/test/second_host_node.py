#!/usr/bin/env python3
"""rostest: the recogniser as a process of its own at another address, as on a second host: started through
tools/env-loader.sh (roslaunch's <machine env-loader>) with ROS_IP=127.0.0.2 and no ROS_HOSTNAME, while this test
node talks from localhost (127.0.0.1; Linux routes all of 127.0.0.0/8 to lo, so no root is needed). The master has the
node at 127.0.0.2, and recognize_image and a published fixation give the labels the same recogniser gives in this
process, on a 640x480 image of six candidates."""

import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import rosgraph
import rospy
import rostest
import yaml
from sensor_msgs.msg import RegionOfInterest

from apes_common.params import resolve_dataclasses
from apes_common.processes import interrupt
from apes_common.ros_msgs import image_msg
from attentive_robot.msg import Fixation, ObjectCandidate
from object_recognition.msg import LabelledCandidateArray
from object_recognition.node_params import RecognizerNodeParams
from object_recognition.params import RecognitionParams
from object_recognition.recognizer import DEFAULT_BUNDLE, Recognizer
from object_recognition.srv import RecognizeImage

ROOT = Path(__file__).resolve().parents[3]
ENV_LOADER = ROOT / "tools" / "env-loader.sh"
CONFIG = ROOT / "src" / "object_recognition" / "config" / "recognition.yaml"
FAR = "127.0.0.2"
NODE = "/recognizer"  # its parameters: the .test file loads config/recognition.yaml there


def scene_view():
    """A 640x480 image of textured ellipses on a shaded wall (deterministic; object_recognition may not use the
    simulator, which stands above it), with each ellipse's box, mask (a bbox crop) and pixel area, as discovery
    would send them."""
    rng = np.random.default_rng(31)
    h, w = 480, 640
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.empty((h, w, 3), np.float32)
    img[...] = (150 + 60 * yy / h)[..., None] * np.array([1.0, 0.95, 0.85], np.float32)
    out = []
    for x, y, bw, bh in ((40, 60, 150, 110), (240, 40, 90, 170), (380, 90, 200, 130), (90, 280, 120, 150),
                         (300, 300, 160, 120), (500, 300, 100, 140)):  # fmt: skip
        cy, cx = y + bh / 2, x + bw / 2
        inside = ((yy - cy) / (bh / 2)) ** 2 + ((xx - cx) / (bw / 2)) ** 2 <= 1.0
        colour = rng.uniform(20, 235, 3)
        stripes = 25 * np.sin(xx / rng.uniform(3, 12) + yy / rng.uniform(3, 12))[..., None]
        img[inside] = (colour + stripes + rng.normal(0, 6, (h, w, 1)))[inside]
        out.append(((x, y, bw, bh), inside[y : y + bh, x : x + bw], int(inside.sum())))
    return np.clip(img, 0, 255).astype(np.uint8), out


class SecondHost(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rgb, cls.candidates = scene_view()
        given = yaml.safe_load(CONFIG.read_text())
        params, node_params = resolve_dataclasses(given, (RecognitionParams, RecognizerNodeParams), "test")
        cls.local = Recognizer(node_params.bundle or DEFAULT_BUNDLE, params)
        cls.got = []
        cls.cond = threading.Condition()
        rospy.Subscriber("recognition/labelled_candidates", LabelledCandidateArray, cls.on_labelled)
        cls.pub = rospy.Publisher("exploration/fixation", Fixation, queue_size=2)

        env = {k: v for k, v in os.environ.items() if k not in ("ROS_HOSTNAME", "ROS_IP", "ROS_NAMESPACE")}
        env["ROS_IP"] = FAR
        cls.log = tempfile.TemporaryFile(mode="w+")
        cls.proc = subprocess.Popen(
            [str(ENV_LOADER), "rosrun", "object_recognition", "recognizer", f"__name:={NODE.lstrip('/')}"],
            env=env,
            stdout=cls.log,
            stderr=subprocess.STDOUT,
        )
        deadline = time.time() + 60
        while time.time() < deadline and cls.proc.poll() is None:
            try:
                rospy.wait_for_service("recognize_image", timeout=0.5)
                break
            except rospy.ROSException:
                pass
        else:
            cls.tearDownClass()
            raise AssertionError(f"the recogniser at {FAR} did not offer recognize_image:\n{cls.node_log()}")
        deadline = time.time() + 20
        while cls.pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.05)

    @classmethod
    def tearDownClass(cls):
        interrupt(cls.proc)

    @classmethod
    def node_log(cls) -> str:
        cls.log.seek(0)
        return cls.log.read()[-3000:]

    @classmethod
    def on_labelled(cls, msg):
        with cls.cond:
            cls.got.append(msg)
            cls.cond.notify_all()

    def expected(self, masks=False):
        boxes = [box for box, _, _ in self.candidates]
        full = []
        for (x, y, w, h), crop, _ in self.candidates:
            m = np.zeros(self.rgb.shape[:2], bool)
            m[y : y + h, x : x + w] = crop
            full.append(m)
        return self.local.recognize(self.rgb, boxes, full if masks else None, [a for _, _, a in self.candidates])

    def test_1_the_master_has_the_node_at_the_other_address(self):
        master = rosgraph.Master("/second_host_test")
        uri = master.lookupNode(NODE)
        self.assertIn(FAR, uri)
        self.assertEqual(urlparse(uri).hostname, FAR)
        self.assertIn(FAR, master.lookupService("/recognize_image"))
        self.assertNotIn(FAR, rospy.get_node_uri())  # and this node is not there
        # It listens at 127.0.0.2 only (it binds to its ROS_IP): its port at 127.0.0.1 is another address.
        with socket.socket() as s:
            self.assertNotEqual(s.connect_ex(("127.0.0.1", urlparse(uri).port)), 0)

    def test_2_recognize_image_gives_the_labels_of_the_same_recogniser_here(self):
        srv = rospy.ServiceProxy("recognize_image", RecognizeImage)
        rois = [RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h) for (x, y, w, h), _, _ in self.candidates]
        res = srv(image_msg(self.rgb, "rgb8"), rois)
        self.assertTrue(res.success, res.message)
        want = self.local.recognize(self.rgb, [box for box, _, _ in self.candidates])
        self.assertEqual(list(res.labels), [r.label for r in want])
        np.testing.assert_allclose(res.probabilities, [r.probability for r in want], atol=1e-4)
        features = np.asarray(res.features).reshape(len(want), res.feature_size)
        np.testing.assert_allclose(features, np.stack([r.feature for r in want]), atol=1e-4)

    def test_3_a_fixation_gives_the_labelled_candidates_back(self):
        msg = Fixation(index=7, base_point=0)
        msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "base_link"
        msg.image = image_msg(self.rgb, "rgb8", msg.header.stamp, "camera_optical_frame")
        for k, ((x, y, w, h), crop, area) in enumerate(self.candidates):
            roi = RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h)
            mask = image_msg(crop.astype(np.uint8) * 255, "mono8")
            msg.candidates.append(ObjectCandidate(id=100 + k, area_px=area, bbox=roi, mask=mask))
        self.pub.publish(msg)
        deadline = time.time() + 20
        with self.cond:
            while not any(m.fixation_index == 7 for m in self.got) and time.time() < deadline:
                self.cond.wait(0.1)
            found = [m for m in self.got if m.fixation_index == 7]
        self.assertTrue(found, f"no labelled candidates from {FAR}:\n{self.node_log()}")
        out = found[-1]
        self.assertEqual([c.candidate.id for c in out.candidates], [100 + k for k in range(len(self.candidates))])
        want = self.expected(masks=self.local_uses_masks())
        self.assertEqual([c.label for c in out.candidates], [r.label for r in want])
        np.testing.assert_allclose([c.probability for c in out.candidates], [r.probability for r in want], atol=1e-4)

    def local_uses_masks(self) -> bool:
        return bool(rospy.get_param(f"{NODE}/use_masks"))


if __name__ == "__main__":
    rospy.init_node("second_host_test")
    rostest.rosrun("object_recognition", "recognizer_second_host", SecondHost, sys.argv)
