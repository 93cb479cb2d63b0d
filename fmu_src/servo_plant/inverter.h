/* Inverter between the DC bus and a motor, efficiency eta in (0, 1] both ways (SI).
 *
 *   motoring   P_dc = P_ac / eta        generating (P_ac < 0)   P_dc = P_ac eta
 *
 * Loss power P_dc - P_ac.  Not modelled: switching dead time, current-dependent loss.
 */
#ifndef SERVO_INVERTER_H
#define SERVO_INVERTER_H

typedef struct {
    double efficiency; /* eta, 1 */
} Inverter;

/* Power drawn from the bus for ac_power delivered to the motor, W. */
double inverter_dc_power(const Inverter *inverter, double ac_power);

#endif
