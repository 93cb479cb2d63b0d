"""The DcBus FMU's executable specification: a machine's shared DC bus with inverter ports.

Each port carries what one axis's inverters take from the bus, ``P_k`` (W; negative while
they return energy), held over the communication step; the bus sees ``P = sum_k P_k``:

- rectifier supply: :class:`~servo_energy.drive.components.DcBus` (capacitor, diode
  rectifier, PWM chopper), each sub-step by the implicit midpoint rule;
- regenerative supply: an active front end holds ``V = V_s``; the grid supplies ``P / eta_s``
  while ``P > 0`` and takes ``eta_s |P|`` while ``P < 0``; capacitor and chopper idle.

Energy terms, closing to rounding: ``grid = supply loss + chopper + load + d(C V^2 / 2)``.
The compiled FMU (``fmu_src/servo_plant/dc_bus_system.c``) implements the same equations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from .components import DcBus

__all__ = ["BusSystem"]

_BUS_KEYS = ("capacitance", "supply_voltage", "supply_resistance", "chopper_on", "chopper_resistance")


class BusSystem:
    """A DC bus advanced one communication step at a time; energies in J, powers in W.

    Parameters
    ----------
    values : Mapping[str, float]   ``dc_bus.*`` values (the DcBus FMU's parameters)
    regenerative : bool            an active front end instead of a diode rectifier
    """

    def __init__(self, values: Mapping[str, float], regenerative: bool = False) -> None:
        self.bus = DcBus(**{name: float(values[f"dc_bus.{name}"]) for name in _BUS_KEYS})
        self.regenerative = regenerative
        self.efficiency = float(values.get("dc_bus.supply_efficiency", 1.0))
        self.substep = float(values.get("dc_bus.substep", 5e-5))
        self.voltage = self.bus.supply_voltage
        self.start_capacitor = self.capacitor_energy
        self.grid = self.returned = self.supply = self.chopper = self.load = 0.0
        self.grid_power = self.chopper_power = self.load_power = 0.0

    @property
    def capacitor_energy(self) -> float:
        """``C V^2 / 2``, J."""
        return 0.5 * self.bus.capacitance * (self.voltage * self.voltage)

    def step(self, step: float, powers: Sequence[float]) -> None:
        """Advance ``step`` s with the ports drawing ``powers`` (W) throughout."""
        count = max(1, round(step / self.substep))
        h, load = step / count, sum(powers)
        grid = chopper = supply = returned = 0.0
        for _ in range(count):
            if self.regenerative:
                drawn = load / self.efficiency if load > 0.0 else load * self.efficiency
                grid += h * drawn
                supply += h * (drawn - load)
                returned -= h * drawn if load < 0.0 else 0.0
            else:
                self.voltage, middle, grid_power, chopper_power = self.bus.step(h, load, self.voltage)
                grid += h * grid_power
                supply += h * (grid_power - middle * self.bus.rectifier_current(middle))
                chopper += h * chopper_power
        self.grid += grid
        self.returned += returned
        self.supply += supply
        self.chopper += chopper
        self.load += h * count * load
        self.grid_power, self.chopper_power, self.load_power = grid / step, chopper / step, load

    def outputs(self) -> dict[str, float]:
        """The DcBus FMU's outputs, keyed as its output variables (SI)."""
        capacitor = self.capacitor_energy
        floor = 0.5 * self.bus.capacitance * self.bus.supply_voltage**2
        return {
            "dc_link_voltage": self.voltage,
            "grid_power": self.grid_power,
            "chopper_power": self.chopper_power,
            "load_power": self.load_power,
            "energy_grid": self.grid,
            "energy_returned": self.returned,
            "energy_supply": self.supply,
            "energy_chopper": self.chopper,
            "energy_load": self.load,
            "energy_capacitor": capacitor,
            "energy_stored": capacitor - floor,
            "energy_balance_residual": self.grid
            - self.supply
            - self.chopper
            - self.load
            - (capacitor - self.start_capacitor),
        }
