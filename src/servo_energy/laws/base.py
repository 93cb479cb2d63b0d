"""The motion-law interface and the planned move it produces.

A law is planned like a ruckig trajectory: ``law.plan(distance, duration, t1, t3)``
validates the input (saying why it is refused) and returns a :class:`Move` with
``.duration`` and ``.at_time(t)``.  Every field may be a numpy array: one call
then plans a whole sweep, and ``at_time`` broadcasts ``t`` against it.

Every law is rest-to-rest: ``q(0) = 0``, ``q(T) = L``, ``v(0) = v(T) = 0``;
before 0 the axis rests at 0, after ``T`` at ``L``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._types import BoolArray, FloatArray, Real
from ..errors import InputError, ProfileError

__all__ = ["Kinematics", "MotionLaw", "Move"]


@dataclass(frozen=True)
class Kinematics:
    """Position q (m or rad), velocity v (per s) and acceleration a (per s^2)."""

    q: FloatArray
    v: FloatArray
    a: FloatArray


@dataclass(frozen=True)
class Move:
    """A planned rest-to-rest move.

    Parameters
    ----------
    law : MotionLaw   the motion law
    distance : Real   L, m or rad (> 0)
    duration : Real   T, s (> 0)
    t1 : Real | None  acceleration time, s (ramp laws only)
    t3 : Real | None  deceleration time, s (ramp laws only)
    """

    law: MotionLaw
    distance: Real
    duration: Real
    t1: Real | None = None
    t3: Real | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        """Broadcast shape of the move's fields: ``()`` for one move, else the sweep's."""
        fields = [self.distance, self.duration] + [f for f in (self.t1, self.t3) if f is not None]
        return np.broadcast(*(np.asarray(f) for f in fields)).shape

    def at_time(self, t: Real) -> Kinematics:
        """q, v, a at time ``t`` (s), broadcast against the move's fields."""
        return self.law.kinematics(self, np.asarray(t, dtype=float))

    @property
    def int_v2(self) -> Real:
        """Closed-form ``int_0^T v(t)^2 dt`` (load unit^2 / s)."""
        return self.law.integrals(self)[0]

    @property
    def int_a2(self) -> Real:
        """Closed-form ``int_0^T a(t)^2 dt`` (load unit^2 / s^3)."""
        return self.law.integrals(self)[1]

    def breakpoints(self) -> list[Real]:
        """Times (s) where the law changes phase, endpoints included."""
        return self.law.breakpoints(self)


def _check_positive(name: str, value: Real, unit: str) -> None:
    if isinstance(value, float | int):  # one move: plain floats, no numpy overhead
        if not (math.isfinite(value) and value > 0.0):
            raise InputError(name, float(value), f"must be a finite number > 0 {unit}")
        return
    values = np.asarray(value, dtype=float)
    bad = ~(np.isfinite(values) & (values > 0.0))
    if np.any(bad):
        raise InputError(name, _first(values, bad), f"must be a finite number > 0 {unit}")


def _first(values: FloatArray, bad: BoolArray) -> float:
    return float(values[bad].flat[0]) if values.ndim else float(values)


class MotionLaw(ABC):
    """A rest-to-rest motion law; subclasses implement the kinematics and integrals."""

    name: ClassVar[str]
    has_ramp_times: ClassVar[bool] = False

    def plan(self, distance: Real, duration: Real, t1: Real | None = None, t3: Real | None = None) -> Move:
        """Validate the input and return the :class:`Move`.

        Raises
        ------
        InputError
            ``distance`` or ``duration`` not > 0, ramp times not > 0 or ``t1 + t3 > T``.
        ProfileError
            A ramp time given to a law without one, or missing for a law with one.
        """
        _check_positive("distance", distance, "(m or rad)")
        _check_positive("T", duration, "s")
        if not self.has_ramp_times:
            for field, value in (("t1", t1), ("t3", t3)):
                if value is not None:
                    raise ProfileError(
                        field, value, f"profile '{self.name}' has no ramp time; its shape is fixed"
                    )
            return Move(self, distance, duration)
        if t1 is None:
            raise ProfileError("t1", None, f"profile '{self.name}' needs an acceleration time")
        t3 = t1 if t3 is None else t3
        _check_positive("t1", t1, "s")
        _check_positive("t3", t3, "s")
        if isinstance(t1, float | int) and isinstance(t3, float | int) and isinstance(duration, float | int):
            if t1 + t3 - duration > 1e-12 * duration:
                raise InputError("t1 + t3", float(t1 + t3), "must not exceed T")
            return Move(self, distance, duration, t1, t3)
        excess = np.asarray(t1, dtype=float) + np.asarray(t3, dtype=float) - np.asarray(duration)
        bad = excess > 1e-12 * np.asarray(duration)
        if np.any(bad):
            total = np.broadcast_to(np.asarray(t1) + np.asarray(t3), bad.shape)
            raise InputError("t1 + t3", _first(total, bad), "must not exceed T")
        return Move(self, distance, duration, t1, t3)

    @abstractmethod
    def kinematics(self, move: Move, t: FloatArray) -> Kinematics:
        """q, v, a of ``move`` at times ``t``."""

    @abstractmethod
    def integrals(self, move: Move) -> tuple[Real, Real]:
        """Closed-form ``(int v^2 dt, int a^2 dt)`` over the move."""

    def part(self, shape: tuple[int, ...], part: slice) -> MotionLaw:
        """This law for the flattened ``part`` of a sweep of ``shape`` (laws with plant data slice it)."""
        del shape, part
        return self

    def breakpoints(self, move: Move) -> list[Real]:
        """Phase boundaries of ``move`` (s); by default only its ends."""
        return [0.0 * np.asarray(move.duration), move.duration]

    def quadrature_cuts(self, move: Move) -> list[Real]:
        """Times (s) that cut the phases into intervals on which the law's kinematics are smooth
        enough for 8-point Gauss-Legendre quadrature to be exact to rounding (none: polynomials, sines)."""
        del move
        return []

    @abstractmethod
    def critical_times(self, move: Move, inertia: Real, viscous: Real) -> list[Real]:
        """Times (s) inside the phases where ``g = J a + b v`` is stationary: ``J j + b a = 0``.

        With the phase boundaries they hold every extremum of the load torque
        ``J a + b v + F`` (``J`` = ``inertia``, ``b`` = ``viscous``), so peaks are exact
        without sampling.  Where a phase has no such point the entry is a harmless time
        inside the move.
        """


def normalised_time(move: Move, t: FloatArray) -> FloatArray:
    """``s = clip(t / T, 0, 1)``: the law's normalised time."""
    s: FloatArray = np.clip(t / np.asarray(move.duration), 0.0, 1.0)
    return s


def at_rest_outside(move: Move, t: FloatArray, kin: Kinematics) -> Kinematics:
    """Hold ``q`` at 0 before the move and at ``L`` after it, with ``v = a = 0``."""
    moving = (t >= 0.0) & (t <= move.duration)
    distance = np.asarray(move.distance, dtype=float)
    rest_q = np.where(t > move.duration, distance, 0.0)
    return Kinematics(
        q=np.where(moving, kin.q, rest_q),
        v=np.where(moving, kin.v, 0.0),
        a=np.where(moving, kin.a, 0.0),
    )
