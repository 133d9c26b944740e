"""Candidate stability (apes_eval.discovery_stability) on a real video: the head fixed, read as panning, or seen
through a window panning across the frame (PanningWindow), the head angles given or estimated from the images.

Run: `./apes eval discovery --video FILE [--pan-deg P --tilt-deg T] [--pan-speed-deg S | --pan-window-speed-deg S]
[--estimate-motion]`: progress on stderr, the JSON figures as the last stdout line.
"""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np

from apes_common.geometry import PinholeCamera, directions_to_pixels, pixels_to_directions
from apes_eval.discovery_stability import VideoFigures
from attentive_robot.discovery.egomotion import ImageMotionHead
from attentive_robot.discovery.pipeline import DiscoveryParams, DiscoveryPipeline


def _log(msg: str) -> None:
    logging.getLogger(__name__).info(msg)


def panning_head(start_deg: float, speed_deg_s: float, t: float, limits_deg=(-90.0, 90.0)) -> float:
    """Head pan (rad) at time t of a head sweeping from start_deg at speed_deg_s, back and forth between the
    limits (a triangle wave)."""
    lo, hi = limits_deg
    span = hi - lo
    s = (min(max(start_deg, lo), hi) - lo + speed_deg_s * t) % (2.0 * span)
    return math.radians(lo + (s if s <= span else 2.0 * span - s))


# The window of a --pan-window-speed-deg reading: this share of the frame's width and height.
PAN_WINDOW_FRAC = 5.0 / 6.0


class PanningWindow:
    """The view of a camera with the frame's focal length and PAN_WINDOW_FRAC of its size whose head pans back
    and forth (a triangle wave from pan_deg, speed_deg_s) as far as its view stays inside the frame, the frame
    being the view at (pan_deg, tilt_deg): each window image is the frame warped by the homography of that
    rotation, so a static thing keeps its direction exactly while it moves in the image. (A sliding crop is not a
    rotation: at 5 deg it would misplace the window's edges by 1 deg.)"""

    def __init__(self, frame: PinholeCamera, speed_deg_s: float, pan_deg: float = 0.0, tilt_deg: float = 0.0):
        if not math.isfinite(speed_deg_s) or speed_deg_s < 0:
            raise ValueError(f"the window's speed must be >= 0 deg/s, got {speed_deg_s}")
        self.frame = frame
        w = 2 * int(frame.width * PAN_WINDOW_FRAC / 2)
        h = 2 * int(frame.height * PAN_WINDOW_FRAC / 2)
        self.camera = PinholeCamera(w, h, frame.fx, frame.fy, w / 2.0, h / 2.0)
        self.speed = float(speed_deg_s)
        self.head = (math.radians(pan_deg), math.radians(tilt_deg))
        self.corners = np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])
        step = 0.05
        amplitude = 0.0
        while self._inside(math.radians(amplitude + step)) and self._inside(-math.radians(amplitude + step)):
            amplitude += step
        self.amplitude_deg = amplitude

    def _to_frame(self, dpan: float) -> np.ndarray:
        """(4, 2) frame pixels of the window's corners with the head turned by dpan (rad) from the frame's."""
        pan, tilt = pixels_to_directions(
            self.camera, self.corners[:, 0], self.corners[:, 1], self.head[0] + dpan, self.head[1]
        )
        u, v, _ = directions_to_pixels(self.frame, pan, tilt, self.head[0], self.head[1])
        return np.stack([u, v], axis=1)

    def _inside(self, dpan: float) -> bool:
        uv = self._to_frame(dpan)
        f = self.frame
        return bool(np.all(np.isfinite(uv)) and uv.min() >= 0 and np.all(uv.max(axis=0) <= (f.width, f.height)))

    def pan_at(self, t: float) -> float:
        """The head's turn from the frame's (rad) at time t."""
        a = self.amplitude_deg
        return panning_head(0.0, self.speed, t, (-a, a)) if self.speed > 0 and a > 0 else 0.0

    def at(self, rgb: np.ndarray, t: float) -> tuple[np.ndarray, float, float]:
        """The window's image at time t (s) and its head (pan, tilt) in rad."""
        dpan = self.pan_at(t)
        homography = cv2.getPerspectiveTransform(
            self.corners.astype(np.float32), self._to_frame(dpan).astype(np.float32)
        )
        size = (self.camera.width, self.camera.height)
        view = cv2.warpPerspective(
            rgb, homography, size, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE
        )
        return view, self.head[0] + dpan, self.head[1]


