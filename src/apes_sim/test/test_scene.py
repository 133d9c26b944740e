"""Scene files: the bundled scenes, defaults, and one-line errors that name the file and the key."""

from __future__ import annotations

import copy
import dataclasses
import math

import pytest
import yaml

from apes_common.geometry import PinholeCamera
from apes_sim.models import BUILTIN_MODELS, builtin_parts, model_bounds
from apes_sim.scene import SceneError, bundled_scenes, load_scene, parse_scene

ROOM_LABELS = {"floor", "ceiling", "wall"}

GOOD = {
    "name": "tiny",
    "room": {"size_m": [4.0, 3.0, 2.5]},
    "objects": [
        {"label": "table", "model": "table/table.urdf", "xyz": [1.0, 0.0, 0.0], "yaw_deg": 90},
        {"label": "chair", "model": "builtin:chair", "xyz": [0.8, 0.8, 0.0], "rgb": [0.6, 0.3, 0.1]},
    ],
    "base_points": [[0.0, 0.0, 0], [0.5, -0.5, 30]],
    "camera": {"width": 160, "height": 120, "hfov_deg": 58, "vfov_deg": 45, "rate_hz": 10},
    "head": {"height_m": 0.8, "pan_limits_deg": [-90, 90], "tilt_limits_deg": [-60, 60]},
    "seed": 3,
}


def write(tmp_path, doc, name="scene.yaml"):
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc), encoding="utf-8")
    return path


def edited(edit):
    doc = copy.deepcopy(GOOD)
    edit(doc)
    return doc


def test_bundled_scenes_load_with_clutter_and_base_points():
    assert {"lab", "lounge"} <= set(bundled_scenes())
    for name in ("lab", "lounge"):
        scene = load_scene(name)
        assert scene.name == name
        clutter = [o for o in scene.objects if o.label not in ROOM_LABELS]
        assert len(clutter) >= 15, name
        assert len(scene.base_points) >= 2
        assert 0.6 <= scene.head.height_m <= 1.2
    lab_labels = {o.label for o in load_scene("lab").objects}
    assert {"table", "chair", "monitor", "bookshelf", "window", "mug", "robot"} <= lab_labels
    lab_robots = {o.model for o in load_scene("lab").objects if o.label == "robot"}
    assert lab_robots == {"r2d2.urdf", "husky/husky.urdf", "racecar/racecar.urdf"}
    lounge_labels = {o.label for o in load_scene("lounge").objects}
    assert {"chair", "table", "sofa", "bookshelf", "door", "window", "plant"} <= lounge_labels


def test_any_file_in_the_schema_loads_with_its_values(tmp_path):
    scene = load_scene(write(tmp_path, GOOD))
    assert scene.name == "tiny"
    assert scene.room.size_m == (4.0, 3.0, 2.5)
    assert scene.objects[0].model_path.endswith("table/table.urdf")
    assert scene.objects[0].yaw_deg == 90.0 and scene.objects[0].builtin is None
    assert scene.objects[1].builtin == "chair" and scene.objects[1].rgb == (0.6, 0.3, 0.1)
    assert [(b.x, b.y, b.heading_deg) for b in scene.base_points] == [(0, 0, 0), (0.5, -0.5, 30)]
    assert scene.camera.pinhole() == PinholeCamera.from_fov(160, 120, 58, 45)
    assert scene.head.tilt_limits_deg == (-60.0, 60.0)
    assert scene.seed == 3


def test_optional_keys_take_the_documented_defaults(tmp_path):
    doc = {
        "name": "bare",
        "room": {"size_m": [3, 3, 2.5]},
        "objects": [{"label": "box", "model": "builtin:box", "xyz": [1, 0, 0]}],
        "base_points": [[0, 0, 0]],
    }
    scene = load_scene(write(tmp_path, doc))
    assert scene.camera.pinhole() == PinholeCamera.xtion()
    assert scene.camera.rate_hz == 10.0
    assert scene.head.height_m == 0.6
    assert scene.head.pan_limits_deg == (-90.0, 90.0) and scene.head.tilt_limits_deg == (-90.0, 90.0)
    assert scene.seed == 0
    obj = scene.objects[0]
    assert (obj.scale, obj.yaw_deg, obj.rgb, obj.texture, obj.size_m) == (1.0, 0.0, None, None, None)


