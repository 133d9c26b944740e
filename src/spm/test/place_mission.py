#!/usr/bin/env python3
"""rostest: place_mission waits for the recogniser (recognize_image served), then drives a scripted exploration over
base points 0 and 1: START 0, the base point's labelled fixations and DONE, its merge by the spm node, the
operator's "1" on mission/next, then START 1; both base points are merged and stored."""

import math
import sys
import threading
import time
import unittest
from pathlib import Path

import rospy
import rostest
from std_msgs.msg import UInt32

from attentive_robot.msg import ExplorationCommand, ExplorationState, ObjectCandidate
from object_recognition.msg import LabelledCandidate, LabelledCandidateArray
from object_recognition.srv import RecognizeImage, RecognizeImageResponse
from spm.msg import SceneGraph

OBJECTS = {"cup": (0.0, -5.0), "book": (20.0, 0.0)}
FIXATIONS = 3


class ScriptedExploration:
    """Answers START b as the exploration and recogniser would: state EXPLORING, FIXATIONS labelled fixations,
    then state DONE and done. commands: (command, base point) as received."""

    def __init__(self):
        self.commands = []
        self.state_pub = rospy.Publisher("exploration/state", ExplorationState, queue_size=5, latch=True)
        self.done_pub = rospy.Publisher("exploration/done", UInt32, queue_size=1, latch=True)
        self.labelled_pub = rospy.Publisher("recognition/labelled_candidates", LabelledCandidateArray, queue_size=20)
        rospy.Subscriber("exploration/command", ExplorationCommand, self.on_command, queue_size=5)
        self.state_pub.publish(ExplorationState(state=ExplorationState.IDLE))

    def on_command(self, msg):
        self.commands.append((msg.command, msg.base_point))
        if msg.command == ExplorationCommand.START:
            threading.Thread(target=self.explore, args=(msg.base_point,), daemon=True).start()

    def explore(self, b):
        self.state_pub.publish(ExplorationState(state=ExplorationState.EXPLORING, base_point=b))
        for k in range(FIXATIONS):
            time.sleep(0.1)
            msg = LabelledCandidateArray(fixation_index=k, base_point=b, backbone="scripted")
            msg.header.stamp = rospy.Time.now()
            for i, (label, (pan, tilt)) in enumerate(sorted(OBJECTS.items())):
                c = ObjectCandidate(id=i, pan=math.radians(pan - 10.0 * b), tilt=math.radians(tilt))
                msg.candidates.append(LabelledCandidate(candidate=c, label=label, probability=0.9, feature=[1.0, i]))
            self.labelled_pub.publish(msg)
        done = ExplorationState(state=ExplorationState.DONE, base_point=b, fixations=FIXATIONS, reason="max_movements")
        self.state_pub.publish(done)
        self.done_pub.publish(UInt32(b))


class PlaceMissionTest(unittest.TestCase):
    def test_two_base_points_explored_merged_and_stored(self):
        robot = ScriptedExploration()
        time.sleep(3.0)  # the exploration and the place model are up; the recogniser's model still loads
        self.assertEqual(robot.commands, [], "no base point before the recogniser serves")
        rospy.Service("recognize_image", RecognizeImage, lambda req: RecognizeImageResponse(success=False))
        graphs = []
        rospy.Subscriber("spm/graph", SceneGraph, graphs.append)
        next_pub = rospy.Publisher("mission/next", UInt32, queue_size=1)
        deadline = time.time() + 60
        while time.time() < deadline and not any(g.base_point == 1 for g in graphs):
            time.sleep(0.1)
        start = ExplorationCommand.START
        self.assertEqual(robot.commands[:1], [(start, 0)])
        time.sleep(1.0)
        self.assertEqual(robot.commands, [(start, 0)], "the mission waits for the operator before base point 1")
        next_pub.publish(UInt32(1))
        while time.time() < deadline and not any(g.base_point == 2 for g in graphs):
            time.sleep(0.1)
        self.assertEqual(robot.commands, [(start, 0), (start, 1)])
        last = [g for g in graphs if g.base_point == 2][-1]
        self.assertEqual(sorted(n.label for n in last.nodes), sorted(OBJECTS))  # the 10 deg turn registered
        self.assertTrue(all(n.observations == 2 * FIXATIONS for n in last.nodes))
        database = Path(rospy.get_param("/spm/database"))
        for suffix in ("", "-wal", "-shm"):
            Path(f"{database}{suffix}").unlink(missing_ok=True)


if __name__ == "__main__":
    rospy.init_node("place_mission_test")
    rostest.rosrun("spm", "mission_rostest", PlaceMissionTest, sys.argv)
