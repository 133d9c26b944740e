# object_recognition learner parameters (LearnerNodeParams): their defaults.
store: ~/.ros/apes/unknown           # unknown candidates: crops, features, the clustering's journal
learning: ~/.ros/apes/learning       # learned and refused bundles, ledger.jsonl
bundle: ""                           # the bundle the recogniser starts with; "" = the shipped default
cluster_threshold: 0.0               # tau_h, chord distance; 0 = the bundle's calibrated cluster_threshold
cluster_min_size: 40                 # tau_c: members that make a cluster a class
max_size_m: 1.5                      # larger unknown candidates are walls and floors, not stored (0: every size)
min_unknown_probability: 0.7         # less sure unknowns (parts of known objects, most often) are not stored
min_height_m: 0.05                   # unknowns whose point lies lower above the floor are the floor, not stored (0: off)
max_below_floor_m: 0.1               # ... and those whose lower edge, upright at their range, lies lower below it
floor_frame: base_footprint          # the head's height above the floor: head_frame's origin in floor_frame on tf,
head_frame: head_tilt_link           # ... the centre of the candidates' directions
head_height_m: 0.6                   # ... or this where tf has no transform (apes.urdf: 0.6 m)
load_service: recognizer/load_bundle # the recogniser's LoadBundle service
images_kept: 20                      # fixation images kept to cut their candidates' crops
