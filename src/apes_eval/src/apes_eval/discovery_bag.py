"""Discovery rerun on a recorded mission's camera images (./apes demo's mission.bag), with the stability figures
of apes_eval.discovery_stability and how faithfully the replay follows the live node (as_recorded).

Each frame's inputs come from attentive_robot.discovery.frame_inputs with the discovery node's parameters as the
bag's /apes/mission_info recorded them (the defaults for what it lacks), so the replay sees each frame as the node
saw it. Run: `./apes eval discovery --bag FILE`: progress on stderr, the JSON figures as the last stdout line.
"""

from __future__ import annotations

import dataclasses
import logging
import math

from apes_common.geometry import HeadAngleHistory
from apes_common.image_conversion import ImageEncodingError, image_to_numpy, to_rgb8
from apes_common.params import resolve_dataclasses
from apes_eval.bag_eval import (
    CAMERA_INFO,
    CANDIDATES,
    DEPTH,
    IMAGE,
    INFO,
    JOINTS,
    STATE,
    BagError,
    camera_from_info,
    exploring_base_point,
    head_angles,
    mission_info,
    open_bag,
    stamp_s,
)
from apes_eval.discovery_stability import VideoFigures
from attentive_robot.discovery.frame_inputs import FrameInputAssembler, SkippedFrame
from attentive_robot.discovery.pipeline import DiscoveryParams, DiscoveryPipeline
from attentive_robot.node_params import DiscoveryNodeParams


def _log(msg: str) -> None:
    logging.getLogger(__name__).info(msg)


def recorded_node_params(info: dict) -> DiscoveryNodeParams:
    """The discovery node's DiscoveryNodeParams as a mission_info recorded them (its "parameters" of "discovery",
    which also hold the DiscoveryParams), the defaults for what it lacks; ParameterError for a value of another kind."""
    given = (info.get("parameters", {}) or {}).get("discovery", {}) or {}
    names = {f.name for f in dataclasses.fields(DiscoveryNodeParams)}
    mine = {k: v for k, v in given.items() if k in names}
    return resolve_dataclasses(mine, (DiscoveryNodeParams,), "mission_info: discovery")[0]


