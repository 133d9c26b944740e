"""The bad-input corpus of what the recogniser and the learner read (hypothesis): exploration/fixation (Fixation:
its image, the candidates' boxes, masks and areas) and recognition/labelled_candidates (LabelledCandidateArray:
features, boxes, ranges, probabilities) with out-of-range, NaN, empty and oversized fields, through the library path
of the nodes' callbacks. Each gives labels, or a stored candidate, or the library's own one-line error, never
another exception; a refused candidate leaves the learner's store as it was, and a good one afterwards is stored."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import Image, RegionOfInterest

from apes_common.fuzzing import FLOATS, UINT32, image_fields, messages
from apes_common.image_conversion import numpy_to_image
from object_recognition.bundle import ModelBundle
from object_recognition.node_params import LearnerNodeParams
from object_recognition.recognizer import Recognizer
from object_recognition.ros_msgs import recognition_inputs, unknown_inputs
from object_recognition.unknown_store import UnknownStore

attentive = messages("attentive_robot")
recognition = messages("object_recognition")
W, H = 64, 48
F = 6  # the stand-in backbone's feature size


class ColourBackbone:
    """A stand-in backbone: mean and spread of each channel (as test_training's)."""

    name = "colour"
    input_size = 32
    feature_size = F

    def features(self, crops):
        return np.array([np.r_[c.reshape(-1, 3).mean(0), c.reshape(-1, 3).std(0)] for c in crops], np.float32)


def bundle() -> ModelBundle:
    rng = np.random.default_rng(0)
    labels = ["chair", "table", "unknown"]
    meta = {"backbone": "colour", "input_size": 32, "crop_margin": 0.15, "unknown_threshold": 0.4}
    return ModelBundle(labels, rng.normal(size=(3, F)), np.zeros(3), np.full(F, 100.0), np.full(F, 50.0), meta)


RECOGNIZER = Recognizer(bundle(), backbone=ColourBackbone())


def scene() -> np.ndarray:
    img = np.full((H, W, 3), 120, np.uint8)
    img[10:30, 20:40] = (200, 40, 40)
    return img


def one_line(err: BaseException) -> None:
    assert str(err) and "\n" not in str(err), repr(err)


SIZES = st.integers(0, 80) | UINT32


def roi(x, y, w, h) -> RegionOfInterest:
    return RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h)


@st.composite
def boxes(draw):
    """A bbox inside the image, or of any uint32 offsets and sizes."""
    if draw(st.booleans()):
        x, y = draw(st.integers(0, W - 1)), draw(st.integers(0, H - 1))
        return roi(x, y, draw(st.integers(1, W - x)), draw(st.integers(1, H - y)))
    return roi(draw(SIZES), draw(SIZES), draw(SIZES), draw(SIZES))


@st.composite
def masks(draw, box):
    """No mask, the bbox's mono8 mask, one of another size or encoding, or an image with fields right or wrong."""
    kind = draw(st.sampled_from(["none", "bbox", "other size", "rgb8", "fields"]))
    if kind == "none":
        return Image()
    if kind == "fields":
        return Image(**draw(image_fields()))
    w, h = (box.width, box.height) if kind == "bbox" else (draw(st.integers(1, 90)), draw(st.integers(1, 90)))
    w, h = min(w, 200), min(h, 200)
    seg = np.random.default_rng(draw(st.integers(0, 2**32 - 1))).random((h, w)) < 0.6
    if kind == "rgb8":
        return Image(**vars(numpy_to_image(np.repeat(seg[..., None], 3, axis=2).astype(np.uint8) * 255, "rgb8")))
    return Image(**vars(numpy_to_image(seg.astype(np.uint8) * 255, "mono8")))


@st.composite
def candidates(draw):
    box = draw(boxes())
    return attentive.ObjectCandidate(
        id=draw(UINT32),
        pan=draw(FLOATS),
        tilt=draw(FLOATS),
        angular_radius=draw(FLOATS),
        solid_angle=draw(FLOATS),
        area_px=draw(UINT32),
        range=draw(FLOATS),
        bbox=box,
        mask=draw(masks(box)),
    )


