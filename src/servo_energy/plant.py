"""Plant components of a 1-DOF servo axis and the load-side axis model they compose.

The components mirror the plant-record tables (``[motor]``, ``[transmission]``,
``[load]``, ``[friction]``, ``[brake]``).  All values are SI.  Friction, load
and brake are referred to the load side, as in Eq. (1) of the paper::

    tau_m = Kr * (J_eq * qdd + f_v * qd + F_c),     J_eq = j_m / Kr**2 + M

where ``q`` is the load coordinate (m for a belt, rad for a gear), ``Kr`` the
transmission ratio (load unit per motor rad), ``M`` the load mass or inertia
and ``F_c`` the constant force/torque opposing motion (Coulomb friction,
brake) plus gravity along the axis.

Not modelled here: winding inductance, elasticity, backlash, stick-slip,
position-dependent friction (see the co-simulation plant for the electrical
dynamics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ._types import Real

__all__ = [
    "GRAVITY",
    "AxisModel",
    "Brake",
    "Friction",
    "Load",
    "Motor",
    "Plant",
    "Transmission",
]

GRAVITY = 9.80665
"""Standard gravity, m/s^2."""

TransmissionKind = Literal["belt", "gear"]


@dataclass(frozen=True)
class Motor:
    """DC-equivalent permanent-magnet motor.

    Equations: ``tau = Kt * i``, ``e = R * i + Ke * omega`` (inductance neglected).

    Parameters
    ----------
    inertia : float            rotor inertia j_m, kg m^2
    torque_constant : float    K_t, N m/A
    back_emf_constant : float  K_e, V s/rad
    resistance : float         winding resistance R, ohm
    max_speed : float | None   rated maximum speed, rad/s
    max_torque : float | None  peak torque, N m
    """

    inertia: float
    torque_constant: float
    back_emf_constant: float
    resistance: float
    max_speed: float | None = None
    max_torque: float | None = None


@dataclass(frozen=True)
class Transmission:
    """Ideal belt or gear: ``q = ratio * theta_motor``; no backlash, no elasticity.

    Parameters
    ----------
    kind : "belt" | "gear"   belt: q in m, ratio in m/rad; gear: q in rad, ratio in rad/rad
    ratio : float            K_r, load unit per motor rad
    """

    kind: TransmissionKind
    ratio: float


@dataclass(frozen=True)
class Load:
    """Rigid load on the transmission output.

    Parameters
    ----------
    mass_or_inertia : float  load mass, kg (belt) or load inertia, kg m^2 (gear)
    incline : float          axis inclination, rad (belt only); gravity adds m g sin(incline)
    """

    mass_or_inertia: float
    incline: float = 0.0


@dataclass(frozen=True)
class Friction:
    """Coulomb plus viscous friction at the load: ``F = f_s sign(qd) + f_v qd``.

    Parameters
    ----------
    coulomb : float  f_s, N (belt) or N m (gear)
    viscous : float  f_v, N s/m (belt) or N m s/rad (gear)
    """

    coulomb: float
    viscous: float


@dataclass(frozen=True)
class Brake:
    """Constant torque/force opposing motion, as the bench's load motor applies.

    Parameters
    ----------
    torque : float  N m (gear) or N (belt), load side
    """

    torque: float = 0.0


@dataclass(frozen=True)
class Plant:
    """A plant record: one real machine, with where its numbers come from."""

    name: str
    source: str
    motor: Motor
    transmission: Transmission
    load: Load
    friction: Friction
    brake: Brake

    @property
    def gravity_force(self) -> float:
        """Gravity along the axis, ``m g sin(incline)`` (N; zero for a gear)."""
        if self.transmission.kind != "belt":
            return 0.0
        return self.load.mass_or_inertia * GRAVITY * math.sin(self.load.incline)

    def axis(self) -> AxisModel:
        """The load-side axis model of this plant."""
        motor = self.motor
        return AxisModel(
            ratio=self.transmission.ratio,
            motor_inertia=motor.inertia,
            load_inertia=self.load.mass_or_inertia,
            viscous=self.friction.viscous,
            resisting_force=self.friction.coulomb + self.brake.torque,
            gravity_force=self.gravity_force,
            torque_constant=motor.torque_constant,
            back_emf_constant=motor.back_emf_constant,
            resistance=motor.resistance,
            max_speed=motor.max_speed,
            max_torque=motor.max_torque,
        )


@dataclass(frozen=True)
class AxisModel:
    """Flat load-side model of an axis; every field may be a numpy array (a sweep).

    Parameters
    ----------
    ratio : Real              K_r, load unit per motor rad
    motor_inertia : Real      j_m, kg m^2
    load_inertia : Real       M, kg (belt) or kg m^2 (gear)
    viscous : Real            f_v, N s/m or N m s/rad
    resisting_force : Real    Coulomb friction + brake, opposing motion, N or N m
    gravity_force : Real      gravity along +q, N (positive: resists the forward move)
    torque_constant : Real    K_t, N m/A
    back_emf_constant : Real  K_e, V s/rad
    resistance : Real         R, ohm
    max_speed : Real | None   motor speed limit, rad/s
    max_torque : Real | None  motor torque limit, N m
    """

    ratio: Real
    motor_inertia: Real
    load_inertia: Real
    viscous: Real
    resisting_force: Real
    gravity_force: Real
    torque_constant: Real
    back_emf_constant: Real
    resistance: Real
    max_speed: Real | None = None
    max_torque: Real | None = None

    @property
    def equivalent_inertia(self) -> Real:
        """Load-side equivalent inertia ``J_eq = j_m / Kr^2 + M`` (kg or kg m^2)."""
        return self.motor_inertia / self.ratio**2 + self.load_inertia

    def constant_force(self, direction: int) -> Real:
        """Constant load-side force along the motion: ``F_c = f_s + brake + dir * m g sin``.

        ``direction`` is +1 for the forward move (q increasing), -1 for the return
        move; friction and brake oppose both, gravity keeps its sign.
        """
        return self.resisting_force + direction * self.gravity_force

    @property
    def has_limits(self) -> bool:
        """True when a speed or torque limit is given."""
        return self.max_speed is not None or self.max_torque is not None
