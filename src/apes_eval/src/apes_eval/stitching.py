"""An equirectangular mosaic of the field the head has explored (the thesis's stitched coverage, Fig. 3.10b).

Columns are pan (positive to the left, so the largest pan is column 0, as a person looking out sees it) and rows
are tilt (up at the top), deg_per_px each. Pixel centres sit at integer coordinates (OpenCV convention, as in
apes_common.geometry). Frames are placed by inverse mapping: every mosaic pixel the frame can see asks
geometry.directions_to_pixels where it falls in the frame, and cv2.remap samples it there.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import cv2
import numpy as np

from apes_common.files import write_atomic
from apes_common.geometry import (
    PinholeCamera,
    angular_distance,
    direction_to_vector,
    directions_to_pixels,
    pixels_to_directions,
    vector_to_direction,
    wrap_angle,
)

_BORDER_SAMPLES = 33  # points per frame edge used to bound a frame's footprint in the mosaic
DEG_PER_PX = 0.25  # the panoramas' resolution (the demo mission's deg_per_px, the reports, the exploration figure)


class EquirectMosaic:
    """An RGB uint8 equirectangular mosaic over pan_range_deg x tilt_range_deg (directions relative to the base)."""

    def __init__(
        self,
        pan_range_deg: tuple[float, float] = (-120.0, 120.0),
        tilt_range_deg: tuple[float, float] = (-60.0, 60.0),
        deg_per_px: float = DEG_PER_PX,
        background=(0, 0, 0),
    ):
        values = (*pan_range_deg, *tilt_range_deg, deg_per_px)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"mosaic ranges must be finite, got pan {pan_range_deg}, tilt {tilt_range_deg}")
        pan_lo, pan_hi = map(float, pan_range_deg)
        tilt_lo, tilt_hi = map(float, tilt_range_deg)
        if not (pan_lo < pan_hi and pan_hi - pan_lo <= 360.0):
            raise ValueError(f"pan_range_deg must be increasing and span at most 360 deg, got {pan_range_deg}")
        if not (-90.0 <= tilt_lo < tilt_hi <= 90.0):
            raise ValueError(f"tilt_range_deg must be increasing within [-90, 90], got {tilt_range_deg}")
        if deg_per_px <= 0:
            raise ValueError(f"deg_per_px must be > 0, got {deg_per_px}")
        self.pan_range_deg = (pan_lo, pan_hi)
        self.tilt_range_deg = (tilt_lo, tilt_hi)
        self.deg_per_px = float(deg_per_px)
        self.width = max(1, round((pan_hi - pan_lo) / deg_per_px))
        self.height = max(1, round((tilt_hi - tilt_lo) / deg_per_px))
        # Direction of every column and row centre.
        self._pans = np.radians(pan_hi - (np.arange(self.width) + 0.5) * deg_per_px)
        self._tilts = np.radians(tilt_hi - (np.arange(self.height) + 0.5) * deg_per_px)
        self._pan_mid = math.radians((pan_lo + pan_hi) / 2.0)
        self._image = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._image[:] = np.asarray(background, dtype=np.uint8)
        self._count = np.zeros((self.height, self.width), dtype=np.uint16)

    # -- coordinates --------------------------------------------------------------------------------------------

    def direction_to_mosaic_px(self, pan, tilt):
        """Mosaic pixel coordinates (x, y) of directions in radians (floats; pan wrapped around the mosaic's
        centre, so a full-circle mosaic places every pan; outside the ranges they fall outside the image)."""
        pan = self._pan_mid + wrap_angle(np.asarray(pan, dtype=float) - self._pan_mid)
        x = (self.pan_range_deg[1] - np.degrees(pan)) / self.deg_per_px - 0.5
        y = (self.tilt_range_deg[1] - np.degrees(np.asarray(tilt, dtype=float))) / self.deg_per_px - 0.5
        return (float(x), float(y)) if np.ndim(x) == 0 else (x, y)

    def mosaic_px_to_direction(self, x, y):
        """(pan, tilt) in radians of mosaic pixel coordinates (the inverse of direction_to_mosaic_px)."""
        pan = np.radians(self.pan_range_deg[1] - (np.asarray(x, dtype=float) + 0.5) * self.deg_per_px)
        tilt = np.radians(self.tilt_range_deg[1] - (np.asarray(y, dtype=float) + 0.5) * self.deg_per_px)
        return (float(pan), float(tilt)) if np.ndim(pan) == 0 else (pan, tilt)

    def copy(self) -> EquirectMosaic:
        """An independent copy (image and coverage), e.g. to draw on."""
        out = copy.copy(self)
        out._image = self._image.copy()
        out._count = self._count.copy()
        return out

    # -- content ------------------------------------------------------------------------------------------------

    @property
    def image(self) -> np.ndarray:
        """The mosaic, (height, width, 3) uint8 in the channel order of the frames added (read-only view)."""
        view = self._image.view()
        view.flags.writeable = False
        return view

    @property
    def coverage(self) -> np.ndarray:
        """(height, width) bool: pixels some frame has covered."""
        return self._count > 0

    def _footprint(self, camera: PinholeCamera, pan: float, tilt: float) -> tuple[slice, slice] | None:
        """Rows and columns of the mosaic a frame can reach (a bounding window, so remap works on a part only)."""
        # Pan and tilt have no extremes inside a frame that holds no pole: its border bounds it.
        left, right, top, bottom = -0.5, camera.width - 0.5, -0.5, camera.height - 0.5
        t = np.linspace(0.0, 1.0, _BORDER_SAMPLES)
        xs, ys = left + t * (right - left), top + t * (bottom - top)
        u = np.concatenate([xs, np.full_like(t, right), xs, np.full_like(t, left)])
        v = np.concatenate([np.full_like(t, top), ys, np.full_like(t, bottom), ys])
        pans, tilts = pixels_to_directions(camera, u, v, pan, tilt)
        rel = wrap_angle(pans - pan)
        pan_lo, pan_hi = rel.min(), rel.max()
        tilt_lo, tilt_hi = tilts.min(), tilts.max()
        # A frame that holds a pole sees every pan down (or up) to that pole.
        for pole in (-math.pi / 2, math.pi / 2):
            pu, pv, front = directions_to_pixels(camera, 0.0, pole, pan, tilt)
            if front and left <= pu <= right and top <= pv <= bottom:
                pan_lo, pan_hi = -math.pi, math.pi
                tilt_lo, tilt_hi = min(tilt_lo, pole), max(tilt_hi, pole)
        margin = math.radians(2 * self.deg_per_px)
        cols = np.flatnonzero(
            (wrap_angle(self._pans - pan) >= pan_lo - margin) & (wrap_angle(self._pans - pan) <= pan_hi + margin)
        )
        rows = np.flatnonzero((self._tilts >= tilt_lo - margin) & (self._tilts <= tilt_hi + margin))
        if cols.size == 0 or rows.size == 0:
            return None
        return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)

    def add(self, rgb: np.ndarray, camera: PinholeCamera, pan: float, tilt: float, blend: bool = False) -> None:
        """Reproject a frame taken at head angles (pan, tilt) radians into the mosaic.

        blend=False: the frame overwrites what it covers; blend=True: each pixel becomes the mean of all the
        frames that covered it.
        """
        rgb = np.asarray(rgb)
        if rgb.shape != (camera.height, camera.width, 3) or rgb.dtype != np.uint8:
            raise ValueError(
                f"expected a ({camera.height}, {camera.width}, 3) uint8 frame, got {rgb.shape} {rgb.dtype}"
            )
        window = self._footprint(camera, pan, tilt)
        if window is None:
            return
        rows, cols = window
        grid_pan, grid_tilt = np.meshgrid(self._pans[cols], self._tilts[rows])
        u, v, front = directions_to_pixels(camera, grid_pan, grid_tilt, pan, tilt)
        inside = front & (u >= -0.5) & (u <= camera.width - 0.5) & (v >= -0.5) & (v <= camera.height - 0.5)
        if not inside.any():
            return
        map_x = np.where(inside, u, -1.0).astype(np.float32)
        map_y = np.where(inside, v, -1.0).astype(np.float32)
        sampled = cv2.remap(rgb, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        target = self._image[rows, cols]
        count = self._count[rows, cols]
        if blend:
            n = count[inside].astype(np.float32)[:, None]
            mean = (target[inside].astype(np.float32) * n + sampled[inside]) / (n + 1.0)
            target[inside] = np.clip(mean + 0.5, 0, 255).astype(np.uint8)
        else:
            target[inside] = sampled[inside]
        count[inside] = np.minimum(count[inside].astype(np.int64) + 1, np.iinfo(np.uint16).max)

    def draw_path(self, directions, colour, thickness: int = 2, mark_radius: int = 0) -> None:
        """Draw a scanpath: great-circle arcs between consecutive (pan, tilt) directions in radians, sampled
        every mosaic pixel, in colour (a 3-tuple in the mosaic's channel order); mark_radius > 0 also circles each
        fixation."""
        dirs = np.asarray(directions, dtype=float).reshape(-1, 2)
        if thickness < 1:
            raise ValueError(f"thickness must be >= 1, got {thickness}")
        colour = tuple(int(c) for c in colour)
        points = [dirs[:1]]
        for (p0, t0), (p1, t1) in zip(dirs[:-1], dirs[1:], strict=True):
            angle = float(angular_distance(p0, t0, p1, t1))
            n = max(2, math.ceil(math.degrees(angle) / self.deg_per_px) + 1)
            s = np.linspace(0.0, 1.0, n)[1:, None]
            a, b = direction_to_vector(p0, t0), direction_to_vector(p1, t1)
            if angle < 1e-9:
                vecs = np.repeat(a[None], len(s), axis=0)
            else:  # spherical linear interpolation: the arc, not the straight line in pan/tilt
                vecs = (np.sin((1 - s) * angle) * a + np.sin(s * angle) * b) / math.sin(angle)
            points.append(np.stack(vector_to_direction(vecs), axis=-1))
        samples = np.concatenate(points)
        x, y = self.direction_to_mosaic_px(samples[:, 0], samples[:, 1])
        xy = np.stack([np.atleast_1d(x), np.atleast_1d(y)], axis=-1)
        # A path that wraps round a full-circle mosaic jumps across it: break the polyline there.
        breaks = np.flatnonzero(np.abs(np.diff(xy[:, 0])) > self.width / 2) + 1
        shift = 4  # sub-pixel precision for cv2 drawing
        for piece in np.split(xy, breaks):
            pts = np.round(piece * (1 << shift)).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(self._image, [pts], False, colour, thickness, cv2.LINE_AA, shift)
        if mark_radius > 0:
            fx, fy = self.direction_to_mosaic_px(dirs[:, 0], dirs[:, 1])
            for cx, cy in zip(np.atleast_1d(fx), np.atleast_1d(fy), strict=True):
                centre = (int(round(cx * (1 << shift))), int(round(cy * (1 << shift))))
                cv2.circle(self._image, centre, mark_radius << shift, colour, thickness, cv2.LINE_AA, shift)

    def save(self, path: str | Path) -> Path:
        """Write the mosaic to an image file (format from the suffix), atomically; returns the path."""
        return save_rgb(path, self._image)


def save_rgb(path: str | Path, rgb: np.ndarray) -> Path:
    """Write an RGB uint8 image to a file (format from the suffix), atomically; returns the path."""
    path = Path(path)
    try:
        ok, data = cv2.imencode(path.suffix or ".png", cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
    except cv2.error:
        ok = False
    if not ok:
        raise ValueError(f"cannot encode an image as {path.suffix!r}")
    return write_atomic(path, data.tobytes())


def scanpath_figure(mosaic: EquirectMosaic, scanpath, shortest_order) -> np.ndarray:
    """An RGB copy of the mosaic with the shortest open path through the fixations in red and the scanpath in blue
    over it (thesis Fig. 2.6), both along great circles; the start as a white ring, then fixations numbered from 0.

    scanpath: (n, 2) directions in radians, the start first; shortest_order: the visiting order of the shortest path.
    """
    scan = np.asarray(scanpath, dtype=float).reshape(-1, 2)
    figure = mosaic.copy()  # draw on a copy; the mosaic stays clean
    thick = max(1, figure.width // 500)
    if len(scan) > 1:
        figure.draw_path(scan[list(shortest_order)], (255, 0, 0), thick)
        figure.draw_path(scan, (0, 0, 255), thick, mark_radius=thick + 1)
    img = figure._image
    for k, (pan, tilt) in enumerate(scan):
        x, y = (int(round(float(c))) for c in figure.direction_to_mosaic_px(pan, tilt))
        if k == 0:
            cv2.circle(img, (x, y), 4 * thick + 2, (255, 255, 255), thick, cv2.LINE_AA)
        else:
            cv2.putText(
                img, str(k - 1), (x + 4, y - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.35 * thick, (255, 255, 0), 1, cv2.LINE_AA
            )
    return img
