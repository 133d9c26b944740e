"""Test support for the bad-input corpus: a document (parsed JSON or YAML) with one field replaced by a value of any
kind, and the fields of messages (images, joint states) right or wrong, as hypothesis strategies. Imported by tests
only (hypothesis is a test requirement); no message classes here, the tests build the messages."""

from __future__ import annotations

import copy
import importlib
import math
import pkgutil
from collections.abc import Iterator
from types import ModuleType
from typing import Any

import numpy as np
from hypothesis import strategies as st

from apes_common.image_conversion import ENCODINGS

LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
VALUES = st.recursive(
    LEAVES,
    lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(max_size=6), c, max_size=3)),
    max_leaves=8,
)


def field_paths(doc: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every key path of a nested dict/list document."""
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for key, value in items:
        yield (*prefix, key)
        yield from field_paths(value, (*prefix, key))


def replaced(doc: Any, path: tuple, value: Any) -> Any:
    """A deep copy of doc with the field at path replaced by value."""
    out = copy.deepcopy(doc)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def mutations(doc: Any):
    """A strategy of doc with any one field replaced by a value of any kind."""
    return st.tuples(st.sampled_from(list(field_paths(doc))), VALUES).map(lambda pv: replaced(doc, *pv))


# -- message fields ---------------------------------------------------------------------------------------------
FLOATS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 5e-324, -1.0, 1e300, -1e300, math.nan, math.inf, -math.inf]
)
UINT32 = st.integers(0, 2**32 - 1) | st.sampled_from([0, 1, 2, 3, 16, 2**31, 2**32 - 1])
SIDES = st.integers(0, 24) | st.sampled_from([0, 1, 2**16, 2**31, 2**32 - 1])
ENCODING = st.sampled_from(sorted(ENCODINGS)) | st.sampled_from(["", "RGB8", "yuv422", "8UC3", "bgra8"]) | st.text()
FILLS = {
    "zeros": b"\x00",
    "ones": b"\xff",
    "nan": np.float32(np.nan).tobytes(),
    "inf": np.float32(np.inf).tobytes(),
    "negative": np.float32(-1.5).tobytes(),
}
MAX_DATA = 1 << 16  # bytes a drawn image holds at most (one of step * height more is short of data)


@st.composite
def image_fields(draw, encodings=ENCODING, sides=SIDES):
    """The fields of a sensor_msgs/Image (a dict) whose sizes, step, byte order, encoding and buffer length are
    each right or wrong, the buffer random or filled with zeros, 0xff, NaN, inf or negative floats."""
    h, w, encoding = draw(sides), draw(sides), draw(encodings)
    dtype, channels = ENCODINGS.get(encoding, (np.dtype(np.uint8), 1))
    row = w * channels * dtype.itemsize
    step = draw(st.sampled_from([row, row + 1, row + 3, max(row - 1, 0), 0]) | UINT32)
    n = draw(st.sampled_from([step * h, step * h + 5, max(step * h - 1, 0), 0]) | st.integers(0, 256))
    n = n if n <= MAX_DATA else draw(st.integers(0, 256))
    fill = draw(st.sampled_from(["random", *FILLS]))
    if fill == "random":
        data = np.random.default_rng(draw(st.integers(0, 2**32 - 1))).integers(0, 256, n, np.uint8).tobytes()
    else:
        data = (FILLS[fill] * (n // len(FILLS[fill]) + 1))[:n]
    return dict(height=h, width=w, encoding=encoding, is_bigendian=draw(st.integers(0, 255)), step=step, data=data)


@st.composite
def joint_lists(draw, joints, values=FLOATS):
    """(name, position) lists of a sensor_msgs/JointState: odd, empty, duplicate and oversized names, with or
    without the joints; as many positions as names, none, one more or one fewer; the last ones drawn from values."""
    names = draw(st.lists(st.sampled_from([*joints, ""]) | st.text(max_size=12), max_size=5))
    if draw(st.booleans()):
        names = [f"j{i}" for i in range(2000)] + names
    if draw(st.booleans()):
        names = names + list(draw(st.permutations(joints)))
    n = draw(st.sampled_from([len(names), 0, max(len(names) - 1, 0), len(names) + 1]))
    tail = draw(st.lists(values, min_size=min(n, 6), max_size=min(n, 6)))
    return names, [0.25] * (n - len(tail)) + tail


def messages(package: str) -> ModuleType:
    """A workspace package's generated message classes (package.msg, from the sourced catkin devel space). The
    conftest puts the package's src folder first on sys.path, which hides the devel space's half of the package:
    its __path__ is extended over both, as the devel space's own __init__ does."""
    pkg = importlib.import_module(package)
    pkg.__path__ = pkgutil.extend_path(pkg.__path__, package)
    return importlib.import_module(f"{package}.msg")
