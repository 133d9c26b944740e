"""Gaze control of the pan-tilt head: LookAt goals -> rate-limited incremental setpoints, settling, outcomes.

The thesis moves the head by an "incremental goal viewing direction": the firmware is never handed a far target
at once, but a setpoint that walks toward the goal at a bounded rate, so both axes arrive together and the PD loop
stays in its linear range. All angles in radians, times in seconds.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from apes_common.geometry import angular_distance


@dataclass(frozen=True)
class GazeParams:
    """Gaze-control parameters (config/head.yaml holds the same defaults, in degrees)."""

    max_rate_deg_s: float = 120.0  # setpoint slew rate along the (pan, tilt) line
    tolerance_deg: float = 0.5  # reached when the measured direction is this close to the goal
    settle_speed_deg_s: float = 3.0  # settled when slower than this ...
    settle_time_s: float = 0.1  # ... for this long while within tolerance (see LookAtTracker.update)
    timeout_s: float = 6.0  # a goal not settled by then fails with reason 'timeout'
    pan_limits_deg: tuple[float, float] = (-90.0, 90.0)
    tilt_limits_deg: tuple[float, float] = (-90.0, 90.0)

    def clamp(self, pan: float, tilt: float) -> tuple[float, float, bool]:
        """The direction clamped into the head's limits, and whether it had to be."""
        lo_p, hi_p = (math.radians(x) for x in self.pan_limits_deg)
        lo_t, hi_t = (math.radians(x) for x in self.tilt_limits_deg)
        cp, ct = min(max(pan, lo_p), hi_p), min(max(tilt, lo_t), hi_t)
        return cp, ct, (cp, ct) != (pan, tilt)


def step_toward(current: tuple[float, float], goal: tuple[float, float], max_step: float) -> tuple[float, float]:
    """Move from current toward goal along the straight (pan, tilt) line by at most max_step radians."""
    dp, dt = goal[0] - current[0], goal[1] - current[1]
    dist = math.hypot(dp, dt)
    if dist <= max_step or dist == 0.0:
        return goal
    s = max_step / dist
    return current[0] + dp * s, current[1] + dt * s


@dataclass
class LookAtOutcome:
    reached: bool
    settled: bool
    pan: float
    tilt: float
    error: float
    reason: str = ""


class LookAtTracker:
    """One LookAt goal: the incremental setpoint and the settle check, stepped by the node's control timer."""

    def __init__(
        self,
        params: GazeParams,
        goal: tuple[float, float],
        start_setpoint: tuple[float, float],
        now: float,
        tolerance: float = 0.0,
        timeout: float = 0.0,
    ):
        pan, tilt, self.clamped = params.clamp(*goal)
        self.params = params
        self.goal = (pan, tilt)
        self.setpoint = start_setpoint
        self.tolerance = tolerance if tolerance > 0 else math.radians(params.tolerance_deg)
        self.deadline = now + (timeout if timeout > 0 else params.timeout_s)
        self._window: deque[tuple[float, float, float]] = deque()  # (t, pan, tilt) within tolerance, newest last
        self._still_since: float | None = None
        self._last_step_time = now

    def distance(self, measured: tuple[float, float]) -> float:
        return float(angular_distance(measured[0], measured[1], self.goal[0], self.goal[1]))

    def update(self, now: float, measured: tuple[float, float] | None) -> LookAtOutcome | None:
        """Advance the setpoint to `now`; an outcome once the goal has settled or failed, else None.

        measured is None when no fresh head state exists (then the goal can only time out).

        Settled: the setpoint has arrived, and for settle_time_s every measurement lay within tolerance and all of
        them within a band of settle_speed x settle_time (peak to peak, per axis, combined): the head moved slower
        than settle_speed on average over that time. Judged over the window, not from one sample to the next: a
        potentiometer reading that flickers by one ADC step (0.2 deg on the APES head) at 50 Hz is 10 deg/s
        between two samples, and would keep a head that stands still from ever settling."""
        dt = max(0.0, now - self._last_step_time)
        self._last_step_time = now
        self.setpoint = step_toward(self.setpoint, self.goal, math.radians(self.params.max_rate_deg_s) * dt)
        if measured is not None:
            within = self.distance(measured) <= self.tolerance and self.setpoint == self.goal
            if within:
                self._still_since = now if self._still_since is None else self._still_since
                self._window.append((now, measured[0], measured[1]))
                horizon = now - self.params.settle_time_s + 1e-9
                while len(self._window) > 1 and self._window[1][0] <= horizon:
                    self._window.popleft()  # keep one sample at or before the window's start
                held = now - self._still_since >= self.params.settle_time_s - 1e-9  # 1e-9: sums of 1/rate steps
                if held and self._band() <= math.radians(self.params.settle_speed_deg_s * self.params.settle_time_s):
                    return LookAtOutcome(True, True, measured[0], measured[1], self.distance(measured))
            else:
                self._still_since = None
                self._window.clear()
        if now >= self.deadline:
            return self.fail("timeout", measured)
        return None

    def _band(self) -> float:
        pans = [p for _, p, _ in self._window]
        tilts = [q for _, _, q in self._window]
        return math.hypot(max(pans) - min(pans), max(tilts) - min(tilts))

    def fail(self, reason: str, measured: tuple[float, float] | None) -> LookAtOutcome:
        pan, tilt = measured if measured is not None else (math.nan, math.nan)
        err = self.distance(measured) if measured is not None else math.nan
        reached = measured is not None and err <= self.tolerance
        return LookAtOutcome(reached, False, pan, tilt, err, reason)


def telemetry_reading(msg) -> tuple[tuple[float, float], list[str]]:
    """The measured (pan, tilt) rad and the faults ("watchdog", "overcurrent") of an apes_arduino/HeadTelemetry (read
    by field name); ValueError (one line) for an angle that is non-finite or beyond half a turn (a corrupt reading:
    the head's range is +-90 deg, and the node would hold the head there)."""
    pan, tilt = float(msg.pan), float(msg.tilt)
    if not (abs(pan) <= math.pi and abs(tilt) <= math.pi):  # NaN fails too
        raise ValueError(f"head telemetry pan {pan}, tilt {tilt} rad: non-finite or beyond half a turn")
    return (pan, tilt), [n for n, on in (("watchdog", msg.watchdog), ("overcurrent", msg.overcurrent)) if on]


class IdealHead:
    """A kinematic head for fast tests: each axis follows its setpoint at up to max_speed, exactly, no dynamics."""

    def __init__(self, max_speed_deg_s: float = 180.0, start: tuple[float, float] = (0.0, 0.0)):
        self.max_speed = math.radians(max_speed_deg_s)
        self.pan, self.tilt = start

    def step(self, setpoint: tuple[float, float], dt: float) -> tuple[float, float]:
        lim = self.max_speed * dt
        self.pan += min(max(setpoint[0] - self.pan, -lim), lim)
        self.tilt += min(max(setpoint[1] - self.tilt, -lim), lim)
        return self.pan, self.tilt
