# apes_eval/replay_start parameters (apes_eval.node_params.ReplayStartParams): their defaults.
ready_wait_s: 300.0   # wait this long for the replay's recogniser and place model before the bag plays
settle_s: 2.0         # then give their subscribers this long to connect to the player's topics
