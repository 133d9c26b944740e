"""Random places: a valid scene (apes_sim.scene's format, unchanged) drawn from a seed, for measuring and training
recognition on places never seen.

A place is a room of random size, wall, floor and ceiling colours and materials and ceiling lights, furnished the
way rooms are: desks against a wall with monitors, a computer and a chair, a dining table with chairs around it, a
sofa with a coffee table before it, storage along the walls, pictures, windows, a whiteboard and a door on the
walls, and people, robots, a ball, a teddy, a duck and mugs where they stand or sit. Every class of the shipped
model appears at least once, several instances of the common ones; colours are drawn within each class's
plausible range (wood tones for tables, dark monitors, any colour for chairs and clothes), sizes within +-15 %.
Nothing overlaps: floor objects keep a footprint of their own, wall objects a span of their wall at their height.
Two or three base points stand in the free floor, apart from the furniture and each other.

The same seed gives the same place. `./apes scene random --seed N [--out FILE]`.
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from apes_sim.models import builtin_parts, model_bounds

# pybullet_data models by class: (file, scale, footprint half-size m, height m at that scale)
MODEL_FILES = {
    "robot": [
        ("r2d2.urdf", 0.8, 0.3, 0.9),
        ("husky/husky.urdf", 1.0, 0.55, 0.45),
        ("racecar/racecar.urdf", 1.5, 0.4, 0.3),
    ],
    "ball": [("soccerball.urdf", 0.3, 0.15, 0.3)],
    "teddy": [("teddy_vhacd.urdf", 5.0, 0.15, 0.4)],
    "duck": [("duck_vhacd.urdf", 4.0, 0.12, 0.2)],
    "mug": [("objects/mug.urdf", 2.2, 0.1, 0.2)],
}
CLEARANCE_M = 0.1  # free floor kept around every floor object
BASE_CLEARANCE_M = 0.9  # a base point stands this far from any object's footprint
WALL_GAP_M = 0.02  # between a wall and what stands or hangs at it


def _hsv(rng, h, s, v) -> list[float]:
    """An RGB colour drawn from hue, saturation and value ranges (each a (lo, hi) pair)."""
    hue = rng.uniform(*h) % 1.0
    return [round(float(c), 3) for c in colorsys.hsv_to_rgb(hue, rng.uniform(*s), rng.uniform(*v))]


def _wood(rng) -> list[float]:
    return _hsv(rng, (0.05, 0.11), (0.35, 0.65), (0.3, 0.8))


def _neutral(rng, v=(0.3, 0.95)) -> list[float]:
    return _hsv(rng, (0.0, 1.0), (0.0, 0.08), v)


def _any(rng, s=(0.25, 0.85), v=(0.2, 0.75)) -> list[float]:
    return _hsv(rng, (0.0, 1.0), s, v)


def _wood_or_neutral(rng) -> list[float]:
    return _wood(rng) if rng.random() < 0.6 else _neutral(rng)


# The colour range of each builtin model's main parts.
COLOURS = {
    "chair": _any,
    "table": _wood_or_neutral,
    "coffee_table": _wood_or_neutral,
    "monitor": lambda rng: _neutral(rng, (0.05, 0.25)),
    "bookshelf": _wood_or_neutral,
    "sofa": lambda rng: _any(rng, (0.2, 0.7), (0.2, 0.65)),
    "door": _wood_or_neutral,
    "window": lambda rng: _neutral(rng, (0.7, 1.0)),
    "cabinet": _wood_or_neutral,
    "person": _any,
    "box": lambda rng: _hsv(rng, (0.07, 0.1), (0.35, 0.55), (0.5, 0.75)),
    "plant": lambda rng: _hsv(rng, (0.02, 0.08), (0.0, 0.6), (0.35, 0.8)),
    "lamp": lambda rng: _neutral(rng, (0.8, 1.0)),
    "picture": lambda rng: _wood(rng) if rng.random() < 0.5 else _neutral(rng, (0.1, 0.7)),
    "whiteboard": lambda rng: _neutral(rng, (0.92, 1.0)),
    "bin": lambda rng: _any(rng, (0.0, 0.6), (0.15, 0.6)),
    "pc_tower": lambda rng: _neutral(rng, (0.1, 0.8)),
}


def _footprint(model: str, yaw_deg: float, scale: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(lo, hi) of a builtin model's footprint in the room's x, y at that yaw and scale, about its origin, and its
    height."""
    lo, hi = model_bounds(builtin_parts(model, scale=scale))
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    turned = corners @ np.array([[c, s], [-s, c]])
    return turned.min(axis=0), turned.max(axis=0), float(hi[2])


