/* Model-in-the-loop: the host-compiled core against sim/motor_model with
 * the same ADC quantisation as the simavr harness. Used by the unit tests
 * (step-response regression) and as a fast gain-tuning tool. */
#ifndef CLOSED_LOOP_H
#define CLOSED_LOOP_H

#include "pantilt_core.h"
#include "motor_model.h"

typedef struct {
    double settle_s;      /* 2 % band settling time of the step (measured angle) */
    double overshoot_pct;
    double sse_deg;       /* |mean(measured) - target| over 1.0..1.5 s after the step */
    double true_sse_deg;  /* same on the model's true angle */
    double peak_ma;
    int max_pwm;
} step_metrics_t;

/* Command a pan step 0 -> step_deg (tilt held at 0) after 0.3 s; gains NULL
 * = firmware defaults, else {kp, kd, kff, deadband, vmax}. */
void closed_loop_step(double step_deg, const int32_t *gains, step_metrics_t *m);

#endif
