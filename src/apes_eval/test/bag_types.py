"""A rosbags typestore (ROS 1 Noetic) with the project's own messages registered from their .msg files, for the
tests that write mission bags."""

from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

SRC = Path(__file__).resolve().parents[2]


def typestore(*messages: str):
    """Noetic's types plus each "pkg/Name" of messages, read from that package's msg folder."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    types = {}
    for message in messages:
        pkg, name = message.split("/")
        types.update(get_types_from_msg((SRC / pkg / "msg" / f"{name}.msg").read_text(), f"{pkg}/msg/{name}"))
    ts.register(types)
    return ts
