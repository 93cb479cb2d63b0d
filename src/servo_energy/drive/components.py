"""Components of the servo drivetrain, referred to the motor shaft (rad, rad/s, N m).

Sign convention (as Modelica's flanges and pins): a power is positive when it
flows *into* the component named by the variable; every lossy part reports its
loss power.  Each component is a frozen dataclass of SI parameters, validated
on construction; the drivetrain holds the state and integrates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError

__all__ = [
    "BrakeMotor",
    "CascadeDrive",
    "DcBus",
    "Inverter",
    "LoadFriction",
    "LossyTransmission",
    "MotorWinding",
]


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise InputError(name, value, "must be a finite number > 0")


def _non_negative(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0.0):
        raise InputError(name, value, "must be a finite number >= 0")


@dataclass(frozen=True)
class MotorWinding:
    """DC-equivalent PM motor winding and torque production.

    ``u = R i + L di/dt + Ke w``,  ``tau = Kt i``.  Loss power ``R i^2``; stored
    magnetic energy ``L i^2 / 2``.  When ``Kt != Ke`` (the paper's three-phase
    DC equivalents, e.g. 1.15 vs 0.726) the electrical power ``Ke w i`` and the
    mechanical power ``Kt w i`` differ; the drivetrain reports the difference as
    ``conversion`` so that balances stay exact.  Not modelled: saturation,
    cogging, iron loss, temperature.

    Parameters
    ----------
    resistance : float         R, ohm
    inductance : float         L, H
    torque_constant : float    Kt, N m/A
    back_emf_constant : float  Ke, V s/rad
    """

    resistance: float
    inductance: float
    torque_constant: float
    back_emf_constant: float

    def __post_init__(self) -> None:
        _positive("motor.resistance", self.resistance)
        _positive("motor.inductance", self.inductance)
        _positive("motor.torque_constant", self.torque_constant)
        _positive("motor.back_emf_constant", self.back_emf_constant)


@dataclass(frozen=True)
class LoadFriction:
    """Constant and viscous resistance at the motor shaft, with sticking.

    Moving: ``tau_f = tau_c sign(w) + b w``.  At rest the shaft sticks while the
    net driving torque stays within ``tau_c``.  ``tau_c`` collects Coulomb
    friction and the brake, split by ``brake_share``.

    Parameters
    ----------
    coulomb : float      Kr f_s, N m (motor side)
    brake : float        Kr T_l, N m (motor side): the brake motor's torque limit
    viscous : float      Kr^2 f_v, N m s/rad
    """

    coulomb: float
    brake: float
    viscous: float

    def __post_init__(self) -> None:
        _non_negative("friction.coulomb", self.coulomb)
        _non_negative("brake.torque", self.brake)
        _non_negative("friction.viscous", self.viscous)

    @property
    def breakaway(self) -> float:
        """Largest constant resisting torque, N m: Coulomb friction plus brake."""
        return self.coulomb + self.brake

    @property
    def brake_share(self) -> float:
        """Fraction of the constant resisting torque that is the brake's."""
        total = self.breakaway
        return self.brake / total if total > 0.0 else 0.0


@dataclass(frozen=True)
class LossyTransmission:
    """Rigid transmission with an efficiency (as Modelica's LossyGear) and the load's gravity.

    With ``tau_L`` the load's torque need referred to the motor shaft (lossless), the
    motor side supplies ``g tau_L``: ``g = 1 / eta`` while ``tau_L w >= 0`` (the motor drives
    the load), ``g = eta`` while ``tau_L w < 0`` (the load drives the motor).  Loss power
    ``(g - 1) tau_L w >= 0``.  Gravity resisting +q at ``q = Kr theta``::

        tau_g(theta) = Kr (G + U cos(q + phi)),   the gradient of the potential P(q) = G q + U sin(q + phi)

    and over a sub-step the discrete gradient ``(P(q1) - P(q0)) / (theta1 - theta0)``
    ``= Kr (G + U cos(q_mid + phi) sinc(dq / 2))``, so the work it takes is exactly the change in
    potential energy.  Not modelled: backlash, elasticity, load-dependent efficiency.

    Parameters
    ----------
    ratio : float            Kr, load unit per motor rad
    efficiency : float       eta in (0, 1]
    gravity : float          G = m g sin(incline), N (linear axes; 0 for a gear)
    unbalance : float        U = m r g, N m (a gear's unbalanced load; 0 for linear axes)
    unbalance_angle : float  phi, rad
    """

    ratio: float
    efficiency: float
    gravity: float
    unbalance: float
    unbalance_angle: float

    def __post_init__(self) -> None:
        if not (0.0 < self.efficiency <= 1.0):
            raise InputError("transmission.efficiency", self.efficiency, "must be in (0, 1]")

    def factor(self, load_torque: float, speed: float) -> float:
        """``g``: ``1 / eta`` where ``load_torque * speed >= 0``, else ``eta``."""
        return 1.0 / self.efficiency if load_torque * speed >= 0.0 else self.efficiency

    def gravity_torque(self, angle0: float, angle1: float) -> float:
        """Mean gravity torque over a motion from ``angle0`` to ``angle1`` (motor rad), N m (motor side)."""
        kr = self.ratio
        if self.unbalance == 0.0:
            return kr * self.gravity
        half = 0.5 * kr * (angle1 - angle0)
        sinc = math.sin(half) / half if half != 0.0 else 1.0
        return kr * (
            self.gravity
            + self.unbalance * math.cos(0.5 * kr * (angle0 + angle1) + self.unbalance_angle) * sinc
        )


