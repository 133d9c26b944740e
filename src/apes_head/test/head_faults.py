#!/usr/bin/env python3
"""rostest, hardware in the loop (the real firmware in simavr): the head survives the faults of a real serial link.

- killing the simulated Arduino (the harness process) makes apes_arduino reconnect, and the next goal succeeds;
- garbage injected into the serial line does not disturb a running goal, and is counted as bad frames;
- when the host goes silent, the firmware's watchdog acts within 500 ms (measured on the firmware's own clock).
"""

import math
import os
import signal
import sys
import threading
import time
import unittest

import actionlib
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Bool

from apes_arduino.msg import HeadTelemetry
from apes_head.msg import LookAtAction, LookAtGoal

TOL = math.radians(0.5)


class HeadFaults(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = actionlib.SimpleActionClient("look_at", LookAtAction)
        assert cls.client.wait_for_server(rospy.Duration(30.0))
        cls.telemetry = []
        cls.diag = {}
        rospy.Subscriber("head/telemetry", HeadTelemetry, lambda m: cls.telemetry.append((time.time(), m)))
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diag)
        cls.mute = rospy.Publisher("head/mute", Bool, queue_size=1, latch=True)
        deadline = time.time() + 30
        while not cls.telemetry and time.time() < deadline:
            time.sleep(0.1)
        # Every test reads the telemetry: without any, fail here rather than pass on empty lists.
        if not cls.telemetry:
            raise AssertionError("no head/telemetry within 30 s: is the bridge talking to the simulated Arduino?")

    @classmethod
    def on_diag(cls, msg):
        for st in msg.status:
            if st.name.startswith("arduino_bridge:"):  # diagnostic_updater: "<node>: <task>"
                cls.diag = {kv.key: kv.value for kv in st.values}

    def look(self, pan_deg, tilt_deg, timeout=30.0):
        self.client.send_goal(LookAtGoal(pan=math.radians(pan_deg), tilt=math.radians(tilt_deg)))
        self.assertTrue(self.client.wait_for_result(rospy.Duration(timeout)), "no result")
        return self.client.get_result()

    def wait_for(self, pred, timeout, what):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if pred():
                return
            time.sleep(0.02)
        self.fail(f"timed out waiting for {what}")

    def test_1_reconnects_after_the_arduino_resets(self):
        res = self.look(20.0, 5.0)
        self.assertTrue(res.settled, res.reason)
        pid = rospy.get_param("/simavr_head/state/pid")
        os.kill(pid, signal.SIGKILL)  # the simulated Arduino dies; simavr_head respawns a fresh one on a new pty
        killed_at = time.time()
        old_clock_ms = self.telemetry[-1][1].mcu_time_ms
        self.wait_for(lambda: rospy.get_param("/simavr_head/state/pid", pid) != pid, 30.0, "a new simulator")
        restarted_at = time.time()

        # The new firmware's telemetry: its clock starts again from boot. (What the old one had sent before it died
        # may still arrive after the kill.)
        def rebooted():
            return [t for t, m in self.telemetry if t > killed_at and m.mcu_time_ms < old_clock_ms]

        self.wait_for(rebooted, 10.0, "telemetry from the restarted firmware")
        # How fast it reconnects is `./apes bench head`'s to measure (no wall-clock assert here): the new firmware's
        # telemetry came, and the head obeys it.
        first = rebooted()[0]
        print(f"head_faults: telemetry {first - restarted_at:.3f} s after the new simulator", flush=True)
        res = self.look(-30.0, 10.0)
        self.assertTrue(res.reached and res.settled, res.reason)
        self.assertLess(res.error, TOL)

    def test_2_garbage_does_not_disturb_a_running_goal(self):
        res = self.look(0.0, 0.0)
        self.assertTrue(res.settled, res.reason)
        self.wait_for(lambda: "frames_bad" in self.diag, 5.0, "diagnostics")
        port = rospy.get_param("/arduino_bridge/port")
        stop = threading.Event()

        def inject():
            fd = os.open(port, os.O_WRONLY | os.O_NOCTTY)
            junk = [
                b"$PTTGT,9000,9000*00\r\n",
                b"\x00\xff$PT\r\n",
                b"$PTTGT,1000",
                b"$" + b"A" * 120 + b"\r\n",
                b"*7\r\n$$$\r\n",
            ]
            i = 0
            while not stop.is_set():
                os.write(fd, junk[i % len(junk)])
                i += 1
                time.sleep(0.03)
            os.close(fd)

        injector = threading.Thread(target=inject, daemon=True)
        injector.start()
        goal_at = time.time()
        res = self.look(30.0, -10.0)
        stop.set()
        injector.join()
        self.assertTrue(res.reached and res.settled, res.reason)
        self.assertLess(res.error, TOL)
        # The garbage was rejected by the firmware, never acted on: every target the firmware held during the goal
        # lay on the setpoint's way from (0, 0) to (30, -10) deg, never at the bad TGT's (90, 90), and the last is the
        # goal. (The setpoint ramps at max_rate_deg_s and reaches the goal only a little before the head settles, so
        # the telemetry is read until after the result.)
        done_at = time.time()
        self.wait_for(lambda: self.telemetry[-1][0] > done_at + 0.1, 2.0, "telemetry after the goal")
        during = [m for t, m in self.telemetry if t > goal_at]
        self.assertGreaterEqual(len(during), 10, "fewer than 10 telemetry messages during the goal to check")
        off_way = [
            (round(math.degrees(m.target_pan), 2), round(math.degrees(m.target_tilt), 2))
            for m in during
            if not (-0.01 <= m.target_pan <= math.radians(30.0) + 0.01)
            or not (-math.radians(10.0) - 0.01 <= m.target_tilt <= 0.01)
        ]
        self.assertEqual(off_way, [], "targets off the way to the goal (deg): the garbage was acted on")
        at_goal = next(t for t, m in self.telemetry if t > goal_at and abs(m.target_pan - math.radians(30.0)) < 0.01)
        print(f"head_faults: the target reached the goal {done_at - at_goal:.3f} s before the result", flush=True)
        self.assertAlmostEqual(during[-1].target_pan, math.radians(30.0), delta=0.01)
        self.assertAlmostEqual(during[-1].target_tilt, math.radians(-10.0), delta=0.01)

        # The firmware counted the bad frames: its next status reply (the bridge pings every ping_period_s) brings
        # the counts to the diagnostics; waited for, not timed, as a loaded machine may be slow.
        def bad_frames_counted():
            return int(self.diag.get("mcu_rx_cksum", 0)) + int(self.diag.get("mcu_rx_trunc", 0)) > 0

        self.wait_for(bad_frames_counted, 15.0, "the firmware's count of bad frames in the diagnostics")

    def test_3_watchdog_acts_within_500_ms_of_host_silence(self):
        res = self.look(10.0, 0.0)
        self.assertTrue(res.settled, res.reason)
        time.sleep(0.3)
        self.assertFalse(self.telemetry[-1][1].watchdog)
        self.mute.publish(Bool(True))
        muted_at = time.time()
        self.wait_for(lambda: self.telemetry[-1][1].watchdog, 5.0, "the watchdog flag")
        # On the firmware's clock: where the bridge last wrote (its latest telemetry then) vs the first flagged
        # telemetry. The bridge's own reference, so that this process's delays in receiving do not count.
        self.wait_for(lambda: "host_silent_since_mcu_ms" in self.diag, 5.0, "the bridge's silence in diagnostics")
        silent_since = int(self.diag["host_silent_since_mcu_ms"])
        flagged = next((m for t, m in self.telemetry if t > muted_at and m.watchdog), None)
        self.assertIsNotNone(flagged, "no telemetry with the watchdog flag after the host went silent")
        dt_ms = flagged.mcu_time_ms - silent_since
        print(f"head_faults: watchdog flag {dt_ms} ms (firmware clock) after the host's last frame", flush=True)
        self.assertLessEqual(dt_ms, 500 + 20 + 60)  # watchdog period + one telemetry period + the transits
        self.assertGreaterEqual(dt_ms, 500 - 20)  # the bridge's latest telemetry lags the firmware by up to a period
        # Holding: the head stays where it was.
        self.assertAlmostEqual(flagged.pan, math.radians(10.0), delta=TOL)
        self.mute.publish(Bool(False))
        self.wait_for(lambda: not self.telemetry[-1][1].watchdog, 5.0, "the watchdog to clear")
        res = self.look(0.0, 0.0)
        self.assertTrue(res.settled, res.reason)


if __name__ == "__main__":
    rospy.init_node("head_faults")
    rostest.rosrun("apes_head", "head_faults", HeadFaults, sys.argv)
