"""Speed and ImageNet sanity of the packaged backbones: crops/s of one ONNX Runtime batch against eager torch (a
batch, and one crop a call: the naive baseline), each configuration in a fresh process so that none inherits
another's threads or caches, and the top-5 ImageNet classes of two photos as a check that the weights are right.

`./apes bench backbones [--rounds N]`: progress is logged, the figures are one JSON object.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import time

import numpy as np

from object_recognition.backbone import BACKBONES, imagenet_classes, load_backbone

NAMES = ("mobilenet_v2", "efficientnet_lite0")
SIZES = (224, 160)
RUNTIMES = ("onnx", "torch")

# One measure() in a fresh process; argv: name, runtime, size, batch, repeat, one_by_one (0/1).
_WORKER = (
    "import json, sys; from object_recognition.backbone_bench import measure; "
    "a = sys.argv[1:]; print(json.dumps(measure(a[0], a[1], int(a[2]), int(a[3]), int(a[4]), a[5] == '1')))"
)


def _square_photos() -> list[np.ndarray]:
    """skimage's coffee and chelsea photos, centre-cropped square."""
    import skimage.data

    photos = []
    for img in (skimage.data.coffee(), skimage.data.chelsea()):
        h, w = img.shape[:2]
        m = min(h, w)
        photos.append(np.ascontiguousarray(img[(h - m) // 2 : (h + m) // 2, (w - m) // 2 : (w + m) // 2]))
    return photos


def measure(name: str, runtime: str, size: int, batch: int, repeat: int, one_by_one: bool) -> dict:
    """Crops/s of forward() on batch random 256 px crops (preprocessing included) in this process, best of repeat
    runs; with one_by_one also ten crops one call each; with the ONNX runtime at the backbone's own input size the
    top-5 ImageNet classes of the two photos (_square_photos)."""
    rng = np.random.default_rng(0)
    crops = [rng.integers(0, 256, (256, 256, 3), dtype=np.uint8) for _ in range(batch)]
    bb = load_backbone(name, size, runtime=runtime)

    def best(fn, n):
        fn()  # warm-up
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times)

    out = {
        "batch_crops_per_s": batch / best(lambda: bb.forward(crops), repeat),
        "preprocess_ms": 1e3 * best(lambda: bb.preprocess(crops), repeat),
    }
    if one_by_one:
        out["one_by_one_crops_per_s"] = 10 / best(lambda: [bb.forward(crops[i : i + 1]) for i in range(10)], 2)
    if runtime == "onnx" and size == BACKBONES[name].input_size and bb.has_imagenet_head:
        names = imagenet_classes()
        logits = bb.forward(_square_photos())[1]
        out["top5"] = [[names[j] for j in np.argsort(-row)[:5]] for row in logits]
    return out


def run_backbone_bench(
    names=NAMES, sizes=SIZES, batch: int = 25, repeat: int = 5, rounds: int = 2, progress: bool = False
) -> dict:
    """Every (backbone, runtime, size) measured `rounds` times, each in a fresh process, the best kept; per
    backbone and size the ONNX batch's speed-up against eager torch one crop a call at the first size."""
    if rounds < 1 or batch < 1 or repeat < 1:
        raise ValueError(f"rounds, batch and repeat must be >= 1, got {rounds}, {batch}, {repeat}")
    unknown = [n for n in names if n not in BACKBONES]
    if unknown:
        raise ValueError(f"unknown backbone {unknown[0]!r}; known: {', '.join(BACKBONES)}")
    say = logging.getLogger(__name__).info if progress else (lambda _msg: None)
    for name in names:  # export (or check the cached export) before timing anything
        for size in sizes:
            load_backbone(name, size)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    results: dict[str, dict] = {}
    for _ in range(rounds):
        for name in names:
            for runtime in RUNTIMES:
                for size in sizes:
                    args = [name, runtime, str(size), str(batch), str(repeat), "1" if size == sizes[0] else "0"]
                    cmd = [sys.executable, "-c", _WORKER, *args]
                    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
                    got = json.loads(proc.stdout.strip().splitlines()[-1])
                    key = f"{name}/{runtime}/{size}"
                    kept = results.setdefault(key, {})
                    for k, v in got.items():
                        if k.endswith("_per_s"):
                            kept[k] = round(max(kept.get(k, 0.0), v), 1)
                        elif k.endswith("_ms"):
                            kept[k] = round(min(kept.get(k, 1e9), v), 2)
                        else:
                            kept[k] = v
                    say(f"{key} {json.dumps(kept)}")
    for name in names:
        base = results[f"{name}/torch/{sizes[0]}"]["one_by_one_crops_per_s"]
        for size in sizes:
            r = results[f"{name}/onnx/{size}"]
            r[f"speedup_vs_eager_one_by_one_{sizes[0]}"] = round(r["batch_crops_per_s"] / base, 2)
    return results
