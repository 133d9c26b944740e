"""The recogniser node's own parameters, beside RecognitionParams. Each default is written here once;
config/recognition.yaml equals them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least
from object_recognition.crops import MIN_FILL

RUNTIMES = ("onnx", "torch")


@dataclass(frozen=True)
class RecognizerNodeParams:
    """bundle: the model bundle folder ('' = the one shipped with the package, models/default); runtime: onnx
    (fast) or torch (eager, the reference); threads: CPU threads of the network; use_masks: grey out the pixels
    outside each candidate's mask in its crop (the bundle decides the context margin); min_fill: a candidate whose
    segment fills less than this share of its box is unknown (object_recognition.crops.MIN_FILL; 0 off)."""

    bundle: str = ""
    runtime: str = "onnx"
    threads: int = 2
    use_masks: bool = False
    min_fill: float = MIN_FILL

    def __post_init__(self):
        if self.runtime not in RUNTIMES:
            raise ValueError(f"runtime must be one of {RUNTIMES}, got {self.runtime!r}")
        require_at_least(self, ("threads",), minimum=1)
        if not 0.0 <= self.min_fill < 1.0:
            raise ValueError(f"min_fill must be in [0, 1), got {self.min_fill}")
