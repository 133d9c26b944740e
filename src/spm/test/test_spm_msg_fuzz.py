"""The bad-input corpus of what the place model reads (hypothesis): recognition/labelled_candidates
(LabelledCandidateArray), exploration/done and exploration/state, learning/renamed (String), and the scene graphs
of spm/graph, spm/ssm and recognize_place (SceneGraph), with out-of-range, NaN, empty and oversized fields, through
the library path of the nodes' callbacks. Each is taken or is the library's own one-line error, never another
exception; a refused fixation leaves the place model as it was, a good one afterwards is taken, and what is taken
merges into the place model and reports finite directions to look at again."""

import json
import math
import pickle
from collections import Counter
from types import SimpleNamespace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import RegionOfInterest

from apes_common.fuzzing import FLOATS, UINT32, VALUES, messages
from spm.graph import SceneGraph
from spm.mission import _done, _restart_if_idle, _started
from spm.params import SpmParams
from spm.place_model import PlaceModel, fixation_inputs
from spm.place_recognition import recognize_place

attentive = messages("attentive_robot")
recognition = messages("object_recognition")
spm_msg = messages("spm")
from spm.ros_msgs import graph_from_msg, merged_count, renamed_labels  # noqa: E402 (after the message classes)

FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
LABELS = ["chair", "table", "lamp", "unknown"]
PARAMS = SpmParams()


def one_line(err: BaseException) -> None:
    assert str(err) and "\n" not in str(err), repr(err)


def stored_spm() -> SceneGraph:
    """The place model of an earlier base point, for the merges to register against."""
    return SceneGraph(
        np.array([[0.3, 0.0], [-0.4, 0.1], [1.0, -0.2]]),
        ["chair", "table", "lamp"],
        [3, 2, 2],
        [Counter(chair=3), Counter(table=2), Counter(lamp=2)],
        [0.9, 0.8, 0.7],
        None,
        {(0, 1), (1, 2)},
        [2.0, np.nan, 3.0],
    )


@st.composite
def labelled_candidates(draw):
    good = draw(st.booleans())
    pan = draw(st.floats(-1.5, 1.5) if good else FLOATS)
    tilt = draw(st.floats(-0.8, 0.8) if good else FLOATS)
    cand = attentive.ObjectCandidate(
        id=draw(UINT32),
        pan=pan,
        tilt=tilt,
        angular_radius=draw(st.floats(0.01, 0.3) | FLOATS),
        solid_angle=draw(st.floats(1e-4, 0.05) | FLOATS),
        area_px=draw(st.integers(1, 5000) | UINT32),
        range=draw(st.floats(0.5, 5.0) | FLOATS),
        bbox=RegionOfInterest(
            x_offset=draw(UINT32), y_offset=draw(UINT32), width=draw(st.integers(1, 100) | UINT32), height=draw(UINT32)
        ),
    )
    return recognition.LabelledCandidate(
        candidate=cand,
        label=draw(st.sampled_from(LABELS) | st.text(max_size=8)),
        probability=draw(st.floats(0.0, 1.0) | FLOATS),
        feature=draw(st.lists(st.floats(-1, 1) | FLOATS, max_size=4)),
    )


@st.composite
def labelled_arrays(draw, base_point=None):
    out = recognition.LabelledCandidateArray(
        fixation_index=draw(UINT32),
        base_point=draw(st.sampled_from([0, 1, 2**32 - 1])) if base_point is None else base_point,
        backbone=draw(st.text(max_size=8)),
    )
    out.candidates = draw(st.lists(labelled_candidates(), max_size=6) | st.just([]))
    return out


def snapshot(model: PlaceModel) -> bytes:
    return pickle.dumps((model.spm, model.merged, model.open))


