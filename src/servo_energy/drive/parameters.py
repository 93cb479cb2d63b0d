"""The plant's parameters: names mirror the plant-record keys, so a record configures the FMU.

``PARAMETERS`` lists every parameter of the co-simulation plant with its default,
SI unit, lower bound and description.  ``record_values`` turns a plant record
into the same names; the FMU registers exactly these variables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from ..plant import Plant

__all__ = ["DEFAULTS", "MAX_SUBSTEPS", "PARAMETERS", "Parameter", "record_values"]


@dataclass(frozen=True)
class Parameter:
    """One plant parameter: its default, SI unit, lower bound, upper and lower limits (None: none)."""

    name: str
    default: float
    unit: str
    description: str
    bound: Literal["positive", "non_negative", "any"] = "positive"
    maximum: float | None = None
    minimum: float | None = None

    def refusal(self, value: float) -> str | None:
        """Why ``value`` is refused (the unit in the text), or None where it is allowed."""
        rule = {"positive": " > 0", "non_negative": " >= 0"}.get(self.bound, "")
        allowed = math.isfinite(value) and (
            self.bound == "any" or value > 0.0 or (self.bound == "non_negative" and value == 0.0)
        )
        if not allowed:
            return f"must be a finite number{rule} ({self.unit})"
        if self.maximum is not None and value > self.maximum:
            return f"must be <= {self.maximum:g} ({self.unit})"
        if self.minimum is not None and value < self.minimum:
            return f"must be >= {self.minimum:g} ({self.unit})"
        return None


MAX_SUBSTEPS = 1_000_000
"""Plant sub-steps per communication step at most: the ServoPlant FMU refuses a longer step
(its ``variables.h`` is generated with this bound) and a scenario is checked against it."""

# Units of load-side quantities depend on the transmission: COORDINATE_UNITS resolves
# "q" (m | rad), "force" (N | N.m), "damping" (N.s/m | N.m.s/rad), "ratio" (m/rad | 1).
COORDINATE_UNITS: dict[str, dict[str, str]] = {  # keyed by names.coordinate(kind)
    "belt": {"q": "m", "q/s": "m/s", "q/s2": "m/s2", "force": "N", "damping": "N.s/m", "ratio": "m/rad"},
    "gear": {
        "q": "rad",
        "q/s": "rad/s",
        "q/s2": "rad/s2",
        "force": "N.m",
        "damping": "N.m.s/rad",
        "ratio": "1",
    },
}

PARAMETERS: tuple[Parameter, ...] = (
    Parameter("motor.inertia", 1e-3, "kg.m2", "rotor inertia j_m"),
    Parameter("motor.torque_constant", 1.0, "N.m/A", "torque constant K_t"),
    Parameter("motor.back_emf_constant", 1.0, "V.s/rad", "back-emf constant K_e"),
    Parameter("motor.resistance", 1.0, "Ohm", "winding resistance R"),
    Parameter("motor.inductance", 0.0, "H", "winding inductance L; 0: R x 1 ms (estimate)", "non_negative"),
    Parameter("motor.max_speed", 0.0, "rad/s", "speed limit of the drive; 0: none", "non_negative"),
    Parameter("motor.max_torque", 0.0, "N.m", "torque (current) limit of the drive; 0: none", "non_negative"),
    Parameter(
        "motor.rated_torque", 0.0, "N.m", "continuous torque, bounds the RMS torque; 0: none", "non_negative"
    ),
    Parameter("transmission.ratio", 1.0, "ratio", "K_r, load unit per motor rad"),
    Parameter(
        "transmission.efficiency", 1.0, "1", "efficiency eta of the transmission (LossyGear)", maximum=1.0
    ),
    Parameter(
        "transmission.inertia", 0.0, "kg.m2", "the transmission's own inertia, motor side", "non_negative"
    ),
    Parameter("load.mass", 0.0, "kg", "load mass (linear axes)", "non_negative"),
    Parameter("load.inertia", 0.0, "kg.m2", "load inertia (gear)", "non_negative"),
    Parameter(
        "load.incline",
        0.0,
        "rad",
        "angle of +q above the horizontal (linear axes): gravity m g sin(incline) resists +q",
        "any",
        maximum=math.pi / 2,
        minimum=-math.pi / 2,
    ),
    Parameter("load.unbalance", 0.0, "kg.m", "m r of an unbalanced rotary load (gear)", "non_negative"),
    Parameter(
        "load.unbalance_angle",
        0.0,
        "rad",
        "angle of the unbalance above the horizontal at q = 0, towards +q (gear)",
        "any",
        maximum=math.pi,
        minimum=-math.pi,
    ),
    Parameter("friction.coulomb", 0.0, "force", "Coulomb friction f_s, load side", "non_negative"),
    Parameter("friction.viscous", 0.0, "damping", "viscous friction f_v, load side", "non_negative"),
    Parameter("brake.torque", 0.0, "force", "brake motor torque limit T_l, load side", "non_negative"),
    Parameter("brake.torque_constant", 0.0, "N.m/A", "brake motor K_t; 0: as the motor", "non_negative"),
    Parameter(
        "brake.resistance", 0.0, "Ohm", "brake motor winding resistance; 0: as the motor", "non_negative"
    ),
    Parameter("drive.position_gain", 60.0, "1/s", "position loop gain Kp_pos"),
    Parameter("drive.speed_bandwidth", 500.0, "rad/s", "speed loop bandwidth"),
    Parameter("drive.current_bandwidth", 3000.0, "rad/s", "current loop bandwidth"),
    Parameter("drive.position_window", 1e-5, "q", "in-position window: at rest inside it, integrators clear"),
    Parameter("drive.current_limit", 0.0, "A", "current limit; 0: max_torque / K_t, or none", "non_negative"),
    Parameter("drive.inverter_efficiency", 0.97, "1", "inverter efficiency, both directions", maximum=1.0),
    Parameter("drive.substep", 2.5e-4, "s", "internal integration and inner-loop period (4 kHz)"),
    Parameter("dc_bus.capacitance", 2e-3, "F", "DC-bus capacitance C"),
    Parameter("dc_bus.supply_voltage", 540.0, "V", "rectified grid voltage V_s"),
    Parameter("dc_bus.supply_resistance", 0.5, "Ohm", "grid + rectifier resistance R_s"),
    Parameter(
        "dc_bus.chopper_on", 600.0, "V", "brake chopper voltage: the PWM chopper holds the bus at or below it"
    ),
    Parameter("dc_bus.chopper_resistance", 50.0, "Ohm", "brake chopper resistor R_ch: at most V^2 / R_ch"),
    Parameter(
        "dc_bus.external",
        0.0,
        "1",
        "1: an external DC link (a DcBus FMU's; dc_link_voltage in, dc_link_power out); 0: the plant's own",
        "non_negative",
        maximum=1.0,
    ),
)


DEFAULTS: dict[str, float] = {p.name: p.default for p in PARAMETERS}
"""Each parameter's default, by name: what a record or an FMU host that leaves it out gets."""


def record_values(plant: Plant) -> dict[str, float]:
    """The plant record as parameter values (SI), keyed as :data:`PARAMETERS` (kind apart)."""
    motor, transmission, load = plant.motor, plant.transmission, plant.load
    values: dict[str, float] = {
        "motor.inertia": motor.inertia,
        "motor.torque_constant": motor.torque_constant,
        "motor.back_emf_constant": motor.back_emf_constant,
        "motor.resistance": motor.resistance,
        "motor.max_speed": motor.max_speed or 0.0,
        "motor.max_torque": motor.max_torque or 0.0,
        "transmission.ratio": transmission.ratio,
        ("load.mass" if plant.linear else "load.inertia"): load.mass_or_inertia,
        "friction.coulomb": plant.friction.coulomb,
        "friction.viscous": plant.friction.viscous,
        "brake.torque": plant.brake.torque,
        "motor.rated_torque": motor.rated_torque or 0.0,
        "motor.inductance": motor.inductance or 0.0,
        "transmission.efficiency": transmission.efficiency,
        "transmission.inertia": transmission.inertia,
        "load.incline": load.incline,
        "load.unbalance": load.unbalance,
        "load.unbalance_angle": load.unbalance_angle,
    }
    values.update(dict(plant.drive))
    return values
