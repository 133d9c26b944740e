"""The simulated APES world: a pybullet scene rendered from the pan-tilt head, with ground truth for evaluation.

Rendering uses pybullet's CPU TinyRenderer in a private DIRECT client. The view and projection come from
apes_common.geometry, so a direction maps to the same pixel in a rendered frame as in
geometry.directions_to_pixels (pixel centres at integer coordinates, the OpenCV/CameraInfo convention).
Objects are static; nothing is simulated, only drawn.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from apes_common.geometry import (
    PinholeCamera,
    direction_to_vector,
    pixels_to_directions,
    vector_to_direction,
)
from apes_sim.bounds import visual_aabb
from apes_sim.models import Part, builtin_parts, model_bounds, part_extent
from apes_sim.scene import Scene, SceneError, SceneObject, load_scene
from apes_sim.textures import TEXTURE_PERIODS, texture_file, write_cached

# A fixed light from above and to one side: faces of different orientation get different shades.
LIGHT_DIRECTION = (0.35, 0.2, 1.0)
LIGHT_AMBIENT = 0.55
LIGHT_DIFFUSE = 0.5
LIGHT_SPECULAR = 0.05
NEAR_M = 0.03
# TinyRenderer does not clip triangles that reach behind the camera; room surfaces are tiled into boxes this big.
ROOM_TILE_M = 1.0
SURFACE_THICKNESS_M = 0.04
# pybullet limits the links of one createMultiBody call; big surfaces are split into bodies of this many tiles.
MAX_LINKS_PER_BODY = 64


@dataclass(frozen=True)
class GroundTruthObject:
    """One labelled object of the scene (evaluation only: no perception node may read it).

    centroid is the centre of the object's world axis-aligned bounding box (aabb_min, aabb_max); direction is
    (pan, tilt) in radians of that centroid seen from the head at the current base point, relative to the base
    heading.
    """

    id: int
    label: str
    source: str  # where it comes from in the scene: "objects[3]", "room.floor", "room.walls[0]" ...
    model: str
    centroid: tuple[float, float, float]
    aabb_min: tuple[float, float, float]
    aabb_max: tuple[float, float, float]
    direction: tuple[float, float]


@dataclass(frozen=True, eq=False)
class RenderedFrame:
    """One camera image at head angles (pan, tilt) in radians, with its ground-truth instance ids.

    rgb: (h, w, 3) uint8; instance: (h, w) int32 GroundTruthObject.id per pixel, -1 where nothing was drawn;
    depth: (h, w) float32 metres along the optical axis (inf where nothing). pan/tilt are the angles actually
    used (clamped to the head limits).
    """

    rgb: np.ndarray
    instance: np.ndarray
    depth: np.ndarray
    pan: float
    tilt: float
    camera: PinholeCamera
    base_pose: tuple[float, float, float]


def optical_rotation(pan: float, tilt: float) -> np.ndarray:
    """3x3 rotation whose columns are the optical x (right), y (down), z (forward) axes in the base frame.

    Read off geometry's own pixel model (rays of a unit camera through three pixels), so the renderer cannot
    drift from the conversions every package uses.
    """
    unit = PinholeCamera(1, 1, 1.0, 1.0, 0.0, 0.0)
    pans, tilts = pixels_to_directions(unit, [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], pan, tilt)
    rays = direction_to_vector(pans, tilts)  # unit rays of optical (0, 0, 1), (1, 0, 1), (0, 1, 1)
    z = rays[0]
    x = rays[1] * math.sqrt(2.0) - z
    y = rays[2] * math.sqrt(2.0) - z
    return np.stack([x, y, z], axis=1)


def projection_matrix(camera: PinholeCamera, near: float, far: float) -> np.ndarray:
    """OpenGL projection (4x4, row-major) that puts a point at the pixel the pinhole model predicts.

    TinyRenderer samples pixel column i at window x = i and row j at window y = h - 1 - j; with pixel centres at
    integer (u, v) that gives the principal-point terms below (checked by rendering, see test_world).
    """
    w, h = camera.width, camera.height
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 * camera.fx / w
    m[0, 2] = 1.0 - 2.0 * camera.cx / w
    m[1, 1] = 2.0 * camera.fy / h
    m[1, 2] = 2.0 * (camera.cy + 1.0) / h - 1.0
    m[2, 2] = -(far + near) / (far - near)
    m[2, 3] = -2.0 * far * near / (far - near)
    m[3, 2] = -1.0
    return m


@contextlib.contextmanager
def _native_stdout_to_stderr():
    """Send what pybullet's C code prints (URDF importer warnings) to stderr while loading models: stdout belongs
    to the caller (the ./apes CLI prints its JSON there)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):
        yield
        return
    libc = ctypes.CDLL(None)
    try:
        os.dup2(2, 1)
        yield
    finally:
        libc.fflush(None)  # C stdio buffers what it printed; flush it while fd 1 still points at stderr
        os.dup2(saved, 1)
        os.close(saved)


