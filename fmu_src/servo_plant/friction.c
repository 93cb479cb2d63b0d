#include "friction.h"

#include <math.h>

double friction_breakaway(const LoadFriction *friction) {
    return friction->coulomb + friction->brake;
}

double friction_brake_share(const LoadFriction *friction) {
    double total = friction_breakaway(friction);
    return total > 0.0 ? friction->brake / total : 0.0;
}

static StickSlipStep moving(const MidpointSystem *m, double r1, double r2, double sign, double breakaway) {
    double rhs2 = r2 - sign * breakaway;
    StickSlipStep step = {(r1 * m->a22 - m->a12 * rhs2) / m->det, (m->a11 * rhs2 - m->a21 * r1) / m->det,
                          sign * breakaway};
    return step;
}

static StickSlipStep stopped(const MidpointSystem *m, double r1, double r2) {
    double i1 = r1 / m->a11; /* w1 = 0 */
    StickSlipStep step = {i1, 0.0, r2 - m->a21 * i1}; /* the torque that holds it */
    return step;
}

StickSlipStep friction_solve(const MidpointSystem *m, double r1, double r2, double w0, double breakaway) {
    StickSlipStep step;
    if (w0 != 0.0) {
        double sign = w0 > 0.0 ? 1.0 : -1.0;
        step = moving(m, r1, r2, sign, breakaway);
        if (step.speed * sign >= 0.0) return step;
        return stopped(m, r1, r2); /* it would reverse within the step: it stops, friction did less */
    }
    step = stopped(m, r1, r2);
    if (fabs(step.torque) <= breakaway) return step;
    return moving(m, r1, r2, step.torque > 0.0 ? 1.0 : -1.0, breakaway);
}

double friction_loss_power(const LoadFriction *friction, double torque, double brake_torque, double speed) {
    return friction->viscous * speed * speed + (torque - brake_torque) * speed;
}
