# A second scene no model is trained on and nothing was tuned on: a living-and-work studio. The objects are of the
# bundled class set in new arrangements (a person before a wall, a teddy on a sofa, a ball on the floor).
name: studio
room:
  size_m: [6.5, 6.0, 2.6]
  floor_rgb: [0.55, 0.42, 0.3]
  wall_rgb: [0.86, 0.83, 0.76]
  ceiling_rgb: [0.95, 0.95, 0.93]
  floor_texture: parquet
  wall_texture: plaster
objects:
  - {label: sofa, model: "builtin:sofa", xyz: [2.6, -1.2, 0.0], yaw_deg: 180, rgb: [0.35, 0.4, 0.3]}
  - {label: table, model: "builtin:coffee_table", xyz: [1.6, -1.3, 0.0], yaw_deg: 0}
  - {label: mug, model: objects/mug.urdf, xyz: [1.6, -1.2, 0.42], yaw_deg: 30, scale: 2.2, rgb: [0.2, 0.4, 0.8]}
  - {label: plant, model: "builtin:plant", xyz: [2.9, 0.2, 0.0]}
  - {label: bookshelf, model: "builtin:bookshelf", xyz: [0.5, -2.85, 0.0], yaw_deg: 90, rgb: [0.6, 0.45, 0.3]}
  - {label: picture, model: "builtin:picture", xyz: [3.22, -1.2, 1.5], yaw_deg: 180}
  - {label: light, model: "builtin:lamp", xyz: [1.2, -0.5, 2.54]}
  - {label: table, model: "builtin:table", xyz: [1.0, 2.0, 0.0], yaw_deg: 0, rgb: [0.8, 0.78, 0.7]}
  - {label: monitor, model: "builtin:monitor", xyz: [1.2, 2.4, 0.75], yaw_deg: -90}
  - {label: computer, model: "builtin:pc_tower", xyz: [1.6, 2.6, 0.0], yaw_deg: -90, rgb: [0.2, 0.2, 0.22]}
  - {label: chair, model: "builtin:chair", xyz: [1.0, 1.4, 0.0], yaw_deg: 90, rgb: [0.5, 0.2, 0.2]}
  - {label: bin, model: "builtin:bin", xyz: [2.2, 2.6, 0.0], rgb: [0.3, 0.3, 0.3]}
  - {label: window, model: "builtin:window", xyz: [-0.5, 2.98, 1.0], yaw_deg: -90}
  - {label: door, model: "builtin:door", xyz: [-1.8, -2.98, 0.0], yaw_deg: 90}
  - {label: ball, model: soccerball.urdf, xyz: [2.0, 0.9, 0.0], scale: 0.3}
  - {label: teddy, model: teddy_vhacd.urdf, xyz: [2.6, -1.4, 0.42], yaw_deg: 180, scale: 5.0}
  - {label: person, model: "builtin:person", xyz: [2.2, 0.9, 0.0], yaw_deg: 170, rgb: [0.2, 0.3, 0.5]}
  - {label: cabinet, model: "builtin:cabinet", xyz: [3.0, 1.6, 0.0], yaw_deg: 180, rgb: [0.75, 0.72, 0.68]}
base_points:
  - [0.0, 0.0, 0]
  - [0.3, 0.8, 25]
camera: {width: 640, height: 480, hfov_deg: 58, vfov_deg: 45, rate_hz: 10}
head: {height_m: 0.9, pan_limits_deg: [-90, 90], tilt_limits_deg: [-60, 60]}
seed: 7
