"""Builtin furniture, people and fixtures composed of boxes, cylinders and spheres.

pybullet_data has tables, mugs and robots but no chairs, monitors, sofas or rooms, so these are built here from
primitives. Every model is described in its own frame: origin at the centre of its footprint on the floor (z = 0 is
its lowest point), its front facing local +x. A scene's yaw_deg turns that front; size_m stretches the nominal size
per axis; scale multiplies both.

A part's `role` says which colour it takes: "main" parts take the scene object's rgb (or the model's default),
the rest keep their own colour (legs, screens, skin ...).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

_QUAT_IDENTITY = (0.0, 0.0, 0.0, 1.0)
# A cylinder lying along local y (pybullet cylinders run along z): a quarter turn about x.
_QUAT_ALONG_Y = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))


@dataclass(frozen=True)
class Part:
    """One primitive of a model, in the model frame.

    shape: "box", "cylinder" (axis along its local z) or "sphere"; size: full extents along the part's own x, y, z
    (a cylinder's first two are its diameter); quat: x, y, z, w, restricted to quarter turns so that per-axis
    stretching stays exact; texture: a name from textures.TEXTURES or None (boxes only: round primitives carry no
    texture coordinates); texture_once: the texture spans each face once instead of repeating every
    textures.TEXTURE_PERIODS metres.
    """

    shape: str
    size: tuple[float, float, float]
    pos: tuple[float, float, float]
    rgb: tuple[float, float, float]
    quat: tuple[float, float, float, float] = _QUAT_IDENTITY
    texture: str | None = None
    role: str = "fixed"
    texture_once: bool = False


def _box(size, pos, rgb=(0.5, 0.5, 0.5), texture=None, role="fixed") -> Part:
    return Part("box", tuple(size), tuple(pos), tuple(rgb), texture=texture, role=role)


def _cyl(diameter, length, pos, rgb=(0.5, 0.5, 0.5), quat=_QUAT_IDENTITY, role="fixed") -> Part:
    return Part("cylinder", (diameter, diameter, length), tuple(pos), tuple(rgb), quat=quat, role=role)


def _sphere(diameter, pos, rgb=(0.5, 0.5, 0.5), role="fixed") -> Part:
    return Part("sphere", (diameter, diameter, diameter), tuple(pos), tuple(rgb), role=role)


def _legs(dx: float, dy: float, height: float, thick: float, rgb, role="fixed") -> list[Part]:
    """Four square legs at (+-dx, +-dy) from the centre, standing on the floor."""
    return [
        _box((thick, thick, height), (sx * dx, sy * dy, height / 2), rgb, role=role) for sx in (-1, 1) for sy in (-1, 1)
    ]


_METAL = (0.55, 0.56, 0.58)
_DARK = (0.12, 0.12, 0.13)


def chair(rgb) -> list[Part]:
    """An office chair with a fabric seat and back on four metal legs (0.5 x 0.5 x 0.95 m)."""
    seat_h = 0.45
    return [
        _box((0.48, 0.48, 0.06), (0.0, 0.0, seat_h + 0.03), rgb, "fabric", "main"),
        _box((0.06, 0.48, 0.46), (-0.21, 0.0, seat_h + 0.06 + 0.23), rgb, "fabric", "main"),
        *_legs(0.2, 0.2, seat_h, 0.035, _METAL),
    ]


def table(rgb) -> list[Part]:
    """A desk: a wooden top on four legs (1.4 x 0.8 x 0.75 m)."""
    return [_box((1.4, 0.8, 0.04), (0.0, 0.0, 0.73), rgb, "wood", "main"), *_legs(0.64, 0.34, 0.71, 0.05, _METAL)]


def coffee_table(rgb) -> list[Part]:
    """A low table (1.0 x 0.55 x 0.42 m)."""
    return [
        _box((1.0, 0.55, 0.05), (0.0, 0.0, 0.395), rgb, "wood", "main"),
        *_legs(0.44, 0.22, 0.37, 0.05, rgb, "main"),
    ]


def monitor(rgb) -> list[Part]:
    """A flat screen on a stand (0.2 x 0.56 x 0.47 m); the lit screen faces +x."""
    return [
        _box((0.2, 0.24, 0.02), (0.0, 0.0, 0.01), rgb, role="main"),
        _box((0.04, 0.06, 0.12), (-0.03, 0.0, 0.08), rgb, role="main"),
        _box((0.04, 0.56, 0.34), (-0.02, 0.0, 0.3), rgb, role="main"),
        _box((0.005, 0.52, 0.30), (0.0025, 0.0, 0.3), (0.15, 0.3, 0.55), "screen"),
    ]


def bookshelf(rgb) -> list[Part]:
    """A wooden shelf unit full of books (0.35 x 0.9 x 1.8 m), open to +x."""
    depth, width, height, board = 0.35, 0.9, 1.8, 0.025
    parts = [
        _box((depth, board, height), (0.0, -(width - board) / 2, height / 2), rgb, "wood", "main"),
        _box((depth, board, height), (0.0, (width - board) / 2, height / 2), rgb, "wood", "main"),
        _box((board, width, height), (-(depth - board) / 2, 0.0, height / 2), rgb, "wood", "main"),
    ]
    levels = 5
    pitch = (height - board) / levels
    for i in range(levels + 1):
        parts.append(_box((depth, width - 2 * board, board), (0.0, 0.0, i * pitch + board / 2), rgb, "wood", "main"))
    for i in range(levels):
        book_h = pitch - board - 0.04
        parts.append(
            _box(
                (0.24, width - 2 * board - 0.02, book_h),
                (0.02, 0.0, i * pitch + board + book_h / 2),
                (0.5, 0.3, 0.25),
                "books",
            )
        )
    return parts


def sofa(rgb) -> list[Part]:
    """A three-seat fabric sofa (0.9 x 2.0 x 0.85 m)."""
    return [
        _box((0.9, 2.0, 0.25), (0.0, 0.0, 0.175), rgb, "fabric", "main"),
        _box((0.7, 1.6, 0.16), (0.08, 0.0, 0.38), rgb, "fabric", "main"),
        _box((0.22, 2.0, 0.55), (-0.34, 0.0, 0.575), rgb, "fabric", "main"),
        _box((0.9, 0.2, 0.3), (0.0, -0.9, 0.45), rgb, "fabric", "main"),
        _box((0.9, 0.2, 0.3), (0.0, 0.9, 0.45), rgb, "fabric", "main"),
        *_legs(0.4, 0.92, 0.05, 0.05, _DARK),
    ]


def door(rgb) -> list[Part]:
    """A wooden door in its frame (0.08 x 1.04 x 2.1 m); stand it with its back against a wall."""
    frame = (0.92, 0.9, 0.88)
    return [
        _box((0.04, 0.9, 2.03), (0.0, 0.0, 1.015), rgb, "wood", "main"),
        _box((0.08, 0.07, 2.1), (0.0, -0.485, 1.05), frame),
        _box((0.08, 0.07, 2.1), (0.0, 0.485, 1.05), frame),
        _box((0.08, 0.9, 0.07), (0.0, 0.0, 2.065), frame),
        _cyl(0.025, 0.12, (0.06, 0.33, 1.0), _METAL, quat=_QUAT_ALONG_Y),
    ]


def window(rgb) -> list[Part]:
    """A window (0.08 x 1.2 x 1.1 m) with a bright sky behind its panes; xyz z is the sill height."""
    parts = [
        _box((0.02, 1.1, 1.0), (-0.02, 0.0, 0.55), (0.75, 0.87, 1.0), "sky"),
        _box((0.08, 1.2, 0.05), (0.0, 0.0, 0.025), rgb, role="main"),
        _box((0.08, 1.2, 0.05), (0.0, 0.0, 1.075), rgb, role="main"),
        _box((0.08, 0.05, 1.1), (0.0, -0.575, 0.55), rgb, role="main"),
        _box((0.08, 0.05, 1.1), (0.0, 0.575, 0.55), rgb, role="main"),
        _box((0.06, 0.04, 1.0), (0.0, 0.0, 0.55), rgb, role="main"),
        _box((0.25, 1.3, 0.03), (0.08, 0.0, -0.015), rgb, role="main"),
    ]
    return parts


def cabinet(rgb) -> list[Part]:
    """A two-door cabinet (0.45 x 0.8 x 0.9 m) with handles on its +x doors."""
    return [
        _box((0.43, 0.8, 0.9), (-0.01, 0.0, 0.45), rgb, "wood", "main"),
        _box((0.02, 0.39, 0.84), (0.21, -0.2, 0.46), rgb, "wood", "main"),
        _box((0.02, 0.39, 0.84), (0.21, 0.2, 0.46), rgb, "wood", "main"),
        _box((0.03, 0.02, 0.16), (0.235, -0.04, 0.55), _METAL),
        _box((0.03, 0.02, 0.16), (0.235, 0.04, 0.55), _METAL),
    ]


def person(rgb) -> list[Part]:
    """A standing person (0.3 x 0.56 x 1.75 m) facing +x; rgb is the shirt."""
    skin, trousers, hair = (0.87, 0.68, 0.55), (0.15, 0.18, 0.3), (0.2, 0.13, 0.08)
    return [
        _box((0.16, 0.14, 0.85), (0.0, -0.1, 0.425), trousers),
        _box((0.16, 0.14, 0.85), (0.0, 0.1, 0.425), trousers),
        _box((0.24, 0.44, 0.62), (0.0, 0.0, 1.16), rgb, "fabric", "main"),
        _box((0.11, 0.1, 0.62), (0.0, -0.28, 1.15), rgb, "fabric", "main"),
        _box((0.11, 0.1, 0.62), (0.0, 0.28, 1.15), rgb, "fabric", "main"),
        _cyl(0.1, 0.08, (0.0, 0.0, 1.51), skin),
        _sphere(0.22, (0.01, 0.0, 1.64), skin),
        _box((0.2, 0.21, 0.06), (-0.02, 0.0, 1.73), hair),
    ]


def box(rgb) -> list[Part]:
    """A cardboard box (0.4 m cube; size_m makes it any cuboid)."""
    return [_box((0.4, 0.4, 0.4), (0.0, 0.0, 0.2), rgb, "cardboard", "main")]


def plain_box(rgb) -> list[Part]:
    """An untextured single-colour cuboid (0.2 m cube), for markers and tests."""
    return [_box((0.2, 0.2, 0.2), (0.0, 0.0, 0.1), rgb, role="main")]


def sphere(rgb) -> list[Part]:
    """An untextured ball (0.2 m diameter), for markers and tests."""
    return [_sphere(0.2, (0.0, 0.0, 0.1), rgb, role="main")]


def plant(rgb) -> list[Part]:
    """A potted plant (0.6 x 0.6 x 1.1 m): a clay pot and a crown of foliage; rgb is the pot."""
    leaf, leaf2 = (0.2, 0.48, 0.18), (0.16, 0.4, 0.14)
    return [
        _cyl(0.34, 0.36, (0.0, 0.0, 0.18), rgb, role="main"),
        _cyl(0.04, 0.3, (0.0, 0.0, 0.5), (0.35, 0.25, 0.12)),
        _sphere(0.5, (0.0, 0.0, 0.82), leaf),
        _sphere(0.34, (0.1, 0.12, 0.66), leaf2),
        _sphere(0.3, (-0.12, -0.08, 0.68), leaf2),
        _sphere(0.28, (0.0, -0.02, 0.98), leaf),
    ]


def lamp(rgb) -> list[Part]:
    """A ceiling light fixture (0.6 x 1.2 x 0.06 m): a bright diffuser in a frame; xyz z is its underside."""
    return [
        _box((0.6, 1.2, 0.05), (0.0, 0.0, 0.035), rgb, role="main"),
        _box((0.52, 1.12, 0.01), (0.0, 0.0, 0.005), (1.0, 1.0, 0.97)),
    ]


def picture(rgb) -> list[Part]:
    """A framed picture (0.03 x 0.8 x 0.6 m) to hang on a wall, facing +x; xyz z is its lower edge."""
    return [
        _box((0.03, 0.8, 0.6), (0.0, 0.0, 0.3), rgb, role="main"),
        _box((0.005, 0.68, 0.48), (0.0175, 0.0, 0.3), (0.55, 0.45, 0.35), "painting"),
    ]


def whiteboard(rgb) -> list[Part]:
    """A whiteboard (0.04 x 1.8 x 1.2 m) with a tray; xyz z is its lower edge."""
    return [
        _box((0.02, 1.8, 1.2), (0.0, 0.0, 0.6), rgb, role="main"),
        _box((0.04, 1.86, 0.04), (0.0, 0.0, 1.21), _METAL),
        _box((0.04, 1.86, 0.04), (0.0, 0.0, -0.01), _METAL),
        _box((0.06, 0.6, 0.02), (0.04, 0.0, 0.0), _METAL),
    ]


def bin_(rgb) -> list[Part]:
    """A waste bin (0.3 m diameter, 0.4 m tall)."""
    return [_cyl(0.3, 0.4, (0.0, 0.0, 0.2), rgb, role="main")]


def pc_tower(rgb) -> list[Part]:
    """A desktop computer case (0.45 x 0.2 x 0.42 m)."""
    return [
        _box((0.45, 0.2, 0.42), (0.0, 0.0, 0.21), rgb, "metal", "main"),
        _box((0.005, 0.16, 0.06), (0.2275, 0.0, 0.35), _DARK),
    ]


@dataclass(frozen=True)
class Builtin:
    build: Callable[[tuple[float, float, float]], list[Part]]
    default_rgb: tuple[float, float, float]


# name (as in "builtin:<name>") -> constructor and the colour its main parts get when the scene gives none.
BUILTIN_MODELS: dict[str, Builtin] = {
    "chair": Builtin(chair, (0.2, 0.25, 0.45)),
    "table": Builtin(table, (0.72, 0.55, 0.36)),
    "coffee_table": Builtin(coffee_table, (0.5, 0.33, 0.2)),
    "monitor": Builtin(monitor, (0.1, 0.1, 0.11)),
    "bookshelf": Builtin(bookshelf, (0.55, 0.38, 0.22)),
    "sofa": Builtin(sofa, (0.55, 0.15, 0.12)),
    "door": Builtin(door, (0.6, 0.42, 0.25)),
    "window": Builtin(window, (0.95, 0.95, 0.95)),
    "cabinet": Builtin(cabinet, (0.8, 0.78, 0.72)),
    "person": Builtin(person, (0.7, 0.2, 0.2)),
    "box": Builtin(box, (0.7, 0.55, 0.35)),
    "plain_box": Builtin(plain_box, (1.0, 0.0, 0.0)),
    "sphere": Builtin(sphere, (1.0, 0.0, 0.0)),
    "plant": Builtin(plant, (0.72, 0.38, 0.22)),
    "lamp": Builtin(lamp, (0.9, 0.9, 0.9)),
    "picture": Builtin(picture, (0.25, 0.18, 0.12)),
    "whiteboard": Builtin(whiteboard, (0.97, 0.97, 0.97)),
    "bin": Builtin(bin_, (0.25, 0.3, 0.35)),
    "pc_tower": Builtin(pc_tower, (0.2, 0.2, 0.22)),
}


def _quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def part_extent(part: Part) -> np.ndarray:
    """The part's size along the model axes (its own extents turned by its quarter-turn rotation)."""
    return np.abs(_quat_matrix(part.quat)) @ np.asarray(part.size)


def model_bounds(parts: list[Part]) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (min xyz, max xyz) of parts in the model frame."""
    lo = np.min([np.asarray(p.pos) - part_extent(p) / 2 for p in parts], axis=0)
    hi = np.max([np.asarray(p.pos) + part_extent(p) / 2 for p in parts], axis=0)
    return lo, hi


def builtin_parts(name: str, rgb=None, texture: str | None = None, scale: float = 1.0, size_m=None) -> list[Part]:
    """The parts of builtin model `name`, coloured, stretched to size_m (x, y, z metres) if given, then scaled.

    texture, if given, replaces the texture of the main parts ("none" removes it).
    """
    model = BUILTIN_MODELS[name]
    main_rgb = tuple(float(c) for c in (model.default_rgb if rgb is None else rgb))
    parts = model.build(main_rgb)
    if texture is not None:
        tex = None if texture == "none" else texture
        parts = [replace(p, texture=tex) if p.role == "main" else p for p in parts]
    stretch = np.full(3, float(scale))
    if size_m is not None:
        lo, hi = model_bounds(parts)
        stretch *= np.asarray(size_m, dtype=float) / (hi - lo)
    out = []
    for p in parts:
        # Stretch along the part's own axes: the model stretch turned into the part frame (quarter turns only).
        local = np.abs(_quat_matrix(p.quat).T) @ stretch
        size = np.asarray(p.size) * local
        if p.shape == "cylinder":  # stays round: its diameter follows the mean cross-section stretch
            size[0] = size[1] = (size[0] + size[1]) / 2
        elif p.shape == "sphere":  # pybullet has no ellipsoid: the mean stretch of all three axes
            size[:] = size.mean()
        out.append(replace(p, size=tuple(size.tolist()), pos=tuple((np.asarray(p.pos) * stretch).tolist())))
    return out
