"""The crops of what the recogniser called unknown, on disk, and their incremental clustering (thesis 4.1.1), kept
across restarts.

A store is a folder: ``crops/<key>.png`` and ``crops/<key>.npy`` (each candidate's crop and backbone feature, each
written whole, a temporary file renamed, before it counts) and ``journal.jsonl``: a first line with the clustering's
threshold and cluster size, then one line per candidate, ``{"key": ..., "cluster": k}``, appended and flushed to the
disk. A restart replays the journal through the same running means, so the clusters come back exactly as they were;
a process killed at any moment leaves every journalled candidate with its files (a last line cut short by the kill is
dropped with its candidate, which is then an orphan file, never a member without its crop). Each addition writes a
crop, a feature and a line, whatever the store's size; memory holds only the clusters' running means and member
keys.
"""

from __future__ import annotations

import io
import json
import os
import re
from pathlib import Path

import cv2
import numpy as np

from apes_common.files import write_atomic
from object_recognition.clustering import IncrementalClusters

KEY = re.compile(r"^[A-Za-z0-9_.-]+$")  # a member key is a file name stem


class StoreError(ValueError):
    """A store that cannot be used: one line naming the folder and why."""


class UnknownStore:
    """folder: the store (created when missing); threshold, min_size: the clustering's (object_recognition.
    clustering.IncrementalClusters). A store built with another threshold or size is refused (StoreError), so it is
    never continued under other rules than it was built with."""

    def __init__(self, folder: str | Path, threshold: float, min_size: int):
        self.folder = Path(folder)
        self.journal = self.folder / "journal.jsonl"
        (self.folder / "crops").mkdir(parents=True, exist_ok=True)
        self.clusters = IncrementalClusters(threshold, min_size)
        if self.journal.is_file():
            self._replay()
        else:
            header = {"threshold": self.clusters.threshold, "min_size": self.clusters.min_size}
            write_atomic(self.journal, json.dumps(header) + "\n")

    def _replay(self) -> None:
        lines = self.journal.read_text().split("\n")
        try:
            header = json.loads(lines[0])
            rules = (float(header["threshold"]), int(header["min_size"]))
        except (ValueError, KeyError, TypeError, IndexError) as err:
            raise StoreError(f"{self.journal}: not a store's journal ({err}); left as it is") from None
        if rules != (self.clusters.threshold, self.clusters.min_size):
            raise StoreError(
                f"{self.journal}: built with threshold {rules[0]} and cluster size {rules[1]}, not "
                f"{self.clusters.threshold} and {self.clusters.min_size}"
            )
        body = lines[1:]
        for n, line in enumerate(body):
            if not line:
                continue
            try:
                entry = json.loads(line)
                key, k = str(entry["key"]), int(entry["cluster"])
                feature = np.load(self.feature_path(key))
            except (ValueError, KeyError, TypeError, OSError) as err:
                if n >= len(body) - 2:  # the last line, cut short by a kill: its candidate never counted
                    break
                raise StoreError(f"{self.journal}: line {n + 2} unreadable ({err}); left as it is") from None
            if not 0 <= k <= len(self.clusters.clusters):
                raise StoreError(f"{self.journal}: line {n + 2} names cluster {k} of {len(self.clusters.clusters)}")
            self.clusters.put(k, feature, key)

    @classmethod
    def existing(cls, folder: str | Path) -> UnknownStore:
        """A store as it was built (its journal's threshold and cluster size); StoreError when folder holds none."""
        journal = Path(folder) / "journal.jsonl"
        try:
            header = json.loads(journal.read_text().split("\n", 1)[0])
            return cls(folder, float(header["threshold"]), int(header["min_size"]))
        except FileNotFoundError:
            raise StoreError(f"{folder}: no store of unknown candidates (no journal.jsonl)") from None
        except (ValueError, KeyError, TypeError) as err:
            raise StoreError(f"{journal}: not a store's journal ({err}); left as it is") from None

    def listing(self) -> list[dict]:
        """Each cluster: index, size, status (complete: ready to become a class; open: still growing)."""
        return [
            {"cluster": k, "size": c.size, "status": "complete" if c.complete else "open"}
            for k, c in enumerate(self.clusters.clusters)
        ]

    def crop_path(self, key: str) -> Path:
        return self.folder / "crops" / f"{key}.png"

    def feature_path(self, key: str) -> Path:
        return self.folder / "crops" / f"{key}.npy"

    def add(self, crop_rgb: np.ndarray, feature, key: str) -> tuple[int, bool]:
        """Store one unknown candidate's crop (RGB uint8) and feature under key and cluster it; returns (cluster,
        whether it became complete). A key already stored, or not a plain file stem, or a bad crop is a ValueError
        and changes nothing."""
        if not KEY.match(str(key)):
            raise ValueError(f"key {key!r} is not a file name stem (letters, digits, _ . -)")
        if self.crop_path(key).exists():  # every member has its crop (written before its journal line)
            raise ValueError(f"key {key!r} is stored already")
        crop = np.asarray(crop_rgb)
        if crop.ndim != 3 or crop.shape[2] != 3 or crop.dtype != np.uint8 or crop.size == 0:
            raise ValueError(f"a crop is an RGB uint8 image, got {crop.dtype} {crop.shape}")
        vec = np.asarray(feature, dtype=np.float32).reshape(-1)
        if not np.all(np.isfinite(vec)):
            raise ValueError("the feature has non-finite values")
        ok, png = cv2.imencode(".png", cv2.cvtColor(crop, cv2.COLOR_RGB2BGR))
        if not ok:
            raise ValueError("the crop could not be encoded as PNG")
        buf = io.BytesIO()
        np.save(buf, vec)
        write_atomic(self.crop_path(key), png.tobytes())  # the files first: a journalled member has them
        write_atomic(self.feature_path(key), buf.getvalue())
        k, done = self.clusters.add(vec, key)
        with self.journal.open("a") as f:
            f.write(json.dumps({"key": key, "cluster": k}) + "\n")
            f.flush()
            os.fsync(f.fileno())
        return k, done

    def members(self, cluster: int) -> list[Path]:
        """The crops of a cluster, in the order they came."""
        return [self.crop_path(m) for m in self.clusters.clusters[cluster].members]


def montage(paths, tile: int = 64, columns: int = 10) -> np.ndarray:
    """The crops of paths as one RGB image, tile x tile pixels each (aspect kept, on black), columns a row, in
    order (the thesis's Fig. 4.4); a crop that cannot be read is a grey tile."""
    paths = list(paths)
    rows = max(1, -(-len(paths) // columns))
    out = np.zeros((rows * tile, min(columns, max(1, len(paths))) * tile, 3), np.uint8)
    for n, path in enumerate(paths):
        img = cv2.imread(str(path))
        cell = np.full((tile, tile, 3), 96, np.uint8)
        if img is not None:
            h, w = img.shape[:2]
            f = tile / max(h, w)
            small = cv2.resize(img, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
            cell[:] = 0
            y, x = (tile - small.shape[0]) // 2, (tile - small.shape[1]) // 2
            cell[y : y + small.shape[0], x : x + small.shape[1]] = cv2.cvtColor(small, cv2.COLOR_BGR2RGB)
        r, c = divmod(n, columns)
        out[r * tile : (r + 1) * tile, c * tile : (c + 1) * tile] = cell
    return out
