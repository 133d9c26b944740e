# The topics of every mission recording, written once: explore_place.launch record:=true, demo.launch record:=true
# and `rosrun spm record_mission _bag:=FILE.bag` by hand (spm.recording). Names are relative to the recorder's
# namespace and resolved with its remaps, so a launch file that remaps the camera records the camera it uses.
# A topic nobody publishes (the ground truth on the robot) is simply absent from the bag.
topics:
  - apes/mission_info                 # what the bag is a record of: parameters, code revision, bundle, scene or place
  - camera/rgb/image_raw              # the colour image (the Xtion's; the simulated camera's)
  - camera/rgb/camera_info
  - joint_states                      # the head's measured angles
  - head/telemetry
  - discovery/candidates
  - exploration/fixation
  - exploration/state
  - exploration/done
  - exploration/command
  - mission/next                      # the operator's gos
  - recognition/labelled_candidates
  - spm/graph
  - spm/ssm
  - spm/matches                       # each merge's pairs and the base's estimated pose (the report's Fig. 3.7)
  - spm/pending_looks
  - diagnostics
  - ground_truth/objects              # simulation only
  - ground_truth/instances            # simulation only
depth:
  - camera/depth_registered/image_raw # with the recorder's ~depth (ranges; ./apes eval discovery --bag cuts at them)
# Recorded at most the recorder's ~image_rate_hz (0: every message), as ~throttled/<name> in the bag, with their
# message types: the camera's 30 Hz stream and discovery's candidates (their masks) at every frame would fill a disk
# (docs/field.md has the sizes); every fixation's own image and candidates are in exploration/fixation.
throttled:
  camera/rgb/image_raw: sensor_msgs/Image
  camera/depth_registered/image_raw: sensor_msgs/Image
  discovery/candidates: attentive_robot/ObjectCandidateArray
