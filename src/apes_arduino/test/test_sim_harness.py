"""System tests: the real firmware .elf in the simavr harness, over its pty.

Needs gcc-avr/arduino-builder/libsimavr (see firmware/arduino_pantilt/README.md).
All timing assertions use the MCU's own clock (telemetry t_ms), so they hold
at any real-time factor; the harness is asked for rtf 4 (it runs as fast as
this host allows if that is less).
Run: PYTHONPATH=src/apes_arduino/src python -m pytest src/apes_arduino/test/test_sim_harness.py
"""

from __future__ import annotations

import shutil
import time

import pytest

from apes_arduino import protocol as P
from apes_arduino.sim_harness import start_harness

pytestmark = pytest.mark.skipif(
    not (shutil.which("arduino-builder") and shutil.which("avr-gcc")),
    reason="AVR toolchain not installed",
)

RTF = 4.0
TEL_PERIOD_MS = 20


class Head:
    """Link plus helpers that advance in MCU time."""

    def __init__(self, link: P.HeadClient):
        self.link = link
        self.frames: list = []
        link.on_frame = self.frames.append
        self.last_keep = -(10**9)

    @property
    def t(self) -> int:
        return self.link.telemetry.t_ms

    def run(self, ms: int, keepalive: bool = True, wall_timeout: float = 60.0) -> None:
        """Let `ms` of MCU time pass, sending a PING every 100 ms if asked."""
        while self.link.telemetry is None:
            self.link.poll()
        end = self.t + ms
        deadline = time.monotonic() + wall_timeout
        while self.t < end:
            assert time.monotonic() < deadline, "simulation stalled"
            self.link.poll()
            if keepalive and self.t - self.last_keep >= 100:
                self.link.send(P.encode_ping())
                self.last_keep = self.t

    def request(self, data: bytes):
        fr, _ = self.link.request(data, timeout=10.0)
        self.last_keep = self.t
        return fr

    def status(self) -> P.Status:
        fr = self.request(P.encode_status_query())
        assert isinstance(fr, P.Status)
        return fr

    def telemetry_since(self, t_ms: int) -> list:
        return [f for f in self.frames if isinstance(f, P.Telemetry) and f.t_ms >= t_ms]


@pytest.fixture(scope="module")
def harness():
    with start_harness(rtf=RTF) as h:
        yield h
    assert not h.running


@pytest.fixture
def head(harness):
    link = P.HeadClient.open(harness.pty)
    hd = Head(link)
    hd.run(40)
    yield hd
    link.close()


def park(head: Head, pan: float = 0.0, tilt: float = 0.0) -> None:
    ack = head.request(P.encode_target(pan, tilt))
    assert isinstance(ack, P.Ack)
    head.run(1200)


def test_version_query_answers(head):
    fr = head.request(P.encode_version_query())
    assert fr == P.Version(firmware="1.0.0", protocol=1, loop_hz=1000, telemetry_hz=50)
    lim = head.request(P.encode_limits_query())
    assert (lim.pan_min_deg, lim.pan_max_deg, lim.tilt_min_deg, lim.tilt_max_deg) == (-90, 90, -90, 90)
    assert lim.watchdog_ms == 500 and lim.overcurrent_ma == 1000


def test_reaches_target_within_half_a_degree(head):
    park(head)
    ack = head.request(P.encode_target(30.0, -10.0))
    assert ack == P.Ack("TGT", 0, ack.t_ms)
    head.run(2000)
    tel = head.link.telemetry
    assert tel.pan_target_deg == 30.0 and tel.tilt_target_deg == -10.0
    assert abs(tel.pan_deg - 30.0) <= 0.5
    assert abs(tel.tilt_deg - (-10.0)) <= 0.5
    assert tel.flags.pan_in_position and tel.flags.tilt_in_position
    # the PD loop ran at 1 kHz of simulated time over the move
    tels = head.telemetry_since(ack.t_ms)
    steps = sum((b.loop - a.loop) % 65536 for a, b in zip(tels, tels[1:], strict=False))
    span = tels[-1].t_ms - tels[0].t_ms
    assert span > 1500 and abs(steps / span * 1000.0 - 1000.0) < 1.0
    # telemetry at 50 Hz of MCU time
    gaps = {b.t_ms - a.t_ms for a, b in zip(tels, tels[1:], strict=False)}
    assert gaps == {TEL_PERIOD_MS}


def test_target_outside_limits_is_clamped_and_flagged(head):
    ack = head.request(P.encode_target(120.0, 0.0))
    assert isinstance(ack, P.Ack) and ack.info == 1  # bit0: pan clamped
    head.run(100)
    tel = head.link.telemetry
    assert tel.pan_target_deg == 90.0 and tel.flags.pan_clamped and not tel.flags.tilt_clamped
    park(head)
    assert not head.link.telemetry.flags.pan_clamped


