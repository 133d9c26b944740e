#include "closed_loop.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SUBSTEPS 10 /* model at 10 kHz, control at 1 kHz */

static uint16_t adc_of_mv(double mv)
{
    /* same as simavr: integer millivolts in, floor(mV * 1023 / Vref) out */
    uint32_t imv = (uint32_t)lround(mv);
    uint32_t c = imv * 1023u / 5000u;
    return (uint16_t)(c > 1023 ? 1023 : c);
}

static void send(pt_t *pt, const char *body)
{
    char fr[96];
    size_t n = pt_frame_wrap(fr, sizeof(fr), body, strlen(body)), i;
    for (i = 0; i < n; i++)
        pt_rx_byte(pt, (uint8_t)fr[i]);
}

void closed_loop_step(double step_deg, const int32_t *gains, step_metrics_t *m)
{
    static pt_t pt; /* big: keep it off the stack */
    axis_params_t prm[2];
    axis_state_t st[2];
    pt_drive_t out[2] = {{0, 1}, {0, 1}};
    const uint32_t t_step = 300, t_end = 1800;
    double meas_max = -1e9, sum = 0, tsum = 0;
    uint32_t last_out = t_step, n = 0, t;
    uint8_t c;
    char body[80];

    memset(m, 0, sizeof(*m));
    pt_init(&pt);
    axis_default_params(&prm[0], 0);
    axis_default_params(&prm[1], 1);
    axis_init_state(&st[0], 0.0);
    axis_init_state(&st[1], 0.0);

    for (t = 1; t <= t_end; t++) {
        pt_inputs_t in;
        int k, i;
        /* ADC is sampled at the start of the tick, as in the sketch */
        for (i = 0; i < 2; i++) {
            in.pot[i] = adc_of_mv(axis_pot_mv(&prm[i], &st[i]));
            in.cur[i] = adc_of_mv(axis_sense_mv(&prm[i], &st[i]));
        }
        in.cur_valid = (uint8_t)(1u << (t & 1));
        if (t == 10 && gains) {
            snprintf(body, sizeof(body), "PTGAIN,P,%ld,%ld,%ld,%ld,%ld", (long)gains[0], (long)gains[1],
                     (long)gains[2], (long)gains[3], (long)gains[4]);
            send(&pt, body);
        }
        if (t == t_step) {
            snprintf(body, sizeof(body), "PTTGT,%ld,0", (long)lround(step_deg * 100));
            send(&pt, body);
        }
        if (t > t_step && t % 100 == 0)
            send(&pt, "PTPING"); /* keep the watchdog fed */
        pt_step(&pt, t, 0, &in, out);
        while (pt_tx_pop(&pt, &c)) {
        }
        for (k = 0; k < SUBSTEPS; k++)
            for (i = 0; i < 2; i++) {
                axis_drive_t d;
                d.duty = out[i].brake ? 1.0 : abs(out[i].pwm) / 255.0;
                d.dir = out[i].pwm >= 0;
                d.brake = out[i].brake;
                axis_step(&prm[i], &st[i], &d, 1e-3 / SUBSTEPS);
            }
        if (getenv("CL_TRACE") && t >= t_step && t % 5 == 0)
            fprintf(stderr, "%u ref=%.2f meas=%.2f true=%.2f pwm=%d vr=%.1f vel=%.1f wtrue=%.1f\n", t,
                    pt_ref_cdeg(&pt.ax[0]) / 100.0, pt.ax[0].meas / 100.0, st[0].theta * 57.29578,
                    out[0].pwm, pt_ref_vel_cdeg_s(&pt.ax[0]) / 100.0, pt.ax[0].vel_q * 0.0097656,
                    st[0].omega * 57.29578);
        if (t > t_step) {
            double meas = pt.ax[0].meas / 100.0;
            double tru = st[0].theta * 180.0 / 3.14159265358979323846;
            if (fabs(meas - step_deg) > 0.02 * fabs(step_deg))
                last_out = t;
            if (meas > meas_max)
                meas_max = meas;
            if (t >= t_step + 1000 && t < t_step + 1500) {
                sum += meas;
                tsum += tru;
                n++;
            }
            if (fabs(st[0].current) * 1000 > m->peak_ma)
                m->peak_ma = fabs(st[0].current) * 1000;
            if (abs(out[0].pwm) > m->max_pwm)
                m->max_pwm = abs(out[0].pwm);
        }
    }
    m->settle_s = (last_out - t_step) / 1000.0;
    m->overshoot_pct = meas_max > step_deg ? (meas_max - step_deg) / step_deg * 100.0 : 0.0;
    m->sse_deg = fabs(sum / n - step_deg);
    m->true_sse_deg = fabs(tsum / n - step_deg);
}

#ifdef CLOSED_LOOP_MAIN
/* tuning: closed_loop [kp kd kff deadband vmax [step_deg]] */
int main(int argc, char **argv)
{
    step_metrics_t m;
    int32_t g[5];
    double step = 30.0;
    axis_params_t p;
    int i;
    axis_default_params(&p, 0);
    fprintf(stderr, "model: J=%.4f kg m^2 Kt=%.3f N m/A tau_m=%.1f ms no-load=%.1f deg/s\n",
            axis_inertia(&p), axis_torque_const(&p), axis_mech_tau(&p) * 1e3, axis_no_load_speed_dps(&p));
    if (argc >= 6) {
        for (i = 0; i < 5; i++)
            g[i] = atol(argv[i + 1]);
        if (argc >= 7)
            step = atof(argv[6]);
    }
    closed_loop_step(step, argc >= 6 ? g : NULL, &m);
    printf("settle_s=%.3f overshoot_pct=%.2f sse_deg=%.3f true_sse_deg=%.3f peak_ma=%.0f max_pwm=%d\n",
           m.settle_s, m.overshoot_pct, m.sse_deg, m.true_sse_deg, m.peak_ma, m.max_pwm);
    return 0;
}
#endif
