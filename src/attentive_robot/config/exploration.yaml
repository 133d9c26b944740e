# attentive_robot/exploration parameters (angles in degrees): the defaults of ExplorerParams, GazeLoopParams and
# ExplorationNodeParams (a test keeps them equal). Thesis values (docs/design.md, "Parameters") where it gives one; the choices
# beyond it are measured in ExplorerParams' docstring, and ExplorerParams.thesis() is the literal method.
# Explorer (attentive_robot.exploration.explorer.ExplorerParams)
inhibition_radius_deg: 25.0   # epsilon: candidates this close to a past fixation are inhibited (eq. 2.2)
max_movements: 49             # fixations per base point (the thesis's experiment)
pan_limits_deg: [-90.0, 90.0] # reachable field F of the thesis (keep within the head's limits)
tilt_limits_deg: [-90.0, 90.0]
hfov_deg: 58.0                # camera field of view, for the coverage of the field
vfov_deg: 45.0
gain: 1.0                     # ascent gain (1 = full mean-shift step)
max_step_deg: 10.0            # ascent step bound
tol_deg: 0.05                 # the ascent stops when its step is shorter
max_iterations: 500           # ascent iteration bound
min_move_deg: 1.0             # an ascent ending closer than this to its start means "already there"
coverage_cell_deg: 40.0       # coverage grid cell, about one image: a coverage movement reveals a whole cell,
                              # so a base point needs fewer (thesis(): 5)
coverage_order: tour          # with nothing uninhibited: "nearest" unseen cell (docs/design.md, gap 3) or "tour": the first of
                              # the shortest open path through the unseen cells and the remembered candidates
scaled_ascent: true           # false: plain gradient steps of eq. 2.1
memory_radius_deg: 60.0       # beyond the thesis (0 = thesis): with nothing uninhibited in view, first climb the APF
                              # of uninhibited candidates remembered from earlier movements within this radius,
                              # then coverage (fewer movements to the objects)
# gaze loop (attentive_robot.exploration.gaze_loop.GazeLoopParams)
candidate_memory_s: 0.0       # > 0: the APF sees the candidates of the last N s, not only the latest frame's (0 =
                              # thesis; finds objects sooner but lengthens the scanpath)
dwell_s: 0.5                  # after settling, frames this long before the fixation's candidate set (5 at 10 Hz = coherence)
start_wait_s: 3.0             # the first movement waits this long for the first candidates
candidate_wait_s: 2.0         # after the dwell, wait this long for a fresh candidate set, then fixate without one
second_look_rounds: 2         # beyond the thesis (0 = thesis): once the explorer is done, rounds of looks at what the
                              # place model saw but has not named coherently (spm/pending_looks)
second_look_radius_deg: 20.0  # one second look serves every reported direction within this radius
# node (attentive_robot.node_params.ExplorationNodeParams)
autostart: false              # start exploring base_point at launch (else wait for a START on exploration/command)
base_point: 0                 # the base point autostart explores (and the state's before any START)
look_at_timeout_s: 6.0        # LookAt goal timeout (0 = the head's default)
look_at_tolerance_deg: 0.0    # LookAt tolerance (0 = the head's default)
result_slack_s: 2.0           # a LookAt without a result this long after its timeout is cancelled
image_match_s: 0.02           # the fixation's image: the buffered image within this of the candidates' stamp
image_buffer: 30              # camera images kept for that match (3 s at 10 Hz)
reset_discovery: true         # START also resets discovery's tracks (discovery/reset)
frame_id: base_link           # frame of the fixations and markers
head_height_m: 0.59           # head (pan and tilt axes) above base_link, the markers' sphere centre (apes.urdf)
marker_radius_m: 1.0          # radius of the sphere the markers are drawn on
apf_image_width: 180          # exploration/apf_image size (the field's pan by tilt)
apf_image_height: 180
second_look_wait_s: 3.0       # wait this long for the place model's report before a round of second looks
