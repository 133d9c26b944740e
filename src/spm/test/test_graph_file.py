"""Scene graph JSON files: round trip, the database's export read back, malformed files refused in one line."""

from collections import Counter

import numpy as np
import pytest

from spm.database import PlaceDatabase
from spm.graph import SceneGraph
from spm.graph_file import GraphFileError, read_graph, write_graph


def graph(features=True):
    return SceneGraph(
        [(0.1, -0.2), (0.5, 0.3), (-1.0, 0.0)],
        ["chair", "table", "unknown"],
        [3, 1, 2],
        [Counter(chair=2, unknown=1), Counter(table=1), Counter(unknown=2)],
        [0.8, 0.6, 0.3],
        np.arange(9.0).reshape(3, 3) if features else None,
        {(0, 1), (1, 2)},
    )


@pytest.mark.parametrize("features", [True, False])
def test_round_trip(tmp_path, features):
    g = graph(features)
    write_graph(tmp_path / "g.json", g, scene="lab", base_point=1)
    back, meta = read_graph(tmp_path / "g.json")
    assert meta == {"scene": "lab", "base_point": 1}
    np.testing.assert_allclose(back.directions, g.directions, atol=1e-12)
    assert list(back.labels) == list(g.labels) and back.votes == g.votes and back.edges == g.edges
    np.testing.assert_array_equal(back.counts, g.counts)
    if features:
        np.testing.assert_array_equal(back.features, g.features)
    else:
        assert back.features is None


def test_the_database_export_reads_back(tmp_path):
    with PlaceDatabase(tmp_path / "p.db") as db:
        db.save("lab", graph())
        db.export_json("lab", tmp_path / "lab.json")
    back, meta = read_graph(tmp_path / "lab.json")
    assert meta["place"] == "lab" and meta["scene_models"] == 1
    assert list(back.labels) == ["chair", "table", "unknown"]


@pytest.mark.parametrize(
    "text, why",
    [
        ("not json", "not a scene graph file"),
        ("[1, 2]", "not a JSON object"),
        ('{"edges": []}', "missing key 'nodes'"),
        ('{"nodes": [{"id": 1, "label": "a", "pan_deg": 0, "tilt_deg": 0, "count": 1, "probability": 1}]}', "0..n-1"),
        (
            '{"nodes": [{"id": 0, "label": "a", "pan_deg": 0, "tilt_deg": 0, "count": 1, "probability": 1}],'
            ' "edges": [[0, 3]]}',
            "does not join",
        ),
        (
            '{"nodes": [{"id": 0, "label": "a", "pan_deg": 0, "tilt_deg": 0, "count": 1e999, "probability": 1}]}',
            "infinity",
        ),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ],
)
def test_malformed_files_are_one_line_errors(tmp_path, text, why):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(GraphFileError, match=why) as err:
        read_graph(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)
    assert path.read_text() == text  # untouched


def test_missing_file(tmp_path):
    with pytest.raises(GraphFileError, match="no such graph file"):
        read_graph(tmp_path / "none.json")
