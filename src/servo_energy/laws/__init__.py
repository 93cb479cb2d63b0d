"""Motion laws: trapezoidal and cycloidal (the paper), polynomials, and the energy optimum."""

from __future__ import annotations

import math

from .._types import Real
from ..coefficients import EnergyCoefficients
from ..errors import InputError
from ..names import PROFILES
from .base import Kinematics, MotionLaw, Move
from .optimal import OptimalLaw
from .polynomial import Poly345, Poly4567, PolynomialLaw
from .three_phase import Cycloidal, ThreePhaseLaw, Trapezoidal

__all__ = [
    "PROFILES",
    "Cycloidal",
    "Kinematics",
    "MotionLaw",
    "Move",
    "OptimalLaw",
    "Poly345",
    "Poly4567",
    "PolynomialLaw",
    "ThreePhaseLaw",
    "Trapezoidal",
    "get_law",
    "has_ramp_times",
]


_FIXED_LAWS: dict[str, MotionLaw] = {
    law.name: law for law in (Trapezoidal(), Cycloidal(), Poly345(), Poly4567())
}


def get_law(name: str, coefficients: EnergyCoefficients | None = None) -> MotionLaw:
    """The motion law called ``name``.

    ``optimal`` depends on the plant: it needs the energy ``coefficients``
    (``w = sqrt(c2 / c1)``); the other laws ignore them.
    """
    if name == "optimal":
        if coefficients is None:
            raise InputError("profile", name, "needs the plant's energy coefficients")
        return OptimalLaw(weight_ratio(coefficients))
    try:
        return _FIXED_LAWS[name]
    except KeyError:
        raise InputError("profile", name, f"unknown; choose one of {', '.join(PROFILES)}") from None


def has_ramp_times(name: str) -> bool:
    """Whether the law called ``name`` has acceleration/deceleration times t1, t3."""
    return name in _FIXED_LAWS and _FIXED_LAWS[name].has_ramp_times


def weight_ratio(coefficients: EnergyCoefficients) -> Real:
    """``w = sqrt(c2 / c1)`` (1/s): how much viscous loss outweighs inertial Joule loss."""
    ratio = coefficients.c2 / coefficients.c1
    return math.sqrt(ratio) if isinstance(ratio, float) else ratio**0.5