@FUZZ
@given(msgs=st.lists(labelled_arrays(), min_size=1, max_size=4), done=st.sampled_from([0, 1, 7, 2**32 - 1]))
def test_labelled_fixations_are_added_or_give_one_error_line_and_a_refused_one_changes_nothing(msgs, done):
    """The spm node's on_labelled (fixation_inputs, PlaceModel.add_fixation, pending) and, on exploration/done, its
    merge (merge_base_point, commit), against a stored place model."""
    model = PlaceModel(PARAMS, stored_spm(), merged=1, class_sizes={"chair": 0.6})
    for m in msgs:
        before = snapshot(model)
        try:
            model.add_fixation(m.base_point, *fixation_inputs(m))
        except ValueError as err:
            one_line(err)
            assert snapshot(model) == before
        pending = model.pending(m.base_point)
        assert pending.ndim == 2 and pending.shape[1] == 2 and np.all(np.isfinite(pending))  # LookTargets
    good = recognition.LabelledCandidateArray(base_point=msgs[-1].base_point, fixation_index=99)
    good.candidates = [
        recognition.LabelledCandidate(
            candidate=attentive.ObjectCandidate(pan=0.31, tilt=0.0, solid_angle=0.01, area_px=900, range=2.0),
            label="chair",
            probability=0.9,
        )
    ]
    try:
        model.add_fixation(good.base_point, *fixation_inputs(good))
    except ValueError as err:  # only a base point whose earlier fixations had features
        assert "feature" in str(err)
    for b in {m.base_point for m in msgs} | {done}:
        try:
            result = model.merge_base_point(b)
        except ValueError as err:  # the node logs it and discards the base point
            one_line(err)
            model.discard(b)
            continue
        if result is not None:
            assert np.all(np.isfinite(result.spm.directions))
            model.commit(result)


@st.composite
def scene_graph_msgs(draw):
    n = draw(st.integers(0, 6))
    out = spm_msg.SceneGraph(place=draw(st.text(max_size=8)), kind=draw(st.integers(0, 255)), base_point=draw(UINT32))
    for _ in range(n):
        out.nodes.append(
            spm_msg.SceneNode(
                id=draw(UINT32),
                label=draw(st.sampled_from(LABELS) | st.text(max_size=8)),
                label_probability=draw(st.floats(0, 1, width=32) | FLOATS),
                pan=draw(st.floats(-1.5, 1.5) | FLOATS),
                tilt=draw(st.floats(-0.8, 0.8) | FLOATS),
                observations=draw(UINT32),
                range=draw(st.floats(0.5, 5.0) | FLOATS),
            )
        )
    ids = st.integers(0, max(n - 1, 0)) | UINT32
    for _ in range(draw(st.integers(0, 6))):
        out.edges.append(spm_msg.SceneEdge(source=draw(ids), target=draw(ids), angular_distance=draw(FLOATS)))
    return out


@FUZZ
@given(msg=scene_graph_msgs())
def test_scene_graphs_are_read_and_recognised_or_give_one_error_line(msg):
    """spm/graph and spm/ssm as the missions and the demo read them (merged_count, graph_from_msg), and
    recognize_place's request (graph_from_msg, then the place recognition against a stored place)."""
    try:
        assert merged_count(msg) == msg.base_point and msg.kind == msg.SPM
    except ValueError as err:
        one_line(err)
        assert msg.kind != msg.SPM
    try:
        graph = graph_from_msg(msg)
    except ValueError as err:
        return one_line(err)
    assert len(graph) == len(msg.nodes) and np.all(np.isfinite(graph.directions))
    result = recognize_place(graph, {"lab": stored_spm(), "empty": SceneGraph.empty()}, PARAMS)
    assert result.best in ("", "lab", "empty") and math.isfinite(result.confidence)


ODD_TEXT = st.text() | st.just("[" * 100_000) | st.just('{"old": "a", "new": ' * 5000)


@FUZZ
@given(data=ODD_TEXT | VALUES.map(json.dumps) | st.fixed_dictionaries({"old": VALUES, "new": VALUES}).map(json.dumps))
def test_renames_are_taken_or_give_one_error_line(data):
    """learning/renamed as the spm node's on_renamed reads it, then the rename in the place model."""
    try:
        old, new = renamed_labels(data)
    except ValueError as err:
        return one_line(err)
    assert isinstance(old, str) and isinstance(new, str) and old != new
    model = PlaceModel(PARAMS, stored_spm(), merged=1)
    model.rename_label(old, new)
    assert len(model.spm) == 3


@FUZZ
@given(
    state=st.integers(0, 255),
    base_point=UINT32,
    fixations=UINT32,
    reason=st.text(),
    b=st.sampled_from([0, 1, 2**32 - 1]),
)
def test_exploration_states_steer_the_mission(state, base_point, fixations, reason, b):
    """exploration/state as the missions read it (place_mission, the demo) and the spm node's on_state."""
    msg = attentive.ExplorationState(state=state, base_point=base_point, fixations=fixations, reason=reason)
    started, done = _started(msg, b), _done(msg, b)
    assert done <= started and (started <= (base_point == b))
    starts = []
    io = SimpleNamespace(state=lambda: msg, clock=lambda: 0.0, log=lambda text: None, start=starts.append)
    assert _restart_if_idle(io, b, []) is False
    assert starts == ([b] if state == msg.IDLE else [])
