/* ServoPlant: the drivetrain (drivetrain.h) behind the FMI 2.0 co-simulation layer (fmi2_slave.c).
 *
 * Its hooks: compose the drivetrain for the built transmission kind, start it on the references,
 * step it (with the DC-link voltage when its bus is external), write its outputs.
 */
#include <stdio.h>

#include "model.h"

static const char *kind_name(fmi2Integer kind) {
    static const char *const names[] = {"unknown", "belt", "gear", "screw", "rack"};
    return kind >= KIND_BELT && kind <= KIND_RACK ? names[kind] : names[0];
}

int model_start(Model *model, double reals[], const fmi2Integer integers[], char *message, size_t size) {
    fmi2Integer kind = integers[I_TRANSMISSION_KIND];
    if (drivetrain_linear((TransmissionKind)kind) != drivetrain_linear((TransmissionKind)MODEL_KIND)) {
        snprintf(message, size, "transmission.kind = %d (%s): this FMU declares units for %s; use the other build",
                 (int)kind, kind_name(kind),
                 drivetrain_linear((TransmissionKind)MODEL_KIND) ? "a linear axis (m)" : "a gear (rad)");
        return 1;
    }
    if (drivetrain_compose(model, reals, (TransmissionKind)kind, message, size)) return 1;
    drivetrain_start(model, reals[U_Q_REF], reals[U_V_REF], reals[U_A_REF], reals[U_DC_LINK_VOLTAGE]);
    drivetrain_outputs(model, reals);
    return 0;
}

double model_substeps(const Model *model, double step) { return drivetrain_substeps(model, step); }

void model_step(Model *model, double step, double reals[]) {
    drivetrain_step(model, step, reals[U_Q_REF], reals[U_V_REF], reals[U_A_REF], reals[U_DC_LINK_VOLTAGE]);
    drivetrain_outputs(model, reals);
}
