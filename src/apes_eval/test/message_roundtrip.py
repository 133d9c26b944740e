#!/usr/bin/env python3
"""rostest: every APES message and service builds, serialises and round-trips through a live ROS master intact."""

import importlib
import random
import sys
import time
import unittest
from io import BytesIO

import genpy
import rospy
import rostest

PACKAGES = ["apes_arduino", "apes_head", "attentive_robot", "object_recognition", "spm", "apes_sim"]
NUMERIC = {
    "bool": lambda r: r.random() < 0.5,
    "int8": lambda r: r.randint(-128, 127),
    "uint8": lambda r: r.randint(0, 255),
    "int16": lambda r: r.randint(-32768, 32767),
    "uint16": lambda r: r.randint(0, 65535),
    "int32": lambda r: r.randint(-(2**31), 2**31 - 1),
    "uint32": lambda r: r.randint(0, 2**32 - 1),
    "int64": lambda r: r.randint(-(2**63), 2**63 - 1),
    "uint64": lambda r: r.randint(0, 2**64 - 1),
    "float32": lambda r: float(__import__("numpy").float32(r.uniform(-1e3, 1e3))),
    "float64": lambda r: r.uniform(-1e6, 1e6),
    "string": lambda r: "".join(r.choice("abc xyz_0123") for _ in range(r.randint(0, 12))),
}


def _types_of(module_name):
    mod = importlib.import_module(module_name)
    found = (getattr(mod, n) for n in dir(mod))
    return [c for c in found if isinstance(c, type) and hasattr(c, "_type")]


def message_classes():
    classes = []
    for pkg in PACKAGES:
        for kind in ("msg", "srv"):
            try:
                found = _types_of(f"{pkg}.{kind}")
            except ModuleNotFoundError:
                continue
            for cls in found:
                if kind == "srv" and hasattr(cls, "_request_class"):
                    classes += [cls._request_class, cls._response_class]
                elif issubclass(cls, genpy.Message):
                    classes.append(cls)
    return classes


def fill(msg, rng):
    """Random values in every field, recursively (arrays get 0-3 elements)."""
    for name, typ in zip(msg.__slots__, msg._slot_types, strict=True):
        setattr(msg, name, _value(typ, rng))
    return msg


def _value(typ, rng):
    if typ.endswith("]"):
        base, size = typ[:-1].split("[")
        n = int(size) if size else rng.randint(0, 3)
        if base == "uint8":
            return bytes(rng.randint(0, 255) for _ in range(n))
        return [_value(base, rng) for _ in range(n)]
    if typ in NUMERIC:
        return NUMERIC[typ](rng)
    if typ in ("time", "duration"):
        cls = genpy.Time if typ == "time" else genpy.Duration
        return cls(rng.randint(0, 2**31 - 1), rng.randint(0, 999999999))
    if typ == "char" or typ == "byte":
        return rng.randint(0, 255 if typ == "char" else 127)
    if typ == "Header":
        typ = "std_msgs/Header"
    pkg, name = typ.split("/")
    return fill(getattr(importlib.import_module(f"{pkg}.msg"), name)(), rng)


class MessageRoundTrip(unittest.TestCase):
    def test_every_type_serialises_and_deserialises_intact(self):
        classes = message_classes()
        expected = {
            "attentive_robot/ObjectCandidate",
            "attentive_robot/Fixation",
            "object_recognition/LabelledCandidate",
            "spm/SceneGraph",
            "apes_head/LookAtAction",
            "apes_arduino/HeadTelemetry",
            "spm/ListPlacesResponse",
            "object_recognition/RecognizeImageRequest",
            "apes_sim/MoveToBasePointRequest",
        }
        self.assertTrue(expected <= {c._type for c in classes}, expected - {c._type for c in classes})
        rng = random.Random(11)
        for cls in classes:
            for _ in range(3):
                msg = fill(cls(), rng)
                buf = BytesIO()
                msg.serialize(buf)
                out = cls().deserialize(buf.getvalue())
                self.assertEqual(out, msg, cls._type)

    def test_messages_cross_a_live_master_intact(self):
        from attentive_robot.msg import Fixation
        from spm.msg import SceneGraph

        rng = random.Random(5)
        for cls in (Fixation, SceneGraph):
            sent = fill(cls(), rng)
            received = []
            topic = "/roundtrip/" + cls.__name__.lower()
            sub = rospy.Subscriber(topic, cls, received.append)
            pub = rospy.Publisher(topic, cls, queue_size=1, latch=True)
            pub.publish(sent)
            deadline = time.time() + 10.0
            while not received and time.time() < deadline:
                time.sleep(0.05)
            sub.unregister()
            pub.unregister()
            self.assertTrue(received, f"no {cls._type} arrived")
            self.assertEqual(received[0], sent)


if __name__ == "__main__":
    rospy.init_node("message_roundtrip")
    rostest.rosrun("apes_eval", "message_roundtrip", MessageRoundTrip, sys.argv)
