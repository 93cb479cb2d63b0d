/* DcBus: the shared DC bus (dc_bus_system.h) behind the FMI 2.0 co-simulation layer (fmi2_slave.c). */
#include "dc_bus_system.h"

#include <math.h>

#include "model.h"

double dc_bus_system_substeps(const DcBusSystem *system, double step) {
    double count = nearbyint(step / system->substep); /* round half to even, as Python's round() */
    return count > 1.0 ? count : 1.0;
}

void dc_bus_system_step(DcBusSystem *system, double step, const double *p, int ports) {
    long count = (long)dc_bus_system_substeps(system, step), k;
    double h = step / (double)count, load = 0.0, grid = 0.0, chopper = 0.0, supply = 0.0, returned = 0.0;
    int j;
    for (j = 0; j < ports; j++) load += p[j];
    for (k = 0; k < count; k++) {
        if (system->supply == SUPPLY_REGENERATIVE) {
            double eta = system->supply_efficiency, drawn = load > 0.0 ? load / eta : load * eta;
            grid += h * drawn;
            supply += h * (drawn - load);
            if (load < 0.0) returned -= h * drawn;
        } else {
            DcBusStep next = dc_bus_step(&system->bus, &system->state, h, load);
            grid += h * next.grid_power;
            supply += h * (next.grid_power - next.mid_voltage * dc_bus_rectifier_current(&system->bus, next.mid_voltage));
            chopper += h * next.chopper_power;
        }
    }
    system->energy.grid += grid;
    system->energy.returned += returned;
    system->energy.supply += supply;
    system->energy.chopper += chopper;
    system->energy.load += h * (double)count * load;
    system->grid_power = grid / step;
    system->chopper_power = chopper / step;
    system->load_power = load;
}

static void outputs(const DcBusSystem *system, double reals[]) {
    const BusEnergy *e = &system->energy;
    double voltage = system->state.voltage, capacitor = dc_bus_capacitor_energy(&system->bus, voltage);
    reals[Y_DC_LINK_VOLTAGE] = voltage;
    reals[Y_GRID_POWER] = system->grid_power;
    reals[Y_CHOPPER_POWER] = system->chopper_power;
    reals[Y_LOAD_POWER] = system->load_power;
    reals[Y_ENERGY_GRID] = e->grid;
    reals[Y_ENERGY_RETURNED] = e->returned;
    reals[Y_ENERGY_SUPPLY] = e->supply;
    reals[Y_ENERGY_CHOPPER] = e->chopper;
    reals[Y_ENERGY_LOAD] = e->load;
    reals[Y_ENERGY_CAPACITOR] = capacitor;
    reals[Y_ENERGY_STORED] = capacitor - dc_bus_capacitor_energy(&system->bus, system->bus.supply_voltage);
    reals[Y_ENERGY_BALANCE_RESIDUAL] = e->grid - e->supply - e->chopper - e->load - (capacitor - system->start_capacitor);
}

int model_start(Model *model, double reals[], const fmi2Integer integers[], char *message, size_t size) {
    DcBusSystem rest = {{0.0, 0.0, 0.0, 0.0, 0.0}, SUPPLY_RECTIFIER, 1.0, 0.0, {0.0}, 0.0, 0.0, 0.0, 0.0,
                        {0.0, 0.0, 0.0, 0.0, 0.0}};
    if (!(reals[P_DC_BUS_SUPPLY_VOLTAGE] < reals[P_DC_BUS_CHOPPER_ON])) {
        return model_refuse(message, size, P_DC_BUS_CHOPPER_ON, reals[P_DC_BUS_CHOPPER_ON],
                            "must be above dc_bus.supply_voltage");
    }
    rest.bus.capacitance = reals[P_DC_BUS_CAPACITANCE];
    rest.bus.supply_voltage = reals[P_DC_BUS_SUPPLY_VOLTAGE];
    rest.bus.supply_resistance = reals[P_DC_BUS_SUPPLY_RESISTANCE];
    rest.bus.chopper_on = reals[P_DC_BUS_CHOPPER_ON];
    rest.bus.chopper_resistance = reals[P_DC_BUS_CHOPPER_RESISTANCE];
    rest.supply = (SupplyKind)integers[I_DC_BUS_SUPPLY];
    rest.supply_efficiency = reals[P_DC_BUS_SUPPLY_EFFICIENCY];
    rest.substep = reals[P_DC_BUS_SUBSTEP];
    rest.state.voltage = rest.bus.supply_voltage;
    rest.start_capacitor = dc_bus_capacitor_energy(&rest.bus, rest.state.voltage);
    *model = rest;
    outputs(model, reals);
    return 0;
}

double model_substeps(const Model *model, double step) { return dc_bus_system_substeps(model, step); }

void model_step(Model *model, double step, double reals[]) {
    dc_bus_system_step(model, step, &reals[U_PORT1_POWER], N_PORTS);
    outputs(model, reals);
}
