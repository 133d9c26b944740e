# spm parameters: the shipped values (spm.params.SpmParams; thesis values in SpmParams.thesis()). Degrees.
edge_radius_deg: 15.0          # tau_d: max angular distance for an SSM edge
max_edges: 4                   # N_r: max spatial relations per node
label_coherence: 2             # tau_j: consecutive observations a label must persist (thesis 4)
match_weights: [1.0, 0.2, 0.2] # alpha_1..3: SSM-SPM matching cost weights (eq. 3.1)
match_threshold: 1.0           # tau_m (ch. 3): max matching cost (thesis 2)
match_radius_deg: 25.0         # registered SSM-SPM pairs farther apart are not one object (epsilon)
use_ranges: true               # nodes' ranges (depth camera): planar registration of base points, distance gate
match_distance_m: 0.6          # with ranges: registered nodes farther apart are not one object, m
upright_join_m: 0.5            # with ranges: nodes of one label closer horizontally are one object, m (0: off)
track_range_ratio: 1.25        # with ranges: a candidate continues no track at this range ratio or more (0: off)
min_size_fraction: 0.5         # with ranges: a node below this fraction of its class's typical size is a fragment (0: off)
literal_label_term: false      # eq. 3.1's third term as printed instead of the corrected count (docs/design.md, gap 4)
database: ~/.ros/apes/places.db
place: default                 # the place merged into at start-up (loaded when stored)
frame_id: base_link            # the robot's frame: a base point's SSM and its markers
place_frame: place             # the place's fixed frame (the first base point's): the SPM, on tf below frame_id
head_height_m: 0.59            # head pan-tilt centre above frame_id's origin, m (centre of the marker sphere)
marker_radius_m: 1.2           # radius of the marker sphere around the head, m
label_wait_s: 10.0             # a done base point waits this long for the labels of all its fixations
bundle: ""                     # the recogniser's model bundle, for its class sizes (rule 7); empty: the shipped one
