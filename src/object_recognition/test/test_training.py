"""Training on a tiny synthetic ImageFolder tree, the model bundle round trip, and bad bundles."""

import json
import shutil

import cv2
import numpy as np
import pytest
import torch

from object_recognition.bundle import BundleError, ModelBundle, load_bundle, save_bundle
from object_recognition.crops import context_window, crop, mask_bbox
from object_recognition.training import (
    TrainParams,
    calibrate_cluster_threshold,
    confusion_png,
    object_groups,
    per_class_figures,
    predict,
    scan_imagefolder,
    stratified_split,
    train,
)

COLOURS = {"red": (220, 30, 30), "green": (30, 200, 40), "blue": (30, 40, 220), "unknown": (128, 128, 128)}


class ColourBackbone:
    """A stand-in backbone: mean and spread of each channel (6-D), enough to tell the colour classes apart."""

    name = "colour"
    input_size = 32
    feature_size = 6
    normalisation = {"mean": [0.0, 0.0, 0.0], "std": [1.0, 1.0, 1.0]}

    def __init__(self):
        self.calls = 0

    def features(self, crops):
        self.calls += len(crops)
        return np.array([np.r_[c.reshape(-1, 3).mean(0), c.reshape(-1, 3).std(0)] for c in crops], np.float32)


