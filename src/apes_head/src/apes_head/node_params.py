"""The head controller's own parameters, beside GazeParams (apes_head.gaze). Each default is written here once;
config/head.yaml equals them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least

HEAD_BACKENDS = ("firmware", "ideal")


@dataclass(frozen=True)
class HeadParams:
    """The head controller's own parameters (config/head.yaml holds them with GazeParams').

    backend: 'firmware' (apes_arduino's head/telemetry and head/setpoint: the robot's Arduino or its firmware in
    simavr) or 'ideal' (IdealHead in-process). rate_hz: control and joint_states rate. telemetry_timeout_s: head
    state older than this is stale (goals then time out). ideal_max_speed_deg_s: per-axis speed of IdealHead."""

    backend: str = "ideal"
    rate_hz: float = 50.0
    telemetry_timeout_s: float = 0.5
    ideal_max_speed_deg_s: float = 180.0

    def __post_init__(self):
        if self.backend not in HEAD_BACKENDS:
            raise ValueError(f"backend must be one of {HEAD_BACKENDS}, got {self.backend!r}")
        require_at_least(self, ("rate_hz", "telemetry_timeout_s", "ideal_max_speed_deg_s"), strict=True)
