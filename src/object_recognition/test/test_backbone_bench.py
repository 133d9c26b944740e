"""The backbone benchmark's measurement: speeds are positive and the packaged weights name skimage's photos as
ImageNet does (a coffee cup, a tabby cat), so a wrong or scrambled weights file shows here."""

import pytest

from object_recognition.backbone_bench import measure, run_backbone_bench


def test_one_measurement_gives_speeds_and_the_photos_imagenet_classes():
    got = measure("mobilenet_v2", "onnx", 224, batch=2, repeat=1, one_by_one=True)
    assert got["batch_crops_per_s"] > 0 and got["one_by_one_crops_per_s"] > 0 and got["preprocess_ms"] > 0
    coffee, cat = got["top5"]
    assert {"espresso", "cup", "coffee mug"} & set(coffee), coffee
    assert {"tabby", "tiger cat", "Egyptian cat"} & set(cat), cat


def test_bad_settings_are_value_errors():
    with pytest.raises(ValueError, match="rounds"):
        run_backbone_bench(rounds=0)
    with pytest.raises(ValueError, match="unknown backbone 'resnet'"):
        run_backbone_bench(names=("resnet",))
