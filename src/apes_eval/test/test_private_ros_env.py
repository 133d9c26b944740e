"""A simulated mission's ROS graph binds to the loopback interface only, whatever the user's ROS_IP/ROS_HOSTNAME
(rosgraph, which rospy and the master bind with, decides: checked in a process with that environment)."""

import os
import subprocess
import sys

import pytest

from apes_eval.replay import private_ros_env

PROBE = "import rosgraph.network as n; print(n.get_bind_address(), n.get_host_name())"


@pytest.mark.parametrize("user", [{"ROS_IP": "10.1.2.3"}, {"ROS_HOSTNAME": "robot.local"}, {}])
def test_the_private_graph_binds_to_localhost(monkeypatch, user):
    for key in ("ROS_IP", "ROS_HOSTNAME"):
        monkeypatch.delenv(key, raising=False)
    for key, value in user.items():
        monkeypatch.setenv(key, value)
    env = private_ros_env(23456)
    assert env["ROS_MASTER_URI"] == "http://localhost:23456" and "ROS_IP" not in env
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["127.0.0.1", "localhost"]
    if user:  # the user's own setting would have bound elsewhere
        mine = subprocess.run([sys.executable, "-c", PROBE], env=dict(os.environ), capture_output=True, text=True)
        assert mine.stdout.split()[0] == "0.0.0.0"
