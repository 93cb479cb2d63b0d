"""The FMUs' variables: one declaration serves registration, units, bounds and descriptions.

Units are FMI unit names (``N.m``, ``rad/s``); the load-coordinate placeholders
``q``, ``q/s``, ``q/s2``, ``force``, ``damping``, ``ratio`` resolve to SI units per
transmission kind (:data:`~servo_energy.drive.parameters.COORDINATE_UNITS`).
No variable is a String: choices are Enumerations (:mod:`.enumerations`).  Numpy-free,
so that the EnergyMeter FMU's interpreter never loads numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from ..drive.parameters import DEFAULTS, PARAMETERS, Parameter
from .enumerations import MOTION_LAW, SUPPLY, TIMING, TRANSMISSION_KIND, Enumeration

__all__ = [
    "AXIS_SCHEDULE",
    "BUS_PORTS",
    "MAX_AXIS_MOVES",
    "DC_BUS",
    "INTERFACES",
    "METER",
    "METER_CHANNELS",
    "PLANNER",
    "PLANT",
    "Variable",
    "build_interface",
    "plant_parameters",
]

Kind = Literal["Real", "Integer", "Boolean", "Enumeration"]
Causality = Literal["parameter", "input", "output"]


@dataclass(frozen=True)
class Variable:
    """One FMU variable; ``exclusive_minimum``: its minimum is refused too (a value must be above it).

    FMI 2.0's ``min`` is inclusive, so the modelDescription says ``min="0"`` for a value that must
    be > 0; the compiled FMUs' checks refuse the 0 itself.
    """

    name: str
    kind: Kind
    causality: Causality
    description: str
    unit: str | None = None
    start: float | int | bool | None = None
    minimum: float | None = None
    maximum: float | None = None
    enumeration: Enumeration | None = None
    exclusive_minimum: bool = False

    @property
    def variability(self) -> str:
        """FMI 2.0's variability: ``fixed`` for a parameter, else ``continuous`` (Real) or ``discrete``."""
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.kind == "Real" else "discrete"


def _parameter(parameter: Parameter) -> Variable:
    """``parameter`` as a Real FMU parameter: its bound as ``min`` (0 for > 0 and >= 0) and ``max``."""
    return Variable(
        parameter.name,
        "Real",
        "parameter",
        parameter.description,
        parameter.unit,
        parameter.default,
        minimum=parameter.minimum if parameter.bound == "any" else 0.0,
        maximum=parameter.maximum,
        exclusive_minimum=parameter.bound == "positive",
    )


def plant_parameters() -> tuple[Variable, ...]:
    """The plant-record parameters, as FMU parameters (shared by plant and planner)."""
    return (choice("transmission.kind", TRANSMISSION_KIND, "belt"),) + tuple(map(_parameter, PARAMETERS))


def choice(name: str, enumeration: Enumeration, start: str) -> Variable:
    """An Enumeration parameter of ``enumeration``, starting at item ``start``."""
    text = f"{enumeration.description} ({enumeration.legend()})"
    return Variable(
        name, "Enumeration", "parameter", text, start=enumeration.value(start), enumeration=enumeration
    )


def _outputs(*rows: tuple[str, str, str]) -> tuple[Variable, ...]:
    return tuple(Variable(name, "Real", "output", text, unit) for name, unit, text in rows)


