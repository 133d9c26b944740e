"""Viewing-direction geometry and the pinhole camera model of the APES head.

Conventions (docs/design.md, "Frames and units"):
- A viewing direction is f = (pan, tilt) in radians. Pan is yaw about the base z axis, positive to the left
  (REP 103); tilt is elevation, positive up, 0 at the horizon.
- The optical centre of the camera lies on the pan and tilt axes, so every pixel of every frame is a direction on
  one viewing sphere centred at the camera (the thesis's S^2).
- Camera optical frame: z forward, x right, y down (REP 103 optical convention).
- Pixel coordinates (u, v) follow OpenCV and CameraInfo: integer coordinates are pixel centres.

This module is the single owner of these conversions; every package imports it.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

# The APES Asus Xtion: 640x480 RGB, 58 x 45 deg field of view.
XTION_WIDTH = 640
XTION_HEIGHT = 480
XTION_HFOV_DEG = 58.0
XTION_VFOV_DEG = 45.0
MIN_FOV_DEG, MAX_FOV_DEG = 0.1, 179.0  # what a camera_info may give (a rectified pinhole camera)


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera without distortion (sensor_msgs/CameraInfo's K, rectified)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, vfov_deg: float) -> PinholeCamera:
        """A camera whose image edges (u = 0 and u = width, v = 0 and v = height) are at +-hfov/2 and +-vfov/2 from
        the optical axis; the principal point is (width/2, height/2)."""
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        fy = (height / 2.0) / math.tan(math.radians(vfov_deg) / 2.0)
        return cls(width, height, fx, fy, width / 2.0, height / 2.0)

    @classmethod
    def xtion(cls) -> PinholeCamera:
        return cls.from_fov(XTION_WIDTH, XTION_HEIGHT, XTION_HFOV_DEG, XTION_VFOV_DEG)

    @classmethod
    def from_camera_info(cls, width: int, height: int, k: list[float] | tuple[float, ...]) -> PinholeCamera:
        """From CameraInfo's width, height and row-major 3x3 K. ValueError (one line) for an empty image, or a K
        that no camera has: fx or fy not positive, a principal point outside the image, a field of view outside
        MIN_FOV_DEG..MAX_FOV_DEG (the pixel footprints would under- or overflow)."""
        if not (int(width) > 0 and int(height) > 0):  # scaled() divides by them
            raise ValueError(f"invalid camera size {width}x{height}")
        if len(k) != 9:
            raise ValueError(f"invalid camera matrix K={list(k)}: {len(k)} entries, not 9")
        cam = cls(int(width), int(height), float(k[0]), float(k[4]), float(k[2]), float(k[5]))
        # written so that NaN fails every comparison
        if not (cam.fx > 0 and cam.fy > 0 and 0 <= cam.cx <= cam.width and 0 <= cam.cy <= cam.height):
            raise ValueError(f"invalid camera matrix K={list(k)} for a {width}x{height} image")
        fov = sorted(math.degrees(a) for a in (cam.hfov, cam.vfov))
        if not (MIN_FOV_DEG <= fov[0] and fov[1] <= MAX_FOV_DEG):
            limits = f"{MIN_FOV_DEG:g} to {MAX_FOV_DEG:g}"
            raise ValueError(f"camera matrix K={list(k)}: field of view {fov[0]:.3g} to {fov[1]:.3g} deg, not {limits}")
        return cam

    def scaled(self, width: int, height: int) -> PinholeCamera:
        """The same camera at another image resolution."""
        sx, sy = width / self.width, height / self.height
        return PinholeCamera(width, height, self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy)

    @property
    def k(self) -> list[float]:
        return [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]

    @property
    def hfov(self) -> float:
        """Horizontal field of view in radians (for a centred principal point)."""
        return 2.0 * math.atan2(self.width / 2.0, self.fx)

    @property
    def vfov(self) -> float:
        return 2.0 * math.atan2(self.height / 2.0, self.fy)


def _rotation_head(pan: float, tilt: float) -> np.ndarray:
    """Rotation from camera_link (x forward, y left, z up) at (pan, tilt) into the base frame."""
    cp, sp = math.cos(pan), math.sin(pan)
    ct, st = math.cos(tilt), math.sin(tilt)
    r_pan = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    # Positive tilt raises the optical axis: a rotation about y by -tilt.
    r_tilt = np.array([[ct, 0.0, -st], [0.0, 1.0, 0.0], [st, 0.0, ct]])
    return r_pan @ r_tilt


# Optical frame (x right, y down, z forward) -> camera_link (x forward, y left, z up).
_OPTICAL_TO_LINK = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def direction_to_vector(pan, tilt) -> np.ndarray:
    """Unit vectors (..., 3) in the base frame for directions in radians."""
    pan = np.asarray(pan, dtype=float)
    tilt = np.asarray(tilt, dtype=float)
    ct = np.cos(tilt)
    return np.stack([ct * np.cos(pan), ct * np.sin(pan), np.sin(tilt)], axis=-1)


def vector_to_direction(v) -> tuple[np.ndarray, np.ndarray]:
    """(pan, tilt) in radians of vectors (..., 3) in the base frame (need not be unit length)."""
    v = np.asarray(v, dtype=float)
    pan = np.arctan2(v[..., 1], v[..., 0])
    tilt = np.arctan2(v[..., 2], np.hypot(v[..., 0], v[..., 1]))
    return pan, tilt


def pixels_to_directions(camera: PinholeCamera, u, v, head_pan: float, head_tilt: float):
    """Viewing directions (pan, tilt) in radians of pixel coordinates (u right, v down) seen at the head angles.

    This is the thesis's mu_l: a pixel becomes a point on the viewing sphere, so positions survive camera motion.
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    ray_opt = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], axis=-1)
    rot = _rotation_head(head_pan, head_tilt) @ _OPTICAL_TO_LINK
    return vector_to_direction(ray_opt @ rot.T)


