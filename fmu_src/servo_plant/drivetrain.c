#include "drivetrain.h"

#include <math.h>
#include <stdio.h>

#include "model.h"

int drivetrain_linear(TransmissionKind kind) {
    return kind != KIND_GEAR;
}

int drivetrain_compose(Drivetrain *dt, const double *p, TransmissionKind kind, char *message, size_t size) {
    double ratio = p[P_TRANSMISSION_RATIO], resistance = p[P_MOTOR_RESISTANCE];
    int linear = drivetrain_linear(kind);
    double load = linear ? p[P_LOAD_MASS] : p[P_LOAD_INERTIA];
    double current_limit;
    if (linear && p[P_LOAD_INERTIA] != 0.0)
        return model_refuse(message, size, P_LOAD_INERTIA, p[P_LOAD_INERTIA], "not used with a linear axis: set load.mass");
    if (!linear && p[P_LOAD_MASS] != 0.0)
        return model_refuse(message, size, P_LOAD_MASS, p[P_LOAD_MASS], "not used with a gear: set load.inertia");
    if (!linear && p[P_LOAD_INCLINE] != 0.0)
        return model_refuse(message, size, P_LOAD_INCLINE, p[P_LOAD_INCLINE], "linear axes only (belt, screw, rack)");
    if (linear && p[P_LOAD_UNBALANCE] != 0.0)
        return model_refuse(message, size, P_LOAD_UNBALANCE, p[P_LOAD_UNBALANCE], "a gear only (a rotary load)");
    if (linear && p[P_LOAD_UNBALANCE_ANGLE] != 0.0)
        return model_refuse(message, size, P_LOAD_UNBALANCE_ANGLE, p[P_LOAD_UNBALANCE_ANGLE],
                      "a gear only (a rotary load)");
    if (p[P_DC_BUS_EXTERNAL] != 0.0 && p[P_DC_BUS_EXTERNAL] != 1.0)
        return model_refuse(message, size, P_DC_BUS_EXTERNAL, p[P_DC_BUS_EXTERNAL],
                      "must be 0 (the plant's own bus) or 1 (an external DC link)");
    if (!(p[P_DC_BUS_SUPPLY_VOLTAGE] < p[P_DC_BUS_CHOPPER_ON]))
        return model_refuse(message, size, P_DC_BUS_CHOPPER_ON, p[P_DC_BUS_CHOPPER_ON],
                      "must be above dc_bus.supply_voltage");
    dt->ratio = ratio;
    dt->substep = p[P_DRIVE_SUBSTEP];
    dt->external = p[P_DC_BUS_EXTERNAL] == 1.0;
    dt->winding.resistance = resistance;
    dt->winding.inductance = p[P_MOTOR_INDUCTANCE] != 0.0 ? p[P_MOTOR_INDUCTANCE] : 1e-3 * resistance;
    dt->winding.torque_constant = p[P_MOTOR_TORQUE_CONSTANT];
    dt->winding.back_emf_constant = p[P_MOTOR_BACK_EMF_CONSTANT];
    dt->rotor_inertia = p[P_MOTOR_INERTIA] + p[P_TRANSMISSION_INERTIA];
    dt->load_inertia = load * (ratio * ratio);
    dt->inertia = dt->rotor_inertia + dt->load_inertia;
    dt->friction.coulomb = p[P_FRICTION_COULOMB] * ratio;
    dt->friction.brake = p[P_BRAKE_TORQUE] * ratio;
    dt->friction.viscous = p[P_FRICTION_VISCOUS] * (ratio * ratio);
    dt->transmission.ratio = ratio;
    dt->transmission.efficiency = p[P_TRANSMISSION_EFFICIENCY];
    dt->transmission.gravity = linear ? load * SERVO_GRAVITY * sin(p[P_LOAD_INCLINE]) : 0.0;
    dt->transmission.unbalance = linear ? 0.0 : p[P_LOAD_UNBALANCE] * SERVO_GRAVITY;
    dt->transmission.unbalance_angle = p[P_LOAD_UNBALANCE_ANGLE];
    dt->brake_motor.torque_constant =
        p[P_BRAKE_TORQUE_CONSTANT] != 0.0 ? p[P_BRAKE_TORQUE_CONSTANT] : dt->winding.torque_constant;
    dt->brake_motor.resistance = p[P_BRAKE_RESISTANCE] != 0.0 ? p[P_BRAKE_RESISTANCE] : resistance;
    dt->brake_motor.ratio = ratio;
    current_limit = p[P_DRIVE_CURRENT_LIMIT];
    if (current_limit == 0.0) current_limit = p[P_MOTOR_MAX_TORQUE] / dt->winding.torque_constant;
    dt->drive.position_gain = p[P_DRIVE_POSITION_GAIN];
    dt->drive.speed_bandwidth = p[P_DRIVE_SPEED_BANDWIDTH];
    dt->drive.current_bandwidth = p[P_DRIVE_CURRENT_BANDWIDTH];
    dt->drive.current_limit = current_limit != 0.0 ? current_limit : INFINITY;
    dt->drive.max_speed = p[P_MOTOR_MAX_SPEED] != 0.0 ? p[P_MOTOR_MAX_SPEED] : INFINITY;
    dt->drive.position_window = p[P_DRIVE_POSITION_WINDOW];
    dt->inverter.efficiency = p[P_DRIVE_INVERTER_EFFICIENCY];
    dt->bus.capacitance = p[P_DC_BUS_CAPACITANCE];
    dt->bus.supply_voltage = p[P_DC_BUS_SUPPLY_VOLTAGE];
    dt->bus.supply_resistance = p[P_DC_BUS_SUPPLY_RESISTANCE];
    dt->bus.chopper_on = p[P_DC_BUS_CHOPPER_ON];
    dt->bus.chopper_resistance = p[P_DC_BUS_CHOPPER_RESISTANCE];
    /* the inner loops run once per sub-step: beyond these the discrete loops go unstable */
    if (dt->drive.current_bandwidth * dt->substep > 1.0) {
        char reason[160];
        snprintf(reason, sizeof reason, "too high for drive.substep = %.16g s (need bandwidth x substep <= 1)",
                 dt->substep);
        return model_refuse(message, size, P_DRIVE_CURRENT_BANDWIDTH, dt->drive.current_bandwidth, reason);
    }
    if (dt->winding.resistance / dt->winding.inductance * dt->substep > 1.0) {
        char reason[160];
        snprintf(reason, sizeof reason, "electrical time constant L/R below drive.substep = %.16g s", dt->substep);
        return model_refuse(message, size, P_MOTOR_INDUCTANCE, dt->winding.inductance, reason);
    }
    {
        DrivetrainState rest = {0};
        EnergyAccount none = {0};
        rest.bus.voltage = dt->bus.supply_voltage;
        dt->state = rest;
        dt->energy = none;
    }
    return 0;
}