@pytest.fixture
def dataset(tmp_path):
    rng = np.random.default_rng(1)
    root = tmp_path / "data"
    for name, rgb in COLOURS.items():
        (root / name).mkdir(parents=True)
        for k in range(12):
            img = np.clip(np.array(rgb) + rng.normal(0, 12, (40, 40, 3)), 0, 255).astype(np.uint8)
            cv2.imwrite(str(root / name / f"{k}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    return root


def test_scan_finds_the_classes_and_needs_unknown(dataset, tmp_path):
    files, labels, classes = scan_imagefolder(dataset)
    assert classes == ["blue", "green", "red", "unknown"] and len(files) == 48
    assert np.bincount(labels).tolist() == [12, 12, 12, 12]
    shutil.rmtree(dataset / "unknown")
    with pytest.raises(ValueError, match="unknown"):
        scan_imagefolder(dataset)
    with pytest.raises(FileNotFoundError):
        scan_imagefolder(tmp_path / "nothing")


def test_split_is_stratified_and_seeded():
    labels = np.repeat([0, 1, 2], [10, 5, 2])
    tr, va = stratified_split(labels, 0.2, seed=3)
    assert sorted(np.r_[tr, va].tolist()) == list(range(17)) and not set(tr) & set(va)
    assert np.bincount(labels[va]).tolist() == [2, 1, 1]  # round(0.2 n), at least one of a class of two
    assert np.array_equal(va, stratified_split(labels, 0.2, seed=3)[1])
    assert not np.array_equal(va, stratified_split(labels, 0.2, seed=4)[1])


def test_separable_classes_are_learned_exactly_and_deterministically(dataset, tmp_path):
    backbone = ColourBackbone()
    a = train(dataset, tmp_path / "a", backbone, TrainParams(seed=5), command="test")
    assert a["train_accuracy"] == 1.0 and a["validation"]["accuracy"] == 1.0
    assert a["validation"]["mean_precision"] == 1.0
    assert (a["train_crops"], a["val_crops"]) == (40, 8)  # round(0.2 * 12) = 2 of each class held out
    assert backbone.calls == 48 + 40  # every crop, and the training crops mirrored
    b = train(dataset, tmp_path / "b", ColourBackbone(), TrainParams(seed=5))
    wa, wb = (torch.load(p / "a" / "classifier.pt", weights_only=True) for p in (tmp_path, tmp_path))
    wb = torch.load(tmp_path / "b" / "classifier.pt", weights_only=True)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)  # the same seed, the same classifier
    assert a["dataset_hash"] == b["dataset_hash"]
    # The features are cached: a second training reads them from the cache.
    again = ColourBackbone()
    train(dataset, tmp_path / "c", again, TrainParams(seed=5))
    assert again.calls == 0
    # A changed image changes the dataset hash and only that image is recomputed.
    cv2.imwrite(str(dataset / "red" / "0.png"), np.zeros((40, 40, 3), np.uint8))
    changed = ColourBackbone()
    c = train(dataset, tmp_path / "c", changed, TrainParams(seed=5, flip=False))
    assert changed.calls == 1 and c["dataset_hash"] != a["dataset_hash"]


def test_the_bundle_round_trips_and_classifies_as_trained(dataset, tmp_path):
    train(dataset, tmp_path / "m", ColourBackbone(), TrainParams(seed=1), command="./apes train --data x")
    bundle = load_bundle(tmp_path / "m")
    meta = json.loads((tmp_path / "m" / "meta.json").read_text())
    assert bundle.labels == ["blue", "green", "red", "unknown"] and bundle.feature_size == 6
    assert meta["backbone"] == "colour" and meta["training"]["command"] == "./apes train --data x"
    assert meta["training"]["seed"] == 1 and len(meta["training"]["dataset_hash"]) == 64
    assert (tmp_path / "m" / "confusion.png").is_file() and (tmp_path / "m" / "report.json").is_file()
    green = np.clip(np.array(COLOURS["green"]) + np.random.default_rng(9).normal(0, 12, (40, 40, 3)), 0, 255)
    feats = ColourBackbone().features([green.astype(np.uint8)])
    idx, p, dist = predict(bundle, feats, threshold=0.0)  # the most probable class, whatever its probability
    assert bundle.labels[idx[0]] == "green" and p[0] > 0.5 and dist.shape == (1, 4)
    assert meta["unknown_threshold"] == TrainParams().unknown_threshold  # the decision the bundle stores
    assert dist.sum() == pytest.approx(1.0)
    # Nothing is certain enough above a threshold of 1 - 1e-9: unknown.
    assert bundle.labels[predict(bundle, feats, threshold=1.0 - 1e-12)[0][0]] == "unknown"


def _bundle(tmp_path, labels=("a", "unknown"), f=3):
    c = len(labels)
    b = ModelBundle(
        list(labels), np.ones((c, f)), np.zeros(c), np.zeros(f), np.ones(f), {"backbone": "colour", "input_size": 64}
    )
    return save_bundle(b, tmp_path / "bundle")


def _with_meta(path, **changes):
    meta = json.loads((path / "meta.json").read_text())
    (path / "meta.json").write_text(json.dumps({**meta, **changes}))


def test_class_sizes_are_read_from_meta_alone(tmp_path):
    from object_recognition.bundle import read_class_sizes

    path = _bundle(tmp_path)
    assert read_class_sizes(path) == {}  # a bundle trained without view sizes
    _with_meta(path, class_sizes_m={"a": 0.5})
    (path / "classifier.pt").unlink()  # the tensors are not read
    assert read_class_sizes(path) == {"a": 0.5}
    (path / "meta.json").write_text('{"format": "other"}')
    with pytest.raises(BundleError, match="not an APES recognition bundle"):
        read_class_sizes(path)


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda p: (p / "classifier.pt").unlink(), "lacks classifier.pt"),
        (lambda p: (p / "classifier.pt").write_bytes((p / "classifier.pt").read_bytes()[:50]), "cannot be read"),
        (lambda p: (p / "classifier.pt").write_bytes(b"\x00garbage" * 20), "cannot be read"),
        (lambda p: (p / "labels.txt").write_text("a\nb\nunknown\n"), "labels.txt has 3"),
        (lambda p: (p / "meta.json").write_text("{not json"), "not valid JSON"),
        (lambda p: (p / "meta.json").write_text('{"format": "other"}'), "not an APES recognition bundle"),
        (lambda p: torch.save({"weight": torch.ones(2, 3)}, p / "classifier.pt"), "expected the tensors"),
        (lambda p: torch.save([1, 2], p / "classifier.pt"), "expected the tensors"),
        (lambda p: shutil.rmtree(p), "no model bundle"),
        (lambda p: _with_meta(p, class_sizes_m={"a": -1.0}), "class_sizes_m"),
        (lambda p: _with_meta(p, class_sizes_m=[1.0]), "class_sizes_m"),
        (lambda p: (p / "meta.json").write_text("[1, 2]"), "not an APES recognition bundle \\(a JSON list\\)"),
        (lambda p: _with_meta(p, input_size=None), "input_size must be"),
        (lambda p: _with_meta(p, input_size=True), "input_size must be"),
        (lambda p: _with_meta(p, input_size="224"), "input_size must be"),
        (lambda p: _with_meta(p, backbone=""), "backbone must name"),
        (lambda p: _with_meta(p, unknown_threshold=1.5), "unknown_threshold must be a number in \\[0, 1\\]"),
        (lambda p: _with_meta(p, crop_margin="wide"), "crop_margin must be"),
        (lambda p: _with_meta(p, unknown_label=3), "unknown_label must be"),
    ],
)
def test_bad_bundles_are_one_line_errors(tmp_path, damage, message):
    path = _bundle(tmp_path)
    assert load_bundle(path).labels == ["a", "unknown"]
    damage(path)
    with pytest.raises(BundleError, match=message) as err:
        load_bundle(path)
    assert "\n" not in str(err.value)


