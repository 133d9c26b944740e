"""Scene graphs as JSON files: the format of ``./apes place export --format json``, of the SSMs the place-model
evaluation writes, and what ``./apes place recognize --ssm FILE`` reads.

{"nodes": [{"id": k, "label", "pan_deg", "tilt_deg", "count", "probability", "votes": {label: n}, "range_m"
(optional: metres from the depth camera, absent or null when unknown), "feature": [...] (optional, on every node
or none)}, ...], "edges": [[i, j], ...], ...} with any further top-level keys
(place, scene_models, base_point, ...) kept as metadata. Node ids are 0..n-1 in order.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

from apes_common.files import write_atomic
from spm.graph import SceneGraph


class GraphFileError(ValueError):
    """A graph file that cannot be read: one line naming the file and what is wrong."""

    def __init__(self, path: str | Path, reason: str):
        super().__init__(f"{path}: {reason}")


def node_attrs(graph: SceneGraph, k: int) -> dict:
    """The scalar attributes of node k, in degrees and metres (exports and networkx); range_m only when known."""
    attrs = dict(
        label=str(graph.labels[k]),
        pan_deg=math.degrees(float(graph.directions[k, 0])),
        tilt_deg=math.degrees(float(graph.directions[k, 1])),
        count=int(graph.counts[k]),
        probability=float(graph.probabilities[k]),
    )
    if math.isfinite(graph.ranges[k]):
        attrs["range_m"] = float(graph.ranges[k])
    return attrs


def graph_to_dict(graph: SceneGraph, **meta) -> dict:
    nodes = []
    for k in range(len(graph)):
        node = dict(id=k, **node_attrs(graph, k), votes=dict(sorted(graph.votes[k].items())))
        if graph.features is not None:
            node["feature"] = [float(x) for x in graph.features[k]]
        nodes.append(node)
    return dict(**meta, nodes=nodes, edges=[[i, j] for i, j in sorted(graph.edges)])


def graph_from_dict(doc: dict) -> SceneGraph:
    """The graph of a graph_to_dict document; ValueError or KeyError on a malformed one."""
    nodes = doc["nodes"]
    if not isinstance(nodes, list):
        raise ValueError("'nodes' must be a list")
    if [int(n["id"]) for n in nodes] != list(range(len(nodes))):
        raise ValueError("node ids must be 0..n-1 in order")
    with_features = [("feature" in n) for n in nodes]
    if any(with_features) and not all(with_features):
        raise ValueError("some nodes have a feature and some none")
    directions = [(math.radians(float(n["pan_deg"])), math.radians(float(n["tilt_deg"]))) for n in nodes]
    if not all(math.isfinite(a) for d in directions for a in d):
        raise ValueError("a node direction is not finite")
    features = [[float(x) for x in n["feature"]] for n in nodes] if nodes and all(with_features) else None
    if features is not None and len({len(f) for f in features}) != 1:
        raise ValueError("node features differ in size")
    edges = set()
    for e in doc.get("edges", []):
        i, j = (int(x) for x in e)
        if not (0 <= i < len(nodes) and 0 <= j < len(nodes)) or i == j:
            raise ValueError(f"edge {e} does not join two nodes")
        edges.add((min(i, j), max(i, j)))
    return SceneGraph(
        directions,
        [str(n["label"]) for n in nodes],
        [int(n["count"]) for n in nodes],
        [Counter({str(k): int(v) for k, v in n.get("votes", {}).items()}) for n in nodes],
        [float(n["probability"]) for n in nodes],
        features,
        edges,
        [math.nan if n.get("range_m") is None else float(n["range_m"]) for n in nodes],
    )


def write_graph(path: str | Path, graph: SceneGraph, **meta) -> Path:
    """Write graph (and meta) as JSON, atomically."""
    return write_atomic(path, json.dumps(graph_to_dict(graph, **meta), indent=1) + "\n")


def read_graph(path: str | Path) -> tuple[SceneGraph, dict]:
    """(graph, metadata) of a graph JSON file; GraphFileError (one line) when it is missing or malformed."""
    p = Path(path)
    if not p.is_file():
        raise GraphFileError(p, "no such graph file")
    try:
        doc = json.loads(p.read_text())
        if not isinstance(doc, dict):
            raise ValueError("not a JSON object")
        graph = graph_from_dict(doc)
    except RecursionError:
        raise GraphFileError(p, "not a scene graph file (nested too deeply)") from None
    except (ValueError, KeyError, TypeError, AttributeError, IndexError, UnicodeDecodeError, OverflowError) as err:
        # a field of the wrong kind (a list where an object belongs, ...) is a malformed file too
        what = f"missing key {err}" if isinstance(err, KeyError) else (str(err).splitlines() or [type(err).__name__])[0]
        raise GraphFileError(p, f"not a scene graph file ({what})") from None
    return graph, {k: v for k, v in doc.items() if k not in ("nodes", "edges")}
