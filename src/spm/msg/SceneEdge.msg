# A spatial relation between two nodes of a scene graph (within edge_radius).
uint32 source                       # node id
uint32 target                       # node id
float64 angular_distance            # great-circle distance between the nodes' directions, rad