double drivetrain_substeps(const Drivetrain *dt, double step) {
    double count = nearbyint(step / dt->substep); /* round half to even, as Python's round() */
    return count > 1.0 ? count : 1.0;
}

void drivetrain_start(Drivetrain *dt, double q_ref, double v_ref, double a_ref, double dc_link_voltage) {
    if (dt->external) dt->state.bus.voltage = dc_link_voltage;
    dt->state.q_ref = q_ref;
    dt->state.v_ref = v_ref;
    dt->state.a_ref = a_ref;
}

/* Fine interpolation, as drives do between position-loop samples: the speed command ramps
 * from the previous reference speed to v_ref across the step; the feed-forward acceleration
 * is (v_ref - v_prev) / step (the exact mean of a jump inside the step).  a_ref decides the
 * standstill: the drive is in position when both reference speeds and accelerations are 0. */
typedef struct {
    double current; /* i1, A */
    double speed;   /* w1, rad/s */
    double torque;  /* tau_c, N.m: the constant resisting torque that acted (lossless frame) */
    double factor;  /* g: 1/eta, eta or 1 */
} LossyStep;

/* The midpoint step through the lossy transmission: the rotor row is
 * (j_r + g j_l)(w1 - w0)/h + g (b wm + tau_c + tau_g) = Kt im; g = 1/eta is taken where it gives
 * tau_L wm >= 0, else g = eta where it gives tau_L wm < 0, else (the step sits on the switch) g = 1. */
