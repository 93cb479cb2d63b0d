/* BrakeMotor: the bench's load motor, held at zero speed with a torque limit, so it
 * resists motion with that torque and generates (SI).
 *
 *   i_b = tau_b / Kt_b,      P_gen = tau_b w_b - R_b i_b^2
 *
 * P_gen goes to its inverter (negative when it only holds).  Loss power R_b i_b^2.
 * Not modelled: its own inductance and control dynamics.
 */
#ifndef SERVO_BRAKE_MOTOR_H
#define SERVO_BRAKE_MOTOR_H

typedef struct {
    double torque_constant; /* Kt_b, N.m/A */
    double resistance;      /* R_b, Ohm */
    double ratio;           /* brake shaft speed per motor shaft speed (the load side: Kr) */
} BrakeMotor;

/* i_b = (tau / Kr) / Kt_b: its torque at its own shaft over Kt_b, A (tau at the motor shaft). */
double brake_motor_current(const BrakeMotor *brake, double motor_side_torque);

/* Joule loss power R_b i_b^2, W. */
double brake_motor_joule_power(const BrakeMotor *brake, double current);

#endif
