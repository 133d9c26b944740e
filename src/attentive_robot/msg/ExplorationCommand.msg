# A command to the visual exploration (exploration/command); the node answers on exploration/state.
uint8 START=1                       # explore base_point from scratch (also resets discovery's tracks)
uint8 PAUSE=2                       # halt the exploration under way (the movement in progress is not recorded)
uint8 RESUME=3                      # go on with the paused exploration
uint8 STOP=4                        # end the exploration under way; the state becomes IDLE
uint8 command                       # START, PAUSE, RESUME or STOP (0 and other values are refused)
uint32 base_point                   # START: index of the base point the robot stands at; ignored otherwise