static LossyStep solve_lossy(const Drivetrain *dt, double h, const MidpointSystem *winding, double r1, double i0,
                             double w0, double tau_g, double breakaway) {
    double jr = dt->rotor_inertia, jl = dt->load_inertia, b = dt->friction.viscous;
    double eta = dt->transmission.efficiency;
    double factors[3];
    LossyStep out = {0.0, 0.0, 0.0, 1.0};
    int k;
    factors[0] = 1.0 / eta;
    factors[1] = eta;
    factors[2] = 1.0;
    for (k = 0; k < 3; k++) {
        double g = factors[k], inertia = jr + g * jl, c_w, r2, tau_c, wm, work;
        MidpointSystem m = *winding;
        StickSlipStep next;
        m.a22 = inertia / h + 0.5 * (g * b);
        c_w = inertia / h - 0.5 * (g * b);
        m.det = m.a11 * m.a22 - m.a12 * m.a21;
        r2 = -m.a21 * i0 + c_w * w0 - g * tau_g;
        next = friction_solve(&m, r1, r2, w0, g * breakaway);
        tau_c = next.torque / g;
        wm = 0.5 * (w0 + next.speed);
        work = (jl * (next.speed - w0) / h + b * wm + tau_c + tau_g) * wm;
        if (g == 1.0 || (work >= 0.0) == (g > 1.0)) {
            out.current = next.current;
            out.speed = next.speed;
            out.torque = tau_c;
            out.factor = g;
            return out;
        }
    }
    return out; /* unreachable: g = 1 is always accepted */
}

/* Fine interpolation, as drives do between position-loop samples: the speed command ramps
 * from the previous reference speed to v_ref across the step; the feed-forward acceleration
 * is (v_ref - v_prev) / step (the exact mean of a jump inside the step).  a_ref decides the
 * standstill: the drive is in position when both reference speeds and accelerations are 0. */
