"""What every node does the same way: start-up, a bad parameter at start-up, diagnostics, shutdown.

The one module of the libraries besides the `*_msgs.py` message adapters that imports rospy: it is the ROS edge
of a node, written once so that the nodes keep only their wiring.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import diagnostic_updater
import rospy

from apes_common.errors import one_line
from apes_common.params import ParameterError, resolve_dataclasses

__all__ = ["KindWarnings", "PeriodicTimer", "diagnostics", "end_launch", "one_line", "private_params", "run_node"]


def run_node(name: str, make: Callable[[], Any], errors: tuple[type[BaseException], ...] = ()) -> Any:
    """Start the node `name`, build it with make(), then run it until shutdown.

    A bad parameter or input at start-up (ParameterError, ValueError or one of `errors`) is one fatal log line and
    exit status 1, which roslaunch's respawn retries. Then the node's `spin()` runs, when it has one (else
    rospy.spin(); a node whose make() runs a whole task and returns None just ends), and its `shutdown()` after it,
    when it has one: in this thread, once the spin is over, so it never races the node's own loop."""
    rospy.init_node(name)
    try:
        node = make()
    except (ParameterError, ValueError, *errors) as err:
        rospy.logfatal("%s: %s", name, one_line(err))
        raise SystemExit(1) from None
    if node is None:
        return None
    spin = getattr(node, "spin", None)
    try:
        (spin if callable(spin) else rospy.spin)()
    finally:
        shutdown = getattr(node, "shutdown", None)
        if callable(shutdown):
            shutdown()
    return node


def end_launch(wait_s: float = 10.0) -> bool:
    """A node whose task is done ends the roslaunch that started it, as Ctrl-C does (every node stops cleanly, no
    "REQUIRED process has died" banner): SIGINT to its parent when that is roslaunch, then it waits for its own
    shutdown, at most wait_s. False (nothing done) when no roslaunch started it (rosrun, a test)."""
    parent = os.getppid()
    try:
        cmdline = Path(f"/proc/{parent}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False
    if not any(Path(part.decode(errors="replace")).name == "roslaunch" for part in cmdline[:2]):
        return False
    os.kill(parent, signal.SIGINT)
    deadline = time.monotonic() + wait_s
    while not rospy.is_shutdown() and time.monotonic() < deadline:
        time.sleep(0.05)
    return True


def private_params(*classes: type, ignore: tuple[str, ...] = (), **kw) -> tuple:
    """One instance of each params dataclass from the node's ~private parameters (apes_common.params
    .resolve_dataclasses: an unknown key or a value of the wrong kind is a ParameterError); `ignore`: keys of the
    node's private namespace that are not settings (what the node itself publishes there)."""
    given = {k: v for k, v in rospy.get_param("~", {}).items() if k not in ignore}
    return tuple(resolve_dataclasses(given, classes, rospy.get_name(), **kw))


class KindWarnings:
    """A warning logged once per kind of problem; rospy.logwarn_once keys on the calling line, and one line of a
    node may meet several kinds (a bad image, a bad depth image, ...)."""

    def __init__(self, node: str):
        self.node = node
        self.seen: set = set()

    def __call__(self, kind, text: str, *args) -> bool:
        """Log `node: text % args` unless `kind` was logged before; True when it was logged now."""
        if kind in self.seen:
            return False
        self.seen.add(kind)
        rospy.logwarn(f"{self.node}: {text} (logged once per kind)", *args)
        return True


class PeriodicTimer(rospy.Timer):
    """rospy.Timer(period, callback) that survives simulated time jumping back (a bag replayed with --loop, a
    restarted clock): rospy's timer thread ends there with ROSTimeMovedBackwardsException, silently stopping what
    it drove (saves retried, /diagnostics); this one starts its period again from the new time."""

    def run(self):
        while not rospy.core.is_shutdown() and not self._shutdown:
            try:
                return super().run()
            except rospy.exceptions.ROSTimeMovedBackwardsException:
                continue


def diagnostics(
    task: str, hardware_id: str, fill: Callable[[diagnostic_updater.DiagnosticStatusWrapper], None], period_s=1.0
) -> diagnostic_updater.Updater:
    """/diagnostics of one task through diagnostic_updater, every period_s: fill(stat) sets stat.summary(level,
    message) and stat.add(key, value)."""
    updater = diagnostic_updater.Updater()
    updater.setHardwareID(hardware_id)
    updater.add(task, fill)
    # force_update: update() would skip a tick whenever the timer fires a moment before the updater's own period.
    PeriodicTimer(rospy.Duration(period_s), lambda _event: updater.force_update())
    return updater
