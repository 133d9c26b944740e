"""Parameters of recognition and unsupervised learning (thesis ch. 3.1, 4; DESIGN.md table and items 6-8)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RecognitionParams:
    backbone: str = "mobilenet_v2"  # ImageNet weights shipped in a PyPI wheel (DESIGN.md item 8)
    input_size: int = 224  # network input, px
    # tau_h: new-cluster distance. 10 is the thesis's value for raw GoogLeNet pool5 features; other backbones
    # recalibrate it (DESIGN.md) and document the value in their model bundle.
    cluster_threshold: float = 10.0
    cluster_min_size: int = 150  # tau_c: cluster size that becomes a new class
    unknown_label: str = "unknown"

    def __post_init__(self):
        if self.input_size < 32 or self.cluster_threshold <= 0 or self.cluster_min_size < 1:
            raise ValueError(f"invalid recognition parameters: {self}")
