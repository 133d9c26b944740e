"""Dataset capture in simulation (apes_eval.dataset) on a tiny scene of plain objects."""

import json
import math
import shutil
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest
from tiny_scene import with_base_points

from apes_eval.dataset import (
    MANIFEST,
    SURFACE_LABELS,
    UNKNOWN,
    _candidate_objects,
    add_view_sizes,
    capture,
    read_manifest,
    sweep_path,
    sweep_rows_deg,
)
from apes_sim.scene import load_scene
from apes_sim.world import SimWorld
from attentive_robot.discovery.pipeline import DiscoveryParams, DiscoveryPipeline

TINY_SCENE = with_base_points("[[0.0, 0.0, 0], [0.3, 0.4, 15]]")
RGB = {"red": (0.9, 0.1, 0.1), "blue": (0.1, 0.2, 0.9), "green": (0.1, 0.8, 0.2)}
CAP = 10
# Segment at the camera's own size and sweep at 3 deg per frame: a fast run.
KW = dict(
    discovery_params=DiscoveryParams(working_width=160, working_height=120),
    step_deg=3.0,
    every=2,
    per_class=CAP,
    seed=7,
)


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "tiny.yaml"
    path.write_text(TINY_SCENE)
    return path


@pytest.fixture(scope="module")
def captured(scene_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("dataset") / "ds"
    summary = capture(scene_file, out, [0], **KW)
    return out, summary


def files_on_disk(out: Path) -> set[str]:
    return {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file() and p.name != MANIFEST}


def rgb_of(path: Path) -> np.ndarray:
    return cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def centre_mean(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[:2]
    return img[int(h * 0.4) : int(h * 0.6) + 1, int(w * 0.4) : int(w * 0.6) + 1].reshape(-1, 3).mean(axis=0)


def chromaticity(rgb) -> np.ndarray:
    rgb = np.asarray(rgb, float)
    return rgb / rgb.sum()


def test_sweep_covers_the_tilt_limits_from_rows_within_them():
    sc = load_scene("lab")  # tilt limits +-60, vfov 45
    rows = sweep_rows_deg(sc.head.tilt_limits_deg, sc.camera.vfov_deg)
    assert rows == sorted(rows, reverse=True) and len(rows) >= 2
    assert rows[0] + 22.5 == pytest.approx(60.0) and rows[-1] - 22.5 == pytest.approx(-60.0)
    assert max(np.diff(rows[::-1])) < 45.0  # neighbouring rows' images overlap
    path = np.degrees(sweep_path(sc, step_deg=2.0))
    assert path[:, 0].min() == pytest.approx(-90.0) and path[:, 0].max() == pytest.approx(90.0)
    assert -60.0 < path[:, 1].min() and path[:, 1].max() < 60.0
    step = np.hypot(*np.diff(path, axis=0).T)
    assert np.all(step <= 2.0 + 1e-6)
    assert sweep_rows_deg((-10, 10), 45.0) == [0.0]  # less than one image of tilt: one row in the middle


def test_candidate_labelling_is_the_mask_iou_definition(scene_file):
    with SimWorld(scene_file) as world:
        pipeline = DiscoveryPipeline(KW["discovery_params"], world.camera)
        path = sweep_path(world.scene, 12, 3.0)
        n_ids = len(world.objects())
        checked = 0
        for i, (pan, tilt) in enumerate(path):
            fr = world.render(pan, tilt)
            res = pipeline.process(fr.rgb, fr.pan, fr.tilt, stamp=i / 10)
            got = _candidate_objects(res, fr.instance.ravel().astype(np.int64) + 1, n_ids, 0.5)
            for k, c in enumerate(res.candidates):
                m = c.mask()
                ious = [(m & (fr.instance == j)).sum() / max(1, (m | (fr.instance == j)).sum()) for j in range(n_ids)]
                j = int(np.argmax(ious))
                assert got[k] == (j if ious[j] >= 0.5 else -1)
                checked += 1
    assert checked > 0


def test_folders_are_the_object_labels_and_unknown_and_match_the_manifest(captured):
    out, summary = captured
    assert {p.name for p in out.iterdir() if p.is_dir()} == {"red", "blue", "green", UNKNOWN}
    records = read_manifest(out)
    assert {r["file"] for r in records} == files_on_disk(out)
    assert len(records) == summary["crops"] == sum(summary["per_class"].values())
    assert summary["per_class"] == dict(Counter(r["label"] for r in records))
    assert summary["scene"] == "tiny" and summary["base_points"] == [0] and summary["out"] == str(out)
    for r in records:
        assert r["file"].startswith(f"{r['label']}/tiny_bp0_f") and f"_{r['source']}_" in r["file"]
        assert r["source"] in ("gt", "cand", "part", "surface")
        img = cv2.imread(str(out / r["file"]))
        assert img is not None and img.shape[0] == img.shape[1] <= 256
    assert {r["source"] for r in records} == {"gt", "cand", "part", "surface"}


def test_gt_crops_show_their_object(captured):
    out, _ = captured
    gts = [r for r in read_manifest(out) if r["source"] == "gt"]
    assert {r["label"] for r in gts} == set(RGB)
    for r in gts:
        assert r["object_label"] == r["label"] and r["object_id"] >= 0
        mean = centre_mean(rgb_of(out / r["file"]))
        assert np.abs(chromaticity(mean) - chromaticity(RGB[r["label"]])).max() < 0.1, (r, mean)


def test_surfaces_parts_and_missed_candidates_go_to_unknown(captured):
    out, _ = captured
    records = read_manifest(out)
    surfaces = [r for r in records if r["source"] == "surface"]
    assert surfaces
    for r in surfaces:
        assert r["label"] == UNKNOWN and r["object_label"] in SURFACE_LABELS
        mean = centre_mean(rgb_of(out / r["file"]))
        assert mean.max() - mean.min() < 25, (r, mean)  # a grey room surface, not a coloured object
    assert all(r["label"] == UNKNOWN for r in records if r["source"] == "part")
    for r in records:
        if r["source"] == "cand":
            whole = r["object_label"] in RGB
            assert r["label"] == (r["object_label"] if whole else UNKNOWN)
            assert (r["object_id"] >= 0) == (r["object_label"] != "")


def test_the_per_class_cap_holds(captured):
    out, summary = captured
    counts = Counter(r["label"] for r in read_manifest(out))
    assert max(counts.values()) == CAP  # reached (the sweep yields more than CAP crops of some class) ...
    assert all(n <= CAP for n in counts.values())  # ... and never exceeded
    assert summary["per_class_cap"] == CAP


def test_the_same_seed_gives_the_same_files(captured, scene_file, tmp_path):
    out, _ = captured
    again = tmp_path / "again"
    capture(scene_file, again, [0], **KW)
    assert files_on_disk(again) == files_on_disk(out)
    for rel in files_on_disk(out):
        assert (again / rel).read_bytes() == (out / rel).read_bytes()
    assert (again / MANIFEST).read_bytes() == (out / MANIFEST).read_bytes()


def test_a_recapture_replaces_its_records_and_labels_outside_classes_are_unknown(captured, scene_file, tmp_path):
    out = tmp_path / "ds"
    shutil.copytree(captured[0], out)
    # No cap here: under one, which of the unknown class's crops are kept (the green object's or the walls') is chance.
    summary = capture(scene_file, out, [0], classes=["red", "blue"], **{**KW, "per_class": 10**4})
    records = read_manifest(out)
    assert len(records) == summary["crops"]  # replaced, not added to
    assert {r["file"] for r in records} == files_on_disk(out)  # the files of the replaced records are gone
    assert {p.name for p in out.iterdir() if p.is_dir()} == {"red", "blue", UNKNOWN}  # green/ left empty: removed
    green = [r for r in records if r["object_label"] == "green" and r["source"] in ("gt", "cand")]
    assert green and all(r["label"] == UNKNOWN for r in green)
    assert summary["dataset_per_class"] == summary["per_class"]


def test_another_base_point_adds_to_the_dataset(captured, scene_file, tmp_path):
    out = tmp_path / "ds"
    shutil.copytree(captured[0], out)
    before = read_manifest(out)
    summary = capture(scene_file, out, [1], **KW)
    records = read_manifest(out)
    assert [r for r in records if r["base_point"] == 0] == before
    assert len(records) == len(before) + summary["crops"] == summary["dataset_crops"]
    assert {r["file"] for r in records} == files_on_disk(out)
    assert all(r["file"].split("/")[1].startswith("tiny_bp1_") for r in records if r["base_point"] == 1)


def test_the_summary_counts_what_was_written(scene_file, tmp_path):
    out = tmp_path / "summary"
    summary = capture(scene_file, out, [1], frames=24, every=6, per_class=4, seed=1)
    assert summary["frames"] == 24 and summary["base_points"] == [1] and summary["crops"] > 0
    assert summary["crops"] == len(read_manifest(out)) and all(n <= 4 for n in summary["per_class"].values())


@pytest.mark.parametrize(
    "scene, kwargs",
    [
        ("no_such_scene", {}),
        ("{scene}", {"base_points": [5]}),
        ("{scene}", {"per_class": 0}),
    ],
)
def test_bad_inputs_raise_before_anything_is_written(scene, kwargs, scene_file, tmp_path):
    out = tmp_path / "never"
    with pytest.raises(ValueError) as err:
        capture(scene.format(scene=scene_file), out, **kwargs)
    assert len(str(err.value).strip().splitlines()) == 1
    assert not out.exists()


def test_an_unwritable_out_is_an_error(scene_file, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    for out in (blocker, blocker / "below"):
        with pytest.raises((ValueError, OSError)):  # input errors of the CLI contract
            capture(scene_file, out, frames=2)
    assert blocker.read_text() == "not a folder"


def test_a_foreign_manifest_is_refused_untouched(scene_file, tmp_path):
    out = tmp_path / "ds"
    out.mkdir()
    (out / MANIFEST).write_text('{"not": "a list"}')
    with pytest.raises(ValueError, match="manifest"):
        capture(scene_file, out, [0], **KW)
    assert (out / MANIFEST).read_text() == '{"not": "a list"}' and files_on_disk(out) == set()


def test_sweep_path_default_is_one_pass(scene_file):
    sc = load_scene(scene_file)
    path = np.degrees(sweep_path(sc, step_deg=3.0))
    rows = sweep_rows_deg(sc.head.tilt_limits_deg, sc.camera.vfov_deg)
    length = len(rows) * 120.0 + rows[0] - rows[-1]
    assert len(path) == math.floor(length / 3.0) + 1
    assert path[0] == pytest.approx([60.0, rows[0]]) and path[-1][1] == pytest.approx(rows[-1])


def test_a_failed_commit_leaves_the_dataset_as_it_was(captured, scene_file, tmp_path, monkeypatch):
    import apes_eval.dataset as dataset

    out = tmp_path / "ds"
    shutil.copytree(captured[0], out)
    before = {rel: (out / rel).read_bytes() for rel in files_on_disk(out) | {MANIFEST}}
    real = dataset.write_atomic

    def failing(path, data):
        if Path(path).name == MANIFEST:
            raise OSError(28, "No space left on device")
        return real(path, data)

    monkeypatch.setattr(dataset, "write_atomic", failing)
    with pytest.raises(OSError):
        capture(scene_file, out, [1], **{**KW, "step_deg": 6.0})
    assert files_on_disk(out) | {MANIFEST} == set(before)
    assert all((out / rel).read_bytes() == data for rel, data in before.items())
    fresh = tmp_path / "fresh"
    with pytest.raises(OSError):
        capture(scene_file, fresh, [1], **{**KW, "step_deg": 6.0})
    assert not fresh.exists()


# The objects' sizes (tiny_scene): the larger side of the face the head sees, m.
FACE_M = {"red": 0.8, "blue": 0.9, "green": 0.6}


def test_view_sizes_are_the_objects_sizes_at_their_range(captured):
    out, _ = captured
    records = read_manifest(out)
    whole = [r for r in records if r["source"] == "gt" and r["label"] in FACE_M]
    assert whole and all("size_m" in r for r in whole)
    for label, face in FACE_M.items():
        sizes = [r["size_m"] for r in whole if r["label"] == label and 0 < r["bbox"][0] and r["bbox"][1] > 0]
        # the bbox also holds the sides the head sees of a box (0.4 m deep), and a view cut by the border is smaller
        assert 0.85 * face <= float(np.median(sizes)) <= 1.2 * face, (label, sizes)
    assert not any("size_m" in r for r in records if r["source"] in ("part", "surface"))


def test_dataset_sizes_renders_again_what_the_capture_measured(captured, scene_file, tmp_path):
    out, _ = captured
    copy = tmp_path / "ds"
    shutil.copytree(out, copy)
    records = read_manifest(copy)
    measured = {r["file"]: r.pop("size_m") for r in records if "size_m" in r}
    records.append({**records[0], "file": "red/other_bp0_f0000_gt_0.png", "scene": "other"})
    (copy / MANIFEST).write_text(json.dumps(records))
    summary = add_view_sizes(copy, [load_scene(scene_file)])
    assert (
        summary["sized"] == len(measured) and summary["scenes"] == ["tiny"] and summary["scenes_missing"] == ["other"]
    )
    again = {r["file"]: r.get("size_m") for r in read_manifest(copy)}
    for f, size in measured.items():
        assert again[f] == pytest.approx(size, abs=2e-4)
    assert again["red/other_bp0_f0000_gt_0.png"] is None  # a record of a scene not given is left as it was
    assert add_view_sizes(copy, [load_scene(scene_file)])["sized"] == 0  # nothing left to do