def _yaw_matrix(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def box_mesh_file(size, period: float | None) -> str:
    """An OBJ box of full extents `size` whose texture coordinates repeat every `period` metres (None: the
    texture spans each face once). pybullet's own box primitive maps only a fixed patch of a texture."""
    half = np.asarray(size, dtype=float) / 2.0
    ez = np.array([0.0, 0.0, 1.0])
    lines = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            if axis < 2:  # side faces: u runs horizontally, v up
                t1, t2 = np.cross(ez, n), ez
            else:
                t1, t2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, sign, 0.0])
            e1, e2 = float(np.abs(t1) @ half), float(np.abs(t2) @ half)
            su = 1.0 if period is None else 2 * e1 / period
            sv = 1.0 if period is None else 2 * e2 / period
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):  # counter-clockwise seen from outside
                v = n * half[axis] + a * e1 * t1 + b * e2 * t2
                lines.append(f"v {v[0]:.5f} {v[1]:.5f} {v[2]:.5f}")
                lines.append(f"vt {(a + 1) / 2 * su:.5f} {(b + 1) / 2 * sv:.5f}")
            lines.append(f"vn {n[0]:.0f} {n[1]:.0f} {n[2]:.0f}")
    for f in range(6):
        i = 4 * f + 1
        lines.append(f"f {i}/{i}/{f + 1} {i + 1}/{i + 1}/{f + 1} {i + 2}/{i + 2}/{f + 1}")
        lines.append(f"f {i}/{i}/{f + 1} {i + 2}/{i + 2}/{f + 1} {i + 3}/{i + 3}/{f + 1}")
    return str(write_cached("box", ".obj", ("\n".join(lines) + "\n").encode()))


