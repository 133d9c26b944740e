# apes_sim/sim_camera parameters.
scene: lab                 # bundled scene name (lab, lounge) or a scene file path
base_point: 0              # base point the robot starts at
rate_hz: 0.0               # camera rate; 0 = the scene's camera.rate_hz
width: 0                   # image width (same optics, aspect kept); 0 = the scene's camera.width
publish_ground_truth: true # instance image and object table (evaluation only)
move_on_mission_next: false # the base moves to the base point each mission/next names (explore_place.launch sim:=true)
