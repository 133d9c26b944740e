"""The parameters of the simulated robot's nodes. Each default is written here once; config/*.yaml equals them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least


@dataclass(frozen=True)
class SimCameraParams:
    """sim_camera. scene: a bundled scene name (lab, lounge) or a scene file path; base_point: where the robot starts;
    rate_hz: camera rate (0 = the scene's camera.rate_hz); width: image width with the same optics, aspect kept
    (0 = the scene's camera.width); publish_ground_truth: the instance image and object table (evaluation only);
    move_on_mission_next: the base moves to the base point each mission/next message names (std_msgs/UInt32), as the
    operator moves the real robot before sending it (the rehearsal of explore_place.launch)."""

    scene: str = "lab"
    base_point: int = 0
    rate_hz: float = 0.0
    width: int = 0
    publish_ground_truth: bool = True
    move_on_mission_next: bool = False

    def __post_init__(self):
        require_at_least(self, ("base_point", "rate_hz", "width"))
