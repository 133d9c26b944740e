# The state of the visual exploration of a base point (latched on exploration/state): published at each change of
# state and after each fixation, so a client reads the last one as the node's current state.
uint8 IDLE=0                        # no base point under way: at launch, or after STOP
uint8 EXPLORING=1                   # the base point's exploration is under way
uint8 PAUSED=2                      # under way but halted by PAUSE (RESUME goes on)
uint8 DONE=3                        # the base point ended (max_movements, or the field covered and nothing uninhibited)
Header header                       # stamp: when the state was published
uint8 state                         # IDLE, EXPLORING, PAUSED or DONE
uint32 base_point                   # the base point under way, or the last one (the node's base_point before any)
uint32 fixations                    # fixations of that base point so far, count (with DONE: all of them)
string reason                       # DONE: max_movements or "nothing left to look at"; IDLE after STOP: stopped
