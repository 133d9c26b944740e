# apes_arduino/simavr_head parameters (the real firmware in simavr; apes_arduino.node_params.SimavrHeadParams).
rtf: 1.0          # simulated real-time factor (0 = as fast as the host runs)
link: ""          # stable symlink to the simulator's pty; "" = $ROS_HOME/apes_head_tty (arduino.launch sets it)
extra_args: ""    # further pantilt_sim options, e.g. "--noise-mv 3" (ADC noise)
