"""Energy coefficients b1..b6 and c1..c4 of a move (Eqs. 2-4 of the paper).

For a move along +q (or the return move, written in its own forward coordinate)::

    i(t) = b1 + b2 qd + b3 qdd                        (A)
    e(t) = b4 + b5 qd + b6 qdd                        (V)
    b1 = F_c Kr / Kt,  b2 = f_v Kr / Kt,  b3 = J_eq Kr / Kt
    b4 = R b1,         b5 = R b2 + Ke / Kr,  b6 = R b3

so that, for any rest-to-rest move (int qdd dt = 0, int qd qdd dt = 0)::

    E = int e i dt = c4 T + c3 L + c2 int qd^2 dt + c1 int qdd^2 dt
    c1 = b3 b6,  c2 = b2 b5,  c3 = b1 b5 + b2 b4,  c4 = b1 b4

``J_eq Kr = j_m / Kr + M Kr`` is the paper's inertia term.  Units: c1 in
J s^3 per (load unit)^2, c2 in J s per (load unit)^2, c3 in J per load unit,
c4 in W.
"""

from __future__ import annotations

from dataclasses import dataclass

from ._types import Real
from .plant import AxisModel

__all__ = ["CurrentVoltageCoefficients", "EnergyCoefficients", "move_coefficients", "round_trip"]


@dataclass(frozen=True)
class CurrentVoltageCoefficients:
    """b1..b6 of Eq. (3): current ``i = b1 + b2 v + b3 a`` (A), voltage ``e = b4 + b5 v + b6 a`` (V)."""

    b1: Real
    b2: Real
    b3: Real
    b4: Real
    b5: Real
    b6: Real

    def energy(self) -> EnergyCoefficients:
        """c1..c4 of Eq. (4): ``c1 = b3 b6, c2 = b2 b5, c3 = b1 b5 + b2 b4, c4 = b1 b4``."""
        return EnergyCoefficients(
            c1=self.b3 * self.b6,
            c2=self.b2 * self.b5,
            c3=self.b1 * self.b5 + self.b2 * self.b4,
            c4=self.b1 * self.b4,
        )


@dataclass(frozen=True)
class EnergyCoefficients:
    """``E = c4 T + c3 L + c2 int v^2 dt + c1 int a^2 dt`` (J); fields may be arrays."""

    c1: Real
    c2: Real
    c3: Real
    c4: Real

    def __add__(self, other: EnergyCoefficients) -> EnergyCoefficients:
        return EnergyCoefficients(
            self.c1 + other.c1, self.c2 + other.c2, self.c3 + other.c3, self.c4 + other.c4
        )


def current_voltage(axis: AxisModel, direction: int = 1) -> CurrentVoltageCoefficients:
    """b1..b6 (Eq. 3) of the forward (``direction=+1``) or return (``-1``) move."""
    kr, kt, r = axis.ratio, axis.torque_constant, axis.resistance
    b1 = axis.constant_force(direction) * kr / kt
    b2 = axis.viscous * kr / kt
    b3 = axis.equivalent_inertia * kr / kt
    return CurrentVoltageCoefficients(b1, b2, b3, r * b1, r * b2 + axis.back_emf_constant / kr, r * b3)


def move_coefficients(axis: AxisModel, direction: int = 1) -> EnergyCoefficients:
    """c1..c4 of one move: forward (``direction=+1``) or return (``-1``)."""
    return current_voltage(axis, direction).energy()


def round_trip(axis: AxisModel) -> EnergyCoefficients:
    """Coefficients of a round trip (forward + return move with the same timing).

    Friction and brake oppose both moves; gravity helps one and hinders the
    other, so c3 and c4 of the two directions differ and are summed.
    """
    return move_coefficients(axis, 1) + move_coefficients(axis, -1)
