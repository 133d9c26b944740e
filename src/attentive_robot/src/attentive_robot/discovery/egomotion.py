"""Head angles of a camera whose motion nobody reports, estimated from its images.

Discovery places segments on the sphere of viewing directions from the head angles of each frame. On the robot the
joint states give them. A video from a hand-held or otherwise moving camera has none: read with a fixed head, its
static surfaces seem to move, the steadiness rule holds them back and discovery starves (vtest.avi through a window
panning at 5 deg/s, the motion withheld: 4.2 candidates per frame instead of 14.4).

`ImageMotionHead` estimates the rotation between consecutive frames from the image shift and turns it into head
angles through the camera model: the direction that the optical axis looks at now is the one the pixel at
(centre - shift) had in the previous frame. The shift is measured in each quadrant of a downscaled grey image
(cv2.phaseCorrelate with a Hann window) and taken only when at least three quadrants agree: a turning camera moves
the whole image alike, while a person or a car window filling part of a still camera's view moves one or two
quadrants (on carphone_pristine.mp4 and Megamind.avi one global shift made a still camera turn: 180 and 107 id
switches per minute instead of 15 and 32). A frame without agreement, or with weak correlation peaks (a cut, a
blur), is read as no motion. The shift is measured against a key frame, not the previous frame, and the key frame
moves on only when the shift exceeds min_shift_px: the sub-pixel shifts that compression noise and walking people
give a still camera (vtest.avi: median 0.2 px, 99 % under 1 px) would otherwise add up to a slow turn (5 deg in 300
frames). A rotation only: the translation of a moving camera appears as a rotation too, which
keeps a distant background in place.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from apes_common.geometry import PinholeCamera, pixels_to_directions

_MAX_TILT = math.radians(89.0)


class ImageMotionHead:
    """Head angles (rad) of each frame from the image motion since the previous one. Not thread-safe.

    camera: the frames' camera model (its size is the frames' size); pan, tilt: the angles of the first frame;
    work_width: the width the frames are shrunk to before correlating (the shift is scaled back); min_response:
    the weakest correlation peak (cv2.phaseCorrelate's response, 0..1) a quadrant may have to count; agree_px: how
    far (px at work_width) a quadrant's shift may be from the median of the four to agree with it; min_shift_px:
    the smallest shift from the key frame (px at work_width) taken as motion.
    """

    def __init__(
        self,
        camera: PinholeCamera,
        pan: float = 0.0,
        tilt: float = 0.0,
        work_width: int = 320,
        min_response: float = 0.1,
        agree_px: float = 1.0,
        min_shift_px: float = 1.0,
    ):
        if work_width < 16 or not 0.0 <= min_response < 1.0:
            raise ValueError(f"work_width must be >= 16 and min_response in [0, 1), got {work_width}, {min_response}")
        if not (math.isfinite(pan) and math.isfinite(tilt)):
            raise ValueError(f"initial head angles must be finite, got {pan}, {tilt}")
        self.camera = camera
        self.pan, self.tilt = float(pan), float(tilt)
        self.work_width = int(work_width)
        self.min_response = float(min_response)
        if not agree_px > 0:
            raise ValueError(f"agree_px must be > 0, got {agree_px}")
        self.agree_px = float(agree_px)
        if not min_shift_px >= 0:
            raise ValueError(f"min_shift_px must be >= 0, got {min_shift_px}")
        self.min_shift_px = float(min_shift_px)
        self.last_shift: tuple[float, float] = (0.0, 0.0)  # px at the camera's size, from the key frame's view
        self.last_response = 0.0
        self._key: np.ndarray | None = None  # the key frame (grey, work size), seen at (self.pan, self.tilt)
        self._window: np.ndarray | None = None

    def _grey(self, rgb: np.ndarray) -> np.ndarray:
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"expected an (H, W, 3) uint8 RGB image, got {rgb.shape} {rgb.dtype}")
        if (rgb.shape[1], rgb.shape[0]) != (self.camera.width, self.camera.height):
            raise ValueError(
                f"image {rgb.shape[1]}x{rgb.shape[0]} does not match the camera {self.camera.width}x"
                f"{self.camera.height}"
            )
        w = min(self.work_width, rgb.shape[1])
        h = max(16, int(round(rgb.shape[0] * w / rgb.shape[1])))
        small = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        return cv2.cvtColor(small, cv2.COLOR_RGB2GRAY).astype(np.float32)

    def _quadrants(self, grey: np.ndarray) -> list[np.ndarray]:
        h, w = grey.shape
        return [grey[: h // 2, : w // 2], grey[: h // 2, w // 2 :], grey[h // 2 :, : w // 2], grey[h // 2 :, w // 2 :]]

    def shift(self, before: np.ndarray, after: np.ndarray) -> tuple[float, float] | None:
        """The shift (px at work size) of the content from one grey work image to the next, or None (no agreement)."""
        shifts, responses = [], []
        for a, b in zip(self._quadrants(before), self._quadrants(after), strict=True):
            if self._window is None or self._window.shape != a.shape:
                self._window = cv2.createHanningWindow((a.shape[1], a.shape[0]), cv2.CV_32F)
            (dx, dy), response = cv2.phaseCorrelate(a, b, self._window)
            if response >= self.min_response and math.isfinite(dx) and math.isfinite(dy):
                shifts.append((dx, dy))
                responses.append(response)
        self.last_response = float(np.median(responses)) if responses else 0.0
        if len(shifts) < 3:
            return None
        pts = np.array(shifts)
        median = np.median(pts, axis=0)
        agree = np.hypot(*(pts - median).T) <= self.agree_px
        if agree.sum() < 3:
            return None
        dx, dy = pts[agree].mean(axis=0)
        return float(dx), float(dy)

    def update(self, rgb: np.ndarray) -> tuple[float, float]:
        """The head angles of this frame: the key frame's turned by the image motion since it."""
        grey = self._grey(rgb)
        self.last_shift = (0.0, 0.0)
        if self._key is None or self._key.shape != grey.shape:
            self._key = grey
            return self.pan, self.tilt
        shift = self.shift(self._key, grey)
        if shift is None or math.hypot(*shift) < self.min_shift_px:
            return self.pan, self.tilt
        scale = self.camera.width / grey.shape[1]
        dx, dy = shift[0] * scale, shift[1] * scale
        self.last_shift = (dx, dy)
        # Static content moved by (dx, dy): the axis now looks where the pixel at centre - shift looked before.
        pan, tilt = pixels_to_directions(self.camera, self.camera.cx - dx, self.camera.cy - dy, self.pan, self.tilt)
        self.pan = float(pan)
        self.tilt = float(np.clip(tilt, -_MAX_TILT, _MAX_TILT))
        self._key = grey
        return self.pan, self.tilt
