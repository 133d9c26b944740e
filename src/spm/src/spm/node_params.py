"""The spm node's own parameters, beside SpmParams. Each default is written here once; config/spm.yaml equals them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least


@dataclass(frozen=True)
class SpmNodeParams:
    """place: the place the node merges into at start-up (loaded from the database when stored); frame_id: the frame
    of the published directions and markers; head_height_m: height of the head's pan-tilt centre above frame_id's
    origin, m (the markers' sphere centre); marker_radius_m: radius of the marker sphere around the head, m;
    label_wait_s: when a base point is done, wait up to this long for the labels of all its fixations (the
    recogniser answers after the exploration's last fixation; the count comes from exploration/state) before
    merging it."""

    place: str = "default"
    frame_id: str = "base_link"
    head_height_m: float = 0.59
    marker_radius_m: float = 1.2
    label_wait_s: float = 10.0

    def __post_init__(self):
        if not self.place:
            raise ValueError("place must be a non-empty name")
        require_at_least(self, ("marker_radius_m",), minimum=0.0, strict=True)
        require_at_least(self, ("label_wait_s",))


PROMPTS = ("console", "topic")


@dataclass(frozen=True)
class MissionNodeParams:
    """place_mission. base_points: the base points of the place, in the order the robot visits them; prompt:
    console (Enter on the terminal; falls back to the topic without one) or topic (mission/next); timeout_s: a base
    point not done by then is stopped and reported; merge_wait_s: how long the place model may take to merge it;
    recognizer_wait_s: how long to wait at the start for the recogniser to serve recognize_image (its model loaded)
    before the first base point, whose fixations would otherwise go unlabelled; 0: do not wait."""

    base_points: tuple[int, ...] = (0, 1)
    prompt: str = "console"
    timeout_s: float = 900.0
    merge_wait_s: float = 60.0
    recognizer_wait_s: float = 300.0

    def __post_init__(self):
        if not self.base_points or min(self.base_points) < 0:
            raise ValueError("base_points must be base point indices >= 0, at least one")
        if self.prompt not in PROMPTS:
            raise ValueError(f"prompt must be one of {PROMPTS}, got {self.prompt!r}")
        require_at_least(self, ("timeout_s", "merge_wait_s"), strict=True)
        require_at_least(self, ("recognizer_wait_s",))
