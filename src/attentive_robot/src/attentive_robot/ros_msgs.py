"""Conversions between the library's candidates and attentive_robot messages (message classes only, no rospy).

The nodes' edge: discovery publishes candidates through here, exploration reads them back.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from sensor_msgs.msg import RegionOfInterest

from apes_common.ros_msgs import image_msg
from attentive_robot.msg import ObjectCandidate


def candidate_msg(c, with_mask: bool = True, range_m: float = math.nan, mask=None) -> ObjectCandidate:
    """An ObjectCandidate message of a discovery.pipeline.Candidate; the mask is cropped to the bbox; range_m: its
    range from the depth image (NaN without one); mask: c.mask() when the caller has it already."""
    x, y, w, h = (int(v) for v in c.bbox)
    msg = ObjectCandidate(
        id=int(c.id),
        pan=float(c.pan),
        tilt=float(c.tilt),
        angular_radius=float(c.angular_radius),
        solid_angle=float(c.solid_angle),
        area_px=int(c.area_px),
        mean_rgb=[float(v) / 255.0 for v in c.mean_rgb],
        lifespan=int(c.lifespan),
        range=float(range_m),
        bbox=RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h),
    )
    if with_mask and w > 0 and h > 0:
        crop = (c.mask() if mask is None else mask)[y : y + h, x : x + w]
        msg.mask = image_msg(crop.astype(np.uint8) * 255, "mono8")
    return msg


@dataclasses.dataclass(frozen=True)
class CandidateView:
    """What exploration needs of a candidate message: direction, extent, identity."""

    id: int
    pan: float
    tilt: float
    angular_radius: float
    solid_angle: float


def candidate_views(msgs) -> list[CandidateView]:
    return [CandidateView(m.id, m.pan, m.tilt, m.angular_radius, m.solid_angle) for m in msgs]
