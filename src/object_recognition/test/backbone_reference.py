#!/usr/bin/env python3
"""Eager-torch reference for the ONNX parity test, run in its own process (torch's and onnxruntime's thread pools
in one process slow each other down and can skew results).

Usage: backbone_reference.py IN.npz OUT.npz NAME INPUT_SIZE [WEIGHTS]
IN.npz holds crop_0, crop_1, ... (uint8 RGB); OUT.npz gets x (the preprocessed batch), features and logits."""

from __future__ import annotations

import sys

import numpy as np

from object_recognition.backbone import load_backbone


def main(argv: list[str]) -> int:
    src, dst, name, size = argv[:4]
    weights = argv[4] if len(argv) > 4 else None
    with np.load(src) as z:
        crops = [z[f"crop_{i}"] for i in range(len(z.files))]
    bb = load_backbone(name, int(size), runtime="torch", weights=weights)
    feats, logits = bb.forward(crops)
    out = {"x": bb.preprocess(crops), "features": feats}
    if logits is not None:
        out["logits"] = logits
    np.savez(dst, **out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
