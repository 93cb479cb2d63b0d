"""Three-phase laws: accelerate in t1, cruise at v0, decelerate in t3.

The ramp is a normalised shape ``g(u)``, ``u`` in [0, 1], rising from 0 to 1;
with ``v0 = 2 L / (2 T - t1 - t3)`` (which makes ``q(T) = L``)::

    accel  (0 <= t <= t1):   v = v0 g(t/t1),      a = v0 g'(t/t1) / t1,     q = v0 t1 G(t/t1)
    cruise (t1 < t <= T-t3): v = v0,              a = 0,                    q = v0 (t - t1/2)
    decel  (u = (t-T+t3)/t3): v = v0 g(1-u),      a = -v0 g'(1-u) / t3,
                              q = v0 (T - t3 - t1/2) + v0 t3 (1/2 - G(1-u))

with ``G(u) = int_0^u g``, ``G(1) = 1/2``.  Closed-form integrals, with
``gamma = int_0^1 g^2 du`` and ``lam = int_0^1 g'^2 du``::

    int v^2 dt = v0^2 (T - kappa (t1 + t3)),   kappa = 1 - gamma
    int a^2 dt = v0^2 lam (1/t1 + 1/t3)

Trapezoidal (``g = u``: kappa = 2/3, lam = 1) gives Eq. (7); cycloidal
(``g = (1 - cos(pi u))/2``: kappa = 5/8, lam = pi^2/8) gives Eq. (8) with its
erratum (the t3 term is ``c1 pi^2 / (2 t3)``).  The decel branch of q is
derived from v (Eq. (5)'s printed branch is wrong).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import ClassVar

import numpy as np

from .._types import FloatArray, Real
from .base import Kinematics, MotionLaw, Move, at_rest_outside

__all__ = ["Cycloidal", "ThreePhaseLaw", "Trapezoidal"]


class ThreePhaseLaw(MotionLaw):
    """A law with acceleration time t1, cruise, deceleration time t3."""

    has_ramp_times = True
    kappa: ClassVar[float]
    lam: ClassVar[float]

    @abstractmethod
    def ramp(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(G(u), g(u), g'(u))`` of the normalised ramp, u in [0, 1]."""

    @staticmethod
    def cruise_speed(move: Move) -> Real:
        """``v0 = 2 L / (2 T - t1 - t3)``, load unit per s."""
        assert move.t1 is not None and move.t3 is not None
        return 2.0 * move.distance / (2.0 * move.duration - move.t1 - move.t3)

    def kinematics(self, move: Move, t: FloatArray) -> Kinematics:
        assert move.t1 is not None and move.t3 is not None
        t1, t3, duration = np.asarray(move.t1), np.asarray(move.t3), np.asarray(move.duration)
        v0 = self.cruise_speed(move)
        tc = np.clip(t, 0.0, duration)
        decel_start = duration - t3
        accel, decel = tc <= t1, tc > decel_start
        # one ramp evaluation, (G, g, g') at u: u runs up the acceleration and down the deceleration
        u = np.where(accel, tc / t1, np.where(decel, 1.0 - (tc - decel_start) / t3, 1.0))
        covered, speed, slope = self.ramp(np.clip(u, 0.0, 1.0))
        q = np.where(
            accel,
            v0 * t1 * covered,
            np.where(
                decel,
                v0 * (decel_start - t1 / 2.0) + v0 * t3 * (0.5 - covered),
                v0 * (tc - t1 / 2.0),
            ),
        )
        v = v0 * np.where(accel | decel, speed, 1.0)
        a = v0 * np.where(accel, slope / t1, np.where(decel, -slope / t3, 0.0))
        return at_rest_outside(move, t, Kinematics(q, v, a))

    def integrals(self, move: Move) -> tuple[Real, Real]:
        assert move.t1 is not None and move.t3 is not None
        v0 = self.cruise_speed(move)
        int_v2 = v0**2 * (move.duration - self.kappa * (move.t1 + move.t3))
        int_a2 = v0**2 * self.lam * (1.0 / move.t1 + 1.0 / move.t3)
        return int_v2, int_a2

    def breakpoints(self, move: Move) -> list[Real]:
        assert move.t1 is not None and move.t3 is not None
        return [0.0 * np.asarray(move.duration), move.t1, move.duration - move.t3, move.duration]

    def critical_times(self, move: Move, inertia: Real, viscous: Real) -> list[Real]:
        """None inside a trapezoid's phases: ``a`` is constant and ``v`` linear there."""
        return []

    def shape_integrals(self, rho1: Real, rho3: Real) -> tuple[Real, Real]:
        """Normalised integrals ``(Iv, Ia)``: ``int v^2 = L^2/T Iv``, ``int a^2 = L^2/T^3 Ia``.

        ``rho1 = t1/T``, ``rho3 = t3/T``::

            Iv = 4 (1 - kappa (rho1 + rho3)) / (2 - rho1 - rho3)^2
            Ia = 4 lam (1/rho1 + 1/rho3) / (2 - rho1 - rho3)^2
        """
        span = (2.0 - rho1 - rho3) ** 2
        return (
            4.0 * (1.0 - self.kappa * (rho1 + rho3)) / span,
            4.0 * self.lam * (1.0 / rho1 + 1.0 / rho3) / span,
        )

    def symmetric_shape_slopes(self, rho: Real) -> tuple[Real, Real]:
        """``(dIv/drho, dIa/drho)`` along ``rho1 = rho3 = rho``::

        Iv = (1 - 2 kappa rho) / (1 - rho)^2        -> 2 (1 - kappa - kappa rho) / (1 - rho)^3
        Ia = 2 lam / (rho (1 - rho)^2)              -> 2 lam (3 rho - 1) / (rho^2 (1 - rho)^3)
        """
        cube = (1.0 - rho) ** 3
        return (
            2.0 * (1.0 - self.kappa - self.kappa * rho) / cube,
            2.0 * self.lam * (3.0 * rho - 1.0) / (rho**2 * cube),
        )