@dataclass
class _Room:
    """What is placed so far: floor rectangles and, per wall, spans along it with their height bands."""

    half: tuple[float, float]
    height: float
    floor: list[tuple[float, float, float, float]] = field(default_factory=list)  # x0, y0, x1, y1
    walls: dict[int, list[tuple[float, float, float, float]]] = field(default_factory=dict)  # s0, s1, z0, z1
    objects: list[dict[str, Any]] = field(default_factory=list)

    def floor_free(self, x0, y0, x1, y1) -> bool:
        hx, hy = self.half
        if x0 < -hx or x1 > hx or y0 < -hy or y1 > hy:
            return False
        c = CLEARANCE_M
        return all(x1 + c <= a or a1 + c <= x0 or y1 + c <= b or b1 + c <= y0 for a, b, a1, b1 in self.floor)

    def wall_free(self, wall: int, s0, s1, z0, z1) -> bool:
        return all(s1 <= a or a1 <= s0 or z1 <= b or b1 <= z0 for a, a1, b, b1 in self.walls.get(wall, []))

    def add(self, label, model, xyz, yaw_deg=0.0, scale=1.0, rgb=None, **extra) -> dict[str, Any]:
        obj = {"label": label, "model": model, "xyz": [round(float(v), 3) for v in xyz]}
        if yaw_deg:
            obj["yaw_deg"] = round(float(yaw_deg), 1)
        if scale != 1.0:
            obj["scale"] = round(float(scale), 3)
        if rgb is not None:
            obj["rgb"] = rgb
        obj.update(extra)
        self.objects.append(obj)
        return obj


# The four walls: the yaw that turns a model's front (+x) into the room, and how a position along the wall maps
# to the room's x, y (the wall's coordinate s runs along it).
_WALL_YAW = {0: 180.0, 1: 0.0, 2: -90.0, 3: 90.0}  # +x, -x, +y, -y walls


def _wall_point(room: _Room, wall: int, s: float, depth: float) -> tuple[float, float]:
    """The point `depth` metres into the room from wall `wall` at s along it."""
    hx, hy = room.half
    return {0: (hx - depth, s), 1: (-hx + depth, s), 2: (s, hy - depth), 3: (s, -hy + depth)}[wall]


def _wall_length(room: _Room, wall: int) -> float:
    return 2 * (room.half[1] if wall in (0, 1) else room.half[0])


