/* The FMI 2.0 co-simulation API and its state machine, for any model that gives model.h's hooks
 * (the ServoPlant's drivetrain, servo_plant.c; the DcBus, dc_bus_system.c).
 *
 * As the Modelica Reference-FMUs: the variables are generated into variables.h (value
 * references, start values, bounds, units) from the package's declaration; this file
 * holds the FMI calls and their state machine, the model holds the physics.
 *
 *   instantiated -> initialization mode -> step complete -> terminated
 *         (any state) --fmi2Error--> error: only getters, fmi2Reset, fmi2SetFMUstate,
 *                                    fmi2Terminate and fmi2FreeInstance
 *
 * Every refusal returns fmi2Error and logs one line naming the variable, the value and
 * its unit (category logStatusError); nothing returns NaN with fmi2OK: a step whose
 * outputs are not finite is refused, and a step asks for at most MAX_SUBSTEPS sub-steps (variables.h).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

static const RealVariable REALS[N_REALS] = REAL_VARIABLE_TABLE;
static const IntegerVariable INTEGERS[INTEGER_SLOTS] = INTEGER_VARIABLE_TABLE;

typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEP_COMPLETE, MODE_TERMINATED, MODE_ERROR } Mode;

/* The whole evolving model: an FMU state is a copy of it. */
typedef struct {
    Mode mode;
    double time; /* s */
    double reals[N_REALS];
    fmi2Integer integers[INTEGER_SLOTS];
    Model model;
} ModelData;

typedef struct {
    fmi2CallbackFunctions functions;
    char *name;
    fmi2Boolean logging_on;
    ModelData data;
} Instance;

static void log_message(Instance *instance, fmi2Status status, const char *category, const char *format, ...) {
    char message[512];
    va_list args;
    if (instance->functions.logger == NULL) return;
    if (status == fmi2OK && !instance->logging_on) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    instance->functions.logger(instance->functions.componentEnvironment, instance->name, status, category, "%s",
                               message);
}

/* Log a refusal, enter the error state, return fmi2Error. */
static fmi2Status refuse(Instance *instance, const char *format, ...) {
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    log_message(instance, fmi2Error, "logStatusError", "%s", message);
    instance->data.mode = MODE_ERROR;
    return fmi2Error;
}

int model_refuse(char *message, size_t size, size_t k, double value, const char *reason) {
    snprintf(message, size, "%s = %.16g%s: %s", REALS[k].name, value, REALS[k].unit_suffix, reason);
    return 1;
}

/* Refuse value for the Real of value reference k, for reason (as refuse). */
static fmi2Status refuse_real(Instance *instance, size_t k, double value, const char *reason) {
    char message[400];
    model_refuse(message, sizeof message, k, value, reason);
    return refuse(instance, "%s", message);
}

/* Refuse a call made in the wrong state (the instance keeps its state). */
static fmi2Status misuse(Instance *instance, const char *call) {
    static const char *names[] = {"instantiated", "initialization mode", "step complete", "terminated", "error"};
    log_message(instance, fmi2Error, "logStatusError", "%s: not allowed in state %s", call,
                names[instance->data.mode]);
    return fmi2Error;
}

static void start_values(ModelData *data) {
    size_t k;
    memset(data, 0, sizeof *data);
    for (k = 0; k < N_REALS; k++) data->reals[k] = REALS[k].start;
    for (k = 0; k < N_INTEGERS; k++) data->integers[k] = INTEGERS[k].start;
    data->mode = MODE_INSTANTIATED;
}