void drivetrain_step(Drivetrain *dt, double step, double q_ref, double v_ref, double a_ref, double dc_link_voltage) {
    DrivetrainState *s = &dt->state;
    EnergyAccount *e = &dt->energy;
    const MotorWinding *w = &dt->winding;
    const LossyTransmission *lossy = &dt->transmission;
    long count = (long)drivetrain_substeps(dt, step), k;
    double h = step / (double)count, kr = dt->ratio;
    double r = w->resistance, ind = w->inductance, kt = w->torque_constant, ke = w->back_emf_constant;
    double jm = dt->inertia, jr = dt->rotor_inertia, jl = dt->load_inertia, b = dt->friction.viscous;
    double breakaway = friction_breakaway(&dt->friction), share = friction_brake_share(&dt->friction);
    /* position loop at the communication rate, on the reference at the step's start */
    double angle = s->angle, error = s->q_ref - kr * angle;
    int at_rest = v_ref == 0.0 && a_ref == 0.0 && s->v_ref == 0.0 && s->a_ref == 0.0;
    int holding = at_rest && fabs(q_ref - kr * angle) <= dt->drive.position_window;
    double mean_acceleration = (v_ref - s->v_ref) / step, v_start = s->v_ref;
    double current = s->current, speed = s->speed;
    double kp_w = jm * dt->drive.speed_bandwidth, ki_w = dt->drive.speed_bandwidth / 4.0;
    double kp_i = ind * dt->drive.current_bandwidth, ki_i = r / ind;
    MidpointSystem m;
    double c_i = ind / h - 0.5 * r;
    double rotor_acceleration_torque = jr * mean_acceleration / kr;
    double gravity_tolerance = 1e-14 * kr * (fabs(lossy->gravity) + lossy->unbalance);
    double load_acceleration_torque = jl * mean_acceleration / kr;
    double electrical = 0.0, joule = 0.0, conversion = 0.0, friction = 0.0, brake = 0.0, potential = 0.0;
    double generated_sum = 0.0, brake_joule_sum = 0.0, transmission_loss = 0.0, inverter_loss = 0.0;
    double grid_sum = 0.0, rectifier = 0.0, chopper = 0.0, dc_link = 0.0, u;
    CascadeDriveState control = s->drive;
    if (dt->external) s->bus.voltage = dc_link_voltage; /* held over the step */
    u = s->voltage;
    s->q_ref = q_ref;
    s->v_ref = v_ref;
    s->a_ref = a_ref;
    if (holding) control.speed_integral = 0.0; /* in position: hold, do not hunt */
    m.a11 = ind / h + 0.5 * r;
    m.a12 = 0.5 * ke;
    m.a21 = -0.5 * kt;
    m.a22 = 0.0; /* the rotor row depends on the transmission's factor: solve_lossy */
    m.det = 0.0;
    for (k = 0; k < count; k++) {
        double i0 = current, w0 = speed;
        double v_cmd = v_start + mean_acceleration * ((double)k + 0.5) * h;
        double direction = (double)((v_cmd > 0.0) - (v_cmd < 0.0));
        /* model-based feed-forward: the load's need through the lossy transmission, at this position */
        double need = load_acceleration_torque + b * v_cmd / kr + breakaway * direction, tau_ff;
        double w_star, i_cmd, r1, tau_g, im, wm = 0.0, tau_load, brake_torque, motor_ac, i_brake, brake_joule;
        double generated, load;
        LossyStep next = {0.0, 0.0, 0.0, 1.0};
        int iteration;
        need += transmission_gravity_torque(lossy, angle, angle);
        tau_ff = rotor_acceleration_torque + transmission_factor(lossy, need, v_cmd) * need;
        w_star = drive_speed_command(&dt->drive, holding, v_cmd, error, kr);
        i_cmd = drive_current_command(&dt->drive, &control, kp_w, ki_w, tau_ff, w_star - w0, h, kt);
        u = drive_voltage(&control, kp_i, ki_i, r, ke * w0, i_cmd, i_cmd - i0, h, s->bus.voltage);
        r1 = c_i * i0 - m.a12 * w0 + u;
        /* gravity's discrete gradient depends on where the step ends: iterate to its fixed point */
        tau_g = transmission_gravity_torque(lossy, angle, angle + h * w0);
        for (iteration = 0; iteration < GRAVITY_ITERATIONS; iteration++) {
            double updated;
            next = solve_lossy(dt, h, &m, r1, i0, w0, tau_g, breakaway);
            wm = 0.5 * (w0 + next.speed);
            updated = transmission_gravity_torque(lossy, angle, angle + h * wm);
            if (fabs(updated - tau_g) <= gravity_tolerance || iteration == GRAVITY_ITERATIONS - 1) break;
            tau_g = updated;
        }
        im = 0.5 * (i0 + next.current);
        tau_load = jl * (next.speed - w0) / h + b * wm + next.torque + tau_g;
        current = next.current;
        speed = next.speed;
        angle = angle + h * wm;
        /* motor-side energy terms (exact for the midpoint rule) */
        brake_torque = next.torque * share;
        motor_ac = u * im;
        electrical += h * motor_ac;
        joule += h * winding_joule_power(w, im);
        conversion += h * winding_conversion_power(w, wm, im);
        friction += h * friction_loss_power(&dt->friction, next.torque, brake_torque, wm);
        brake += h * (brake_torque * wm);
        potential += h * (tau_g * wm);
        transmission_loss += h * ((next.factor - 1.0) * tau_load * wm);
        i_brake = brake_motor_current(&dt->brake_motor, brake_torque);
        brake_joule = brake_motor_joule_power(&dt->brake_motor, i_brake);
        generated = brake_torque * wm - brake_joule;
        generated_sum += h * generated;
        brake_joule_sum += h * brake_joule;
        /* shared DC bus */
        load = inverter_dc_power(&dt->inverter, motor_ac) + inverter_dc_power(&dt->inverter, -generated);
        inverter_loss += h * (load - motor_ac + generated);
        dc_link += h * load;
        if (!dt->external) {
            DcBusStep bus = dc_bus_step(&dt->bus, &s->bus, h, load);
            grid_sum += h * bus.grid_power;
            rectifier += h * (bus.grid_power - bus.mid_voltage * dc_bus_rectifier_current(&dt->bus, bus.mid_voltage));
            chopper += h * bus.chopper_power;
        }
    }
    s->current = current;
    s->speed = speed;
    s->angle = angle;
    s->voltage = u;
    s->drive = control;
    e->electrical += electrical;
    e->joule += joule;
    e->conversion += conversion;
    e->friction += friction;
    e->brake += brake;
    e->potential += potential;
    e->transmission += transmission_loss;
    e->brake_generated += generated_sum;
    e->brake_joule += brake_joule_sum;
    e->inverter += inverter_loss;
    e->grid += grid_sum;
    e->rectifier += rectifier;
    e->chopper += chopper;
    e->dc_link += dc_link;
    s->dc_link_power = dc_link / step;
    s->motor_power = electrical / step;
    s->brake_power = generated_sum / step;
    s->grid_power = grid_sum / step;
    s->chopper_power = chopper / step;
}

