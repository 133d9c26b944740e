# Place 1 of the thesis: a cluttered robotics laboratory (Fig. 2.4: walls, ceiling, light fixtures, picture
# frames, desks, monitors, chairs), with the lab's robots parked on the floor.
# Room centred on the origin (x in [-4, 4], y in [-3, 3]); xyz z is the height an object rests at.
name: lab
room:
  size_m: [8.0, 6.0, 3.0]
  floor_rgb: [0.6, 0.6, 0.57]
  wall_rgb: [0.86, 0.85, 0.8]
  ceiling_rgb: [0.93, 0.93, 0.92]
  floor_texture: linoleum
  wall_texture: plaster
objects:
  # Two desks along the far wall, each with monitors; desk chairs in front of them.
  - {label: table, model: "builtin:table", xyz: [2.9, 1.0, 0.0], yaw_deg: 90}
  - {label: table, model: "builtin:table", xyz: [2.9, -1.0, 0.0], yaw_deg: 90, rgb: [0.62, 0.47, 0.32]}
  - {label: monitor, model: "builtin:monitor", xyz: [3.1, 1.35, 0.75], yaw_deg: 185}
  - {label: monitor, model: "builtin:monitor", xyz: [3.1, 0.65, 0.75], yaw_deg: 175}
  - {label: monitor, model: "builtin:monitor", xyz: [3.1, -1.0, 0.75], yaw_deg: 180, rgb: [0.2, 0.2, 0.22]}
  - {label: chair, model: "builtin:chair", xyz: [2.2, 1.6, 0.0], yaw_deg: 20, rgb: [0.18, 0.24, 0.5]}
  - {label: chair, model: "builtin:chair", xyz: [2.1, -1.45, 0.0], yaw_deg: -30, rgb: [0.45, 0.12, 0.1]}
  - {label: computer, model: "builtin:pc_tower", xyz: [3.05, -1.55, 0.0], yaw_deg: 180}
  - {label: mug, model: objects/mug.urdf, xyz: [2.55, 0.3, 0.75], yaw_deg: 200, scale: 2.2}
  - {label: mug, model: objects/mug.urdf, xyz: [2.6, -0.45, 0.75], yaw_deg: 120, scale: 2.2, rgb: [0.15, 0.35, 0.8]}
  - {label: duck, model: duck_vhacd.urdf, xyz: [2.6, 1.05, 0.75], yaw_deg: 200, scale: 4.0}
  # Fixtures on the walls and the ceiling.
  - {label: picture, model: "builtin:picture", xyz: [3.98, 0.0, 1.5], yaw_deg: 180}
  - {label: picture, model: "builtin:picture", xyz: [3.98, -1.9, 1.45], yaw_deg: 180, rgb: [0.6, 0.6, 0.62]}
  - {label: window, model: "builtin:window", xyz: [2.6, 2.98, 0.95], yaw_deg: -90}
  - {label: whiteboard, model: "builtin:whiteboard", xyz: [1.4, -2.98, 0.85], yaw_deg: 90}
  - {label: light, model: "builtin:lamp", xyz: [1.2, 0.0, 2.94]}
  - {label: light, model: "builtin:lamp", xyz: [3.0, 1.5, 2.94]}
  - {label: light, model: "builtin:lamp", xyz: [3.0, -1.5, 2.94]}
  # Storage along the side walls.
  - {label: bookshelf, model: "builtin:bookshelf", xyz: [0.9, 2.8, 0.0], yaw_deg: -90}
  - {label: cabinet, model: "builtin:cabinet", xyz: [3.7, -2.45, 0.0], yaw_deg: 180}
  - {label: teddy, model: teddy_vhacd.urdf, xyz: [3.7, -2.4, 0.9], yaw_deg: 150, scale: 5.0}
  - {label: box, model: "builtin:box", xyz: [2.6, -2.5, 0.0], yaw_deg: 15, size_m: [0.6, 0.5, 0.45]}
  - {label: bin, model: "builtin:bin", xyz: [2.0, 2.35, 0.0]}
  # The lab's robots, parked.
  - {label: robot, model: r2d2.urdf, xyz: [1.4, -1.5, 0.0], yaw_deg: 120, scale: 0.8}
  - {label: robot, model: husky/husky.urdf, xyz: [1.9, -2.2, 0.0], yaw_deg: 160}
  - {label: robot, model: racecar/racecar.urdf, xyz: [1.2, 1.1, 0.0], yaw_deg: 200, scale: 1.5}
  - {label: ball, model: soccerball.urdf, xyz: [1.6, 1.9, 0.0], scale: 0.3}
  - {label: person, model: "builtin:person", xyz: [3.4, 2.3, 0.0], yaw_deg: -140, rgb: [0.2, 0.45, 0.3]}
base_points:
  - [0.0, 0.0, 0]
  - [0.4, -0.9, 35]
camera: {width: 640, height: 480, hfov_deg: 58, vfov_deg: 45, rate_hz: 10}
head: {height_m: 0.9, pan_limits_deg: [-90, 90], tilt_limits_deg: [-60, 60]}
seed: 1