def test_scene_is_frozen():
    scene = load_scene("lab")
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.name = "x"
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.objects[0].xyz = (0, 0, 0)


def test_relative_model_paths_resolve_next_to_the_scene_file(tmp_path):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "tri.obj").write_text("v 0 0 0\nv 0.3 0 0\nv 0 0 0.3\nf 1 2 3\n")
    doc = edited(lambda d: d["objects"].append({"label": "thing", "model": "models/tri.obj", "xyz": [1, 1, 0]}))
    scene = load_scene(write(tmp_path, doc))
    assert scene.objects[-1].model_path == str((tmp_path / "models" / "tri.obj").resolve())


def _set(path, value):
    def edit(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return edit


def _delete(path):
    def edit(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return edit


BAD = [
    # (case, edit, key path the message must name, words it must contain)
    ("unknown top-level key", _set(["colour"], "red"), "colour", "unknown key"),
    ("unknown key in room", _set(["room", "height"], 3), "room.height", "unknown key"),
    ("unknown key in an object", _set(["objects", 1, "mass"], 2.0), "objects[1].mass", "unknown key"),
    ("unknown key in camera", _set(["camera", "fps"], 30), "camera.fps", "unknown key"),
    ("unknown key in head", _set(["head", "pan_limit_deg"], [0, 1]), "head.pan_limit_deg", "unknown key"),
    ("missing name", _delete(["name"]), "name", "missing required key"),
    ("missing room size", _delete(["room", "size_m"]), "room.size_m", "missing required key"),
    ("missing object xyz", _delete(["objects", 0, "xyz"]), "objects[0].xyz", "missing required key"),
    ("missing base points", _delete(["base_points"]), "base_points", "missing required key"),
    ("unknown builtin", _set(["objects", 1, "model"], "builtin:spaceship"), "objects[1].model", "unknown builtin"),
    ("missing data file", _set(["objects", 0, "model"], "nothere/gone.urdf"), "objects[0].model", "not found"),
    ("not a model file", _set(["objects", 0, "model"], "table/table.png"), "objects[0].model", "neither"),
    ("string for a number", _set(["objects", 0, "yaw_deg"], "abc"), "objects[0].yaw_deg", "expected a number"),
    ("bool for a number", _set(["objects", 0, "scale"], True), "objects[0].scale", "expected a number"),
    ("string for a list", _set(["objects", 0, "xyz"], "1 2 0"), "objects[0].xyz", "expected a list"),
    ("float for an integer", _set(["camera", "width"], 160.5), "camera.width", "expected an integer"),
    ("mapping expected", _set(["room"], [4, 3, 2.5]), "room", "expected a mapping"),
    ("short xyz", _set(["objects", 0, "xyz"], [1.0, 0.0]), "objects[0].xyz", "expected 3 numbers, got 2"),
    ("long base point", _set(["base_points", 1], [0, 0, 0, 1]), "base_points[1]", "expected 3 numbers, got 4"),
    ("short rgb", _set(["objects", 1, "rgb"], [1, 0]), "objects[1].rgb", "expected 3 numbers"),
    ("negative room size", _set(["room", "size_m"], [-4.0, 3.0, 2.5]), "room.size_m[0]", "must be > 0"),
    ("zero scale", _set(["objects", 0, "scale"], 0), "objects[0].scale", "must be > 0"),
    ("negative size_m", _set(["objects", 1, "size_m"], [0.5, -0.5, 1]), "objects[1].size_m[1]", "must be > 0"),
    ("negative head height", _set(["head", "height_m"], -0.5), "head.height_m", "must be > 0"),
    ("rgb above 1", _set(["objects", 1, "rgb"], [0.2, 0.3, 1.5]), "objects[1].rgb[2]", "must be <= 1"),
    ("rgb below 0", _set(["objects", 1, "rgb"], [-0.1, 0.3, 0.5]), "objects[1].rgb[0]", "must be >= 0"),
    ("nan", _set(["objects", 0, "yaw_deg"], math.nan), "objects[0].yaw_deg", "finite"),
    ("infinity in a list", _set(["objects", 0, "xyz"], [1.0, math.inf, 0.0]), "objects[0].xyz[1]", "finite"),
    ("inverted limits", _set(["head", "tilt_limits_deg"], [30, -30]), "head.tilt_limits_deg", "above"),
    ("tilt limit past vertical", _set(["head", "tilt_limits_deg"], [-100, 60]), "head.tilt_limits_deg[0]", ">="),
    ("unknown texture", _set(["objects", 1, "texture"], "marble"), "objects[1].texture", "unknown texture"),
    ("size of a model file", _set(["objects", 0, "size_m"], [1, 1, 1]), "objects[0].size_m", "only builtin"),
    ("object outside the room", _set(["objects", 1, "xyz"], [5.0, 0.0, 0.0]), "objects[1].xyz", "outside"),
    ("base point outside", _set(["base_points", 0], [0.0, 9.0, 0]), "base_points[0]", "outside"),
    ("head above ceiling", _set(["head", "height_m"], 3.0), "head.height_m", "ceiling"),
    ("no base points", _set(["base_points"], []), "base_points", "non-empty"),
    ("negative seed", _set(["seed"], -1), "seed", ">= 0"),
    ("empty label", _set(["objects", 0, "label"], ""), "objects[0].label", "non-empty string"),
]


@pytest.mark.parametrize(("case", "edit", "key", "words"), BAD, ids=[b[0] for b in BAD])
def test_bad_scene_is_one_line_error_naming_file_and_key(tmp_path, case, edit, key, words):
    path = write(tmp_path, edited(edit), "broken_scene.yaml")
    with pytest.raises(SceneError) as err:
        load_scene(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {key}: "), msg
    assert words in msg, msg


def test_error_message_format_is_exact(tmp_path):
    path = write(tmp_path, edited(_set(["objects", 0, "yaw_deg"], "abc")), "lab.yaml")
    with pytest.raises(SceneError) as err:
        load_scene(path)
    assert str(err.value) == f"{path}: objects[0].yaw_deg: expected a number, got 'abc'"


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("name: x\nroom: {size_m: [1, 2, 3]\n", "invalid YAML"),
        ("name: x\nname: y\nroom: {size_m: [3, 3, 3]}\nobjects: []\nbase_points: [[0, 0, 0]]\n", "duplicate key"),
        ("- just\n- a list\n", "expected a mapping"),
        ("", "expected a mapping"),
    ],
    ids=["syntax", "duplicate key", "not a mapping", "empty"],
)
def test_unparsable_files_are_one_line_errors(tmp_path, text, words):
    path = write(tmp_path, text, "odd.yaml")
    with pytest.raises(SceneError) as err:
        load_scene(path)
    assert "\n" not in str(err.value)
    assert str(err.value).startswith(f"{path}: ") and words in str(err.value)


def test_unknown_bundled_name_and_missing_file_are_errors(tmp_path):
    with pytest.raises(SceneError, match="no such bundled scene"):
        load_scene("kitchen")
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(tmp_path / "absent.yaml")


def test_parse_scene_names_its_source_in_errors():
    with pytest.raises(SceneError, match=r"^inline: objects\[0\]\.label: missing required key$"):
        parse_scene(edited(_delete(["objects", 0, "label"])), "inline")


@pytest.mark.parametrize("name", sorted(BUILTIN_MODELS))
def test_builtin_models_stand_on_the_floor_and_stretch_to_size(name):
    parts = builtin_parts(name)
    lo, hi = model_bounds(parts)
    assert lo[2] == pytest.approx(0.0, abs=0.05) and hi[2] > 0.05
    lo2, hi2 = model_bounds(builtin_parts(name, scale=2.0))
    assert hi2 - lo2 == pytest.approx(2.0 * (hi - lo))
    # Boxes stretch exactly; round parts stay round, so models with them only come close.
    only_boxes = all(p.shape == "box" for p in parts)
    lo3, hi3 = model_bounds(builtin_parts(name, size_m=(0.8, 0.9, 1.1)))
    assert hi3 - lo3 == pytest.approx([0.8, 0.9, 1.1], rel=1e-9 if only_boxes else 0.2)
