"""The stability figures of discovery on a frame sequence without ground truth (VideoFigures), for a video, a
recorded mission's camera images and the simulated sweep:
- mean_lifespan: mean over candidate ids of the largest lifespan (frames observed) each reached;
- id_switches_per_minute: an id switch is a candidate id reported for the first time at the place of a candidate
  that stopped being reported within the last track_window frames and has not come back (their masks overlap by
  at least half of the smaller, the lost one's moved to where its directions lie in the new image when the head
  turned in between; same segmentation level; each lost id replaced once), per minute of video (frames / fps);
- candidates_per_frame: mean number of candidates per frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apes_common.geometry import directions_to_pixels, pixels_to_directions
from attentive_robot.discovery.pipeline import FrameResult, touches_border


def _overlap(a: np.ndarray, b: np.ndarray) -> float:
    inter = np.count_nonzero(a & b)
    return inter / max(1, min(np.count_nonzero(a), np.count_nonzero(b)))


class VideoFigures:
    """The stability figures of a frame sequence without ground truth (module docstring), accumulated per frame, with
    a breakdown of where the candidates come from: per segmentation level, per size (fraction of the image), touching
    the image border or not, and the quantiles of the ids' largest lifespans."""

    SIZE_BINS = (0.01, 0.02, 0.05, 0.2)  # upper edges of the size classes; the last class is open

    def __init__(self, track_window: int):
        self.counter = SwitchCounter(track_window)
        self.frames = 0
        self.candidates = 0
        self.best_life: dict[int, int] = {}
        self.ms: list[float] = []
        self.per_level: dict[int, int] = {}
        self.per_size = [0] * (len(self.SIZE_BINS) + 1)
        self.at_border = 0

    def update(self, res: FrameResult) -> None:
        self.ms.append(res.timings["total"])
        self.frames += 1
        self.candidates += len(res.candidates)
        borders = [touches_border(lv.graph.labels, lv.graph.n) for lv in res.levels]
        for c in res.candidates:
            self.best_life[c.id] = max(self.best_life.get(c.id, 0), c.lifespan)
            self.per_level[c.level] = self.per_level.get(c.level, 0) + 1
            frac = c.area_px / float(c.graph.input_shape[0] * c.graph.input_shape[1])
            self.per_size[int(np.searchsorted(self.SIZE_BINS, frac, side="right"))] += 1
            self.at_border += int(borders[c.level][c.label])
        self.counter.update(res)

    def figures(self, fps: float) -> dict:
        if self.frames == 0:
            raise ValueError("no frames")
        minutes = self.frames / fps / 60.0
        n = float(self.frames)
        edges = (0.0, *self.SIZE_BINS)
        lives = np.array(list(self.best_life.values()), float)
        return {
            "frames": self.frames,
            "mean_lifespan": float(lives.mean()) if lives.size else 0.0,
            "id_switches": self.counter.switches,
            "id_switches_per_minute": self.counter.switches / minutes,
            "candidates_per_frame": self.candidates / n,
            "candidate_ids": len(self.best_life),
            "pipeline_ms": float(np.mean(self.ms)),
            "breakdown": {
                "per_level": {str(k): v / n for k, v in sorted(self.per_level.items())},
                "per_size": {
                    (f">={lo:g}" if i == len(edges) - 1 else f"{lo:g}-{edges[i + 1]:g}"): v / n
                    for i, (lo, v) in enumerate(zip(edges, self.per_size, strict=True))
                },
                "at_border": self.at_border / n,
                "lifespan_quantiles": {
                    q: float(np.percentile(lives, int(q[1:]))) if lives.size else 0.0 for q in ("p10", "p50", "p90")
                },
            },
        }


@dataclass
class _Seen:
    """A reported candidate's last mask (working resolution) and where the head looked then."""

    level: int
    mask: np.ndarray
    head: tuple[float, float]
    grid: object  # attentive_robot.discovery.rag.PixelGrid of its level
    frame: int = -1  # the frame it was lost in (lost candidates)


def warp_mask(seen: _Seen, head: tuple[float, float], grid) -> np.ndarray:
    """A mask seen at another head direction, moved to where its pixels' directions lie in an image taken at `head`
    through `grid` (same working resolution): pixels out of that view drop out. Unchanged when the head did not move.
    """
    if seen.head == head and seen.grid is grid:
        return seen.mask
    ys, xs = np.nonzero(seen.mask)
    cam_old, cam_new = seen.grid.camera, grid.camera
    pan, tilt = pixels_to_directions(cam_old, seen.grid.centre_x[xs], seen.grid.centre_y[ys], *seen.head)
    u, v, in_front = directions_to_pixels(cam_new, pan, tilt, *head)
    ok = in_front & (u > -0.5) & (u < cam_new.width - 0.5) & (v > -0.5) & (v < cam_new.height - 0.5)
    # Input pixel X belongs to working pixel floor(X * w / W) (the masks' convention, rag.py).
    cols = (np.round(u[ok]).astype(np.int64) * grid.width) // cam_new.width
    rows = (np.round(v[ok]).astype(np.int64) * grid.height) // cam_new.height
    out = np.zeros((grid.height, grid.width), bool)
    out[np.clip(rows, 0, grid.height - 1), np.clip(cols, 0, grid.width - 1)] = True
    return out


class SwitchCounter:
    """Counts candidate id switches: a candidate id reported for the first time whose mask overlaps, by at least half
    of the smaller mask, the last mask of a candidate of the same level that stopped being reported within the last
    `window` frames and has not come back. Each lost id is replaced at most once. Memory: the lost candidates of the
    last `window` frames only.

    Masks are compared in the world: when the head turned between the two frames, the lost candidate's mask is moved
    to where its directions lie in the new image (`warp_mask`), so a new candidate where the image shows something
    else after a head movement is no switch, and one where the lost candidate's surface now lies is one. With a
    still head this is the plain image overlap.
    """

    def __init__(self, window: int):
        self.window = window
        self.frame = -1
        self.switches = 0
        self._reported: set[int] = set()  # ever reported (candidate ids never repeat once dropped from here)
        self._last: dict[int, _Seen] = {}  # id -> its mask of the last frame
        self._lost: dict[int, _Seen] = {}  # id -> its last mask, with the frame it was lost in

    def update(self, result: FrameResult) -> int:
        self.frame += 1
        head = (result.head_pan, result.head_tilt)
        now = {c.id: c for c in result.candidates}
        for cid, seen in self._last.items():
            if cid not in now:
                seen.frame = self.frame
                self._lost[cid] = seen
        new = 0
        for cid, c in now.items():
            self._lost.pop(cid, None)  # back within the window: no switch
            if cid in self._reported:
                continue
            self._reported.add(cid)
            mask = c.graph.labels == c.label
            for lid, old in list(self._lost.items()):
                if old.level == c.level and _overlap(warp_mask(old, head, c.graph.grid), mask) >= 0.5:
                    del self._lost[lid]
                    new += 1
                    break
        self._last = {cid: _Seen(c.level, c.graph.labels == c.label, head, c.graph.grid) for cid, c in now.items()}
        self._lost = {k: v for k, v in self._lost.items() if self.frame - v.frame < self.window}
        self.switches += new
        return new