class _Placer:
    def __init__(self, room: _Room, rng: np.random.Generator):
        self.room, self.rng = room, rng

    def scale(self) -> float:
        return float(self.rng.uniform(0.85, 1.15))

    def against_wall(self, label, model, along=False, z=0.0, tries=40, rgb=None, scale=None, mounted=False):
        """A builtin model at a random wall: its back to the wall (along: its long side along it), standing on the
        floor or hanging at height z (mounted: it takes no floor). Returns (object, wall, s) or None."""
        room, rng = self.room, self.rng
        scale = self.scale() if scale is None else scale
        for _ in range(tries):
            wall = int(rng.integers(4))
            yaw = _WALL_YAW[wall] + (90.0 if along else 0.0) + rng.uniform(-3, 3)
            lo, hi, height = _footprint(model, yaw, scale)
            # depth of the footprint into the room, and its span along the wall
            if wall in (0, 1):
                depth, span = (hi[0] if wall == 0 else -lo[0]), (lo[1], hi[1])
            else:
                depth, span = (hi[1] if wall == 2 else -lo[1]), (lo[0], hi[0])
            half_len = _wall_length(room, wall) / 2
            s = rng.uniform(-half_len - span[0] + 0.1, half_len - span[1] - 0.1)
            if s + span[0] < -half_len or s + span[1] > half_len:
                continue
            x, y = _wall_point(room, wall, s, depth + WALL_GAP_M)
            x0, y0, x1, y1 = x + lo[0], y + lo[1], x + hi[0], y + hi[1]
            z1 = z + height
            if z1 >= room.height or not room.wall_free(wall, s + span[0], s + span[1], z, z1):
                continue
            if not mounted and not room.floor_free(x0, y0, x1, y1):
                continue
            if not mounted:
                room.floor.append((x0, y0, x1, y1))
            room.walls.setdefault(wall, []).append((s + span[0], s + span[1], z, z1))
            colour = rgb if rgb is not None else COLOURS[model](rng)
            return room.add(label, f"builtin:{model}", (x, y, z), yaw, scale, colour), wall, s
        return None

    def on_floor(self, label, model, near=None, radius=None, tries=60, rgb=None, yaw=None, scale=None, file=None):
        """A model standing free on the floor (near: within `radius` of that point), its footprint kept free."""
        room, rng = self.room, self.rng
        for _ in range(tries):
            turn = float(rng.uniform(-180, 180)) if yaw is None else yaw
            if file is None:
                s = self.scale() if scale is None else scale
                lo, hi, _ = _footprint(model, turn, s)
            else:
                name, s0, half, _height = file
                s = s0 * float(rng.uniform(0.9, 1.1))
                half *= s / s0
                lo, hi = np.array([-half, -half]), np.array([half, half])
            if near is None:
                hx, hy = room.half
                x, y = rng.uniform(-hx - lo[0], hx - hi[0]), rng.uniform(-hy - lo[1], hy - hi[1])
            else:
                a, r = rng.uniform(0, 2 * math.pi), rng.uniform(0.0, radius)
                x, y = near[0] + r * math.cos(a), near[1] + r * math.sin(a)
            if not room.floor_free(x + lo[0], y + lo[1], x + hi[0], y + hi[1]):
                continue
            room.floor.append((x + lo[0], y + lo[1], x + hi[0], y + hi[1]))
            if file is None:
                colour = rgb if rgb is not None else COLOURS[model](rng)
                return room.add(label, f"builtin:{model}", (x, y, 0.0), turn, s, colour)
            return room.add(label, name, (x, y, 0.0), turn, s)
        return None

    def on_top(self, label, support: dict, file, top_m: float, rgb=None):
        """A small model file on a table or a cabinet, at its top, its footprint within the support's."""
        rng = self.rng
        name, s0, half, _height = file
        scale = s0 * float(rng.uniform(0.9, 1.1))
        half *= scale / s0
        model = support["model"][len("builtin:") :]
        lo, hi, _ = _footprint(model, support.get("yaw_deg", 0.0), support.get("scale", 1.0))
        lo, hi = lo + half, hi - half  # the item's centre keeps its footprint on the support
        x = support["xyz"][0] + rng.uniform(min(lo[0], 0.0), max(hi[0], 0.0))
        y = support["xyz"][1] + rng.uniform(min(lo[1], 0.0), max(hi[1], 0.0))
        extra = {"rgb": rgb} if rgb is not None else {}
        return self.room.add(label, name, (x, y, top_m), float(rng.uniform(-180, 180)), scale, **extra)


