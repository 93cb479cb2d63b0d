"""Polynomial rest-to-rest laws ``q = L p(s)``, ``s = t / T`` (the paper's future work).

``v = L p'(s) / T``, ``a = L p''(s) / T^2``; the integrals are exact polynomial
integrals, ``int v^2 dt = kv L^2 / T`` and ``int a^2 dt = ka L^2 / T^3`` with
``kv = int_0^1 p'^2 ds`` and ``ka = int_0^1 p''^2 ds``:

- 3-4-5: ``p = 10 s^3 - 15 s^4 + 6 s^5``  (zero acceleration at both ends; kv = 10/7, ka = 120/7)
- 4-5-6-7: ``p = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7``  (zero jerk at both ends too)
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import NDArray

from .._types import FloatArray, Real
from .base import Kinematics, MotionLaw, Move, at_rest_outside, normalised_time

__all__ = ["Poly345", "Poly4567", "PolynomialLaw"]


def _integral_of_square(p: Polynomial) -> float:
    """``int_0^1 p(s)^2 ds``, exact up to rounding."""
    primitive = (p * p).integ()
    return float(primitive(1.0) - primitive(0.0))


def _unit_real(roots: NDArray[Any]) -> FloatArray:
    """Real roots inside (0, 1); the others replaced by 1/2 (a harmless, symmetric time)."""
    real = np.abs(np.imag(roots)) <= 1e-9 * np.maximum(1.0, np.abs(roots))
    values = np.real(roots)
    inside = real & (values > 0.0) & (values < 1.0)
    out: FloatArray = np.where(inside, values, 0.5)
    return out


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

    def critical_times(self, move: Move, inertia: Real, viscous: Real) -> list[Real]:
        """T times the real roots in (0, 1) of ``h(s) = p3(s) + (b T / J) p2(s)``.

        ``p2`` and ``p3`` are the shape's second and third derivatives, so ``h = 0`` is
        ``J j + b a = 0``.  ``h`` has the degree of ``p2``; its roots are the eigenvalues of
        its companion matrix, one small matrix per move (``numpy.linalg.eigvals`` over the
        stack).  With ``b = 0`` it is ``p3``, whose roots are the law's own.
        """
        duration = np.asarray(move.duration, dtype=float)
        scale = np.asarray(viscous, dtype=float) * duration / np.asarray(inertia, dtype=float)  # b T / J
        shape = np.broadcast(duration, scale).shape
        flat = np.broadcast_to(scale, shape).reshape(-1)
        jerk, accel = self.acceleration_shape.deriv().coef, self.acceleration_shape.coef
        degree = len(accel) - 1
        coefficients = np.zeros((flat.size, degree + 1))
        coefficients[:, : len(jerk)] = jerk
        coefficients += flat[:, None] * accel  # h, lowest order first
        roots = np.full((flat.size, degree), 0.5)
        with np.errstate(all="ignore"):  # out-of-range plants: no finite companion, no critical time
            last_column = -coefficients[:, :-1] / coefficients[:, -1:]
        viscous_rows = (flat > 0.0) & np.all(np.isfinite(last_column), axis=1)
        if np.any(viscous_rows):
            companion = np.zeros((int(np.sum(viscous_rows)), degree, degree))
            companion[:, 1:, :-1] = np.eye(degree - 1)
            companion[:, :, -1] = last_column[viscous_rows]
            roots[viscous_rows] = _unit_real(np.linalg.eigvals(companion))
        own = _unit_real(np.polynomial.polynomial.polyroots(jerk)[None, :])[0]
        roots[flat == 0.0, : own.size] = own
        times = roots.reshape(shape + (degree,)) * duration[..., None]
        return [times[..., k] for k in range(degree)]


class Poly345(PolynomialLaw):
    """3-4-5 polynomial: continuous acceleration, zero at both ends."""

    name = "poly345"
    coefficients = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)


class Poly4567(PolynomialLaw):
    """4-5-6-7 polynomial: continuous jerk, acceleration and jerk zero at both ends."""

    name = "poly4567"
    coefficients = (0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0)