@dataclass(frozen=True)
class BrakeMotor:
    """The bench's load motor: held at zero speed with a torque limit, so it resists
    motion with that torque and generates.  Electrically: ``i_b = tau_b / Kt_b``,
    generated power to its inverter ``P_gen = tau_b w_b - R_b i_b^2`` (negative
    when it only holds).  Not modelled: its own inductance and control dynamics.

    Parameters
    ----------
    torque_constant : float  Kt_b, N m/A
    resistance : float       R_b, ohm
    ratio : float            brake shaft speed per motor shaft speed (the load side: Kr)
    """

    torque_constant: float
    resistance: float
    ratio: float

    def __post_init__(self) -> None:
        _positive("brake.torque_constant", self.torque_constant)
        _positive("brake.resistance", self.resistance)
        _positive("transmission.ratio", self.ratio)

    def current(self, motor_side_torque: float) -> float:
        """``i_b = (tau / Kr) / Kt_b``: its torque at its own shaft over Kt, A."""
        return motor_side_torque / self.ratio / self.torque_constant


@dataclass(frozen=True)
class Inverter:
    """Inverter between the DC bus and a motor, efficiency ``eta`` both ways.

    Motoring ``P_dc = P_ac / eta``; generating ``P_dc = P_ac eta`` (``P_ac < 0``).
    Loss ``P_dc - P_ac``.

    Parameters
    ----------
    efficiency : float  eta, in (0, 1]
    """

    efficiency: float

    def __post_init__(self) -> None:
        if not (0.0 < self.efficiency <= 1.0):
            raise InputError("drive.inverter_efficiency", self.efficiency, "must be in (0, 1]")

    def dc_power(self, ac_power: float) -> float:
        """Power drawn from the bus for ``ac_power`` delivered to the motor, W."""
        return ac_power / self.efficiency if ac_power >= 0.0 else ac_power * self.efficiency


