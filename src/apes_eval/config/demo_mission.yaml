# apes_eval/demo_mission parameters (apes_eval.node_params.DemoMissionParams, then the mission's waits
# spm.mission.MissionParams); demo.launch sets out_dir, scene and base_points from its arguments.
out_dir: out/demo     # outputs: panorama, scanpath figure, fixations, summary
scene: lab            # the simulated scene, for the report
base_points: []       # base points to explore, in order; [] = every base point of the scene
stitch_every: 2       # every n-th camera frame goes into the panorama
deg_per_px: 0.25      # panorama resolution
label_wait_s: 10.0    # after a base point, wait this long for the labels of its last fixations
hold_s: 0.0           # once the outputs are written, keep the robot and rviz up this long (Ctrl-C ends it sooner)
missions: 1           # missions one after the other, each from an emptied place; 0 = until stopped (./apes soak)
start_wait_s: 30.0    # a base point whose exploration has not started by then is an error
timeout_s: 900.0      # a base point not done by then is an error
merge_wait_s: 60.0    # how long the place model may take to merge a base point
explore_again: 1      # a done base point not merged (the place model crashed) is explored again this often
recognizer_wait_s: 300.0  # at the start, wait this long for the recogniser's model (recognize_image served); 0: not
