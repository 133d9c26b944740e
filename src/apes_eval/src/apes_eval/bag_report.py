"""The mission report from a recorded mission (`./apes report --bag FILE --out DIR`), offline with rosbags: the same
outputs and page as the live mission (apes_eval.mission_report.write_report), rebuilt from the bag.

The camera frames are stitched at the head angles of their stamps (joint states interpolated, every stitch_every-th
frame, as the demo mission does) into one panorama per base point (a base point begins at the exploration's first
EXPLORING state on /exploration/state); the fixations (with their sources), the labelled candidates, the ground-truth
objects in the field and the last place model (/spm/graph) come from their topics; the place model's figures from
apes_eval.bag_eval (the live mission's MissionScorer).
"""

from __future__ import annotations

import math
from pathlib import Path

from apes_common.geometry import HeadAngleHistory
from apes_common.image_conversion import ImageEncodingError, to_rgb8
from apes_eval.bag_eval import (
    CAMERA_INFO,
    FIXATIONS,
    IMAGE,
    INFO,
    JOINTS,
    LABELLED,
    MATCHES,
    OBJECTS,
    SPM_GRAPH,
    SSM,
    STATE,
    BagError,
    camera_from_info,
    eval_place_model_bag,
    exploring_base_point,
    head_angles,
    mission_info,
    open_bag,
    stamp_s,
)
from apes_eval.mission_report import BasePointRecord, merge_records, write_report
from apes_eval.stitching import EquirectMosaic


def report_from_bag(path: str | Path, out_dir: str | Path, stitch_every: int = 2, deg_per_px: float = 0.25) -> dict:
    """Write the mission's outputs and report.html for a bag into out_dir; returns the summary."""

    from spm.ros_msgs import graph_from_msg  # message classes on import: here, not for the module's importers

    path, out_dir = Path(path), Path(out_dir)
    topics = (IMAGE, CAMERA_INFO, JOINTS, FIXATIONS, STATE, OBJECTS, SPM_GRAPH, LABELLED, INFO, SSM, MATCHES)
    ssms, spms, matches = {}, {}, []  # for Fig. 3.7 (mission_report.merge_records)
    info: dict = {}
    records: dict[int, BasePointRecord] = {}
    current: BasePointRecord | None = None
    history = HeadAngleHistory(max_samples=2000)
    camera = None
    frames = 0
    objects_at: dict[int, list] = {}
    spm = None
    reader = open_bag(path)
    try:
        conns = [c for c in reader.connections if c.topic in topics]
        if not any(c.topic == IMAGE for c in conns) or not any(c.topic == FIXATIONS for c in conns):
            raise BagError(path, f"no {IMAGE} or {FIXATIONS} recorded")
        ranges = None
        for conn, bag_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            topic = conn.topic
            if topic == INFO:
                info = mission_info(path, msg.data)
                ex = (info.get("parameters", {}) or {}).get("exploration", {}) or {}
                pan, tilt = ex.get("pan_limits_deg", [-90.0, 90.0]), ex.get("tilt_limits_deg", [-60.0, 60.0])
                hfov, vfov = float(ex.get("hfov_deg", 58.0)), float(ex.get("vfov_deg", 45.0))
                ranges = (
                    (max(-180.0, pan[0] - hfov / 2), min(180.0, pan[1] + hfov / 2)),
                    (max(-90.0, tilt[0] - vfov / 2), min(90.0, tilt[1] + vfov / 2)),
                    [math.radians(a) for a in pan],
                    [math.radians(a) for a in tilt],
                )
            elif topic == JOINTS:
                head = head_angles(msg)
                if head is not None:
                    history.add(stamp_s(msg), *head)
            elif topic == CAMERA_INFO:
                camera = camera_from_info(msg) or camera
            elif topic == OBJECTS:
                objects_at[int(msg.base_point)] = [
                    (int(o.id), str(o.label), (float(o.pan), float(o.tilt))) for o in msg.objects
                ]
            elif topic == STATE and exploring_base_point(msg) is not None:
                b = exploring_base_point(msg)
                if b not in records:
                    rng = ranges or ((-119.0, 119.0), (-82.5, 82.5), [-math.pi / 2, math.pi / 2], [-1.05, 1.05])
                    start = history.at(bag_ns * 1e-9, max_extrapolation=1.0) or (0.0, 0.0)
                    current = records[b] = BasePointRecord(b, EquirectMosaic(rng[0], rng[1], deg_per_px), start=start)
                    current.objects = [
                        o
                        for o in objects_at.get(b, [])
                        if rng[2][0] <= o[2][0] <= rng[2][1] and rng[3][0] <= o[2][1] <= rng[3][1]
                    ]
            elif topic == IMAGE:
                frames += 1
                if current is None or camera is None or frames % stitch_every:
                    continue
                head = history.at(stamp_s(msg), max_extrapolation=0.05)
                if head is not None:
                    try:
                        current.mosaic.add(to_rgb8(msg), camera, head[0], head[1])
                    except ImageEncodingError:
                        pass
            elif topic == FIXATIONS:
                rec = records.get(int(msg.base_point))
                if rec is not None:
                    rec.add_fixation(msg)
            elif topic == LABELLED:
                rec = records.get(int(msg.base_point))
                if rec is not None:
                    cands = [
                        (
                            int(c.candidate.id),
                            str(c.label),
                            float(c.probability),
                            float(c.candidate.pan),
                            float(c.candidate.tilt),
                        )
                        for c in msg.candidates
                    ]
                    rec.labels.append((int(msg.fixation_index), cands))
            elif topic == SPM_GRAPH:
                spm = graph_from_msg(msg)  # reads the fields only: a rosbags message will do
                spms[int(msg.base_point)] = spm
            elif topic == SSM:
                ssms[int(msg.base_point)] = graph_from_msg(msg)
            elif topic == MATCHES:
                matches.append((int(msg.base_point), list(msg.ssm_nodes), list(msg.merged_nodes)))
    finally:
        reader.close()
    params = (info.get("parameters", {}) or {}).get("exploration", {}) or {}
    extra = {"frames": frames, "bag": str(path), "revision": info.get("revision")}
    try:
        fig = eval_place_model_bag(path)
        if fig.get("ground_truth", True):  # a bag without ground truth (the robot's): no place-model figures
            extra["spm_figures"] = {k: v for k, v in fig.items() if k not in ("bag", "scene", "revision")}
    except BagError:
        pass
    if spm is not None:
        extra["place"] = info.get("scene", "")
    return write_report(
        out_dir,
        info.get("scene", "") or path.stem,
        list(records.values()),  # in the order the base points began
        float(params.get("inhibition_radius_deg", 25.0)),
        extra=extra,
        spm=spm if spm is not None and len(spm) else None,
        merges=merge_records(ssms, spms, matches),
    )
