/* Build-time constants of the APES pan-tilt firmware.
 * Shared by the AVR build, the host unit tests and the simavr motor model
 * (the model reads the pot calibration from here so the simulated pot and
 * the firmware agree; on a real head these come from a calibration run). */
#ifndef PANTILT_CONFIG_H
#define PANTILT_CONFIG_H

#define PT_FW_VERSION      "1.0.0"
#define PT_PROTO_VERSION   1

/* Timing: the control step runs once per Timer1 tick. */
#define PT_LOOP_HZ         1000
#define PT_TELEM_PERIOD_MS 20     /* 50 Hz telemetry */
#define PT_STATUS_PERIOD_MS 200   /* 5 Hz status (counters) */
#define PT_STATUS_PHASE_MS 10     /* offset so STA never shares a tick with TEL
                                     (both are scheduled from the first step) */

/* Framing: a frame is '$' body '*' H H, at most PT_MAX_FRAME chars (CR/LF not counted). */
#define PT_MAX_FRAME       80
#define PT_MAX_BODY        (PT_MAX_FRAME - 4)

/* Soft limits and safety. */
#define PT_LIMIT_CDEG      9000   /* +-90.00 deg, both axes */
#define PT_LIMIT_FLAG_CDEG 50     /* at-limit flag within 0.5 deg of a soft limit */
#define PT_INPOS_CDEG      50     /* in-position flag band (0.5 deg) */
#define PT_WATCHDOG_MS     500
#define PT_OC_MA           1000   /* overcurrent threshold ... */
#define PT_OC_MS           100    /* ... sustained this long (a step's inrush is ~10 ms) */
#define PT_HOLD_BAND_CDEG  10     /* no deadband kick when |error| <= this (anti-hunting) */

/* Reference shaping: speed-up limited to PT_AMAX_DPS2; the approach to the
 * target is exponential with time constant 2^PT_REF_SHIFT ms (32 ms), so the
 * reference never stops abruptly at vmax (which made the head overshoot). */
#define PT_AMAX_DPS2       2000
#define PT_REF_SHIFT       5

/* Potentiometer calibration (ADC counts, 5 V reference, 10 bit).
 * counts = zero + cpd * angle_deg; cpd is stored x100. Tilt pot is mounted
 * reversed (negative slope) on this head. */
#define PT_PAN_ZERO_COUNTS   512
#define PT_PAN_CPD_X100      500
#define PT_TILT_ZERO_COUNTS  530
#define PT_TILT_CPD_X100     (-480)

/* Current sense: Arduino Motor Shield R3, 1.65 V/A; 5 V / 1023 counts
 * -> 2.962 mA per count (Q16: 194118). */
#define PT_MA_PER_COUNT_Q16  ((int32_t)194118)

/* Default controller parameters (wire units, see README):
 * kp [PWM/deg x100], kd [PWM/(deg/s) x1000], kff [PWM/(deg/s) x1000],
 * deadband [PWM], vmax [deg/s]. Tuned against the motor model in sim/. */
#define PT_DEF_KP        5000
#define PT_DEF_KD        1000
#define PT_DEF_KFF       300
#define PT_DEF_DEADBAND  14
#define PT_DEF_VMAX_DPS  110

/* Accepted ranges for the GAIN command. */
#define PT_KP_MAX        20000
#define PT_KD_MAX        10000
#define PT_KFF_MAX       10000
#define PT_DEADBAND_MAX  100
#define PT_VMAX_MIN      1
#define PT_VMAX_MAX      180

#endif
