/* DcBusSystem: a machine's shared DC bus, N_PORTS inverters on it (SI).
 *
 * Each port carries what one axis's inverters take from the bus, P_k (W, negative while they
 * return energy), held over the communication step; the bus sees P = sum_k P_k.
 *   rectifier supply (dc_bus.supply = 1): the DcBus component (dc_bus.h), capacitor, diode
 *     rectifier and PWM chopper, each sub-step by the implicit midpoint rule;
 *   regenerative supply (dc_bus.supply = 2): an active front end holds V = V_s and the grid
 *     supplies P / eta_s while P > 0 and takes eta_s |P| while P < 0; capacitor and chopper idle.
 * Energy terms, closing to rounding:   grid = supply loss + chopper + load + d(C V^2 / 2)
 */
#ifndef SERVO_DC_BUS_SYSTEM_H
#define SERVO_DC_BUS_SYSTEM_H

#include "dc_bus.h"

typedef enum { SUPPLY_RECTIFIER = 1, SUPPLY_REGENERATIVE = 2 } SupplyKind;

typedef struct {
    double grid;     /* J drawn from the grid (regenerative: net of what it took back) */
    double returned; /* J returned to the grid */
    double supply;   /* J lost in the rectifier or the front end */
    double chopper;  /* J burnt in the chopper */
    double load;     /* J the ports took from the bus */
} BusEnergy;

typedef struct {
    DcBus bus;
    SupplyKind supply;
    double supply_efficiency; /* eta_s of a regenerative supply */
    double substep;           /* s */
    DcBusState state;
    double start_capacitor;   /* C V0^2 / 2 at the start, J */
    double grid_power;        /* W, mean over the last step */
    double chopper_power;     /* W, mean over the last step */
    double load_power;        /* W, mean over the last step */
    BusEnergy energy;
} DcBusSystem;

/* Advance step seconds with the ports drawing the powers p[0..ports-1] (W). */
void dc_bus_system_step(DcBusSystem *system, double step, const double *p, int ports);

/* The sub-steps a communication step of step seconds takes. */
double dc_bus_system_substeps(const DcBusSystem *system, double step);

#endif
