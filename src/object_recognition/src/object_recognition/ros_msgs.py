"""What the recogniser and the learner take from their messages (attentive_robot/Fixation, object_recognition/
LabelledCandidate), read by field name so that no message class is needed: the nodes call these on each message, and
a message they cannot use is one ValueError line.
"""

from __future__ import annotations

import numpy as np

from apes_common.image_conversion import ImageEncodingError, image_to_numpy, paste_mask, to_rgb8
from object_recognition.crops import crop


def recognition_inputs(msg, use_masks: bool = True) -> tuple[np.ndarray, list, list, list]:
    """The recogniser's inputs of a Fixation (Recognizer.recognize): its image as (H, W, 3) RGB, and per candidate
    its bbox (x, y, w, h), full-image mask (None where it sent none, or without use_masks) and pixel area.
    ValueError (one line; ImageEncodingError for an image) for an image that does not decode or a mask that is not
    a single-channel image."""
    rgb = to_rgb8(msg.image)
    boxes, masks, areas = [], [], []
    for k, c in enumerate(msg.candidates):
        b, m = c.bbox, c.mask
        boxes.append((b.x_offset, b.y_offset, b.width, b.height))
        areas.append(c.area_px)
        if not use_masks or m.width == 0 or m.height == 0:
            masks.append(None)
            continue
        try:
            cropped = image_to_numpy(m)
        except ImageEncodingError as err:
            raise ImageEncodingError(f"candidate {k} mask: {err}") from None
        if cropped.ndim != 2:  # paste_mask would fail to broadcast it
            raise ImageEncodingError(f"candidate {k} mask: {m.encoding!r} is not a single-channel image")
        masks.append(paste_mask(cropped > 0, b.x_offset, b.y_offset, rgb.shape))
    return rgb, boxes, masks, areas


def unknown_inputs(rgb: np.ndarray, labelled, margin: float, feature_size: int) -> tuple[np.ndarray, np.ndarray]:
    """The crop (crops.crop with margin) and float32 feature an unknown LabelledCandidate is stored with in the
    learner's UnknownStore. ValueError (one line) for a feature of another size than the bundle's feature_size or
    with non-finite values (the store would write the crop before its clustering refused the feature), or a box
    crop() refuses."""
    vec = np.asarray(labelled.feature, dtype=np.float64).reshape(-1)
    if len(vec) != feature_size:
        raise ValueError(f"a feature of {len(vec)} values, the bundle's have {feature_size}")
    if not np.all(np.isfinite(vec) & (np.abs(vec) <= np.finfo(np.float32).max)):
        raise ValueError("the feature has non-finite values")
    b = labelled.candidate.bbox
    return crop(rgb, (b.x_offset, b.y_offset, b.width, b.height), margin), vec.astype(np.float32)
