"""Render benchmark: frames per second of the simulated camera on a bundled scene.

`./apes bench sim [--seconds 10] [--scene lab] [--width 640 --height 480] [--shadows]`: progress is logged, the figures
are one JSON object.
The same sweep over the bare room (no objects) runs in the same process as the baseline, so the clutter's cost
is reported as a ratio that holds across machines.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np

from apes_sim.scene import load_scene
from apes_sim.world import SimWorld

TARGET_FPS = 5.0
_BASELINE_SHARE = 0.2  # of the time budget, spent on the bare room


def head_sweep(pan_limits_deg=(-90.0, 90.0), tilt_limits_deg=(-60.0, 60.0)) -> list[tuple[float, float]]:
    """A boustrophedon sweep of head angles (radians) over the reachable field, as exploration would move."""
    pans = np.linspace(max(-80.0, pan_limits_deg[0]), min(80.0, pan_limits_deg[1]), 9)
    tilts = [t for t in (-25.0, 0.0, 25.0) if tilt_limits_deg[0] <= t <= tilt_limits_deg[1]] or [0.0]
    sweep = []
    for i, tilt in enumerate(tilts):
        for pan in pans if i % 2 == 0 else pans[::-1]:
            sweep.append((math.radians(pan), math.radians(tilt)))
    return sweep


def _time_renders(world: SimWorld, camera, sweep, seconds: float) -> list[float]:
    world.render(*sweep[0], camera)  # warm-up: the first frame loads textures into the renderer
    times = []
    start = time.perf_counter()
    while not times or time.perf_counter() - start < seconds:
        t0 = time.perf_counter()
        world.render(*sweep[len(times) % len(sweep)], camera)
        times.append(time.perf_counter() - t0)
    return times


def run_render_bench(
    seconds: float = 10.0,
    scene: str = "lab",
    width: int = 640,
    height: int = 480,
    shadows: bool = False,
    progress: bool = False,
) -> dict:
    """Render `scene` at width x height over a head sweep for about `seconds` (one thread); returns the figures:
    fps, frame-time statistics, scene size, and fps_ratio_vs_room_only against the bare room rendered alike.
    progress: log each stage (INFO)."""
    if not (seconds > 0 and width > 0 and height > 0):
        raise ValueError(f"seconds, width and height must be > 0, got {seconds}, {width} and {height}")
    say = logging.getLogger(__name__).info if progress else (lambda _msg: None)
    loaded = load_scene(scene)
    t0 = time.perf_counter()
    with SimWorld(loaded, shadows=shadows) as world:
        build_s = time.perf_counter() - t0
        camera = world.camera.scaled(width, height)
        sweep = head_sweep(loaded.head.pan_limits_deg, loaded.head.tilt_limits_deg)
        say(f"{loaded.name}: {len(world.objects())} objects, {world.body_count} bodies, built in {build_s:.2f} s")
        times = _time_renders(world, camera, sweep, seconds * (1.0 - _BASELINE_SHARE))
        objects = len(world.objects())
        bodies = world.body_count
    fps = len(times) / sum(times)
    say(f"{loaded.name}: {len(times)} frames {width}x{height}, {fps:.2f} fps")
    with SimWorld(dataclasses.replace(loaded, objects=()), shadows=shadows) as bare:
        base_times = _time_renders(bare, camera, sweep, seconds * _BASELINE_SHARE)
    base_fps = len(base_times) / sum(base_times)
    say(f"bare room: {len(base_times)} frames, {base_fps:.2f} fps")
    ms = np.asarray(times) * 1000.0
    return {
        "bench": "render",
        "scene": loaded.name,
        "renderer": "ER_TINY_RENDERER",
        "shadows": shadows,
        "width": width,
        "height": height,
        "fps": round(fps, 3),
        "frames": len(times),
        "ms_per_frame_mean": round(float(ms.mean()), 2),
        "ms_per_frame_median": round(float(np.median(ms)), 2),
        "ms_per_frame_p90": round(float(np.percentile(ms, 90)), 2),
        "objects": objects,
        "bodies": bodies,
        "build_s": round(build_s, 3),
        "room_only_fps": round(base_fps, 3),
        "fps_ratio_vs_room_only": round(fps / base_fps, 3),
        "target_fps": TARGET_FPS,
        "meets_target": bool(fps >= TARGET_FPS),
    }
