"""The recogniser node's own parameters, beside RecognitionParams (which the node passes to its Recognizer), and the
learner node's. Each default is written here once; config/recognition.yaml and config/learning.yaml equal them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least


@dataclass(frozen=True)
class RecognizerNodeParams:
    """bundle: the model bundle folder ('' = the one shipped with the package, models/default); use_masks: grey out
    the pixels outside each candidate's mask in its crop (the bundle decides the context margin)."""

    bundle: str = ""
    use_masks: bool = False


@dataclass(frozen=True)
class LearnerNodeParams:
    """The learner (object_recognition.learning; thesis ch. 4). store: the store of unknown candidates (crops,
    features, journal); learning: the learned and refused bundles and the ledger; bundle: the bundle the recogniser
    starts with ('' = the shipped one); cluster_threshold: tau_h as a chord distance (0: the bundle's calibrated
    cluster_threshold); cluster_min_size: tau_c, members that make a cluster a class (the thesis's 150 counted every
    candidate of a long run; a mission here sees an object in a few dozen candidates); max_size_m: an unknown
    candidate larger than this (range x its larger angular extent) is a wall or a floor, not an object, and is not
    stored (0: every size); min_unknown_probability: an unknown candidate whose unknown class has less probability
    than this is not stored (it is unknown because the model hesitates between known classes: a part of a known
    object, most often; 0: every one; learning.unsure); min_height_m: an unknown candidate whose point (its range
    along its direction) lies less than this above the floor is the floor, not stored (0: off; learning.on_floor);
    max_below_floor_m: nor is one whose lower edge, put upright at its range, lies more than this below the floor:
    a patch of floor seen at a slant (0: off; learning.lower_edge_height_m);
    floor_frame, head_frame: the head's height above the floor is head_frame's origin (the pan and tilt axes, the
    centre of the candidates' directions) in floor_frame on tf at the candidates' stamp, head_height_m where tf has
    none; load_service: the recogniser's LoadBundle service;
    images_kept: fixation images kept to cut the crops of their labelled candidates when those arrive."""

    store: str = "~/.ros/apes/unknown"
    learning: str = "~/.ros/apes/learning"
    bundle: str = ""
    cluster_threshold: float = 0.0
    cluster_min_size: int = 40
    max_size_m: float = 1.5
    min_unknown_probability: float = 0.7
    min_height_m: float = 0.05
    max_below_floor_m: float = 0.1
    floor_frame: str = "base_footprint"
    head_frame: str = "head_tilt_link"
    head_height_m: float = 0.6
    load_service: str = "recognizer/load_bundle"
    images_kept: int = 20

    def __post_init__(self):
        if not self.store or not self.learning:
            raise ValueError("store and learning must be folders")
        if not 0.0 <= self.cluster_threshold <= 2.0:
            raise ValueError(
                f"cluster_threshold is a chord distance in [0, 2] (0: the bundle's), got {self.cluster_threshold}"
            )
        require_at_least(self, ("cluster_min_size",), minimum=2)
        require_at_least(self, ("max_size_m", "min_height_m", "max_below_floor_m", "head_height_m"))
        require_at_least(self, ("images_kept",), minimum=1)
        if not self.floor_frame or not self.head_frame:
            raise ValueError("floor_frame and head_frame must name tf frames")
        if not 0.0 <= self.min_unknown_probability <= 1.0:
            raise ValueError(f"min_unknown_probability is a probability in [0, 1], got {self.min_unknown_probability}")

    def storage_rules(self):
        """The rules of which unknown candidates are stored (object_recognition.learning.StorageRules)."""
        from object_recognition.learning import StorageRules  # learning imports torch: not for every reader of params

        return StorageRules(self.max_size_m, self.min_unknown_probability, self.min_height_m, self.max_below_floor_m)
