#!/usr/bin/env python3
"""rostest: the labelled candidates of a scripted base point (3 objects over 5 fixations) give an SSM on spm/ssm
and an SPM of 3 labelled nodes on spm/graph, markers (spheres, texts, a line list), a where_is answer and a stored
place; a second base point with the objects shifted 5 deg in pan merges into the same 3 nodes (observations doubled);
spm/pending_looks reports the objects not yet coherent after each fixation; recognize_place names the place of
base point 1's SSM; export writes a file; a reset empties the SPM. The SPM is drawn in the place frame, nodes at
their range where they have one; spm/ssm_markers draws the base point's SSM in base_link; spm/matches holds the
second merge's pairs and the base's turn, which tf's base_link -> place carries."""

import math
import sys
import threading
import time
import unittest
from pathlib import Path

import networkx as nx
import numpy as np
import rospy
import rostest
import tf2_ros
from std_msgs.msg import UInt32
from visualization_msgs.msg import Marker, MarkerArray

from attentive_robot.msg import ExplorationState, LookTargets, ObjectCandidate
from object_recognition.msg import LabelledCandidate, LabelledCandidateArray
from spm.msg import MergeMatches, SceneGraph
from spm.srv import ExportPlace, ListPlaces, RecognizePlace, ResetPlace, WhereIs

PLACE = "rostest_lab"
FIXATIONS = 5
# label -> (pan, tilt) in degrees, and a feature direction per label
OBJECTS = {"cup": (0.0, -5.0), "book": (10.0, 0.0), "chair": (-10.0, 3.0)}
RANGES = {"cup": 2.0}  # metres; the others have no depth (NaN), as where the depth camera sees nothing
FEATURES = {"cup": [1.0, 0.0, 0.0, 0.0], "book": [0.0, 1.0, 0.0, 0.0], "chair": [0.0, 0.0, 1.0, 0.0]}


def fixation(base_point, index, pan_shift_deg, rng):
    msg = LabelledCandidateArray(fixation_index=index, base_point=base_point, backbone="scripted")
    msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "base_link"
    for k, (label, (pan, tilt)) in enumerate(sorted(OBJECTS.items())):
        noise = rng.normal(0.0, 0.3, 2)  # degrees
        cand = ObjectCandidate(
            id=100 * base_point + k,
            pan=math.radians(pan + pan_shift_deg + noise[0]),
            tilt=math.radians(tilt + noise[1]),
            range=RANGES.get(label, math.nan),
        )
        feature = (np.array(FEATURES[label]) + rng.normal(0.0, 0.01, 4)).tolist()
        msg.candidates.append(LabelledCandidate(candidate=cand, label=label, probability=0.9, feature=feature))
    return msg


class SpmNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.cond = threading.Condition()
        cls.graphs, cls.ssms, cls.markers, cls.pending = [], [], [], []
        cls.ssm_markers, cls.matches = [], []
        rospy.Subscriber("spm/ssm_markers", MarkerArray, cls.collect(cls.ssm_markers))
        rospy.Subscriber("spm/matches", MergeMatches, cls.collect(cls.matches))
        cls.tf = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf)
        rospy.Subscriber("spm/pending_looks", LookTargets, cls.collect(cls.pending))
        rospy.Subscriber("spm/graph", SceneGraph, cls.collect(cls.graphs))
        rospy.Subscriber("spm/ssm", SceneGraph, cls.collect(cls.ssms))
        rospy.Subscriber("spm/markers", MarkerArray, cls.collect(cls.markers))
        cls.labelled_pub = rospy.Publisher("recognition/labelled_candidates", LabelledCandidateArray, queue_size=50)
        cls.done_pub = rospy.Publisher("exploration/done", UInt32, queue_size=1, latch=True)
        cls.state_pub = rospy.Publisher("exploration/state", ExplorationState, queue_size=1, latch=True)
        cls.database = Path(rospy.get_param("/spm/database"))
        for name in ("list_places", "where_is", "export_place", "reset_place", "recognize_place"):
            rospy.wait_for_service("spm/" + name, timeout=60.0)
        deadline = time.time() + 30
        while (
            min(p.get_num_connections() for p in (cls.labelled_pub, cls.done_pub, cls.state_pub)) == 0
        ) and time.time() < deadline:
            time.sleep(0.1)
        cls.list_places = rospy.ServiceProxy("spm/list_places", ListPlaces)
        cls.where_is = rospy.ServiceProxy("spm/where_is", WhereIs)
        cls.export_place = rospy.ServiceProxy("spm/export_place", ExportPlace)
        cls.reset_place = rospy.ServiceProxy("spm/reset_place", ResetPlace)
        cls.recognize_place = rospy.ServiceProxy("spm/recognize_place", RecognizePlace)

    @classmethod
    def tearDownClass(cls):
        for suffix in ("", "-wal", "-shm"):
            Path(f"{cls.database}{suffix}").unlink(missing_ok=True)

    @classmethod
    def collect(cls, store):
        def callback(msg):
            with cls.cond:
                store.append(msg)
                cls.cond.notify_all()

        return callback

    def wait_for(self, store, predicate, what, timeout=20.0):
        deadline = time.time() + timeout
        with self.cond:
            while time.time() < deadline:
                found = [m for m in store if predicate(m)]
                if found:
                    return found[-1]
                self.cond.wait(0.1)
        self.fail(f"timed out waiting for {what}")

    def run_base_point(self, base_point, pan_shift_deg):
        rng = np.random.default_rng(base_point)
        # The exploration's state and done can come before the recogniser's last labels: publish them first
        done = ExplorationState(state=ExplorationState.DONE, base_point=base_point, fixations=FIXATIONS)
        self.state_pub.publish(done)
        self.done_pub.publish(UInt32(base_point))
        time.sleep(0.3)
        for k in range(FIXATIONS):
            self.labelled_pub.publish(fixation(base_point, k, pan_shift_deg, rng))
            time.sleep(0.05)
        # the node merged nothing yet: it waits for the labels of all FIXATIONS fixations

    def test_1_first_base_point_makes_the_spm(self):
        self.run_base_point(0, 0.0)
        ssm = self.wait_for(self.ssms, lambda m: m.base_point == 0, "the SSM of base point 0")
        self.assertEqual(ssm.kind, SceneGraph.SSM)
        self.assertEqual(sorted(n.label for n in ssm.nodes), sorted(OBJECTS))
        ranges = {n.label: n.range for n in ssm.nodes}
        self.assertAlmostEqual(ranges.pop("cup"), 2.0)
        self.assertTrue(all(math.isnan(r) for r in ranges.values()))
        spm = self.wait_for(self.graphs, lambda m: len(m.nodes) == 3, "an SPM of 3 nodes")
        self.assertEqual(spm.kind, SceneGraph.SPM)
        self.assertEqual(spm.place, PLACE)
        self.assertEqual(spm.base_point, 1)  # base points merged
        self.assertEqual(sorted(n.label for n in spm.nodes), sorted(OBJECTS))
        self.assertTrue(all(n.observations == FIXATIONS for n in spm.nodes))
        self.assertTrue(spm.edges, "objects within edge_radius have edges")
        for e in spm.edges:
            self.assertLessEqual(e.angular_distance, math.radians(15.0) + 1e-9)

        markers = self.wait_for(
            self.markers, lambda m: sum(x.type == Marker.SPHERE for x in m.markers) == 3, "3 sphere markers"
        )
        kinds = [x.type for x in markers.markers]
        self.assertEqual(kinds.count(Marker.TEXT_VIEW_FACING), 3)
        self.assertEqual(kinds.count(Marker.LINE_LIST), 1)
        texts = sorted(x.text.split()[0] for x in markers.markers if x.type == Marker.TEXT_VIEW_FACING)
        self.assertEqual(texts, sorted(OBJECTS))
        labels = {x.id: x.text.split()[0] for x in markers.markers if x.type == Marker.TEXT_VIEW_FACING}
        for x in markers.markers:
            if x.type == Marker.SPHERE:  # at its range from the head at 0.59 m, 1.2 m without one; in the place frame
                p = x.pose.position
                want = RANGES.get(labels[x.id], 1.2)
                self.assertAlmostEqual(math.sqrt(p.x**2 + p.y**2 + (p.z - 0.59) ** 2), want, places=6)
                self.assertEqual(x.header.frame_id, "place")
        ssm_markers = self.wait_for(
            self.ssm_markers, lambda m: sum(x.type == Marker.SPHERE for x in m.markers) == 3, "the SSM's markers"
        )
        self.assertTrue(all(x.header.frame_id == "base_link" for x in ssm_markers.markers if x.type == Marker.SPHERE))
        t = self.tf.lookup_transform("base_link", "place", rospy.Time(0), rospy.Duration(10.0)).transform
        self.assertAlmostEqual(t.translation.x, 0.0)  # the first base point's frame is the place's
        self.assertAlmostEqual(t.rotation.w, 1.0)
        spheres = {x.id: x.color for x in markers.markers if x.type == Marker.SPHERE}
        colours = {(round(c.r, 3), round(c.g, 3), round(c.b, 3)) for c in spheres.values()}
        self.assertEqual(len(colours), 3, "one colour per label")

        answer = self.where_is("book")
        self.assertTrue(answer.found)
        self.assertEqual(len(answer.pan), 1)
        self.assertAlmostEqual(math.degrees(answer.pan[0]), 10.0, delta=1.0)
        self.assertAlmostEqual(math.degrees(answer.tilt[0]), 0.0, delta=1.0)
        self.assertAlmostEqual(answer.confidence[0], 1.0, places=5)  # 5 of 5 votes, 5 >= label_coherence 2
        self.assertTrue(math.isnan(answer.range[0]))  # the book had no depth
        self.assertAlmostEqual(self.where_is("cup").range[0], 2.0)

        # after fixation 0 every object was seen once (label_coherence 2): all three pending; after the last none
        first = self.wait_for(self.pending, lambda m: m.base_point == 0 and m.fixations == 1, "pending after 1")
        self.assertEqual(len(first.pan), 3)
        got = sorted(math.degrees(p) for p in first.pan)
        for g, want in zip(got, sorted(p for p, _ in OBJECTS.values()), strict=True):
            self.assertAlmostEqual(g, want, delta=1.5)  # 0.3 deg of noise per observation
        last = self.wait_for(self.pending, lambda m: m.base_point == 0 and m.fixations == FIXATIONS, "pending after 5")
        self.assertEqual((len(last.pan), len(last.tilt)), (0, 0))
        self.assertFalse(self.where_is("giraffe").found)

        places = self.list_places()
        self.assertIn(PLACE, places.places)
        k = places.places.index(PLACE)
        self.assertEqual((places.node_counts[k], places.base_points[k]), (3, 1))

    def test_2_a_shifted_base_point_merges_into_the_same_nodes(self):
        self.run_base_point(1, 5.0)
        self.wait_for(self.ssms, lambda m: m.base_point == 1, "the SSM of base point 1")
        spm = self.wait_for(self.graphs, lambda m: m.base_point == 2, "the SPM after 2 base points")
        self.assertEqual(len(spm.nodes), 3)
        self.assertEqual(sorted(n.label for n in spm.nodes), sorted(OBJECTS))
        self.assertTrue(all(n.observations == 2 * FIXATIONS for n in spm.nodes))
        places = self.list_places()
        k = places.places.index(PLACE)
        self.assertEqual((places.node_counts[k], places.base_points[k]), (3, 2))
        # the merge's matches: each SSM node with its SPM node, and the base turned by the 5 deg shift (no
        # translation: only the cup has a range, too few points for a planar motion)
        matches = self.wait_for(self.matches, lambda m: m.base_point == 1, "the matches of base point 1")
        self.assertEqual(len(matches.ssm_nodes), 3)
        self.assertEqual(sorted(matches.merged_nodes), [0, 1, 2])
        self.assertAlmostEqual(math.degrees(matches.base_pose.theta), -5.0, delta=1.0)
        self.assertFalse(matches.planar)
        deadline = time.time() + 10.0
        yaw = None
        while time.time() < deadline:  # tf's base_link -> place turns with it: the place seen from the turned base
            q = self.tf.lookup_transform("base_link", "place", rospy.Time(0), rospy.Duration(5.0)).transform.rotation
            yaw = math.degrees(2.0 * math.atan2(q.z, q.w))
            if abs(yaw - 5.0) < 1.0:
                break
            time.sleep(0.2)
        self.assertAlmostEqual(yaw, 5.0, delta=1.0)
        ssm = self.wait_for(self.ssms, lambda m: m.base_point == 1, "the SSM of base point 1")
        answer = self.recognize_place(ssm=ssm)
        self.assertEqual(answer.place, PLACE)
        self.assertGreater(answer.confidence, 0.9)
        self.assertIn(PLACE, answer.places)

    def test_3_export_and_reset(self):
        path = f"{self.database}.graphml"
        out = self.export_place(place="", format="graphml", path=path)
        try:
            self.assertTrue(out.success, out.message)
            g = nx.read_graphml(out.path)
            self.assertEqual(sorted(d["label"] for _, d in g.nodes(data=True)), sorted(OBJECTS))
        finally:
            Path(path).unlink(missing_ok=True)
        self.assertFalse(self.export_place(place="", format="csv", path="").success)
        out = self.reset_place(place=PLACE, delete=True)
        self.assertTrue(out.success, out.message)
        self.wait_for(self.graphs, lambda m: len(m.nodes) == 0 and m.base_point == 0, "an empty SPM")
        self.assertNotIn(PLACE, self.list_places().places)
        self.assertFalse(self.where_is("book").found)


if __name__ == "__main__":
    rospy.init_node("spm_node_test")
    rostest.rosrun("spm", "spm_node", SpmNodeTest, sys.argv)
