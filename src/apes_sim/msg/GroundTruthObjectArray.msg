# Ground truth of the simulated scene at the current base point (evaluation only).
Header header
uint32 base_point                   # index of the current base point
GroundTruthObject[] objects
