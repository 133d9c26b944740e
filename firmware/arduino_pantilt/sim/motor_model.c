#include "motor_model.h"
#include "pantilt_config.h"
#include <math.h>

#define DEG (3.14159265358979323846 / 180.0)

void axis_default_params(axis_params_t *p, int tilt)
{
    /* A small 12 V brushed motor behind a 300:1 spur gearbox (the class of
     * 25 mm gear-motors used in hobby pan-tilt heads). */
    p->v_supply = 12.0;
    p->v_bridge_drop = 1.8;   /* L298 at ~0.5 A */
    p->r_winding = 8.0;       /* stall ~1.3 A */
    p->k_motor = 0.012;       /* 12 mV/(rad/s): ~8100 rpm no-load at 10 V */
    p->gear_ratio = 300.0;
    p->gear_eff = 0.7;
    p->j_rotor = 3.0e-7;      /* reflected: 300^2 * 3e-7 = 0.027 kg m^2 */
    p->j_load = tilt ? 1.0e-3 : 2.0e-3; /* pan also carries the tilt stage */
    p->b_visc = 0.05;
    p->t_coulomb = 0.15;      /* ~5 % of stall torque: gearbox friction */
    p->t_static = 0.25;
    p->t_gravity = tilt ? 0.05 : 0.0; /* camera CoM 1 cm in front of the tilt axis */
    p->stop_deg = 100.0;
    p->pot_zero = tilt ? PT_TILT_ZERO_COUNTS : PT_PAN_ZERO_COUNTS;
    p->pot_cpd = (tilt ? PT_TILT_CPD_X100 : PT_PAN_CPD_X100) / 100.0;
    p->sense_v_per_a = 1.65;
    p->sense_tau = 1.0e-3;
}

void axis_init_state(axis_state_t *s, double theta_deg)
{
    s->theta = theta_deg * DEG;
    s->omega = 0.0;
    s->current = 0.0;
    s->sense_i = 0.0;
    s->stuck = 1;
    s->jammed = 0;
}

double axis_inertia(const axis_params_t *p)
{
    return p->gear_ratio * p->gear_ratio * p->j_rotor + p->j_load;
}

double axis_torque_const(const axis_params_t *p)
{
    return p->gear_eff * p->gear_ratio * p->k_motor;
}

double axis_emf_const(const axis_params_t *p)
{
    return p->gear_ratio * p->k_motor;
}

double axis_mech_tau(const axis_params_t *p)
{
    double b = axis_torque_const(p) * axis_emf_const(p) / p->r_winding + p->b_visc;
    return axis_inertia(p) / b;
}

double axis_no_load_speed_dps(const axis_params_t *p)
{
    /* steady state at full duty: Kt*(V - Ke*w)/R = Tc + b*w */
    double kt = axis_torque_const(p), ke = axis_emf_const(p), r = p->r_winding;
    double v = p->v_supply - p->v_bridge_drop;
    double w = (kt * v / r - p->t_coulomb) / (kt * ke / r + p->b_visc);
    return w / DEG;
}

static double sgn(double x)
{
    return (x > 0) - (x < 0);
}

void axis_step(const axis_params_t *p, axis_state_t *s, const axis_drive_t *d, double dt)
{
    const double j = axis_inertia(p), kt = axis_torque_const(p), ke = axis_emf_const(p);
    double duty = d->duty < 0 ? 0 : (d->duty > 1 ? 1 : d->duty);
    double v_on, i, t_drive, t_net, w_new;

    /* Winding L/R (~0.2 ms) is far below the 2 ms PWM period, so the
     * current follows the bridge state: during the on-time the bridge
     * applies +-V (or shorts the winding when braking); during the
     * off-time the L298 is disabled and no current flows (coasting). */
    if (d->brake)
        v_on = 0.0;
    else
        v_on = (d->dir ? 1.0 : -1.0) * (p->v_supply - p->v_bridge_drop);
    i = duty * (v_on - ke * s->omega) / p->r_winding;
    s->current = i;
    s->sense_i += (fabs(i) - s->sense_i) * (dt / (p->sense_tau + dt));

    if (s->jammed) {
        s->omega = 0.0;
        s->stuck = 1;
        return;
    }

    t_drive = kt * i - p->t_gravity * cos(s->theta);
    if (s->stuck) {
        if (fabs(t_drive) <= p->t_static) {
            s->omega = 0.0;
            return;
        }
        s->stuck = 0;
        /* break away in the drive direction with kinetic friction */
        t_net = t_drive - sgn(t_drive) * p->t_coulomb;
        s->omega += dt * t_net / j;
    } else {
        t_net = t_drive - sgn(s->omega) * p->t_coulomb - p->b_visc * s->omega;
        w_new = s->omega + dt * t_net / j;
        /* crossing zero speed within the step: friction stops the axis
         * (re-evaluated against stiction on the next step) */
        if (s->omega != 0.0 && sgn(w_new) != sgn(s->omega)) {
            w_new = 0.0;
            s->stuck = 1;
        }
        s->omega = w_new;
    }
    s->theta += s->omega * dt;
    /* inelastic end stops */
    if (s->theta > p->stop_deg * DEG) {
        s->theta = p->stop_deg * DEG;
        s->omega = 0.0;
        s->stuck = 1;
    } else if (s->theta < -p->stop_deg * DEG) {
        s->theta = -p->stop_deg * DEG;
        s->omega = 0.0;
        s->stuck = 1;
    }
}

double axis_pot_mv(const axis_params_t *p, const axis_state_t *s)
{
    /* +0.5 count: the ADC truncates, so centre the analog value in its bin */
    double counts = p->pot_zero + p->pot_cpd * (s->theta / DEG) + 0.5;
    double mv = counts * 5000.0 / 1023.0;
    return mv < 0 ? 0 : (mv > 5000 ? 5000 : mv);
}

double axis_sense_mv(const axis_params_t *p, const axis_state_t *s)
{
    double mv = s->sense_i * p->sense_v_per_a * 1000.0;
    return mv > 5000 ? 5000 : mv;
}
