"""Closed-loop evaluation of the visual exploration (DESIGN.md, "Exploration"; thesis Fig. 2.5-2.7), without ROS.

The loop is the robot's, with every piece real except the transport: apes_sim renders the camera at the head's
angles (first base point of the scene), the discovery pipeline runs on every rendered frame, the Explorer picks
each fixation from the candidates of the latest frame, and the head moves there as the head node moves it
(apes_head.gaze: incremental setpoints at the slew rate, the ideal kinematic head, settle detection). Frames come at
the scene's camera rate while the head moves and while it dwells at a fixation, so discovery sees a real video.

One movement, as the exploration node does it: next_fixation from the measured gaze -> LookAt until settled (or
failed: the head stays where it stopped) -> frames during dwell_s -> the first frame stamped at or after
settle + dwell_s gives the candidate set -> record_fixation at the measured direction. The exploration starts when
the first candidates arrive (thesis 2.3), or after start_wait_s without any. As in the node, the explorer gets the
latest frame's candidates (the thesis's O(t)); LoopParams.candidate_memory_s > 0 tries a memory (CandidateMemory).
The explorer's own memory (ExplorerParams.memory_radius_deg, on in CONFIGURED) keeps the sets of its decisions only,
which the node hands it too, so that the loop measures what the node does.
The explorer runs with the node's configuration (CONFIGURED below: config/exploration.yaml), limits and field of
view taken from the scene's head and camera.

Measures (all on the fixations, the start direction excluded except as the scanpath's first point):
- path_ratio: length on S^2 of the scanpath [start, f_0, f_1, ...] / the shortest open path from start through
  the same points (scanpath.path_ratio: exact for few points, LKH beyond).
- objects_found: fraction of the ground-truth objects in the reachable field (centroid direction within the head's
  pan/tilt limits; floor, ceiling and walls are objects and are judged the same way) that have a fixation within
  inhibition_radius (the thesis's epsilon) of their centroid direction. raster_objects_found and
  random_objects_found: the same for a raster scan and uniform random saccades with as many movements.
- raster_ratio: movements the APF needs until 80% of those objects are fixated / movements the raster scan needs
  (a method that never gets there counts max_movements + 1).

Run: `python -m attentive_robot.exploration.evaluation --scene lab [--quick] [--out DIR]`; progress on stderr, the
JSON figures as the last stdout line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from apes_head.gaze import GazeParams, IdealHead, LookAtTracker
from attentive_robot.exploration.apf import Candidates
from attentive_robot.exploration.baselines import movements_until, objects_found, random_saccades, raster_scan
from attentive_robot.exploration.explorer import CandidateMemory, Explorer, ExplorerParams
from attentive_robot.exploration.scanpath import path_length, path_ratio, shortest_open_path
from attentive_robot.geometry import PinholeCamera, angular_distance

FOUND_FRACTION = 0.8  # raster_ratio compares the movements until this fraction of the objects is fixated
# The settings of config/exploration.yaml that differ from ExplorerParams' defaults (a test keeps the two in step).
# Measured on 10 runs (lab base points 0/1 and lounge 0/1/2, each full and --quick), mean [range]:
#   cell 20, nearest (the previous setting): path ratio 1.13 [1.03, 1.22], movements to 80 % 8.2, to finish 16.8
#   cell 40, nearest:                        path ratio 1.18 [1.02, 1.34], movements to 80 % 7.7, to finish 13.6
#   cell 40, tour:                           path ratio 1.12 [1.03, 1.25], movements to 80 % 8.3, to finish 14.2
# (raster scan: 14 movements to 80 % in every run). coverage_cell_deg 40 instead of 5: about one image per cell, so a
# coverage movement reveals a whole cell and a base point needs fewer of them; with "nearest" the last unseen cells
# are left behind for a long jump back (without the last fixation the path ratio averages 1.11, not 1.18).
# coverage_order "tour" (beyond DESIGN.md's nearest) plans the sweep and removes those jumps. The 5-deg cells of the
# library default cost 7-14 movements to 80 %. memory_radius_deg 60 instead of 0 (beyond the thesis,
# ExplorerParams): with cell 20 and nearest, over 12 runs the movements to 80 % of the objects average 8.3 against
# 9.5 (lab bp 1: 5 against 12); 90 pulls the head across the field to objects glimpsed at the start and back again
# (path ratio 1.23).
CONFIGURED = {"coverage_cell_deg": 40.0, "coverage_order": "tour", "memory_radius_deg": 60.0}
_LIMIT_SLACK = 1e-6  # rad: a wall centred exactly on a pan limit is reachable despite rounding


# ---------------------------------------------------------------------------------------------- the closed loop


@dataclass(frozen=True)
class LoopParams:
    """How the closed loop runs. Times in seconds (simulated time), speeds in deg/s.

    dwell_s: frames kept at each fixation before its candidate set is taken (the node's dwell_s): at the camera's
        10 Hz, 0.5 s is the 5 frames discovery needs for coherence. start_wait_s: how long the start view waits for
        the first candidates. control_hz: the head controller's rate. gaze: the head node's LookAt parameters
        (slew rate of the incremental setpoint, tolerance, settle detection, timeout; its limits are replaced by
        the scene's). ideal_speed_deg_s: per-axis speed of the kinematic head (head.yaml's ideal_max_speed_deg_s).
        render_width: render (and discover) at this width with the scene camera's optics (0 = the scene camera).
        candidate_memory_s: the node's parameter of that name (CandidateMemory; 0 = the latest frame only).
    Defaults are the node's (config/exploration.yaml, apes_head/config/head.yaml): the run measures the robot as
    configured.
    """

    dwell_s: float = 0.5
    start_wait_s: float = 3.0
    control_hz: float = 50.0
    gaze: GazeParams = GazeParams()
    ideal_speed_deg_s: float = 180.0
    render_width: int = 0
    start: tuple[float, float] = (0.0, 0.0)  # rad, where the head looks when the base point begins
    candidate_memory_s: float = 0.0


@dataclass
class ExplorationRun:
    """What one closed-loop exploration of a base point produced.

    fixations: (n, 2) rad, the recorded (measured, settled) directions in order; targets: (n, 2) rad, where each
    movement was sent; sources: Explorer.Fixation.source per movement; views: (pan, tilt, rgb) of the start view and
    of the frame each fixation's candidates came from (keep_views=True); objects: reachable GT objects as
    (id, label, (pan, tilt)); look_failures: reasons of the movements that did not settle.
    """

    scene: str
    base_point: int
    start: tuple[float, float]
    fixations: np.ndarray
    targets: np.ndarray
    sources: list[str]
    objects: list[tuple[int, str, tuple[float, float]]]
    explorer_params: ExplorerParams
    camera: PinholeCamera
    frames: int
    candidates_per_frame: float
    sim_time_s: float
    wall_time_s: float
    coverage: float
    look_failures: list[str] = field(default_factory=list)
    views: list[tuple[float, float, np.ndarray]] = field(default_factory=list)

    @property
    def scanpath(self) -> np.ndarray:
        """[start, f_0, f_1, ...] (n + 1, 2) rad: the path the measures are taken on."""
        return np.concatenate([np.asarray(self.start, dtype=float)[None, :], self.fixations.reshape(-1, 2)])


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _candidates(result) -> Candidates:
    # Candidates() rejects a degenerate extent; a one-pixel segment must not stop the run.
    cs = [
        c
        for c in result.candidates
        if math.isfinite(c.pan) and math.isfinite(c.tilt) and c.angular_radius > 0 and c.solid_angle > 0
    ]
    return Candidates(
        np.array([(c.pan, c.tilt) for c in cs], dtype=float).reshape(-1, 2),
        np.array([c.angular_radius for c in cs], dtype=float),
        np.array([c.solid_angle for c in cs], dtype=float),
        np.array([c.id for c in cs], dtype=np.int64),
    )


def reachable_objects(world, pan_limits, tilt_limits) -> list[tuple[int, str, tuple[float, float]]]:
    """The GT objects whose centroid direction lies within the limits (rad, inclusive)."""
    out = []
    for o in world.objects():
        pan, tilt = (float(a) for a in o.direction)
        if (
            pan_limits[0] - _LIMIT_SLACK <= pan <= pan_limits[1] + _LIMIT_SLACK
            and tilt_limits[0] - _LIMIT_SLACK <= tilt <= tilt_limits[1] + _LIMIT_SLACK
        ):
            out.append((int(o.id), str(o.label), (pan, tilt)))
    return out


def explore_world(
    world,
    explorer_params: ExplorerParams,
    discovery_params=None,
    loop: LoopParams | None = None,
    base_point: int = 0,
    keep_views: bool = False,
    progress: bool = False,
    name: str = "",
) -> ExplorationRun:
    """Explore one base point of an open world (SimWorld's interface: set_base_point, render, objects, camera)
    until the Explorer is done. explorer_params' limits should be the head's (the scene's)."""
    from attentive_robot.discovery.pipeline import DiscoveryPipeline  # heavy (cv2 segmentation): load when run

    loop = loop or LoopParams()
    wall0 = time.perf_counter()
    world.set_base_point(base_point)
    camera = world.camera
    if loop.render_width:
        h = int(round(camera.height * loop.render_width / camera.width / 2.0)) * 2
        camera = camera.scaled(loop.render_width, h)
    rate = float(getattr(getattr(getattr(world, "scene", None), "camera", None), "rate_hz", 10.0))
    frame_dt = 1.0 / rate
    control_dt = 1.0 / loop.control_hz
    gaze = replace(
        loop.gaze, pan_limits_deg=explorer_params.pan_limits_deg, tilt_limits_deg=explorer_params.tilt_limits_deg
    )
    explorer = Explorer(explorer_params)
    pipeline = DiscoveryPipeline(discovery_params, camera)
    head = IdealHead(loop.ideal_speed_deg_s, start=loop.start)
    setpoint = loop.start
    state = {"t": 0.0, "next_frame": 0.0, "frames": 0, "cands": 0, "last": None}

    memory = CandidateMemory(loop.candidate_memory_s) if loop.candidate_memory_s > 0 else None

    def candidates_of(res) -> Candidates:
        cands = _candidates(res)
        return cands if memory is None else memory.update(cands, state["t"])

    def frame():
        """Render and discover at the head's current angles; the frame's stamp is the simulated time."""
        fr = world.render(head.pan, head.tilt, camera) if loop.render_width else world.render(head.pan, head.tilt)
        res = pipeline.process(fr.rgb, fr.pan, fr.tilt, stamp=state["t"])
        explorer.update_candidates(candidates_of(res))
        explorer.record_view((fr.pan, fr.tilt))
        state["frames"] += 1
        state["cands"] += len(res.candidates)
        state["next_frame"] += frame_dt
        state["last"] = (fr, res)
        return fr, res

    def tick():
        """One control period: the kinematic head follows the setpoint; frames fall due at the camera rate."""
        state["t"] += control_dt
        measured = head.step(setpoint, control_dt)
        if state["t"] >= state["next_frame"] - 1e-9:
            frame()
        return measured

    views: list[tuple[float, float, np.ndarray]] = []
    # The start view: wait for the first candidates (the exploration starts with their arrival).
    fr, res = frame()
    while not res.candidates and state["t"] < loop.start_wait_s:
        before = state["frames"]
        while state["frames"] == before:
            tick()
        fr, res = state["last"]
    if keep_views:
        views.append((fr.pan, fr.tilt, fr.rgb))

    fixations, targets, sources, failures = [], [], [], []
    while True:
        current = (head.pan, head.tilt)
        target = explorer.next_fixation(current)
        if target is None:
            break
        tracker = LookAtTracker(gaze, target.direction, setpoint, state["t"])
        outcome = None
        while outcome is None:
            measured = tick()
            outcome = tracker.update(state["t"], measured)
            setpoint = tracker.setpoint
        if not outcome.settled:
            failures.append(outcome.reason)
            setpoint = (head.pan, head.tilt)  # as the node does on preempt/failure: hold where the head is
        # Dwell, then take the first frame stamped at or after settle + dwell (the node's "fresh" candidate set).
        ready_at = state["t"] + loop.dwell_s
        while True:
            before = state["frames"]
            tick()
            if state["frames"] > before and state["last"][1].stamp >= ready_at - 1e-9:
                break
        fr, res = state["last"]
        explorer.record_fixation((head.pan, head.tilt))
        fixations.append(explorer.fixations[-1])
        targets.append(target.direction)
        sources.append(target.source)
        if keep_views:
            views.append((fr.pan, fr.tilt, fr.rgb))
        if progress:
            k = len(fixations)
            _log(
                f"[{name}] movement {k}/{explorer_params.max_movements}: ({math.degrees(fixations[-1][0]):6.1f}, "
                f"{math.degrees(fixations[-1][1]):6.1f}) deg via {target.source}, {len(res.candidates)} candidates, "
                f"{state['frames']} frames ({time.perf_counter() - wall0:.0f} s)"
            )

    pl, tl = explorer_params.pan_limits, explorer_params.tilt_limits
    return ExplorationRun(
        scene=name,
        base_point=base_point,
        start=(float(loop.start[0]), float(loop.start[1])),
        fixations=np.array(fixations, dtype=float).reshape(-1, 2),
        targets=np.array(targets, dtype=float).reshape(-1, 2),
        sources=sources,
        objects=reachable_objects(world, pl, tl),
        explorer_params=explorer_params,
        camera=camera,
        frames=state["frames"],
        candidates_per_frame=state["cands"] / max(1, state["frames"]),
        sim_time_s=state["t"],
        wall_time_s=time.perf_counter() - wall0,
        coverage=explorer.coverage.fraction,
        look_failures=failures,
        views=views,
    )


# ----------------------------------------------------------------------------------------------------- scoring


def score_run(run: ExplorationRun, seed: int = 0) -> dict[str, Any]:
    """The measures of the module docstring, and the figures they come from."""
    p = run.explorer_params
    eps = math.radians(p.inhibition_radius_deg)
    n_max = p.max_movements
    fix = run.fixations.reshape(-1, 2)
    n = len(fix)
    obj = np.array([d for _, _, d in run.objects], dtype=float).reshape(-1, 2)
    limits = dict(pan_limits_deg=p.pan_limits_deg, tilt_limits_deg=p.tilt_limits_deg)
    raster = raster_scan(n_max, hfov_deg=p.hfov_deg, vfov_deg=p.vfov_deg, **limits)
    rand = random_saccades(n_max, seed=seed, **limits)

    def until(fx) -> int:
        # movements_until says len + 1 for "never"; a run that stopped early must not look better than one that ran
        # to max_movements: never counts max_movements + 1 for every method.
        m = movements_until(fx, obj, eps, FOUND_FRACTION)
        return n_max + 1 if m > len(fx) else m

    apf_until, raster_until, random_until = until(fix), until(raster), until(rand)
    scan = run.scanpath
    order, shortest = shortest_open_path(scan, start_fixed=True)
    return {
        "scene": run.scene,
        "base_point": run.base_point,
        "movements": n,
        "max_movements": n_max,
        "path_ratio": path_ratio(scan),
        "path_length_deg": math.degrees(path_length(scan)),
        "shortest_path_deg": math.degrees(min(shortest, path_length(scan))),
        "objects": len(obj),
        "objects_found": objects_found(fix, obj, eps),
        "raster_objects_found": objects_found(raster[:n], obj, eps),
        "random_objects_found": objects_found(rand[:n], obj, eps),
        "movements_to_80": apf_until,
        "raster_movements_to_80": raster_until,
        "random_movements_to_80": random_until,
        "raster_ratio": apf_until / raster_until,
        "inhibition_radius_deg": p.inhibition_radius_deg,
        "pan_limits_deg": list(p.pan_limits_deg),
        "tilt_limits_deg": list(p.tilt_limits_deg),
        "missed": sorted({label for _, label, d in run.objects if not _near(d, fix, eps)}),
        "sources": dict(Counter(run.sources)),
        "look_failures": len(run.look_failures),
        "frames": run.frames,
        "candidates_per_frame": run.candidates_per_frame,
        "coverage": run.coverage,
        "sim_time_s": run.sim_time_s,
        "wall_time_s": run.wall_time_s,
        "start_deg": [math.degrees(a) for a in run.start],
        "fixations": [[round(math.degrees(a), 2), round(math.degrees(b), 2)] for a, b in fix],
        "shortest_order": [int(i) for i in order],
    }


def _near(direction, fixations, eps: float) -> bool:
    if len(fixations) == 0:
        return False
    return bool(np.any(angular_distance(direction[0], direction[1], fixations[:, 0], fixations[:, 1]) <= eps))


# --------------------------------------------------------------------------------------------------- panorama


def scanpath_mosaic(run: ExplorationRun, shortest_order, deg_per_px: float = 0.25) -> np.ndarray:
    """An RGB image of the run's views stitched (apes_sim.stitching.EquirectMosaic, over the field plus half a
    field of view), with the shortest open path through the fixations in red and the scanpath in blue over it
    (Fig. 2.6), both along great circles; fixations numbered from 0, the start as a white ring."""
    from apes_sim.stitching import EquirectMosaic, scanpath_figure

    p = run.explorer_params
    cam = run.camera
    half_w, half_h = math.degrees(cam.hfov) / 2.0, math.degrees(cam.vfov) / 2.0
    mosaic = EquirectMosaic(
        (max(-180.0, p.pan_limits_deg[0] - half_w), min(180.0, p.pan_limits_deg[1] + half_w)),
        (max(-90.0, p.tilt_limits_deg[0] - half_h), min(90.0, p.tilt_limits_deg[1] + half_h)),
        deg_per_px,
    )
    for pan, tilt, rgb in run.views:
        mosaic.add(rgb, cam, pan, tilt)
    return scanpath_figure(mosaic, run.scanpath, shortest_order)


def _write_atomic(path: Path, data: bytes) -> None:
    """Write to a temporary beside path, then rename: never a half-written file under the final name."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


# ------------------------------------------------------------------------------------------------- entry points


def _open_scene(scene):
    from apes_sim.scene import load_scene  # pybullet: loaded only when a scene is run
    from apes_sim.world import SimWorld

    sc = load_scene(scene)
    return sc, SimWorld(sc)


def _explorer_params(sc, max_movements: int, inhibition_radius_deg: float, overrides: dict | None) -> ExplorerParams:
    """The node's explorer settings (CONFIGURED) with the scene's head limits and camera field of view (what the
    robot can reach and see), then explicit overrides (ExplorerParams field names)."""
    kw = dict(
        CONFIGURED,
        inhibition_radius_deg=inhibition_radius_deg,
        max_movements=max_movements,
        pan_limits_deg=tuple(float(a) for a in sc.head.pan_limits_deg),
        tilt_limits_deg=tuple(float(a) for a in sc.head.tilt_limits_deg),
        hfov_deg=float(sc.camera.hfov_deg),
        vfov_deg=float(sc.camera.vfov_deg),
    )
    kw.update(overrides or {})
    return ExplorerParams(**kw)


def run_exploration(
    scene="lab",
    out_dir=None,
    max_movements: int = 49,
    inhibition_radius_deg: float = 25.0,
    base_point: int = 0,
    seed: int = 0,
    loop: LoopParams | None = None,
    explorer_overrides: dict | None = None,
    discovery_params=None,
    progress: bool = False,
) -> tuple[ExplorationRun, dict[str, Any]]:
    """Explore base point `base_point` of a scene (apes_sim name or YAML path) and score it: (run, figures).

    With out_dir, also writes panorama_scanpath.png (the views stitched, scanpath blue, shortest path red) and
    fixations.json (the figures, with the fixation list) there; the folder is created if needed."""
    sc, world = _open_scene(scene)
    name = str(sc.name)
    try:
        params = _explorer_params(sc, max_movements, inhibition_radius_deg, explorer_overrides)
        run = explore_world(
            world,
            params,
            discovery_params,
            loop,
            base_point,
            keep_views=out_dir is not None,
            progress=progress,
            name=name,
        )
    finally:
        world.close()
    figures = score_run(run, seed=seed)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        ok, png = cv2.imencode(".png", cv2.cvtColor(scanpath_mosaic(run, figures["shortest_order"]), cv2.COLOR_RGB2BGR))
        if not ok:
            raise OSError("could not encode the panorama")
        _write_atomic(out / "panorama_scanpath.png", png.tobytes())
        _write_atomic(out / "fixations.json", (json.dumps(figures, indent=1) + "\n").encode())
    return run, figures


def eval_exploration(
    scene="lab",
    max_movements: int = 49,
    inhibition_radius_deg: float = 25.0,
    base_point: int = 0,
    seed: int = 0,
    quick: bool = False,
    out_dir=None,
    loop: LoopParams | None = None,
    explorer_overrides: dict | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """The closed-loop exploration figures of a scene (see the module docstring for each measure).

    quick: render at 320 px width (discovery segments at 256x192 either way), for about half the run time."""
    if loop is None:
        loop = LoopParams(render_width=320 if quick else 0)
    _, figures = run_exploration(
        scene,
        out_dir,
        max_movements,
        inhibition_radius_deg,
        base_point,
        seed,
        loop,
        explorer_overrides,
        progress=progress,
    )
    return figures


SPREAD_KEYS = ("path_ratio", "objects_found", "raster_ratio", "movements_to_80", "movements")


def eval_exploration_all(
    scene="lab",
    max_movements: int = 49,
    quick: bool = False,
    explorer_overrides: dict | None = None,
    discovery_params=None,
    progress: bool = False,
) -> dict[str, Any]:
    """eval_exploration at every base point of a scene, and the spread of the figures over them: how much one
    base point's figure says about the method (one early fixation elsewhere reorders a whole scanpath).

    Returns {"scene", "runs": [per base point: base_point and SPREAD_KEYS], and per key of SPREAD_KEYS its
    "<key>_mean", "<key>_min" and "<key>_max"}."""
    from apes_sim.scene import load_scene

    sc = load_scene(scene)
    loop = LoopParams(render_width=320 if quick else 0)
    runs = []
    for b in range(len(sc.base_points)):
        _, fig = run_exploration(
            scene,
            max_movements=max_movements,
            base_point=b,
            loop=loop,
            explorer_overrides=explorer_overrides,
            discovery_params=discovery_params,
            progress=progress,
        )
        runs.append({"base_point": b, **{k: fig[k] for k in SPREAD_KEYS}})
        if progress:
            _log(f"[{fig['scene']}] base point {b}: " + ", ".join(f"{k} {fig[k]:.3f}" for k in SPREAD_KEYS))
    out: dict[str, Any] = {"scene": str(sc.name), "quick": quick, "runs": runs}
    for k in SPREAD_KEYS:
        values = [r[k] for r in runs]
        out.update({f"{k}_mean": float(np.mean(values)), f"{k}_min": min(values), f"{k}_max": max(values)})
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="attentive_robot.exploration.evaluation", description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="lab", help="apes_sim scene name or YAML path (default lab)")
    ap.add_argument("--max-movements", type=int, default=49)
    ap.add_argument("--inhibition-radius-deg", type=float, default=25.0)
    ap.add_argument("--base-point", default="0", help="base point index, or 'all' for each and their spread")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random-saccade baseline")
    ap.add_argument("--quick", action="store_true", help="render at 320 px width")
    ap.add_argument("--dwell-s", type=float, default=LoopParams.dwell_s)
    ap.add_argument(
        "--memory-s",
        type=float,
        default=LoopParams.candidate_memory_s,
        help="candidates of the last N s feed the APF (0: the latest frame's, as the thesis; inf: all)",
    )
    ap.add_argument("--out", default=None, help="folder for panorama_scanpath.png and fixations.json")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an ExplorerParams override, e.g. --set min_move_deg=2 (repeatable)",
    )
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    try:
        if args.max_movements < 1:
            raise ValueError(f"--max-movements must be >= 1, got {args.max_movements}")
        if args.dwell_s < 0 or args.memory_s < 0:
            raise ValueError(f"--dwell-s and --memory-s must be >= 0, got {args.dwell_s} and {args.memory_s}")
        overrides = {}
        for item in args.set:
            key, sep, value = item.partition("=")
            if not sep:
                raise ValueError(f"--set expects NAME=VALUE, got {item!r}")
            if key not in ExplorerParams.__dataclass_fields__:
                raise ValueError(f"--set {key}: not an ExplorerParams field")
            overrides[key] = json.loads(value)
        if args.base_point == "all":
            out = eval_exploration_all(args.scene, args.max_movements, args.quick, overrides, progress=True)
            print(json.dumps(out))
            return 0
        if not args.base_point.isdigit():
            raise ValueError(f"--base-point must be an index or 'all', got {args.base_point!r}")
        loop = LoopParams(dwell_s=args.dwell_s, render_width=320 if args.quick else 0, candidate_memory_s=args.memory_s)
        out = eval_exploration(
            args.scene,
            args.max_movements,
            args.inhibition_radius_deg,
            int(args.base_point),
            args.seed,
            args.quick,
            args.out,
            loop,
            overrides,
            progress=True,
        )
    except Exception as exc:  # one-line error, non-zero exit (DESIGN: CLI contract)
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    _log(
        f"[{out['scene']}] path_ratio {out['path_ratio']:.3f}, objects_found {out['objects_found']:.3f} "
        f"(raster {out['raster_objects_found']:.3f}, random {out['random_objects_found']:.3f}), "
        f"raster_ratio {out['raster_ratio']:.3f} ({out['movements_to_80']} vs {out['raster_movements_to_80']})"
    )
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
