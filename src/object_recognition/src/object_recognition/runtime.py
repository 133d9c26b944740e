"""How a backbone runs: eager torch (the reference), or ONNX Runtime on an export cached on disk (the fast path).

The eager module is exported once to ONNX with a dynamic batch axis and cached ($ROS_HOME/apes/onnx or
~/.cache/apes/onnx). The file name carries the backbone, the input size and the weights file's sha256, so changed
weights export again; a later load from the cache does not import torch. A runner maps a preprocessed batch
(n, 3, S, S) float32 to (features, logits or None).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from object_recognition.weights import load_module

DEFAULT_THREADS = 2
ONNX_OPSET = 18
_EXPORT_FORMAT = 1  # bump when a module or the export changes: old cache files are then ignored


def default_cache_dir() -> Path:
    ros_home = os.environ.get("ROS_HOME")
    return Path(ros_home) / "apes" / "onnx" if ros_home else Path.home() / ".cache" / "apes" / "onnx"


def torch_runner(model) -> Callable:
    """The eager module as a runner (no_grad)."""
    import torch

    def run(x: np.ndarray):
        with torch.no_grad():
            f, logits = model(torch.from_numpy(x))
        return f.numpy().astype(np.float32, copy=False), None if logits is None else logits.numpy()

    return run


def _export_onnx(model, input_size: int, has_head: bool) -> bytes:
    """The eager module as ONNX model bytes, dynamic batch axis: input "x", outputs "features"[, "logits"]."""
    import logging

    import torch

    names = ["features", "logits"] if has_head else ["features"]

    class _Out(torch.nn.Module):  # ONNX wants a fixed tuple of tensors out
        def __init__(self, m):
            super().__init__()
            self.m = m

        def forward(self, x):
            f, logits = self.m(x)
            return (f, logits) if has_head else (f,)

    x = torch.zeros(2, 3, input_size, input_size)
    batch = torch.export.Dim("batch", min=1, max=4096)
    quiet = [logging.getLogger(n) for n in ("torch.onnx", "onnxscript", "torch.export", "torch._dynamo")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:
        lg.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore")
            prog = torch.onnx.export(
                _Out(model).eval(),
                (x,),
                dynamo=True,
                input_names=["x"],
                output_names=names,
                dynamic_shapes={"x": {0: batch}},
                opset_version=ONNX_OPSET,
                optimize=True,
                verbose=False,
            )
    finally:
        for lg, lv in zip(quiet, levels, strict=True):
            lg.setLevel(lv)
    return prog.model_proto.SerializeToString()


def _ort_session(model: Path | bytes, threads: int):
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    so.log_severity_level = 3
    src = model if isinstance(model, bytes) else str(model)
    return ort.InferenceSession(src, sess_options=so, providers=["CPUExecutionProvider"])


def _ort_runner(session, has_head: bool) -> Callable:
    names = ["features", "logits"] if has_head else ["features"]

    def run(x: np.ndarray):
        out = session.run(names, {"x": x})
        return out[0], (out[1] if has_head else None)

    return run


def onnx_runner(
    name: str, input_size: int, weights: Path, weights_sha256: str, cache_dir: Path, threads: int
) -> tuple[Callable, bool, Path | None]:
    """(runner, has_imagenet_head, export file) of backbone name on ONNX Runtime: the cached export of these weights
    at this input size, or a new one (the weights file is validated then). A cache that cannot be written leaves the
    export in memory (path None) and warns; an unreadable cache file is exported again."""
    onnx_path = cache_dir / f"{name}-{input_size}px-{weights_sha256[:16]}-v{_EXPORT_FORMAT}.onnx"
    session = None
    if onnx_path.is_file():
        try:
            session = _ort_session(onnx_path, threads)
        except Exception:  # an unreadable cache file (another tool's, a full disk...): export again
            session = None
    if session is None:
        from apes_common.files import write_atomic

        model, model_head = load_module(name, weights)  # validates the weights file
        data = _export_onnx(model, input_size, model_head)
        try:
            cache_dir.mkdir(parents=True, exist_ok=True)
            write_atomic(onnx_path, data)
        except OSError as e:  # a read-only cache: run from memory, export again next time
            warnings.warn(
                f"cannot cache the ONNX export in {cache_dir} ({e}); it will be redone at the next load",
                RuntimeWarning,
                stacklevel=3,
            )
            onnx_path = None
        session = _ort_session(onnx_path if onnx_path is not None else data, threads)
    outs = [o.name for o in session.get_outputs()]
    if outs[0] != "features" or session.get_inputs()[0].name != "x":
        raise ValueError(f"{onnx_path}: not an APES backbone export (outputs {outs}); delete it to re-export")
    has_head = "logits" in outs
    return _ort_runner(session, has_head), has_head, onnx_path
