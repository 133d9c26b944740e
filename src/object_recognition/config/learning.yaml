# object_recognition learner parameters (LearnerNodeParams): their defaults.
store: ~/.ros/apes/unknown           # unknown candidates: crops, features, the clustering's journal
learning: ~/.ros/apes/learning       # learned and refused bundles, ledger.jsonl
bundle: ""                           # the bundle the recogniser starts with; "" = the shipped default
cluster_threshold: 0.0               # tau_h, chord distance; 0 = the bundle's calibrated cluster_threshold
cluster_min_size: 40                 # tau_c: members that make a cluster a class
max_size_m: 1.5                      # larger unknown candidates are walls and floors, not stored (0: every size)
min_unknown_probability: 0.7         # less sure unknowns (parts of known objects, most often) are not stored
load_service: recognizer/load_bundle # the recogniser's LoadBundle service
images_kept: 20                      # fixation images kept to cut their candidates' crops
