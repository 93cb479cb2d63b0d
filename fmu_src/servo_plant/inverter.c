#include "inverter.h"

double inverter_dc_power(const Inverter *inverter, double ac_power) {
    return ac_power >= 0.0 ? ac_power / inverter->efficiency : ac_power * inverter->efficiency;
}