@dataclass(frozen=True)
class DcBus:
    """Shared DC bus: capacitor, diode rectifier from the grid, PWM brake chopper.

    ``C dV/dt = i_rect - P_load / V - d V / R_ch``;  ``i_rect = max(0, (V_s - V) / R_s)``
    (the diode only draws from the grid); the chopper's duty ``d`` in [0, 1] is just enough
    to hold ``V <= chopper_on`` (as a PWM brake chopper does), so the capacitor stores
    ``C (V_on^2 - V_s^2) / 2`` of regenerated energy before the chopper burns the rest.
    Losses: ``R_s i_rect^2``, ``d V^2 / R_ch``.  Not modelled: line harmonics, ripple.

    Parameters
    ----------
    capacitance : float          C, F
    supply_voltage : float       V_s, rectified grid voltage, V
    supply_resistance : float    R_s, grid + diode resistance, ohm
    chopper_on : float           V_on, the voltage the chopper holds the bus below, V
    chopper_resistance : float   R_ch, ohm: the chopper burns at most V^2 / R_ch
    """

    capacitance: float
    supply_voltage: float
    supply_resistance: float
    chopper_on: float
    chopper_resistance: float

    def __post_init__(self) -> None:
        for name in ("capacitance", "supply_voltage", "supply_resistance", "chopper_resistance"):
            _positive(f"dc_bus.{name}", getattr(self, name))
        if not (self.supply_voltage < self.chopper_on):
            raise InputError("dc_bus.chopper_on", self.chopper_on, "must be above dc_bus.supply_voltage")

    @property
    def storable_energy(self) -> float:
        """``C (V_on^2 - V_s^2) / 2``: regenerated energy the capacitor holds before the chopper, J."""
        return 0.5 * self.capacitance * (self.chopper_on**2 - self.supply_voltage**2)

    def capacitance_storing(self, energy: float) -> float:
        """``C = 2 E / (V_on^2 - V_s^2)``: the capacitance, F, whose :attr:`storable_energy` is
        ``energy`` J on this bus's voltages."""
        return 2.0 * energy / (self.chopper_on**2 - self.supply_voltage**2)

    def rectifier_current(self, voltage: float) -> float:
        """``i_rect = max(0, (V_s - V) / R_s)``, A."""
        return max(0.0, (self.supply_voltage - voltage) / self.supply_resistance)

    def step(self, h: float, load: float, v0: float) -> tuple[float, float, float, float]:
        """Advance the bus ``h`` s from ``v0`` with the inverters drawing ``load`` W; return
        ``(V1, V_mid, grid power, chopper power)``, V and W.

        The chopper first stays open; if the bus would rise above ``V_on`` its duty holds
        ``V1 = V_on``, up to full conduction (then the bus rises with the chopper closed)."""
        v1 = self._voltage(h, load, v0, 0.0)
        g_chop = 0.0
        if v1 > self.chopper_on:
            v1 = self.chopper_on
            vm = 0.5 * (v0 + v1)
            g_chop = (self.rectifier_current(vm) - load / vm - self.capacitance / h * (v1 - v0)) / vm
            if g_chop > 1.0 / self.chopper_resistance:
                g_chop = 1.0 / self.chopper_resistance
                v1 = self._voltage(h, load, v0, g_chop)
        vm = 0.5 * (v0 + v1)
        return v1, vm, self.supply_voltage * self.rectifier_current(vm), g_chop * vm * vm

    def _voltage(self, h: float, load: float, v0: float, g_chop: float) -> float:
        """Newton on ``C (V1 - V0)/h - i_rect(Vm) + P/Vm + g Vm = 0`` (monotone in V1), V."""
        c_h = self.capacitance / h
        v1 = v0
        for _ in range(50):
            vm = 0.5 * (v0 + v1)
            i_rect = self.rectifier_current(vm)
            residual = c_h * (v1 - v0) - i_rect + load / vm + g_chop * vm
            slope = c_h + 0.5 * (
                (1.0 / self.supply_resistance if i_rect > 0.0 else 0.0) - load / (vm * vm) + g_chop
            )
            delta = residual / slope
            v1 -= delta
            if abs(delta) <= 1e-13 * v0:
                break
        return v1


@dataclass(frozen=True)
class CascadeDrive:
    """Cascaded servo drive as on the paper's rigs (shaft quantities, motor side).

    Position loop, at the communication rate: ``w* = (v_ref + Kp_pos (q_ref - q)) / Kr``,
    limited to ``max_speed``.  Speed PI with torque feed-forward, each sub-step:
    ``tau* = tau_ff + Kp_w (e_w + Ki_w int e_w)``,  ``i* = clip(tau* / Kt, +-i_max)``.
    Current PI with back-emf feed-forward: ``u = R i* + Ke w + Kp_i (e_i + Ki_i int e_i)``,
    limited to the bus voltage.  Integrators stop while their output saturates.
    In position (reference at rest, ``|q_ref - q| <= position_window``) the speed
    command is zero and the speed integrator is cleared: the drive holds with the
    feed-forward torque only (e.g. gravity) instead of hunting against stiction.

    Parameters
    ----------
    position_gain : float          Kp_pos, 1/s
    speed_bandwidth : float        w_w, rad/s: Kp_w = J w_w, Ki_w = w_w / 4
    current_bandwidth : float      w_i, rad/s: Kp_i = L w_i, Ki_i = R / L
    current_limit : float          i_max, A
    max_speed : float              rad/s (motor)
    position_window : float        load unit (m or rad)
    """

    position_gain: float
    speed_bandwidth: float
    current_bandwidth: float
    current_limit: float
    max_speed: float
    position_window: float

    def __post_init__(self) -> None:
        for name in ("position_gain", "speed_bandwidth", "current_bandwidth", "position_window"):
            _positive(f"drive.{name}", getattr(self, name))
        for name in ("current_limit", "max_speed"):  # inf: no limit
            if not getattr(self, name) > 0.0:
                raise InputError(f"drive.{name}", getattr(self, name), "must be > 0 (inf: none)")
