"""The recogniser's CNN backbones: ImageNet sanity on real photos, ONNX/torch parity, batching, weight-file errors,
GoogLeNet from a user file. The ONNX exports are cached in one temporary folder per test session."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import skimage.data
import torch

from object_recognition import backbone as bbm
from object_recognition.backbone import BACKBONES, imagenet_classes, load_backbone
from object_recognition.networks import build_module
from object_recognition.weights import packaged_weights

HERE = Path(__file__).resolve().parent
CUP_CLASSES = {"cup", "espresso", "coffee mug", "espresso maker"}
CAT_CLASSES = {"tabby, tabby cat", "tiger cat", "Egyptian cat", "Persian cat", "Siamese cat, Siamese"}
# Parity: |onnx - torch| <= PARITY_TOL * max|torch| for features and for logits (seen here: ~1e-6)
PARITY_TOL = 1e-3


def centre_square(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[:2]
    s = min(h, w)
    y, x = (h - s) // 2, (w - s) // 2
    return np.ascontiguousarray(img[y : y + s, x : x + s])


@pytest.fixture(scope="session")
def onnx_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("onnx")


@pytest.fixture(scope="session")
def mobilenet(onnx_cache):
    return load_backbone("mobilenet_v2", cache_dir=onnx_cache)


@pytest.fixture(scope="session")
def photos() -> list[np.ndarray]:
    return [centre_square(skimage.data.coffee()), centre_square(skimage.data.chelsea())]


@pytest.fixture(scope="session")
def mixed_crops(photos) -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    return [
        photos[0],  # 400x400: shrinks
        skimage.data.chelsea()[40:200, 100:300],  # 160x200, not square
        rng.integers(0, 256, (37, 53, 3), dtype=np.uint8),  # grows
        rng.integers(0, 256, (224, 224, 3), dtype=np.uint8),  # as is
    ]


@pytest.fixture(scope="session")
def packaged_state_dict():
    return torch.load(packaged_weights(BACKBONES["mobilenet_v2"]), map_location="cpu", weights_only=True)


def test_registry_and_classes():
    names = imagenet_classes()
    assert len(names) == 1000 and names[0].startswith("tench")
    assert CUP_CLASSES | CAT_CLASSES <= set(names)
    assert BACKBONES["mobilenet_v2"].feature_size == 1280 and BACKBONES["googlenet"].feature_size == 1024
    assert BACKBONES["mobilenet_v2"].input_size == 224


def test_imagenet_top5_on_real_photos(mobilenet, photos):
    assert (mobilenet.name, mobilenet.runtime, mobilenet.input_size) == ("mobilenet_v2", "onnx", 224)
    assert mobilenet.has_imagenet_head and mobilenet.onnx_path.is_file()
    feats, logits = mobilenet.forward(photos)
    names = imagenet_classes()
    top5 = [[names[i] for i in np.argsort(-row)[:5]] for row in logits]
    assert CUP_CLASSES & set(top5[0]), f"coffee: {top5[0]}"
    assert CAT_CLASSES & set(top5[1]), f"chelsea: {top5[1]}"


def test_batch_of_different_sizes(mobilenet, mixed_crops):
    x = mobilenet.preprocess(mixed_crops)
    assert x.shape == (4, 3, 224, 224) and x.dtype == np.float32 and x.flags.c_contiguous
    # ImageNet normalisation: a uint8 0 maps to -mean/std, 255 to (1 - mean)/std
    assert x.min() >= (0 - 0.485) / 0.229 - 1e-5 and x.max() <= (1 - 0.406) / 0.225 + 1e-5
    feats, logits = mobilenet.forward(mixed_crops)
    assert feats.shape == (4, 1280) and feats.dtype == np.float32 and np.isfinite(feats).all()
    assert logits.shape == (4, 1000) and np.isfinite(logits).all()
    assert np.allclose(mobilenet.features(mixed_crops[:1]), feats[:1], atol=1e-4)  # batch-independent
    empty_f, empty_l = mobilenet.forward([])
    assert empty_f.shape == (0, 1280) and empty_l.shape == (0, 1000)
    with pytest.raises(ValueError, match="crop 1"):
        mobilenet.forward([mixed_crops[0], np.zeros((10, 10), np.uint8)])
    with pytest.raises(ValueError, match="single image"):
        mobilenet.forward(mixed_crops[0])


def test_onnx_cache_is_reused_and_keyed_by_weights(mobilenet, onnx_cache):
    path = mobilenet.onnx_path
    assert path.parent == onnx_cache and mobilenet.weights_sha256[:16] in path.name and "224" in path.name
    mtime = path.stat().st_mtime_ns
    again = load_backbone("mobilenet_v2", cache_dir=onnx_cache)
    assert again.onnx_path == path and path.stat().st_mtime_ns == mtime
    assert not list(onnx_cache.glob(".*.tmp"))  # atomic write left no temporary behind


def test_a_load_from_the_cached_export_runs_without_torch(mobilenet, onnx_cache):
    # The networks and the weights reader import torch on first use only: the recogniser node starts without it.
    code = (
        "import sys, numpy as np; from object_recognition.backbone import load_backbone; "
        f"bb = load_backbone('mobilenet_v2', cache_dir={str(onnx_cache)!r}); "
        "f, _ = bb.forward([np.zeros((50, 60, 3), np.uint8)]); "
        "print(bb.onnx_path, f.shape, 'torch' in sys.modules)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == [str(mobilenet.onnx_path), "(1,", "1280)", "False"]


def test_onnx_matches_eager_torch_in_a_separate_process(mobilenet, mixed_crops, tmp_path):
    src, dst = tmp_path / "crops.npz", tmp_path / "ref.npz"
    np.savez(src, **{f"crop_{i}": c for i, c in enumerate(mixed_crops)})
    libs = {str(Path(m.__file__).resolve().parents[1]) for m in (bbm, __import__("apes_common"))}
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([*libs, os.environ.get("PYTHONPATH", "")]))
    cmd = [sys.executable, str(HERE / "backbone_reference.py"), str(src), str(dst), "mobilenet_v2", "224"]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    ref = np.load(dst)
    np.testing.assert_array_equal(mobilenet.preprocess(mixed_crops), ref["x"])
    feats, logits = mobilenet.forward(mixed_crops)
    for got, want in ((feats, ref["features"]), (logits, ref["logits"])):
        assert got.shape == want.shape
        err = np.abs(got - want).max() / np.abs(want).max()
        assert err <= PARITY_TOL, f"relative max error {err:.2e}"
    assert (logits.argmax(1) == ref["logits"].argmax(1)).all()


def test_missing_weights_file(tmp_path):
    missing = tmp_path / "nope.pth"
    for runtime in ("onnx", "torch"):
        with pytest.raises(FileNotFoundError, match="nope.pth"):
            load_backbone("mobilenet_v2", runtime=runtime, weights=missing, cache_dir=tmp_path)


def one_line_error(exc_info, path: Path, *words: str):
    msg = str(exc_info.value)
    assert "\n" not in msg and str(path) in msg, msg
    for w in words:
        assert w in msg, msg


def test_truncated_and_corrupt_files(tmp_path):
    real = packaged_weights(BACKBONES["mobilenet_v2"]).read_bytes()
    truncated, garbage, empty = tmp_path / "truncated.pth", tmp_path / "garbage.pth", tmp_path / "empty.pth"
    truncated.write_bytes(real[: len(real) // 2])
    garbage.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    empty.write_bytes(b"")
    for path in (truncated, garbage, empty):
        with pytest.raises(ValueError) as e:
            load_backbone("mobilenet_v2", weights=path, cache_dir=tmp_path)
        one_line_error(e, path)
    assert not list(tmp_path.glob("*.onnx"))


def test_state_dict_with_wrong_key_or_shape(tmp_path, packaged_state_dict):
    sd = dict(packaged_state_dict)
    renamed = dict(sd)
    renamed["features.0.0.weightx"] = renamed.pop("features.0.0.weight")
    torch.save(renamed, tmp_path / "renamed.pth")
    with pytest.raises(ValueError) as e:
        load_backbone("mobilenet_v2", weights=tmp_path / "renamed.pth", cache_dir=tmp_path)
    one_line_error(e, tmp_path / "renamed.pth", "features.0.0.weight")

    reshaped = dict(sd, **{"features.18.0.weight": torch.zeros(1000, 320, 1, 1)})
    torch.save(reshaped, tmp_path / "reshaped.pth")
    with pytest.raises(ValueError) as e:
        load_backbone("mobilenet_v2", runtime="torch", weights=tmp_path / "reshaped.pth")
    one_line_error(e, tmp_path / "reshaped.pth", "features.18.0.weight", "shape")

    # another network's weights
    lite0 = packaged_weights(BACKBONES["efficientnet_lite0"])
    with pytest.raises(ValueError) as e:
        load_backbone("mobilenet_v2", runtime="torch", weights=lite0)
    one_line_error(e, lite0, "missing")


class _Payload:
    """Unpickling this would run code (it creates the marker file)."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def test_non_tensor_pickles_are_refused_without_running_code(tmp_path):
    marker = tmp_path / "code-was-run"
    evil = tmp_path / "evil.pth"
    torch.save({"features.0.0.weight": _Payload(str(marker))}, evil)
    plain = tmp_path / "plain.pkl"
    plain.write_bytes(pickle.dumps({"a": _Payload(str(marker))}))
    numbers = tmp_path / "numbers.pth"
    torch.save({"features.0.0.weight": 1.0}, numbers)
    for path in (evil, plain, numbers):
        with pytest.raises(ValueError) as e:
            load_backbone("mobilenet_v2", runtime="torch", weights=path)
        one_line_error(e, path)
    assert not marker.exists()
    with pytest.raises(ValueError) as e:
        load_backbone("mobilenet_v2", runtime="torch", weights=numbers)
    one_line_error(e, numbers, "not a tensor")


