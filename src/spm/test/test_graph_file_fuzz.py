"""A scene graph file with any one field replaced by a value of any kind (hypothesis) is read, or is one
GraphFileError line: never another exception (the bad-input corpus of graph files)."""

import copy
import json
from collections import Counter

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spm.graph import SceneGraph
from spm.graph_file import GraphFileError, graph_to_dict, read_graph

GRAPH = SceneGraph(
    np.array([[0.1, 0.0], [-0.4, 0.2], [0.9, -0.1]]),
    ["chair", "table", "unknown"],
    [3, 2, 1],
    [Counter(chair=3), Counter(table=2), Counter(unknown=1)],
    [0.9, 0.8, 0.5],
    np.arange(12, dtype=float).reshape(3, 4),
    {(0, 1), (1, 2)},
    np.array([2.0, float("nan"), 3.5]),
)
BASE = graph_to_dict(GRAPH, place="lab")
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


def paths(d, prefix=()):
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else ()
    for k, v in items:
        yield (*prefix, k)
        yield from paths(v, (*prefix, k))


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(path=st.sampled_from(list(paths(BASE))), value=VALUES)
def test_any_field_of_any_kind_is_read_or_one_error_line(tmp_path_factory, path, value):
    data = copy.deepcopy(BASE)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    f = tmp_path_factory.mktemp("g") / "graph.json"
    f.write_text(json.dumps(data))
    try:
        read_graph(f)
    except GraphFileError as err:
        assert "\n" not in str(err) and str(f) in str(err)