PLANT: tuple[Variable, ...] = (
    *plant_parameters(),
    Variable("q_ref", "Real", "input", "reference position at the step's end", "q", 0.0),
    Variable("v_ref", "Real", "input", "reference velocity at the step's end", "q/s", 0.0),
    Variable("a_ref", "Real", "input", "reference acceleration at the step's end", "q/s2", 0.0),
    Variable(
        "dc_link_voltage",
        "Real",
        "input",
        "the external DC link's voltage (dc_bus.external = 1), held over the step",
        "V",
        DEFAULTS["dc_bus.supply_voltage"],
        minimum=0.0,
    ),
    *_outputs(
        ("q", "q", "load position"),
        ("v", "q/s", "load velocity"),
        ("motor_speed", "rad/s", "motor shaft speed"),
        ("motor_current", "A", "motor (DC-equivalent) current"),
        ("motor_voltage", "V", "motor terminal voltage"),
        ("motor_power", "W", "motor electrical power u i, mean over the last step"),
        ("brake_power", "W", "brake motor's generated electrical power, mean over the last step"),
        ("dc_bus_voltage", "V", "shared DC-bus voltage"),
        ("grid_power", "W", "power drawn from the grid by the rectifier, mean over the last step"),
        ("chopper_power", "W", "brake chopper power, mean over the last step"),
        ("energy_electrical", "J", "int u i dt at the motor terminals"),
        ("energy_joule", "J", "winding Joule loss"),
        ("energy_conversion", "J", "int (Ke - Kt) w i dt: DC-equivalent mismatch (0 when Kt = Ke)"),
        ("energy_friction", "J", "Coulomb + viscous friction loss"),
        ("energy_brake", "J", "mechanical work absorbed by the brake motor"),
        ("energy_potential", "J", "work against gravity"),
        ("energy_transmission", "J", "lossy transmission loss (1/eta - 1 or 1 - eta of what it carries)"),
        ("energy_kinetic", "J", "kinetic energy J w^2 / 2"),
        ("energy_magnetic", "J", "magnetic energy L i^2 / 2"),
        ("energy_brake_generated", "J", "brake motor's electrical output to the bus"),
        ("energy_grid", "J", "energy drawn from the grid"),
        ("energy_chopper", "J", "energy burnt in the brake chopper"),
        ("energy_inverter", "J", "both inverters' losses"),
        ("energy_rectifier", "J", "grid/rectifier resistance loss"),
        ("energy_capacitor", "J", "DC-bus capacitor energy C V^2 / 2"),
        ("dc_link_power", "W", "what the inverters take from the DC bus, mean over the last step"),
        ("energy_dc_link", "J", "what the inverters took from the DC bus"),
        (
            "energy_balance_residual",
            "J",
            "electrical - (Joule + conversion + friction + brake + potential "
            "+ kinetic + magnetic), relative to the start",
        ),
    ),
)

PLANNER: tuple[Variable, ...] = (
    choice("profile", MOTION_LAW, "trapezoidal"),
    choice("timing", TIMING, "given"),
    Variable(
        "distance", "Real", "parameter", "move length L", "q", 0.25, minimum=0.0, exclusive_minimum=True
    ),
    Variable(
        "T",
        "Real",
        "parameter",
        "move time (timing given or t1)",
        "s",
        1.0,
        minimum=0.0,
        exclusive_minimum=True,
    ),
    Variable("t1", "Real", "parameter", "acceleration time (timing given)", "s", 0.3, minimum=0.0),
    Variable("t3", "Real", "parameter", "deceleration time (timing given); 0: as t1", "s", 0.0, minimum=0.0),
    Variable("t1_ratio", "Real", "parameter", "t1/T = t3/T when T is optimised", "1", 1.0 / 3.0, 0.0, 0.5),
    Variable("dwell", "Real", "parameter", "rest after each move", "s", 0.0, minimum=0.0),
    Variable("round_trips", "Integer", "parameter", "number of round trips", start=1, minimum=1),
    *plant_parameters(),
    *_outputs(
        ("q_ref", "q", "reference position"),
        ("v_ref", "q/s", "reference velocity"),
        ("a_ref", "q/s2", "reference acceleration"),
        ("planned_T", "s", "planned move time"),
        ("planned_t1", "s", "planned acceleration time (0: law without ramps)"),
        ("planned_t3", "s", "planned deceleration time (0: law without ramps)"),
        ("energy_round_trip", "J", "closed-form energy of one round trip"),
        ("energy_cycle", "J", "closed-form energy of all round trips"),
    ),
    Variable("finished", "Boolean", "output", "true once every round trip is done"),
)

MAX_AXIS_MOVES = 8
"""Moves per axis and cycle the AxisSchedule FMU takes."""

AXIS_SCHEDULE: tuple[Variable, ...] = (
    Variable(
        "period",
        "Real",
        "parameter",
        "the machine cycle's period",
        "s",
        1.0,
        minimum=0.0,
        exclusive_minimum=True,
    ),
    Variable("cycles", "Integer", "parameter", "cycles to run", start=1, minimum=1),
    Variable(
        "moves",
        "Integer",
        "parameter",
        "moves of this axis per cycle",
        start=0,
        minimum=0,
        maximum=MAX_AXIS_MOVES,
    ),
    *(
        variable
        for k in range(1, MAX_AXIS_MOVES + 1)
        for variable in (
            choice(f"move{k}.profile", MOTION_LAW, "trapezoidal"),
            Variable(
                f"move{k}.start", "Real", "parameter", f"move {k}'s start in the cycle", "s", 0.0, minimum=0.0
            ),
            Variable(
                f"move{k}.T",
                "Real",
                "parameter",
                f"move {k}'s duration",
                "s",
                1.0,
                minimum=0.0,
                exclusive_minimum=True,
            ),
            Variable(f"move{k}.distance", "Real", "parameter", f"move {k}'s signed displacement", "q", 0.0),
            Variable(
                f"move{k}.t1_ratio", "Real", "parameter", f"move {k}'s t1/T = t3/T", "1", 1.0 / 3.0, 0.0, 0.5
            ),
        )
    ),
    *plant_parameters(),
    *_outputs(
        ("q_ref", "q", "reference position"),
        ("v_ref", "q/s", "reference velocity"),
        ("a_ref", "q/s2", "reference acceleration"),
    ),
    Variable("finished", "Boolean", "output", "true once every cycle is done"),
)

