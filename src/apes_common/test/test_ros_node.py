"""run_node: a bad parameter at start-up is one fatal line and exit 1; a good node runs its spin and its
shutdown after it (rospy's calls replaced by recorders: no master needed)."""

import pytest
import rospy

from apes_common import ros_node
from apes_common.params import ParameterError


@pytest.fixture
def calls(monkeypatch):
    seen = []
    monkeypatch.setattr(rospy, "init_node", lambda name: seen.append(("init", name)))
    monkeypatch.setattr(rospy, "logfatal", lambda fmt, *a: seen.append(("fatal", fmt % a)))
    monkeypatch.setattr(rospy, "on_shutdown", lambda fn: seen.append(("on_shutdown", fn)))
    monkeypatch.setattr(rospy, "spin", lambda: seen.append(("rospy.spin",)))
    return seen


def test_a_bad_parameter_is_one_fatal_line_and_exit_1(calls):
    def make():
        raise ParameterError("unknown parameter 'rate_hzz'\n(the rest of a long message)")

    with pytest.raises(SystemExit) as stop:
        ros_node.run_node("head_controller", make)
    assert stop.value.code == 1
    assert calls == [("init", "head_controller"), ("fatal", "head_controller: unknown parameter 'rate_hzz'")]


def test_an_error_the_node_names_is_fatal_and_others_propagate(calls):
    class PortError(Exception):
        pass

    with pytest.raises(SystemExit):
        ros_node.run_node("bridge", lambda: (_ for _ in ()).throw(PortError("no such port /dev/ttyACM9")), (PortError,))
    assert calls[-1] == ("fatal", "bridge: no such port /dev/ttyACM9")
    with pytest.raises(KeyError):  # a bug is not a parameter error: its traceback shows
        ros_node.run_node("bridge", lambda: {}["x"])


def test_a_node_spins_its_own_loop_and_shuts_down_after_it(calls):
    class Node:
        def spin(self):
            calls.append(("spin",))

        def shutdown(self):
            calls.append(("shutdown",))

    ros_node.run_node("spm", Node)
    assert calls == [("init", "spm"), ("spin",), ("shutdown",)]


def test_a_loop_that_dies_still_shuts_the_node_down(calls):
    class Node:
        def spin(self):
            raise SystemExit(1)  # as simavr_head does when its simulator exits

        def shutdown(self):
            calls.append(("shutdown",))

    with pytest.raises(SystemExit):
        ros_node.run_node("simavr_head", Node)
    assert calls[-1] == ("shutdown",)


def test_a_node_without_spin_uses_rospy_spin_and_a_finished_task_just_ends(calls):
    ros_node.run_node("recognizer", object)
    assert calls[-1] == ("rospy.spin",)
    calls.clear()
    assert ros_node.run_node("place_mission", lambda: None) is None
    assert calls == [("init", "place_mission")]


def test_one_line():
    assert ros_node.one_line(ValueError("first\nsecond")) == "first"
    assert ros_node.one_line(ValueError()) == "ValueError"


def test_kind_warnings_log_each_kind_once(monkeypatch):
    logged = []
    monkeypatch.setattr(rospy, "logwarn", lambda fmt, *a: logged.append(fmt % a))
    warn = ros_node.KindWarnings("discovery")
    assert warn("bad image", "skipped: %s", "8UC3")
    assert not warn("bad image", "skipped: %s", "16UC1")  # the same kind, another detail
    assert warn("bad depth", "depth ignored")
    assert logged == [
        "discovery: skipped: 8UC3 (logged once per kind)",
        "discovery: depth ignored (logged once per kind)",
    ]


def test_private_params_resolve_the_node_namespace(monkeypatch):
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Params:
        rate_hz: float = 10.0

    given = {"rate_hz": 5.0, "state": {"pid": 1}}
    monkeypatch.setattr(rospy, "get_param", lambda key, default=None: dict(given))
    monkeypatch.setattr(rospy, "get_name", lambda: "/simavr_head")
    assert ros_node.private_params(Params, ignore=("state",)) == (Params(5.0),)
    with pytest.raises(ParameterError, match="state"):  # not ignored: an unknown key
        ros_node.private_params(Params)


def test_end_launch_does_nothing_without_a_roslaunch_parent(monkeypatch):
    sent = []
    monkeypatch.setattr(ros_node.os, "kill", lambda pid, sig: sent.append((pid, sig)))
    assert ros_node.end_launch(wait_s=0.1) is False and sent == []  # pytest's parent is no roslaunch


def test_end_launch_sends_sigint_to_a_roslaunch_parent(tmp_path):
    import subprocess
    import sys
    import textwrap

    # a stand-in roslaunch: an executable of that name that starts a node calling end_launch, and records the
    # SIGINT it gets (as roslaunch's handler would start its shutdown)
    child = tmp_path / "node.py"
    child.write_text("from apes_common import ros_node\nprint(ros_node.end_launch(wait_s=0.2))\n")
    launcher = tmp_path / "roslaunch"
    launcher.write_text(
        textwrap.dedent(f"""\
            #!{sys.executable}
            import signal, subprocess, sys
            got = []
            signal.signal(signal.SIGINT, lambda *a: got.append("SIGINT"))
            out = subprocess.run([sys.executable, {str(child)!r}], capture_output=True, text=True).stdout
            print(out.strip(), got)
            """)
    )
    launcher.chmod(0o755)
    out = subprocess.run([str(launcher)], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "True ['SIGINT']", out.stderr


@pytest.fixture
def sim_clock():
    """Simulated time in this process, as /clock would set it (rospy's own setter; no master)."""
    import rospy.rostime as rostime

    saved = (rostime._rostime_initialized, rostime._rostime_current)
    rostime.set_rostime_initialized(True)
    rostime._set_rostime(rospy.Time(1000))
    yield lambda secs: rostime._set_rostime(rospy.Time.from_sec(secs))
    rostime._rostime_initialized, rostime._rostime_current = saved


def _run_clock(set_time, times, wall_s=0.03):
    import time

    for t in times:
        set_time(t)
        time.sleep(wall_s)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")  # the plain timer dying
def test_a_periodic_timer_goes_on_after_simulated_time_jumps_back(sim_clock):
    ticks, plain_ticks = [], []
    timer = ros_node.PeriodicTimer(rospy.Duration(1.0), lambda e: ticks.append(e.current_real.to_sec()))
    plain = rospy.Timer(rospy.Duration(1.0), lambda e: plain_ticks.append(e.current_real.to_sec()))
    try:
        _run_clock(sim_clock, [1000 + 0.5 * k for k in range(1, 9)])  # 4 s of simulated time
        assert len(ticks) >= 3 and len(plain_ticks) >= 3
        _run_clock(sim_clock, [500 + 0.5 * k for k in range(0, 9)])  # the clock jumps 504 s back, runs 4 s
        after = [t for t in ticks if t < 1000]
        assert len(after) >= 3 and after == sorted(after)  # ticking again on the new time
        assert all(t >= 1000 for t in plain_ticks) and not plain.is_alive()  # rospy's own timer died there
    finally:
        timer.shutdown()
        plain.shutdown()
        sim_clock(2000)  # wake the sleeping thread so it sees its shutdown
        timer.join(2.0)  # before the fixture takes simulated time away from it
