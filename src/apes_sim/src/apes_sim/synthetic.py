"""A synthetic APES world: a room painted on the viewing sphere, rendered through the pinhole camera.

The fast sibling of SimWorld (no pybullet): the same interface (set_base_point, render, objects, close) and the same
ground truth (an instance image per frame, object ids, labels and directions), for tests and benchmarks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from apes_common.geometry import PinholeCamera, pixels_to_directions


@dataclass
class SyntheticObject:
    id: int
    label: str
    direction: tuple[float, float]  # (pan, tilt) rad of its centre


@dataclass
class SyntheticFrame:
    rgb: np.ndarray
    instance: np.ndarray
    camera: PinholeCamera
    pan: float
    tilt: float


class SyntheticWorld:
    """A room painted on the viewing sphere (an equirectangular panorama), rendered through the pinhole camera.

    Same interface as apes_sim's SimWorld (render, objects, close) for tests and benchmarks without pybullet. The
    camera rotates about its optical centre, so the panorama is exact for a pan-tilt head. Floor (parquet planks),
    ceiling and four walls with shading, and shaded, textured objects of random colours, sizes and shapes; each
    region has a GT instance id. `hidden` ids are rendered as the background behind them.
    """

    def __init__(
        self,
        camera: PinholeCamera | None = None,
        n_objects: int = 14,
        seed: int = 0,
        resolution_deg: float = 0.1,
        pan_limit_deg: float = 130.0,
        tilt_limit_deg: float = 75.0,
        noise: float = 2.0,
        objects: Sequence[tuple[float, float, float, tuple[int, int, int], str]] | None = None,
    ):
        self.camera = camera or PinholeCamera.xtion()
        self.res = math.radians(resolution_deg)
        self.pan_limit = math.radians(pan_limit_deg)
        self.tilt_limit = math.radians(tilt_limit_deg)
        self.noise = float(noise)
        self.hidden: set[int] = set()
        self._rng = np.random.default_rng(seed)
        w = int(round(2 * self.pan_limit / self.res))
        h = int(round(2 * self.tilt_limit / self.res))
        self._pano_shape = (h, w)
        self._objects: list[SyntheticObject] = []
        self._bg_rgb, self._bg_inst = self._paint_room(h, w)
        self._rgb = self._bg_rgb.copy()
        self._inst = self._bg_inst.copy()
        if objects is None:
            objects = self._random_objects(n_objects)
        for pan_deg, tilt_deg, size_deg, colour, shape in objects:
            self._paint_object(pan_deg, tilt_deg, size_deg, colour, shape)
        self._frame = 0

    # panorama coordinates: x grows with decreasing pan (pan is positive to the left), y with decreasing tilt
    def _to_px(self, pan, tilt):
        return (self.pan_limit - np.asarray(pan)) / self.res, (self.tilt_limit - np.asarray(tilt)) / self.res

    def _paint_room(self, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
        rng = self._rng
        pan = self.pan_limit - (np.arange(w) + 0.5) * self.res
        tilt = self.tilt_limit - (np.arange(h) + 0.5) * self.res
        rgb = np.zeros((h, w, 3), np.float32)
        inst = np.zeros((h, w), np.int32)
        # Walls meet at these pans; the floor and ceiling edges bow like a room's would seen from inside.
        corners = np.radians([-135.0, -70.0, 20.0, 95.0, 180.0])
        wall_cols = [(170, 160, 140), (150, 170, 185), (185, 175, 150), (160, 150, 170)]
        floor_edge = -np.radians(18.0) - np.radians(6.0) * np.abs(np.sin(pan * 2.0))
        ceil_edge = np.radians(38.0) + np.radians(6.0) * np.abs(np.sin(pan * 2.0))
        tilt_g = tilt[:, None]
        for k, col in enumerate(wall_cols):
            sel = (pan[None, :] >= corners[k]) & (pan[None, :] < corners[k + 1])
            shade = 0.85 + 0.15 * np.cos(pan[None, :] - 0.5 * (corners[k] + corners[k + 1])) - 0.1 * tilt_g
            m = np.broadcast_to(sel, (h, w)) & (tilt_g > floor_edge[None, :]) & (tilt_g < ceil_edge[None, :])
            rgb[m] = np.array(col, np.float32)[None, :] * np.broadcast_to(shade, (h, w))[m][:, None]
            inst[m] = 2 + k
        floor = tilt_g <= floor_edge[None, :]
        plank = (np.floor((pan[None, :] * 4.0) + np.floor(tilt_g * 12.0) * 0.37) % 3).astype(np.float32)
        floor_rgb = np.stack([120 + 8 * plank, 85 + 6 * plank, 55 + 4 * plank], axis=-1)
        rgb[floor] = np.broadcast_to(floor_rgb, (h, w, 3))[floor]
        inst[floor] = 0
        ceil = tilt_g >= ceil_edge[None, :]
        rgb[ceil] = (225, 225, 220)
        inst[ceil] = 1
        rgb += rng.normal(0.0, 3.0, rgb.shape).astype(np.float32)
        for i, label in enumerate(["floor", "ceiling", "wall", "wall", "wall", "wall"]):
            where = np.argwhere(inst == i)
            yc, xc = where.mean(axis=0) if where.size else (h / 2, w / 2)
            self._objects.append(
                SyntheticObject(
                    i,
                    label,
                    (float(self.pan_limit - (xc + 0.5) * self.res), float(self.tilt_limit - (yc + 0.5) * self.res)),
                )
            )
        return rgb, inst

    def _random_objects(self, n: int):
        rng = self._rng
        out = []
        placed: list[tuple[float, float, float]] = []
        shapes = ["rect", "ellipse", "box"]
        tries = 0
        while len(out) < n and tries < 2000:
            tries += 1
            pan = rng.uniform(-110.0, 110.0)
            tilt = rng.uniform(-40.0, 30.0)
            size = rng.uniform(7.0, 18.0)
            if any(math.hypot(pan - p, tilt - t) < 0.6 * (size + s) for p, t, s in placed):
                continue
            placed.append((pan, tilt, size))
            colour = tuple(int(c) for c in rng.integers(20, 235, 3))
            out.append((pan, tilt, size, colour, shapes[len(out) % 3]))
        return out

    def _paint_object(self, pan_deg, tilt_deg, size_deg, colour, shape) -> None:
        oid = len(self._objects)
        h, w = self._pano_shape
        x, y = self._to_px(math.radians(pan_deg), math.radians(tilt_deg))
        r = math.radians(size_deg) / 2.0 / self.res
        mask = np.zeros((h, w), np.uint8)
        if shape == "ellipse":
            cv2.ellipse(mask, (int(x), int(y)), (int(r), int(r * 0.7)), 0.0, 0.0, 360.0, 1, -1)
        elif shape == "box":
            cv2.rectangle(mask, (int(x - r * 0.6), int(y - r)), (int(x + r * 0.6), int(y + r)), 1, -1)
        else:
            cv2.rectangle(mask, (int(x - r), int(y - r * 0.6)), (int(x + r), int(y + r * 0.6)), 1, -1)
        m = mask.astype(bool)
        yy, xx = np.nonzero(m)
        # A gentle light gradient across the object plus fine texture: real objects are not flat colour.
        shade = 1.05 - 0.13 * (yy - yy.min()) / max(1, yy.max() - yy.min())
        col = np.array(colour, np.float32)[None, :] * shade[:, None]
        col += self._rng.normal(0.0, 4.0, col.shape).astype(np.float32)
        self._rgb[m] = col
        self._inst[m] = oid
        label = {"rect": "picture", "ellipse": "lamp", "box": "cabinet"}.get(shape, shape)
        self._objects.append(SyntheticObject(oid, label, (math.radians(pan_deg), math.radians(tilt_deg))))

    def objects(self) -> list[SyntheticObject]:
        return list(self._objects)

    def set_base_point(self, i: int) -> None:
        if i != 0:
            raise ValueError("the synthetic world has one base point")

    def render(self, pan: float, tilt: float) -> SyntheticFrame:
        cam = self.camera
        uu, vv = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
        p, t = pixels_to_directions(cam, uu, vv, pan, tilt)
        mx, my = self._to_px(p, t)
        mx, my = (mx - 0.5).astype(np.float32), (my - 0.5).astype(np.float32)
        rgb = cv2.remap(self._rgb, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        ix = np.clip(np.rint(mx).astype(np.int64), 0, self._pano_shape[1] - 1)
        iy = np.clip(np.rint(my).astype(np.int64), 0, self._pano_shape[0] - 1)
        inst = self._inst[iy, ix]
        if self.hidden:
            hide = np.isin(inst, list(self.hidden))
            if hide.any():
                bg = cv2.remap(self._bg_rgb, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                rgb[hide] = bg[hide]
                inst = np.where(hide, self._bg_inst[iy, ix], inst)
        if self.noise > 0:
            rng = np.random.default_rng(self._frame)
            rgb = rgb + rng.normal(0.0, self.noise, rgb.shape).astype(np.float32)
        self._frame += 1
        rgb8 = np.clip(rgb, 0, 255).astype(np.uint8)
        return SyntheticFrame(rgb8, inst.astype(np.int32), cam, float(pan), float(tilt))

    def close(self) -> None:
        pass
