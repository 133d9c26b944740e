"""The spm nodes' own parameters: the spm node's beside SpmParams, place_mission's beside spm.mission.MissionParams.
Each default is written here once; config/spm.yaml and config/place_mission.yaml equal them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least


@dataclass(frozen=True)
class SpmNodeParams:
    """place: the place the node merges into at start-up (loaded from the database when stored); frame_id: the
    robot's frame, of a base point's SSM; place_frame: the place's fixed frame (the first base point's frame_id),
    of the SPM, published on tf below frame_id at the base's estimated pose; head_height_m: height of the head's
    pan-tilt centre above frame_id's origin, m (where the markers' directions start); marker_radius_m: how far along
    its direction a node without a range is drawn, m;
    label_wait_s: when a base point is done, wait up to this long for the labels of all its fixations (the
    recogniser answers after the exploration's last fixation; the count is exploration/state's fixations) before
    merging it; bundle: the recogniser's model bundle, whose class sizes the place model's rule 7 compares nodes
    with (spm.scene_model; empty: the shipped bundle; one without sizes switches the rule off)."""

    place: str = "default"
    frame_id: str = "base_link"
    place_frame: str = "place"
    head_height_m: float = 0.59
    marker_radius_m: float = 1.2
    label_wait_s: float = 10.0
    bundle: str = ""

    def __post_init__(self):
        if not self.place:
            raise ValueError("place must be a non-empty name")
        if not self.place_frame or self.place_frame == self.frame_id:
            raise ValueError(f"place_frame must be a frame name other than frame_id ({self.frame_id!r})")
        require_at_least(self, ("marker_radius_m",), minimum=0.0, strict=True)
        require_at_least(self, ("label_wait_s",))


PROMPTS = ("console", "topic")


@dataclass(frozen=True)
class PlaceMissionParams:
    """place_mission's own parameters, beside the mission's waits (spm.mission.MissionParams). base_points: the base
    points of the place, in the order the robot visits them; prompt: console (Enter on the terminal; falls back to
    the topic without one) or topic (mission/next); place, database: the place the spm node merges into and its
    database (the mission is stored beside it: spm.mission.MissionLedger)."""

    base_points: tuple[int, ...] = (0, 1)
    prompt: str = "console"
    place: str = "default"
    database: str = "~/.ros/apes/places.db"

    def __post_init__(self):
        if not self.base_points or min(self.base_points) < 0:
            raise ValueError("base_points must be base point indices >= 0, at least one")
        if not self.place:
            raise ValueError("place must be a non-empty name")
        if self.prompt not in PROMPTS:
            raise ValueError(f"prompt must be one of {PROMPTS}, got {self.prompt!r}")


@dataclass(frozen=True)
class RecordMissionParams:
    """record_mission (spm.recording). bag: the file written (~ expanded; rosbag adds .active while it records);
    depth: record the depth image too; lz4: compress the bag's chunks; publish_info: publish apes/mission_info
    (false where another node publishes it, the demo mission); image_rate_hz: the camera's images are recorded at
    most this often (as ~throttled/<name>; 0: every frame, as `./apes eval discovery --bag` needs to replay the
    node faithfully)."""

    bag: str = "~/apes_mission.bag"
    depth: bool = True
    lz4: bool = True
    publish_info: bool = True
    image_rate_hz: float = 5.0

    def __post_init__(self):
        if not self.bag:
            raise ValueError("bag must be a file name")
        require_at_least(self, ("image_rate_hz",))
