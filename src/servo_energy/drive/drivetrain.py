"""The servo drivetrain: motor, transmission, load, friction, brake motor, inverters, DC bus, drive.

Connections (motor shaft, motor-side quantities)::

    grid -> rectifier -> DC bus (C, chopper) -> inverter -> winding -> rotor + load -> friction,
                             ^----------------- inverter <- brake motor (generating) <-- brake, gravity

Integration: each sub-step ``h`` (the inner loops' period) solves the implicit
midpoint rule for winding and rotor together::

    L (i1 - i0) = h (u - R im - Ke wm)                        im = (i0 + i1)/2
    j_r (w1 - w0) = h (Kt im - g tau_L)                       wm = (w0 + w1)/2,  theta1 = theta0 + h wm
    tau_L = j_l (w1 - w0) / h + b wm + tau_c + tau_g          (the load's need, motor side)

with ``j_r`` the rotor and transmission inertia, ``j_l = M Kr^2`` the load's, ``g`` the lossy
transmission's factor (``1/eta`` while ``tau_L wm >= 0``, ``eta`` while ``< 0``; a step where
neither is consistent sits on the switch and is taken lossless), ``tau_c`` the sticking Coulomb +
brake torque (Karnopp: the shaft stops within a step instead of reversing, and stays stuck while
the drive's torque is below breakaway), ``tau_g`` the discrete-gradient gravity torque (iterated
to a fixed point when it depends on position), and the bus
``C (V1 - V0) = h (i_rect(Vm) - P_dc / Vm - d Vm / R_ch)`` solved by Newton, the chopper's duty
``d`` holding ``V1 <= V_on``.  Multiplying each equation by its midpoint flow gives the energy
terms, which therefore close to rounding::

    int u i = Joule + d(L i^2/2) + conversion + d(J w^2/2) + friction + brake + potential + transmission
    dc link = inverters + int u i - brake generation        (what the inverters take from the bus)
    grid    = rectifier + chopper + dc link + d(C V^2/2)

With an external DC link (``dc_bus.external = 1``) the bus is another FMU's (a DcBus,
:mod:`servo_energy.drive.bus_system`): its voltage is an input held over the step, and the
plant's own rectifier, capacitor and chopper are idle.

``conversion = int (Ke - Kt) w i`` is non-zero only for DC equivalents with Kt != Ke.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._types import Real
from ..errors import InputError
from ..names import LINEAR_KINDS, TRANSMISSION_KINDS
from ..plant import GRAVITY, AxisModel
from .components import (
    BrakeMotor,
    CascadeDrive,
    DcBus,
    Inverter,
    LoadFriction,
    LossyTransmission,
    MotorWinding,
)
from .parameters import DEFAULTS, PARAMETERS

__all__ = ["Drivetrain", "DrivetrainParameters", "EnergyAccount", "State"]

GRAVITY_ITERATIONS = 30
"""Fixed-point iterations of a position-dependent gravity torque per sub-step at most (it
converges in a few: the sub-step moves the load by a tiny angle)."""


@dataclass
class EnergyAccount:
    """Energies since the start, J.  Flows are integrals; stored energies are levels."""

    electrical: float = 0.0  # int u i dt at the motor terminals
    joule: float = 0.0  # int R i^2 dt
    conversion: float = 0.0  # int (Ke - Kt) w i dt
    friction: float = 0.0  # Coulomb + viscous
    brake: float = 0.0  # mechanical work absorbed by the brake motor
    potential: float = 0.0  # work against gravity
    transmission: float = 0.0  # the lossy transmission's loss
    brake_generated: float = 0.0  # brake motor's electrical output (after its Joule loss)
    brake_joule: float = 0.0
    grid: float = 0.0  # int V_s i_rect dt
    rectifier: float = 0.0  # rectifier / supply loss
    chopper: float = 0.0
    inverter: float = 0.0  # both inverters' losses
    dc_link: float = 0.0  # what the inverters took from the bus


@dataclass
class State:
    """Everything that evolves (for FMU get/set state): SI units."""

    current: float = 0.0  # A
    speed: float = 0.0  # rad/s, motor
    angle: float = 0.0  # rad, motor
    bus_voltage: float = 0.0  # V
    speed_integral: float = 0.0  # rad
    current_integral: float = 0.0  # A s
    voltage: float = 0.0  # V, last applied
    motor_power: float = 0.0  # W, mean over the last step
    brake_power: float = 0.0  # W, generated, mean over the last step
    grid_power: float = 0.0  # W, mean over the last step
    chopper_power: float = 0.0  # W, mean over the last step
    dc_link_power: float = 0.0  # W, what the inverters took from the bus, mean over the last step
    q_ref: float = 0.0  # load unit, the reference at the start of the step
    v_ref: float = 0.0  # load unit/s
    a_ref: float = 0.0  # load unit/s^2


@dataclass(frozen=True)
class DrivetrainParameters:
    """Validated parameters (see :data:`~servo_energy.drive.parameters.PARAMETERS`)."""

    kind: str
    values: Mapping[str, float]

    def __post_init__(self) -> None:
        if self.kind not in TRANSMISSION_KINDS:
            raise InputError(
                "transmission.kind", self.kind, f"must be one of {', '.join(TRANSMISSION_KINDS)}"
            )
        known = {p.name for p in PARAMETERS}
        for name, value in self.values.items():
            if name not in known:
                raise InputError(name, value, "unknown parameter")
        for p in PARAMETERS:
            value = float(self.values.get(p.name, DEFAULTS[p.name]))
            if (reason := p.refusal(value)) is not None:
                raise InputError(p.name, value, reason)
        linear = self.kind in LINEAR_KINDS
        load_key, other = ("load.mass", "load.inertia") if linear else ("load.inertia", "load.mass")
        if self.get(other) != 0.0:
            axis = "linear axis" if linear else "gear"
            raise InputError(other, self.get(other), f"not used with a {axis}: set {load_key}")
        if self.get("dc_bus.external") not in (0.0, 1.0):
            raise InputError(
                "dc_bus.external",
                self.get("dc_bus.external"),
                "must be 0 (the plant's own bus) or 1 (an external DC link)",
            )
        for name in ("load.unbalance", "load.unbalance_angle") if linear else ("load.incline",):
            if self.get(name) != 0.0:
                scope = "a gear only (a rotary load)" if linear else "linear axes only (belt, screw, rack)"
                raise InputError(name, self.get(name), scope)

    def get(self, name: str) -> float:
        """The value of ``name`` or its default."""
        return float(self.values.get(name, DEFAULTS[name]))

    def axis(self) -> AxisModel:
        """The load-side axis model of these parameters (for the closed form)."""
        return axis_model(self.kind, {p.name: self.get(p.name) for p in PARAMETERS})


def axis_model(kind: str, values: Mapping[str, Real]) -> AxisModel:
    """The load-side axis model of plant-record values (arrays broadcast: a design sweep).

    Missing optional values take their :data:`PARAMETERS` defaults."""

    def get(name: str) -> Real:
        return values.get(name, DEFAULTS[name])

    linear = kind in LINEAR_KINDS
    load = get("load.mass") if linear else get("load.inertia")
    return AxisModel(
        ratio=get("transmission.ratio"),
        motor_inertia=get("motor.inertia") + get("transmission.inertia"),
        load_inertia=load,
        viscous=get("friction.viscous"),
        resisting_force=get("friction.coulomb") + get("brake.torque"),
        gravity_force=load * GRAVITY * np.sin(get("load.incline")) if linear else 0.0,
        torque_constant=get("motor.torque_constant"),
        back_emf_constant=get("motor.back_emf_constant"),
        resistance=get("motor.resistance"),
        max_speed=_limit(get("motor.max_speed")),
        max_torque=_limit(get("motor.max_torque")),
        efficiency=get("transmission.efficiency"),
        unbalance_torque=0.0 if linear else get("load.unbalance") * GRAVITY,
        unbalance_angle=0.0 if linear else get("load.unbalance_angle"),
        rated_torque=_limit(get("motor.rated_torque")),
    )


def _limit(value: Real) -> Real | None:
    """A motor limit: 0 means none (None where no plant has it, inf for a sweep's plants without it)."""
    if not np.any(np.asarray(value) > 0.0):
        return None
    if np.ndim(value) == 0:
        return float(value)
    return np.where(np.asarray(value) > 0.0, value, np.inf)


class Drivetrain:
    """The composed plant; :meth:`step` advances it one communication step."""

    def __init__(self, parameters: DrivetrainParameters) -> None:
        get = parameters.get
        self.kind = parameters.kind
        ratio = get("transmission.ratio")
        self.ratio = ratio
        self.winding = MotorWinding(
            resistance=get("motor.resistance"),
            inductance=get("motor.inductance") or 1e-3 * get("motor.resistance"),
            torque_constant=get("motor.torque_constant"),
            back_emf_constant=get("motor.back_emf_constant"),
        )
        linear = self.kind in LINEAR_KINDS
        load = get("load.mass") if linear else get("load.inertia")
        self.rotor_inertia = get("motor.inertia") + get("transmission.inertia")  # kg m^2, not behind eta
        self.load_inertia = load * (ratio * ratio)  # kg m^2 at the motor
        self.inertia = self.rotor_inertia + self.load_inertia
        self.friction = LoadFriction(
            coulomb=get("friction.coulomb") * ratio,
            brake=get("brake.torque") * ratio,
            viscous=get("friction.viscous") * (ratio * ratio),
        )
        self.transmission = LossyTransmission(
            ratio=ratio,
            efficiency=get("transmission.efficiency"),
            gravity=load * GRAVITY * math.sin(get("load.incline")) if linear else 0.0,
            unbalance=0.0 if linear else get("load.unbalance") * GRAVITY,
            unbalance_angle=get("load.unbalance_angle"),
        )
        self.brake_motor = BrakeMotor(
            torque_constant=get("brake.torque_constant") or self.winding.torque_constant,
            resistance=get("brake.resistance") or self.winding.resistance,
            ratio=ratio,
        )
        kt = self.winding.torque_constant
        current_limit = get("drive.current_limit") or (get("motor.max_torque") / kt) or math.inf
        self.drive = CascadeDrive(
            position_gain=get("drive.position_gain"),
            speed_bandwidth=get("drive.speed_bandwidth"),
            current_bandwidth=get("drive.current_bandwidth"),
            current_limit=current_limit,
            max_speed=get("motor.max_speed") or math.inf,
            position_window=get("drive.position_window"),
        )
        self.inverter = Inverter(get("drive.inverter_efficiency"))
        self.bus = DcBus(
            capacitance=get("dc_bus.capacitance"),
            supply_voltage=get("dc_bus.supply_voltage"),
            supply_resistance=get("dc_bus.supply_resistance"),
            chopper_on=get("dc_bus.chopper_on"),
            chopper_resistance=get("dc_bus.chopper_resistance"),
        )
        self.substep = get("drive.substep")
        self.external = get("dc_bus.external") == 1.0
        # the inner loops run once per sub-step: beyond these the discrete loops go unstable
        if self.drive.current_bandwidth * self.substep > 1.0:
            raise InputError(
                "drive.current_bandwidth",
                self.drive.current_bandwidth,
                f"too high for drive.substep = {self.substep} s (need bandwidth x substep <= 1)",
            )
        if self.winding.resistance / self.winding.inductance * self.substep > 1.0:
            raise InputError(
                "motor.inductance",
                self.winding.inductance,
                f"electrical time constant L/R below drive.substep = {self.substep} s",
            )
        self.state = State(bus_voltage=self.bus.supply_voltage)
        self.energy = EnergyAccount()

    # -- derived outputs ---------------------------------------------------------------
    @property
    def position(self) -> float:
        """Load position q = Kr theta (m or rad)."""
        return self.ratio * self.state.angle

    @property
    def velocity(self) -> float:
        """Load velocity (m/s or rad/s)."""
        return self.ratio * self.state.speed

    @property
    def kinetic_energy(self) -> float:
        """``J w^2 / 2``, J."""
        return 0.5 * self.inertia * (self.state.speed * self.state.speed)

    @property
    def magnetic_energy(self) -> float:
        """``L i^2 / 2``, J."""
        return 0.5 * self.winding.inductance * (self.state.current * self.state.current)

    @property
    def capacitor_energy(self) -> float:
        """``C V^2 / 2``, J."""
        if self.external:
            return 0.0
        return 0.5 * self.bus.capacitance * (self.state.bus_voltage * self.state.bus_voltage)

    def outputs(self) -> dict[str, float]:
        """The plant's outputs, keyed as the FMU's output variables (SI)."""
        s, e = self.state, self.energy
        stored = self.kinetic_energy + self.magnetic_energy
        dissipated = e.joule + e.conversion + e.friction + e.brake + e.potential + e.transmission
        return {
            "q": self.position,
            "v": self.velocity,
            "motor_speed": s.speed,
            "motor_current": s.current,
            "motor_voltage": s.voltage,
            "motor_power": s.motor_power,
            "brake_power": s.brake_power,
            "dc_bus_voltage": s.bus_voltage,
            "grid_power": s.grid_power,
            "chopper_power": s.chopper_power,
            "energy_electrical": e.electrical,
            "energy_joule": e.joule,
            "energy_conversion": e.conversion,
            "energy_friction": e.friction,
            "energy_brake": e.brake,
            "energy_potential": e.potential,
            "energy_transmission": e.transmission,
            "energy_kinetic": self.kinetic_energy,
            "energy_magnetic": self.magnetic_energy,
            "energy_brake_generated": e.brake_generated,
            "energy_grid": e.grid,
            "energy_chopper": e.chopper,
            "energy_inverter": e.inverter,
            "energy_rectifier": e.rectifier,
            "energy_capacitor": self.capacitor_energy,
            "dc_link_power": s.dc_link_power,
            "energy_dc_link": e.dc_link,
            "energy_balance_residual": e.electrical - dissipated - stored,
        }

    # -- dynamics ---------------------------------------------------------------------------
    def start(self, q_ref: float, v_ref: float, a_ref: float, dc_link_voltage: float = 0.0) -> None:
        """Take the references (and an external DC link's voltage, V) at the start time (the first
        step interpolates from them)."""
        if self.external:
            self.state.bus_voltage = dc_link_voltage
        self.state.q_ref, self.state.v_ref, self.state.a_ref = q_ref, v_ref, a_ref

    def step(
        self, step: float, q_ref: float, v_ref: float, a_ref: float, dc_link_voltage: float = 0.0
    ) -> None:
        """Advance ``step`` seconds towards the load references at the step's end (an external DC
        link at ``dc_link_voltage`` V over the step).

        Fine interpolation, as drives do between position-loop samples: the speed
        command ramps from the previous reference speed to ``v_ref`` across the
        step; the feed-forward acceleration is ``(v_ref - v_prev) / step`` (the exact
        mean of a jump inside the step).  ``a_ref`` decides the standstill: the
        drive is in position when both references speeds and accelerations are 0.
        """
        count = max(1, round(step / self.substep))
        h = step / count
        s, e, w, drive, kr = self.state, self.energy, self.winding, self.drive, self.ratio
        r, ind, kt, ke, jm = w.resistance, w.inductance, w.torque_constant, w.back_emf_constant, self.inertia
        jr, jl, lossy = self.rotor_inertia, self.load_inertia, self.transmission
        b, breakaway, share = self.friction.viscous, self.friction.breakaway, self.friction.brake_share
        limit, max_speed, position_gain = drive.current_limit, drive.max_speed, drive.position_gain
        brake_motor, inverter = self.brake_motor, self.inverter
        # position loop at the communication rate, on the reference at the step's start
        angle = s.angle
        error = s.q_ref - kr * angle
        at_rest = v_ref == 0.0 and a_ref == 0.0 and s.v_ref == 0.0 and s.a_ref == 0.0
        holding = at_rest and abs(q_ref - kr * angle) <= drive.position_window
        mean_acceleration = (v_ref - s.v_ref) / step
        v_start = s.v_ref
        s.q_ref, s.v_ref, s.a_ref = q_ref, v_ref, a_ref
        speed_integral = 0.0 if holding else s.speed_integral  # in position: hold, do not hunt
        current_integral, current, speed = s.current_integral, s.current, s.speed
        kp_w, ki_w = jm * drive.speed_bandwidth, drive.speed_bandwidth / 4.0
        kp_i, ki_i = ind * drive.current_bandwidth, r / ind
        # winding row of the midpoint system [[a11, a12], [a21, a22]] for (i1, w1)
        a11, a12, a21 = ind / h + 0.5 * r, 0.5 * ke, -0.5 * kt
        c_i = ind / h - 0.5 * r
        rotor_acceleration_torque = jr * mean_acceleration / kr
        gravity_tolerance = 1e-14 * kr * (abs(lossy.gravity) + lossy.unbalance)
        load_acceleration_torque = jl * mean_acceleration / kr
        # energy over the step, J
        electrical = joule = conversion = friction = brake = potential = generated_sum = brake_joule_sum = 0.0
        transmission_loss = inverter_loss = grid_sum = rectifier = chopper = dc_link = 0.0
        if self.external:
            s.bus_voltage = dc_link_voltage  # held over the step
        u = s.voltage
        for k in range(count):
            i0, w0 = current, speed
            v_cmd = v_start + mean_acceleration * (k + 0.5) * h
            direction = (v_cmd > 0.0) - (v_cmd < 0.0)
            # model-based feed-forward: the load's need through the lossy transmission, at this position
            need = load_acceleration_torque + b * v_cmd / kr + breakaway * direction
            need += lossy.gravity_torque(angle, angle)
            tau_ff = rotor_acceleration_torque + lossy.factor(need, v_cmd) * need
            w_star = 0.0 if holding else max(-max_speed, min(max_speed, (v_cmd + position_gain * error) / kr))
            # speed PI -> current command
            e_w = w_star - w0
            i_cmd = (tau_ff + kp_w * (e_w + ki_w * (speed_integral + e_w * h))) / kt
            if abs(i_cmd) < limit:
                speed_integral += e_w * h
            else:
                i_cmd = math.copysign(limit, i_cmd)
            # current PI -> voltage, limited by the bus
            e_i = i_cmd - i0
            u = r * i_cmd + ke * w0 + kp_i * (e_i + ki_i * (current_integral + e_i * h))
            if abs(u) < s.bus_voltage:
                current_integral += e_i * h
            else:
                u = math.copysign(s.bus_voltage, u)
            r1 = c_i * i0 - a12 * w0 + u
            # gravity's discrete gradient depends on where the step ends: iterate to its fixed point
            tau_g = lossy.gravity_torque(angle, angle + h * w0)
            for iteration in range(GRAVITY_ITERATIONS):
                i1, w1, tau_c, g = self._solve_lossy(h, a11, a12, a21, r1, i0, w0, tau_g, breakaway)
                wm = 0.5 * (w0 + w1)
                updated = lossy.gravity_torque(angle, angle + h * wm)
                if abs(updated - tau_g) <= gravity_tolerance or iteration == GRAVITY_ITERATIONS - 1:
                    break
                tau_g = updated
            im = 0.5 * (i0 + i1)
            tau_load = jl * (w1 - w0) / h + b * wm + tau_c + tau_g
            current, speed, angle = i1, w1, angle + h * wm
            # motor-side energy terms (exact for the midpoint rule)
            brake_torque = tau_c * share
            motor_ac = u * im
            electrical += h * motor_ac
            joule += h * (r * im * im)
            conversion += h * ((ke - kt) * wm * im)
            friction += h * (b * wm * wm + (tau_c - brake_torque) * wm)
            brake += h * (brake_torque * wm)
            potential += h * (tau_g * wm)
            transmission_loss += h * ((g - 1.0) * tau_load * wm)
            i_brake = brake_motor.current(brake_torque)
            brake_joule = brake_motor.resistance * i_brake * i_brake
            generated = brake_torque * wm - brake_joule
            generated_sum += h * generated
            brake_joule_sum += h * brake_joule
            # shared DC bus
            load = inverter.dc_power(motor_ac) + inverter.dc_power(-generated)
            inverter_loss += h * (load - motor_ac + generated)
            dc_link += h * load
            if not self.external:
                s.bus_voltage, v_mid, grid, chop = self.bus.step(h, load, s.bus_voltage)
                grid_sum += h * grid
                rectifier += h * (grid - v_mid * self.bus.rectifier_current(v_mid))
                chopper += h * chop
        s.current, s.speed, s.angle, s.voltage = current, speed, angle, u
        s.speed_integral, s.current_integral = speed_integral, current_integral
        e.electrical += electrical
        e.joule += joule
        e.conversion += conversion
        e.friction += friction
        e.brake += brake
        e.potential += potential
        e.transmission += transmission_loss
        e.brake_generated += generated_sum
        e.brake_joule += brake_joule_sum
        e.inverter += inverter_loss
        e.grid += grid_sum
        e.rectifier += rectifier
        e.chopper += chopper
        s.motor_power, s.brake_power = electrical / step, generated_sum / step
        s.grid_power, s.chopper_power = grid_sum / step, chopper / step
        e.dc_link += dc_link
        s.dc_link_power = dc_link / step

    def _solve_lossy(
        self,
        h: float,
        a11: float,
        a12: float,
        a21: float,
        r1: float,
        i0: float,
        w0: float,
        tau_g: float,
        breakaway: float,
    ) -> tuple[float, float, float, float]:
        """``(i1, w1, tau_c, g)``: the midpoint step through the lossy transmission.

        The rotor row is ``(j_r + g j_l)(w1 - w0)/h + g (b wm + tau_c + tau_g) = Kt im``; ``g = 1/eta``
        is taken where it gives ``tau_L wm >= 0``, else ``g = eta`` where it gives ``tau_L wm < 0``,
        else (the step sits on the switch) ``g = 1``.
        """
        jr, jl, b, lossy = self.rotor_inertia, self.load_inertia, self.friction.viscous, self.transmission
        eta = lossy.efficiency
        for g in (1.0 / eta, eta, 1.0):
            inertia = jr + g * jl
            a22, c_w = inertia / h + 0.5 * (g * b), inertia / h - 0.5 * (g * b)
            det = a11 * a22 - a12 * a21
            r2 = -a21 * i0 + c_w * w0 - g * tau_g
            i1, w1, scaled = self._solve(a11, a12, a21, a22, det, r1, r2, w0, g * breakaway)
            tau_c = scaled / g
            wm = 0.5 * (w0 + w1)
            work = (jl * (w1 - w0) / h + b * wm + tau_c + tau_g) * wm
            if g == 1.0 or (work >= 0.0) == (g > 1.0):
                return i1, w1, tau_c, g
        raise AssertionError("unreachable: g = 1 is always accepted")

    @staticmethod
    def _solve(
        a11: float,
        a12: float,
        a21: float,
        a22: float,
        det: float,
        r1: float,
        r2: float,
        w0: float,
        breakaway: float,
    ) -> tuple[float, float, float]:
        """``(i1, w1, tau_c)``: the midpoint step with sticking Coulomb + brake torque ``tau_c``."""

        def moving(sign: float) -> tuple[float, float]:
            rhs2 = r2 - sign * breakaway
            return (r1 * a22 - a12 * rhs2) / det, (a11 * rhs2 - a21 * r1) / det

        def stopped() -> tuple[float, float, float]:
            i1 = r1 / a11  # w1 = 0
            return i1, 0.0, r2 - a21 * i1  # the torque that holds it

        if w0 != 0.0:
            sign = 1.0 if w0 > 0.0 else -1.0
            i1, w1 = moving(sign)
            if w1 * sign >= 0.0:
                return i1, w1, sign * breakaway
            return stopped()  # it would reverse within the step: it stops, friction did less
        i1, w1, needed = stopped()
        if abs(needed) <= breakaway:
            return i1, w1, needed
        sign = 1.0 if needed > 0.0 else -1.0
        i1, w1 = moving(sign)
        return i1, w1, sign * breakaway
