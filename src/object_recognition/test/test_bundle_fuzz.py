"""The bad-input corpus of model bundles (hypothesis): a saved bundle whose meta.json has any one field replaced by a
value of any kind, whose files are truncated, overwritten, deleted or made folders, or whose tensors and rehearsal
arrays are of another shape or dtype, loads, or is one BundleError line naming the bundle: never another exception,
and loading changes nothing in the folder. A pickled object in place of the tensors or arrays is refused unrun."""

import json
import pathlib
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apes_common.fuzzing import mutations
from object_recognition.bundle import (
    HIDDEN_TENSORS,
    REHEARSAL,
    TENSORS,
    BundleError,
    ModelBundle,
    load_bundle,
    save_bundle,
)

LABELS = ["chair", "table", "unknown"]
F, H = 4, 5
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))


def tiny_bundle() -> ModelBundle:
    """Three classes over 4 features, both heads and a rehearsal set: every file a bundle can have."""
    rng = np.random.default_rng(0)
    c = len(LABELS)
    hidden = (rng.normal(size=(H, F)), rng.normal(size=H), rng.normal(size=(c, H)), rng.normal(size=c))
    meta = {
        "backbone": "gauss",
        "input_size": 224,
        "unknown_threshold": 0.5,
        "crop_margin": 0.15,
        "cluster_threshold": 0.6,
        "class_sizes_m": {"chair": 0.5, "table": 0.8},
        "normalisation": {"mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225]},
        "training": {"command": "./apes train", "seed": 0, "hidden": H},
    }
    rehearsal = (rng.normal(size=(6, F)).astype(np.float32), np.array([0, 1, 2, 0, 1, 2]))
    return ModelBundle(
        LABELS, rng.normal(size=(c, F)), rng.normal(size=c), rng.normal(size=F), np.ones(F), meta, hidden, rehearsal
    )


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    return save_bundle(tiny_bundle(), tmp_path_factory.mktemp("template") / "bundle")


def copy_of(saved: Path, tmp_path_factory) -> Path:
    return Path(shutil.copytree(saved, tmp_path_factory.mktemp("b") / "bundle"))


def snapshot(root: Path) -> dict:
    """Every entry under root: a file's bytes, a folder's None."""
    return {str(p.relative_to(root)): None if p.is_dir() else p.read_bytes() for p in sorted(root.rglob("*"))}


def assert_loads_or_one_line(root: Path):
    """load_bundle(root) is a usable bundle or one BundleError line naming the bundle; the folder is unchanged."""
    before = snapshot(root)
    try:
        bundle = load_bundle(root)
    except BundleError as err:
        assert "\n" not in str(err) and str(root) in str(err), str(err)
    else:  # a bundle that loads is one the recogniser can use
        p = bundle.probabilities(np.zeros((2, bundle.feature_size), np.float32))
        assert p.shape == (2, len(bundle.labels)) and np.all(np.isfinite(p))
        assert bundle.decide(p).shape == (2,)
    assert snapshot(root) == before


def test_the_tiny_bundle_loads_as_saved(saved):
    bundle, want = load_bundle(saved), tiny_bundle()
    assert bundle.labels == LABELS and bundle.hidden is not None and bundle.rehearsal is not None
    np.testing.assert_array_equal(bundle.weight, want.weight)
    assert sorted(p.name for p in saved.iterdir()) == ["classifier.pt", "labels.txt", "meta.json", REHEARSAL]


def saved_meta() -> dict:
    """meta.json as save_bundle writes it for the tiny bundle."""
    with tempfile.TemporaryDirectory() as d:
        return json.loads((save_bundle(tiny_bundle(), Path(d) / "b") / "meta.json").read_text())


META = saved_meta()


@FUZZ
@given(data=mutations(META))
def test_meta_with_any_field_of_any_kind_loads_or_is_one_error_line(saved, tmp_path_factory, data):
    root = copy_of(saved, tmp_path_factory)
    (root / "meta.json").write_text(json.dumps(data))
    assert_loads_or_one_line(root)


FILES = ["classifier.pt", "labels.txt", "meta.json", REHEARSAL]
DAMAGE = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1, exclude_max=True)),
    st.tuples(st.just("overwrite"), st.tuples(st.floats(0, 1, exclude_max=True), st.binary(min_size=1, max_size=64))),
    st.tuples(st.just("delete"), st.none()),
    st.tuples(st.just("folder"), st.none()),
)


