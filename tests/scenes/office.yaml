# A scene no model is trained on: a small office, for checking that evaluations hold on unseen places. The objects
# are of the bundled class set, in other colours, sizes and arrangements; the room has other materials.
name: office
room:
  size_m: [7.0, 5.5, 2.7]
  floor_rgb: [0.45, 0.47, 0.5]
  wall_rgb: [0.78, 0.82, 0.86]
  ceiling_rgb: [0.94, 0.94, 0.94]
  floor_texture: parquet
  wall_texture: plaster
objects:
  # One long desk along the far wall with two monitors, a computer, a mug; an office chair in front.
  - {label: table, model: "builtin:table", xyz: [2.7, 0.2, 0.0], yaw_deg: 90, rgb: [0.85, 0.85, 0.82]}
  - {label: monitor, model: "builtin:monitor", xyz: [2.9, 0.55, 0.75], yaw_deg: 180, rgb: [0.12, 0.12, 0.14]}
  - {label: monitor, model: "builtin:monitor", xyz: [2.9, -0.15, 0.75], yaw_deg: 170}
  - {label: computer, model: "builtin:pc_tower", xyz: [2.95, 0.95, 0.0], yaw_deg: 180, rgb: [0.25, 0.25, 0.28]}
  - {label: mug, model: objects/mug.urdf, xyz: [2.45, -0.5, 0.75], yaw_deg: 60, scale: 2.2, rgb: [0.85, 0.2, 0.2]}
  - {label: chair, model: "builtin:chair", xyz: [1.9, 0.3, 0.0], yaw_deg: -10, rgb: [0.12, 0.12, 0.12]}
  # A meeting corner: a second table, two chairs, a whiteboard, a plant.
  - {label: table, model: "builtin:coffee_table", xyz: [1.2, -1.9, 0.0], yaw_deg: 0}
  - {label: chair, model: "builtin:chair", xyz: [0.6, -1.9, 0.0], yaw_deg: 0, rgb: [0.3, 0.45, 0.6]}
  - {label: chair, model: "builtin:chair", xyz: [1.8, -1.95, 0.0], yaw_deg: 180, rgb: [0.3, 0.45, 0.6]}
  - {label: whiteboard, model: "builtin:whiteboard", xyz: [1.3, -2.73, 0.85], yaw_deg: 90}
  - {label: plant, model: "builtin:plant", xyz: [3.1, -2.3, 0.0], scale: 1.1}
  # Storage and the rest.
  - {label: bookshelf, model: "builtin:bookshelf", xyz: [0.2, 2.55, 0.0], yaw_deg: -90, rgb: [0.5, 0.36, 0.22]}
  - {label: cabinet, model: "builtin:cabinet", xyz: [3.15, -1.2, 0.0], yaw_deg: 180, rgb: [0.7, 0.7, 0.72]}
  - {label: picture, model: "builtin:picture", xyz: [3.48, -1.2, 1.6], yaw_deg: 180, scale: 0.9}
  - {label: window, model: "builtin:window", xyz: [1.6, 2.73, 0.95], yaw_deg: -90}
  - {label: door, model: "builtin:door", xyz: [-1.5, -2.73, 0.0], yaw_deg: 90}
  - {label: bin, model: "builtin:bin", xyz: [2.2, 1.6, 0.0], rgb: [0.15, 0.15, 0.15]}
  - {label: light, model: "builtin:lamp", xyz: [1.5, 0.0, 2.64]}
  - {label: person, model: "builtin:person", xyz: [0.9, 1.5, 0.0], yaw_deg: -120, rgb: [0.6, 0.2, 0.3]}
base_points:
  - [0.0, 0.0, 0]
  - [-0.3, -0.6, -20]
camera: {width: 640, height: 480, hfov_deg: 58, vfov_deg: 45, rate_hz: 10}
head: {height_m: 0.9, pan_limits_deg: [-90, 90], tilt_limits_deg: [-60, 60]}
seed: 4
