#include "brake_motor.h"

double brake_motor_current(const BrakeMotor *brake, double motor_side_torque) {
    return motor_side_torque / brake->ratio / brake->torque_constant;
}

double brake_motor_joule_power(const BrakeMotor *brake, double current) {
    return brake->resistance * current * current;
}
