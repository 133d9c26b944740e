# attentive_robot/discovery parameters. Thesis values (DESIGN.md table) where the thesis gives one.
seg_sigma: 0.7              # Felzenszwalb sigma
seg_k: 150.0                # Felzenszwalb k at 640x480 (thesis)
seg_min_size: 1000          # min segment size in px at 640x480, scaled by area to the working resolution
working_width: 256          # segmentation resolution (fps >= 20 on one core)
working_height: 192
seg_k_working: 400.0        # k at the working resolution (ROS parameters cannot be null: set it to seg_k for the thesis k); tuned on the simulated scenes
sig_weights: [0.8, 0.7, 0.5, 0.0]   # position, area, colour, edge weights of the signature distance
seg_match_threshold: 0.25   # max signature distance of a valid match (tau_s as a match cost)
track_window: 10            # previous region graphs an unmatched segment is tried against (tau_w)
coherence_lifespan: 5       # lifespan in frames at which a segment becomes a candidate (tau_s as lifespan)
# position_scale_deg: 58.0  # position normalisation of the signature in deg; unset = the camera's horizontal FOV
merge_delta_e: 6.0          # merge adjacent segments closer than this in CIELAB (0 = thesis behaviour)
merge_max_edge: 12.0        # ... unless their shared boundary is stronger than this
min_candidate_frac: 0.0     # smallest candidate as a fraction of the image (0 = no filter)
# node
publish_debug_image: true   # discovery/debug_image: candidates green, other segments red (Fig. 2.4)
send_masks: true            # candidate masks (bbox crops) in the ObjectCandidate messages
max_extrapolation_s: 0.1    # joint states may be this far from an image stamp
