"""Parameters of recognition (thesis ch. 3.1). Each default is written here once; config/recognition.yaml equals them
(with RecognizerNodeParams)."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least
from object_recognition.crops import MIN_FILL

RUNTIMES = ("onnx", "torch")


@dataclass(frozen=True)
class RecognitionParams:
    """backbone, input_size: the network a new bundle is trained on (`./apes train`); a bundle records its own, which
    the recogniser runs. runtime: onnx (ONNX Runtime, fast) or torch (eager, the reference). threads: CPU threads
    of the network. min_fill: a candidate whose segment fills less than this share of its box is unknown (its crop
    shows mostly something else; crops.MIN_FILL; 0 off)."""

    backbone: str = "mobilenet_v2"  # ImageNet weights shipped in a PyPI wheel (backbone.BACKBONES)
    input_size: int = 224  # network input, px
    runtime: str = "onnx"
    threads: int = 2
    min_fill: float = MIN_FILL

    def __post_init__(self):
        if self.input_size < 32:
            raise ValueError(f"invalid recognition parameters: {self}")
        if self.runtime not in RUNTIMES:
            raise ValueError(f"runtime must be one of {RUNTIMES}, got {self.runtime!r}")
        require_at_least(self, ("threads",), minimum=1)
        if not 0.0 <= self.min_fill < 1.0:
            raise ValueError(f"min_fill must be in [0, 1), got {self.min_fill}")
