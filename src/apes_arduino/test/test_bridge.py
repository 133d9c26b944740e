"""HeadBridge over a fake link: decoding, pings, the mute used by the watchdog test, refused targets, reconnects."""

import math

import pytest

from apes_arduino import protocol
from apes_arduino.bridge import HeadBridge
from apes_arduino.node_params import BridgeParams


class FakeLink:
    """What the bridge needs of a SerialLink: bytes in, bytes out, a connection count."""

    def __init__(self):
        self.inbox = bytearray()
        self.sent: list[bytes] = []
        self.connects = 1
        self.is_open = True

    def read(self) -> bytes:
        data, self.inbox = bytes(self.inbox), bytearray()
        return data

    def write(self, data: bytes) -> bool:
        if not self.is_open:
            return False
        self.sent.append(data)
        return True


def telemetry(t_ms: int, watchdog: bool = False) -> bytes:
    return protocol.encode_frame(
        protocol.Telemetry(t_ms, 1.5, -2.0, 1.5, -2.0, 0, 0, 10, 12, protocol.Flags(watchdog=watchdog), t_ms % 65536)
    )


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def rig():
    link, clock = FakeLink(), Clock()
    return link, clock, HeadBridge(link, BridgeParams(ping_period_s=0.2), clock=clock)


def test_telemetry_is_decoded_and_kept(rig):
    link, clock, bridge = rig
    link.inbox += telemetry(100) + telemetry(120, watchdog=True)
    clock.t = 3.0
    frames = bridge.poll()
    assert [f.t_ms for f in frames] == [100, 120]
    assert bridge.telemetry.t_ms == 120 and bridge.telemetry.flags.watchdog
    assert bridge.telemetry.pan_deg == pytest.approx(1.5)
    assert bridge.telemetry_time == 3.0
    assert bridge.stats.frames_good == 2 and bridge.stats.frames_bad == 0


def test_a_ping_every_period_and_its_round_trip(rig):
    link, clock, bridge = rig
    for t in (0.0, 0.1, 0.19, 0.2, 0.3, 0.41):
        clock.t = t
        bridge.tick()
    assert link.sent == [protocol.encode_ping()] * 3  # at 0.0, 0.2 and 0.41
    clock.t = 0.425
    link.inbox += protocol.encode_frame(protocol.Ack("PING", 0, 410))
    bridge.poll()
    assert bridge.stats.rtt_ms == pytest.approx(15.0)


def test_the_ping_period_is_the_node_parameter():
    link, clock = FakeLink(), Clock()
    bridge = HeadBridge(link, BridgeParams(ping_period_s=0.5), clock=clock)
    for t in (0.0, 0.2, 0.45, 0.5, 0.9, 1.0):
        clock.t = t
        bridge.tick()
    assert link.sent == [protocol.encode_ping()] * 3  # at 0.0, 0.5 and 1.0
    shipped = HeadBridge(FakeLink(), clock=clock)
    assert shipped.ping_period_s == BridgeParams().ping_period_s


def test_muted_host_writes_nothing_and_remembers_where_it_fell_silent(rig):
    link, clock, bridge = rig
    assert bridge.last_write_mcu_ms is None
    link.inbox += telemetry(1000)
    bridge.poll()
    assert bridge.send_target(math.radians(10.0), 0.0)
    link.inbox += telemetry(1020)
    bridge.poll()
    bridge.tick()  # a ping, written while the firmware's latest time is 1020
    assert bridge.last_write_mcu_ms == 1020
    bridge.muted = True
    link.inbox += telemetry(1040)
    bridge.poll()
    sent = len(link.sent)
    clock.t = 5.0
    bridge.tick()
    assert not bridge.send_target(0.0, 0.0)
    assert len(link.sent) == sent
    assert bridge.last_write_mcu_ms == 1020  # the firmware's watchdog counts from here, not from the mute


def test_non_finite_targets_are_refused_and_never_sent(rig):
    link, _, bridge = rig
    assert not bridge.send_target(math.nan, 0.0)
    assert not bridge.send_target(0.0, math.inf)
    assert link.sent == [] and bridge.stats.targets_rejected == 2
    assert bridge.send_target(math.radians(12.34), math.radians(-5.0))
    assert link.sent == [protocol.encode_target(12.34, -5.0)] and bridge.stats.targets_sent == 1


def test_garbage_is_counted_and_a_half_frame_dies_with_its_connection(rig):
    link, _, bridge = rig
    link.inbox += b"\x00\xff$PTTGT,1000" + telemetry(10)  # a new '$' truncates the first frame
    bridge.poll()
    assert bridge.telemetry.t_ms == 10
    assert bridge.stats.frames_bad == 1 and bridge.stats.junk_bytes == 2
    good = telemetry(20)
    link.inbox += good[:9]  # half a frame, then the Arduino resets
    bridge.poll()
    link.connects = 2
    link.inbox += good[9:] + telemetry(30)
    frames = bridge.poll()
    assert [f.t_ms for f in frames] == [30]  # the old half frame's tail is junk on the new connection
    assert bridge.stats.frames_good == 2  # 10 on the first connection (kept) and 30; 20 never completed
    assert bridge.stats.connects == 2