def random_scene(seed: int) -> dict[str, Any]:
    """The scene document (as apes_sim.scene.parse_scene reads it) of random place `seed` (module docstring)."""
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    rng = np.random.default_rng(seed)
    size = [round(float(rng.uniform(6.5, 9.5)), 2), round(float(rng.uniform(5.5, 7.5)), 2)]
    size.append(round(float(rng.uniform(2.6, 3.2)), 2))
    room = _Room((size[0] / 2, size[1] / 2), size[2])
    place = _Placer(room, rng)
    base_points = _base_points(room, rng, seed)  # first, so the furniture keeps clear of them
    reserved = list(room.floor)
    floor_texture = str(rng.choice(["linoleum", "parquet", "wood", "carpet"]))
    floor_rgb = _wood(rng) if floor_texture in ("parquet", "wood") else _any(rng, (0.0, 0.4), (0.3, 0.75))
    tops = []  # (support, height of its top): where small things may stand

    def mug_colour():
        return _any(rng, (0.0, 0.9), (0.2, 0.95))

    # Desks against the walls: monitors at their back, a chair before them, a computer beside.
    for _ in range(int(rng.integers(1, 3))):
        got = place.against_wall("table", "table", along=True)
        if got is None:
            continue
        desk, wall, _ = got
        top = 0.75 * desk.get("scale", 1.0)
        tops.append((desk, top))
        into = math.radians(_WALL_YAW[wall])  # the direction into the room
        monitors = int(rng.integers(1, 3))
        for k in range(monitors):
            offset = (k - (monitors - 1) / 2) * 0.6
            x = desk["xyz"][0] - math.sin(into) * offset - 0.15 * math.cos(into)
            y = desk["xyz"][1] + math.cos(into) * offset - 0.15 * math.sin(into)
            yaw = _WALL_YAW[wall] + rng.uniform(-12, 12)
            room.add("monitor", "builtin:monitor", (x, y, top), yaw, place.scale(), COLOURS["monitor"](rng))
        front = (desk["xyz"][0] + 0.8 * math.cos(into), desk["xyz"][1] + 0.8 * math.sin(into))
        place.on_floor("chair", "chair", near=front, radius=0.2)
        place.on_floor("computer", "pc_tower", near=(desk["xyz"][0], desk["xyz"][1]), radius=1.2)
    # A dining table with chairs around it (away from its sides by a chair's depth).
    table = place.on_floor("table", "table")
    if table is not None:
        tops.append((table, 0.75 * table.get("scale", 1.0)))
        for k in rng.permutation(4)[: int(rng.integers(2, 5))]:
            a = math.radians(table.get("yaw_deg", 0.0)) + k * math.pi / 2
            away = (0.7 if k % 2 == 0 else 0.4) * table.get("scale", 1.0) + 0.45
            near = (table["xyz"][0] + away * math.cos(a), table["xyz"][1] + away * math.sin(a))
            place.on_floor("chair", "chair", near=near, radius=0.1, yaw=math.degrees(a) + 180 + rng.uniform(-25, 25))
    # A sofa with a coffee table before it.
    got = place.against_wall("sofa", "sofa")
    if got is not None:
        sofa, wall, _ = got
        into = math.radians(_WALL_YAW[wall])
        near = (sofa["xyz"][0] + 1.05 * math.cos(into), sofa["xyz"][1] + 1.05 * math.sin(into))
        coffee = place.on_floor("table", "coffee_table", near=near, radius=0.15, yaw=_WALL_YAW[wall] + 90)
        if coffee is not None:
            tops.append((coffee, 0.42 * coffee.get("scale", 1.0)))
    # Storage along the walls.
    for _ in range(int(rng.integers(1, 3))):
        place.against_wall("bookshelf", "bookshelf")
    cabinet = place.against_wall("cabinet", "cabinet")
    if cabinet is not None:
        tops.append((cabinet[0], 0.9 * cabinet[0].get("scale", 1.0)))
    for model, label in (("box", "box"), ("bin", "bin"), ("plant", "plant"), ("person", "person")):
        for _ in range(int(rng.integers(1, 3))):
            place.on_floor(label, model)
    # On the walls.
    place.against_wall("door", "door")
    for _ in range(int(rng.integers(1, 4))):
        place.against_wall("window", "window", z=float(rng.uniform(0.8, 1.0)), mounted=True)
    for _ in range(int(rng.integers(1, 4))):
        place.against_wall("picture", "picture", z=float(rng.uniform(1.2, 1.6)), mounted=True)
    place.against_wall("whiteboard", "whiteboard", z=float(rng.uniform(0.8, 0.95)), mounted=True)
    # Lights on the ceiling.
    hx, hy = room.half
    for _ in range(int(rng.integers(1, 5))):
        x, y = rng.uniform(-hx + 0.7, hx - 0.7), rng.uniform(-hy + 0.7, hy - 0.7)
        yaw = float(rng.choice([0.0, 90.0]))
        room.add("light", "builtin:lamp", (x, y, size[2] - 0.06), yaw, 1.0, COLOURS["lamp"](rng))
    # Small things on the tables and the cabinet: mugs, a duck, a teddy.
    small = ["mug"] * int(rng.integers(1, 4)) + ["duck", "teddy"]
    for label in small:
        if tops:
            support, top = tops[int(rng.integers(len(tops)))]
            place.on_top(label, support, MODEL_FILES[label][0], top, mug_colour() if label == "mug" else None)
        else:
            place.on_floor(label, None, file=MODEL_FILES[label][0])
    # Robots and a ball on the floor.
    for _ in range(int(rng.integers(1, 3))):
        files = MODEL_FILES["robot"]
        place.on_floor("robot", None, file=files[int(rng.integers(len(files)))])
    place.on_floor("ball", None, file=MODEL_FILES["ball"][0])
    # Every class at least once: what the arrangement could not place stands on its own.
    placed = {o["label"] for o in room.objects}
    for label, put in _ON_ITS_OWN.items():
        if label not in placed:
            put(place)
    room.floor = [r for r in room.floor if r not in reserved]

    return {
        "name": f"random_{seed}",
        "room": {
            "size_m": size,
            "floor_rgb": floor_rgb,
            "wall_rgb": _hsv(rng, (0.0, 1.0), (0.02, 0.15), (0.75, 0.95)),
            "ceiling_rgb": _neutral(rng, (0.88, 0.97)),
            "floor_texture": floor_texture,
            "wall_texture": "plaster",
        },
        "objects": room.objects,
        "base_points": base_points,
        "camera": {"width": 640, "height": 480, "hfov_deg": 58, "vfov_deg": 45, "rate_hz": 10},
        "head": {"height_m": 0.9, "pan_limits_deg": [-90, 90], "tilt_limits_deg": [-60, 60]},
        "seed": int(seed),
    }


