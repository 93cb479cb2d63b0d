"""The co-simulation plant: small Modelica-style components composed into a drivetrain.

``components`` holds the parts (winding, rotor, friction, brake motor, inverter,
DC bus, cascaded drive), each with SI parameters and its equations in its
docstring; ``drivetrain`` connects them and integrates the whole with the
implicit midpoint rule, so that every energy term closes exactly per sub-step.
"""

from .components import BrakeMotor, CascadeDrive, DcBus, Inverter, LoadFriction, MotorWinding
from .drivetrain import Drivetrain, DrivetrainParameters, EnergyAccount

__all__ = [
    "BrakeMotor",
    "CascadeDrive",
    "DcBus",
    "Drivetrain",
    "DrivetrainParameters",
    "EnergyAccount",
    "Inverter",
    "LoadFriction",
    "MotorWinding",
]
