"""The parameters of the attentive_robot nodes that are theirs alone (wiring, topics, display), beside those of the
libraries they run (DiscoveryParams, ExplorerParams, GazeLoopParams). Each default is written here once; the nodes
resolve their ~private parameters against these dataclasses (apes_common.params.resolve_dataclasses) and
config/*.yaml equals their defaults."""

from __future__ import annotations

from dataclasses import dataclass

from apes_common.params import require_at_least


@dataclass(frozen=True)
class DiscoveryNodeParams:
    """publish_debug_image: discovery/debug_image (candidates green, other segments red, Fig. 2.4). send_masks: the
    candidate masks (bbox crops) in the ObjectCandidate messages. max_extrapolation_s: joint states may be this far
    from an image stamp. depth_match_s: the registered depth image (camera/depth_registered/image_raw) whose stamp is
    nearest an image's, within this, gives the image's candidates their ranges (none within it: NaN ranges).
    depth_buffer: depth images kept for that match (10: a third of a second of the camera's 30 Hz).
    head_from_images: the head angles of each image are estimated from the image motion
    (attentive_robot.discovery.ImageMotionHead) instead of read from joint_states: a camera without the pan-tilt
    head, or a recording without joint states. The first image looks at pan 0, tilt 0; discovery/reset starts
    again from there."""

    publish_debug_image: bool = True
    send_masks: bool = True
    max_extrapolation_s: float = 0.1
    depth_match_s: float = 0.05
    depth_buffer: int = 10
    head_from_images: bool = False

    def __post_init__(self):
        require_at_least(self, ("max_extrapolation_s", "depth_match_s"))
        require_at_least(self, ("depth_buffer",), minimum=1)


@dataclass(frozen=True)
class ExplorationNodeParams:
    """autostart: start exploring base_point at launch (else wait for a START on exploration/command).
    base_point: the base point autostart explores, and the state's before any START. look_at_timeout_s,
    look_at_tolerance_deg: the LookAt goal's (0 = the head's defaults); result_slack_s: a LookAt without a result
    this long after its timeout is cancelled. image_match_s: the fixation's image is the buffered image within this
    of the candidates' stamp; image_buffer: images kept for that match. reset_discovery: START also resets
    discovery's tracks. frame_id: frame of the fixations and markers. head_height_m: the pan and tilt axes above
    base_link (apes.urdf), the centre of the markers' sphere of marker_radius_m. apf_image_width/height: size of
    exploration/apf_image (pan by tilt). second_look_wait_s: before a round of second looks, wait this long for the
    report (LookTargets on spm/pending_looks) that takes every fixation so far into account; without a publisher
    there is no wait and no second look."""

    autostart: bool = False
    base_point: int = 0
    look_at_timeout_s: float = 6.0
    look_at_tolerance_deg: float = 0.0
    result_slack_s: float = 2.0
    image_match_s: float = 0.02
    image_buffer: int = 30
    reset_discovery: bool = True
    frame_id: str = "base_link"
    head_height_m: float = 0.59
    marker_radius_m: float = 1.0
    apf_image_width: int = 180
    apf_image_height: int = 180
    second_look_wait_s: float = 3.0

    def __post_init__(self):
        require_at_least(self, ("base_point", "look_at_timeout_s", "look_at_tolerance_deg", "result_slack_s"))
        require_at_least(self, ("second_look_wait_s",))
        require_at_least(self, ("image_match_s", "head_height_m"))
        require_at_least(self, ("image_buffer", "apf_image_width", "apf_image_height"), minimum=1)
        require_at_least(self, ("marker_radius_m",), strict=True)
