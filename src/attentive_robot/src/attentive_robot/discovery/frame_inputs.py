"""The inputs of one camera frame for the discovery pipeline: the head angles at the image's stamp, the camera
model at the image's size and the registered depth image of the stamp in metres, or the reason to skip the frame.

One path for the discovery node (attentive_robot/nodes/discovery) and the replay of a recorded mission
(apes_eval.discovery_bag), both with the node's parameters (DiscoveryNodeParams), so the replay sees each frame as
the node saw it. The images come decoded (numpy); no ROS here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from apes_common.depth import DepthBuffer, depth_metres
from apes_common.geometry import HeadAngleHistory, PinholeCamera
from attentive_robot.discovery.egomotion import ImageMotionHead
from attentive_robot.node_params import DiscoveryNodeParams

MIN_IMAGE_SIDE = 16  # px: smaller images are skipped (the segmentation's pyramid halves them)


@dataclass(frozen=True)
class FrameInputs:
    """What DiscoveryPipeline.process takes for one frame. camera: at the image's size; depth: metres (NaN where
    invalid) of the image's size, given only when the pipeline cuts at range jumps (else None)."""

    rgb: np.ndarray
    stamp: float
    pan: float
    tilt: float
    camera: PinholeCamera
    depth: np.ndarray | None


@dataclass(frozen=True)
class SkippedFrame:
    """A frame the pipeline does not get: cause (a fixed phrase, one per kind) and detail (the sizes involved)."""

    cause: str
    detail: str = ""


class FrameInputAssembler:
    """The pipeline's inputs of each frame (assemble) and the depth image of its candidates' ranges (range_depth).

    params: the node's; history: the head joint angles by stamp (read at the image stamp, max_extrapolation_s);
    depths: the registered depth images (decoded arrays, float metres or uint16 millimetres) by stamp, matched
    within depth_match_s; depth_in_pipeline: the pipeline cuts at range jumps (DiscoveryParams.range_jump > 0), so
    it takes the depth image; wait_for_depth: a live stream's depth image may come just after its colour image,
    so the lookup waits for it (DepthBuffer.nearest; a replay that reads the depth images first does not wait).
    camera: the camera model from camera_info; None until one came (the Xtion's then, at the image's size).
    on_depth_problem(cause, detail): told of a depth image the frame goes on without (bad, or of another size).
    With params.head_from_images the head angles come from the image motion (ImageMotionHead) instead.
    """

    def __init__(
        self,
        params: DiscoveryNodeParams,
        depth_in_pipeline: bool,
        history: HeadAngleHistory | None = None,
        depths: DepthBuffer | None = None,
        wait_for_depth: bool = True,
        on_depth_problem: Callable[[str, str], None] | None = None,
    ):
        self.params = params
        self.depth_in_pipeline = depth_in_pipeline
        self.history = history if history is not None else HeadAngleHistory()
        self.depths = depths if depths is not None else DepthBuffer(params.depth_match_s, params.depth_buffer)
        self.wait_for_depth = wait_for_depth
        self.on_depth_problem = on_depth_problem or (lambda cause, detail: None)
        self.camera: PinholeCamera | None = None
        self._motion: ImageMotionHead | None = None  # with head_from_images: of the current image size

    def reset(self) -> None:
        """Start the head angles from the image motion again at pan 0, tilt 0 (as discovery/reset does)."""
        self._motion = None

    def assemble(self, rgb: np.ndarray, stamp: float) -> FrameInputs | SkippedFrame:
        """The pipeline's inputs of an RGB (H, W, 3) uint8 image taken at stamp (s), or why to skip it."""
        h, w = rgb.shape[:2]
        if h < MIN_IMAGE_SIDE or w < MIN_IMAGE_SIDE or h % 2 or w % 2:
            return SkippedFrame("odd-sized or tiny image", f"{w}x{h}")
        camera = (self.camera or PinholeCamera.xtion()).scaled(w, h)
        if self.params.head_from_images:
            motion = self._motion  # reset() may drop it meanwhile, from another thread
            if motion is None or (motion.camera.width, motion.camera.height) != (w, h):
                motion = self._motion = ImageMotionHead(camera)
            head = motion.update(rgb)
        else:
            head = self.history.at(stamp, self.params.max_extrapolation_s)
        if head is None:
            return SkippedFrame("no head joint state at the image stamp")
        depth = self._depth_at(stamp) if self.depth_in_pipeline else None
        if depth is not None and depth.shape != (h, w):
            self.on_depth_problem("depth image of another size", f"{depth.shape[1]}x{depth.shape[0]} for {w}x{h}")
            depth = None
        return FrameInputs(rgb, stamp, head[0], head[1], camera, depth)

    def range_depth(self, frame: FrameInputs) -> np.ndarray | None:
        """The depth image (metres) for the ranges of a frame's candidates (apes_common.depth.region_range with
        frame.camera): the frame's, or else the one of its stamp that came while the pipeline ran (of any size:
        region_range scales the masks to it); None without one."""
        return frame.depth if frame.depth is not None else self._depth_at(frame.stamp)

    def _depth_at(self, stamp: float) -> np.ndarray | None:
        image = self.depths.nearest(stamp, wait=self.wait_for_depth)
        if image is None:
            return None
        try:
            return depth_metres(image)
        except ValueError as err:
            self.on_depth_problem("bad depth image", str(err))
            return None
