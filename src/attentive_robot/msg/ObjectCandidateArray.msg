# The object candidates of one camera frame.
Header header                       # stamp: the image's stamp; frame_id: the base frame the directions are in
float64 head_pan                    # head pan at the image stamp (interpolated joint state), rad
float64 head_tilt                   # head tilt at the image stamp, rad
uint32 segments                     # segments in this frame (coherent or not), count
ObjectCandidate[] candidates        # the coherent candidates