def test_a_bundle_without_unknown_or_with_wrong_shapes_is_refused(tmp_path):
    with pytest.raises(BundleError, match="unknown"):
        _bundle(tmp_path, labels=("a", "b"))
    with pytest.raises(BundleError, match="bias"):
        ModelBundle(["a", "unknown"], np.ones((2, 3)), np.zeros(3), np.zeros(3), np.ones(3))
    with pytest.raises(BundleError, match="non-finite"):
        ModelBundle(["a", "unknown"], np.full((2, 3), np.nan), np.zeros(2), np.zeros(3), np.ones(3))


def test_saving_replaces_a_bundle_whole(tmp_path):
    path = _bundle(tmp_path)
    _bundle(tmp_path, labels=("x", "y", "unknown"))
    assert load_bundle(path).labels == ["x", "y", "unknown"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bundle"]  # no temporaries left


def test_per_class_figures_by_hand():
    truth = np.array([0, 0, 0, 1, 1, 2])
    pred = np.array([0, 0, 1, 1, 2, 2])
    f = per_class_figures(truth, pred, ["a", "b", "c"])
    # a: 2 of 2 predictions right, 2 of 3 found; b: 1 of 2, 1 of 2; c: 1 of 2, 1 of 1.
    assert f["per_class"]["a"]["precision"] == 1.0 and f["per_class"]["a"]["recall"] == pytest.approx(2 / 3)
    assert f["per_class"]["b"]["precision"] == 0.5 and f["per_class"]["c"]["recall"] == 1.0
    assert f["mean_precision"] == pytest.approx((1.0 + 0.5 + 0.5) / 3) and f["accuracy"] == pytest.approx(4 / 6)
    assert f["mean_recall"] == pytest.approx((2 / 3 + 0.5 + 1.0) / 3) and f["unnamed"] == []
    never = per_class_figures(np.array([0, 1]), np.array([0, 0]), ["a", "b"])
    assert never["per_class"]["b"]["precision"] is None and never["unnamed"] == ["b"]
    assert never["mean_precision"] == 0.5 and never["mean_recall"] == 0.5
    img = confusion_png(f["confusion"], ["a", "b", "c"])
    assert img.ndim == 3 and img.dtype == np.uint8 and (img < 250).any()


def test_crops_are_square_with_the_context_margin():
    img = np.zeros((100, 200, 3), np.uint8)
    img[40:60, 50:90] = 255  # a 40 x 20 box
    # Centre (70, 50), side 40 * 1.5 = 60.
    assert context_window((50, 40, 40, 20), 200, 100, margin=0.25) == (40, 20, 100, 80)
    c = crop(img, (50, 40, 40, 20), margin=0.25)
    assert c.shape == (60, 60, 3)
    assert c[20:40, 10:50].min() == 255 and c[:20].max() == 0  # the box in the middle, context around it
    # Beyond the image: replicated border, still square.
    edge = crop(img, (180, 80, 20, 20), margin=0.5)
    assert edge.shape == (40, 40, 3)
    mask = np.zeros((100, 200), bool)
    mask[45:55, 60:80] = True
    masked = crop(img, (50, 40, 40, 20), margin=0.25, mask=mask)
    assert tuple(masked[22, 12]) == (124, 116, 104)  # inside the box, outside the mask: greyed
    assert mask_bbox(mask) == (60, 45, 20, 10) and mask_bbox(np.zeros((4, 4), bool)) is None
    with pytest.raises(ValueError):
        crop(img, (0, 0, 0, 5))
    with pytest.raises(ValueError):
        crop(img, (500, 500, 10, 10))


def test_the_recognizer_labels_every_box_of_an_image_in_one_batch(dataset, tmp_path):
    from object_recognition.params import RecognitionParams
    from object_recognition.recognizer import Recognizer

    # No context margin: the stand-in backbone's features are the crop's colour statistics, which context would
    # change (the real backbone was trained on crops cut with the margin the bundle records).
    train(dataset, tmp_path / "m", ColourBackbone(), TrainParams(seed=2), crop_margin=0.0)
    backbone = ColourBackbone()
    rec = Recognizer(tmp_path / "m", backbone=backbone)
    assert rec.margin == 0.0 and rec.min_fill == RecognitionParams().min_fill == 0.25
    rng = np.random.default_rng(4)
    img = np.clip(rng.normal(128, 12, (120, 200, 3)), 0, 255).astype(np.uint8)
    img[10:50, 10:50] = np.clip(np.array(COLOURS["red"]) + rng.normal(0, 12, (40, 40, 3)), 0, 255)
    img[60:110, 120:170] = np.clip(np.array(COLOURS["blue"]) + rng.normal(0, 12, (50, 50, 3)), 0, 255)
    out = rec.recognize(img, [(10, 10, 40, 40), (120, 60, 50, 50), (80, 5, 30, 30)])
    assert [r.label for r in out[:2]] == ["red", "blue"] and backbone.calls == 3
    assert all(r.distribution.shape == (4,) and r.feature.shape == (6,) for r in out)
    assert out[0].probability == pytest.approx(float(out[0].distribution.max()))
    strict = Recognizer(tmp_path / "m", backbone=ColourBackbone(), threshold=1.0 - 1e-12)
    assert [r.label for r in strict.recognize(img, [(10, 10, 40, 40)])] == ["unknown"]
    assert rec.recognize_crops([]) == []

    # a segment filling less than min_fill (0.25) of its box: the crop shows mostly something else, so unknown;
    # exactly a quarter is enough, and without areas (or with the rule off) the crop's own label stands
    red, blue = (10, 10, 40, 40), (120, 60, 50, 50)
    thin = rec.recognize(img, [red, blue], areas=[399, 625])
    assert [r.label for r in thin] == ["unknown", "blue"]
    k = rec.labels.index("unknown")
    assert thin[0].probability == pytest.approx(float(out[0].distribution[k]))
    np.testing.assert_allclose(thin[0].feature, out[0].feature)  # the feature is the crop's, for the place model
    assert [r.label for r in rec.recognize(img, [red], areas=[400])] == ["red"]
    assert [r.label for r in rec.recognize(img, [red, blue], areas=[0, None])] == ["red", "blue"]  # not known
    off = Recognizer(tmp_path / "m", RecognitionParams(min_fill=0.0), backbone=ColourBackbone())
    assert [r.label for r in off.recognize(img, [red], areas=[1])] == ["red"]
    with pytest.raises(ValueError, match="1 areas for 2 boxes"):
        rec.recognize(img, [red, blue], areas=[400])
    with pytest.raises(ValueError, match="min_fill"):
        RecognitionParams(min_fill=1.0)

    class Other(ColourBackbone):
        feature_size = 8

    with pytest.raises(BundleError, match="trained on colour features of size 6"):
        Recognizer(tmp_path / "m", backbone=Other())


def test_the_hidden_head_is_averaged_with_the_linear_one_by_hand(tmp_path):
    # Linear head: logits W x + b; hidden head: W2 relu(W1 x + b1) + b2; the bundle's distribution is their mean.
    w, b = np.array([[1.0, 0.0], [0.0, 1.0]]), np.zeros(2)
    w1, b1 = np.array([[1.0, -1.0]]), np.array([0.0])  # one unit: relu(x0 - x1)
    w2, b2 = np.array([[2.0], [0.0]]), np.zeros(2)
    bundle = ModelBundle(
        ["a", "unknown"], w, b, np.zeros(2), np.ones(2), {"backbone": "x", "input_size": 64}, (w1, b1, w2, b2)
    )
    x = np.array([[2.0, 1.0], [0.0, 3.0]])
    lin = np.exp(x) / np.exp(x).sum(1, keepdims=True)
    h = np.maximum(x[:, 0] - x[:, 1], 0.0)  # 1, 0
    hid = np.stack([np.exp(2 * h), np.ones(2)], axis=1)
    hid /= hid.sum(1, keepdims=True)
    np.testing.assert_allclose(bundle.probabilities(x), 0.5 * (lin + hid), rtol=1e-6)
    # it round-trips; an old bundle (version 1, linear only) still loads
    loaded = load_bundle(save_bundle(bundle, tmp_path / "h"))
    np.testing.assert_allclose(loaded.probabilities(x), bundle.probabilities(x), rtol=1e-6)
    assert json.loads((tmp_path / "h" / "meta.json").read_text())["version"] == 2
    old = _bundle(tmp_path)
    meta = json.loads((old / "meta.json").read_text())
    (old / "meta.json").write_text(json.dumps(dict(meta, version=1)))
    assert load_bundle(old).hidden is None
    # a part of the hidden head missing, or of the wrong shape, is refused
    tensors = torch.load(tmp_path / "h" / "classifier.pt", weights_only=True)
    del tensors["hidden_out_bias"]
    torch.save(tensors, tmp_path / "h" / "classifier.pt")
    with pytest.raises(BundleError, match="expected the tensors"):
        load_bundle(tmp_path / "h")
    with pytest.raises(BundleError, match="hidden_out_weight"):
        ModelBundle(["a", "unknown"], w, b, np.zeros(2), np.ones(2), {}, (w1, b1, np.ones((3, 1)), b2))


def test_training_with_and_without_the_hidden_head(dataset, tmp_path):
    train(dataset, tmp_path / "both", ColourBackbone(), TrainParams(seed=2))
    train(dataset, tmp_path / "linear", ColourBackbone(), TrainParams(seed=2, hidden=0))
    both, linear = load_bundle(tmp_path / "both"), load_bundle(tmp_path / "linear")
    assert linear.hidden is None and both.hidden is not None and both.hidden[0].shape == (512, 6)
    np.testing.assert_array_equal(both.weight, linear.weight)  # the linear head is the same either way
    green = np.clip(np.array(COLOURS["green"]) + np.random.default_rng(4).normal(0, 12, (40, 40, 3)), 0, 255)
    feats = ColourBackbone().features([green.astype(np.uint8)])
    assert both.labels[predict(both, feats, threshold=0.0)[0][0]] == "green"
    meta = json.loads((tmp_path / "both" / "meta.json").read_text())["training"]
    assert (meta["hidden"], meta["hidden_epochs"]) == (512, 20)


def test_the_bundle_carries_the_clustering_threshold_calibrated_on_its_objects(dataset, tmp_path):
    # two "objects" per colour (a manifest names them): the threshold lies between views of one colour and of two
    manifest = [
        {"file": f"{name}/{k}.png", "scene": "s", "object_id": 2 * i + k % 2, "label": name}
        for i, name in enumerate(COLOURS)
        if name != "unknown"
        for k in range(12)
    ]
    (dataset / "manifest.json").write_text(json.dumps(manifest))
    report = train(dataset, tmp_path / "b", ColourBackbone(), TrainParams(seed=5))
    meta = json.loads((tmp_path / "b" / "meta.json").read_text())
    cal = meta["cluster_calibration"]
    assert cal["groups"] == "objects"  # the known classes' crops, each with its object
    assert meta["cluster_threshold"] == cal["threshold"] and cal["within_median"] < cal["threshold"]
    assert cal["between_median"] > cal["threshold"] and cal["balanced_accuracy"] > 0.9
    assert report["train_crops"] == 40
    (dataset / "manifest.json").unlink()  # without a manifest the classes stand in for the objects
    train(dataset, tmp_path / "c", ColourBackbone(), TrainParams(seed=5))
    assert json.loads((tmp_path / "c" / "meta.json").read_text())["cluster_calibration"]["groups"] == "classes"
    (dataset / "manifest.json").write_text(json.dumps(manifest))
    (dataset / "manifest.json").unlink()  # without a manifest the classes stand in for the objects
    train(dataset, tmp_path / "c", ColourBackbone(), TrainParams(seed=5))
    assert json.loads((tmp_path / "c" / "meta.json").read_text())["cluster_calibration"]["groups"] == "classes"
    (dataset / "manifest.json").write_text(json.dumps(manifest))
    files, labels, classes = scan_imagefolder(dataset)
    known = np.array([classes[k] != "unknown" for k in labels])
    groups, by = object_groups(dataset, [f for f, k in zip(files, known, strict=True) if k], labels[known], classes)
    assert by == "objects" and len(set(groups)) == 6
    feats = ColourBackbone().features([cv2.imread(str(f))[:, :, ::-1] for f, k in zip(files, known, strict=True) if k])
    by_object = calibrate_cluster_threshold(feats, groups)
    assert 0 < by_object["threshold"] < by_object["between_median"]


def test_class_view_sizes_are_medians_of_the_cand_crops(tmp_path):
    from object_recognition.training import MIN_SIZE_VIEWS, class_view_sizes

    classes = ["chair", "mug", "unknown"]
    files, labels, manifest = [], [], []
    sizes = {"chair": [0.5, 0.6, 0.7, 0.8, 0.9, 5.0], "mug": [0.2] * (MIN_SIZE_VIEWS - 1), "unknown": [3.0] * 9}
    for label, values in sizes.items():
        for n, size in enumerate(values):
            rel = f"{label}/s_bp0_f{n:04d}_cand_0.png"
            files.append(tmp_path / rel)
            labels.append(classes.index(label))
            manifest.append({"file": rel, "scene": "s", "base_point": 0, "source": "cand", "size_m": size})
    # a gt crop of a chair (the whole object's mask, not a segment) does not count
    files.append(tmp_path / "chair/s_bp0_f0099_gt_0.png")
    labels.append(0)
    manifest.append({"file": "chair/s_bp0_f0099_gt_0.png", "scene": "s", "base_point": 0, "source": "gt", "size_m": 9})
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    got = class_view_sizes(tmp_path, files, np.array(labels), classes)
    assert got == {"chair": 0.75}  # median of six; mug has too few views; unknown is many things
    (tmp_path / "manifest.json").write_text("[1, 2]")
    assert class_view_sizes(tmp_path, files, np.array(labels), classes) == {}


def test_without_objects_leaves_out_the_classes_and_every_crop_of_their_objects(tmp_path):
    from object_recognition.training import without_objects

    classes = ["chair", "robot", "unknown"]
    rows = [("chair/a.png", 0, "chair"), ("robot/b.png", 1, "robot"), ("unknown/c.png", 2, "robot"),
            ("unknown/d.png", 2, ""), ("unknown/e.png", 2, "wall")]  # fmt: skip
    files = [tmp_path / f for f, _, _ in rows]
    manifest = [{"file": f, "scene": "s", "base_point": 0, "object_label": o} for f, _, o in rows]
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    kept, labels, names = without_objects(tmp_path, files, np.array([k for _, k, _ in rows]), classes, {"robot"})
    # a part of the robot cut as unknown goes too: the first model must never have seen the robot
    assert [f.name for f in kept] == ["a.png", "d.png", "e.png"] and names == ["chair", "unknown"]
    assert labels.tolist() == [0, 1, 1]
    with pytest.raises(ValueError, match="no crops of zebra"):
        without_objects(tmp_path, files, np.array([k for _, k, _ in rows]), classes, {"zebra"})
    with pytest.raises(ValueError, match="fewer than two classes"):
        without_objects(tmp_path, files, np.array([k for _, k, _ in rows]), classes, {"chair", "robot"})
