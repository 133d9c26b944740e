"""Gaze control of the pan-tilt head: LookAt goals -> rate-limited incremental setpoints, settling, outcomes.

The thesis moves the head by an "incremental goal viewing direction": the firmware is never handed a far target
at once, but a setpoint that walks toward the goal at a bounded rate, so both axes arrive together and the PD loop
stays in its linear range. All angles in radians, times in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from attentive_robot.geometry import angular_distance


@dataclass(frozen=True)
class GazeParams:
    """Gaze-control parameters (config/head.yaml holds the same defaults, in degrees)."""

    max_rate_deg_s: float = 120.0  # setpoint slew rate along the (pan, tilt) line
    tolerance_deg: float = 0.5  # reached when the measured direction is this close to the goal
    settle_speed_deg_s: float = 3.0  # settled when slower than this ...
    settle_time_s: float = 0.1  # ... for this long while within tolerance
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
        self._last: tuple[float, float, float] | None = None
        self._still_since: float | None = None
        self._last_step_time = now

    def distance(self, measured: tuple[float, float]) -> float:
        return float(angular_distance(measured[0], measured[1], self.goal[0], self.goal[1]))

    def update(self, now: float, measured: tuple[float, float] | None) -> LookAtOutcome | None:
        """Advance the setpoint to `now`; an outcome once the goal has settled or failed, else None.

        measured is None when no fresh head state exists (then the goal can only time out)."""
        dt = max(0.0, now - self._last_step_time)
        self._last_step_time = now
        self.setpoint = step_toward(self.setpoint, self.goal, math.radians(self.params.max_rate_deg_s) * dt)
        if measured is not None:
            speed = 0.0
            if self._last is not None and now > self._last[0]:
                t0, p0, q0 = self._last
                speed = float(angular_distance(p0, q0, measured[0], measured[1])) / (now - t0)
            self._last = (now, measured[0], measured[1])
            within = self.distance(measured) <= self.tolerance and self.setpoint == self.goal
            if within and speed <= math.radians(self.params.settle_speed_deg_s):
                self._still_since = now if self._still_since is None else self._still_since
                if now - self._still_since >= self.params.settle_time_s:
                    return LookAtOutcome(True, True, measured[0], measured[1], self.distance(measured))
            else:
                self._still_since = None
        if now >= self.deadline:
            return self.fail("timeout", measured)
        return None

    def fail(self, reason: str, measured: tuple[float, float] | None) -> LookAtOutcome:
        pan, tilt = measured if measured is not None else (math.nan, math.nan)
        err = self.distance(measured) if measured is not None else math.nan
        reached = measured is not None and err <= self.tolerance
        return LookAtOutcome(reached, False, pan, tilt, err, reason)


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
