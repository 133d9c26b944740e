"""Discovery benchmark: the full per-frame pipeline against segmentation alone, on one core, in one run.

Frames: 640x480 renders of the simulated lab along a pan sweep (apes_sim, rendered once before timing), or of the
synthetic panorama room when apes_sim/pybullet are missing. Each frame is timed twice, interleaved so that both see
the same machine load: segmentation alone (the GraphSegmentation calls of every level, on images already at their
working resolutions) and the full pipeline (resize, segmentation, region graphs, merging, tracking, candidates), on
the images alone: what the thesis method gets. With the sim's registered range images (the robot's depth camera),
a second pipeline is timed in the same loop on images and ranges (`with_depth`: range_jump's cuts included).
overhead_pct = (pipeline - segmentation) / pipeline * 100. The baseline of the same run is the literal thesis method
(one segmentation at 640x480) on the same frames, in its own pass of the sweep, one of its frames timed after every
BASELINE_EVERY of the pipeline's, so that it too sees the same machine load (timed after the pipeline's run, 6
frames of it gave ratios of 3.57-3.88 in three runs on one quiet machine).

`./apes bench discovery [--seconds S]`: progress is logged, the figures are one JSON object.

`./apes bench discovery --against REV` times this bench on the code of a git revision too, each in
its own process, alternately (`--runs` pairs), so that a change's cost is measured against the code before it on one
machine at one time: the bench file of this checkout runs with the revision's packages first on the path (a git
worktree, removed afterwards). The revision needs the pipeline API this file uses (DiscoveryParams.thesis,
FrameResult.timings, the levels' segment_working: from the object discovery of 2026 on).
"""

from __future__ import annotations

import inspect
import json
import logging
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from apes_common.geometry import PinholeCamera
from apes_sim.scene import load_scene
from apes_sim.synthetic import SyntheticWorld
from apes_sim.world import SimWorld
from attentive_robot.discovery.pipeline import DiscoveryParams, DiscoveryPipeline

BASELINE_EVERY = 4  # pipeline frames per thesis-method frame in the timing loop
MAX_SECONDS = 50.0  # timing budget at most, so that a run stays under a minute


def _check_seconds(seconds: float) -> None:
    if not (0 < seconds <= MAX_SECONDS):
        raise ValueError(f"--seconds must be in (0, {MAX_SECONDS:g}], got {seconds}")


log = logging.getLogger(__name__)


def bench_frames(
    n: int = 24, step_deg: float = 2.0
) -> tuple[list[np.ndarray], list[tuple[float, float]], PinholeCamera, str, list[np.ndarray | None]]:
    """n frames at 640x480 along a pan sweep (the head moving step_deg per frame), their head angles, the camera,
    the source's name and each frame's range image (None where the source has none)."""
    pans = np.radians(-20.0 + step_deg * np.arange(n))
    tilt = math.radians(-5.0)
    try:
        world = SimWorld(load_scene("lab"))
        source = "apes_sim:lab"
    except Exception as exc:  # pybullet cannot render here: the synthetic room is the stand-in
        log.info(f"apes_sim unavailable ({type(exc).__name__}: {exc}); using the synthetic room")
        world = SyntheticWorld()
        source = "synthetic"
    try:
        frames, angles, depths = [], [], []
        camera = None
        for pan in pans:
            fr = world.render(float(pan), tilt)
            frames.append(fr.rgb)
            angles.append((fr.pan, fr.tilt))
            depths.append(getattr(fr, "depth", None))
            camera = fr.camera
    finally:
        world.close()
    if camera.width != 640 or camera.height != 480:
        raise RuntimeError(f"the bench needs 640x480 frames, the world renders {camera.width}x{camera.height}")
    return frames, angles, camera, source, depths


