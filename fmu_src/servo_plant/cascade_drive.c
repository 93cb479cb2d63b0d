#include "cascade_drive.h"

#include <math.h>

double drive_speed_command(const CascadeDrive *drive, int holding, double v_cmd, double error, double ratio) {
    double w;
    if (holding) return 0.0;
    w = (v_cmd + drive->position_gain * error) / ratio;
    if (!(w < drive->max_speed)) w = drive->max_speed;
    if (!(w > -drive->max_speed)) w = -drive->max_speed;
    return w;
}

double drive_current_command(const CascadeDrive *drive, CascadeDriveState *state, double kp_w, double ki_w,
                             double tau_ff, double e_w, double h, double torque_constant) {
    double i_cmd = (tau_ff + kp_w * (e_w + ki_w * (state->speed_integral + e_w * h))) / torque_constant;
    if (fabs(i_cmd) < drive->current_limit) {
        state->speed_integral += e_w * h;
        return i_cmd;
    }
    return copysign(drive->current_limit, i_cmd);
}

double drive_voltage(CascadeDriveState *state, double kp_i, double ki_i, double resistance, double back_emf,
                     double i_cmd, double e_i, double h, double bus_voltage) {
    double u = resistance * i_cmd + back_emf + kp_i * (e_i + ki_i * (state->current_integral + e_i * h));
    if (fabs(u) < bus_voltage) {
        state->current_integral += e_i * h;
        return u;
    }
    return copysign(bus_voltage, u);
}
