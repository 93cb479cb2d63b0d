/* MotorWinding: the DC-equivalent PM motor winding and its torque production (SI).
 *
 *   u = R i + L di/dt + Ke w,      tau = Kt i
 *
 * Loss power R i^2; stored magnetic energy L i^2 / 2.  When Kt != Ke (a three-phase
 * motor's DC equivalent) the electrical power Ke w i and the mechanical power Kt w i
 * differ by the conversion power (Ke - Kt) w i, reported so that balances close.
 * Not modelled: saturation, cogging, iron loss, temperature.
 */
#ifndef SERVO_WINDING_H
#define SERVO_WINDING_H

typedef struct {
    double resistance;        /* R, Ohm */
    double inductance;        /* L, H */
    double torque_constant;   /* Kt, N.m/A */
    double back_emf_constant; /* Ke, V.s/rad */
} MotorWinding;

/* Joule loss power R i^2, W. */
double winding_joule_power(const MotorWinding *winding, double current);

/* Magnetic energy L i^2 / 2, J. */
double winding_magnetic_energy(const MotorWinding *winding, double current);

/* Conversion power (Ke - Kt) w i, W: zero when Kt = Ke. */
double winding_conversion_power(const MotorWinding *winding, double speed, double current);

#endif
