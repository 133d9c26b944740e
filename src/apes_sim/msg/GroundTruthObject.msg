# Ground truth of one simulated object. For evaluation only: no perception node may subscribe to it.
uint32 id                           # instance id, as in the instance image
string label                        # semantic class
geometry_msgs/Point centroid        # world position of the centroid, m
float64 pan                         # direction of the centroid from the head at the current base point, rad
float64 tilt                        # rad
