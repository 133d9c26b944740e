"""A tiny scene for the harness's tests: three big plain objects in front of the head, no textures; discovery
finds them in a few frames at 160x120."""

TINY_SCENE = """
name: tiny
room: {size_m: [6.0, 6.0, 3.0], floor_texture: none, wall_texture: none,
       floor_rgb: [0.5, 0.5, 0.5], wall_rgb: [0.85, 0.85, 0.8], ceiling_rgb: [0.95, 0.95, 0.95]}
objects:
  - {label: red, model: "builtin:plain_box", xyz: [2.5, 0.9, 0.5], size_m: [0.4, 0.8, 0.8], rgb: [0.9, 0.1, 0.1]}
  - {label: blue, model: "builtin:plain_box", xyz: [2.5, -1.0, 0.3], size_m: [0.4, 0.9, 0.9], rgb: [0.1, 0.2, 0.9]}
  - {label: green, model: "builtin:sphere", xyz: [2.2, 0.0, 1.3], size_m: [0.6, 0.6, 0.6], rgb: [0.1, 0.8, 0.2]}
base_points: [[0.0, 0.0, 0]]
camera: {width: 160, height: 120, hfov_deg: 58, vfov_deg: 45, rate_hz: 10}
head: {height_m: 1.0, pan_limits_deg: [-60, 60], tilt_limits_deg: [-40, 40]}
seed: 3
"""


def with_base_points(points: str) -> str:
    """The tiny scene with other base points, e.g. "[[0.0, 0.0, 0], [0.3, 0.4, 15]]"."""
    return TINY_SCENE.replace("base_points: [[0.0, 0.0, 0]]", f"base_points: {points}")