@FUZZ
@given(name=st.sampled_from(FILES), damage=DAMAGE)
def test_a_damaged_file_of_the_bundle_loads_or_is_one_error_line(saved, tmp_path_factory, name, damage):
    root = copy_of(saved, tmp_path_factory)
    f = root / name
    data = f.read_bytes()
    kind, arg = damage
    if kind == "truncate":
        f.write_bytes(data[: int(arg * len(data))])
    elif kind == "overwrite":
        at, junk = int(arg[0] * len(data)), arg[1]
        f.write_bytes(data[:at] + junk + data[at + len(junk) :])
    elif kind == "delete":
        f.unlink()
    else:
        f.unlink()
        f.mkdir()
        (f / "inside").write_text("x")
    assert_loads_or_one_line(root)


SHAPES = st.lists(st.integers(0, 6), max_size=3).map(tuple)
DTYPES = st.sampled_from(
    [torch.float16, torch.bfloat16, torch.float64, torch.int64, torch.int8, torch.uint8, torch.bool, torch.complex64]
)
NOT_TENSORS = st.one_of(
    st.none(), st.integers(-5, 5), st.floats(), st.text(max_size=4), st.lists(st.integers(), max_size=3)
)


@FUZZ
@given(
    key=st.sampled_from([*TENSORS, *HIDDEN_TENSORS, "extra"]),
    value=st.one_of(
        st.tuples(SHAPES, DTYPES).map(lambda sd: torch.ones(sd[0], dtype=sd[1])),
        st.tuples(st.sampled_from(TENSORS + HIDDEN_TENSORS), st.sampled_from(["bfloat16", "float64", "sparse"])),
        NOT_TENSORS,
    ),
    drop=st.booleans(),
)
def test_tensors_of_another_shape_dtype_or_kind_load_or_are_one_error_line(saved, tmp_path_factory, key, value, drop):
    root = copy_of(saved, tmp_path_factory)
    tensors = torch.load(root / "classifier.pt", weights_only=True)
    if isinstance(value, tuple):  # (name, kind): the tensor of that name, of another dtype or sparse
        t = tensors[value[0]]
        value = t.to_sparse() if value[1] == "sparse" else t.to(getattr(torch, value[1]))
    if drop and key in tensors and not isinstance(value, torch.Tensor):
        del tensors[key]
    else:
        tensors[key] = value
    torch.save(tensors, root / "classifier.pt")
    assert_loads_or_one_line(root)


ARRAYS = st.one_of(
    st.tuples(SHAPES, st.sampled_from(["<f2", "<f4", "<f8", "<i8", "|u1", "|b1", "<c8", "<U3"])).map(
        lambda sd: np.ones(sd[0], dtype=sd[1])
    ),
    st.lists(st.sampled_from(LABELS + ["sofa", ""]), max_size=8).map(lambda names: np.array(names, dtype=str)),
)


@FUZZ
@given(features=st.one_of(st.none(), ARRAYS), labels=st.one_of(st.none(), ARRAYS), extra=st.booleans())
def test_rehearsal_arrays_of_another_shape_or_dtype_load_or_are_one_error_line(
    saved, tmp_path_factory, features, labels, extra
):
    root = copy_of(saved, tmp_path_factory)
    arrays = {k: v for k, v in (("features", features), ("labels", labels)) if v is not None}
    if extra:
        arrays["more"] = np.zeros(3)
    np.savez(root / REHEARSAL, **arrays)
    assert_loads_or_one_line(root)


class Trap:
    """Unpickling it would write the marker file: a loader that runs pickled code is caught by it."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return pathlib.Path.write_text, (self.marker, "pickled code ran")


def test_a_pickled_object_in_place_of_tensors_or_arrays_is_refused_unrun(saved, tmp_path_factory):
    root = copy_of(saved, tmp_path_factory)
    marker = root.parent / "ran"
    torch.save({k: Trap(marker) for k in TENSORS}, root / "classifier.pt")
    before = snapshot(root)
    with pytest.raises(BundleError, match="classifier.pt"):
        load_bundle(root)
    assert not marker.exists() and snapshot(root) == before
    root = copy_of(saved, tmp_path_factory)
    np.savez(root / REHEARSAL, features=np.ones((6, F)), labels=np.array([Trap(marker)] * 6, dtype=object))
    before = snapshot(root)
    with pytest.raises(BundleError, match=REHEARSAL):
        load_bundle(root)
    assert not marker.exists() and snapshot(root) == before
