"""The soak test (`./apes soak --minutes N`): missions back to back on the simulated robot, one launch, while the
resident memory (RSS) and the open file descriptors of every process of the launch are sampled from /proc.

A process is named by its ROS node name (`__name:=` on its command line, or its nearest ancestor's: simavr under
simavr_head), else by its executable. The growth is measured from the first sample after the first mission ended
(the nodes have loaded their models and warmed their caches by then) to the last sample: rss_growth_pct is the
largest growth of one node in percent of its own RSS then, fd_growth the largest growth of one node's descriptors.
A node that respawned (another pid under its name) is counted from its new process's first sample and named in
respawned.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

PROC = Path("/proc")
# distinct line colours (RGB), one per node
PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207), (0, 0, 0), (255, 215, 0)]  # fmt: skip


@dataclass(frozen=True)
class ProcessSample:
    """One process at one moment: its name, pid, resident memory (bytes) and open file descriptors."""

    t: float
    name: str
    pid: int
    rss_bytes: int
    fds: int


def _cmdline(pid: int, proc: Path = PROC) -> list[str]:
    try:
        return [a.decode(errors="replace") for a in (proc / str(pid) / "cmdline").read_bytes().split(b"\0") if a]
    except OSError:
        return []


def _parent(pid: int, proc: Path = PROC) -> int | None:
    try:
        stat = (proc / str(pid) / "stat").read_text()
    except OSError:
        return None
    # the command name is in parentheses and may hold spaces: the fields after its closing one
    return int(stat[stat.rindex(")") + 2 :].split()[1])


def descendants(root: int, proc: Path = PROC) -> list[int]:
    """Every process below root (children, their children, ...), from /proc."""
    parents = {}
    for entry in proc.iterdir():
        if entry.name.isdigit():
            parent = _parent(int(entry.name), proc)
            if parent is not None:
                parents[int(entry.name)] = parent
    below, frontier = [], [root]
    while frontier:
        pid = frontier.pop()
        kids = sorted(p for p, parent in parents.items() if parent == pid)
        below += kids
        frontier += kids
    return sorted(below)


def process_name(pid: int, proc: Path = PROC) -> str:
    """The ROS node name of pid (`__name:=NAME`), or of its nearest ancestor that has one; else its executable (its
    script for an interpreter)."""
    p: int | None = pid
    while p and p > 1:
        for arg in _cmdline(p, proc):
            if arg.startswith("__name:="):
                name = arg.removeprefix("__name:=")
                own = _cmdline(pid, proc)  # empty for a process that is ending
                return name if p == pid else f"{name}/{Path(own[0]).name if own else pid}"
        p = _parent(p, proc)
    args = _cmdline(pid, proc)
    if not args:
        return str(pid)
    if Path(args[0]).name.startswith("python") and len(args) > 1:  # a script: its own name (rosmaster)
        return Path(args[1]).name
    return Path(args[0]).name


def sample(pid: int, t: float, proc: Path = PROC) -> ProcessSample | None:
    """pid's RSS (VmRSS of /proc/PID/status) and open descriptors (entries of /proc/PID/fd); None once it is gone."""
    try:
        status = (proc / str(pid) / "status").read_text()
        fds = len(os.listdir(proc / str(pid) / "fd"))
    except OSError:
        return None
    rss = next((int(line.split()[1]) * 1024 for line in status.splitlines() if line.startswith("VmRSS:")), 0)
    return ProcessSample(t, process_name(pid, proc), pid, rss, fds)


def sample_tree(root: int, t: float, proc: Path = PROC) -> list[ProcessSample]:
    """A sample of every process below root."""
    return [s for s in (sample(pid, t, proc) for pid in descendants(root, proc)) if s is not None]


