# apes_head/head_controller parameters (angles in degrees, as the thesis's Table A.2).
backend: ideal               # firmware (apes_arduino: the Arduino or simavr) or ideal; head.launch sets it
rate_hz: 50.0                # control and joint_states rate
max_rate_deg_s: 120.0        # incremental setpoint slew rate
tolerance_deg: 0.5           # LookAt reached within this angle
settle_speed_deg_s: 3.0      # settled: slower than this ...
settle_time_s: 0.1           # ... for this long
timeout_s: 6.0               # LookAt fails with reason 'timeout' after this
pan_limits_deg: [-90.0, 90.0]
tilt_limits_deg: [-90.0, 90.0]
telemetry_timeout_s: 0.5     # firmware backend: head state older than this is stale (goals abort with 'no telemetry')
ideal_max_speed_deg_s: 180.0 # ideal backend: per-axis speed of the kinematic head
