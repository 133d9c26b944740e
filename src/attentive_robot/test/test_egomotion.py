"""Head angles from image motion: rotations recovered through the camera model, still views left still."""

import math

import cv2
import numpy as np
import pytest

from apes_common.geometry import PinholeCamera, directions_to_pixels, pixels_to_directions
from attentive_robot.discovery.egomotion import ImageMotionHead

DEG = math.pi / 180.0
FRAME = PinholeCamera.from_fov(384, 288, 58.0, 2 * math.degrees(math.atan(math.tan(29 * DEG) * 288 / 384)))
# The view: 5/6 of the frame with its focal length, so a view turned by a few degrees stays inside the frame.
VIEW = PinholeCamera(320, 240, FRAME.fx, FRAME.fy, 160.0, 120.0)


def _texture(seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    noise = rng.integers(0, 256, (FRAME.height // 4, FRAME.width // 4, 3), dtype=np.uint8)
    return cv2.resize(noise, (FRAME.width, FRAME.height), interpolation=cv2.INTER_CUBIC)


def _view(frame_rgb: np.ndarray, pan: float, tilt: float) -> np.ndarray:
    """The view of a head turned by (pan, tilt) from the frame's, the frame warped by that rotation's homography."""
    corners = np.array([[0, 0], [VIEW.width, 0], [VIEW.width, VIEW.height], [0, VIEW.height]], float)
    p, t = pixels_to_directions(VIEW, corners[:, 0], corners[:, 1], pan, tilt)
    u, v, _ = directions_to_pixels(FRAME, p, t, 0.0, 0.0)
    h = cv2.getPerspectiveTransform(corners.astype(np.float32), np.stack([u, v], 1).astype(np.float32))
    return cv2.warpPerspective(frame_rgb, h, (VIEW.width, VIEW.height), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)


@pytest.mark.parametrize("axis", ["pan", "tilt"])
def test_a_turning_view_gives_the_turn(axis):
    scene = _texture()
    head = ImageMotionHead(VIEW, 0.0, 0.0)
    truth = [0.0]
    for k in range(1, 9):  # 0.5 deg a frame, then back
        truth.append(truth[-1] + (0.5 if k <= 5 else -0.5) * DEG)
    for angle in truth:
        pan, tilt = (angle, 0.0) if axis == "pan" else (0.0, angle)
        got = head.update(_view(scene, pan, tilt))
        moved, still = (got[0], got[1]) if axis == "pan" else (got[1], got[0])
        # Each step is found within 10 %; the perspective of a rotation only adds up to little over 8 steps.
        assert moved == pytest.approx(angle, abs=0.15 * DEG)
        assert still == pytest.approx(0.0, abs=0.05 * DEG)


def test_a_still_view_stays_still_and_slow_drift_is_not_summed():
    scene = _texture(1)
    head = ImageMotionHead(VIEW, 0.3, -0.1)
    rng = np.random.default_rng(2)
    for _ in range(30):  # sensor noise on a still view
        noisy = np.clip(_view(scene, 0.0, 0.0) + rng.normal(0, 4, (VIEW.height, VIEW.width, 3)), 0, 255)
        assert head.update(noisy.astype(np.uint8)) == (0.3, -0.1)
    # 0.02 deg a frame is below the shift taken as motion each frame, but it adds up against the key frame.
    head = ImageMotionHead(VIEW)
    for k in range(40):
        pan, _ = head.update(_view(scene, k * 0.02 * DEG, 0.0))
    assert pan == pytest.approx(39 * 0.02 * DEG, abs=0.25 * DEG) and pan > 0.3 * DEG


def test_something_moving_in_one_quadrant_is_no_turn():
    scene = _view(_texture(3), 0.0, 0.0)
    patch = _texture(4)[:60, :80]
    head = ImageMotionHead(VIEW)
    for k in range(10):  # a textured thing crossing the top left quadrant, 4 px a frame
        img = scene.copy()
        img[20:80, 4 * k : 4 * k + 80] = patch
        assert head.update(img) == (0.0, 0.0)


def test_bad_input_and_parameters_are_refused():
    head = ImageMotionHead(VIEW)
    with pytest.raises(ValueError, match="uint8"):
        head.update(np.zeros((VIEW.height, VIEW.width, 3), np.float32))
    with pytest.raises(ValueError, match="does not match"):
        head.update(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(ValueError):
        ImageMotionHead(VIEW, work_width=4)
    with pytest.raises(ValueError):
        ImageMotionHead(VIEW, pan=float("nan"))
    with pytest.raises(ValueError):
        ImageMotionHead(VIEW, agree_px=0.0)
