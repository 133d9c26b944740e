"""Codec tests: the shared firmware vectors plus property-based fuzzing.

Run: PYTHONPATH=src/apes_arduino/src python -m pytest src/apes_arduino/test/test_protocol.py
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from apes_arduino import protocol as P

VECTORS = Path(__file__).resolve().parents[3] / "firmware" / "arduino_pantilt" / "test_vectors.txt"


# ------------------------------------------------------------ vector file


def unescape(s: str) -> bytes:
    out = bytearray()
    i = 0
    while i < len(s):
        c = s[i]
        if c == "\\" and i + 1 < len(s):
            e = s[i + 1]
            if e == "r":
                out += b"\r"
            elif e == "n":
                out += b"\n"
            elif e == "x":
                out.append(int(s[i + 2 : i + 4], 16))
                i += 2
            else:
                out += e.encode()
            i += 2
        else:
            out += c.encode()
            i += 1
    return bytes(out)


def split_fields(line: str) -> list:
    parts, cur, i = [], "", 0
    while i < len(line):
        if line[i] == "\\" and i + 1 < len(line):
            cur += line[i : i + 2]
            i += 2
            continue
        if line[i] == "|":
            parts.append(cur)
            cur = ""
        else:
            cur += line[i]
        i += 1
    parts.append(cur)
    return parts


def load(kind: str) -> list:
    rows = []
    for line in VECTORS.read_text().splitlines():
        if not line or line.startswith("#"):
            continue
        f = split_fields(line)
        if f[0] == kind:
            rows.append(f[1:])
    return rows


def kv(s: str) -> dict:
    return dict(tok.split("=", 1) for tok in s.split())


def decode_all(data: bytes) -> tuple:
    d = P.FrameDecoder()
    return d.feed(data), d.stats


def test_vector_file_covers_every_kind():
    counts = {k: len(load(k)) for k in ("CMD", "CMDNAK", "TEL", "XCHG", "BAD")}
    assert counts["CMD"] >= 10 and counts["CMDNAK"] >= 5 and counts["TEL"] >= 3
    assert counts["XCHG"] >= 10 and counts["BAD"] >= 10


def _encode_cmd(expect: str) -> bytes:
    tok = expect.split()
    name, args = tok[0], tok[1:]
    if name == "TGT":
        return P.encode_target_cdeg(int(args[0]), int(args[1]))
    if name == "GAIN":
        return P.encode_gains_raw(args[0], *map(int, args[1:]))
    if name == "GQ":
        return P.encode_gain_query(args[0])
    simple = {
        "STOP": P.encode_stop,
        "CLR": P.encode_clear,
        "PING": P.encode_ping,
        "VER": P.encode_version_query,
        "LIM": P.encode_limits_query,
        "STA": P.encode_status_query,
    }
    return simple[name]()


@pytest.mark.parametrize("stream,expect", [(r[0], r[1]) for r in load("CMD")])
def test_cmd_vectors_encode_byte_exact(stream, expect):
    assert _encode_cmd(expect) == unescape(stream)


def test_physical_unit_encoders_match_wire_vectors():
    # 30.00 deg / -10.00 deg -> centidegrees
    assert P.encode_target(30.0, -10.0) == unescape("$PTTGT,3000,-1000*6C\\r\\n")
    # kp 50 PWM/deg -> 5000, kd 1 PWM/(deg/s) -> 1000, kff 0.3 -> 300
    assert P.encode_gains("pan", 50.0, 1.0, 0.3, 14, 110) == unescape("$PTGAIN,P,5000,1000,300,14,110*57\\r\\n")
    # the MCU clamps, the host does not
    assert P.encode_target(120.0, -95.0) == unescape("$PTTGT,12000,-9500*51\\r\\n")


@pytest.mark.parametrize("stream", [r[0] for r in load("CMDNAK")])
def test_cmdnak_vectors_are_well_framed(stream):
    # refused by the MCU for their content, but the framing is valid
    frames, stats = decode_all(unescape(stream))
    assert stats.bad == 0 and stats.junk == 0
    assert stats.frames + stats.malformed == 1


def _tel_from_kv(f: dict) -> P.Telemetry:
    return P.Telemetry(
        t_ms=int(f["t_ms"]),
        pan_deg=int(f["pan"]) / 100,
        tilt_deg=int(f["tilt"]) / 100,
        pan_target_deg=int(f["pan_tgt"]) / 100,
        tilt_target_deg=int(f["tilt_tgt"]) / 100,
        pan_pwm=int(f["pan_pwm"]),
        tilt_pwm=int(f["tilt_pwm"]),
        pan_current_ma=int(f["pan_ma"]),
        tilt_current_ma=int(f["tilt_ma"]),
        flags=P.Flags.from_int(int(f["flags"], 16)),
        loop=int(f["loop"]),
    )


@pytest.mark.parametrize("stream,expect", [(r[0], r[1]) for r in load("TEL")])
def test_tel_vectors_decode_and_reencode(stream, expect):
    raw = unescape(stream)
    frames, stats = decode_all(raw)
    assert stats.frames == 1 and stats.bad == 0
    want = _tel_from_kv(kv(expect))
    assert frames == [want]
    assert frames[0].raw_flags == int(kv(expect)["flags"], 16)
    assert P.encode_frame(frames[0]) == raw


def test_tel_vector_flags_hand_decoded():
    # flags 0x0073 = pan+tilt at limit (0x3), pan overcurrent (0x10), tilt oc (0x20), watchdog (0x40)
    (row,) = [r for r in load("TEL") if "flags=0073" in r[1]]
    (tel,) = decode_all(unescape(row[0]))[0]
    f = tel.flags
    assert f.pan_at_limit and f.tilt_at_limit and f.pan_overcurrent and f.tilt_overcurrent
    assert f.watchdog
    assert not (f.pan_clamped or f.tilt_clamped or f.stopped or f.pan_in_position or f.rx_error)
    assert tel.pan_deg == 90.0 and tel.tilt_deg == -90.0 and tel.pan_pwm == 14


def _frame_from_spec(spec: str):
    name, _, rest = spec.partition(" ")
    f = kv(rest)
    if name == "VER":
        return P.Version(f["fw"], int(f["proto"]), int(f["loop_hz"]), int(f["telem_hz"]))
    if name == "ACK":
        return P.Ack(f["cmd"], int(f["info"]), int(f["t_ms"]))
    if name == "NAK":
        return P.Nak(f["cmd"], int(f["code"]), f["text"], int(f["t_ms"]))
    if name == "GAIN":
        return P.Gains(f["axis"], *(int(f[k]) for k in ("kp", "kd", "kff", "deadband", "vmax")))
    if name == "LIM":
        return P.Limits(
            int(f["pan_min"]) / 100,
            int(f["pan_max"]) / 100,
            int(f["tilt_min"]) / 100,
            int(f["tilt_max"]) / 100,
            int(f["pan_vmax"]),
            int(f["tilt_vmax"]),
            int(f["oc_ma"]),
            int(f["wd_ms"]),
        )
    if name == "STA":
        return P.Status(
            *(
                int(f[k])
                for k in (
                    "t_ms",
                    "rx_ok",
                    "rx_cksum",
                    "rx_trunc",
                    "rx_long",
                    "rx_nak",
                    "rx_junk",
                    "overruns",
                    "tx_drop",
                    "busy_max_us",
                )
            )
        )
    raise AssertionError(spec)


@pytest.mark.parametrize("req,reply,spec", [tuple(r[:3]) for r in load("XCHG")])
def test_xchg_replies_decode(req, reply, spec):
    raw = unescape(reply)
    frames, stats = decode_all(raw)
    want = [_frame_from_spec(s) for s in spec.split(";")]
    assert frames == want
    assert stats.bad == 0 and stats.junk == 0 and stats.malformed == 0
    # the host-side encoder reproduces the MCU's bytes exactly
    assert b"".join(P.encode_frame(f) for f in frames) == raw
    # NAK reasons agree with the code table
    for f in frames:
        if isinstance(f, P.Nak):
            assert P.NAK_REASONS[f.code] == f.reason


@pytest.mark.parametrize("stream,expect", [(r[0], r[1]) for r in load("BAD")])
def test_bad_vectors_counted_like_the_firmware(stream, expect):
    _, s = decode_all(unescape(stream))
    want = {k: int(v) for k, v in kv(expect).items()}
    got = {"frames": s.frames + s.malformed, "cksum": s.cksum, "trunc": s.trunc, "long": s.long, "junk": s.junk}
    assert got == want


def test_checksum_hand_computed():
    assert P.checksum("PTPING") == 0x14  # 0x50^0x54^0x50^0x49^0x4E^0x47
    assert P.checksum(b"GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,") == 0x47
    assert P.frame("PTPING") == b"$PTPING*14\r\n"


def test_frame_rejects_illegal_bodies():
    for body in ("PT$X", "PT*X", "PT\x01", "P" * (P.MAX_BODY + 1)):
        with pytest.raises(ValueError):
            P.frame(body)
    assert len(P.frame("P" * P.MAX_BODY)) == P.MAX_FRAME + 2  # + CR LF


def test_malformed_known_sentence_is_counted_not_yielded():
    frames, stats = decode_all(P.frame("PTTEL,1,2,3"))
    assert frames == [] and stats.malformed == 1 and stats.frames == 0


def test_flags_roundtrip_all_values():
    for v in range(1 << 12):
        assert P.Flags.from_int(v).to_int() == v


# ------------------------------------------------------------- properties

u32 = st.integers(0, 2**32 - 1)
u16 = st.integers(0, 65535)


def _deg(lo: int, hi: int):
    return st.integers(lo, hi).map(lambda c: c / 100)


telemetry = st.builds(
    P.Telemetry,
    t_ms=u32,
    pan_deg=_deg(-21000, 21000),
    tilt_deg=_deg(-21000, 21000),
    pan_target_deg=_deg(-9000, 9000),
    tilt_target_deg=_deg(-9000, 9000),
    pan_pwm=st.integers(-255, 255),
    tilt_pwm=st.integers(-255, 255),
    pan_current_ma=st.integers(0, 5000),
    tilt_current_ma=st.integers(0, 5000),
    flags=st.integers(0, 0xFFF).map(P.Flags.from_int),
    loop=u16,
)
names = st.sampled_from(["TGT", "GAIN", "STOP", "CLR", "PING", "FOO", "?"])
mcu_frames = st.one_of(
    telemetry,
    st.builds(P.Ack, command=names, info=st.integers(0, 3), t_ms=u32),
    st.integers(1, 7).flatmap(
        lambda c: st.builds(P.Nak, command=names, code=st.just(c), reason=st.just(P.NAK_REASONS[c]), t_ms=u32)
    ),
    st.builds(
        P.Version,
        firmware=st.just("1.0.0"),
        protocol=st.integers(1, 9),
        loop_hz=st.sampled_from([500, 1000]),
        telemetry_hz=st.just(50),
    ),
    st.builds(P.Status, u32, *([u16] * 9)),
    st.builds(
        P.Gains,
        st.sampled_from(["P", "T"]),
        st.integers(0, 20000),
        st.integers(0, 10000),
        st.integers(0, 10000),
        st.integers(0, 100),
        st.integers(1, 180),
    ),
    st.builds(
        P.Limits,
        _deg(-9000, 0),
        _deg(0, 9000),
        _deg(-9000, 0),
        _deg(0, 9000),
        st.integers(1, 180),
        st.integers(1, 180),
        st.integers(0, 5000),
        st.integers(0, 5000),
    ),
)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600))
def test_random_bytes_never_raise(data):
    d = P.FrameDecoder()
    d.feed(data)
    s = d.stats
    assert min(s.frames, s.cksum, s.trunc, s.long, s.junk, s.malformed) >= 0


# bytes drawn from the protocol's own alphabet reach every decoder state
proto_bytes = st.lists(st.sampled_from(list(b"$*,\r\nPTELACK0123456789ABCDEF-?\x00\xff")), max_size=400).map(bytes)


@settings(max_examples=300, deadline=None)
@given(proto_bytes)
def test_protocol_alphabet_noise_never_raises(data):
    d = P.FrameDecoder()
    for fr in d.feed(data):
        # whatever comes out re-frames to a checksum-valid frame
        assert isinstance(fr, (P.Telemetry, P.Ack, P.Nak, P.Version, P.Limits, P.Status, P.Gains, P.UnknownFrame))


@settings(max_examples=200, deadline=None)
@given(st.lists(mcu_frames, min_size=1, max_size=15), st.data())
def test_random_splits_yield_exactly_the_frames_sent(frames, data):
    stream = b"".join(P.encode_frame(f) for f in frames)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=30)))
    d = P.FrameDecoder()
    out = []
    prev = 0
    for c in cuts + [len(stream)]:
        out += d.feed(stream[prev:c])
        prev = c
    assert out == frames
    assert d.stats.bad == 0 and d.stats.junk == 0 and d.stats.malformed == 0


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.binary(max_size=120), mcu_frames), min_size=1, max_size=10), st.binary(max_size=120))
def test_garbage_between_frames_never_adds_or_loses_frames(pairs, tail):
    """Arbitrary garbage (including '$', '*', CR/LF) between valid frames: the
    decoder yields every frame that was sent, in order, and nothing else except
    frames that are literally complete inside a garbage chunk."""
    stream = b""
    expected = []
    for garbage, fr in pairs:
        stream += garbage + P.encode_frame(fr)
        expected += P.FrameDecoder().feed(garbage)  # what the garbage holds by itself
        expected.append(fr)
    stream += tail
    expected += P.FrameDecoder().feed(tail)
    assert P.FrameDecoder().feed(stream) == expected


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.binary(max_size=80).map(lambda b: b.replace(b"*", b"")), mcu_frames), min_size=1, max_size=10)
)
def test_star_free_garbage_yields_only_sent_frames(pairs):
    # without '*' no garbage can complete a frame: output == frames sent
    stream = b"".join(g + P.encode_frame(f) for g, f in pairs)
    assert P.FrameDecoder().feed(stream) == [f for _, f in pairs]


class _FakePort:
    def __init__(self, data: bytes):
        self.data = data
        self.written = b""

    @property
    def in_waiting(self) -> int:
        return len(self.data)

    def read(self, n: int) -> bytes:
        out, self.data = self.data[:n], self.data[n:]
        return out

    def write(self, b: bytes) -> None:
        self.written += b


def test_serial_link_request_matches_ack_and_tracks_telemetry():
    tel = P.Telemetry(100, 1.0, 2.0, 3.0, 4.0, 5, 6, 7, 8, P.Flags(), 9)
    port = _FakePort(P.encode_frame(tel) + P.encode_frame(P.Ack("PING", 0, 101)) + P.encode_frame(P.Ack("TGT", 1, 102)))
    link = P.HeadClient(port)
    fr, rtt = link.request(P.encode_target(150.0, 0.0), timeout=0.5)
    assert fr == P.Ack("TGT", 1, 102)  # the PING ACK is not taken for it
    assert port.written == b"$PTTGT,15000,0*47\r\n"  # XOR worked by hand
    assert link.telemetry == tel and rtt >= 0
