"""Simulated scenes: loading and strict validation of scene YAML files (docs/design.md, "The scene format").

The room is centred on the world origin: the floor spans x in [-sx/2, sx/2], y in [-sy/2, sy/2] at z = 0 and the
ceiling is at z = sz. An object's xyz places its model origin at (x, y) and its lowest point at height z (so a mug
on a 0.75 m desk has z = 0.75, whatever the model's own origin). Every mistake is a SceneError whose message is one
line: `<file>: <key path>: <problem>`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pybullet_data
import yaml

from apes_common.geometry import XTION_HEIGHT, XTION_HFOV_DEG, XTION_VFOV_DEG, XTION_WIDTH, PinholeCamera
from apes_sim.models import BUILTIN_MODELS
from apes_sim.textures import TEXTURES

SCENES_DIR = Path(__file__).resolve().parents[2] / "scenes"
MODEL_SUFFIXES = (".urdf", ".sdf", ".obj")
BUILTIN_PREFIX = "builtin:"


class SceneError(ValueError):
    """A scene file that cannot be used; str() is one line naming the file and the key."""


@dataclass(frozen=True)
class Room:
    size_m: tuple[float, float, float]
    floor_rgb: tuple[float, float, float] = (0.62, 0.6, 0.56)
    wall_rgb: tuple[float, float, float] = (0.86, 0.84, 0.78)
    ceiling_rgb: tuple[float, float, float] = (0.93, 0.93, 0.92)
    floor_texture: str = "linoleum"
    wall_texture: str = "plaster"


@dataclass(frozen=True)
class SceneObject:
    label: str
    model: str  # "builtin:<name>" or a model path as written in the file
    xyz: tuple[float, float, float]
    yaw_deg: float = 0.0
    scale: float = 1.0
    rgb: tuple[float, float, float] | None = None
    texture: str | None = None
    size_m: tuple[float, float, float] | None = None  # builtin models only
    model_path: str | None = None  # the resolved file of a non-builtin model

    @property
    def builtin(self) -> str | None:
        return self.model[len(BUILTIN_PREFIX) :] if self.model.startswith(BUILTIN_PREFIX) else None


@dataclass(frozen=True)
class BasePoint:
    x: float
    y: float
    heading_deg: float


@dataclass(frozen=True)
class CameraSpec:
    width: int = XTION_WIDTH
    height: int = XTION_HEIGHT
    hfov_deg: float = XTION_HFOV_DEG
    vfov_deg: float = XTION_VFOV_DEG
    rate_hz: float = 10.0

    def pinhole(self) -> PinholeCamera:
        return PinholeCamera.from_fov(self.width, self.height, self.hfov_deg, self.vfov_deg)


@dataclass(frozen=True)
class HeadSpec:
    height_m: float = 0.6
    pan_limits_deg: tuple[float, float] = (-90.0, 90.0)
    tilt_limits_deg: tuple[float, float] = (-90.0, 90.0)


@dataclass(frozen=True)
class Scene:
    name: str
    room: Room
    objects: tuple[SceneObject, ...]
    base_points: tuple[BasePoint, ...]
    camera: CameraSpec = CameraSpec()
    head: HeadSpec = HeadSpec()
    seed: int = 0
    source: str | None = None  # the file it was read from


def bundled_scenes() -> list[str]:
    """Names of the scenes shipped with apes_sim (load_scene accepts them)."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.yaml"))


