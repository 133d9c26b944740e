"""Random places (apes_sim.random_scene): every one is a valid scene of the unchanged format, holds every class,
keeps its floor objects apart and its base points free, renders with ground truth, and the same seed gives the
same place."""

import math

import numpy as np
import pytest

from apes_sim.models import builtin_parts, model_bounds
from apes_sim.random_scene import BASE_CLEARANCE_M, MODEL_FILES, random_scene, write_random_scene
from apes_sim.scene import load_scene, parse_scene

# The classes of the shipped recognition model (its bundle's labels but unknown), written here independently.
CLASSES = {
    "ball", "bin", "bookshelf", "box", "cabinet", "chair", "computer", "door", "duck", "light", "monitor", "mug",
    "person", "picture", "plant", "robot", "sofa", "table", "teddy", "whiteboard", "window",
}  # fmt: skip
SEEDS = range(12)
ON_SOMETHING = {"monitor", "mug", "duck", "teddy"}  # may stand on a table or a cabinet
ON_WALL_OR_CEILING = {"window", "picture", "whiteboard", "light"}


def _footprint(obj):
    """The floor rectangle (x0, y0, x1, y1) an object of a parsed scene covers."""
    if obj.builtin is not None:
        lo, hi = model_bounds(builtin_parts(obj.builtin, scale=obj.scale))
        corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
        c, s = math.cos(math.radians(obj.yaw_deg)), math.sin(math.radians(obj.yaw_deg))
        xy = corners @ np.array([[c, s], [-s, c]]) + np.array(obj.xyz[:2])
        return (*xy.min(axis=0), *xy.max(axis=0))
    ((scale, half),) = {(f[1], f[2]) for files in MODEL_FILES.values() for f in files if f[0] == obj.model}
    half *= obj.scale / scale  # the footprint's half-size is given at the file's nominal scale
    return obj.xyz[0] - half, obj.xyz[1] - half, obj.xyz[0] + half, obj.xyz[1] + half


def _standing(scene):
    return [o for o in scene.objects if o.xyz[2] == 0.0 and o.label not in ON_WALL_OR_CEILING]


@pytest.mark.parametrize("seed", SEEDS)
def test_a_random_place_is_a_valid_scene_with_every_class(seed):
    scene = parse_scene(random_scene(seed), f"random {seed}")
    labels = [o.label for o in scene.objects]
    assert set(labels) == CLASSES
    assert len(labels) >= 25 and 2 <= len(scene.base_points) <= 3
    hx, hy = scene.room.size_m[0] / 2, scene.room.size_m[1] / 2
    for o in scene.objects:  # inside the room, the footprint too
        x0, y0, x1, y1 = _footprint(o)
        assert -hx - 1e-6 <= x0 and x1 <= hx + 1e-6 and -hy - 1e-6 <= y0 and y1 <= hy + 1e-6, o
        if o.xyz[2] > 0.0:
            assert o.label in ON_SOMETHING | ON_WALL_OR_CEILING, o


@pytest.mark.parametrize("seed", SEEDS)
def test_floor_objects_do_not_overlap_and_base_points_stand_free(seed):
    scene = parse_scene(random_scene(seed), f"random {seed}")
    rects = [_footprint(o) for o in _standing(scene)]
    for i, a in enumerate(rects):
        for b in rects[i + 1 :]:
            overlap_x = min(a[2], b[2]) - max(a[0], b[0])
            overlap_y = min(a[3], b[3]) - max(a[1], b[1])
            assert overlap_x <= 1e-6 or overlap_y <= 1e-6, (a, b)
    points = [(p.x, p.y) for p in scene.base_points]
    for x, y in points:
        for x0, y0, x1, y1 in rects:  # the distance from the point to the rectangle
            d = math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))
            assert d >= BASE_CLEARANCE_M - 1e-6
    assert all(math.dist(p, q) >= 1.5 for i, p in enumerate(points) for q in points[i + 1 :])


def test_the_same_seed_gives_the_same_place_and_others_differ():
    assert random_scene(7) == random_scene(7)
    docs = [random_scene(s) for s in (7, 8, 9)]
    assert docs[0]["room"] != docs[1]["room"] != docs[2]["room"]
    assert docs[0]["objects"] != docs[1]["objects"]
    with pytest.raises(ValueError, match="seed"):
        random_scene(-1)


def test_a_written_place_loads_and_renders_its_objects_with_ground_truth(tmp_path):
    from apes_sim.world import SimWorld

    summary = write_random_scene(3, tmp_path / "place.yaml")
    scene = load_scene(summary["scene"])
    assert summary["objects"] == len(scene.objects) and set(summary["classes"]) == CLASSES
    with SimWorld(scene) as world:
        truth = {o.id: o.label for o in world.objects()}
        assert CLASSES <= set(truth.values())
        seen = set()
        for b in range(len(scene.base_points)):
            world.set_base_point(b)
            for pan in (-60.0, 0.0, 60.0):
                frame = world.render(math.radians(pan), math.radians(-10.0))
                seen |= {truth[i] for i in np.unique(frame.instance) if i >= 0}
        assert len(seen & CLASSES) >= 10, seen  # most classes in view from the base points
