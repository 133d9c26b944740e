# attentive_robot/discovery parameters. Thesis values (docs/design.md, "Parameters") where the thesis gives one; the additions
# beyond the thesis are documented, with their measured effect, in attentive_robot.discovery.pipeline.DiscoveryParams.
seg_sigma: 0.7              # Felzenszwalb sigma
seg_k: 150.0                # Felzenszwalb k at 640x480 (thesis)
seg_min_size: 1000          # min segment size in px at 640x480, scaled by area to the working resolution
working_width: 256          # segmentation resolution (fps >= 20 on one core)
working_height: 192
seg_k_working: 600.0        # k at the working resolution, tuned on the simulated scenes (set it to seg_k for the thesis k)
sig_weights: [0.8, 0.7, 0.5, 0.0]   # position, area, colour, edge weights of the signature distance
seg_match_threshold: 0.5    # max signature distance of a valid match (tau_s as a match cost), tuned
track_window: 10            # previous region graphs an unmatched segment is tried against (tau_w)
coherence_lifespan: 5       # lifespan in frames at which a segment becomes a candidate (tau_s as lifespan)
# position_scale_deg: 58.0  # position normalisation of the signature in deg; unset = the camera's horizontal FOV
extra_levels: [[128, 96, 600.0, 2000], [128, 96, 200.0, 1000]]  # further levels (w, h, k, min_size@640x480); [] = none
dedup_iou: 0.7              # a later level's candidate overlapping an earlier one's by more is dropped
merge_sliver_ratio: 1.6     # merge one-pixel rims into their neighbour (0 = off)
merge_delta_e: 0.0          # merge adjacent segments closer than this in CIELAB (0 = off, as measured best)
merge_max_edge: 12.0        # ... unless their shared boundary is stronger than this
min_candidate_frac: 0.0075  # smallest candidate as a fraction of the image (0.005 is DESIGN's visibility threshold)
reid_distance: 1.0          # an unmatched segment takes over a lost track within this many disk radii (0 = off)
reid_colour: 0.05           # ... when its mean colour is this close (mean normalised CIELAB difference)
steady_max_area_change: 0.05      # steadiness rule: running mean of the relative size change (0 = rule off)
steady_max_position_change: 0.1   # ... and of the centroid jump in angular radii, between observations
steady_alpha: 0.15          # weight of the newest observation in those running means
steady_max_edge_change: 0.6 # ... while the head turns, border segments: jump of the edges away from the border (0 = not measured)
track_partial_max_turn: 0.1 # tracking: the size of a segment cut by the border is not compared while the head pans (turns < this share of the hfov a frame; 0 = off)
track_lock_mutual: "off"        # tracking: "all" or "partial" (segments cut by the border while the head pans): a node and a track that are each other's best match keep each other; "off": the most matches first
track_drift_min_matches: 5  # tracking: previous segments moved by the view's common motion (median shift of at least this many matches; 0 = off)
steady_lifespan: 2          # lifespan at which a steady track is a candidate (stands in for coherence_lifespan)
still_min_age_s: 0.4        # ... while the head is still (turned less than a working pixel since the last frame), once seen this long (s; 0 = off)
sprawl_max_fill: 0.0        # candidates filling less than this of their bounding box (0.3 measured; 0 = off) ...
sprawl_min_gradient: 12.0   # ... with a mean grey-level gradient above this inside are not reported (0 fill = off) ...
sprawl_max_frac: 0.0        # ... if they cover less than this share of the image (0.03 with 0.3 and 10 measured; 0 = any size)
agreement_levels: [2]       # levels whose candidates must overlap a region of another level ...
agreement_iou: 0.5          # ... by more than this IoU
range_jump: 0.1             # with depth: cut segments where the range jumps by more than this share (0: off)
nested_min_share: 0.5       # a candidate with this share (up to 0.95) inside another level's larger one is dropped (0: off)
# node
publish_debug_image: true   # discovery/debug_image: candidates green, other segments red (Fig. 2.4)
send_masks: true            # candidate masks (bbox crops) in the ObjectCandidate messages
max_extrapolation_s: 0.1    # joint states may be this far from an image stamp
head_from_images: false     # head angles estimated from the image motion instead of joint_states (no head, no joint states)
depth_match_s: 0.05         # the depth image within this of an image's stamp gives its candidates' ranges
depth_buffer: 10            # depth images kept for that match
