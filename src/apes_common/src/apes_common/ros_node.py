"""What every node does the same way: start-up, a bad parameter at start-up, diagnostics, shutdown.

The one module of the libraries besides the `*_msgs.py` message adapters that imports rospy: it is the ROS edge
of a node, written once so that the nodes keep only their wiring.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import diagnostic_updater
import rospy

from apes_common.params import ParameterError


def one_line(err: BaseException) -> str:
    """The first line of an error's message (its type's name when it has none)."""
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def run_node(name: str, make: Callable[[], Any], errors: tuple[type[BaseException], ...] = ()) -> Any:
    """Start the node `name`, build it with make(), then run it until shutdown.

    A bad parameter or input at start-up (ParameterError, ValueError or one of `errors`) is one fatal log line and
    exit status 1, which roslaunch's respawn retries. The node's `shutdown()` runs once at shutdown, when it has one;
    its `spin()` runs, when it has one (else rospy.spin(); a node whose make() runs a whole task and returns None
    just ends)."""
    rospy.init_node(name)
    try:
        node = make()
    except (ParameterError, ValueError, *errors) as err:
        rospy.logfatal("%s: %s", name, one_line(err))
        raise SystemExit(1) from None
    if node is None:
        return None
    shutdown = getattr(node, "shutdown", None)
    if callable(shutdown):
        rospy.on_shutdown(shutdown)
    spin = getattr(node, "spin", None)
    (spin if callable(spin) else rospy.spin)()
    return node


def diagnostics(
    task: str, hardware_id: str, fill: Callable[[diagnostic_updater.DiagnosticStatusWrapper], None], period_s=1.0
) -> diagnostic_updater.Updater:
    """/diagnostics of one task through diagnostic_updater, every period_s: fill(stat) sets stat.summary(level,
    message) and stat.add(key, value)."""
    updater = diagnostic_updater.Updater()
    updater.setHardwareID(hardware_id)
    updater.add(task, fill)
    # force_update: update() would skip a tick whenever the timer fires a moment before the updater's own period.
    rospy.Timer(rospy.Duration(period_s), lambda _event: updater.force_update())
    return updater
