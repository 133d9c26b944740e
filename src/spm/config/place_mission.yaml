# spm/place_mission parameters (spm.node_params.PlaceMissionParams, then the mission's waits spm.mission.MissionParams);
# explore_place.launch sets base_points, prompt, place and database (the spm node's).
base_points: [0, 1]   # the base points of the place, in the order the robot visits them
prompt: console       # console: Enter on the terminal (topic without one); topic: mission/next (std_msgs/UInt32)
place: default        # the place the spm node merges into: the mission is stored beside it
database: ~/.ros/apes/places.db # the spm node's place database
start_wait_s: 30.0    # a base point whose exploration has not started by then is reported
timeout_s: 900.0      # a base point not done by then is stopped and reported
merge_wait_s: 60.0    # how long the place model may take to merge a base point
explore_again: 1      # a done base point not merged (the place model crashed) is explored again this often
recognizer_wait_s: 300.0 # at the start, wait this long for the recogniser's model (recognize_image served); 0: not
