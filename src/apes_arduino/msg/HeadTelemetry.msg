# Telemetry of the pan-tilt firmware (50 Hz), converted to SI units.
Header header                       # stamp: host receive time
float64 pan                         # measured pan angle, rad, positive left
float64 tilt                        # measured tilt angle, rad, positive up
float64 target_pan                  # the firmware's current pan target, rad
float64 target_tilt                 # the firmware's current tilt target, rad
int16 pwm_pan                       # signed motor PWM, -255..255
int16 pwm_tilt                      # signed motor PWM, -255..255
float32 current_pan                 # motor current, A
float32 current_tilt                # motor current, A
bool pan_at_limit                   # pan at a soft limit
bool tilt_at_limit                  # tilt at a soft limit
bool target_clamped                 # the last target was outside the limits and was clamped
bool overcurrent                    # a motor exceeded the current limit; motors braked
bool watchdog                       # no valid command for the watchdog period; motors holding/braked
uint32 loop_count                   # PD loop iterations since boot (wraps)
