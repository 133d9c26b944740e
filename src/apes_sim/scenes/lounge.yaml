# Place 2 of the thesis: a student lounge (Fig. 3.10: chairs, tables, sofas, a bookshelf, a door, bright windows
# and background objects). Room centred on the origin (x in [-4.5, 4.5], y in [-3.5, 3.5]); xyz z is the height
# an object rests at.
name: lounge
room:
  size_m: [9.0, 7.0, 2.8]
  floor_rgb: [0.62, 0.46, 0.3]
  wall_rgb: [0.9, 0.86, 0.74]
  ceiling_rgb: [0.95, 0.94, 0.9]
  floor_texture: parquet
  wall_texture: plaster
objects:
  # A sitting corner: two sofas round a coffee table, a picture above.
  - {label: sofa, model: "builtin:sofa", xyz: [3.95, 0.6, 0.0], yaw_deg: 180}
  - {label: sofa, model: "builtin:sofa", xyz: [2.3, 2.95, 0.0], yaw_deg: -90, rgb: [0.22, 0.3, 0.5]}
  - {label: table, model: "builtin:coffee_table", xyz: [2.7, 0.9, 0.0], yaw_deg: 90}
  - {label: mug, model: objects/mug.urdf, xyz: [2.6, 0.7, 0.42], yaw_deg: 160, scale: 1.8, rgb: [0.9, 0.85, 0.2]}
  - {label: teddy, model: teddy_vhacd.urdf, xyz: [3.95, 1.3, 0.42], yaw_deg: 190, scale: 5.0}
  - {label: picture, model: "builtin:picture", xyz: [4.48, 0.6, 1.3], yaw_deg: 180, scale: 1.3}
  # A dining table with four chairs.
  - {label: table, model: "builtin:table", xyz: [2.6, -1.9, 0.0], yaw_deg: 0, rgb: [0.8, 0.66, 0.46]}
  - {label: chair, model: "builtin:chair", xyz: [2.3, -1.25, 0.0], yaw_deg: -90, rgb: [0.5, 0.32, 0.18]}
  - {label: chair, model: "builtin:chair", xyz: [3.0, -1.3, 0.0], yaw_deg: -80, rgb: [0.5, 0.32, 0.18]}
  - {label: chair, model: "builtin:chair", xyz: [2.2, -2.55, 0.0], yaw_deg: 95, rgb: [0.5, 0.32, 0.18]}
  - {label: chair, model: "builtin:chair", xyz: [1.65, -1.95, 0.0], yaw_deg: 10, rgb: [0.5, 0.32, 0.18]}
  - {label: box, model: "builtin:box", xyz: [2.8, -1.95, 0.75], yaw_deg: 20, size_m: [0.4, 0.3, 0.25]}
  # The door, with wooden shelves and a cabinet near it (the thesis's door/bookshelf confusion).
  - {label: door, model: "builtin:door", xyz: [4.46, -2.3, 0.0], yaw_deg: 180}
  - {label: bookshelf, model: "builtin:bookshelf", xyz: [0.8, -3.3, 0.0], yaw_deg: 90}
  - {label: bookshelf, model: "builtin:bookshelf", xyz: [-0.2, -3.3, 0.0], yaw_deg: 90, rgb: [0.4, 0.27, 0.16]}
  - {label: cabinet, model: "builtin:cabinet", xyz: [-1.2, 3.25, 0.0], yaw_deg: -90, rgb: [0.55, 0.4, 0.26]}
  # Bright windows on two walls.
  - {label: window, model: "builtin:window", xyz: [4.48, 2.3, 0.85], yaw_deg: 180}
  - {label: window, model: "builtin:window", xyz: [0.5, 3.48, 0.85], yaw_deg: -90}
  - {label: window, model: "builtin:window", xyz: [-1.5, -3.48, 0.85], yaw_deg: 90}
  # Background: plants, a bin, a ball, a lamp, a person walking through.
  - {label: plant, model: "builtin:plant", xyz: [4.1, 3.1, 0.0]}
  - {label: plant, model: "builtin:plant", xyz: [4.1, -3.1, 0.0], scale: 1.2, rgb: [0.3, 0.3, 0.32]}
  - {label: bin, model: "builtin:bin", xyz: [1.6, -3.2, 0.0], rgb: [0.2, 0.45, 0.25]}
  - {label: ball, model: soccerball.urdf, xyz: [1.4, 1.3, 0.0], scale: 0.3}
  - {label: person, model: "builtin:person", xyz: [3.3, -0.5, 0.0], yaw_deg: 160, rgb: [0.75, 0.55, 0.15]}
  - {label: light, model: "builtin:lamp", xyz: [2.5, 0.9, 2.74]}
  - {label: light, model: "builtin:lamp", xyz: [2.5, -1.9, 2.74]}
base_points:
  - [0.0, 0.0, 0]
  - [0.6, 1.4, -40]
  - [-0.5, -1.0, 20]
camera: {width: 640, height: 480, hfov_deg: 58, vfov_deg: 45, rate_hz: 10}
head: {height_m: 1.0, pan_limits_deg: [-90, 90], tilt_limits_deg: [-60, 60]}
seed: 2
