#include "dc_bus.h"

#include <math.h>

double dc_bus_rectifier_current(const DcBus *bus, double voltage) {
    double current = (bus->supply_voltage - voltage) / bus->supply_resistance;
    return current > 0.0 ? current : 0.0;
}

double dc_bus_capacitor_energy(const DcBus *bus, double voltage) {
    return 0.5 * bus->capacitance * (voltage * voltage);
}

DcBusStep dc_bus_step(const DcBus *bus, DcBusState *state, double h, double load) {
    double v0 = state->voltage, v1 = v0, vm, g_chop, c_h = bus->capacitance / h;
    DcBusStep step;
    int k;
    if (v0 >= bus->chopper_on) {
        state->chopper_closed = 1;
    } else if (v0 <= bus->chopper_off) {
        state->chopper_closed = 0;
    }
    g_chop = state->chopper_closed ? 1.0 / bus->chopper_resistance : 0.0;
    /* Newton on C (V1 - V0)/h - i_rect(Vm) + P/Vm + g Vm = 0 */
    for (k = 0; k < 50; k++) {
        double i_rect, residual, slope, delta;
        vm = 0.5 * (v0 + v1);
        i_rect = dc_bus_rectifier_current(bus, vm);
        residual = c_h * (v1 - v0) - i_rect + load / vm + g_chop * vm;
        slope = c_h + 0.5 * ((i_rect > 0.0 ? 1.0 / bus->supply_resistance : 0.0) - load / (vm * vm) + g_chop);
        delta = residual / slope;
        v1 -= delta;
        if (fabs(delta) <= 1e-13 * v0) break;
    }
    vm = 0.5 * (v0 + v1);
    state->voltage = v1;
    step.mid_voltage = vm;
    step.grid_power = bus->supply_voltage * dc_bus_rectifier_current(bus, vm);
    step.chopper_power = g_chop * vm * vm;
    return step;
}
