"""Discovery in a simulated scene, scored against its ground truth (apes_eval.discovery_scoring).

The scene runs use a fixed serpentine head sweep (serpentine_path): rows at tilt +30, 0 and -30 deg sweeping pan
between +90 and -90 deg, joined by vertical moves, at 2 deg per frame (20 deg/s at 10 Hz); 300 frames cover it once.
Run: `./apes eval discovery --scene lab [--frames N] [--thesis]`: progress on stderr, the JSON figures as the last
stdout line; --thesis runs the literal thesis method (one 640x480 segmentation, no additions) for comparison.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence

import numpy as np

from apes_eval.discovery_scoring import (
    FrameScore,
    PrecisionBreakdown,
    TrackPurity,
    dominant_objects,
    score_result,
    summarise,
)
from apes_eval.discovery_stability import VideoFigures
from apes_sim.depth_sensor import with_projector_shadows
from apes_sim.scene import load_scene
from apes_sim.synthetic import SyntheticWorld
from attentive_robot.discovery.pipeline import DiscoveryParams, DiscoveryPipeline


def serpentine_path(
    frames: int,
    step_deg: float = 2.0,
    pan_deg: tuple[float, float] = (-90.0, 90.0),
    tilt_rows_deg: Sequence[float] = (30.0, 0.0, -30.0),
) -> np.ndarray:
    """(frames, 2) head angles (pan, tilt) in rad along a serpentine over the field, step_deg per frame.

    Rows sweep pan from left to right and back at the given tilts, joined by vertical moves; a run longer than the
    path goes back along it (ping-pong), so the head speed is constant and the motion smooth.
    """
    if frames < 1 or step_deg <= 0:
        raise ValueError("frames and step_deg must be positive")
    lo, hi = pan_deg
    corners = []
    for r, t in enumerate(tilt_rows_deg):
        a, b = (hi, lo) if r % 2 == 0 else (lo, hi)
        corners += [(a, t), (b, t)]
    pts = np.array(corners, float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    s = np.arange(frames) * step_deg
    s = np.abs((s + total) % (2 * total) - total)  # ping-pong along the path
    pan = np.interp(s, cum, pts[:, 0])
    tilt = np.interp(s, cum, pts[:, 1])
    return np.radians(np.stack([pan, tilt], axis=1))


def _log(msg: str) -> None:
    logging.getLogger(__name__).info(msg)


def open_world(scene: str):
    """A world with SimWorld's interface: 'synthetic' or an apes_sim scene name/path."""
    if scene == "synthetic":
        return SyntheticWorld(), "synthetic"

    from apes_sim.world import SimWorld  # here: pybullet loads (and prints its banner) only for a scene

    sc = load_scene(scene)
    return SimWorld(sc), str(getattr(sc, "name", scene))


def eval_scene(
    scene,
    frames: int = 300,
    params: DiscoveryParams | None = None,
    base_point: int = 0,
    step_deg: float = 2.0,
    progress: bool = False,
    world=None,
    depth_shadows: bool = False,
) -> dict:
    """Run the look-around sweep in a simulated scene and score coherent candidates per frame.

    scene: an apes_sim scene name or path, 'synthetic', or (with world=...) just a name for the report.
    depth_shadows: give discovery the range images with the projector shadows of the robot's depth camera
    (apes_sim.depth_sensor), as on the robot, instead of the simulator's exact ones.
    Returns {"recall", "precision", "candidates_per_frame", "frames", "scene", ...}.
    """
    own = world is None
    name = str(scene)
    if own:
        world, name = open_world(scene)
    try:
        if hasattr(world, "set_base_point"):
            world.set_base_point(base_point)
        path = serpentine_path(frames, step_deg)
        pipeline = None
        scores: list[FrameScore] = []
        ms: list[float] = []
        stability: VideoFigures | None = None
        purity = TrackPurity()
        breakdown = PrecisionBreakdown()
        t_start = time.perf_counter()
        for i, (pan, tilt) in enumerate(path):
            fr = world.render(float(pan), float(tilt))
            if pipeline is None:
                pipeline = DiscoveryPipeline(params, fr.camera)
                stability = VideoFigures(pipeline.params.track_window)
            depth = getattr(fr, "depth", None)
            if depth_shadows and depth is not None:
                depth = with_projector_shadows(depth, fr.camera.fx)
            res = pipeline.process(fr.rgb, fr.pan, fr.tilt, stamp=i * 0.1, depth=depth)
            ms.append(res.timings["total"])
            scores.append(score_result(res, fr.instance))
            purity.update(dominant_objects(res, fr.instance, scores[-1]))
            breakdown.update(res, scores[-1])
            stability.update(res)
            if progress and (i + 1) % 25 == 0:
                s = summarise(scores)
                _log(
                    f"[{name}] frame {i + 1}/{frames}: recall {s['recall']:.3f} precision {s['precision']:.3f} "
                    f"candidates/frame {s['candidates_per_frame']:.1f} ({time.perf_counter() - t_start:.0f} s)"
                )
    finally:
        if own:
            world.close()
    out = summarise(scores)
    out.update({"scene": name, "step_deg": step_deg, "pipeline_ms": float(np.mean(ms)) if ms else 0.0})
    out["track_purity"] = purity.purity
    out["precision_breakdown"] = breakdown.figures()
    if depth_shadows:
        out["depth_shadows"] = True
    if stability is not None:  # the video figures of the sweep, at the sim camera's 10 Hz
        fig = stability.figures(10.0)
        out.update({k: fig[k] for k in ("id_switches_per_minute", "mean_lifespan", "candidate_ids")})
    return out
