"""The bad-input corpus of head/setpoint (sensor_msgs/JointState) as the bridge forwards it: NaN, infinite and
out-of-range angles, empty, mismatched and oversized name and position lists (hypothesis). Each is sent as one
target frame, or refused (counted, one error line, nothing written), never another exception; a good setpoint
afterwards is still sent."""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState

from apes_arduino import protocol
from apes_arduino.bridge import HeadBridge, target_error
from apes_common import fuzzing
from apes_common.fuzzing import joint_lists
from apes_common.ros_msgs import HEAD_JOINTS, head_joints

FLOATS = fuzzing.FLOATS | st.sampled_from([1.5708, 174.5, 174.6, -1e6])  # the wire's limit: 174.53 rad


class FakeLink:
    def __init__(self):
        self.sent: list[bytes] = []
        self.connects, self.is_open = 1, True

    def read(self) -> bytes:
        return b""

    def write(self, data: bytes) -> bool:
        self.sent.append(data)
        return True


def setpoints():
    return joint_lists(HEAD_JOINTS, FLOATS).map(lambda lists: JointState(name=lists[0], position=lists[1]))


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(msg=setpoints())
def test_setpoints_are_sent_or_refused_with_one_error_line(msg):
    link = FakeLink()
    bridge = HeadBridge(link)
    try:
        angles = head_joints(msg, finite=False)
    except ValueError as err:
        assert str(err) and "\n" not in str(err)
        angles = None
    if angles is not None:
        why = target_error(*angles)
        assert "\n" not in why
        assert bridge.send_target(*angles) == (not why)
        if why:
            assert link.sent == [] and bridge.stats.targets_rejected == 1
        else:
            assert link.sent == [protocol.encode_target(*(math.degrees(a) for a in angles))]
    assert link.sent == [] or bridge.stats.targets_sent == 1
    sent = len(link.sent)
    assert bridge.send_target(0.2, -0.1)  # a good setpoint afterwards goes out
    assert len(link.sent) == sent + 1
