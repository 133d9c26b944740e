"""Child processes stopped as Ctrl-C stops them (a roslaunch, a node, rosbag record)."""

from __future__ import annotations

import signal
import subprocess


def interrupt(proc: subprocess.Popen, timeout_s: float = 10.0) -> int:
    """Send SIGINT (a roslaunch then stops its nodes, rosbag closes its bag), wait up to timeout_s, then SIGKILL;
    returns the exit status."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()
