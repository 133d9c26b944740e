# A node of a semantic scene/place model: a labelled object at a viewing direction (thesis ch. 3.2).
uint32 id                           # node id, unique within its graph
string label                        # class name; 'unknown' allowed
float32 label_probability           # share of the label votes (or mean probability), in [0, 1]
float64 pan                         # viewing direction in the graph's frame, rad, positive left
float64 tilt                        # viewing direction, rad, positive up
uint32 observations                 # how many times the object was observed, count
float64 range                       # distance from the head along the direction, m (depth camera); NaN unknown