@st.composite
def fixations(draw):
    image = Image(**vars(numpy_to_image(scene(), "rgb8"))) if draw(st.booleans()) else Image(**draw(image_fields()))
    out = attentive.Fixation(index=draw(UINT32), base_point=draw(UINT32), pan=draw(FLOATS), tilt=draw(FLOATS))
    out.image = image
    out.candidates = draw(st.lists(candidates(), max_size=5))
    return out


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(msg=fixations(), use_masks=st.booleans())
def test_fixations_are_labelled_or_give_one_error_line(msg, use_masks):
    """exploration/fixation as the recogniser's on_fixation reads it (recognition_inputs, Recognizer.recognize)."""
    try:
        rgb, bboxes, full_masks, areas = recognition_inputs(msg, use_masks)
        results = RECOGNIZER.recognize(rgb, bboxes, full_masks, areas)
    except ValueError as err:  # ImageEncodingError is one
        return one_line(err)
    assert len(results) == len(msg.candidates)
    assert all(m is None or m.shape == rgb.shape[:2] for m in full_masks)
    for r in results:
        assert r.label in RECOGNIZER.labels and 0.0 <= r.probability <= 1.0 and r.feature.shape == (F,)


@st.composite
def labelled(draw):
    """A LabelledCandidate the recogniser called unknown, with a feature of the bundle's size or not."""
    n = draw(st.sampled_from([F, F, 0, 1, F + 1, 5000]))
    feature = np.resize(np.array(draw(st.lists(st.floats(-5, 5) | FLOATS, min_size=1, max_size=F))), n).tolist()
    box = draw(boxes())
    cand = attentive.ObjectCandidate(
        area_px=draw(UINT32),
        solid_angle=draw(st.floats(1e-4, 0.05) | FLOATS),
        range=draw(st.floats(0.5, 4.0) | FLOATS),
        tilt=draw(st.floats(-0.5, 0.5) | FLOATS),
        bbox=box,
    )
    probability = draw(st.floats(0.0, 1.0) | FLOATS)
    label = draw(st.sampled_from(["unknown", "chair"]) | st.text(max_size=6))
    return recognition.LabelledCandidate(candidate=cand, label=label, probability=probability, feature=feature)


def store_state(store: UnknownStore):
    files = sorted(p.name for p in (store.folder / "crops").iterdir())
    return files, store.journal.read_text(), [(c.members[:], c.mean.copy()) for c in store.clusters.clusters]


def same(a, b) -> bool:
    return (
        a[:2] == b[:2]
        and len(a[2]) == len(b[2])
        and all(m == n and np.array_equal(x, y) for (m, x), (n, y) in zip(a[2], b[2], strict=True))
    )


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(cands=st.lists(labelled(), min_size=1, max_size=4), head_height=st.floats(0.5, 1.5) | FLOATS)
def test_unknown_candidates_are_stored_or_give_one_error_line_and_a_refused_one_changes_nothing(
    tmp_path_factory, cands, head_height
):
    """recognition/labelled_candidates as the learner's on_labelled reads it: unknown candidates with a feature,
    the storage rules, then unknown_inputs and UnknownStore.add."""
    store = UnknownStore(tmp_path_factory.mktemp("store"), 0.5, 3)
    rgb = scene()
    rules = LearnerNodeParams().storage_rules()
    margin = float(bundle().meta["crop_margin"])
    msg = recognition.LabelledCandidateArray(candidates=cands)
    unknown = [(i, c) for i, c in enumerate(msg.candidates) if c.label == "unknown" and c.feature]
    for i, c in unknown:
        k = c.candidate
        why = rules.why(
            k.bbox.width, k.bbox.height, k.area_px, k.solid_angle, k.range, k.tilt, c.probability, head_height
        )
        assert why in (None, "too_large", "on_floor", "unsure"), why
        if why:
            continue
        before = store_state(store)
        try:
            patch, feature = unknown_inputs(rgb, c, margin, F)
            store.add(patch, feature, f"17_{i}")
        except ValueError as err:
            one_line(err)
            assert same(store_state(store), before)  # nothing written, nothing clustered
    n = len(store_state(store)[0])
    good = recognition.LabelledCandidate(
        candidate=attentive.ObjectCandidate(bbox=roi(20, 10, 20, 20)), label="unknown", feature=[1.0] * F
    )
    store.add(*unknown_inputs(rgb, good, margin, F), "18_0")
    assert len(store_state(store)[0]) == n + 2  # its crop and its feature


def test_a_box_larger_than_its_image_is_refused_before_any_padding():
    """A bbox of uint32 sizes once padded its crop to that size (cv2.error, or gigabytes)."""
    msg = attentive.Fixation(image=Image(**vars(numpy_to_image(scene(), "rgb8"))))
    msg.candidates = [attentive.ObjectCandidate(bbox=roi(0, 0, 100_000, 10))]
    rgb, bboxes, full_masks, areas = recognition_inputs(msg)
    with pytest.raises(ValueError, match="larger than the 64x48 image"):
        RECOGNIZER.recognize(rgb, bboxes, full_masks, areas)