class SimWorld:
    """A scene loaded into its own headless pybullet client; the robot's head renders it from a base point.

    Deterministic: the same scene and seed give identical images. Use as a context manager or call close().
    """

    def __init__(self, scene: Scene | str | Path, seed: int | None = None, shadows: bool = False):
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self.seed = self.scene.seed if seed is None else int(seed)
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        self.shadows = bool(shadows)
        self.camera = self.scene.camera.pinhole()
        self._client = p.connect(p.DIRECT)
        if self._client < 0:
            raise RuntimeError("pybullet could not open a DIRECT client")
        self._visual_cache: dict[tuple, int] = {}
        self._texture_cache: dict[str, int] = {}
        self._gt: list[tuple[int, str, str, str, np.ndarray, np.ndarray]] = []  # id, label, source, model, lo, hi
        body_owner: dict[int, int] = {}
        try:
            for i, obj in enumerate(self.scene.objects):
                bodies, lo, hi = self._add_object(i, obj)
                body_owner.update({b: i for b in bodies})
                self._gt.append((i, obj.label, f"objects[{i}]", obj.model, lo, hi))
            for source, label, parts in self._room_surfaces():
                gt_id = len(self._gt)
                bodies, lo, hi = self._add_parts(parts, np.zeros(3), 0.0, (self.seed, gt_id))
                body_owner.update({b: gt_id for b in bodies})
                self._gt.append((gt_id, label, source, "room", lo, hi))
        except Exception:
            self.close()
            raise
        # Segmentation values are body ids; a lookup table turns them into ground-truth ids (-1 for none).
        self._lut = np.full(max(body_owner) + 2, -1, dtype=np.int32)
        for body, gt_id in body_owner.items():
            self._lut[body + 1] = gt_id
        size = np.asarray(self.scene.room.size_m)
        self._far = float(np.linalg.norm(size)) + 1.0
        head = self.scene.head
        self._pan_limits = tuple(math.radians(a) for a in head.pan_limits_deg)
        self._tilt_limits = tuple(math.radians(a) for a in head.tilt_limits_deg)
        self.base_point_index = 0
        self.set_base_point(0)

    # -- scene construction ------------------------------------------------------------------------------------

    def _texture_id(self, kind: str, rgb, seed: tuple[int, ...]) -> int:
        path = str(texture_file(kind, rgb, seed))
        if path not in self._texture_cache:
            tex = p.loadTexture(path, physicsClientId=self._client)
            if tex < 0:
                raise RuntimeError(f"pybullet could not load texture {path}")
            self._texture_cache[path] = tex
        return self._texture_cache[path]

    def _visual(self, part: Part) -> int:
        textured = part.texture is not None and part.shape == "box"
        key = (
            part.shape,
            tuple(round(s, 5) for s in part.size),
            part.rgb,
            textured and part.texture,
            part.texture_once,
        )
        if key in self._visual_cache:
            return self._visual_cache[key]
        c = self._client
        if textured:
            period = None if part.texture_once else TEXTURE_PERIODS[part.texture]
            mesh, rgba = box_mesh_file(part.size, period), (1.0, 1.0, 1.0, 1.0)  # the texture carries the colour
        else:
            mesh, rgba = None, (*part.rgb, 1.0)
        if mesh is not None:
            vis = p.createVisualShape(p.GEOM_MESH, fileName=mesh, rgbaColor=rgba, physicsClientId=c)
        elif part.shape == "box":
            half = [s / 2 for s in part.size]
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=c)
        elif part.shape == "cylinder":
            vis = p.createVisualShape(
                p.GEOM_CYLINDER, radius=part.size[0] / 2, length=part.size[2], rgbaColor=rgba, physicsClientId=c
            )
        else:
            vis = p.createVisualShape(p.GEOM_SPHERE, radius=part.size[0] / 2, rgbaColor=rgba, physicsClientId=c)
        if vis < 0:
            raise RuntimeError(f"pybullet could not create a visual shape for {part}")
        self._visual_cache[key] = vis
        return vis

    def _add_parts(self, parts: list[Part], origin, yaw: float, seed) -> tuple[list[int], np.ndarray, np.ndarray]:
        """Static multi-link bodies for parts in a frame at origin turned by yaw, and their world bounds.

        Round shapes (cylinders, spheres) keep plain colours: only box meshes carry texture coordinates.
        """
        rot = _yaw_matrix(yaw)
        corners = []
        for part in parts:
            ext = part_extent(part) / 2.0
            for sx in (-1, 1):
                for sy in (-1, 1):
                    for sz in (-1, 1):
                        corners.append(rot @ (np.asarray(part.pos) + ext * (sx, sy, sz)) + origin)
        corners = np.array(corners)
        bodies = []
        for start in range(0, len(parts), MAX_LINKS_PER_BODY):
            chunk = parts[start : start + MAX_LINKS_PER_BODY]
            n = len(chunk)
            body = p.createMultiBody(
                baseMass=0.0,
                baseCollisionShapeIndex=-1,
                baseVisualShapeIndex=-1,
                basePosition=list(map(float, origin)),
                baseOrientation=_yaw_quat(yaw),
                linkMasses=[0.0] * n,
                linkCollisionShapeIndices=[-1] * n,
                linkVisualShapeIndices=[self._visual(pt) for pt in chunk],
                linkPositions=[pt.pos for pt in chunk],
                linkOrientations=[pt.quat for pt in chunk],
                linkInertialFramePositions=[(0.0, 0.0, 0.0)] * n,
                linkInertialFrameOrientations=[(0.0, 0.0, 0.0, 1.0)] * n,
                linkParentIndices=[0] * n,
                linkJointTypes=[p.JOINT_FIXED] * n,
                linkJointAxis=[(0.0, 0.0, 1.0)] * n,
                physicsClientId=self._client,
            )
            if body < 0:
                raise RuntimeError("pybullet could not create a body")
            for link, part in enumerate(chunk):
                if part.texture is not None and part.shape == "box":
                    tex = self._texture_id(part.texture, part.rgb, seed)
                    p.changeVisualShape(body, link, textureUniqueId=tex, physicsClientId=self._client)
            bodies.append(body)
        return bodies, corners.min(axis=0), corners.max(axis=0)

    def _add_object(self, index: int, obj: SceneObject) -> tuple[list[int], np.ndarray, np.ndarray]:
        yaw = math.radians(obj.yaw_deg)
        x, y, z = obj.xyz
        if obj.builtin is not None:
            parts = builtin_parts(obj.builtin, obj.rgb, obj.texture, obj.scale, obj.size_m)
            lo, _ = model_bounds(parts)
            return self._add_parts(parts, np.array([x, y, z - lo[2]]), yaw, (self.seed, index))
        try:
            return self._add_model_file(index, obj, yaw)
        except (p.error, RuntimeError) as exc:
            # A file that exists but pybullet cannot use is a scene error, reported like the others.
            detail = " ".join(str(exc).split())
            raise SceneError(
                f"{self.scene.source}: objects[{index}].model: cannot load {obj.model!r}: {detail}"
            ) from None

    def _add_model_file(self, index: int, obj: SceneObject, yaw: float) -> tuple[list[int], np.ndarray, np.ndarray]:
        c = self._client
        path = obj.model_path
        quat = _yaw_quat(yaw)
        suffix = Path(path).suffix.lower()
        if suffix == ".urdf":
            with _native_stdout_to_stderr():
                bodies = [p.loadURDF(path, useFixedBase=True, globalScaling=obj.scale, physicsClientId=c)]
        elif suffix == ".sdf":
            with _native_stdout_to_stderr():
                bodies = list(p.loadSDF(path, globalScaling=obj.scale, physicsClientId=c))
        else:
            vis = p.createVisualShape(p.GEOM_MESH, fileName=path, meshScale=[obj.scale] * 3, physicsClientId=c)
            bodies = [p.createMultiBody(0.0, -1, vis, physicsClientId=c)] if vis >= 0 else []
        if not bodies or min(bodies) < 0:
            raise RuntimeError("pybullet returned no body")
        for b in bodies:
            # Move the model as a whole (an SDF's bodies keep their poses relative to each other).
            pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
            pos, orn = p.multiplyTransforms((obj.xyz[0], obj.xyz[1], 0.0), quat, pos, orn)
            p.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=c)
            for link in range(-1, p.getNumJoints(b, physicsClientId=c)):
                if obj.texture not in (None, "none"):  # the texture carries the colour (rgb or a light grey)
                    tex = self._texture_id(obj.texture, obj.rgb or (0.7, 0.7, 0.7), (self.seed, index))
                    p.changeVisualShape(b, link, rgbaColor=(1, 1, 1, 1), textureUniqueId=tex, physicsClientId=c)
                elif obj.rgb is not None:
                    p.changeVisualShape(b, link, rgbaColor=(*obj.rgb, 1.0), physicsClientId=c)
        lo, hi = self._bodies_aabb(bodies)
        # Rest the model's lowest point at the requested height, whatever its own origin.
        dz = obj.xyz[2] - lo[2]
        for b in bodies:
            pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
            p.resetBasePositionAndOrientation(b, (pos[0], pos[1], pos[2] + dz), orn, physicsClientId=c)
        return bodies, lo + (0.0, 0.0, dz), hi + (0.0, 0.0, dz)

    def _bodies_aabb(self, bodies: list[int]) -> tuple[np.ndarray, np.ndarray]:
        boxes = [box for box in (visual_aabb(self._client, b) for b in bodies) if box is not None]
        if not boxes:
            raise RuntimeError("the model draws nothing")
        return np.min([lo for lo, _ in boxes], axis=0), np.max([hi for _, hi in boxes], axis=0)

    def _room_surfaces(self):
        """(source, label, parts) of floor, ceiling and four walls, tiled into ROOM_TILE_M boxes.

        The walls and slabs lie outside the free volume, so the room's inside is exactly size_m.
        """
        room = self.scene.room
        sx, sy, sz = room.size_m
        th = SURFACE_THICKNESS_M

        def tiles(centre, extent, axes, rgb, texture):
            """Boxes covering `extent` (x, y, z sizes) around centre, split along the given axes."""
            counts = [max(1, math.ceil(extent[a] / ROOM_TILE_M - 1e-9)) if a in axes else 1 for a in range(3)]
            step = np.asarray(extent) / counts
            tex = None if texture == "none" else texture
            parts = []
            for i in range(counts[0]):
                for j in range(counts[1]):
                    for k in range(counts[2]):
                        pos = np.asarray(centre) - np.asarray(extent) / 2 + step * (np.array([i, j, k]) + 0.5)
                        # One texture repeat per tile: periodic textures then join seamlessly across tiles.
                        parts.append(
                            Part("box", tuple(step.tolist()), tuple(pos.tolist()), rgb, texture=tex, texture_once=True)
                        )
            return parts

        wall, wt = room.wall_rgb, room.wall_texture
        yield "room.floor", "floor", tiles((0, 0, -th / 2), (sx, sy, th), (0, 1), room.floor_rgb, room.floor_texture)
        yield "room.ceiling", "ceiling", tiles((0, 0, sz + th / 2), (sx, sy, th), (0, 1), room.ceiling_rgb, wt)
        long_x = sx + 2 * th  # the +-y walls run past the corners to close them
        yield "room.walls[0]", "wall", tiles(((sx + th) / 2, 0, sz / 2), (th, sy, sz), (1, 2), wall, wt)
        yield "room.walls[1]", "wall", tiles((0, (sy + th) / 2, sz / 2), (long_x, th, sz), (0, 2), wall, wt)
        yield "room.walls[2]", "wall", tiles((-(sx + th) / 2, 0, sz / 2), (th, sy, sz), (1, 2), wall, wt)
        yield "room.walls[3]", "wall", tiles((0, -(sy + th) / 2, sz / 2), (long_x, th, sz), (0, 2), wall, wt)

    @property
    def body_count(self) -> int:
        """pybullet bodies in the world (render cost grows with them and with their triangles)."""
        return p.getNumBodies(physicsClientId=self._client)

    # -- robot --------------------------------------------------------------------------------------------------

    def set_base_point(self, index: int) -> None:
        """Teleport the robot to scene.base_points[index]; the head stands at its xy, head.height_m up."""
        if not 0 <= index < len(self.scene.base_points):
            raise IndexError(f"base point {index} out of range (scene has {len(self.scene.base_points)})")
        self.base_point_index = index

    def base_pose(self) -> tuple[float, float, float]:
        """The robot's true (x, y, heading) in metres and radians."""
        bp = self.scene.base_points[self.base_point_index]
        return bp.x, bp.y, math.radians(bp.heading_deg)

    def head_position(self) -> np.ndarray:
        """World position of the optical centre (on the pan and tilt axes)."""
        x, y, _ = self.base_pose()
        return np.array([x, y, self.scene.head.height_m])

    def direction_of(self, point) -> tuple[float, float]:
        """(pan, tilt) in radians of a world point seen from the head, relative to the base heading."""
        _, _, heading = self.base_pose()
        local = _yaw_matrix(heading).T @ (np.asarray(point, dtype=float) - self.head_position())
        pan, tilt = vector_to_direction(local)
        return float(pan), float(tilt)

    def world_point(self, pan: float, tilt: float, distance: float) -> np.ndarray:
        """The world point `distance` metres from the head along direction (pan, tilt) (inverse of direction_of)."""
        _, _, heading = self.base_pose()
        return self.head_position() + distance * (_yaw_matrix(heading) @ direction_to_vector(pan, tilt))

    def clamp(self, pan: float, tilt: float) -> tuple[float, float]:
        """Head angles limited to the scene's pan and tilt limits, as the real head would stop."""
        return (
            float(min(max(pan, self._pan_limits[0]), self._pan_limits[1])),
            float(min(max(tilt, self._tilt_limits[0]), self._tilt_limits[1])),
        )

    # -- ground truth -------------------------------------------------------------------------------------------

    def objects(self) -> list[GroundTruthObject]:
        """Every labelled object (scene objects first, in file order, then floor, ceiling and walls)."""
        out = []
        for gt_id, label, source, model, lo, hi in self._gt:
            centre = (lo + hi) / 2.0
            out.append(
                GroundTruthObject(
                    id=gt_id,
                    label=label,
                    source=source,
                    model=model,
                    centroid=tuple(centre.tolist()),
                    aabb_min=tuple(lo.tolist()),
                    aabb_max=tuple(hi.tolist()),
                    direction=self.direction_of(centre),
                )
            )
        return out

    # -- rendering ----------------------------------------------------------------------------------------------

    def view_matrix(self, pan: float, tilt: float) -> np.ndarray:
        """OpenGL view matrix (4x4, row-major): world -> eye (x right, y up, z backward) at the head angles."""
        _, _, heading = self.base_pose()
        world_from_optical = _yaw_matrix(heading) @ optical_rotation(pan, tilt)
        world_from_eye = world_from_optical @ np.diag([1.0, -1.0, -1.0])
        view = np.eye(4)
        view[:3, :3] = world_from_eye.T
        view[:3, 3] = -world_from_eye.T @ self.head_position()
        return view

    def render(self, pan: float, tilt: float, camera: PinholeCamera | None = None) -> RenderedFrame:
        """The camera image with the head at (pan, tilt) radians (clamped to the limits), for the scene's camera
        or another one (e.g. world.camera.scaled(320, 240))."""
        if not (math.isfinite(pan) and math.isfinite(tilt)):
            raise ValueError(f"head angles must be finite, got ({pan}, {tilt})")
        cam = self.camera if camera is None else camera
        pan, tilt = self.clamp(pan, tilt)
        _, _, rgba, depth_buf, seg = p.getCameraImage(
            cam.width,
            cam.height,
            viewMatrix=self.view_matrix(pan, tilt).T.ravel().tolist(),  # pybullet wants column-major
            projectionMatrix=projection_matrix(cam, NEAR_M, self._far).T.ravel().tolist(),
            lightDirection=LIGHT_DIRECTION,
            lightColor=(1.0, 1.0, 1.0),
            lightAmbientCoeff=LIGHT_AMBIENT,
            lightDiffuseCoeff=LIGHT_DIFFUSE,
            lightSpecularCoeff=LIGHT_SPECULAR,
            shadow=int(self.shadows),
            renderer=p.ER_TINY_RENDERER,
            physicsClientId=self._client,
        )
        shape = (cam.height, cam.width)
        rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(*shape, 4)[..., :3])
        seg = np.asarray(seg, dtype=np.int64).reshape(shape)
        instance = self._lut[np.clip(seg + 1, 0, len(self._lut) - 1)]
        d = np.asarray(depth_buf, dtype=np.float64).reshape(shape)
        near, far = NEAR_M, self._far
        depth = (far * near / (far - (far - near) * d)).astype(np.float32)
        depth[instance < 0] = np.inf
        return RenderedFrame(rgb, instance, depth, pan, tilt, cam, self.base_pose())

    # -- lifetime -----------------------------------------------------------------------------------------------

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if getattr(self, "_client", -1) >= 0:
            try:
                p.disconnect(physicsClientId=self._client)
            finally:
                self._client = -1

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
