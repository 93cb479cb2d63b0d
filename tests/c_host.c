/* A minimal FMI 2.0 co-simulation host with no Python: dlopen the binary, the FMI calls.
 *
 *   c_host LIBRARY GUID STEP N_REALS VR_Q_REF VR_V_REF VR_A_REF [REPEATS] < commands
 *
 * stdin: lines "VR VALUE" set Real parameters, then a line "run", then one line
 * "Q_REF V_REF A_REF" per communication step.  Each step sets the three inputs, calls
 * fmi2DoStep and gets every Real (value references 0 .. N_REALS-1).
 * Without REPEATS: prints every Real (%.17g) after initialisation and after each step.
 * With REPEATS (benchmarks/bench_cosim.py): runs the steps REPEATS times on fresh
 * instances, references read beforehand, and prints the best microseconds per step.
 * The log goes to stderr; any status other than fmi2OK ends the run with exit status 1.
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../fmu_src/servo_plant/fmi2Functions.h"

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Api;

typedef struct {
    size_t n_parameters, n_steps;
    fmi2ValueReference parameters[256];
    fmi2Real values[256];
    fmi2Real *references; /* 3 per step */
} Commands;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] %s status %d: ", category ? category : "NULL", name, (int)status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void *symbol(void *library, const char *name) {
    void *found = dlsym(library, name);
    if (found == NULL) {
        fprintf(stderr, "missing %s\n", name);
        exit(1);
    }
    return found;
}

static void load(Api *api, void *library) {
    api->instantiate = (fmi2InstantiateTYPE *)symbol(library, "fmi2Instantiate");
    api->setup = (fmi2SetupExperimentTYPE *)symbol(library, "fmi2SetupExperiment");
    api->enter = (fmi2EnterInitializationModeTYPE *)symbol(library, "fmi2EnterInitializationMode");
    api->exit_init = (fmi2ExitInitializationModeTYPE *)symbol(library, "fmi2ExitInitializationMode");
    api->set_real = (fmi2SetRealTYPE *)symbol(library, "fmi2SetReal");
    api->get_real = (fmi2GetRealTYPE *)symbol(library, "fmi2GetReal");
    api->do_step = (fmi2DoStepTYPE *)symbol(library, "fmi2DoStep");
    api->terminate = (fmi2TerminateTYPE *)symbol(library, "fmi2Terminate");
    api->free_instance = (fmi2FreeInstanceTYPE *)symbol(library, "fmi2FreeInstance");
}

static void read_commands(Commands *commands) {
    char line[512];
    size_t capacity = 0;
    memset(commands, 0, sizeof *commands);
    while (fgets(line, sizeof line, stdin) && strncmp(line, "run", 3) != 0) {
        size_t k = commands->n_parameters;
        if (k == 256 || sscanf(line, "%u %lf", &commands->parameters[k], &commands->values[k]) != 2) exit(2);
        commands->n_parameters++;
    }
    while (fgets(line, sizeof line, stdin)) {
        fmi2Real *r;
        if (commands->n_steps == capacity) {
            capacity = capacity ? 2 * capacity : 4096;
            commands->references = realloc(commands->references, 3 * capacity * sizeof(fmi2Real));
            if (commands->references == NULL) exit(1);
        }
        r = &commands->references[3 * commands->n_steps];
        if (sscanf(line, "%lf %lf %lf", &r[0], &r[1], &r[2]) != 3) exit(2);
        commands->n_steps++;
    }
}

static void print_row(const fmi2Real *values, size_t count) {
    size_t k;
    for (k = 0; k < count; k++) printf(k ? " %.17g" : "%.17g", values[k]);
    putchar('\n');
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#define CHECK(call)                                \
    do {                                           \
        if ((call) != fmi2OK) {                    \
            fprintf(stderr, "%s failed\n", #call); \
            exit(1);                               \
        }                                          \
    } while (0)

/* One run: instantiate, initialise, step through the references; seconds spent stepping. */
static double run(const Api *api, const char *guid, const Commands *commands, const fmi2ValueReference *inputs,
                  const fmi2ValueReference *all, fmi2Real *values, size_t count, fmi2Real step, int print) {
    fmi2Component plant = api->instantiate("plant", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    double start;
    size_t k;
    if (plant == NULL) exit(1);
    CHECK(api->setup(plant, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(api->enter(plant));
    CHECK(api->set_real(plant, commands->parameters, commands->n_parameters, commands->values));
    CHECK(api->exit_init(plant));
    CHECK(api->get_real(plant, all, count, values));
    if (print) print_row(values, count);
    start = now();
    for (k = 0; k < commands->n_steps; k++) {
        CHECK(api->set_real(plant, inputs, 3, &commands->references[3 * k]));
        CHECK(api->do_step(plant, (double)k * step, step, fmi2True));
        CHECK(api->get_real(plant, all, count, values));
        if (print) print_row(values, count);
    }
    start = now() - start;
    CHECK(api->terminate(plant));
    api->free_instance(plant);
    return start;
}

int main(int argc, char **argv) {
    Api api;
    Commands commands;
    void *library;
    fmi2ValueReference inputs[3], *all;
    fmi2Real *values, step, best = 1e300;
    size_t count, k, repeats;
    if (argc != 8 && argc != 9) {
        fprintf(stderr, "usage: c_host LIBRARY GUID STEP N_REALS VR_Q_REF VR_V_REF VR_A_REF [REPEATS]\n");
        return 2;
    }
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "%s\n", dlerror());
        return 1;
    }
    load(&api, library);
    step = atof(argv[3]);
    count = (size_t)atol(argv[4]);
    for (k = 0; k < 3; k++) inputs[k] = (fmi2ValueReference)atol(argv[5 + k]);
    repeats = argc == 9 ? (size_t)atol(argv[8]) : 0;
    all = malloc(count * sizeof *all);
    values = malloc(count * sizeof *values);
    if (all == NULL || values == NULL) return 1;
    for (k = 0; k < count; k++) all[k] = (fmi2ValueReference)k;
    read_commands(&commands);
    if (repeats == 0) {
        run(&api, argv[2], &commands, inputs, all, values, count, step, 1);
    } else {
        for (k = 0; k < repeats; k++) {
            double seconds = run(&api, argv[2], &commands, inputs, all, values, count, step, 0);
            if (seconds < best) best = seconds;
        }
        printf("%.4f\n", 1e6 * best / (double)commands.n_steps);
    }
    dlclose(library);
    free(all);
    free(values);
    free(commands.references);
    return 0;
}
