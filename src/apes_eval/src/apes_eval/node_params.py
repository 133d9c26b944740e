"""The demo mission node's own parameters, beside the mission's waits (spm.mission.MissionParams). Each default is
written here once; config/demo_mission.yaml equals them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least
from apes_eval.stitching import DEG_PER_PX


@dataclass(frozen=True)
class DemoMissionParams:
    """demo_mission. out_dir: where the outputs go; scene: the simulated scene (for the report); base_points: the
    base points to explore, in order (none: every base point of the scene); stitch_every: every n-th camera frame
    goes into the panorama; deg_per_px: the panorama's resolution; label_wait_s: once a base point is done, how long
    to wait for the labels of its last fixations (the recogniser answers a moment later) before the report's record
    of it is closed; hold_s: once the outputs are written, keep the simulated robot (and rviz) up this long before
    ending the launch, to look at the final place model (Ctrl-C ends it sooner); missions: how many missions, one
    after the other, each from an emptied place (0: until the launch is stopped: ./apes soak), each a line of
    out_dir/missions.jsonl."""

    out_dir: str = "out/demo"
    scene: str = "lab"
    base_points: tuple[int, ...] = ()
    stitch_every: int = 2
    deg_per_px: float = DEG_PER_PX
    label_wait_s: float = 10.0
    hold_s: float = 0.0
    missions: int = 1

    def __post_init__(self):
        if not all(isinstance(b, int) and not isinstance(b, bool) and b >= 0 for b in self.base_points):
            raise ValueError(f"base_points must be base point indices >= 0, got {list(self.base_points)}")
        require_at_least(self, ("stitch_every",), minimum=1)
        require_at_least(self, ("deg_per_px",), strict=True)
        require_at_least(self, ("label_wait_s", "hold_s", "missions"))


@dataclass(frozen=True)
class ReplayStartParams:
    """replay_start. ready_wait_s: how long to wait for the replay's recogniser (its model loaded) and place model
    (their services up) before the bag plays; past it the node fails and the bag stays paused. settle_s: then, the
    time their subscribers get to connect to the player's topics before the first message."""

    ready_wait_s: float = 300.0
    settle_s: float = 2.0

    def __post_init__(self):
        require_at_least(self, ("ready_wait_s",), strict=True)
        require_at_least(self, ("settle_s",))


@dataclass(frozen=True)
class RehearsalOperatorParams:
    """rehearsal_operator (apes_eval.rehearsal). base_points: the mission's, in order; summary: the JSON file the
    rehearsal's figures go to; settle_s: after the last merge, how long it watches (a mission that starts again
    shows there) before it ends."""

    base_points: tuple[int, ...] = (0, 1)
    summary: str = "out/rehearsal/rehearsal.json"
    settle_s: float = 5.0

    def __post_init__(self):
        if not self.base_points or not all(isinstance(b, int) and b >= 0 for b in self.base_points):
            raise ValueError(f"base_points must be base point indices >= 0, at least one; got {self.base_points}")
        require_at_least(self, ("settle_s",))
