"""The parameters of the apes_arduino nodes. Each default is written here once; config/*.yaml equals them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least


@dataclass(frozen=True)
class BridgeParams:
    """arduino_bridge. port: the Arduino (prefer /dev/serial/by-id/usb-Arduino...; in simulation the harness's pty
    link); retry_s: reopen attempts while the port is gone; ping_period_s: keep-alive for the firmware's 500 ms
    watchdog and the round-trip measurement; telemetry_timeout_s: no telemetry this long puts diagnostics at ERROR."""

    port: str = "/dev/ttyACM0"
    baud: int = 115200
    retry_s: float = 0.2
    ping_period_s: float = 0.2
    telemetry_timeout_s: float = 0.5

    def __post_init__(self):
        require_at_least(self, ("baud", "retry_s", "ping_period_s", "telemetry_timeout_s"), strict=True)


@dataclass(frozen=True)
class SimavrHeadParams:
    """simavr_head. rtf: simulated real-time factor (0 = as fast as the host runs); link: the stable symlink to the
    simulator's pty ('' = $ROS_HOME/apes_head_tty); extra_args: further pantilt_sim options (e.g. '--noise-mv 3')."""

    rtf: float = 1.0
    link: str = ""
    extra_args: str = ""

    def __post_init__(self):
        require_at_least(self, ("rtf",))