def test_watchdog_flag_after_500_ms_of_silence(head):
    park(head)
    ack = head.request(P.encode_ping())
    assert isinstance(ack, P.Ack)
    head.run(900, keepalive=False)
    tels = head.telemetry_since(ack.t_ms)
    first_wd = next(t for t in tels if t.flags.watchdog)
    assert all(not t.flags.watchdog for t in tels if t.t_ms < first_wd.t_ms)
    # raised at 500 ms after the last valid command, reported by the next telemetry
    assert 500 <= first_wd.t_ms - ack.t_ms <= 500 + TEL_PERIOD_MS + 2
    # any valid command clears it
    ack2 = head.request(P.encode_ping())
    head.run(60)
    assert not [t for t in head.telemetry_since(ack2.t_ms + TEL_PERIOD_MS) if t.flags.watchdog]


def test_garbage_is_counted_and_does_not_disturb_motion(head):
    park(head)
    before = head.status()
    ack = head.request(P.encode_target(20.0, 5.0))
    head.run(100)  # mid-move
    garbage = (
        b"\x00\xffnoise!"  # 8 junk bytes outside any frame
        + b"$PTTGT,-8000,8000*00\r\n"  # bad checksum: must not move the head
        + b"$PTTGT,-8000,80"  # truncated by the next '$'
        + b"$PTTGT,"
        + b"9" * 120
        + b"\r\n"  # oversized
        + b"$PTSTOP*1c\r\n"  # lowercase checksum digits: rejected
    )
    head.link.send(garbage)
    head.run(1500)
    after = head.status()
    assert after.rx_junk - before.rx_junk == 8
    assert after.rx_cksum - before.rx_cksum == 2
    assert after.rx_trunc - before.rx_trunc == 1
    assert after.rx_long - before.rx_long == 1
    tel = head.link.telemetry
    assert tel.pan_target_deg == 20.0 and tel.tilt_target_deg == 5.0
    assert abs(tel.pan_deg - 20.0) <= 0.5 and abs(tel.tilt_deg - 5.0) <= 0.5
    assert not tel.flags.stopped
    # the move itself was monotonic: nothing pulled it toward -80 deg
    pans = [t.pan_deg for t in head.telemetry_since(ack.t_ms)]
    assert min(pans) >= -0.5
    nak = [f for f in head.frames if isinstance(f, P.Nak) and f.command == "?"]
    assert {n.reason for n in nak} >= {"CKSUM", "TRUNC", "LONG"}


def test_stop_brakes_and_next_target_resumes(head):
    park(head)
    head.request(P.encode_target(40.0, 0.0))
    head.run(150)
    ack = head.request(P.encode_stop())
    assert isinstance(ack, P.Ack) and ack.command == "STOP" and ack.info == 0
    head.run(300)
    tel = head.link.telemetry
    assert tel.flags.stopped and tel.pan_pwm == 0
    held = tel.pan_deg
    assert 2.0 < held < 40.0  # braked partway
    head.run(200)
    assert abs(head.link.telemetry.pan_deg - held) < 0.3  # and stays braked
    park(head)
    assert abs(head.link.telemetry.pan_deg) <= 0.5 and not head.link.telemetry.flags.stopped


def test_overcurrent_on_jammed_axis():
    """A jammed pan axis (fault injection) stalls the motor at ~1.3 A: the
    firmware must brake it and latch the flag within ~100 ms, refuse targets
    until CLR, and leave tilt working."""
    with start_harness(rtf=RTF, extra_args=["--jam-pan", "0.3"]) as h:
        link = P.HeadClient.open(h.pty)
        hd = Head(link)
        try:
            hd.run(400)
            ack = hd.request(P.encode_target(30.0, 10.0))
            hd.run(400)
            tels = hd.telemetry_since(ack.t_ms)
            oc = [t for t in tels if t.flags.pan_overcurrent]
            assert oc, "no overcurrent flag"
            # the PD ramps the drive up as the reference moves away; the latch
            # comes 100 ms after the filtered current first exceeds 1000 mA
            # (crossing happened within one telemetry period before `high`)
            high = next(t for t in tels if t.pan_current_ma > 1000)
            assert high.t_ms < oc[0].t_ms
            assert 100 - TEL_PERIOD_MS <= oc[0].t_ms - high.t_ms <= 100 + TEL_PERIOD_MS + 5
            assert max(t.pan_current_ma for t in tels) < 1400  # stall: 10.2 V / 8 ohm
            assert oc[-1].pan_pwm == 0 and not oc[-1].flags.tilt_overcurrent
            assert abs(hd.link.telemetry.pan_deg) < 0.5  # never moved
            assert abs(hd.link.telemetry.tilt_deg - 10.0) <= 0.5
            nak = hd.request(P.encode_target(0.0, 0.0))
            assert isinstance(nak, P.Nak) and nak.reason == "FAULT"
            clr = hd.request(P.encode_clear())
            assert clr == P.Ack("CLR", 1, clr.t_ms)
        finally:
            link.close()
