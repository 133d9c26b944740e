"""Mission recordings (the recorder node spm/record_mission): which topics, and what the bag says about itself.

One list of recorded topics (config/recorded_topics.yaml) serves every launch file that records and the README.
Every bag carries ``/apes/mission_info`` (std_msgs/String, JSON, latched): the parameters of every node as the
parameter server holds them, the code revision, the recognition bundle's identity, and the scene or place, so that
the offline tools know what a bag is a record of (and find remapped topics: ``topics`` maps each recorded name to
the name it had).
"""

from __future__ import annotations

import hashlib
import subprocess
import time
from pathlib import Path

import yaml

TOPICS_FILE = Path(__file__).resolve().parents[2] / "config" / "recorded_topics.yaml"
INFO_TOPIC = "apes/mission_info"


def _topics_file(path: str | Path) -> dict:
    data = yaml.safe_load(Path(path).read_text()) or {}
    unknown = set(data) - {"topics", "depth", "throttled"}
    if unknown:
        raise ValueError(f"{path}: unknown keys {sorted(unknown)} (expected topics, depth, throttled)")
    for key in data:
        names = data[key] or ([] if key != "throttled" else {})
        if key == "throttled":
            typed = isinstance(names, dict) and all(isinstance(t, str) and "/" in t for t in names.values())
            if not typed:
                raise ValueError(f"{path}: throttled must map topic names to message types (pkg/Type)")
            names = list(names)
        if not isinstance(names, list) or not all(isinstance(n, str) and n and not n.startswith("~") for n in names):
            raise ValueError(f"{path}: {key} must be a list of topic names")
    if not data.get("topics"):
        raise ValueError(f"{path}: topics must be a list of topic names")
    return data


def recorded_topics(depth: bool = True, path: str | Path = TOPICS_FILE) -> list[str]:
    """The recorded topic names (relative), the depth image's with depth; ValueError (one line) for a list that is
    not one."""
    data = _topics_file(path)
    return list(data["topics"]) + (list(data.get("depth") or []) if depth else [])


def throttled_topics(path: str | Path = TOPICS_FILE) -> dict[str, str]:
    """The recorded topics that are recorded at most the recorder's image rate (the camera's images, discovery's
    candidates): name -> message type (pkg/Type)."""
    return dict(_topics_file(path).get("throttled") or {})


class RateLimit:
    """Keeps a stream's messages at most rate_hz apart by their stamps (0: keeps every one); a stamp that goes back
    (a restarted clock, a replayed bag) starts again."""

    def __init__(self, rate_hz: float):
        self.period = 1.0 / rate_hz if rate_hz > 0 else 0.0
        self.last: float | None = None

    def keep(self, stamp_s: float) -> bool:
        if self.period == 0.0 or self.last is None or stamp_s < self.last or stamp_s - self.last >= self.period:
            self.last = stamp_s
            return True
        return False


def code_revision(root: str | Path = TOPICS_FILE.parents[3]) -> str:
    """`git describe --always --dirty` of the checkout, "unknown" outside one."""
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty"], capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def bundle_identity(path: str | Path) -> dict:
    """A recognition bundle's folder and the SHA-256 of each of its files (the same weights give the same digests);
    {"path": ..., "error": ...} for a folder that cannot be read."""
    folder = Path(path)
    try:
        files = sorted(p for p in folder.iterdir() if p.is_file())
        digests = {p.name: hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in files}
    except OSError as err:
        return {"path": str(folder), "error": str(err)}
    return {"path": str(folder), "sha256": digests}


def mission_info(parameters: dict, topics: dict[str, str], bundle: str | Path, **extra) -> dict:
    """The mission_info of a recording: parameters (the parameter server's tree), topics (recorded name -> the name
    it had, after remapping), the bundle's identity, the code revision and the start time, and extra (scene, place,
    base points)."""
    return {
        **extra,
        "parameters": parameters,
        "topics": dict(topics),
        "bundle": bundle_identity(bundle),
        "revision": code_revision(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
