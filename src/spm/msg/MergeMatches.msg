# One base point's SSM merged into the place's SPM (thesis Fig. 3.7): its matches and the base's estimated pose.
Header header                     # frame_id: the place frame (the first base point's base_link)
string place
uint32 base_point
uint32[] ssm_nodes                # each match: the node of the base point's SSM (spm/ssm) ...
uint32[] spm_nodes                # ... and the node of the SPM before the merge it was matched with
float64[] costs                   # eq. 3.1's cost of each match
uint32[] merged_nodes             # for each SSM node, its node in the merged SPM (spm/graph)
geometry_msgs/Pose2D base_pose    # the base at this base point in the place frame (x, y m; theta rad)
bool planar                       # true: from the nodes' points (ranges); false: a turn only, no translation known