void drivetrain_outputs(const Drivetrain *dt, double *y) {
    const DrivetrainState *s = &dt->state;
    const EnergyAccount *e = &dt->energy;
    double kinetic = 0.5 * dt->inertia * (s->speed * s->speed);
    double magnetic = winding_magnetic_energy(&dt->winding, s->current);
    double stored = kinetic + magnetic;
    double dissipated = e->joule + e->conversion + e->friction + e->brake + e->potential + e->transmission;
    y[Y_Q] = dt->ratio * s->angle;
    y[Y_V] = dt->ratio * s->speed;
    y[Y_MOTOR_SPEED] = s->speed;
    y[Y_MOTOR_CURRENT] = s->current;
    y[Y_MOTOR_VOLTAGE] = s->voltage;
    y[Y_MOTOR_POWER] = s->motor_power;
    y[Y_BRAKE_POWER] = s->brake_power;
    y[Y_DC_BUS_VOLTAGE] = s->bus.voltage;
    y[Y_GRID_POWER] = s->grid_power;
    y[Y_CHOPPER_POWER] = s->chopper_power;
    y[Y_ENERGY_ELECTRICAL] = e->electrical;
    y[Y_ENERGY_JOULE] = e->joule;
    y[Y_ENERGY_CONVERSION] = e->conversion;
    y[Y_ENERGY_FRICTION] = e->friction;
    y[Y_ENERGY_BRAKE] = e->brake;
    y[Y_ENERGY_POTENTIAL] = e->potential;
    y[Y_ENERGY_TRANSMISSION] = e->transmission;
    y[Y_ENERGY_KINETIC] = kinetic;
    y[Y_ENERGY_MAGNETIC] = magnetic;
    y[Y_ENERGY_BRAKE_GENERATED] = e->brake_generated;
    y[Y_ENERGY_GRID] = e->grid;
    y[Y_ENERGY_CHOPPER] = e->chopper;
    y[Y_ENERGY_INVERTER] = e->inverter;
    y[Y_ENERGY_RECTIFIER] = e->rectifier;
    y[Y_ENERGY_CAPACITOR] = dt->external ? 0.0 : dc_bus_capacitor_energy(&dt->bus, s->bus.voltage);
    y[Y_DC_LINK_POWER] = s->dc_link_power;
    y[Y_ENERGY_DC_LINK] = e->dc_link;
    y[Y_ENERGY_BALANCE_RESIDUAL] = e->electrical - dissipated - stored;
}
