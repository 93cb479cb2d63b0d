#include "winding.h"

double winding_joule_power(const MotorWinding *winding, double current) {
    return winding->resistance * current * current;
}

double winding_magnetic_energy(const MotorWinding *winding, double current) {
    return 0.5 * winding->inductance * (current * current);
}

double winding_conversion_power(const MotorWinding *winding, double speed, double current) {
    return (winding->back_emf_constant - winding->torque_constant) * speed * current;
}
