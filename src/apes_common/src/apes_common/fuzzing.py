"""Test support for the bad-input corpus: a document (parsed JSON or YAML) with one field replaced by a value of any
kind, as hypothesis strategies. Imported by tests only (hypothesis is a test requirement)."""

from __future__ import annotations

import copy
from collections.abc import Iterator
from typing import Any

from hypothesis import strategies as st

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
