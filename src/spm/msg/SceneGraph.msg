# A semantic scene graph: a temporary SSM, an SSM of one base point, or the SPM of a place.
uint8 TEMPORARY_SSM=0
uint8 SSM=1
uint8 SPM=2
Header header                       # stamp: when the graph was made; frame_id: the frame of its directions
string place                        # place name
uint8 kind                          # TEMPORARY_SSM, SSM or SPM
uint32 base_point                   # base point index (SSMs); for an SPM, the number of base points merged
SceneNode[] nodes
SceneEdge[] edges
