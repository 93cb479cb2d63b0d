/* What a model gives the FMI 2.0 co-simulation layer (fmi2_slave.c): its variables
 * (variables.h, generated: the value references, REAL_VARIABLE_TABLE, INTEGER_VARIABLE_TABLE,
 * MODEL_NAME, MODEL_GUID, MODEL_HEADER and MODEL_TYPE, STATE_MAGIC, MAX_SUBSTEPS and the
 * parameter that sets the sub-step) and three hooks. */
#ifndef SERVO_MODEL_H
#define SERVO_MODEL_H

#include <stddef.h>

#include "fmi2Functions.h"
#include "variables.h"
#include MODEL_HEADER

typedef MODEL_TYPE Model;

typedef enum { BOUND_ANY, BOUND_NON_NEGATIVE, BOUND_POSITIVE } Bound;
typedef enum { ROLE_PARAMETER, ROLE_INPUT, ROLE_OUTPUT } Role;

typedef struct {
    const char *name;
    double start;
    Role role;
    Bound bound;
    double maximum;
    double minimum;
    const char *unit_suffix; /* written after a number: " V", "" for a dimensionless unit */
} RealVariable;

typedef struct {
    const char *name;
    fmi2Integer start;
    fmi2Integer minimum;
    fmi2Integer maximum;
    const char *allowed; /* e.g. "1 (belt), 2 (gear), 3 (screw) or 4 (rack)" */
} IntegerVariable;

/* At fmi2ExitInitializationMode: compose the model from its checked parameters, take its
 * inputs at the start time, write its outputs into reals; 0, else 1 with a one-line reason. */
int model_start(Model *model, double reals[], const fmi2Integer integers[], char *message, size_t size);

/* Write "NAME = VALUE UNIT: reason" for the Real of value reference k (its name and unit from
 * REAL_VARIABLE_TABLE) into message, as model_start refuses; return 1. */
int model_refuse(char *message, size_t size, size_t k, double value, const char *reason);

/* The sub-steps a communication step of step seconds takes (refused above MAX_SUBSTEPS). */
double model_substeps(const Model *model, double step);

/* Advance step seconds on the inputs in reals and write the outputs into reals. */
void model_step(Model *model, double step, double reals[]);

#endif