def run_discovery_bench(
    seconds: float = 20.0, params: DiscoveryParams | None = None, frames: int = 24, baseline_frames: int = 6
) -> dict:
    """Time the pipeline and segmentation alone on the same frames for about `seconds` (one core; at most
    MAX_SECONDS)."""
    _check_seconds(seconds)
    cv2.setNumThreads(1)
    t_setup = time.perf_counter()
    imgs, angles, camera, source, depths = bench_frames(frames)
    log.info(f"bench: {len(imgs)} frames from {source} in {time.perf_counter() - t_setup:.1f} s")
    pipe = DiscoveryPipeline(params, camera)
    # A revision from before range images (--against) has no depth argument: its frames go without.
    if "depth" not in inspect.signature(pipe.process).parameters:
        depths = [None] * len(imgs)
    ranged = [{} if d is None else {"depth": d} for d in depths]
    with_depth = DiscoveryPipeline(params, camera) if any(ranged) else None
    # Inputs of segmentation alone: each level's image at its working resolution, prepared outside the timing.
    seg_inputs = []
    for img in imgs:
        base = pipe.levels[0].segmenter.resize(img)
        seg_inputs.append([lv.segmenter.resize(base) for lv in pipe.levels])
    thesis = DiscoveryPipeline(DiscoveryParams.thesis(), camera)
    for i in range(3):  # warm-up: caches, pixel grids, lazy imports
        pipe.process(imgs[i], *angles[i])
        thesis.process(imgs[i], *angles[i])
        if with_depth is not None:
            with_depth.process(imgs[i], *angles[i], **ranged[i])
    for p in (pipe, thesis, with_depth):
        if p is not None:
            p.reset()

    seg_ms, pipe_ms, steps, base_ms, depth_ms = [], [], [], [], []
    deadline = time.perf_counter() + max(1.0, seconds)
    k = 0
    while time.perf_counter() < deadline or k < len(imgs) or len(base_ms) < baseline_frames:
        i = k % len(imgs)
        if i == 0 and k:  # replay the sweep as a new run (the head would not jump back)
            pipe.reset()
            if with_depth is not None:
                with_depth.reset()
        t0 = time.perf_counter()
        for lv, work in zip(pipe.levels, seg_inputs[i], strict=True):
            lv.segmenter.segment_working(work)
        t1 = time.perf_counter()
        res = pipe.process(imgs[i], *angles[i], stamp=0.1 * k)
        t2 = time.perf_counter()
        seg_ms.append((t1 - t0) * 1e3)
        pipe_ms.append((t2 - t1) * 1e3)
        steps.append(res.timings)
        if with_depth is not None:
            t0 = time.perf_counter()
            with_depth.process(imgs[i], *angles[i], stamp=0.1 * k, **ranged[i])
            depth_ms.append((time.perf_counter() - t0) * 1e3)
        k += 1
        if k % BASELINE_EVERY == 0 or (len(base_ms) < baseline_frames and time.perf_counter() >= deadline):
            j = len(base_ms) % len(imgs)  # the thesis method's own pass of the sweep
            if j == 0 and base_ms:
                thesis.reset()
            t0 = time.perf_counter()
            thesis.process(imgs[j], *angles[j])
            base_ms.append((time.perf_counter() - t0) * 1e3)

    seg_mean, pipe_mean = float(np.mean(seg_ms)), float(np.mean(pipe_ms))
    out = {
        "fps": 1000.0 / pipe_mean,
        "segmentation_fps": 1000.0 / seg_mean,
        "overhead_pct": (pipe_mean - seg_mean) / pipe_mean * 100.0,
        "width": int(camera.width),
        "height": int(camera.height),
        "pipeline_ms": pipe_mean,
        "pipeline_ms_p50": float(np.median(pipe_ms)),
        "pipeline_ms_p90": float(np.percentile(pipe_ms, 90)),
        "segmentation_ms": seg_mean,
        "steps_ms": {key: float(np.mean([s[key] for s in steps])) for key in steps[0]},
        "levels": [f"{lv.segmenter.width}x{lv.segmenter.height}" for lv in pipe.levels],
        "candidates_per_frame": _candidates_per_frame(params, camera, imgs, angles, [{}] * len(imgs)),
        "frames_timed": len(pipe_ms),
        "thesis_fps": 1000.0 / float(np.mean(base_ms)),
        "thesis_frames_timed": len(base_ms),
        "speedup_vs_thesis": float(np.mean(base_ms)) / pipe_mean,
        "with_depth": None
        if with_depth is None
        else {
            "fps": 1000.0 / float(np.mean(depth_ms)),
            "pipeline_ms": float(np.mean(depth_ms)),
            "speedup_vs_thesis": float(np.mean(base_ms)) / float(np.mean(depth_ms)),
            "candidates_per_frame": _candidates_per_frame(params, camera, imgs, angles, ranged),
        },
        "threads": cv2.getNumThreads(),
        "source": source,
    }
    return out


def _candidates_per_frame(params, camera, imgs, angles, ranged) -> float:
    """Candidates per frame over one pass of the sweep from a fresh pipeline (the first 4 frames have none)."""
    pipe = DiscoveryPipeline(params, camera)
    return float(
        np.mean([len(pipe.process(img, *a, **r).candidates) for img, a, r in zip(imgs, angles, ranged, strict=True)])
    )


