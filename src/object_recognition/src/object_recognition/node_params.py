"""The recogniser node's own parameters, beside RecognitionParams (which the node passes to its Recognizer). Each
default is written here once; config/recognition.yaml equals them."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RecognizerNodeParams:
    """bundle: the model bundle folder ('' = the one shipped with the package, models/default); use_masks: grey out
    the pixels outside each candidate's mask in its crop (the bundle decides the context margin)."""

    bundle: str = ""
    use_masks: bool = False
