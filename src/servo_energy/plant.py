"""Plant components of a 1-DOF servo axis and the load-side axis model they compose.

The components mirror the plant-record tables (``[motor]``, ``[transmission]``,
``[load]``, ``[friction]``, ``[brake]``).  All values are SI.  Friction, load
and brake are referred to the load side, as in Eq. (1) of the paper::

    tau_m = Kr * (J_eq * qdd + f_v * qd + F_c),     J_eq = j_m / Kr**2 + M

where ``q`` is the load coordinate (m for a belt, screw or rack, rad for a gear),
``Kr`` the transmission ratio (load unit per motor rad), ``M`` the load mass or
inertia and ``F_c`` the constant force/torque opposing motion (Coulomb friction,
brake) plus gravity along the axis.  A lossy transmission (efficiency ``eta``,
as Modelica's LossyGear) and a position-dependent gravity torque (an unbalanced
rotary load) generalise it; see :class:`AxisModel`.

Not modelled here: winding inductance, elasticity, backlash, stick-slip,
position-dependent friction (see the co-simulation plant for the electrical
dynamics).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._types import FloatArray, Real
from .names import LINEAR_KINDS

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

TransmissionKind = Literal["belt", "gear", "screw", "rack"]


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
    rated_torque : float | None  continuous (thermal) torque, N m: bounds the cycle's RMS torque
    inductance : float | None  winding inductance L, H (co-simulation only)
    """

    inertia: float
    torque_constant: float
    back_emf_constant: float
    resistance: float
    max_speed: float | None = None
    max_torque: float | None = None
    rated_torque: float | None = None
    inductance: float | None = None


@dataclass(frozen=True)
class Transmission:
    """Rigid belt, gear, screw or rack: ``q = ratio * theta_motor``; no backlash, no elasticity.

    Lossy as a LossyGear: the motor supplies ``1 / efficiency`` of the load-side need
    while it drives the load and receives ``efficiency`` of it while the load drives it.

    Parameters
    ----------
    kind : "belt" | "gear" | "screw" | "rack"   gear: q in rad; the others: q in m
    ratio : float       K_r, load unit per motor rad (screw: lead / 2 pi; rack: pinion radius)
    efficiency : float  eta in (0, 1]
    inertia : float     the transmission's own inertia (screw, pulleys, pinion), kg m^2 at the motor
    """

    kind: TransmissionKind
    ratio: float
    efficiency: float = 1.0
    inertia: float = 0.0


@dataclass(frozen=True)
class Load:
    """Rigid load on the transmission output.

    Parameters
    ----------
    mass_or_inertia : float  load mass, kg (linear) or load inertia, kg m^2 (gear)
    incline : float          linear axes: angle of +q above the horizontal, rad in [-pi/2, pi/2];
                             gravity resists the forward move with ``m g sin(incline)``
    unbalance : float        gear: m r of an off-centre mass, kg m
    unbalance_angle : float  gear: angle of that mass above the horizontal at q = 0, rad, positive
                             in the direction of +q; gravity resists +q with ``m r g cos(q + angle)``
    """

    mass_or_inertia: float
    incline: float = 0.0
    unbalance: float = 0.0
    unbalance_angle: float = 0.0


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

    drive: tuple[tuple[str, float], ...] = ()
    """``drive.*`` and ``dc_bus.*`` values of the record (SI), for the co-simulated drive and the bus."""

    @property
    def linear(self) -> bool:
        """True where the load coordinate is a length (belt, screw, rack)."""
        return self.transmission.kind in LINEAR_KINDS

    def axis(self) -> AxisModel:
        """The load-side axis model of this plant."""
        from .drive.drivetrain import axis_model  # the one mapping from values to the model
        from .drive.parameters import record_values

        return axis_model(self.transmission.kind, record_values(self))


@dataclass(frozen=True)
class AxisModel:
    """Flat load-side model of an axis; every field may be a numpy array (a sweep).

    The motor torque along the move (the issue's loss law)::

        F     = M qdd + f_v qd + F_c sign(qd) + G(q)            load side
        tau_m = j_m thdd + Kr F / eta   while F qd >= 0  (the motor drives the load)
        tau_m = j_m thdd + Kr F eta     while F qd <  0  (the load drives the motor)

    with ``G(q) = gravity_force + unbalance_torque cos(q + unbalance_angle)``.

    Parameters
    ----------
    ratio : Real              K_r, load unit per motor rad
    motor_inertia : Real      j_m, kg m^2 (rotor plus the transmission's own inertia)
    load_inertia : Real       M, kg (belt) or kg m^2 (gear)
    viscous : Real            f_v, N s/m or N m s/rad
    resisting_force : Real    Coulomb friction + brake, opposing motion, N or N m
    gravity_force : Real      gravity along +q, N (positive: resists the forward move)
    torque_constant : Real    K_t, N m/A
    back_emf_constant : Real  K_e, V s/rad
    resistance : Real         R, ohm
    max_speed : Real | None   motor speed limit, rad/s
    max_torque : Real | None  motor torque limit, N m
    efficiency : Real         transmission efficiency eta in (0, 1]
    unbalance_torque : Real   m r g of an unbalanced rotary load, N m (0: none)
    unbalance_angle : Real    its angle above the horizontal at q = 0, rad
    rated_torque : Real | None  continuous motor torque, N m: bounds the cycle's RMS torque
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
    efficiency: Real = 1.0
    unbalance_torque: Real = 0.0
    unbalance_angle: Real = 0.0
    rated_torque: Real | None = None

    @property
    def unbalanced(self) -> bool:
        """True where gravity depends on position (an unbalanced rotary load, ``U != 0``)."""
        return not bool(np.all(np.asarray(self.unbalance_torque) == 0.0))

    @property
    def lossless(self) -> bool:
        """True where the paper's polynomial closed form is exact: ``eta = 1`` and no unbalance."""
        return bool(np.all(np.asarray(self.efficiency) == 1.0)) and not self.unbalanced

    def gravity(self, q: Real) -> Real:
        """``G(q) = m g sin(incline) + m r g cos(q + angle)``: gravity resisting +q at ``q``, N or N m."""
        angle: FloatArray = np.asarray(q, dtype=float) + self.unbalance_angle
        if not self.unbalanced:
            return self.gravity_force + 0.0 * angle
        return self.gravity_force + self.unbalance_torque * np.cos(angle)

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
        """True when a speed, torque or rated (RMS) torque limit is given."""
        return self.max_speed is not None or self.max_torque is not None or self.rated_torque is not None
