/* Physical model of one pan-tilt axis driven by half of an L298 (Arduino
 * Motor Shield R3): geared 12 V DC motor, inertia, viscous + Coulomb +
 * static friction, optional gravity load, mechanical end stops, a
 * potentiometer and the shield's current-sense amplifier.
 * Pure C; used by the simavr harness and by the host closed-loop test. */
#ifndef MOTOR_MODEL_H
#define MOTOR_MODEL_H

#include <stdint.h>

typedef struct {
    double v_supply;      /* V, motor supply (shield Vin) */
    double v_bridge_drop; /* V, L298 saturation drop (both switches) */
    double r_winding;     /* ohm */
    double k_motor;       /* V/(rad/s) = N*m/A at the motor shaft */
    double gear_ratio;    /* motor turns per output turn */
    double gear_eff;      /* torque efficiency of the gearbox */
    double j_rotor;       /* kg*m^2, rotor + first gear stage, motor side */
    double j_load;        /* kg*m^2, output side (camera, bracket) */
    double b_visc;        /* N*m*s/rad, output side */
    double t_coulomb;     /* N*m, kinetic friction, output side */
    double t_static;      /* N*m, breakaway (stiction), output side */
    double t_gravity;     /* N*m, gravity torque amplitude (* cos(theta)) */
    double stop_deg;      /* mechanical end stop, +- deg */
    double pot_zero;      /* ADC counts at 0 deg */
    double pot_cpd;       /* ADC counts per deg (sign = mounting) */
    double sense_v_per_a; /* current-sense gain, V/A */
    double sense_tau;     /* s, RC filter of the sense output */
} axis_params_t;

typedef struct {
    double theta;   /* rad */
    double omega;   /* rad/s */
    double current; /* A, averaged over the PWM period, signed */
    double sense_i; /* A, |current| after the sense filter */
    int stuck;      /* static friction holds */
    int jammed;     /* fault injection: output locked */
} axis_state_t;

/* Drive inputs as the shield sees them. */
typedef struct {
    double duty;    /* 0..1 from the PWM pin */
    int dir;        /* DIR pin level */
    int brake;      /* BRAKE pin level */
} axis_drive_t;

void axis_default_params(axis_params_t *p, int tilt);
void axis_init_state(axis_state_t *s, double theta_deg);
void axis_step(const axis_params_t *p, axis_state_t *s, const axis_drive_t *d, double dt);
/* Derived figures for documentation and tests. */
double axis_inertia(const axis_params_t *p);          /* kg*m^2 at output */
double axis_torque_const(const axis_params_t *p);     /* N*m/A at output */
double axis_emf_const(const axis_params_t *p);        /* V/(rad/s) at output */
double axis_no_load_speed_dps(const axis_params_t *p);/* full duty, incl. friction */
double axis_mech_tau(const axis_params_t *p);         /* s */
/* Sensor voltages in millivolts (what the ADC pins see). */
double axis_pot_mv(const axis_params_t *p, const axis_state_t *s);
double axis_sense_mv(const axis_params_t *p, const axis_state_t *s);

#endif
