"""The recogniser (thesis ch. 3.1): the backbone loaded once, every candidate of a fixation cropped and classified in
one batch, label, probability, the full class distribution and the feature vector from one
forward pass. `unknown` is the trained unknown class, or any label whose probability is below the bundle's
threshold. Plain Python, no ROS.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from object_recognition.backbone import load_backbone
from object_recognition.bundle import DEFAULT_BUNDLE, BundleError, ModelBundle, load_bundle
from object_recognition.crops import crop
from object_recognition.params import RecognitionParams

# The bundle that ships with the package: the bundled class set, trained on the bundled scenes' capture.


@dataclass(frozen=True)
class Recognition:
    """label (a class of the bundle, `unknown` when rejected), its probability, the distribution over the bundle's
    classes (C,) and the backbone feature (F,)."""

    label: str
    probability: float
    distribution: np.ndarray
    feature: np.ndarray


class Recognizer:
    """A bundle with its backbone, run as params say (RecognitionParams: runtime, threads, min_fill; the bundle
    decides the network). backbone: an already loaded one (or a stand-in with name, feature_size and features())
    instead of the bundle's; threshold: the unknown threshold (None = the bundle's)."""

    def __init__(
        self,
        bundle: ModelBundle | str | Path = DEFAULT_BUNDLE,
        params: RecognitionParams | None = None,
        *,
        backbone=None,
        threshold: float | None = None,
    ):
        self.params = params or RecognitionParams()
        self.min_fill = float(self.params.min_fill)
        self.bundle = bundle if isinstance(bundle, ModelBundle) else load_bundle(bundle)
        b = self.bundle
        if backbone is None:
            backbone = load_backbone(
                b.backbone, int(b.meta["input_size"]), runtime=self.params.runtime, threads=self.params.threads
            )
        if backbone.name != b.backbone or backbone.feature_size != b.feature_size:
            raise BundleError(
                f"the bundle was trained on {b.backbone} features of size {b.feature_size}, the backbone is "
                f"{backbone.name} with {backbone.feature_size}"
            )
        self.backbone = backbone
        self.threshold = float(b.meta.get("unknown_threshold", 0.0)) if threshold is None else float(threshold)
        self.margin = float(b.meta.get("crop_margin", 0.15))

    @property
    def labels(self) -> list[str]:
        return list(self.bundle.labels)

    @property
    def feature_size(self) -> int:
        return self.bundle.feature_size

    def recognize_crops(self, crops: Sequence[np.ndarray]) -> list[Recognition]:
        """One batched forward pass over (h, w, 3) uint8 RGB crops."""
        if len(crops) == 0:
            return []
        feats = self.backbone.features(list(crops))
        probs = self.bundle.probabilities(feats)
        chosen = self.bundle.decide(probs, self.threshold)
        return [
            Recognition(self.bundle.labels[k], float(p[k]), p, np.asarray(f, dtype=np.float32))
            for f, p, k in zip(feats, probs, chosen, strict=True)
        ]

    def recognize(
        self, rgb: np.ndarray, boxes, masks: Sequence[np.ndarray | None] | None = None, areas=None
    ) -> list[Recognition]:
        """The candidates of one image: boxes (x, y, w, h) px, cropped with the bundle's context margin (masks,
        optional, per box: pixels outside are greyed, see crops.crop). areas (optional, px per box): the pixel areas
        of the candidates' segments; one that fills less than min_fill of its box is labelled unknown (its
        probability the unknown class's), its distribution and feature kept. An area of 0 or None is not known
        (a message that leaves ObjectCandidate.area_px unset): the rule does not apply to it."""
        masks = masks if masks is not None else [None] * len(boxes)
        out = self.recognize_crops([crop(rgb, b, self.margin, m) for b, m in zip(boxes, masks, strict=True)])
        if areas is None or self.min_fill <= 0:
            return out
        if len(areas) != len(boxes):
            raise ValueError(f"{len(areas)} areas for {len(boxes)} boxes")
        unknown = self.bundle.unknown_label
        k = self.bundle.labels.index(unknown)
        for i, ((_, _, w, h), area) in enumerate(zip(boxes, areas, strict=True)):
            if not area or out[i].label == unknown:
                continue
            if float(area) < self.min_fill * max(1.0, float(w) * float(h)):
                r = out[i]
                out[i] = Recognition(unknown, float(r.distribution[k]), r.distribution, r.feature)
        return out