class Trapezoidal(ThreePhaseLaw):
    """Trapezoidal speed: constant acceleration ``v0/t1``, deceleration ``v0/t3`` (Eq. 5)."""

    name = "trapezoidal"
    kappa = 2.0 / 3.0
    lam = 1.0

    def ramp(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return 0.5 * u**2, u, np.ones_like(u)


class Cycloidal(ThreePhaseLaw):
    """Cycloidal ramps: ``v = v0 (1 - cos(pi t/t1)) / 2`` (Eq. 6), continuous acceleration."""

    name = "cycloidal"
    kappa = 5.0 / 8.0
    lam = math.pi**2 / 8.0

    def ramp(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        phase = math.pi * u
        sine = np.sin(phase)
        return 0.5 * (u - sine / math.pi), 0.5 * (1.0 - np.cos(phase)), 0.5 * math.pi * sine

    def critical_times(self, move: Move, inertia: Real, viscous: Real) -> list[Real]:
        """One per ramp, in closed form.

        Accelerating, ``a = v0 (pi / 2 t1) sin(pi u)`` and ``j = v0 (pi^2 / 2 t1^2) cos(pi u)``:
        ``J j + b a = 0`` at ``tan(pi u) = -J pi / (b t1)``, i.e. ``pi u = pi - atan2(J pi, b t1)``.
        Decelerating (``u = 1 - (t - T + t3) / t3``): ``tan(pi u) = J pi / (b t3)``.
        """
        assert move.t1 is not None and move.t3 is not None
        t1, t3, duration = np.asarray(move.t1), np.asarray(move.t3), np.asarray(move.duration)
        j_pi = math.pi * np.asarray(inertia)
        up = t1 * (1.0 - np.arctan2(j_pi, viscous * t1) / math.pi)
        down = duration - t3 * np.arctan2(j_pi, viscous * t3) / math.pi
        return [up, down]
