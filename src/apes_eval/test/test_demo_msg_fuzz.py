"""The bad-input corpus of what the demo mission reads for its report (hypothesis): exploration/fixation,
ground_truth/objects, recognition/labelled_candidates with ground_truth/instances, spm/ssm, spm/graph and spm/matches,
with out-of-range, NaN, empty and oversized fields, through the library path of the demo's callbacks and its
report. Each is recorded, scored and drawn, or is the library's own one-line error, never another exception; a
refused labelled fixation leaves the scorer as it was, and a good one afterwards is scored."""

import math
import pickle

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import Image, RegionOfInterest

from apes_common.fuzzing import FLOATS, UINT32, image_fields, messages
from apes_common.image_conversion import ImageEncodingError, image_to_numpy, numpy_to_image
from apes_eval.mission_report import BasePointRecord, apf_figure, base_point_figures, merge_figure, merge_records
from apes_eval.place_model import MissionScorer, score_labelled_message
from apes_eval.stitching import EquirectMosaic
from spm.params import SpmParams

attentive = messages("attentive_robot")
recognition = messages("object_recognition")
spm_msg = messages("spm")
sim = messages("apes_sim")
from spm.ros_msgs import graph_from_msg  # noqa: E402 (after the message classes)

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
W, H = 48, 36
LABELS = ["chair", "table", "unknown"]
ANGLES = st.floats(-1.5, 1.5) | FLOATS


def one_line(err: BaseException) -> None:
    assert str(err) and "\n" not in str(err), repr(err)


def mosaic() -> EquirectMosaic:
    return EquirectMosaic((-120.0, 120.0), (-60.0, 60.0), 4.0)


def roi(x, y, w, h) -> RegionOfInterest:
    return RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h)


@st.composite
def object_candidates(draw):
    box = roi(draw(st.integers(0, W) | UINT32), draw(st.integers(0, H) | UINT32), draw(st.integers(0, W) | UINT32),
              draw(st.integers(0, H) | UINT32))  # fmt: skip
    mask = Image()
    if draw(st.booleans()):
        mask = Image(**draw(image_fields(st.sampled_from(["mono8", "rgb8", "32FC1"]), st.integers(0, 12))))
    return attentive.ObjectCandidate(
        id=draw(UINT32),
        pan=draw(ANGLES),
        tilt=draw(ANGLES),
        angular_radius=draw(st.floats(0.01, 0.3) | FLOATS),
        solid_angle=draw(st.floats(1e-4, 0.05) | FLOATS),
        area_px=draw(UINT32),
        range=draw(st.floats(0.5, 5.0) | FLOATS),
        bbox=box,
        mask=mask,
    )


@st.composite
def fixation_msgs(draw):
    return attentive.Fixation(
        index=draw(UINT32),
        base_point=0,
        pan=draw(ANGLES),
        tilt=draw(ANGLES),
        source=draw(st.sampled_from(["apf", "second_look", ""]) | st.text(max_size=6)),
        candidates=draw(st.lists(object_candidates(), max_size=4)),
    )


@st.composite
def ground_truth(draw):
    objects = [
        sim.GroundTruthObject(
            id=draw(UINT32 | st.integers(0, 3)),
            label=draw(st.sampled_from(LABELS) | st.text()),
            pan=draw(ANGLES),
            tilt=draw(ANGLES),
        )  # fmt: skip
        for _ in range(draw(st.integers(0, 4)))
    ]
    return sim.GroundTruthObjectArray(base_point=draw(UINT32), objects=objects)


@FUZZ
@given(fixations=st.lists(fixation_msgs(), max_size=4), objects=ground_truth())
def test_fixations_and_ground_truth_make_the_base_points_figures(fixations, objects):
    """The demo's on_fixation (BasePointRecord.add_fixation), arrived()'s ground truth in the field, and the
    report's figures of the base point."""
    rec = BasePointRecord(0, mosaic())
    rec.objects = [
        (o.id, o.label, (o.pan, o.tilt)) for o in objects.objects if -1.6 <= o.pan <= 1.6 and -1.6 <= o.tilt <= 1.6
    ]
    for m in fixations:
        try:
            rec.add_fixation(m)
        except ValueError as err:
            one_line(err)
    figures = base_point_figures(rec, 8.0)
    assert figures["movements"] + figures["second_looks"] == len(rec.fixations)
    assert math.isfinite(figures["path_length_deg"]) and math.isfinite(figures["path_ratio"])
    assert apf_figure(rec.mosaic, rec).shape == rec.mosaic.image.shape


@st.composite
def scene_graphs(draw, kind):
    """A graph of good nodes and edges, or one whose directions and edges are anything."""
    bad = draw(st.booleans())
    angles = ANGLES if bad else st.floats(-1.5, 1.5)
    n = draw(st.integers(0, 4))
    out = spm_msg.SceneGraph(place="lab", kind=kind, base_point=draw(st.integers(0, 2) | UINT32))
    out.nodes = [
        spm_msg.SceneNode(
            id=k,
            label=draw(st.sampled_from(LABELS) | st.text(max_size=5)),
            pan=draw(angles),
            tilt=draw(angles),
            observations=draw(UINT32),
            range=draw(FLOATS),
        )  # fmt: skip
        for k in range(n)
    ]
    ids = st.integers(0, max(n - 1, 0)) | UINT32 if bad else st.integers(0, max(n - 1, 0))
    edges = [(draw(ids), draw(ids)) for _ in range(draw(st.integers(0, 3)) if bad or n > 1 else 0)]
    out.edges = [spm_msg.SceneEdge(source=i, target=j) for i, j in edges if bad or i != j]
    return out


