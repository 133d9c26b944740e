# Telemetry of the pan-tilt firmware (50 Hz), converted to SI units. Protocol: firmware/arduino_pantilt/README.md.
Header header                       # stamp: host receive time
uint32 mcu_time_ms                  # the firmware's clock (1 ms control ticks since boot), ms
float64 pan                         # measured pan angle, rad, positive left
float64 tilt                        # measured tilt angle, rad, positive up
float64 target_pan                  # the firmware's current pan target (after clamping), rad
float64 target_tilt                 # the firmware's current tilt target (after clamping), rad
int16 pwm_pan                       # signed motor PWM, -255..255 (0 while braking)
int16 pwm_tilt                      # signed motor PWM, -255..255
float32 current_pan                 # motor current magnitude, A
float32 current_tilt                # motor current magnitude, A
bool pan_at_limit                   # pan within 0.5 deg of a soft limit
bool tilt_at_limit                  # tilt within 0.5 deg of a soft limit
bool target_clamped                 # the last target was outside the limits and was clamped
bool overcurrent                    # a motor exceeded the current limit; that axis is braked until cleared
bool watchdog                       # no valid command for 500 ms; the head holds where it is
bool stopped                        # a stop command braked both axes
bool in_position                    # both axes settled on their targets (within 0.5 deg)
uint16 flags                        # the raw flag word (bit meanings in the firmware README)
uint32 loop_count                   # PD loop iterations executed (wraps at 65536)