def _base_points(room: _Room, rng: np.random.Generator, seed: int) -> list[list[float]]:
    """Two or three points of the floor, 1.5 m apart and 1.5 m from the walls, each keeping BASE_CLEARANCE_M of
    floor free around it (reserved in room.floor before anything is placed)."""
    hx, hy = room.half
    want, points = int(rng.integers(2, 4)), []
    for _ in range(4000):
        if len(points) == want:
            break
        x, y = rng.uniform(-hx + 1.5, hx - 1.5), rng.uniform(-hy + 1.5, hy - 1.5)
        if all(math.hypot(x - p[0], y - p[1]) >= 1.5 for p in points):
            points.append([round(float(x), 2), round(float(y), 2), round(float(rng.uniform(-180, 180)), 1)])
    if len(points) < 2:
        raise ValueError(f"random place {seed}: no floor for two base points")
    c = BASE_CLEARANCE_M - CLEARANCE_M  # floor_free adds CLEARANCE_M
    room.floor.extend((x - c, y - c, x + c, y + c) for x, y, _ in points)
    return points


# How a class the arrangement left out is placed on its own.
_ON_ITS_OWN = {
    "table": lambda p: p.on_floor("table", "table"),
    "chair": lambda p: p.on_floor("chair", "chair"),
    "monitor": lambda p: p.on_floor("monitor", "monitor"),
    "computer": lambda p: p.on_floor("computer", "pc_tower"),
    "sofa": lambda p: p.against_wall("sofa", "sofa") or p.on_floor("sofa", "sofa"),
    "bookshelf": lambda p: p.against_wall("bookshelf", "bookshelf") or p.on_floor("bookshelf", "bookshelf"),
    "cabinet": lambda p: p.against_wall("cabinet", "cabinet") or p.on_floor("cabinet", "cabinet"),
    "door": lambda p: p.against_wall("door", "door", tries=200),
    "window": lambda p: p.against_wall("window", "window", z=0.9, mounted=True, tries=200),
    "picture": lambda p: p.against_wall("picture", "picture", z=1.4, mounted=True, tries=200),
    "whiteboard": lambda p: p.against_wall("whiteboard", "whiteboard", z=0.9, mounted=True, tries=200),
    "mug": lambda p: p.on_floor("mug", None, file=MODEL_FILES["mug"][0]),
    "duck": lambda p: p.on_floor("duck", None, file=MODEL_FILES["duck"][0]),
    "teddy": lambda p: p.on_floor("teddy", None, file=MODEL_FILES["teddy"][0]),
}


def write_random_scene(seed: int, out: str | Path) -> dict[str, Any]:
    """Write random place `seed` as a scene file at out (atomically), read it back as any scene is read, and
    return what it holds: the file, its objects per class and its base points."""
    import yaml

    from apes_common.files import write_atomic
    from apes_sim.scene import load_scene

    doc = random_scene(seed)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    header = f"# Random place {seed}, written by `./apes scene random --seed {seed}`: the same seed gives this file.\n"
    path = write_atomic(Path(out), header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120))
    scene = load_scene(path)
    classes: dict[str, int] = {}
    for o in scene.objects:
        classes[o.label] = classes.get(o.label, 0) + 1
    return {
        "scene": str(path),
        "seed": seed,
        "room_m": list(scene.room.size_m),
        "objects": len(scene.objects),
        "classes": dict(sorted(classes.items())),
        "base_points": len(scene.base_points),
    }
