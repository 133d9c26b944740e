# The labelled candidates of one fixation.
Header header                       # stamp: the fixation's image stamp; frame_id: base frame
uint32 fixation_index               # index k of the fixation they come from
uint32 base_point                   # base point index
string backbone                     # name of the network that produced labels and features
LabelledCandidate[] candidates
