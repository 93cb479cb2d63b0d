/* CascadeDrive: the cascaded servo drive of the paper's rigs (motor-shaft quantities, SI).
 *
 * Position loop, at the communication rate:  w* = (v_ref + Kp_pos (q_ref - q)) / Kr,
 * limited to max_speed.  Speed PI with torque feed-forward, each sub-step:
 *   tau* = tau_ff + Kp_w (e_w + Ki_w int e_w),      i* = clip(tau* / Kt, +-i_max)
 * Current PI with back-emf feed-forward:
 *   u = R i* + Ke w + Kp_i (e_i + Ki_i int e_i),    limited to the bus voltage.
 * Integrators stop while their output saturates.  In position (reference at rest,
 * |q_ref - q| <= position_window) the speed command is zero and the speed integrator
 * is cleared: the drive holds with the feed-forward torque only (e.g. gravity).
 * Gains: Kp_w = J w_w, Ki_w = w_w / 4, Kp_i = L w_i, Ki_i = R / L.
 * Not modelled: PWM, encoder quantisation, the position loop's own sampling delay.
 */
#ifndef SERVO_CASCADE_DRIVE_H
#define SERVO_CASCADE_DRIVE_H

typedef struct {
    double position_gain;     /* Kp_pos, 1/s */
    double speed_bandwidth;   /* w_w, rad/s */
    double current_bandwidth; /* w_i, rad/s */
    double current_limit;     /* i_max, A (INFINITY: none) */
    double max_speed;         /* rad/s, motor (INFINITY: none) */
    double position_window;   /* load unit (m or rad) */
} CascadeDrive;

typedef struct {
    double speed_integral;   /* int e_w dt, rad */
    double current_integral; /* int e_i dt, A.s */
} CascadeDriveState;

/* The speed command w*, rad/s: zero when holding, else the limited position-loop output. */
double drive_speed_command(const CascadeDrive *drive, int holding, double v_cmd, double error, double ratio);

/* Speed PI: the current command i*, A (updates the speed integrator unless saturated). */
double drive_current_command(const CascadeDrive *drive, CascadeDriveState *state, double kp_w, double ki_w,
                             double tau_ff, double e_w, double h, double torque_constant);

/* Current PI with back-emf feed-forward: the terminal voltage u, V, limited to +-bus_voltage. */
double drive_voltage(CascadeDriveState *state, double kp_i, double ki_i, double resistance, double back_emf,
                     double i_cmd, double e_i, double h, double bus_voltage);

#endif