class _Checker:
    """Walks a parsed document, raising SceneError with `<file>: <key path>: <problem>`."""

    def __init__(self, where: str, base_dir: Path | None):
        self.where = where
        self.base_dir = base_dir

    def fail(self, path: str, problem: str):
        raise SceneError(f"{self.where}: {path}: {problem}" if path else f"{self.where}: {problem}")

    def mapping(self, value, path: str, required: set[str], optional: set[str]) -> dict:
        if not isinstance(value, dict):
            self.fail(path, f"expected a mapping, got {_show(value)}")
        for key in value:
            if key not in required and key not in optional:
                self.fail(_join(path, key), f"unknown key (allowed: {', '.join(sorted(required | optional))})")
        for key in sorted(required):
            if key not in value:
                self.fail(_join(path, key), "missing required key")
        return value

    def number(self, value, path: str, lo: float | None = None, hi: float | None = None, lo_open=False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(path, f"expected a number, got {_show(value)}")
        value = float(value)
        if not math.isfinite(value):
            self.fail(path, f"expected a finite number, got {value}")
        if lo is not None and (value <= lo if lo_open else value < lo):
            self.fail(path, f"must be {'>' if lo_open else '>='} {lo:g}, got {value:g}")
        if hi is not None and value > hi:
            self.fail(path, f"must be <= {hi:g}, got {value:g}")
        return value

    def integer(self, value, path: str, lo: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, f"expected an integer, got {_show(value)}")
        if value < lo:
            self.fail(path, f"must be >= {lo}, got {value}")
        return int(value)

    def numbers(self, value, path: str, n: int, **bounds) -> tuple[float, ...]:
        if not isinstance(value, list | tuple):
            self.fail(path, f"expected a list of {n} numbers, got {_show(value)}")
        if len(value) != n:
            self.fail(path, f"expected {n} numbers, got {len(value)}")
        return tuple(self.number(v, f"{path}[{i}]", **bounds) for i, v in enumerate(value))

    def string(self, value, path: str) -> str:
        if not isinstance(value, str) or not value.strip():
            self.fail(path, f"expected a non-empty string, got {_show(value)}")
        return value

    def rgb(self, value, path: str) -> tuple[float, float, float]:
        return self.numbers(value, path, 3, lo=0.0, hi=1.0)

    def texture(self, value, path: str, allow_none: bool) -> str:
        value = self.string(value, path)
        if value not in TEXTURES and not (allow_none and value == "none"):
            names = sorted(TEXTURES) + (["none"] if allow_none else [])
            self.fail(path, f"unknown texture {value!r} (known: {', '.join(names)})")
        return value

    def limits(self, value, path: str, bound: float) -> tuple[float, float]:
        lo, hi = self.numbers(value, path, 2, lo=-bound, hi=bound)
        if lo > hi:
            self.fail(path, f"lower limit {lo:g} is above upper limit {hi:g}")
        return lo, hi

    def model(self, value, path: str) -> tuple[str, str | None]:
        """(model as written, resolved file or None for builtins)."""
        value = self.string(value, path)
        if value.startswith(BUILTIN_PREFIX):
            name = value[len(BUILTIN_PREFIX) :]
            if name not in BUILTIN_MODELS:
                self.fail(path, f"unknown builtin model {name!r} (known: {', '.join(sorted(BUILTIN_MODELS))})")
            return value, None
        if not value.lower().endswith(MODEL_SUFFIXES):
            self.fail(path, f"model {value!r} is neither builtin:<name> nor a {'/'.join(MODEL_SUFFIXES)} file")
        candidates = [Path(value)] if Path(value).is_absolute() else []
        if not candidates:
            if self.base_dir is not None:
                candidates.append(self.base_dir / value)
            candidates.append(Path(pybullet_data.getDataPath()) / value)
        for c in candidates:
            if c.is_file():
                return value, str(c.resolve())
        self.fail(path, f"model file {value!r} not found (looked in {', '.join(str(c.parent) for c in candidates)})")
        raise AssertionError  # unreachable: fail raises


def _join(path: str, key) -> str:
    return f"{path}.{key}" if path else str(key)


def _show(value) -> str:
    """A short one-line rendering of a bad value for an error message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _UniqueKeyLoader(yaml.SafeLoader):
    """safe_load that refuses duplicate keys (PyYAML silently keeps the last one)."""


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} at line {key_node.start_mark.line + 1}", key_node.start_mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def parse_scene(data: Any, where: str = "<scene>", base_dir: Path | None = None) -> Scene:
    """A validated Scene from an already parsed document (where names it in errors; relative model paths are
    looked up in base_dir first, then in pybullet_data)."""
    ck = _Checker(where, base_dir)
    top = ck.mapping(data, "", {"name", "room", "objects", "base_points"}, {"camera", "head", "seed"})

    r = ck.mapping(
        top["room"], "room", {"size_m"}, {"floor_rgb", "wall_rgb", "ceiling_rgb", "floor_texture", "wall_texture"}
    )
    size = ck.numbers(r["size_m"], "room.size_m", 3, lo=0.0, lo_open=True)
    room_kw = {k: ck.rgb(r[k], f"room.{k}") for k in ("floor_rgb", "wall_rgb", "ceiling_rgb") if k in r}
    room_kw |= {k: ck.texture(r[k], f"room.{k}", allow_none=True) for k in ("floor_texture", "wall_texture") if k in r}
    room = Room(size_m=size, **room_kw)
    half_x, half_y = size[0] / 2, size[1] / 2

    objs = top["objects"]
    if not isinstance(objs, list):
        ck.fail("objects", f"expected a list, got {_show(objs)}")
    objects = []
    for i, o in enumerate(objs):
        path = f"objects[{i}]"
        ck.mapping(o, path, {"label", "model", "xyz"}, {"yaw_deg", "scale", "rgb", "texture", "size_m"})
        model, model_path = ck.model(o["model"], f"{path}.model")
        xyz = ck.numbers(o["xyz"], f"{path}.xyz", 3)
        if abs(xyz[0]) > half_x or abs(xyz[1]) > half_y or not 0.0 <= xyz[2] <= size[2]:
            ck.fail(f"{path}.xyz", f"{list(xyz)} is outside the room (+-{half_x:g}, +-{half_y:g}, 0..{size[2]:g})")
        size_m = None
        if "size_m" in o:
            if model_path is not None:
                ck.fail(f"{path}.size_m", "only builtin models take a size (use scale for model files)")
            size_m = ck.numbers(o["size_m"], f"{path}.size_m", 3, lo=0.0, lo_open=True)
        objects.append(
            SceneObject(
                label=ck.string(o["label"], f"{path}.label"),
                model=model,
                xyz=xyz,
                yaw_deg=ck.number(o.get("yaw_deg", 0.0), f"{path}.yaw_deg"),
                scale=ck.number(o.get("scale", 1.0), f"{path}.scale", lo=0.0, lo_open=True),
                rgb=ck.rgb(o["rgb"], f"{path}.rgb") if "rgb" in o else None,
                texture=ck.texture(o["texture"], f"{path}.texture", allow_none=True) if "texture" in o else None,
                size_m=size_m,
                model_path=model_path,
            )
        )

    bps = top["base_points"]
    if not isinstance(bps, list) or not bps:
        ck.fail("base_points", f"expected a non-empty list of [x, y, heading_deg], got {_show(bps)}")
    base_points = []
    for i, b in enumerate(bps):
        x, y, heading = ck.numbers(b, f"base_points[{i}]", 3)
        if abs(x) >= half_x or abs(y) >= half_y:
            ck.fail(f"base_points[{i}]", f"({x:g}, {y:g}) is outside the room (+-{half_x:g}, +-{half_y:g})")
        base_points.append(BasePoint(x, y, heading))

    camera = CameraSpec()
    if "camera" in top:
        c = ck.mapping(top["camera"], "camera", set(), {"width", "height", "hfov_deg", "vfov_deg", "rate_hz"})
        camera = CameraSpec(
            width=ck.integer(c.get("width", camera.width), "camera.width", 1),
            height=ck.integer(c.get("height", camera.height), "camera.height", 1),
            hfov_deg=ck.number(c.get("hfov_deg", camera.hfov_deg), "camera.hfov_deg", lo=0.0, hi=179.0, lo_open=True),
            vfov_deg=ck.number(c.get("vfov_deg", camera.vfov_deg), "camera.vfov_deg", lo=0.0, hi=179.0, lo_open=True),
            rate_hz=ck.number(c.get("rate_hz", camera.rate_hz), "camera.rate_hz", lo=0.0, lo_open=True),
        )

    head = HeadSpec()
    if "head" in top:
        h = ck.mapping(top["head"], "head", set(), {"height_m", "pan_limits_deg", "tilt_limits_deg"})
        height = ck.number(h.get("height_m", head.height_m), "head.height_m", lo=0.0, lo_open=True)
        if height >= size[2]:
            ck.fail("head.height_m", f"{height:g} m is not below the ceiling ({size[2]:g} m)")
        head = HeadSpec(
            height_m=height,
            pan_limits_deg=ck.limits(h.get("pan_limits_deg", head.pan_limits_deg), "head.pan_limits_deg", 180.0),
            tilt_limits_deg=ck.limits(h.get("tilt_limits_deg", head.tilt_limits_deg), "head.tilt_limits_deg", 90.0),
        )

    return Scene(
        name=ck.string(top["name"], "name"),
        room=room,
        objects=tuple(objects),
        base_points=tuple(base_points),
        camera=camera,
        head=head,
        seed=ck.integer(top.get("seed", 0), "seed", 0),
        source=where,
    )


def load_scene(path_or_name: str | Path) -> Scene:
    """The scene in a YAML file, or a bundled scene by name ("lab", "lounge"); raises SceneError."""
    text = str(path_or_name)
    if isinstance(path_or_name, str) and "/" not in text and not text.endswith((".yaml", ".yml")):
        path = SCENES_DIR / f"{text}.yaml"
        if not path.is_file():
            raise SceneError(f"{text}: no such bundled scene (bundled: {', '.join(bundled_scenes())})")
        where = path.name
    else:
        path = Path(path_or_name)
        where = text
    try:
        raw = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{where}: cannot read: {exc}") from None
    try:
        data = yaml.load(raw, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise SceneError(f"{where}: invalid YAML: {at}{' '.join(str(problem).split())}") from None
    return parse_scene(data, where, path.resolve().parent)
