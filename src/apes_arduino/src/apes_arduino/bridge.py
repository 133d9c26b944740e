"""The host side of the pan-tilt link: decodes what the firmware sends, forwards targets and gains, keeps the
firmware's watchdog fed with pings, measures the round trip, and counts everything for diagnostics.

Pure Python over a `SerialLink` (or anything with read()/write()/connects); the ROS node only converts messages.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from apes_arduino import protocol
from apes_arduino.node_params import BridgeParams

MAX_TARGET_DEG = 9999.99  # a target field holds +-999999 centidegrees (the firmware clamps to its limits)


def target_error(pan_rad: float, tilt_rad: float) -> str:
    """Why a setpoint cannot be sent, in one line; "" when it can (finite, within the wire's range)."""
    for name, value in (("pan", pan_rad), ("tilt", tilt_rad)):
        if not math.isfinite(value):
            return f"non-finite setpoint {name} {value}"
        if abs(math.degrees(value)) > MAX_TARGET_DEG:  # encode_target would raise
            return f"setpoint {name} {value:g} rad beyond the wire's +-{MAX_TARGET_DEG:g} deg"
    return ""


@dataclass
class BridgeStats:
    frames_good: int = 0  # frames decoded, over all connections
    frames_bad: int = 0  # rejected frames (checksum, truncated, oversized) + malformed, over all connections
    junk_bytes: int = 0
    naks: int = 0
    targets_sent: int = 0
    targets_rejected: int = 0  # non-finite or out-of-range targets never sent
    connects: int = 0
    rtt_ms: float = math.nan  # last command -> ACK round trip
    last_nak: str = ""


class HeadBridge:
    """The bridge over one link. params: the arduino_bridge node's (its ping_period_s; None: the shipped ones);
    clock: monotonic seconds (a test's clock)."""

    def __init__(self, link, params: BridgeParams | None = None, clock: Callable[[], float] = time.monotonic):
        self.link = link
        self.ping_period_s = (params or BridgeParams()).ping_period_s
        self.clock = clock
        self.decoder = protocol.FrameDecoder()
        self.stats = BridgeStats()
        self._closed_stats = protocol.DecoderStats()  # counters of earlier connections
        self._connects_seen = 0
        self._ping_sent_at: float | None = None
        self._next_ping = 0.0
        self._write_lock = threading.Lock()
        self.muted = False  # fault injection: the host goes silent (no pings, no targets)
        # The firmware's clock (its latest telemetry) at the last frame written: where the firmware's watchdog counts
        # from, as near as the host can tell (the telemetry lags the firmware by one transit). None before any.
        self.last_write_mcu_ms: int | None = None
        self.telemetry: protocol.Telemetry | None = None
        self.telemetry_time: float | None = None
        self.status: protocol.Status | None = None
        self.version: protocol.Version | None = None
        self._replies: list = []
        self._reply_cond = threading.Condition()

    @property
    def connected(self) -> bool:
        return self.link.is_open

    def poll(self) -> list:
        """Read and decode what arrived; returns the decoded frames. Never raises."""
        data = self.link.read()
        if self.link.connects != self._connects_seen:
            # A new connection (Arduino reset, cable, restarted simulator): a half frame of the old one means nothing.
            self._connects_seen = self.link.connects
            self._retire_decoder()
        frames = self.decoder.feed(data) if data else []
        now = self.clock()
        for fr in frames:
            if isinstance(fr, protocol.Telemetry):
                self.telemetry, self.telemetry_time = fr, now
            elif isinstance(fr, protocol.Status):
                self.status = fr
            elif isinstance(fr, protocol.Version):
                self.version = fr
            elif isinstance(fr, protocol.Ack) and fr.command == "PING" and self._ping_sent_at is not None:
                self.stats.rtt_ms = (now - self._ping_sent_at) * 1e3
                self._ping_sent_at = None
            elif isinstance(fr, protocol.Nak):
                self.stats.naks += 1
                self.stats.last_nak = f"{fr.command}: {fr.reason}"
            if isinstance(fr, (protocol.Ack, protocol.Nak, protocol.Gains)):
                with self._reply_cond:
                    self._replies.append(fr)
                    del self._replies[:-16]
                    self._reply_cond.notify_all()
        self._update_stats()
        return frames

    def _retire_decoder(self) -> None:
        s, c = self.decoder.stats, self._closed_stats
        for name in ("frames", "cksum", "trunc", "long", "junk", "malformed", "unknown"):
            setattr(c, name, getattr(c, name) + getattr(s, name))
        self.decoder = protocol.FrameDecoder()

    def _update_stats(self) -> None:
        s, c = self.decoder.stats, self._closed_stats
        self.stats.frames_good = s.frames + c.frames
        self.stats.frames_bad = s.bad + c.bad + s.malformed + c.malformed
        self.stats.junk_bytes = s.junk + c.junk
        self.stats.connects = self.link.connects

    def _write(self, data: bytes) -> bool:
        if self.muted:
            return False
        with self._write_lock:
            ok = self.link.write(data)
            if ok and self.telemetry is not None:
                self.last_write_mcu_ms = self.telemetry.t_ms
            return ok

    def send_target(self, pan_rad: float, tilt_rad: float) -> bool:
        """Forward a setpoint; non-finite and out-of-range values (target_error) are refused (and counted), never
        sent."""
        if target_error(pan_rad, tilt_rad):
            self.stats.targets_rejected += 1
            return False
        ok = self._write(protocol.encode_target(math.degrees(pan_rad), math.degrees(tilt_rad)))
        self.stats.targets_sent += ok
        return ok

    def tick(self) -> None:
        """Periodic work: a ping keeps the watchdog fed while no targets flow and measures the round trip."""
        now = self.clock()
        if now >= self._next_ping:
            self._next_ping = now + self.ping_period_s
            if self._write(protocol.encode_ping()):
                self._ping_sent_at = now

    def request(self, data: bytes, command: str, timeout_s: float = 1.0):
        """Send a command and wait (while another thread polls) for its ACK/NAK or reply; None on timeout."""
        with self._reply_cond:
            self._replies.clear()
        if not self._write(data):
            return None
        deadline = self.clock() + timeout_s
        with self._reply_cond:
            while True:
                for fr in self._replies:
                    if getattr(fr, "command", None) == command or (command == "GQ" and isinstance(fr, protocol.Gains)):
                        return fr
                left = deadline - self.clock()
                if left <= 0:
                    return None
                self._reply_cond.wait(left)

    def set_gains(self, axis: str, kp: float, kd: float, kff: float, deadband: int, vmax_dps: int) -> tuple[bool, str]:
        """Set one axis ('pan'/'tilt') or both (''); (success, message)."""
        axes = {"pan": ["P"], "tilt": ["T"], "": ["P", "T"]}.get(axis)
        if axes is None:
            return False, f"axis must be 'pan', 'tilt' or '', got '{axis}'"
        for a in axes:
            try:
                frame = protocol.encode_gains(a, kp, kd, kff, deadband, vmax_dps)
            except ValueError as err:
                return False, str(err)
            reply = self.request(frame, "GAIN")
            if reply is None:
                return False, "no answer from the firmware"
            if isinstance(reply, protocol.Nak):
                return False, f"firmware refused: {reply.reason}"
        return True, ""
