"""SimWorld: rendering agrees with the camera model, ground truth agrees with the images, runs are repeatable."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
import yaml

from apes_common.geometry import PinholeCamera, direction_to_vector, directions_to_pixels
from apes_sim.bench import run_render_bench
from apes_sim.scene import SceneError, load_scene, parse_scene
from apes_sim.world import SimWorld, optical_rotation

MARKER_DIAMETER = 0.04


def marker_scene(points, base=(0.3, -0.2, 30.0), size=(6.0, 6.0, 3.0), head_height=1.0):
    """A bare room with small spheres centred at the given world points (xyz of a builtin is its lowest point)."""
    objects = [
        {
            "label": f"marker{i}",
            "model": "builtin:sphere",
            "xyz": [float(x), float(y), float(z) - MARKER_DIAMETER / 2],
            "size_m": [MARKER_DIAMETER] * 3,
            "rgb": [1.0, 0.9, 0.1],
        }
        for i, (x, y, z) in enumerate(points)
    ]
    doc = {
        "name": "markers",
        "room": {"size_m": list(size)},
        "objects": objects,
        "base_points": [list(base)],
        "camera": {"width": 160, "height": 120},
        "head": {"height_m": head_height, "tilt_limits_deg": [-60, 60]},
    }
    return parse_scene(doc, "markers")


def mask_centroid(mask):
    rows, cols = np.nonzero(mask)
    return cols.mean(), rows.mean(), rows.size


@pytest.fixture(scope="module")
def lab():
    with SimWorld("lab") as world:
        yield world


def test_optical_rotation_is_a_rotation_matching_geometry():
    for pan, tilt in [(0.0, 0.0), (0.7, -0.3), (-1.2, 0.9)]:
        r = optical_rotation(pan, tilt)
        assert r @ r.T == pytest.approx(np.eye(3), abs=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        assert r[:, 2] == pytest.approx(direction_to_vector(pan, tilt))  # optical z is the viewing direction
        assert r[2, 0] == pytest.approx(0.0, abs=1e-12)  # the image x axis stays level on a pan-tilt head


@pytest.mark.parametrize(
    ("width", "height", "hfov", "vfov"), [(160, 120, 58.0, 45.0), (201, 151, 70.0, 50.0)], ids=["xtion", "odd"]
)
def test_point_at_known_direction_appears_where_the_camera_model_predicts(width, height, hfov, vfov):
    # Target directions relative to the base, each seen from a head pose that puts it off-centre.
    cases = [
        ((0.0, 0.0), (0.10, 0.05)),
        ((0.5, 0.3), (0.62, 0.40)),
        ((-0.7, -0.4), (-0.55, -0.52)),
        ((1.2, 0.6), (1.35, 0.52)),
        ((-1.4, 0.2), (-1.25, 0.3)),
    ]
    base_x, base_y, heading_deg, head_h, distance = 0.3, -0.2, 30.0, 1.0, 1.5
    yaw = math.radians(heading_deg)
    turn = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    head = np.array([base_x, base_y, head_h])
    points = [head + distance * turn @ direction_to_vector(tp, tt) for _, (tp, tt) in cases]
    camera = PinholeCamera.from_fov(width, height, hfov, vfov)
    with SimWorld(marker_scene(points, base=(base_x, base_y, heading_deg), head_height=head_h)) as world:
        ids = {o.label: o.id for o in world.objects()}
        errors = []
        for i, ((pan, tilt), (tp, tt)) in enumerate(cases):
            frame = world.render(pan, tilt, camera)
            assert (frame.pan, frame.tilt) == (pan, tilt)
            u, v, front = directions_to_pixels(camera, tp, tt, pan, tilt)
            assert front and 5 < u < width - 5 and 5 < v < height - 5
            cu, cv, n = mask_centroid(frame.instance == ids[f"marker{i}"])
            assert n >= 5
            errors.append(math.hypot(cu - u, cv - v))
    assert max(errors) < 1.5, errors
    # Tighter on average: a half-pixel slip in the pixel-centre convention would show here.
    assert np.mean(errors) < 0.35, errors


def test_ground_truth_directions_agree_with_rendered_instances(lab):
    camera = lab.camera.scaled(320, 240)
    by_source = {o.source: o for o in lab.objects()}
    # Objects that are solid at the centre of their bounding box (no gaps between legs or shelves there).
    solid = [o for o in lab.objects() if o.label in {"bookshelf", "whiteboard", "picture", "window", "light"}]
    solid += [by_source["room.walls[1]"], by_source["room.walls[3]"]]
    assert len(solid) == 10
    lab.set_base_point(0)
    for obj in solid:
        pan, tilt = lab.clamp(*obj.direction)
        frame = lab.render(pan, tilt, camera)
        u, v, _ = directions_to_pixels(camera, *obj.direction, frame.pan, frame.tilt)
        assert 0 <= u < camera.width and 0 <= v < camera.height, obj
        assert frame.instance[int(round(float(v))), int(round(float(u)))] == obj.id, obj


@pytest.mark.parametrize("name", ["lab", "lounge"])
def test_every_bundled_object_is_big_enough_to_discover_from_some_base_point(name, lab):
    # Discovery only counts objects covering >= 0.5% of the image (docs/design.md, "Evaluation definitions"):
    # look straight at each one.
    world = lab if name == "lab" else SimWorld(name)
    try:
        camera = world.camera.scaled(160, 120)
        best = {}
        for bp in range(len(world.scene.base_points)):
            world.set_base_point(bp)
            for obj in world.objects():
                cover = float((world.render(*obj.direction, camera).instance == obj.id).mean())
                best[obj.label, obj.id] = max(best.get((obj.label, obj.id), 0.0), cover)
        small = {key: round(100 * c, 2) for key, c in best.items() if c < 0.005}
        assert not small, f"objects under 0.5% of the frame at every base point (percent): {small}"
    finally:
        world.set_base_point(0)
        if world is not lab:
            world.close()


def test_instance_ids_are_all_known_objects_and_room_surfaces_are_whole(lab):
    objects = {o.id: o for o in lab.objects()}
    assert len(objects) == len(lab.scene.objects) + 6
    labels = [o.label for o in objects.values()]
    assert labels.count("floor") == 1 and labels.count("ceiling") == 1 and labels.count("wall") == 4
    seen = set()
    camera = lab.camera.scaled(160, 120)
    for bp in range(len(lab.scene.base_points)):
        lab.set_base_point(bp)
        for pan, tilt in [(-1.2, -0.3), (-0.4, 0.0), (0.4, 0.2), (1.2, -0.5), (0.0, 1.0), (0.0, -1.0)]:
            frame = lab.render(pan, tilt, camera)
            assert frame.rgb.shape == (120, 160, 3) and frame.rgb.dtype == np.uint8
            assert frame.instance.shape == (120, 160) and frame.instance.dtype == np.int32
            assert frame.depth.shape == (120, 160)
            ids = set(np.unique(frame.instance).tolist())
            assert ids <= set(objects), ids - set(objects)
            assert -1 not in ids  # the closed room leaves no pixel empty
            seen |= ids
    # Most of the clutter shows up somewhere in this coarse sweep.
    clutter = [i for i, o in objects.items() if o.label not in {"floor", "ceiling", "wall"}]
    assert len(set(clutter) & seen) >= 0.7 * len(clutter)
    lab.set_base_point(0)


def test_floor_tiles_share_one_id_and_walls_are_textured():
    scene = marker_scene([], base=(0.0, 0.0, 0.0), size=(7.0, 5.0, 2.6))
    with SimWorld(scene) as world:
        ids = {o.source: o.id for o in world.objects()}
        assert world.body_count >= 6
        down = world.render(0.0, -1.0)
        floor = down.instance == ids["room.floor"]
        assert floor[60:].all()  # many 1 m tiles under the camera, one object
        ahead = world.render(0.0, 0.1)
        wall = ahead.instance == ids["room.walls[0]"]
        assert wall.mean() > 0.5
        grey = ahead.rgb[wall].astype(float).mean(axis=1)
        # Plaster texture and shading: not one flat colour, but far from noise.
        assert 0.3 < grey.std() < 12.0
        assert len(np.unique(grey)) > 5


def test_depth_is_metric_along_the_optical_axis():
    scene = marker_scene([], base=(0.0, 0.0, 0.0), size=(6.0, 6.0, 3.0))
    with SimWorld(scene) as world:
        frame = world.render(0.0, 0.0)
        # The +x wall's inner face is 3 m ahead; the centre pixel looks straight at it.
        assert frame.depth[60, 80] == pytest.approx(3.0, abs=0.01)


def test_rendering_is_deterministic_for_a_seed_and_textures_follow_it():
    scene = load_scene("lounge")
    camera = PinholeCamera.xtion().scaled(160, 120)
    views = [(0.3, -0.2), (-0.6, 0.1)]
    with SimWorld(scene) as a, SimWorld(scene) as b:
        for view in views:
            fa, fb = a.render(*view, camera), b.render(*view, camera)
            assert np.array_equal(fa.rgb, fb.rgb)
            assert np.array_equal(fa.instance, fb.instance)
    with SimWorld(scene, seed=scene.seed + 1) as c, SimWorld(scene) as a:
        fa, fc = a.render(*views[0], camera), c.render(*views[0], camera)
        assert np.array_equal(fa.instance, fc.instance)  # same geometry
        assert not np.array_equal(fa.rgb, fc.rgb)  # other wood grain, fabric, parquet


def test_any_scene_file_loads_and_renders(tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 -0.3 0\nv 0 0.3 0\nv 0 0 0.5\nvn -1 0 0\nf 1//1 3//1 2//1\n")
    doc = {
        "name": "custom",
        "room": {"size_m": [5.0, 4.0, 2.5], "floor_texture": "carpet", "wall_texture": "none"},
        "objects": [
            {"label": "table", "model": "table/table.urdf", "xyz": [1.5, 0.0, 0.0], "yaw_deg": 90},
            {"label": "mug", "model": "objects/mug.urdf", "xyz": [1.5, 0.2, 0.625], "scale": 2.0},
            {"label": "crate", "model": "builtin:box", "xyz": [1.2, -1.0, 0.0], "size_m": [0.5, 0.4, 0.3]},
            {"label": "shelf", "model": "kiva_shelf/model.sdf", "xyz": [-1.5, -0.5, 0.0]},
            {"label": "sign", "model": "tri.obj", "xyz": [2.0, 1.0, 0.0]},
            {"label": "sofa", "model": "builtin:sofa", "xyz": [0.5, 1.4, 0.0], "yaw_deg": -90, "texture": "none"},
        ],
        "base_points": [[0.0, 0.0, 0.0], [-0.5, 0.5, 90.0]],
        "camera": {"width": 96, "height": 72, "hfov_deg": 60, "vfov_deg": 46},
    }
    path = tmp_path / "custom.yaml"
    path.write_text(yaml.safe_dump(doc))
    with SimWorld(path) as world:
        objs = {o.label: o for o in world.objects()}
        # Models rest their lowest visual point at xyz z, whatever their own origin.
        assert objs["table"].aabb_min[2] == pytest.approx(0.0, abs=0.01)
        assert objs["table"].aabb_max[2] == pytest.approx(0.625, abs=0.01)  # legs count, not only the collider
        assert objs["mug"].aabb_min[2] == pytest.approx(0.625, abs=0.01)
        assert np.subtract(objs["crate"].aabb_max, objs["crate"].aabb_min) == pytest.approx([0.5, 0.4, 0.3])
        assert objs["sign"].aabb_max[2] == pytest.approx(0.5, abs=1e-6)
        assert objs["shelf"].aabb_min[2] == pytest.approx(0.0, abs=1e-6)
        frame = world.render(*objs["crate"].direction)
        assert frame.rgb.shape == (72, 96, 3)
        assert (frame.instance == objs["crate"].id).mean() > 0.05
        world.set_base_point(1)
        assert world.base_pose() == pytest.approx((-0.5, 0.5, math.pi / 2))
        sofa = next(o for o in world.objects() if o.label == "sofa")
        assert sofa.centroid == objs["sofa"].centroid and sofa.direction != objs["sofa"].direction
        frame = world.render(*sofa.direction)
        assert (frame.instance == objs["sofa"].id).mean() > 0.05


def test_model_file_pybullet_cannot_use_is_a_one_line_scene_error(tmp_path):
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='a'><visual>")
    doc = {
        "name": "broken",
        "room": {"size_m": [3.0, 3.0, 2.5]},
        "objects": [{"label": "thing", "model": "broken.urdf", "xyz": [1.0, 0.0, 0.0]}],
        "base_points": [[0.0, 0.0, 0.0]],
    }
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(SceneError) as err:
        SimWorld(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{path}: objects[0].model: cannot load 'broken.urdf'"), msg


def test_directions_follow_the_base_heading_and_head_limits():
    with SimWorld(marker_scene([(2.0, 1.0, 1.0)], base=(0.5, 0.5, 90.0))) as world:
        marker = world.objects()[0]
        # From (0.5, 0.5) heading +y, the marker at (2, 1) lies to the right: negative pan.
        expected_pan = math.atan2(-(2.0 - 0.5), 1.0 - 0.5)
        assert marker.direction[0] == pytest.approx(expected_pan)
        assert marker.direction[1] == pytest.approx(math.atan2(0.0, math.hypot(1.5, 0.5)), abs=1e-9)
        assert world.direction_of(world.world_point(0.3, -0.2, 2.5)) == pytest.approx((0.3, -0.2))
        frame = world.render(3.0, -2.0)
        assert (frame.pan, frame.tilt) == pytest.approx((math.pi / 2, -math.pi / 3))
        with pytest.raises(IndexError):
            world.set_base_point(1)
        with pytest.raises(ValueError):
            world.render(math.nan, 0.0)


def test_close_is_idempotent_and_releases_the_client():
    world = SimWorld(marker_scene([]))
    client = world._client
    world.close()
    world.close()
    assert not p.isConnected(physicsClientId=client)


def test_render_bench_reports_fps_against_the_bare_room():
    result = run_render_bench(seconds=0.6, width=80, height=60)
    assert result["width"] == 80 and result["height"] == 60 and result["scene"] == "lab"
    assert result["fps"] > 0 and result["frames"] >= 1 and result["room_only_fps"] > 0
    assert result["fps_ratio_vs_room_only"] == pytest.approx(result["fps"] / result["room_only_fps"], rel=0.01)
    assert result["objects"] == len(load_scene("lab").objects) + 6