def eval_video(
    path: str,
    pan_deg: float = 0.0,
    tilt_deg: float = 0.0,
    params: DiscoveryParams | None = None,
    max_frames: int | None = None,
    hfov_deg: float = 58.0,
    progress: bool = False,
    pan_speed_deg: float = 0.0,
    pan_window_speed_deg: float | None = None,
    estimate_motion: bool = False,
) -> dict:
    """Candidate stability on a real video (camera: hfov_deg, square pixels), the head fixed at (pan_deg, tilt_deg)
    or, with pan_speed_deg, read as if it panned at that speed (deg/s, between -90 and +90 deg): the image stays
    what it is while the directions of its segments move, as a panning head's would if the world moved with it.
    With pan_window_speed_deg (not None) discovery sees the video through a PanningWindow instead, the head
    panning at that speed: the image moves and static things keep their direction, as on the robot. Compare with
    the window held still (speed 0): it is a smaller image than the whole frame.
    estimate_motion: discovery is given the head angles that ImageMotionHead estimates from the images (a moving
    camera that reports nothing) instead of the reading's own; with the window, the result also says how far the
    estimate strayed from the window's true pan (motion_error_deg: mean and largest)."""
    if pan_speed_deg and pan_window_speed_deg is not None:
        raise ValueError("choose one panning reading: pan_speed_deg or pan_window_speed_deg")
    if estimate_motion and pan_speed_deg:
        raise ValueError("estimate_motion reads the motion from the images: not with pan_speed_deg")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ValueError(f"cannot open video '{path}'")
    fps = cap.get(cv2.CAP_PROP_FPS)
    fps = fps if fps and math.isfinite(fps) and fps > 0 else 30.0
    tilt = math.radians(tilt_deg)
    pipeline = window = motion = None
    figures: VideoFigures | None = None
    motion_errors: list[float] = []
    try:
        while max_frames is None or (figures.frames if figures else 0) < max_frames:
            ok, bgr = cap.read()
            if not ok:
                break
            rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            if pipeline is None:
                h, w = rgb.shape[:2]
                vfov = 2.0 * math.degrees(math.atan(math.tan(math.radians(hfov_deg) / 2.0) * h / w))
                camera = PinholeCamera.from_fov(w, h, hfov_deg, vfov)
                if pan_window_speed_deg is not None:
                    window = PanningWindow(camera, pan_window_speed_deg, pan_deg, tilt_deg)
                    camera = window.camera
                pipeline = DiscoveryPipeline(params, camera)
                figures = VideoFigures(pipeline.params.track_window)
                if estimate_motion:
                    motion = ImageMotionHead(camera, math.radians(pan_deg), tilt)
            t = figures.frames / fps
            if window is not None:
                rgb, pan, tilt = window.at(rgb, t)
            else:
                pan = panning_head(pan_deg, pan_speed_deg, t) if pan_speed_deg else math.radians(pan_deg)
            if motion is not None:
                true_pan = pan
                pan, tilt = motion.update(rgb)
                if window is not None:
                    motion_errors.append(abs(math.degrees(pan - true_pan)))
            figures.update(pipeline.process(rgb, pan, tilt, stamp=t))
            if progress and figures.frames % 50 == 0:
                _log(
                    f"[video] frame {figures.frames}: candidates/frame {figures.candidates / figures.frames:.1f}, "
                    f"switches {figures.counter.switches}"
                )
    finally:
        cap.release()
    if figures is None or figures.frames == 0:
        raise ValueError(f"no frames could be read from '{path}'")
    out = {"video": str(path), "fps_video": fps, "pan_speed_deg": pan_speed_deg, "estimate_motion": estimate_motion}
    if window is not None and motion is not None:
        out["motion_error_deg"] = {"mean": float(np.mean(motion_errors)), "max": float(np.max(motion_errors))}
    if window is not None:
        out.update(
            pan_window_speed_deg=pan_window_speed_deg,
            window=[window.camera.width, window.camera.height],
            window_pan_amplitude_deg=window.amplitude_deg,
        )
    out.update(figures.figures(fps))
    return out