def test_googlenet_from_a_user_file(tmp_path, onnx_cache, mixed_crops):
    torch.manual_seed(0)
    sd = build_module("googlenet").state_dict()
    sd["aux1.fc2.weight"] = torch.zeros(1000, 1024)  # torchvision's aux classifiers: ignored
    path = tmp_path / "googlenet.pth"
    torch.save(sd, path)
    gn = load_backbone("googlenet", input_size=96, weights=path, cache_dir=onnx_cache)  # small: a quick export
    assert (gn.feature_size, gn.input_size, gn.runtime) == (1024, 96, "onnx")
    feats, logits = gn.forward(mixed_crops)
    assert feats.shape == (4, 1024) and logits.shape == (4, 1000) and np.isfinite(feats).all()

    headless = tmp_path / "googlenet-features.pth"
    torch.save({k: v for k, v in sd.items() if not k.startswith(("fc.", "aux"))}, headless)
    eager = load_backbone("googlenet", input_size=96, runtime="torch", weights=headless)
    f2, l2 = eager.forward(mixed_crops)
    assert l2 is None and not eager.has_imagenet_head
    assert np.abs(f2 - feats).max() <= PARITY_TOL * np.abs(feats).max()

    with pytest.raises(ValueError, match="weights"):
        load_backbone("googlenet")


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown backbone"):
        load_backbone("resnet9000")
    with pytest.raises(ValueError, match="runtime"):
        load_backbone("mobilenet_v2", runtime="tensorrt")
    with pytest.raises(ValueError, match="input_size"):
        load_backbone("mobilenet_v2", input_size=8)