def directions_to_pixels(camera: PinholeCamera, pan, tilt, head_pan: float, head_tilt: float):
    """Pixel coordinates (u, v) and a mask of directions in front of the camera (behind ones get NaN)."""
    vec = direction_to_vector(pan, tilt)
    rot = _rotation_head(head_pan, head_tilt) @ _OPTICAL_TO_LINK
    ray_opt = vec @ rot  # base -> optical: multiply by rot^T on the left, i.e. by rot on the right of row vectors
    z = ray_opt[..., 2]
    in_front = z > 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(in_front, camera.fx * ray_opt[..., 0] / z + camera.cx, np.nan)
        v = np.where(in_front, camera.fy * ray_opt[..., 1] / z + camera.cy, np.nan)
    return u, v, in_front


def angular_distance(pan1, tilt1, pan2, tilt2) -> np.ndarray:
    """Great-circle distance in radians between directions (broadcasts); the haversine form is exact near 0."""
    pan1, tilt1, pan2, tilt2 = (np.asarray(a, dtype=float) for a in (pan1, tilt1, pan2, tilt2))
    s = np.sin((tilt2 - tilt1) / 2.0) ** 2 + np.cos(tilt1) * np.cos(tilt2) * np.sin((pan2 - pan1) / 2.0) ** 2
    return 2.0 * np.arcsin(np.sqrt(np.clip(s, 0.0, 1.0)))


def wrap_angle(a):
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def pixel_solid_angles(camera: PinholeCamera, u, v) -> np.ndarray:
    """Solid angle in steradians of the pixels centred at (u, v): cos^3 of the off-axis angle over fx*fy."""
    x = (np.asarray(u, dtype=float) - camera.cx) / camera.fx
    y = (np.asarray(v, dtype=float) - camera.cy) / camera.fy
    return (1.0 + x * x + y * y) ** -1.5 / (camera.fx * camera.fy)


def angular_radius(camera: PinholeCamera, u: float, v: float, radius_px: float) -> float:
    """Angular radius in radians of a disk of radius_px centred at pixel (u, v).

    Taken as the largest angle between the centre ray and the rays at four points of the disk's rim, so that
    it holds off-axis where pixels subtend less.
    """
    rim_u = np.array([u + radius_px, u - radius_px, u, u])
    rim_v = np.array([v, v, v + radius_px, v - radius_px])
    p0, t0 = pixels_to_directions(camera, u, v, 0.0, 0.0)
    p, t = pixels_to_directions(camera, rim_u, rim_v, 0.0, 0.0)
    return float(np.max(angular_distance(p0, t0, p, t)))


class HeadAngleHistory:
    """Recent head joint angles, interpolated at an image's timestamp.

    Bounded (max_samples) so memory stays flat; samples must arrive in time order (older ones are dropped).
    """

    def __init__(self, max_samples: int = 500):
        self.max_samples = max_samples
        self._t: list[float] = []
        self._pan: list[float] = []
        self._tilt: list[float] = []

    def __len__(self) -> int:
        return len(self._t)

    def add(self, stamp: float, pan: float, tilt: float) -> bool:
        """Store a sample; returns False (and stores nothing) for non-finite values or out-of-order stamps."""
        if not all(math.isfinite(x) for x in (stamp, pan, tilt)):
            return False
        if self._t and stamp < self._t[-1]:
            return False
        self._t.append(stamp)
        self._pan.append(pan)
        self._tilt.append(tilt)
        if len(self._t) > self.max_samples:
            del self._t[0], self._pan[0], self._tilt[0]
        return True

    def at(self, stamp: float, max_extrapolation: float = 0.1) -> tuple[float, float] | None:
        """(pan, tilt) at stamp by linear interpolation; None when stamp lies further than max_extrapolation
        seconds outside the stored samples."""
        if not self._t:
            return None
        if stamp <= self._t[0]:
            return (self._pan[0], self._tilt[0]) if self._t[0] - stamp <= max_extrapolation else None
        if stamp >= self._t[-1]:
            return (self._pan[-1], self._tilt[-1]) if stamp - self._t[-1] <= max_extrapolation else None
        i = bisect.bisect_right(self._t, stamp)
        t0, t1 = self._t[i - 1], self._t[i]
        a = 0.0 if t1 == t0 else (stamp - t0) / (t1 - t0)
        return (
            self._pan[i - 1] + a * (self._pan[i] - self._pan[i - 1]),
            self._tilt[i - 1] + a * (self._tilt[i] - self._tilt[i - 1]),
        )


def angle_between_vectors(a, b) -> float:
    """Angle in radians between two 3-vectors (atan2 form, exact near 0 and pi)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return float(math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b))))