# Runs run_discovery_bench of this file with the given source folders first on sys.path (argv: the seconds, then
# the folders), progress logged on stderr and the figures as one JSON line on stdout.
_BOOT = (
    "import json, logging, runpy, sys; logging.basicConfig(level=logging.INFO, format='%%(message)s'); "
    "sys.path[:0] = sys.argv[2:]; bench = runpy.run_path(%r)['run_discovery_bench']; "
    "print(json.dumps(bench(seconds=float(sys.argv[1]))))"
)
AGAINST_KEYS = ("fps", "thesis_fps", "speedup_vs_thesis", "pipeline_ms", "candidates_per_frame", "with_depth")


def _bench_process(source_dirs: list[str], seconds: float) -> dict:
    """One run of this bench in a fresh process, with source_dirs first on the path; its JSON figures."""
    cmd = [sys.executable, "-c", _BOOT % str(Path(__file__).resolve()), repr(float(seconds)), *source_dirs]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"the bench failed (rc {done.returncode}): {tail}")
    return json.loads(lines[-1])


def run_against(rev: str, runs: int = 3, seconds: float = 20.0) -> dict:
    """This checkout's discovery bench against git revision rev's code, alternately, runs pairs (module docstring)."""
    if runs < 1:
        raise ValueError(f"--runs must be >= 1, got {runs}")
    _check_seconds(seconds)
    here = Path(__file__).resolve()
    top = subprocess.run(
        ["git", "-C", str(here.parent), "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=False
    )
    if top.returncode != 0:
        raise RuntimeError("--against needs a git checkout")
    root = Path(top.stdout.strip())
    commit = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}"],
        capture_output=True,
        text=True,
        check=False,
    )
    if commit.returncode != 0:
        raise ValueError(f"no such git revision: {rev!r}")
    sha = commit.stdout.strip()
    mine = sorted(str(p) for p in (root / "src").glob("*/src"))
    with tempfile.TemporaryDirectory(prefix="apes-bench-") as tmp:
        tree = Path(tmp) / "tree"
        add = subprocess.run(
            ["git", "-C", str(root), "worktree", "add", "--detach", str(tree), sha],
            capture_output=True,
            text=True,
            check=False,
        )
        if add.returncode != 0:
            raise RuntimeError(f"git worktree add failed: {add.stderr.strip().splitlines()[-1:]}")
        try:
            theirs = sorted(str(p) for p in (tree / "src").glob("*/src"))
            pairs = []
            for i in range(runs):
                log.info(f"bench --against {rev}: pair {i + 1}/{runs}")
                old = _bench_process(theirs, seconds)
                new = _bench_process(mine, seconds)
                pairs.append({"against": {k: old[k] for k in AGAINST_KEYS}, "this": {k: new[k] for k in AGAINST_KEYS}})
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(tree)], check=False)

    def series(side: str, key: str) -> list[float]:
        return [p[side][key] for p in pairs]

    out = {
        "against": rev,
        "against_commit": sha,
        "pairs": pairs,
        "speedup_vs_thesis": series("this", "speedup_vs_thesis"),
        "against_speedup_vs_thesis": series("against", "speedup_vs_thesis"),
        # < 1: this checkout's pipeline takes less time a frame than the revision's, in the same pairs
        "pipeline_ms_ratio": float(np.mean(series("this", "pipeline_ms")) / np.mean(series("against", "pipeline_ms"))),
        # the thesis baseline runs the shared region-graph and tracking code: it may change between revisions too
        "thesis_ms_ratio": float(
            np.mean([1e3 / f for f in series("this", "thesis_fps")])
            / np.mean([1e3 / f for f in series("against", "thesis_fps")])
        ),
    }
    if all(p[side]["with_depth"] for p in pairs for side in ("this", "against")):
        depth_ms = {
            side: np.mean([p[side]["with_depth"]["pipeline_ms"] for p in pairs]) for side in ("this", "against")
        }
        out["with_depth_speedup_vs_thesis"] = [p["this"]["with_depth"]["speedup_vs_thesis"] for p in pairs]
        out["against_with_depth_speedup_vs_thesis"] = [p["against"]["with_depth"]["speedup_vs_thesis"] for p in pairs]
        out["with_depth_pipeline_ms_ratio"] = float(depth_ms["this"] / depth_ms["against"])
    return out
