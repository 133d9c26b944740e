"""The mission report opened in headless Chromium: every image of the page loads (issue: reports), and a broken
figure is caught."""

from collections import Counter

import numpy as np
from browser import broken_images

from apes_common.geometry import PinholeCamera
from apes_eval.mission_report import BasePointRecord, write_report
from apes_eval.stitching import EquirectMosaic
from spm.graph import SceneGraph


def _mission(out):
    records = []
    for b in (0, 1):
        mosaic = EquirectMosaic((-60.0, 60.0), (-40.0, 40.0), 0.5)
        frame = np.zeros((120, 160, 3), np.uint8)
        frame[:, :, b] = 200
        mosaic.add(frame, PinholeCamera.from_fov(160, 120, 58.0, 45.0), 0.0, 0.0)
        rec = BasePointRecord(b, mosaic, start=(0.0, 0.0))
        rec.fixations = [(0.3, 0.1), (-0.2, -0.1)]
        rec.sources = ["apf", "second_look"]
        rec.candidates = [4, 3]
        rec.seen = {1: (0.3, 0.1, 0.05, 0.01), 2: (-0.2, -0.1, 0.08, 0.02)}
        rec.objects = [(5, "chair", (0.3, 0.1))]
        records.append(rec)
    votes = [Counter(chair=2), Counter(unknown=1)]
    spm = SceneGraph(
        np.array([[0.3, 0.1], [-0.2, -0.1]]), ["chair", "unknown"], [2, 1], votes, [0.9, 0.5], None, {(0, 1)}
    )
    return write_report(out, "lab", records, 25.0, extra={"frames": 10}, spm=spm)


def test_every_image_of_the_report_loads_in_the_browser(tmp_path):
    summary = _mission(tmp_path)
    images, broken = broken_images(tmp_path / "report.html")
    names = {"panorama_scanpath_b0.png", "panorama_scanpath_b1.png", "apf_b0.png", "apf_b1.png", "spm_panorama.png"}
    assert names <= set(summary["outputs"])
    assert images == len(names) and broken == []


def test_a_broken_figure_is_caught(tmp_path):
    _mission(tmp_path)
    (tmp_path / "apf_b1.png").write_bytes(b"not a png")
    (tmp_path / "spm_panorama.png").unlink()
    images, broken = broken_images(tmp_path / "report.html")
    assert images == 5 and sorted(broken) == ["apf_b1.png", "spm_panorama.png"]