/* 0 when value is allowed for variable vr, else a one-line reason in reason. */
static int real_refused(fmi2ValueReference vr, double value, char *reason, size_t size) {
    const RealVariable *v = &REALS[vr];
    if (!isfinite(value)) return snprintf(reason, size, "must be finite"), 1;
    if (v->bound == BOUND_POSITIVE && !(value > 0.0)) return snprintf(reason, size, "must be > 0"), 1;
    if (v->bound == BOUND_NON_NEGATIVE && !(value >= 0.0)) return snprintf(reason, size, "must be >= 0"), 1;
    if (!(value <= v->maximum)) return snprintf(reason, size, "must be <= %.16g", v->maximum), 1;
    if (!(value >= v->minimum)) return snprintf(reason, size, "must be >= %.16g", v->minimum), 1;
    return 0;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance probe, *instance;
    const char *name = instanceName ? instanceName : MODEL_NAME;
    (void)fmuResourceLocation;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    if (functions) probe.functions = *functions;
    probe.name = (char *)name;
    if (fmuType != fmi2CoSimulation) {
        log_message(&probe, fmi2Error, "logStatusError", "fmuType = %d: " MODEL_NAME " is a co-simulation FMU", fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_message(&probe, fmi2Error, "logStatusError", "fmuGUID = %s: this binary is %s", fmuGUID ? fmuGUID : "NULL",
                    MODEL_GUID);
        return NULL;
    }
    instance = (Instance *)calloc(1, sizeof *instance);
    if (instance == NULL) return NULL;
    instance->name = (char *)malloc(strlen(name) + 1);
    if (instance->name == NULL) {
        free(instance);
        return NULL;
    }
    strcpy(instance->name, name);
    instance->functions = probe.functions;
    instance->logging_on = loggingOn;
    start_values(&instance->data);
    return instance;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return;
    free(instance->name);
    free(instance);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    if (c == NULL) return fmi2Error;
    ((Instance *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *instance = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (instance == NULL) return fmi2Error;
    if (instance->data.mode != MODE_INSTANTIATED) return misuse(instance, "fmi2SetupExperiment");
    if (!isfinite(startTime)) return refuse(instance, "startTime = %g s: must be finite", startTime);
    instance->data.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (instance->data.mode != MODE_INSTANTIATED) return misuse(instance, "fmi2EnterInitializationMode");
    instance->data.mode = MODE_INITIALIZATION;
    return fmi2OK;
}

/* Check data's parameters and inputs and start its model (its outputs calculated); else refuse. */
static fmi2Status start_model(Instance *instance, ModelData *data) {
    char reason[256], message[400];
    size_t k;
    for (k = 0; k < N_REALS; k++) {
        if (REALS[k].role != ROLE_OUTPUT && real_refused((fmi2ValueReference)k, data->reals[k], reason, sizeof reason))
            return refuse_real(instance, k, data->reals[k], reason);
    }
    if (model_start(&data->model, data->reals, data->integers, message, sizeof message))
        return refuse(instance, "%s", message);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (instance->data.mode != MODE_INITIALIZATION) return misuse(instance, "fmi2ExitInitializationMode");
    if (start_model(instance, &instance->data) != fmi2OK) return fmi2Error;
    instance->data.mode = MODE_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (instance->data.mode == MODE_INSTANTIATED || instance->data.mode == MODE_TERMINATED)
        return misuse(instance, "fmi2Terminate");
    instance->data.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    start_values(&instance->data);
    return fmi2OK;
}

static fmi2Status check_references(Instance *instance, const char *call, const fmi2ValueReference vr[], size_t nvr,
                                   size_t count) {
    size_t k;
    if (nvr > 0 && vr == NULL) return refuse(instance, "%s: vr = NULL for nvr = %u", call, (unsigned)nvr);
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= count) return refuse(instance, "%s: value reference %u does not exist", call, (unsigned)vr[k]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *instance = (Instance *)c;
    size_t k;
    if (instance == NULL) return fmi2Error;
    if (check_references(instance, "fmi2GetReal", vr, nvr, N_REALS) != fmi2OK) return fmi2Error;
    if (instance->data.mode == MODE_INITIALIZATION) {
        /* FMI 2.0: in initialization mode the outputs are calculated from what is set so far
         * (a master's back edge reads them before this instance exits initialization) */
        ModelData trial = instance->data;
        if (start_model(instance, &trial) != fmi2OK) return fmi2Error;
        for (k = 0; k < nvr; k++) value[k] = trial.reals[vr[k]];
        return fmi2OK;
    }
    for (k = 0; k < nvr; k++) value[k] = instance->data.reals[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *instance = (Instance *)c;
    ModelData *data;
    char reason[128];
    size_t k;
    if (instance == NULL) return fmi2Error;
    data = &instance->data;
    if (data->mode == MODE_TERMINATED || data->mode == MODE_ERROR) return misuse(instance, "fmi2SetReal");
    if (check_references(instance, "fmi2SetReal", vr, nvr, N_REALS) != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        const RealVariable *v = &REALS[vr[k]];
        if (v->role == ROLE_OUTPUT) return refuse(instance, "%s is an output: it cannot be set", v->name);
        if (v->role == ROLE_PARAMETER && data->mode == MODE_STEP_COMPLETE)
            return refuse_real(instance, vr[k], value[k], "a fixed parameter, set before fmi2ExitInitializationMode");
        if (real_refused(vr[k], value[k], reason, sizeof reason))
            return refuse_real(instance, vr[k], value[k], reason);
    }
    for (k = 0; k < nvr; k++) data->reals[vr[k]] = value[k];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *instance = (Instance *)c;
    size_t k;
    if (instance == NULL) return fmi2Error;
    if (check_references(instance, "fmi2GetInteger", vr, nvr, N_INTEGERS) != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++) value[k] = instance->data.integers[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *instance = (Instance *)c;
    size_t k;
    if (instance == NULL) return fmi2Error;
    if (instance->data.mode != MODE_INSTANTIATED && instance->data.mode != MODE_INITIALIZATION)
        return misuse(instance, "fmi2SetInteger");
    if (check_references(instance, "fmi2SetInteger", vr, nvr, N_INTEGERS) != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        const IntegerVariable *v = &INTEGERS[vr[k]];
        if (value[k] < v->minimum || value[k] > v->maximum)
            return refuse(instance, "%s = %d: must be %s", v->name, (int)value[k], v->allowed);
    }
    for (k = 0; k < nvr; k++) instance->data.integers[vr[k]] = value[k];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)value;
    return c ? check_references((Instance *)c, "fmi2GetBoolean", vr, nvr, 0) : fmi2Error;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)value;
    return c ? check_references((Instance *)c, "fmi2SetBoolean", vr, nvr, 0) : fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)value;
    return c ? check_references((Instance *)c, "fmi2GetString", vr, nvr, 0) : fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)value;
    return c ? check_references((Instance *)c, "fmi2SetString", vr, nvr, 0) : fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *instance = (Instance *)c;
    ModelData *data;
    double substeps;
    size_t k;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (instance == NULL) return fmi2Error;
    data = &instance->data;
    if (data->mode != MODE_STEP_COMPLETE) return misuse(instance, "fmi2DoStep");
    if (!(isfinite(communicationStepSize) && communicationStepSize > 0.0))
        return refuse(instance, "communicationStepSize = %g s: must be a finite number > 0", communicationStepSize);
    if (!isfinite(currentCommunicationPoint))
        return refuse(instance, "currentCommunicationPoint = %g s: must be finite", currentCommunicationPoint);
    substeps = model_substeps(&data->model, communicationStepSize);
    if (substeps > MAX_SUBSTEPS)
        return refuse(instance, "communicationStepSize = %g s: needs %.0f sub-steps of %s = %g s, at most %.0f",
                      communicationStepSize, substeps, SUBSTEP_PARAMETER, data->reals[SUBSTEP_REFERENCE],
                      MAX_SUBSTEPS);
    model_step(&data->model, communicationStepSize, data->reals);
    for (k = 0; k < N_REALS; k++) {
        if (!isfinite(data->reals[k]))
            return refuse(instance, "%s = %g%s at t = %.16g s: the " MODEL_NAME " diverged (check its parameters)",
                          REALS[k].name, data->reals[k], REALS[k].unit_suffix, currentCommunicationPoint + communicationStepSize);
    }
    data->time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return c ? refuse((Instance *)c, "fmi2CancelStep: " MODEL_NAME " steps synchronously") : fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)value;
    return c ? refuse((Instance *)c, "fmi2GetStatus(%d): " MODEL_NAME " steps synchronously", s) : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return refuse(instance, "fmi2GetRealStatus(%d): only fmi2LastSuccessfulTime", s);
    *value = instance->data.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)value;
    return c ? refuse((Instance *)c, "fmi2GetIntegerStatus(%d): no such status", s) : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (s != fmi2Terminated) return refuse(instance, "fmi2GetBooleanStatus(%d): only fmi2Terminated", s);
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)value;
    return c ? refuse((Instance *)c, "fmi2GetStringStatus(%d): no such status", s) : fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return c ? refuse((Instance *)c, "fmi2SetRealInputDerivatives: canInterpolateInputs is false") : fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return c ? refuse((Instance *)c, "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0") : fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return c ? refuse((Instance *)c, "fmi2GetDirectionalDerivative: providesDirectionalDerivative is false")
             : fmi2Error;
}

