"""Pure-Python codec for the APES pan-tilt head serial protocol (no rospy).

Frames are NMEA-like ASCII lines: ``$<body>*HH\\r\\n`` where HH is the XOR of
the body bytes as two uppercase hex digits, and a frame (``$`` .. last ``H``)
is at most 80 characters. The byte-level rules are identical to the
firmware's ``pt_framer_feed`` (firmware/arduino_pantilt/src/pantilt_core.c);
both sides are checked against ``firmware/arduino_pantilt/test_vectors.txt``.
Full protocol reference: ``firmware/arduino_pantilt/README.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

MAX_FRAME = 80
MAX_BODY = MAX_FRAME - 4  # '$' '*' H H

NAK_REASONS = {
    1: "CKSUM",
    2: "LONG",
    3: "TRUNC",
    4: "UNKNOWN",
    5: "ARGS",
    6: "RANGE",
    7: "FAULT",
}

# Telemetry flag bits.
F_PAN_LIMIT = 0x0001
F_TILT_LIMIT = 0x0002
F_PAN_CLAMP = 0x0004
F_TILT_CLAMP = 0x0008
F_PAN_OC = 0x0010
F_TILT_OC = 0x0020
F_WATCHDOG = 0x0040
F_STOPPED = 0x0080
F_PAN_INPOS = 0x0100
F_TILT_INPOS = 0x0200
F_OVERRUN = 0x0400
F_RX_ERROR = 0x0800


def checksum(body: bytes | str) -> int:
    """XOR of the bytes between '$' and '*'."""
    if isinstance(body, str):
        body = body.encode("ascii")
    ck = 0
    for b in body:
        ck ^= b
    return ck


def frame(body: str) -> bytes:
    """Wrap a body into a complete frame with checksum and CR LF."""
    raw = body.encode("ascii")
    if len(raw) > MAX_BODY:
        raise ValueError(f"body longer than {MAX_BODY} chars: {body!r}")
    if any(c < 0x20 or c > 0x7E or c in b"$*" for c in raw):
        raise ValueError(f"illegal character in body: {body!r}")
    return b"$" + raw + b"*%02X\r\n" % checksum(raw)


# --------------------------------------------------------------- commands


def _cdeg(deg: float) -> int:
    return int(round(deg * 100.0))


def _axis(axis: str) -> str:
    a = axis.upper()[:1]
    if a not in ("P", "T"):
        raise ValueError(f"axis must be 'P'/'pan' or 'T'/'tilt', got {axis!r}")
    return a


def _check_int_field(v: int) -> int:
    # the firmware accepts 1..6 digits with an optional '-'
    if not -999999 <= v <= 999999:
        raise ValueError(f"field {v} out of the wire range +-999999")
    return v


def encode_target_cdeg(pan_cdeg: int, tilt_cdeg: int) -> bytes:
    return frame(f"PTTGT,{_check_int_field(int(pan_cdeg))},{_check_int_field(int(tilt_cdeg))}")


def encode_target(pan_deg: float, tilt_deg: float) -> bytes:
    """Set pan/tilt targets in degrees (sent as centidegrees; the MCU clamps to +-90)."""
    return encode_target_cdeg(_cdeg(pan_deg), _cdeg(tilt_deg))


def encode_gains_raw(axis: str, kp: int, kd: int, kff: int, deadband: int, vmax: int) -> bytes:
    """Gains in wire units: kp PWM/deg x100, kd and kff PWM/(deg/s) x1000,
    deadband PWM counts, vmax deg/s."""
    vals = ",".join(str(_check_int_field(int(v))) for v in (kp, kd, kff, deadband, vmax))
    return frame(f"PTGAIN,{_axis(axis)},{vals}")


def encode_gains(axis: str, kp: float, kd: float, kff: float, deadband: int, vmax_dps: int) -> bytes:
    """Gains in physical units: kp [PWM/deg], kd and kff [PWM/(deg/s)]."""
    return encode_gains_raw(
        axis, int(round(kp * 100)), int(round(kd * 1000)), int(round(kff * 1000)), deadband, vmax_dps
    )


def encode_gain_query(axis: str) -> bytes:
    return frame(f"PTGQ,{_axis(axis)}")


def encode_stop() -> bytes:
    return frame("PTSTOP")


def encode_clear() -> bytes:
    return frame("PTCLR")


def encode_ping() -> bytes:
    return frame("PTPING")


def encode_version_query() -> bytes:
    return frame("PTVER")


def encode_limits_query() -> bytes:
    return frame("PTLIM")


def encode_status_query() -> bytes:
    return frame("PTSTA")


# ------------------------------------------------------- MCU -> host frames


@dataclass(frozen=True)
class Flags:
    pan_at_limit: bool = False
    tilt_at_limit: bool = False
    pan_clamped: bool = False
    tilt_clamped: bool = False
    pan_overcurrent: bool = False
    tilt_overcurrent: bool = False
    watchdog: bool = False
    stopped: bool = False
    pan_in_position: bool = False
    tilt_in_position: bool = False
    overrun: bool = False
    rx_error: bool = False

    _BITS = (
        ("pan_at_limit", F_PAN_LIMIT),
        ("tilt_at_limit", F_TILT_LIMIT),
        ("pan_clamped", F_PAN_CLAMP),
        ("tilt_clamped", F_TILT_CLAMP),
        ("pan_overcurrent", F_PAN_OC),
        ("tilt_overcurrent", F_TILT_OC),
        ("watchdog", F_WATCHDOG),
        ("stopped", F_STOPPED),
        ("pan_in_position", F_PAN_INPOS),
        ("tilt_in_position", F_TILT_INPOS),
        ("overrun", F_OVERRUN),
        ("rx_error", F_RX_ERROR),
    )

    @classmethod
    def from_int(cls, v: int) -> Flags:
        return cls(**{name: bool(v & bit) for name, bit in cls._BITS})

    def to_int(self) -> int:
        return sum(bit for name, bit in self._BITS if getattr(self, name))


@dataclass(frozen=True)
class Telemetry:
    t_ms: int  # MCU time (1 ms control ticks since boot)
    pan_deg: float  # measured (potentiometer)
    tilt_deg: float
    pan_target_deg: float  # commanded target after clamping
    tilt_target_deg: float
    pan_pwm: int  # applied drive, -255..255 (0 while braking)
    tilt_pwm: int
    pan_current_ma: int  # |motor current|, filtered
    tilt_current_ma: int
    flags: Flags
    loop: int  # control steps executed, mod 65536
    # the flag word as sent (keeps reserved bits 12-15); not part of equality
    raw_flags: int = field(default=0, compare=False)


@dataclass(frozen=True)
class Ack:
    command: str  # sentence name without "PT", e.g. "TGT"
    info: int  # TGT: clamp mask (bit0 pan, bit1 tilt); CLR: cleared-axes mask; else 0
    t_ms: int


@dataclass(frozen=True)
class Nak:
    command: str  # sentence name, "?" for framing errors
    code: int
    reason: str
    t_ms: int


@dataclass(frozen=True)
class Version:
    firmware: str
    protocol: int
    loop_hz: int
    telemetry_hz: int


@dataclass(frozen=True)
class Limits:
    pan_min_deg: float
    pan_max_deg: float
    tilt_min_deg: float
    tilt_max_deg: float
    pan_vmax_dps: int
    tilt_vmax_dps: int
    overcurrent_ma: int
    watchdog_ms: int


@dataclass(frozen=True)
class Status:
    t_ms: int
    rx_ok: int  # counters are uint16 on the MCU (wrap at 65536)
    rx_cksum: int
    rx_trunc: int
    rx_long: int
    rx_nak: int
    rx_junk: int
    overruns: int
    tx_drop: int
    busy_max_us: int


@dataclass(frozen=True)
class Gains:
    axis: str  # "P" or "T"
    kp: int  # wire units (see encode_gains_raw)
    kd: int
    kff: int
    deadband: int
    vmax: int

    @property
    def kp_pwm_per_deg(self) -> float:
        return self.kp / 100.0

    @property
    def kd_pwm_per_dps(self) -> float:
        return self.kd / 1000.0

    @property
    def kff_pwm_per_dps(self) -> float:
        return self.kff / 1000.0


@dataclass(frozen=True)
class UnknownFrame:
    """A checksum-valid frame that is not an MCU->host sentence (e.g. a command echo)."""

    body: str


Frame = Telemetry | Ack | Nak | Version | Limits | Status | Gains | UnknownFrame


def _int(s: str) -> int:
    # same rule as the firmware: optional '-', digits only
    if not s or not (s.isdigit() or (s[0] == "-" and s[1:].isdigit())):
        raise ValueError(s)
    return int(s)


def _uint(s: str) -> int:
    if not s.isdigit():
        raise ValueError(s)
    return int(s)


def _hex4(s: str) -> int:
    if len(s) != 4 or any(c not in "0123456789ABCDEF" for c in s):
        raise ValueError(s)
    return int(s, 16)


def decode_body(body: str) -> Frame:
    """Decode a checksum-valid body. Raises ValueError if a known sentence is malformed."""
    f = body.split(",")
    name = f[0]
    if name == "PTTEL":
        if len(f) != 12:
            raise ValueError("TEL field count")
        flags = _hex4(f[10])
        return Telemetry(
            t_ms=_uint(f[1]),
            pan_deg=_int(f[2]) / 100.0,
            tilt_deg=_int(f[3]) / 100.0,
            pan_target_deg=_int(f[4]) / 100.0,
            tilt_target_deg=_int(f[5]) / 100.0,
            pan_pwm=_int(f[6]),
            tilt_pwm=_int(f[7]),
            pan_current_ma=_uint(f[8]),
            tilt_current_ma=_uint(f[9]),
            flags=Flags.from_int(flags),
            loop=_uint(f[11]),
            raw_flags=flags,
        )
    if name == "PTACK":
        if len(f) != 4:
            raise ValueError("ACK field count")
        return Ack(command=f[1], info=_int(f[2]), t_ms=_uint(f[3]))
    if name == "PTNAK":
        if len(f) != 5:
            raise ValueError("NAK field count")
        return Nak(command=f[1], code=_uint(f[2]), reason=f[3], t_ms=_uint(f[4]))
    if name == "PTVER":
        if len(f) != 5:
            raise ValueError("VER field count")
        return Version(firmware=f[1], protocol=_uint(f[2]), loop_hz=_uint(f[3]), telemetry_hz=_uint(f[4]))
    if name == "PTLIM":
        if len(f) != 9:
            raise ValueError("LIM field count")
        v = [_int(x) for x in f[1:]]
        return Limits(v[0] / 100.0, v[1] / 100.0, v[2] / 100.0, v[3] / 100.0, v[4], v[5], v[6], v[7])
    if name == "PTSTA":
        if len(f) != 11:
            raise ValueError("STA field count")
        return Status(*[_uint(x) for x in f[1:]])
    if name == "PTGAIN" and len(f) == 7 and f[1] in ("P", "T"):
        # the MCU's answer to GQ (a GAIN command has the same shape)
        return Gains(f[1], *[_int(x) for x in f[2:]])
    return UnknownFrame(body)


def _fmt_deg(deg: float) -> str:
    return str(_cdeg(deg))


def encode_frame(fr: Frame) -> bytes:
    """Encode an MCU->host frame exactly as the firmware would (for fakes and tests)."""
    if isinstance(fr, Telemetry):
        flags = fr.raw_flags if fr.raw_flags else fr.flags.to_int()
        return frame(
            f"PTTEL,{fr.t_ms},{_fmt_deg(fr.pan_deg)},{_fmt_deg(fr.tilt_deg)},"
            f"{_fmt_deg(fr.pan_target_deg)},{_fmt_deg(fr.tilt_target_deg)},{fr.pan_pwm},{fr.tilt_pwm},"
            f"{fr.pan_current_ma},{fr.tilt_current_ma},{flags:04X},{fr.loop}"
        )
    if isinstance(fr, Ack):
        return frame(f"PTACK,{fr.command},{fr.info},{fr.t_ms}")
    if isinstance(fr, Nak):
        return frame(f"PTNAK,{fr.command},{fr.code},{fr.reason},{fr.t_ms}")
    if isinstance(fr, Version):
        return frame(f"PTVER,{fr.firmware},{fr.protocol},{fr.loop_hz},{fr.telemetry_hz}")
    if isinstance(fr, Limits):
        return frame(
            f"PTLIM,{_fmt_deg(fr.pan_min_deg)},{_fmt_deg(fr.pan_max_deg)},"
            f"{_fmt_deg(fr.tilt_min_deg)},{_fmt_deg(fr.tilt_max_deg)},{fr.pan_vmax_dps},"
            f"{fr.tilt_vmax_dps},{fr.overcurrent_ma},{fr.watchdog_ms}"
        )
    if isinstance(fr, Status):
        return frame(
            "PTSTA,"
            + ",".join(
                str(v)
                for v in (
                    fr.t_ms,
                    fr.rx_ok,
                    fr.rx_cksum,
                    fr.rx_trunc,
                    fr.rx_long,
                    fr.rx_nak,
                    fr.rx_junk,
                    fr.overruns,
                    fr.tx_drop,
                    fr.busy_max_us,
                )
            )
        )
    if isinstance(fr, Gains):
        return frame(f"PTGAIN,{fr.axis},{fr.kp},{fr.kd},{fr.kff},{fr.deadband},{fr.vmax}")
    if isinstance(fr, UnknownFrame):
        return frame(fr.body)
    raise TypeError(type(fr))


# ----------------------------------------------------------------- decoder

_IDLE, _BODY, _CK1, _CK2, _END, _SKIP = range(6)
_HEX = {c: i for i, c in enumerate(b"0123456789ABCDEF")}


@dataclass
class DecoderStats:
    frames: int = 0  # checksum-valid frames (decoded or unknown)
    cksum: int = 0  # checksum mismatch, bad checksum digit, illegal byte in a frame
    trunc: int = 0  # ended or interrupted before '*HH' + CR/LF
    long: int = 0  # longer than MAX_FRAME
    junk: int = 0  # bytes outside any frame (CR/LF not counted)
    malformed: int = 0  # checksum-valid known sentence with bad fields
    unknown: int = 0  # checksum-valid, not an MCU->host sentence

    @property
    def bad(self) -> int:
        return self.cksum + self.trunc + self.long


class FrameDecoder:
    """Streaming decoder: feed arbitrary chunks, get decoded frames. Never raises
    on input; every rejected frame is counted in ``stats``."""

    def __init__(self) -> None:
        self.stats = DecoderStats()
        self._state = _IDLE
        self._buf = bytearray()
        self._ck = 0
        self._hh = 0

    def _start(self) -> None:
        self._state = _BODY
        self._buf.clear()
        self._ck = 0
        self._hh = 0

    def feed(self, data: bytes | bytearray | memoryview) -> list:
        out: list = []
        st = self.stats
        for c in bytes(data):
            eol = c in (0x0D, 0x0A)
            s = self._state
            if s == _IDLE:
                if c == 0x24:  # '$'
                    self._start()
                elif not eol:
                    st.junk += 1
            elif s == _BODY:
                if c == 0x24:
                    self._start()
                    st.trunc += 1
                elif c == 0x2A:  # '*'
                    self._state = _CK1
                elif eol:
                    self._state = _IDLE
                    st.trunc += 1
                elif c < 0x20 or c > 0x7E:
                    self._state = _SKIP
                    st.cksum += 1
                elif len(self._buf) >= MAX_BODY:
                    self._state = _SKIP
                    st.long += 1
                else:
                    self._buf.append(c)
                    self._ck ^= c
            elif s in (_CK1, _CK2):
                if c == 0x24:
                    self._start()
                    st.trunc += 1
                elif eol:
                    self._state = _IDLE
                    st.trunc += 1
                elif c not in _HEX:
                    self._state = _SKIP
                    st.cksum += 1
                elif s == _CK1:
                    self._hh = _HEX[c] << 4
                    self._state = _CK2
                else:
                    self._hh |= _HEX[c]
                    self._state = _END
            elif s == _END:
                if eol:
                    self._state = _IDLE
                    if self._hh != self._ck:
                        st.cksum += 1
                    else:
                        self._emit(out)
                elif c == 0x24:
                    self._start()
                    st.trunc += 1
                else:
                    self._state = _SKIP
                    st.trunc += 1
            else:  # _SKIP
                if c == 0x24:
                    self._start()
                elif eol:
                    self._state = _IDLE
        return out

    def _emit(self, out: list) -> None:
        body = self._buf.decode("ascii")  # only 0x20..0x7E reach the buffer
        try:
            fr = decode_body(body)
        except ValueError:
            self.stats.malformed += 1
            return
        self.stats.frames += 1
        if isinstance(fr, UnknownFrame):
            self.stats.unknown += 1
        out.append(fr)


# ------------------------------------------------------------------- link


class LinkTimeout(Exception):
    pass


@dataclass
class HeadClient:
    """Minimal request/telemetry client over anything with ``read(n)`` and
    ``write(b)``: a pyserial port (``HeadClient.open`` makes one) or a
    reconnecting ``apes_arduino.link.SerialLink``. Keeps the latest
    telemetry/status and optionally records every telemetry frame."""

    port: object
    decoder: FrameDecoder = field(default_factory=FrameDecoder)
    telemetry: Telemetry | None = None
    status: Status | None = None
    record: list | None = None
    on_frame: Callable[[object], None] | None = None
    _pending: list = field(default_factory=list)

    @classmethod
    def open(cls, path: str, baud: int = 115200, timeout: float = 0.01) -> HeadClient:
        import serial  # pyserial; only needed for real ports

        port = serial.Serial(path, baud, timeout=timeout)
        port.reset_input_buffer()
        return cls(port)

    def close(self) -> None:
        close = getattr(self.port, "close", None)
        if close:
            close()

    def send(self, data: bytes) -> float:
        # timestamp before the write: if we get descheduled around write(),
        # a round trip is over- rather than under-estimated
        t = time.monotonic()
        self.port.write(data)
        return t

    def poll(self) -> list:
        """Read what is available (waiting at most the port timeout for the
        first byte) and decode it."""
        waiting = getattr(self.port, "in_waiting", 0)
        # read(n) blocks until n bytes or the timeout: ask only for what is
        # there (or one byte), so latency is not quantised by the timeout
        data = self.port.read(waiting if waiting else 1)
        if data:
            more = getattr(self.port, "in_waiting", 0)
            if more:
                data += self.port.read(more)
        frames = self.decoder.feed(data) if data else []
        for fr in frames:
            if isinstance(fr, Telemetry):
                self.telemetry = fr
                if self.record is not None:
                    self.record.append((time.monotonic(), fr))
            elif isinstance(fr, Status):
                self.status = fr
            if self.on_frame:
                self.on_frame(fr)
        return frames

    def wait_for(self, pred: Callable[[object], bool], timeout: float) -> object:
        deadline = time.monotonic() + timeout
        while True:
            for i, fr in enumerate(self._pending):
                if pred(fr):
                    del self._pending[: i + 1]
                    return fr
            self._pending.clear()
            if time.monotonic() > deadline:
                raise LinkTimeout(f"no matching frame within {timeout:.2f} s")
            self._pending.extend(self.poll())

    def request(self, data: bytes, timeout: float = 2.0) -> tuple:
        """Send a command and wait for its ACK/NAK (or data reply for queries).
        Returns (frame, round_trip_seconds)."""
        name = data[3 : data.index(b"*")].split(b",")[0].decode()
        reply_types = {
            "VER": Version,
            "LIM": Limits,
            "STA": Status,
            "GQ": Gains,
        }
        want = reply_types.get(name)

        def match(fr: object) -> bool:
            if want is not None and isinstance(fr, want):
                return True
            if isinstance(fr, (Ack, Nak)) and fr.command in (name, "?"):
                return True
            return False

        self._pending.clear()
        t0 = self.send(data)
        fr = self.wait_for(match, timeout)
        return fr, time.monotonic() - t0
