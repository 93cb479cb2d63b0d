"""Polynomial rest-to-rest laws ``q = L p(s)``, ``s = t / T`` (the paper's future work).

``v = L p'(s) / T``, ``a = L p''(s) / T^2``; the integrals are exact polynomial
integrals, ``int v^2 dt = kv L^2 / T`` and ``int a^2 dt = ka L^2 / T^3`` with
``kv = int_0^1 p'^2 ds`` and ``ka = int_0^1 p''^2 ds``:

- 3-4-5: ``p = 10 s^3 - 15 s^4 + 6 s^5``  (zero acceleration at both ends; kv = 10/7, ka = 120/7)
- 4-5-6-7: ``p = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7``  (zero jerk at both ends too)
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.polynomial import Polynomial

from .._types import FloatArray, Real
from .base import Kinematics, MotionLaw, Move, at_rest_outside, normalised_time

__all__ = ["Poly345", "Poly4567", "PolynomialLaw"]


def _integral_of_square(p: Polynomial) -> float:
    """``int_0^1 p(s)^2 ds``, exact up to rounding."""
    primitive = (p * p).integ()
    return float(primitive(1.0) - primitive(0.0))


class PolynomialLaw(MotionLaw):
    """``q = L p(s)`` with ``p(0) = 0``, ``p(1) = 1``, ``p'(0) = p'(1) = 0``."""

    coefficients: ClassVar[tuple[float, ...]]

    def __init__(self) -> None:
        self.position_shape = Polynomial(self.coefficients)
        self.velocity_shape = self.position_shape.deriv()
        self.acceleration_shape = self.velocity_shape.deriv()
        self.kv = _integral_of_square(self.velocity_shape)
        self.ka = _integral_of_square(self.acceleration_shape)

    def kinematics(self, move: Move, t: FloatArray) -> Kinematics:
        s = normalised_time(move, t)
        distance, duration = np.asarray(move.distance), np.asarray(move.duration)
        return at_rest_outside(
            move,
            t,
            Kinematics(
                q=distance * self.position_shape(s),
                v=distance * self.velocity_shape(s) / duration,
                a=distance * self.acceleration_shape(s) / duration**2,
            ),
        )

    def integrals(self, move: Move) -> tuple[Real, Real]:
        return (
            self.kv * move.distance**2 / move.duration,
            self.ka * move.distance**2 / move.duration**3,
        )

    def shape_integrals(self, rho1: Real = 0.0, rho3: Real = 0.0) -> tuple[Real, Real]:
        """``(kv, ka)``: the normalised integrals, independent of any ramp time."""
        return self.kv, self.ka


class Poly345(PolynomialLaw):
    """3-4-5 polynomial: continuous acceleration, zero at both ends."""

    name = "poly345"
    coefficients = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)


class Poly4567(PolynomialLaw):
    """4-5-6-7 polynomial: continuous jerk, acceleration and jerk zero at both ends."""

    name = "poly4567"
    coefficients = (0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0)