@st.composite
def matches(draw, ssms):
    """A MergeMatches of one of the SSMs (as many merged nodes as it has, or not), node indices in range or not."""
    b = draw(st.sampled_from([int(m.base_point) for m in ssms] or [0]) | UINT32)
    n = next((len(m.nodes) for m in ssms if int(m.base_point) == b), 0)
    ids = st.integers(0, 4) | UINT32
    merged = draw(st.lists(ids, min_size=n, max_size=n) | st.lists(ids, max_size=5))
    return spm_msg.MergeMatches(place="lab", base_point=b, ssm_nodes=draw(st.lists(ids, max_size=5)),
                                spm_nodes=draw(st.lists(ids, max_size=5)), merged_nodes=merged)  # fmt: skip


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    ssms=st.lists(scene_graphs(spm_msg.SceneGraph.SSM), min_size=1, max_size=3),
    spms=st.lists(scene_graphs(spm_msg.SceneGraph.SPM), min_size=1, max_size=3),
    data=st.data(),
)
def test_scene_graphs_and_matches_make_the_merge_figures(ssms, spms, data):
    """The demo's on_ssm, on_spm (graph_from_msg) and on_matches, then the report's Fig. 3.7 of each merge."""
    for k, m in enumerate(spms):  # the SPM after k + 1 merges, as the spm node publishes them
        m.base_point = k + 1
    merges = data.draw(st.lists(matches(ssms), max_size=3))
    graphs = {"ssm": {}, "spm": {}}
    for kind, msgs in (("ssm", ssms), ("spm", spms)):
        for m in msgs:
            try:
                graphs[kind][int(m.base_point)] = graph_from_msg(m)
            except ValueError as err:
                one_line(err)
    got = [(int(m.base_point), list(m.ssm_nodes), list(m.merged_nodes)) for m in merges]
    for r in merge_records(graphs["ssm"], graphs["spm"], got):
        assert all(i < len(r["ssm"]) and j < len(r["spm"]) for i, j in r["pairs"])
        assert merge_figure(mosaic(), r["ssm"], mosaic(), r["spm"], r["pairs"]).ndim == 3


def test_a_match_naming_a_node_the_place_model_lacks_is_left_out_of_the_figure():
    """spm/matches' merged_nodes are uint32: one past the SPM's nodes made the figure an IndexError."""
    ssm, spm = spm_msg.SceneGraph(), spm_msg.SceneGraph()
    ssm.nodes = [spm_msg.SceneNode(pan=0.1), spm_msg.SceneNode(pan=0.2)]
    spm.nodes = [spm_msg.SceneNode(pan=0.1)]
    (r,) = merge_records({0: graph_from_msg(ssm)}, {1: graph_from_msg(spm)}, [(0, [0, 1], [0, 5])])
    assert r["pairs"] == [(0, 0)]
    assert merge_figure(mosaic(), r["ssm"], mosaic(), r["spm"], r["pairs"]).ndim == 3


@st.composite
def labelled_fixations(draw):
    out = recognition.LabelledCandidateArray(fixation_index=draw(st.integers(0, 3) | UINT32), base_point=0)
    out.candidates = [
        recognition.LabelledCandidate(
            candidate=draw(object_candidates()),
            label=draw(st.sampled_from(LABELS)),
            probability=draw(st.floats(0, 1) | FLOATS),
        )  # fmt: skip
        for _ in range(draw(st.integers(0, 3)))
    ]
    return out


@st.composite
def instance_images(draw):
    """ground_truth/instances: id + 1 per pixel (16UC1) of the scene's objects or others, or fields right or wrong."""
    if draw(st.booleans()):
        return Image(**draw(image_fields(st.sampled_from(["16UC1", "mono8", "rgb8"]), st.integers(0, 40))))
    ids = np.array(draw(st.lists(st.integers(0, 4) | st.integers(0, 65535), min_size=1, max_size=6)), np.uint16)
    return Image(**vars(numpy_to_image(np.resize(ids, H * W).reshape(H, W), "16UC1")))


def scorer_state(scorer: MissionScorer):
    models = pickle.dumps([(m.spm, m.open) for m in scorer.models.values()])
    return list(scorer.labelled), set(scorer.in_view), len(scorer.discovery_frames), dict(scorer._fixations), models


@FUZZ
@given(pairs=st.lists(st.tuples(labelled_fixations(), instance_images(), st.booleans()), min_size=1, max_size=3))
def test_labelled_fixations_are_scored_or_give_one_error_line_and_a_refused_one_changes_nothing(pairs):
    """The demo's score_ready: the instance image of the fixation's frame, then score_labelled_message."""
    scorer = MissionScorer({0: "chair", 1: "table", 2: "lamp", 3: "wall"}, LABELS, "unknown", SpmParams())
    for msg, inst, look in pairs:
        before = scorer_state(scorer)
        try:
            instance = image_to_numpy(inst).astype("int64") - 1  # id + 1 in the image
            score_labelled_message(scorer, msg, instance, look)
        except (ImageEncodingError, ValueError) as err:
            one_line(err)
            assert scorer_state(scorer) == before
    good = recognition.LabelledCandidateArray(base_point=0, fixation_index=9)
    cand = attentive.ObjectCandidate(pan=0.1, tilt=0.0, solid_angle=0.01, area_px=100, bbox=roi(4, 4, 10, 10))
    good.candidates = [recognition.LabelledCandidate(candidate=cand, label="chair", probability=0.9)]
    instance = np.full((H, W), -1, np.int64)
    instance[4:14, 4:14] = 0
    n = len(scorer.labelled)
    score_labelled_message(scorer, good, instance)
    assert len(scorer.labelled) == n + 1
    scorer.end_base_point(0)
    assert "base_points" in scorer.figures()
