"""The serial link reconnects by path when the device behind it vanishes and comes back (pty pairs as devices)."""

import time

import pytest

from apes_arduino.link import SerialLink
from apes_arduino.pty_device import PtyDevice


def read_until(link, wanted: bytes, timeout=2.0):
    got = b""
    deadline = time.monotonic() + timeout
    while wanted not in got and time.monotonic() < deadline:
        got += link.read()
    return got


@pytest.fixture
def device(tmp_path):
    dev = PtyDevice(tmp_path / "ttyAPES")
    yield dev
    if dev.master is not None:
        dev.unplug()


def test_reads_and_writes_through_the_path(device):
    link = SerialLink(device.link_path)
    assert link.ensure_open() and link.connects == 1
    device.send(b"$PTTEL*00\r\n")
    assert b"$PTTEL*00" in read_until(link, b"\n")
    assert link.write(b"$PTPING*00\r\n")
    assert b"PING" in device.recv()


def test_reconnects_after_the_device_comes_back(device):
    # How long it takes is a figure of the head bench (reconnect_s, apes_arduino.bench), not asserted here.
    link = SerialLink(device.link_path, retry_s=0.1)
    assert link.ensure_open()
    device.unplug()
    # Reads notice the loss and return nothing; writes fail without raising.
    deadline = time.monotonic() + 2.0
    while link.is_open and time.monotonic() < deadline:
        link.read()
        link.write(b"x")
    assert not link.is_open and link.last_error
    assert link.read() == b"" and link.write(b"y") is False
    device.plug()
    t0 = time.monotonic()
    got = b""
    # The device streams (as the firmware's telemetry does); pyserial flushes input when it opens.
    while b"hello" not in got and time.monotonic() - t0 < 5.0:  # a bound against hanging, not a timing target
        device.send(b"hello\n")
        got += link.read()
    assert b"hello" in got
    assert link.connects == 2


def test_a_missing_port_is_retried_not_raised(tmp_path):
    link = SerialLink(str(tmp_path / "nothing"), retry_s=0.05)
    for _ in range(5):
        assert link.read() == b""
    assert not link.is_open
    assert "nothing" in link.last_error or "No such file" in link.last_error