def growth(samples: Iterable[ProcessSample], since: float) -> dict:
    """Each node's RSS and descriptors at its first sample at or after since and at its last (a respawned node's
    from its newest process's first sample); the largest growths (module docstring)."""
    by_name: dict[str, list[ProcessSample]] = {}
    for s in sorted(samples, key=lambda s: s.t):
        by_name.setdefault(s.name, []).append(s)
    nodes, respawned = {}, []
    for name, rows in sorted(by_name.items()):
        last = rows[-1]
        if any(r.pid != last.pid for r in rows):
            respawned.append(name)
        current = [r for r in rows if r.pid == last.pid and r.t >= since]
        if not current:
            continue
        first = current[0]
        nodes[name] = {
            "rss_mb_start": round(first.rss_bytes / 2**20, 1),
            "rss_mb_end": round(last.rss_bytes / 2**20, 1),
            "rss_growth_pct": round(100.0 * (last.rss_bytes - first.rss_bytes) / max(first.rss_bytes, 1), 2),
            "fds_start": first.fds,
            "fds_end": last.fds,
        }
    return {
        "rss_growth_pct": max((n["rss_growth_pct"] for n in nodes.values()), default=None),
        "fd_growth": max((n["fds_end"] - n["fds_start"] for n in nodes.values()), default=None),
        "nodes": nodes,
        "respawned": respawned,
    }


def draw(samples: Sequence[ProcessSample], marks: Sequence[float] = (), width: int = 1000) -> np.ndarray:
    """An RGB figure: each node's RSS (MB, top panel) and descriptors (bottom panel) over the minutes, the ends of
    the missions (marks, same clock as the samples) as grey lines."""
    if not samples:
        raise ValueError("no samples to draw")
    t0 = min(s.t for s in samples)
    t1 = max(max(s.t for s in samples), t0 + 1.0)
    names = sorted({s.name for s in samples})
    panel_h, left, top, gap = 260, 70, 24, 40
    legend_w = 230
    img = np.full((top + 2 * panel_h + gap + 40, width + legend_w, 3), 255, np.uint8)
    colours = {n: PALETTE[i % len(PALETTE)] for i, n in enumerate(names)}
    for k, (what, key, unit) in enumerate((("RSS", "rss", "MB"), ("open descriptors", "fds", ""))):
        y0 = top + k * (panel_h + gap)
        values = [s.rss_bytes / 2**20 if key == "rss" else s.fds for s in samples]
        vmax = max(max(values) * 1.1, 1.0)
        cv2.rectangle(img, (left, y0), (width - 10, y0 + panel_h), (0, 0, 0), 1)
        cv2.putText(img, f"{what} {unit}".strip(), (left, y0 - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
        cv2.putText(img, f"{vmax:.0f}", (4, y0 + 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
        cv2.putText(img, "0", (4, y0 + panel_h), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)

        def xy(t, v, y0=y0, vmax=vmax):
            x = left + (t - t0) / (t1 - t0) * (width - 10 - left)
            return int(round(x)), int(round(y0 + panel_h - v / vmax * panel_h))

        for m in marks:
            x, _ = xy(m, 0.0)
            cv2.line(img, (x, y0), (x, y0 + panel_h), (190, 190, 190), 1)
        for name in names:
            rows = sorted((s for s in samples if s.name == name), key=lambda s: s.t)
            pts = [xy(s.t, s.rss_bytes / 2**20 if key == "rss" else s.fds) for s in rows]
            if len(pts) > 1:
                cv2.polylines(img, [np.array(pts, np.int32)], False, colours[name], 1, cv2.LINE_AA)
    minutes = (t1 - t0) / 60.0
    cv2.putText(img, f"0 .. {minutes:.1f} min", (left, img.shape[0] - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    for i, name in enumerate(names):
        y = top + 14 * i + 8
        cv2.line(img, (width + 5, y - 4), (width + 25, y - 4), colours[name], 2)
        cv2.putText(img, name[:28], (width + 30, y), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
    return img


def samples_csv(samples: Sequence[ProcessSample]) -> str:
    """The samples as CSV: t_s (from the first), name, pid, rss_mb, fds."""
    t0 = min((s.t for s in samples), default=0.0)
    rows = ["t_s,name,pid,rss_mb,fds"]
    rows += [f"{s.t - t0:.1f},{s.name},{s.pid},{s.rss_bytes / 2**20:.2f},{s.fds}" for s in samples]
    return "\n".join(rows) + "\n"
