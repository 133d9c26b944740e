"""Unsupervised learning offline, from a recorded mission (a robot's, without ground truth): `./apes learn --bag FILE
--out DIR`. The learner's clustering (object_recognition.unknown_store, the bundle's calibrated threshold) runs over
the bag's labelled candidates that the recogniser called unknown, each with its crop cut from its fixation's
recorded image as the recogniser cut it, leaving out what the learner leaves out (object_recognition.learning
.StorageRules: larger than max_size_m, walls and floors; less than min_height_m above the floor or reaching more
than max_below_floor_m below it; called unknown with less than min_unknown_probability, parts of known objects most
often). DIR gets the store (store/: crops, features, journal) and a montage PNG of each cluster (cluster_<k>.png),
for a user to name them and train a bundle for the robot with `./apes train` (docs/learning.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np

from apes_common.files import write_atomic
from apes_common.image_conversion import ImageEncodingError, to_rgb8
from apes_eval.bag_eval import FIXATIONS, LABELLED, BagError, _read, _stamp, bundle_of
from object_recognition.bundle import load_bundle
from object_recognition.crops import crop
from object_recognition.learning import StorageRules
from object_recognition.node_params import LearnerNodeParams
from object_recognition.unknown_store import UnknownStore, montage


def _rgb(image):
    """The RGB array of a recorded image, None where there is none or it is not a colour image."""
    try:
        return None if image is None else to_rgb8(image)
    except (ImageEncodingError, ValueError):
        return None


def learn_from_bag(
    path: str | Path,
    out_dir: str | Path,
    bundle: str | Path | None = None,
    cluster_min_size: int = LearnerNodeParams.cluster_min_size,
    max_size_m: float = LearnerNodeParams.max_size_m,
    min_unknown_probability: float = LearnerNodeParams.min_unknown_probability,
    min_height_m: float = LearnerNodeParams.min_height_m,
    head_height_m: float = LearnerNodeParams.head_height_m,
    max_below_floor_m: float = LearnerNodeParams.max_below_floor_m,
) -> dict[str, Any]:
    """The clusters of a bag's unknown candidates (module docstring); bundle: the one whose threshold, crop and
    unknown label apply (default: the recorded recogniser's, else the shipped one); head_height_m: the head's
    centre above the floor on the robot that recorded it, for the floor rules. A run again over the same bag
    and DIR adds nothing twice (a candidate's key is its fixation's stamp and its index)."""
    rules = StorageRules(max_size_m, min_unknown_probability, min_height_m, max_below_floor_m)  # checked first
    info, got = _read(Path(path), [LABELLED, FIXATIONS])
    if not got[LABELLED]:
        raise BagError(path, f"no {LABELLED} recorded: nothing was labelled")
    b = load_bundle(bundle_of(info, bundle))
    threshold = b.meta.get("cluster_threshold")
    if not threshold:
        raise ValueError(f"{bundle_of(info, bundle)}: no calibrated cluster_threshold")
    out = Path(out_dir)
    store = UnknownStore(out / "store", float(threshold), int(cluster_min_size))
    # by the image's stamp, as the recogniser stamps a fixation's labelled candidates; converted when a crop needs one
    images = {_stamp(msg.image.header): msg.image for _, msg in got[FIXATIONS]}
    margin = float(b.meta.get("crop_margin", 0.15))
    stats = {
        "unknown": 0,
        "stored": 0,
        "too_large": 0,
        "on_floor": 0,
        "unsure": 0,
        "without_image": 0,
        "stored_before": 0,
    }
    for _, msg in got[LABELLED]:
        rgb = None
        for i, c in enumerate(msg.candidates):
            if c.label != b.unknown_label or not len(c.feature):
                continue
            stats["unknown"] += 1
            cand = c.candidate
            why = rules.why(
                cand.bbox.width, cand.bbox.height, cand.area_px, cand.solid_angle, getattr(cand, "range", np.nan),
                cand.tilt, c.probability, head_height_m,
            )  # fmt: skip
            if why:
                stats[why] += 1
                continue
            if rgb is None:
                rgb = _rgb(images.get(_stamp(msg.header)))
            if rgb is None:
                stats["without_image"] += 1
                continue
            key = f"{_stamp(msg.header)}_{i}"
            if store.crop_path(key).exists():
                stats["stored_before"] += 1
                continue
            box = (cand.bbox.x_offset, cand.bbox.y_offset, cand.bbox.width, cand.bbox.height)
            store.add(crop(rgb, box, margin), np.asarray(c.feature, dtype=np.float32), key)
            stats["stored"] += 1
    clusters = store.listing()
    for c in clusters:
        ok, png = cv2.imencode(".png", cv2.cvtColor(montage(store.members(c["cluster"])), cv2.COLOR_RGB2BGR))
        if ok:
            c["montage"] = str(write_atomic(out / f"cluster_{c['cluster']:03d}.png", png.tobytes()))
    return {
        "bag": str(path),
        "out": str(out),
        "threshold": store.clusters.threshold,
        "min_size": store.clusters.min_size,
        **stats,
        "clusters": clusters,
        "complete": sum(c["status"] == "complete" for c in clusters),
    }
