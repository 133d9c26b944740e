"""Closed-loop evaluation of the visual exploration (docs/exploration.md; thesis Fig. 2.5-2.7), without ROS.

Every piece is real except the transport: apes_sim renders the camera at the head's angles, the discovery pipeline
runs on every rendered frame, the Explorer picks each fixation from the candidates of the latest frame, and the head
moves there as the head node moves it (apes_head.gaze: incremental setpoints at the slew rate, the ideal kinematic
head, settle detection). Frames come at the scene's camera rate while the head moves and while it dwells at a
fixation, so discovery sees a real video.

The movements are the robot's own: attentive_robot.exploration.gaze_loop.GazeLoop, the class the exploration node
runs, here with the simulated head and camera (SimulatedRobot) instead of the LookAt action and the candidate topic.
Every setting is the shipped configuration (the packages' parameter dataclasses, which config/*.yaml equal): the
explorer's ExplorerParams(), the loop's GazeLoopParams(), the head's GazeParams() and HeadParams(), with the limits
and field of view of the scene's head and camera.

Measures (all on the fixations, the start direction excluded except as the scanpath's first point):
- path_ratio: length on S^2 of the scanpath [start, f_0, f_1, ...] / the shortest open path from start through
  the same points (scanpath.path_ratio: exact for few points, LKH beyond).
- objects_found: fraction of the ground-truth objects in the reachable field (centroid direction within the head's
  pan/tilt limits; floor, ceiling and walls are objects and are judged the same way) that have a fixation within
  inhibition_radius (the thesis's epsilon) of their centroid direction. raster_objects_found and
  random_objects_found: the same for a raster scan and uniform random saccades with as many movements.
- raster_ratio: movements the APF needs until 80% of those objects are fixated / movements the raster scan needs
  (a method that never gets there counts max_movements + 1).

Run: `./apes eval exploration --scene lab [--quick] [--out DIR] [--all-base-points]`; progress is logged, the
figures are one JSON object.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from apes_common.files import write_atomic
from apes_common.geometry import PinholeCamera, angular_distance
from apes_eval.stitching import DEG_PER_PX, EquirectMosaic, scanpath_figure
from apes_head.gaze import GazeParams, IdealHead, LookAtTracker
from apes_head.node_params import HeadParams
from apes_sim.scene import load_scene
from apes_sim.world import SimWorld
from attentive_robot.discovery.pipeline import DiscoveryPipeline
from attentive_robot.exploration.apf import Candidates
from attentive_robot.exploration.baselines import movements_until, objects_found, random_saccades, raster_scan
from attentive_robot.exploration.explorer import Explorer, ExplorerParams
from attentive_robot.exploration.gaze_loop import CandidateSet, GazeLoop, GazeLoopParams, HeadOutcome, Movement
from attentive_robot.exploration.scanpath import path_length, path_ratio, shortest_open_path

FOUND_FRACTION = 0.8  # raster_ratio compares the movements until this fraction of the objects is fixated
_LIMIT_SLACK = 1e-6  # rad: a wall centred exactly on a pan limit is reachable despite rounding
_CLOCK_SLACK = 1e-9  # s: the simulated clock is a sum of control periods


# ---------------------------------------------------------------------------------------------- the closed loop


@dataclass(frozen=True)
class RunParams:
    """How the simulated robot runs the gaze loop: the loop's timing (the exploration node's), the head node's LookAt
    parameters (slew rate of the incremental setpoint, tolerance, settle detection, timeout; the limits are replaced
    by the scene's) and its controller (rate, the kinematic head's speed), each with its package's defaults, i.e.
    the shipped configuration. render_width: render (and discover) at this width with the scene camera's optics
    (0 = the scene camera). start: where the head looks when the base point begins, rad."""

    loop: GazeLoopParams = GazeLoopParams()
    gaze: GazeParams = GazeParams()
    head: HeadParams = HeadParams()
    render_width: int = 0
    start: tuple[float, float] = (0.0, 0.0)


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


log = logging.getLogger(__name__)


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


class SimulatedRobot:
    """The gaze loop's head and candidate source (gaze_loop.Head, gaze_loop.CandidateSource) on the simulated robot,
    in simulated time: the head node's LookAt (apes_head.gaze.LookAtTracker: incremental setpoints at the slew rate,
    settle detection) drives the kinematic head at the controller's rate, and frames fall due at the scene's camera
    rate while the head moves and while it dwells; each is rendered at the head's angles, runs through discovery,
    and its candidate set goes to on_set (GazeLoop.observe). Discovery thus sees a real video."""

    def __init__(self, world, pipeline, camera: PinholeCamera, params: RunParams, gaze: GazeParams, frame_rate: float):
        self.world = world
        self.pipeline = pipeline
        self.camera = camera
        self.render_camera = camera if params.render_width else None
        self.gaze_params = gaze
        self.control_dt = 1.0 / params.head.rate_hz
        self.frame_dt = 1.0 / frame_rate
        self.head = IdealHead(params.head.ideal_max_speed_deg_s, start=params.start)
        self.setpoint = params.start
        self.t = 0.0
        self.next_frame = 0.0
        self.frames = 0
        self.candidates_seen = 0
        self.on_set = lambda cset: cset
        self._latest: CandidateSet | None = None

    # -- the camera and discovery --------------------------------------------------------------------------------
    def frame(self) -> CandidateSet:
        """Render and discover at the head's current angles; the frame's stamp is the simulated time."""
        h = self.head
        fr = (
            self.world.render(h.pan, h.tilt, self.render_camera)
            if self.render_camera
            else self.world.render(h.pan, h.tilt)
        )
        res = self.pipeline.process(fr.rgb, fr.pan, fr.tilt, stamp=self.t, depth=getattr(fr, "depth", None))
        self.frames += 1
        self.candidates_seen += len(res.candidates)
        self.next_frame += self.frame_dt
        self._latest = self.on_set(CandidateSet(self.t, (fr.pan, fr.tilt), _candidates(res), (fr, res)))
        return self._latest

    def _tick(self) -> tuple[float, float]:
        """One control period: the kinematic head follows the setpoint; a frame falls due at the camera rate."""
        self.t += self.control_dt
        measured = self.head.step(self.setpoint, self.control_dt)
        if self.t >= self.next_frame - _CLOCK_SLACK:
            self.frame()
        return measured

    # -- CandidateSource ----------------------------------------------------------------------------------------
    def now(self) -> float:
        return self.t

    def latest(self) -> CandidateSet | None:
        return self._latest

    def first_after(self, stamp: float, timeout: float, nonempty: bool = False) -> CandidateSet | None:
        deadline = self.t + timeout
        while True:
            s = self._latest
            if s is not None and s.stamp >= stamp - _CLOCK_SLACK and (len(s.candidates) or not nonempty):
                return s
            if self.t >= deadline:
                return None
            before = self.frames
            while self.frames == before:
                self._tick()

    # -- Head ---------------------------------------------------------------------------------------------------
    def gaze(self) -> tuple[float, float]:
        return (self.head.pan, self.head.tilt)

    def look_at(self, direction: tuple[float, float]) -> HeadOutcome:
        tracker = LookAtTracker(self.gaze_params, direction, self.setpoint, self.t)
        outcome = None
        while outcome is None:
            measured = self._tick()
            outcome = tracker.update(self.t, measured)
            self.setpoint = tracker.setpoint
        if not outcome.settled:
            self.setpoint = self.gaze()  # as the head node does on preempt or failure: hold where the head is
        return HeadOutcome(outcome.settled, outcome.reason)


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


def explore_world(
    world,
    explorer_params: ExplorerParams,
    discovery_params=None,
    run: RunParams | None = None,
    base_point: int = 0,
    keep_views: bool = False,
    progress: bool = False,
    name: str = "",
    on_movement: Callable[[Movement], None] | None = None,
    second_looks=None,
) -> ExplorationRun:
    """Explore one base point of an open world (SimWorld's interface: set_base_point, render, objects, camera)
    with the robot's gaze loop (attentive_robot.exploration.gaze_loop.GazeLoop) until the Explorer is done.
    explorer_params' limits should be the head's (the scene's). on_movement gets each Movement as it is recorded;
    its candidate set's origin is (the rendered frame, with ground truth; discovery's FrameResult). second_looks: the
    gaze loop's SecondLookSource (None: the explorer's fixations only, as the exploration figures are taken)."""
    run = run or RunParams()
    wall0 = time.perf_counter()
    world.set_base_point(base_point)
    camera = world.camera
    if run.render_width:
        h = int(round(camera.height * run.render_width / camera.width / 2.0)) * 2
        camera = camera.scaled(run.render_width, h)
    rate = float(getattr(getattr(getattr(world, "scene", None), "camera", None), "rate_hz", 10.0))
    gaze = replace(
        run.gaze, pan_limits_deg=explorer_params.pan_limits_deg, tilt_limits_deg=explorer_params.tilt_limits_deg
    )
    robot = SimulatedRobot(world, DiscoveryPipeline(discovery_params, camera), camera, run, gaze, rate)
    failures: list[str] = []
    views: list[tuple[float, float, np.ndarray]] = []
    movements: list[Movement] = []

    def keep_view(cset: CandidateSet | None) -> None:
        if keep_views and cset is not None:
            fr = cset.origin[0]
            views.append((fr.pan, fr.tilt, fr.rgb))

    def on_target(current, target) -> None:
        if not movements and not views:
            keep_view(robot.latest())  # the start view: the set the first decision was taken on

    def record(m: Movement) -> None:
        movements.append(m)
        if on_movement is not None:
            on_movement(m)
        if not m.settled:
            failures.append(m.reason)
        keep_view(m.candidates)
        if progress:
            n = len(m.candidates.candidates) if m.candidates is not None else 0
            log.info(
                f"[{name}] movement {m.index + 1}/{explorer_params.max_movements}: "
                f"({math.degrees(m.direction[0]):6.1f}, {math.degrees(m.direction[1]):6.1f}) deg via "
                f"{m.target.source}, {n} candidates, {robot.frames} frames ({time.perf_counter() - wall0:.0f} s)"
            )

    loop = GazeLoop(Explorer(explorer_params), robot, robot, run.loop, on_target=on_target, second_looks=second_looks)
    robot.on_set = loop.observe
    robot.frame()  # the camera's first frame, at the start
    loop.run(record)

    pl, tl = explorer_params.pan_limits, explorer_params.tilt_limits
    return ExplorationRun(
        scene=name,
        base_point=base_point,
        start=(float(run.start[0]), float(run.start[1])),
        fixations=np.array([m.direction for m in movements], dtype=float).reshape(-1, 2),
        targets=np.array([m.target.direction for m in movements], dtype=float).reshape(-1, 2),
        sources=[m.target.source for m in movements],
        objects=reachable_objects(world, pl, tl),
        explorer_params=explorer_params,
        camera=camera,
        frames=robot.frames,
        candidates_per_frame=robot.candidates_seen / max(1, robot.frames),
        sim_time_s=robot.t,
        wall_time_s=time.perf_counter() - wall0,
        coverage=loop.explorer.coverage.fraction,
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


def scanpath_mosaic(run: ExplorationRun, shortest_order, deg_per_px: float = DEG_PER_PX) -> np.ndarray:
    """An RGB image of the run's views stitched (apes_eval.stitching.EquirectMosaic, over the field plus half a
    field of view), with the shortest open path through the fixations in red and the scanpath in blue over it
    (Fig. 2.6), both along great circles; fixations numbered from 0, the start as a white ring."""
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


# ------------------------------------------------------------------------------------------------- entry points


def explorer_params_for(sc, overrides: dict | None) -> ExplorerParams:
    """The shipped explorer settings (ExplorerParams()) with the scene's head limits and camera field of view (what
    the robot can reach and see), then explicit overrides (ExplorerParams field names)."""
    kw = dict(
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
    base_point: int = 0,
    seed: int = 0,
    run: RunParams | None = None,
    explorer_overrides: dict | None = None,
    discovery_params=None,
    progress: bool = False,
) -> tuple[ExplorationRun, dict[str, Any]]:
    """Explore base point `base_point` of a scene (apes_sim name or YAML path) and score it: (run, figures).

    With out_dir, also writes panorama_scanpath.png (the views stitched, scanpath blue, shortest path red) and
    fixations.json (the figures, with the fixation list) there; the folder is created if needed."""
    sc = load_scene(scene)
    world = SimWorld(sc)
    name = str(sc.name)
    try:
        params = explorer_params_for(sc, explorer_overrides)
        result = explore_world(
            world,
            params,
            discovery_params,
            run,
            base_point,
            keep_views=out_dir is not None,
            progress=progress,
            name=name,
        )
    finally:
        world.close()
    figures = score_run(result, seed=seed)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        figure = scanpath_mosaic(result, figures["shortest_order"])
        ok, png = cv2.imencode(".png", cv2.cvtColor(figure, cv2.COLOR_RGB2BGR))
        if not ok:
            raise OSError("could not encode the panorama")
        write_atomic(out / "panorama_scanpath.png", png.tobytes())
        write_atomic(out / "fixations.json", json.dumps(figures, indent=1) + "\n")
    return result, figures


def eval_exploration(
    scene="lab",
    base_point: int = 0,
    seed: int = 0,
    quick: bool = False,
    out_dir=None,
    run: RunParams | None = None,
    explorer_overrides: dict | None = None,
    progress: bool = False,
    discovery_params=None,
) -> dict[str, Any]:
    """The closed-loop exploration figures of a scene (see the module docstring for each measure).

    quick: render at 320 px width (discovery segments at 256x192 either way), for about half the run time.
    discovery_params: DiscoveryParams (None: the shipped ones)."""
    if run is None:
        run = RunParams(render_width=320 if quick else 0)
    _, figures = run_exploration(
        scene, out_dir, base_point, seed, run, explorer_overrides, discovery_params, progress=progress
    )
    return figures


SPREAD_KEYS = ("path_ratio", "objects_found", "raster_ratio", "movements_to_80", "movements")


def eval_exploration_all(
    scene="lab",
    quick: bool = False,
    explorer_overrides: dict | None = None,
    discovery_params=None,
    progress: bool = False,
    run: RunParams | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """eval_exploration at every base point of a scene, and the spread of the figures over them: how much one
    base point's figure says about the method (one early fixation elsewhere reorders a whole scanpath). run, seed:
    as eval_exploration's (run None: the shipped loop, at 320 px with quick).

    Returns {"scene", "runs": [per base point: base_point and SPREAD_KEYS], and per key of SPREAD_KEYS its
    "<key>_mean", "<key>_min" and "<key>_max"}."""
    sc = load_scene(scene)
    if run is None:
        run = RunParams(render_width=320 if quick else 0)
    runs = []
    for b in range(len(sc.base_points)):
        _, fig = run_exploration(
            scene,
            base_point=b,
            seed=seed,
            run=run,
            explorer_overrides=explorer_overrides,
            discovery_params=discovery_params,
            progress=progress,
        )
        runs.append({"base_point": b, **{k: fig[k] for k in SPREAD_KEYS}})
        if progress:
            log.info(f"[{fig['scene']}] base point {b}: " + ", ".join(f"{k} {fig[k]:.3f}" for k in SPREAD_KEYS))
    out: dict[str, Any] = {"scene": str(sc.name), "quick": quick, "runs": runs}
    for k in SPREAD_KEYS:
        values = [r[k] for r in runs]
        out.update({f"{k}_mean": float(np.mean(values)), f"{k}_min": min(values), f"{k}_max": max(values)})
    return out
