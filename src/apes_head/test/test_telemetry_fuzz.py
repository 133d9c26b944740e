"""The bad-input corpus of head/telemetry (apes_arduino/HeadTelemetry) as the head controller reads it: NaN, infinite
and out-of-range angles (hypothesis) give the measured direction and faults or one error line, never another
exception, and what is taken drives a LookAt goal to an outcome."""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apes_common.fuzzing import messages
from apes_head.gaze import GazeParams, LookAtTracker, telemetry_reading

HeadTelemetry = messages("apes_arduino").HeadTelemetry

FLOATS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, math.pi, -math.pi, 3.2, 1e300, math.nan, math.inf, -math.inf]
)


@st.composite
def telemetry(draw):
    return HeadTelemetry(
        mcu_time_ms=draw(st.integers(0, 2**32 - 1)),
        pan=draw(FLOATS),
        tilt=draw(FLOATS),
        target_pan=draw(FLOATS),
        target_tilt=draw(FLOATS),
        pwm_pan=draw(st.integers(-(2**15), 2**15 - 1)),
        pwm_tilt=draw(st.integers(-(2**15), 2**15 - 1)),
        current_pan=draw(FLOATS),
        current_tilt=draw(FLOATS),
        watchdog=draw(st.booleans()),
        overcurrent=draw(st.booleans()),
        flags=draw(st.integers(0, 2**16 - 1)),
    )


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    stream=st.lists(telemetry(), min_size=1, max_size=8),
    goal=st.tuples(FLOATS, FLOATS).filter(
        lambda g: all(math.isfinite(a) for a in g)  # the action server refuses a non-finite goal itself
    ),
)
def test_telemetry_gives_a_measurement_or_one_error_line_and_a_goal_goes_on(stream, goal):
    params = GazeParams()
    tracker, measured = None, None
    for t, msg in enumerate(stream):
        try:
            measured, faults = telemetry_reading(msg)
        except ValueError as err:
            assert str(err) and "\n" not in str(err)
            assert not (abs(msg.pan) <= math.pi and abs(msg.tilt) <= math.pi)
            continue  # the node keeps its last measurement
        assert all(math.isfinite(a) for a in measured)
        assert set(faults) <= {"watchdog", "overcurrent"} and ("watchdog" in faults) == msg.watchdog
        if tracker is None:  # the first goal starts at the head's hold setpoint: the measurement
            tracker = LookAtTracker(params, goal, measured, now=0.0, timeout=5.0)
        outcome = tracker.update(0.02 * (t + 1), measured)
        assert all(math.isfinite(a) for a in tracker.setpoint)
        if outcome is not None:
            assert math.isfinite(outcome.error) and outcome.settled in (True, False)
    if tracker is not None:
        assert tracker.update(10.0, measured) is not None  # times out at the latest
