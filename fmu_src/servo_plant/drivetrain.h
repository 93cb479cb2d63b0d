/* The servo drivetrain: motor winding, transmission, load, friction, brake motor,
 * inverters, DC bus and cascaded drive, composed and integrated (SI, motor shaft).
 *
 *   grid -> rectifier -> DC bus (C, chopper) -> inverter -> winding -> rotor + load -> friction
 *                           ^----------------- inverter <- brake motor (generating) <-- brake, gravity
 *
 * Each sub-step h solves the implicit midpoint rule for winding and rotor together:
 *   L (i1 - i0) = h (u - R im - Ke wm)                    im = (i0 + i1)/2
 *   J (w1 - w0) = h (Kt im - b wm - tau_c - tau_g)        wm = (w0 + w1)/2,  theta1 = theta0 + h wm
 * with tau_c the sticking Coulomb + brake torque (friction.h) and the bus (dc_bus.h).
 * Multiplying each equation by its midpoint flow gives the energy terms, which therefore
 * close to rounding:
 *   int u i = Joule + d(L i^2/2) + conversion + d(J w^2/2) + friction + brake + potential
 *   dc link = inverters + int u i - brake generation   (what the inverters take from the bus)
 *   grid    = rectifier + chopper + dc link + d(C V^2/2)
 * With an external DC link (dc_bus.external = 1) the bus is another FMU's (a DcBus): its voltage
 * is an input, held over the step, and the plant's own rectifier, capacitor and chopper are idle.
 */
#ifndef SERVO_DRIVETRAIN_H
#define SERVO_DRIVETRAIN_H

#include <stddef.h>

#include "brake_motor.h"
#include "cascade_drive.h"
#include "dc_bus.h"
#include "friction.h"
#include "inverter.h"
#include "transmission.h"
#include "winding.h"

#define SERVO_GRAVITY 9.80665 /* m/s2, standard gravity */

typedef enum { KIND_BELT = 1, KIND_GEAR = 2, KIND_SCREW = 3, KIND_RACK = 4 } TransmissionKind;

#define GRAVITY_ITERATIONS 30 /* fixed-point iterations of a position-dependent gravity torque, at most */

/* Everything that evolves (an FMU state holds it whole). */
typedef struct {
    double current;       /* A */
    double speed;         /* rad/s, motor */
    double angle;         /* rad, motor */
    DcBusState bus;
    CascadeDriveState drive;
    double voltage;       /* V, last applied */
    double motor_power;   /* W, mean over the last step */
    double brake_power;   /* W, generated, mean over the last step */
    double grid_power;    /* W, mean over the last step */
    double chopper_power; /* W, mean over the last step */
    double dc_link_power; /* W, what the inverters took from the bus, mean over the last step */
    double q_ref;         /* load unit, the reference at the start of the step */
    double v_ref;         /* load unit/s */
    double a_ref;         /* load unit/s2 */
} DrivetrainState;

/* Energies since the start, J.  Flows are integrals; stored energies are levels. */
typedef struct {
    double electrical;      /* int u i dt at the motor terminals */
    double joule;           /* int R i^2 dt */
    double conversion;      /* int (Ke - Kt) w i dt */
    double friction;        /* Coulomb + viscous */
    double brake;           /* mechanical work absorbed by the brake motor */
    double potential;       /* work against gravity */
    double transmission;    /* the lossy transmission's loss */
    double brake_generated; /* brake motor's electrical output (after its Joule loss) */
    double brake_joule;
    double grid;            /* int V_s i_rect dt */
    double rectifier;       /* rectifier / supply loss */
    double chopper;
    double inverter;        /* both inverters' losses */
    double dc_link;         /* what the inverters took from the bus */
} EnergyAccount;

typedef struct {
    double ratio;   /* Kr, load unit per motor rad */
    double rotor_inertia; /* j_r = j_m + the transmission's own, kg.m2 (not behind eta) */
    double load_inertia;  /* j_l = load Kr^2, kg.m2 at the motor */
    double inertia;       /* J = j_r + j_l, kg.m2 */
    double substep; /* s, the inner loops' period */
    int external;   /* 1: the DC link is an input (another FMU's bus), 0: the plant's own bus */
    MotorWinding winding;
    LoadFriction friction;
    LossyTransmission transmission;
    BrakeMotor brake_motor;
    CascadeDrive drive;
    Inverter inverter;
    DcBus bus;
    DrivetrainState state;
    EnergyAccount energy;
} Drivetrain;

/* 1 for the kinds whose load coordinate is a length (belt, screw, rack), 0 for a gear. */
int drivetrain_linear(TransmissionKind kind);

/* Compose the drivetrain from the parameter values p (indexed as variables.h) for a
 * transmission kind; 0 on success, else 1 with a one-line reason in message. */
int drivetrain_compose(Drivetrain *dt, const double *p, TransmissionKind kind, char *message, size_t size);

/* The number of sub-steps a communication step of step seconds takes. */
double drivetrain_substeps(const Drivetrain *dt, double step);

/* Take the references (and an external DC link's voltage, V) at the start time (the first step
 * interpolates from them). */
void drivetrain_start(Drivetrain *dt, double q_ref, double v_ref, double a_ref, double dc_link_voltage);

/* Advance step seconds towards the load references at the step's end, an external DC link at
 * dc_link_voltage (V) over the step (see drivetrain.c). */
void drivetrain_step(Drivetrain *dt, double step, double q_ref, double v_ref, double a_ref, double dc_link_voltage);

/* Write the outputs into y (indexed as variables.h). */
void drivetrain_outputs(const Drivetrain *dt, double *y);

#endif