def eval_bag(path: str, params: DiscoveryParams | None = None, max_frames: int | None = None, progress=False) -> dict:
    """The video figures of discovery rerun on a recorded mission's camera images (/camera/rgb/image_raw), each at
    the head angles of its stamp (/joint_states) through the recorded camera (/camera/rgb/camera_info) and, as the
    discovery node does when range_jump is on, with the registered depth image nearest its stamp
    (/camera/depth_registered/image_raw, where recorded; frames_with_depth counts them): the node's per-frame path
    (module docstring). Tracks are reset when a base point's exploration starts (its first "exploring" on
    /exploration/state), as the exploration node resets the discovery node's. Frames the node would skip (no head
    angles at the stamp, a bad image) are counted in frames_skipped.

    Where the live node's /discovery/candidates were recorded, the replay also follows what the node had: a frame
    without a candidates message at its stamp was dropped by the node (it takes the latest image while it is busy)
    and is left out (frames_not_processed_live), and a frame none of whose candidates has a range was processed
    without its depth image, which came too late, and is replayed without it (frames_depth_late_live). as_recorded
    counts the replayed frames that found the same candidates as the node at that stamp (as many, of the same
    pixel areas): how faithful the replay is (a depth image that came only while the node ran, or a reset a frame
    earlier or later than the node's, parts them for a while)."""
    params = params or DiscoveryParams()
    reader = open_bag(path)
    history = HeadAngleHistory(max_samples=10**7)
    camera = None
    info: dict = {}
    resets: list[float] = []
    started: set[int | None] = set()
    pipeline = None
    inputs: FrameInputAssembler | None = None
    figures: VideoFigures | None = None
    counts = {"skipped": 0, "with_depth": 0, "bad_depth": 0, "not_processed": 0, "depth_late_live": 0}
    stamps: list[float] = []
    # The node pairs each image with the depth image nearest its stamp; in a bag the depth image of a stamp may come
    # just after its colour image, so an image waits here until a depth image at or past its stamp is read.
    pending: list = []  # (bag time s, image message), oldest first
    latest_depth = -math.inf
    recorded: dict[int, list[int]] = {}  # the live node's candidate areas by stamp (us)
    live_without_depth: set[int] = set()  # stamps (us) the live node processed without a depth image
    as_recorded = {"frames": 0, "same_candidates": 0}

    def bad_depth(_cause: str, _detail: str) -> None:  # the frame goes on without its depth image, as in the node
        counts["bad_depth"] += 1

    def process(bag_s: float, msg) -> None:
        nonlocal pipeline, figures
        t = stamp_s(msg)
        key = round(t * 1e6)
        live = recorded.pop(key, None)
        if live is None and recorded_any:
            counts["not_processed"] += 1  # the live node dropped it (it takes the latest image): so does the replay
            return
        try:
            frame = inputs.assemble(to_rgb8(msg), t)
        except ImageEncodingError as err:
            frame = SkippedFrame("bad image", str(err))
        if isinstance(frame, SkippedFrame):
            counts["skipped"] += 1
            return
        if pipeline is None:
            pipeline = DiscoveryPipeline(params, frame.camera)
            figures = VideoFigures(pipeline.params.track_window)
        while resets and resets[0] <= bag_s:
            resets.pop(0)
            pipeline.reset()
            inputs.reset()
        if frame.depth is not None and key in live_without_depth:
            frame = dataclasses.replace(frame, depth=None)  # its depth image came too late for the node
            counts["depth_late_live"] += 1
        counts["with_depth"] += frame.depth is not None
        pipeline.camera = frame.camera
        result = pipeline.process(frame.rgb, frame.pan, frame.tilt, stamp=t, depth=frame.depth)
        figures.update(result)
        stamps.append(t)
        if live is not None:
            as_recorded["frames"] += 1
            as_recorded["same_candidates"] += sorted(int(c.area_px) for c in result.candidates) == live
        if progress and figures.frames % 50 == 0:
            _log(f"[bag] frame {figures.frames}: candidates/frame {figures.candidates / figures.frames:.1f}")

    def flush(bag_s: float, everything: bool = False) -> None:
        while pending and (everything or stamp_s(pending[0][1]) <= latest_depth or pending[0][0] < bag_s - 1.0):
            if max_frames is not None and figures is not None and figures.frames >= max_frames:
                pending.clear()
                return
            process(*pending.pop(0))

    try:
        conns = {c.topic: c for c in reader.connections}
        for need in (IMAGE, JOINTS):
            if need not in conns:
                raise BagError(path, f"no {need} recorded")
        # First the node's parameters, the head angles, the camera and the base points' starts; then the images.
        first = [conns[t] for t in (INFO, JOINTS, CAMERA_INFO, STATE, CANDIDATES) if t in conns]
        for conn, bag_ns, raw in reader.messages(connections=first):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == JOINTS:
                head = head_angles(msg)
                if head is not None:
                    history.add(stamp_s(msg), *head)
            elif conn.topic == CANDIDATES:
                key = round(stamp_s(msg) * 1e6)
                recorded[key] = sorted(int(c.area_px) for c in msg.candidates)
                if msg.candidates and not any(math.isfinite(c.range) and c.range > 0 for c in msg.candidates):
                    live_without_depth.add(key)  # no candidate has a range: the node had no depth image for it
            elif conn.topic == CAMERA_INFO and camera is None:
                camera = camera_from_info(msg)
            elif conn.topic == INFO:
                info = mission_info(path, msg.data)
            elif conn.topic == STATE and exploring_base_point(msg) is not None:
                base_point = exploring_base_point(msg)
                if base_point not in started:  # a base point's first EXPLORING: its exploration starts
                    started.add(base_point)
                    resets.append(bag_ns * 1e-9)
        recorded_any = bool(recorded)
        try:
            node = recorded_node_params(info)
        except ValueError as err:
            raise BagError(path, str(err)) from None
        with_depth = DEPTH in conns and params.range_jump > 0
        # The depth images are read in bag order beside the images (flush): a lookup never waits for one.
        inputs = FrameInputAssembler(
            node, params.range_jump > 0, history=history, wait_for_depth=False, on_depth_problem=bad_depth
        )
        inputs.camera = camera
        streams = [conns[IMAGE]] + ([conns[DEPTH]] if with_depth else [])
        for conn, bag_ns, raw in reader.messages(connections=streams):
            if max_frames is not None and figures is not None and figures.frames >= max_frames:
                break
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == DEPTH:
                latest_depth = max(latest_depth, stamp_s(msg))
                try:
                    inputs.depths.add(stamp_s(msg), image_to_numpy(msg))
                except ImageEncodingError:
                    counts["bad_depth"] += 1
            else:
                pending.append((bag_ns * 1e-9, msg))
            flush(bag_ns * 1e-9, everything=not with_depth)
        flush(math.inf, everything=True)
    finally:
        reader.close()
    if figures is None or figures.frames == 0:
        raise BagError(path, f"no {IMAGE} frame with head angles at its stamp")
    span = stamps[-1] - stamps[0]
    fps = (len(stamps) - 1) / span if span > 0 else 10.0
    out = {"bag": str(path), "fps_video": fps, "frames_skipped": counts["skipped"]}
    out.update(frames_not_processed_live=counts["not_processed"], frames_depth_late_live=counts["depth_late_live"])
    out.update(frames_with_depth=counts["with_depth"], bad_depth_images=counts["bad_depth"])
    if as_recorded["frames"]:
        as_recorded["share"] = as_recorded["same_candidates"] / as_recorded["frames"]
        out["as_recorded"] = as_recorded
    out.update(figures.figures(fps))
    return out
