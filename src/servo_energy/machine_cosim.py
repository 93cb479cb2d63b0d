"""A machine cycle co-simulated: per axis an AxisSchedule planner, a ServoPlant on an external DC
link and an EnergyMeter; one compiled DcBus coupling them; a meter on the grid and the chopper.

Gauss-Seidel, in this order each step: the planners, the plants (each on the bus voltage of
the step before, held), the bus (on the plants' DC-link powers of this step, so each step's
energy enters the bus in the same step), the meters.  The co-simulated grid and chopper
energies are compared with the bus closed form over the same cycles from an empty capacitor
(:func:`servo_energy.bus_cycle.bus_cycle`), and the machine's energy balance is checked at every
step::

    grid = supply loss + chopper + sum_k dc link_k + d(C V^2 / 2)
    dc link_k = inverter loss_k + int u i_k - brake generation_k
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._types import FloatArray
from .bus_cycle import BusCycle, bus_cycle
from .cosim import Component, Connection, Master, Trace
from .drive.parameters import record_values
from .fmi.build import fmu_paths
from .fmi.enumerations import MOTION_LAW, SUPPLY, TRANSMISSION_KIND
from .fmi.interfaces import MAX_AXIS_MOVES
from .machine_cycle import MachineCycle, Schedule

__all__ = ["MachineRun", "machine_system", "run_machine"]

REFERENCES = ("q_ref", "v_ref", "a_ref")
AXIS_TRACED = (
    "q",
    "dc_bus_voltage",
    "motor_current",
    "motor_power",
    "dc_link_power",
    "energy_dc_link",
    "energy_balance_residual",
)
BUS_TRACED = (
    "dc_link_voltage",
    "grid_power",
    "chopper_power",
    "energy_grid",
    "energy_chopper",
    "energy_supply",
    "energy_load",
    "energy_stored",
    "energy_capacitor",
    "energy_balance_residual",
)


def _relative(residual: float, energies: Sequence[FloatArray]) -> float:
    """``residual`` (J) relative to the first of ``energies`` at the end; where that is 0 (a net
    grid energy of 0 on a regenerative supply, an axis whose DC-link energy nets to 0), to the
    largest magnitude any of them reaches; where all are 0 throughout, ``residual`` itself (the
    bus's is then 0: it is a sum of these energies)."""
    scale = abs(float(energies[0][-1])) or max(float(np.max(np.abs(e))) for e in energies)
    return residual / scale if scale else residual


def machine_system(cycle: MachineCycle, schedule: Schedule, fmus: Path) -> tuple[Master, float]:
    """The co-simulation of ``cycle`` at ``schedule`` (1-D), and its stop time (s).

    Raises
    ------
    InputError
        An axis has more moves per cycle than the AxisSchedule FMU takes."""
    from .errors import InputError

    machine, bus = cycle.machine, cycle.machine.bus
    bus_values: dict[str, Any] = dict(bus.parameters())
    components, connections = [], []
    for k, spec in enumerate(machine.axes):
        kind = spec.plant.transmission.kind
        paths = fmu_paths(fmus, kind)
        plant_values: dict[str, Any] = {
            "transmission.kind": TRANSMISSION_KIND.value(kind),
            **record_values(spec.plant),
        }
        plant_values.update(bus_values)
        moves = cycle.moves_of(k)
        if len(moves) > MAX_AXIS_MOVES:
            raise InputError(
                f"axis {spec.name}", len(moves), f"has more moves per cycle than {MAX_AXIS_MOVES}"
            )
        planner: dict[str, Any] = {"period": cycle.period, "cycles": cycle.cycles, "moves": len(moves)}
        for number, j in enumerate(moves, start=1):
            move = cycle.moves[j]
            planner |= {
                f"move{number}.profile": MOTION_LAW.value(move.profile),
                f"move{number}.start": float(schedule.starts[j]),
                f"move{number}.T": float(schedule.durations[j]),
                f"move{number}.distance": move.distance,
                f"move{number}.t1_ratio": move.t1_ratio or 1.0 / 3.0,
            }
        name = spec.name
        components += [
            Component(f"{name}_planner", paths["AxisSchedule"], {**planner, **plant_values}),
            Component(
                f"{name}_plant",
                paths["ServoPlant"],
                {
                    **plant_values,
                    "dc_bus.external": 1.0,
                    "drive.inverter_efficiency": spec.inverter_efficiency,
                },
            ),
        ]
        connections += [Connection(f"{name}_planner", r, f"{name}_plant", r) for r in REFERENCES]
        connections += [
            Connection(f"{name}_plant", "dc_link_power", "bus", f"port{k + 1}_power"),
            Connection("bus", "dc_link_voltage", f"{name}_plant", "dc_link_voltage"),
            Connection(f"{name}_plant", "motor_power", f"{name}_meter", "motor_power"),
            Connection(f"{name}_plant", "dc_link_power", f"{name}_meter", "dc_link_power"),
        ]
    paths = fmu_paths(fmus, "belt")
    bus_parameters = {
        **bus_values,
        "dc_bus.supply": SUPPLY.value(bus.supply),
        "dc_bus.supply_efficiency": bus.supply_efficiency,
    }
    components.append(Component("bus", paths["DcBus"], bus_parameters))
    components += [Component(f"{spec.name}_meter", paths["EnergyMeter"], {}) for spec in machine.axes]
    components.append(Component("bus_meter", paths["EnergyMeter"], {}))
    connections += [
        Connection("bus", "grid_power", "bus_meter", "grid_power"),
        Connection("bus", "chopper_power", "bus_meter", "chopper_power"),
    ]
    record = [(f"{spec.name}_plant", name) for spec in machine.axes for name in AXIS_TRACED]
    record += [(f"{spec.name}_planner", "q_ref") for spec in machine.axes]
    record += [("bus", name) for name in BUS_TRACED]
    record += [("bus_meter", name) for name in ("grid_energy", "chopper_energy")]
    record += [
        (f"{spec.name}_meter", name) for spec in machine.axes for name in ("motor_energy", "dc_link_energy")
    ]
    return Master(components, connections, record=record, step=cycle.step), cycle.period * cycle.cycles


@dataclass(frozen=True)
class MachineRun:
    """A co-simulated machine cycle beside its bus closed form (J per cycle, means over the cycles)."""

    cycle: MachineCycle
    schedule: Schedule
    trace: Trace
    closed: BusCycle

    def per_cycle(self, name: str) -> float:
        """The recorded signal ``name``'s final value over the cycles (J per cycle)."""
        return float(self.trace[name][-1]) / self.cycle.cycles

    @property
    def grid(self) -> float:
        """Co-simulated grid energy per cycle (the bus meter's), J."""
        return self.per_cycle("bus_meter.grid_energy")

    @property
    def chopper(self) -> float:
        """Co-simulated chopper energy per cycle (the bus meter's), J."""
        return self.per_cycle("bus_meter.chopper_energy")

    @property
    def balance_residual(self) -> float:
        """The largest ``|grid - supply - chopper - sum dc link - d(C V^2 / 2)|`` over the run (each
        energy from the start to the step), relative to the grid energy at the end
        (:func:`_relative`)."""
        t = self.trace
        links = np.sum([t[f"{a.name}_plant.energy_dc_link"] for a in self.cycle.machine.axes], axis=0)
        capacitor = t["bus.energy_capacitor"] - t["bus.energy_capacitor"][0]
        terms = (t["bus.energy_grid"], t["bus.energy_supply"], t["bus.energy_chopper"], links, capacitor)
        residual = terms[0] - terms[1] - terms[2] - terms[3] - terms[4]
        return _relative(float(np.max(np.abs(residual))), terms)

    @property
    def plant_residual(self) -> float:
        """The largest of the plants' own balance residuals, each relative to its DC-link energy at
        the end (:func:`_relative`)."""
        worst = 0.0
        for axis in self.cycle.machine.axes:
            residual = float(np.max(np.abs(self.trace[f"{axis.name}_plant.energy_balance_residual"])))
            worst = max(worst, _relative(residual, (self.trace[f"{axis.name}_plant.energy_dc_link"],)))
        return worst

    def record(self) -> dict[str, Any]:
        """JSON-ready: co-simulated and closed-form energies per cycle, their deviations (%, null
        where the closed form is 0), balances."""
        closed = self.closed

        def deviation(cosim: float, exact: float) -> float | None:
            """``100 (cosim - exact) / exact``, %; None where the closed form is 0 (none defined)."""
            return 100.0 * (cosim - exact) / exact if exact else None

        axes = {
            a.name: {
                "cosim_motor_J": self.per_cycle(f"{a.name}_meter.motor_energy"),
                "closed_form_motor_J": exact.motor,
                "cosim_dc_J": self.per_cycle(f"{a.name}_meter.dc_link_energy"),
                "closed_form_dc_J": exact.dc,
            }
            for a, exact in zip(self.cycle.machine.axes, closed.axes, strict=True)
        }
        return {
            "cycles": self.cycle.cycles,
            "cosim_grid_J": self.grid,
            "closed_form_grid_J": closed.grid,
            "grid_deviation_percent": deviation(self.grid, closed.grid),
            "cosim_chopper_J": self.chopper,
            "closed_form_chopper_J": closed.chopper,
            "chopper_deviation_percent": deviation(self.chopper, closed.chopper),
            "balance_residual": self.balance_residual,
            "plant_balance_residual": self.plant_residual,
            "axes": axes,
        }


def run_machine(cycle: MachineCycle, schedule: Schedule, fmus: Path) -> MachineRun:
    """Co-simulate ``cycle`` at ``schedule`` and set the closed form beside it."""
    master, stop = machine_system(cycle, schedule, fmus)
    trace = master.run(stop)
    return MachineRun(cycle, schedule, trace, bus_cycle(cycle, schedule, cycles=cycle.cycles))
