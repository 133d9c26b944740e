"""Object discovery: spatio-temporally coherent segments as object candidates (thesis ch. 2.1 and appendix B).

Pure Python (numpy, scipy, OpenCV); no ROS. `DiscoveryPipeline(params, camera).process(rgb, pan, tilt, stamp)`
is the per-frame entry point.
"""

from attentive_robot.discovery.egomotion import ImageMotionHead
from attentive_robot.discovery.pipeline import (
    Candidate,
    DiscoveryParams,
    DiscoveryPipeline,
    FrameResult,
    LevelResult,
    Segment,
    debug_image,
)

__all__ = [
    "Candidate",
    "DiscoveryParams",
    "DiscoveryPipeline",
    "FrameResult",
    "ImageMotionHead",
    "LevelResult",
    "Segment",
    "debug_image",
]
