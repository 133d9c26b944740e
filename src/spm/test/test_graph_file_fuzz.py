"""A scene graph file with any one field replaced by a value of any kind (hypothesis) is read, or is one
GraphFileError line: never another exception (the bad-input corpus of graph files)."""

import json
from collections import Counter

import numpy as np
from hypothesis import HealthCheck, given, settings

from apes_common.fuzzing import mutations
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


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=mutations(BASE))
def test_any_field_of_any_kind_is_read_or_one_error_line(tmp_path_factory, data):
    f = tmp_path_factory.mktemp("g") / "graph.json"
    f.write_text(json.dumps(data))
    try:
        read_graph(f)
    except GraphFileError as err:
        assert "\n" not in str(err) and str(f) in str(err)
