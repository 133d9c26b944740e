"""The parameters of the demo mission node. Each default is written here once; config/demo_mission.yaml equals them."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least


@dataclass(frozen=True)
class MissionParams:
    """demo_mission. out_dir: where the outputs go; scene: the simulated scene (for the report); base_points: the
    base points to explore, in order (none: every base point of the scene); timeout_s: a base point not done by then
    is an error; stitch_every: every n-th camera frame goes into the panorama; deg_per_px: the panorama's
    resolution; label_wait_s: after a base point, how long to wait for the labels of its last fixations (the
    recogniser answers a moment later); spm_wait_s: then how long to wait for the place model to merge it; hold_s:
    once the outputs are written, keep the simulated robot (and rviz) up this long before ending the launch, to look
    at the final place model (Ctrl-C ends it sooner); recognizer_wait_s: how long to wait at the start for the
    recogniser to serve recognize_image (its model loaded; the first load on a machine exports it to ONNX, about half
    a minute here) before the first base point; 0: do not wait."""

    out_dir: str = "out/demo"
    scene: str = "lab"
    base_points: tuple[int, ...] = ()
    timeout_s: float = 900.0
    stitch_every: int = 2
    deg_per_px: float = 0.25
    label_wait_s: float = 10.0
    spm_wait_s: float = 30.0
    hold_s: float = 0.0
    recognizer_wait_s: float = 300.0

    def __post_init__(self):
        if not all(isinstance(b, int) and not isinstance(b, bool) and b >= 0 for b in self.base_points):
            raise ValueError(f"base_points must be base point indices >= 0, got {list(self.base_points)}")
        require_at_least(self, ("stitch_every",), minimum=1)
        require_at_least(self, ("timeout_s", "deg_per_px"), strict=True)
        require_at_least(self, ("label_wait_s", "spm_wait_s", "hold_s", "recognizer_wait_s"))