/* -- FMU state: a copy of ModelData; serialized as magic + ModelData ---------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *instance = (Instance *)c;
    if (instance == NULL || state == NULL) return fmi2Error;
    if (*state == NULL) *state = malloc(sizeof(ModelData));
    if (*state == NULL) return refuse(instance, "fmi2GetFMUstate: out of memory");
    memcpy(*state, &instance->data, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (state == NULL) return refuse(instance, "fmi2SetFMUstate: state = NULL");
    memcpy(&instance->data, state, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    if (c == NULL || state == NULL) return fmi2Error;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)state;
    if (c == NULL || size == NULL) return fmi2Error;
    *size = sizeof STATE_MAGIC + sizeof(ModelData);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (state == NULL || size < sizeof STATE_MAGIC + sizeof(ModelData))
        return refuse(instance, "fmi2SerializeFMUstate: size = %u bytes: need %u", (unsigned)size,
                      (unsigned)(sizeof STATE_MAGIC + sizeof(ModelData)));
    memcpy(serializedState, STATE_MAGIC, sizeof STATE_MAGIC);
    memcpy(serializedState + sizeof STATE_MAGIC, state, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *state) {
    Instance *instance = (Instance *)c;
    if (instance == NULL || state == NULL) return fmi2Error;
    if (size != sizeof STATE_MAGIC + sizeof(ModelData) || memcmp(serializedState, STATE_MAGIC, sizeof STATE_MAGIC))
        return refuse(instance, "fmi2DeSerializeFMUstate: size = %u bytes: not a " MODEL_NAME " state of this build",
                      (unsigned)size);
    if (*state == NULL) *state = malloc(sizeof(ModelData));
    if (*state == NULL) return refuse(instance, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(*state, serializedState + sizeof STATE_MAGIC, sizeof(ModelData));
    return fmi2OK;
}
