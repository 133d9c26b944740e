"""Gaze control: incremental setpoints, settling and outcomes on hand-computed cases."""

import math

import pytest

from apes_head.gaze import GazeParams, IdealHead, LookAtTracker, step_toward

D = math.radians


def test_step_toward_moves_along_the_line_by_at_most_the_step():
    p, t = step_toward((0.0, 0.0), (3.0, 4.0), 1.0)
    assert (p, t) == pytest.approx((0.6, 0.8))
    assert step_toward((0.0, 0.0), (0.3, 0.4), 1.0) == (0.3, 0.4)


def test_goals_outside_the_limits_are_clamped():
    params = GazeParams()
    tr = LookAtTracker(params, (D(120), D(-100)), (0.0, 0.0), now=0.0)
    assert tr.clamped
    assert tr.goal == pytest.approx((D(90), D(-90)))


def _simulate(params, goal, head, rate=50.0, until=10.0, measure=True):
    tr = LookAtTracker(params, goal, (head.pan, head.tilt), now=0.0)
    t, setpoints = 0.0, []
    while t < until:
        t += 1.0 / rate
        meas = head.step(tr.setpoint, 1.0 / rate) if measure else None
        out = tr.update(t, meas)
        setpoints.append(tr.setpoint)
        if out is not None:
            return out, t, setpoints
    return None, t, setpoints


def test_setpoint_slews_at_the_rate_and_both_axes_arrive_together():
    params = GazeParams(max_rate_deg_s=60.0)
    out, t, sps = _simulate(params, (D(30), D(-10)), IdealHead(max_speed_deg_s=1000.0))
    assert out.reached and out.settled and out.reason == ""
    dist = math.hypot(30, 10)
    # The setpoint needs dist / rate seconds; the settle check adds settle_time.
    assert t == pytest.approx(dist / 60.0 + params.settle_time_s, abs=0.06)
    for (p0, q0), (p1, q1) in zip(sps, sps[1:], strict=False):
        assert math.hypot(p1 - p0, q1 - q0) <= D(60.0) / 50.0 + 1e-12
        if (p1, q1) != (D(30), D(-10)):
            assert q1 / p1 == pytest.approx(-10 / 30)  # on the straight line from the start


def test_a_head_that_cannot_move_times_out_with_the_reason():
    params = GazeParams(timeout_s=1.0)
    stuck = IdealHead(max_speed_deg_s=0.0)
    out, t, _ = _simulate(params, (D(20), 0.0), stuck)
    assert not out.reached and not out.settled and out.reason == "timeout"
    assert t == pytest.approx(1.0, abs=0.021)
    assert out.error == pytest.approx(D(20))


def test_no_measurement_never_settles():
    out, _, _ = _simulate(GazeParams(timeout_s=0.5), (D(5), 0.0), IdealHead(), measure=False)
    assert out.reason == "timeout" and math.isnan(out.pan)


def test_a_moving_head_inside_tolerance_is_not_settled_yet():
    params = GazeParams(tolerance_deg=5.0, settle_speed_deg_s=1.0, settle_time_s=0.1)
    tr = LookAtTracker(params, (0.0, 0.0), (0.0, 0.0), now=0.0)
    # Oscillating within tolerance at 100 deg/s: never settled.
    for i in range(1, 50):
        assert tr.update(i * 0.02, (D(2.0 * (-1) ** i), 0.0)) is None


def test_a_reading_that_flickers_by_one_adc_step_settles():
    # The firmware head standing still at 63.0/63.2 deg (one potentiometer step) reads 10 deg/s between two samples;
    # over the 0.1 s window it moved 0.2 deg, inside 3 deg/s x 0.1 s = 0.3 deg: settled 0.1 s after the first sample.
    params = GazeParams()
    goal = (D(63.1), D(9.8))
    tr = LookAtTracker(params, goal, goal, now=0.0)
    out, t = None, 0.0
    for i in range(1, 50):
        t = i * 0.02
        out = tr.update(t, (D(63.0 if i % 2 else 63.2), D(9.79)))
        if out is not None:
            break
    assert out is not None and out.settled and out.reached
    assert t == pytest.approx(0.02 + params.settle_time_s)


@pytest.mark.parametrize(("speed_deg_s", "settles"), [(2.0, True), (5.0, False)])
def test_a_slow_drift_inside_tolerance_settles_only_below_the_settle_speed(speed_deg_s, settles):
    params = GazeParams(tolerance_deg=5.0)  # settle speed 3 deg/s over 0.1 s
    tr = LookAtTracker(params, (0.0, 0.0), (0.0, 0.0), now=0.0)
    outs = [tr.update(i * 0.02, (D(-2.0 + speed_deg_s * i * 0.02), 0.0)) for i in range(1, 20)]
    assert any(o is not None and o.settled for o in outs) == settles


def test_ideal_head_limits_speed_per_axis():
    head = IdealHead(max_speed_deg_s=90.0)
    head.step((D(45), D(-3)), 0.1)
    assert (head.pan, head.tilt) == pytest.approx((D(9), D(-3)))