METER_CHANNELS = ("motor", "grid", "brake", "chopper", "dc_link")
"""The EnergyMeter's channels: each integrates the plant output ``<channel>_power``."""

METER: tuple[Variable, ...] = tuple(
    variable
    for channel in METER_CHANNELS
    for variable in (
        Variable(f"{channel}_power", "Real", "input", f"{channel} power, mean over the step", "W", 0.0),
        *_outputs(
            (f"{channel}_energy", "J", f"{channel}: net energy int P dt"),
            (f"{channel}_energy_consumed", "J", f"{channel}: int max(P, 0) dt (the paper's Eq. 11)"),
            (f"{channel}_energy_regenerated", "J", f"{channel}: int max(-P, 0) dt"),
        ),
    )
)

BUS_PORTS = 8
"""The DcBus FMU's ports: the axes a machine may have on one bus (servo_energy.machine.MAX_AXES)."""


def _bus_parameters() -> tuple[Variable, ...]:
    known = {p.name: p for p in PARAMETERS}
    names = ("capacitance", "supply_voltage", "supply_resistance", "chopper_on", "chopper_resistance")
    return tuple(_parameter(known[f"dc_bus.{name}"]) for name in names)


DC_BUS: tuple[Variable, ...] = (
    choice("dc_bus.supply", SUPPLY, "rectifier"),
    *_bus_parameters(),
    Variable(
        "dc_bus.supply_efficiency",
        "Real",
        "parameter",
        "eta_s of a regenerative supply, both ways",
        "1",
        1.0,
        0.0,
        1.0,
        exclusive_minimum=True,
    ),
    Variable(
        "dc_bus.substep",
        "Real",
        "parameter",
        "the bus's integration step",
        "s",
        5e-5,
        minimum=0.0,
        exclusive_minimum=True,
    ),
    *(
        Variable(f"port{k}_power", "Real", "input", f"what axis {k}'s inverters take from the bus", "W", 0.0)
        for k in range(1, BUS_PORTS + 1)
    ),
    *_outputs(
        ("dc_link_voltage", "V", "the bus voltage"),
        ("grid_power", "W", "power from the grid (negative: returned), mean over the last step"),
        ("chopper_power", "W", "brake chopper power, mean over the last step"),
        ("load_power", "W", "what the ports take from the bus, mean over the last step"),
        ("energy_grid", "J", "energy from the grid (a regenerative supply: net of what it took back)"),
        ("energy_returned", "J", "energy returned to the grid (a regenerative supply)"),
        ("energy_supply", "J", "the rectifier's or the front end's loss"),
        ("energy_chopper", "J", "energy burnt in the brake chopper"),
        ("energy_load", "J", "what the ports took from the bus"),
        ("energy_capacitor", "J", "capacitor energy C V^2 / 2"),
        ("energy_stored", "J", "capacitor energy above the supply level, C (V^2 - V_s^2) / 2"),
        ("energy_balance_residual", "J", "grid - supply - chopper - load - the capacitor's change"),
    ),
)

INTERFACES: dict[str, tuple[Variable, ...]] = {
    "TrajectoryPlanner": PLANNER,
    "ServoPlant": PLANT,
    "EnergyMeter": METER,
    "DcBus": DC_BUS,
    "AxisSchedule": AXIS_SCHEDULE,
}


def build_interface(model: str, kind: str | None) -> tuple[Variable, ...]:
    """``model``'s variables as its ``kind`` build declares them: ``transmission.kind`` starts at
    the build's own kind (a host that applies the description's start values must get a kind the
    build accepts)."""
    start = TRANSMISSION_KIND.value(kind) if kind is not None else None
    return tuple(
        replace(v, start=start) if v.name == "transmission.kind" and start is not None else v
        for v in INTERFACES[model]
    )
