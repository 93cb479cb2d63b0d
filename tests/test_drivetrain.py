"""The co-simulation plant in Python (no FMI): energy balances, closed form, step independence."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import astuple, replace

import numpy as np
import pytest

from conftest import PLANTS
from servo_energy.coefficients import move_coefficients, round_trip
from servo_energy.cycle import Cycle, CycleSettings, plan_cycle
from servo_energy.drive.components import CascadeDrive, DcBus, LossyTransmission
from servo_energy.drive.drivetrain import Drivetrain, DrivetrainParameters, axis_model
from servo_energy.drive.parameters import DEFAULTS, Parameter, record_values
from servo_energy.energy import move_energy
from servo_energy.errors import InputError
from servo_energy.laws import get_law
from servo_energy.plant_record import load_plant


def simulate(
    kind: str,
    values: dict[str, float],
    cycle: Cycle,
    step: float = 1e-3,
    steps: int | None = None,
    watch: Callable[[Drivetrain], None] | None = None,
) -> Drivetrain:
    """The plant after ``steps`` communication steps of ``step`` s along ``cycle`` (all of it when
    None), ``watch`` called with it after each."""
    plant = Drivetrain(DrivetrainParameters(kind, values))
    plant.start(*cycle.at_time(0.0)[:3])
    for n in range(round(cycle.duration / step) if steps is None else steps):
        q, v, a, _ = cycle.at_time((n + 1) * step)
        plant.step(step, q, v, a)
        if watch is not None:
            watch(plant)
    return plant


def motor_balance(plant: Drivetrain) -> float:
    e = plant.energy
    return e.electrical - (
        e.joule
        + e.conversion
        + e.friction
        + e.brake
        + e.potential
        + plant.kinetic_energy
        + plant.magnetic_energy
    )


def bus_balance(plant: Drivetrain, start_capacitor: float) -> float:
    e = plant.energy
    stored = plant.capacitor_energy - start_capacitor
    return e.grid - (e.rectifier + e.chopper + e.inverter + e.electrical - e.brake_generated + stored)


@pytest.mark.parametrize(
    ("record", "profile", "distance", "duration", "incline"),
    [
        ("cartesian_axis", "trapezoidal", 0.25, 1.0, 0.0),
        ("cartesian_axis", "cycloidal", 0.25, 1.0, 0.2),  # an incline: gravity 185 N, held in the dwells
        ("servo_bench_direct", "trapezoidal", 100 * math.pi, 2.5, 0.0),
        ("servo_bench_planetary", "poly345", 100 * math.pi / 3, 4.0, 0.0),
    ],
)
def test_energy_balances_close_and_match_the_closed_form(
    record, profile, distance, duration, incline
) -> None:  # type: ignore[no-untyped-def]
    plant_record = load_plant(PLANTS / f"{record}.toml")
    values = record_values(plant_record)
    kind = plant_record.transmission.kind
    if incline:
        values["load.incline"] = incline
    parameters = DrivetrainParameters(kind, values)
    axis = parameters.axis()
    law = get_law(profile, round_trip(axis))
    t1 = duration / 3 if law.has_ramp_times else 0.0
    cycle = plan_cycle(
        CycleSettings(profile, distance, duration=duration, t1=t1, dwell=0.3, round_trips=2), axis
    )
    start = Drivetrain(parameters).capacitor_energy
    plant = simulate(kind, values, cycle)
    e = plant.energy
    assert abs(motor_balance(plant)) <= 1e-9 * e.electrical
    assert abs(bus_balance(plant, start)) <= 1e-9 * e.grid
    # the motor terminals against the closed form, two round trips; on an incline the drive holds
    # the gravity torque in each of the four dwells, R (tau_g / Kt)^2 per second, and the cycle's
    # closed form counts it
    holding = axis.resistance * (axis.gravity_force * axis.ratio / axis.torque_constant) ** 2
    moves_only = float(move_energy(round_trip(axis), cycle.move))
    assert cycle.energy_round_trip == pytest.approx(moves_only + 2 * cycle.dwell * holding, rel=1e-12)
    assert e.electrical == pytest.approx(2 * cycle.energy_round_trip, rel=1e-3)
    assert plant.position == pytest.approx(0.0, abs=1e-4 * distance)
    if incline:
        # up and down: gravity's work cancels, and the axis held its place during the dwells
        assert abs(e.potential) <= 1e-6 * e.electrical


def test_results_do_not_depend_on_the_communication_step() -> None:
    record = load_plant(PLANTS / "cartesian_axis.toml")
    values = record_values(record)
    cycle = plan_cycle(CycleSettings("trapezoidal", 0.25, duration=0.8, t1=0.2, dwell=0.1), record.axis())
    energies = [
        simulate("belt", values, cycle, step).energy.electrical for step in (2e-3, 1e-3, 5e-4, 2.5e-4)
    ]
    spread = (max(energies) - min(energies)) / min(energies)
    assert spread < 5e-4  # documented tolerance: 0.05 % between 0.25 ms and 2 ms


def test_brake_power_flows_through_the_bus_and_the_chopper_takes_the_excess() -> None:
    """Bench Case 1 at T = 2 s: braking 10 N m at 157 rad/s generates 1.5 kW, more than the motor draws."""
    record = load_plant(PLANTS / "servo_bench_direct.toml")
    values = record_values(record)
    cycle = plan_cycle(CycleSettings("trapezoidal", 100 * math.pi, duration=2.0, t1=2 / 3), record.axis())
    start = Drivetrain(DrivetrainParameters("gear", values)).capacitor_energy
    plant = simulate("gear", values, cycle)
    e = plant.energy
    assert e.brake == pytest.approx(2 * 10.0 * 100 * math.pi, rel=1e-3)  # T_l U, both moves
    assert e.brake_generated > 0.9 * e.brake  # less the brake motor's own Joule loss
    # the grid supplies only what regeneration does not cover, and every joule is accounted for:
    # grid = motor - brake generation + inverters + chopper + rectifier + capacitor
    assert e.grid < e.electrical - 0.8 * e.brake_generated
    assert abs(bus_balance(plant, start)) <= 1e-9 * e.grid
    assert e.chopper > 0.0  # the capacitor could not hold the surplus
    slow = simulate(
        "gear",
        values,
        plan_cycle(CycleSettings("trapezoidal", 100 * math.pi, duration=8.0, t1=8 / 3), record.axis()),
    )
    assert slow.energy.chopper == 0.0  # at T = 8 s the motor always draws more than the brake gives


def test_a_brake_below_one_newton_metre_and_no_constant_resistance_at_all() -> None:
    """The bench with a 0.1 N m brake (1 N m with its 0.90 N m of friction): the brake takes
    T_l U on each move, and the brake motor's share of the constant torque is the brake's
    0.1 / 0.996.  With neither friction nor brake the drivetrain still runs (no 0/0 share): only
    its viscous friction resists, and both balances close."""
    record = load_plant(PLANTS / "servo_bench_direct.toml")
    values = record_values(record)
    cycle = plan_cycle(CycleSettings("trapezoidal", 100 * math.pi, duration=2.5, t1=2.5 / 3), record.axis())
    for brake, coulomb in ((0.1, values["friction.coulomb"]), (0.0, 0.0)):
        changed = {**values, "brake.torque": brake, "friction.coulomb": coulomb}
        start = Drivetrain(DrivetrainParameters("gear", changed)).capacitor_energy
        plant = simulate("gear", changed, cycle)
        e = plant.energy
        assert e.brake == pytest.approx(2 * brake * 100 * math.pi, rel=1e-3, abs=0.0)
        assert e.friction > 0.0
        assert abs(motor_balance(plant)) <= 1e-9 * e.electrical
        assert abs(bus_balance(plant, start)) <= 1e-9 * e.grid


@pytest.mark.parametrize(("gravity", "unbalance"), [(0.0, 1.0), (0.0, -1.0), (30.0, 0.0), (12.0, 2.5)])
def test_the_gravity_torque_is_the_potentials_difference_quotient(gravity: float, unbalance: float) -> None:
    """``tau_g (theta1 - theta0) = P(q1) - P(q0)`` with ``P(q) = G q + U sin(q + phi)``, ``q = Kr
    theta``; at rest (``theta1 = theta0``) it is the gradient ``Kr (G + U cos(q + phi))``.  An
    unbalance of exactly +-1 N m, and none, included."""
    ratio, angle = 0.2, 0.4
    transmission = LossyTransmission(ratio, 1.0, gravity, unbalance, angle)

    def potential(theta: float) -> float:
        return gravity * ratio * theta + unbalance * math.sin(ratio * theta + angle)

    for start, end in ((0.0, 0.3), (-2.0, 5.0), (7.0, 6.5)):
        work = transmission.gravity_torque(start, end) * (end - start)
        assert work == pytest.approx(potential(end) - potential(start), rel=1e-12, abs=0.0)
    for theta in (0.0, 3.0):
        holding = ratio * (gravity + unbalance * math.cos(ratio * theta + angle))
        assert transmission.gravity_torque(theta, theta) == pytest.approx(holding, rel=1e-15, abs=0.0)


# 2 mF between a 540 V supply (0.5 ohm) and a 673 V chopper (20 ohm)
BUS = DcBus(
    capacitance=2e-3, supply_voltage=540.0, supply_resistance=0.5, chopper_on=673.0, chopper_resistance=20.0
)


@pytest.mark.parametrize("step", [1e-5, 3e-4, 1e-3, 7e-3, 0.1])
@pytest.mark.parametrize("voltage", [300.0, 540.0, 600.0, 673.0])
@pytest.mark.parametrize("load", [-60e3, -20e3, -2e3, 0.0, 2e3, 20e3])
def test_a_bus_step_solves_its_midpoint_equation(step: float, voltage: float, load: float) -> None:
    """``DcBus.step`` from V0 over h with the inverters drawing P: ``C (V1 - V0) / h = i_rect(Vm)
    - P / Vm - g Vm`` at ``Vm = (V0 + V1) / 2``, to rounding, with ``0 <= g <= 1 / R_ch``; the
    chopper holds ``V1 = V_on`` unless it is saturated (then ``V1 > V_on``), and is open below it;
    the grid gives ``V_s i_rect(Vm)``, the chopper burns ``g Vm^2``.  Steps from 10 us to 0.1 s
    (C / h from 200 S down to 0.02 S, where the rectifier's 2 S steers Newton), motoring and
    regenerating beyond the chopper's 22.6 kW."""
    v1, vm, grid, chopper = BUS.step(step, load, voltage)
    assert vm == pytest.approx(0.5 * (voltage + v1), rel=1e-15)
    conductance = chopper / (vm * vm)
    assert 0.0 <= conductance <= (1.0 + 1e-12) / BUS.chopper_resistance
    assert grid == pytest.approx(BUS.supply_voltage * BUS.rectifier_current(vm), rel=1e-12, abs=0.0)
    terms = (BUS.capacitance / step * (v1 - voltage), BUS.rectifier_current(vm), load / vm, conductance * vm)
    residual = terms[0] - terms[1] + terms[2] + terms[3]
    assert abs(residual) <= 1e-9 * (sum(abs(term) for term in terms) + 1.0)
    if conductance == 0.0:
        assert v1 <= BUS.chopper_on * (1.0 + 1e-12)
    elif conductance < (1.0 - 1e-12) / BUS.chopper_resistance:
        assert v1 == BUS.chopper_on
    else:
        assert v1 >= BUS.chopper_on


def test_the_capacitance_storing_an_energy_is_the_one_that_stores_it() -> None:
    """``C (V_on^2 - V_s^2) / 2`` both ways: 2 mF between 540 V and 673 V hold 161.329 J, and
    ``capacitance_storing`` of any energy is the capacitance whose ``storable_energy`` it is."""
    assert BUS.storable_energy == pytest.approx(161.329, rel=1e-12)
    assert BUS.capacitance_storing(161.329) == pytest.approx(2e-3, rel=1e-12)
    for energy in (1e-3, 50.0, 1e4):
        other = replace(BUS, capacitance=BUS.capacitance_storing(energy))
        assert other.storable_energy == pytest.approx(energy, rel=1e-12)


GAINS = {"position_gain": 50.0, "speed_bandwidth": 300.0, "current_bandwidth": 3e3, "position_window": 1e-4}
LIMITS = {"current_limit": 10.0, "max_speed": 300.0}


@pytest.mark.parametrize("field", [*GAINS, *LIMITS])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_a_cascade_drive_refuses_a_gain_or_a_limit_by_name(field: str, value: float) -> None:
    """Its gains and window must be finite and > 0, its current and speed limits > 0 (inf: none):
    a bad one is refused naming ``drive.<field>`` and its value (on its own, not only behind the
    parameter table's rules)."""
    good = GAINS | LIMITS
    assert CascadeDrive(**good).current_limit == 10.0
    assert getattr(CascadeDrive(**(good | {field: 0.5})), field) == 0.5  # small is not zero
    if field in LIMITS and value == math.inf:
        assert getattr(CascadeDrive(**(good | {field: value})), field) == math.inf
        return
    with pytest.raises(InputError) as refused:
        CascadeDrive(**(good | {field: value}))
    assert str(refused.value).startswith(f"drive.{field} = {value:g}")


def after_steps(values: dict, step: float, count: int) -> tuple[float, ...]:  # type: ignore[type-arg]
    """The state and energy account after ``count`` communication steps of ``step`` s along the
    first move of a cartesian cycle (a belt)."""
    record = load_plant(PLANTS / "cartesian_axis.toml")
    cycle = plan_cycle(CycleSettings("trapezoidal", 0.25, duration=0.8, t1=0.2), record.axis())
    plant = simulate("belt", values, cycle, step, steps=count)
    return astuple(plant.state) + astuple(plant.energy)


def test_a_step_runs_its_length_over_the_substep_rounded_and_at_least_one_substep() -> None:
    """The inner loops run ``max(1, round(step / substep))`` times a communication step, each
    ``step / count`` long: sub-steps that round to the same count give the same plant to the last
    bit, and a different count does not.  1 ms over 0.1 ms is 9.999999999999998 in floating point:
    ten sub-steps, as over 0.099 ms (10.1), not the nine of 0.106 ms (9.4)."""
    values = record_values(load_plant(PLANTS / "cartesian_axis.toml"))

    def run(step: float, substep: float) -> tuple[float, ...]:
        return after_steps({**values, "drive.substep": substep}, step, 20)

    assert run(1e-3, 1e-4) == run(1e-3, 0.99e-4) != run(1e-3, 1.06e-4)
    # a step shorter than the sub-step is one sub-step of its own length (0.5 and 0.83 of one)
    assert run(5e-5, 1e-4) == run(5e-5, 6e-5) != run(5e-5, 2.6e-5) == run(5e-5, 2.4e-5)


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("moving", ["v_ref", "a_ref", "previous v_ref", "previous a_ref"])
def test_the_position_window_acts_only_when_both_references_are_at_rest(moving: str, sign: float) -> None:
    """The drive is in position only when the references at the step's start and end have zero
    speed and acceleration: 0.1 mm off the references, with any one of the four non-zero, of
    either sign, a window wider than the whole axis changes nothing.  At rest it holds: the plant
    stays put inside the wide window and moves towards the reference outside a window of 1 nm."""
    values = record_values(load_plant(PLANTS / "cartesian_axis.toml"))
    start, end = [1e-4, 0.0, 0.0], [1e-4, 0.0, 0.0]  # 0.1 mm off the plant, which starts at 0
    names = {"v_ref": (end, 1), "a_ref": (end, 2), "previous v_ref": (start, 1), "previous a_ref": (start, 2)}
    references, index = names[moving]
    references[index] = sign * 1e-3  # m/s or m/s^2: well inside the current limit

    def step(window: float, start: list[float], end: list[float]) -> tuple[float, ...]:
        plant = Drivetrain(DrivetrainParameters("belt", {**values, "drive.position_window": window}))
        plant.start(*start)
        plant.step(1e-3, *end)
        return astuple(plant.state) + astuple(plant.energy)

    assert step(1e-9, start, end) == step(10.0, start, end)
    start[index] = end[index] = 0.0
    held, moved = step(10.0, start, end), step(1e-9, start, end)
    assert step(1e-4, start, end) == held  # the window's edge is inside it
    assert held[:2] == (0.0, 0.0) and moved[0] > 0.0  # current, speed: held; the drive pushes


def test_the_inverter_applies_at_most_the_bus_voltage() -> None:
    """The cartesian move at T = 0.8 s needs up to 71 V at the motor (K_e w + R i): a 540 V bus
    gives it and the axis ends within 4 um of its target; a 40 V bus cannot, so the applied voltage
    stays within the bus's, the axis lags and ends millimetres short, and the balances still
    close."""
    record = load_plant(PLANTS / "cartesian_axis.toml")
    cycle = plan_cycle(CycleSettings("trapezoidal", 0.25, duration=0.8, t1=0.8 / 3, dwell=0.2), record.axis())

    def run(supply: float) -> tuple[Drivetrain, float, float, float]:
        """The plant after the cycle on a ``supply`` V bus; the largest |u| and bus voltage, V;
        the capacitor's energy at the start, J."""
        values = record_values(record) | {"dc_bus.supply_voltage": supply}
        seen: list[tuple[float, float]] = []
        plant = simulate(
            "belt", values, cycle, watch=lambda p: seen.append((abs(p.state.voltage), p.state.bus_voltage))
        )
        applied, bus = np.max(seen, axis=0)
        return plant, applied, bus, Drivetrain(DrivetrainParameters("belt", values)).capacitor_energy

    strong, needed, _, _ = run(540.0)
    assert 70.0 < needed < 72.0 and abs(strong.position) < 4e-6
    weak, applied, bus, start = run(40.0)
    assert applied <= bus < 41.0
    assert abs(weak.position) > 1e-3
    assert abs(motor_balance(weak)) <= 1e-9 * weak.energy.electrical
    assert abs(bus_balance(weak, start)) <= 1e-9 * weak.energy.grid


@pytest.mark.parametrize(
    ("kind", "plant", "field", "value", "scope"),
    [
        ("belt", "cartesian_axis.toml", "load.unbalance", 0.3, "a gear only (a rotary load)"),
        ("belt", "cartesian_axis.toml", "load.unbalance_angle", -0.5, "a gear only (a rotary load)"),
        ("gear", "index_table.toml", "load.incline", 0.1, "linear axes only (belt, screw, rack)"),
        ("gear", "index_table.toml", "load.incline", -0.1, "linear axes only (belt, screw, rack)"),
    ],
)
def test_a_load_term_of_the_other_kind_of_axis_is_refused_naming_where_it_belongs(
    kind: str, plant: str, field: str, value: float, scope: str
) -> None:
    """An unbalance is a gear's gravity, an incline a linear axis's: either sign, on the other
    kind of axis, is refused with the kind it belongs to."""
    values = record_values(load_plant(PLANTS / plant))
    with pytest.raises(InputError) as error:
        DrivetrainParameters(kind, values | {field: value})
    assert (error.value.field, error.value.value, error.value.reason) == (field, value, scope)


def test_either_bus_is_taken() -> None:
    """``dc_bus.external`` is 0 (the plant's own bus, its capacitor ``C V^2 / 2`` at the supply's
    540 V) or 1 (an external link at 560 V, whose capacitor is the DcBus's, not the plant's)."""
    values = record_values(load_plant(PLANTS / "index_table.toml"))
    own = 0.5 * DEFAULTS["dc_bus.capacitance"] * DEFAULTS["dc_bus.supply_voltage"] ** 2
    for external, capacitor in ((0.0, own), (1.0, 0.0)):
        plant = Drivetrain(DrivetrainParameters("gear", values | {"dc_bus.external": external}))
        plant.start(0.0, 0.0, 0.0, dc_link_voltage=560.0)
        assert plant.external == (external == 1.0)
        assert plant.capacitor_energy == pytest.approx(capacitor, rel=1e-15, abs=0)


def test_the_inner_loops_stability_bounds_include_their_edge() -> None:
    """``bandwidth x substep <= 1`` and ``L/R >= substep`` are accepted at equality (the cartesian
    axis, R = 3.65 ohm, sub-step 0.25 ms: 4000 rad/s, L = 0.9125 mH); just past them they are
    refused (the parametrised refusals above)."""
    values = record_values(load_plant(PLANTS / "cartesian_axis.toml"))
    accepted = Drivetrain(DrivetrainParameters("belt", values | {"drive.current_bandwidth": 4000.0}))
    assert accepted.drive.current_bandwidth == 4000.0 and accepted.substep == 2.5e-4  # the default
    accepted = Drivetrain(DrivetrainParameters("belt", values | {"motor.inductance": 9.125e-4}))
    assert accepted.winding.inductance == 9.125e-4


def test_in_position_the_drive_does_not_hunt() -> None:
    record = load_plant(PLANTS / "cartesian_axis.toml")
    values = record_values(record)
    short = plan_cycle(CycleSettings("trapezoidal", 0.25, duration=1.0, t1=0.3, dwell=0.0), record.axis())
    long = plan_cycle(CycleSettings("trapezoidal", 0.25, duration=1.0, t1=0.3, dwell=2.0), record.axis())
    # two seconds more of standstill cost (almost) nothing: no holding current against stiction
    extra = (
        simulate("belt", values, long).energy.electrical - simulate("belt", values, short).energy.electrical
    )
    assert abs(extra) < 1e-3 * short.energy_round_trip


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"motor.inertia": -1.0}, "motor.inertia"),
        ({"drive.inverter_efficiency": 1.5}, "drive.inverter_efficiency"),
        ({"dc_bus.chopper_on": 500.0}, "dc_bus.chopper_on"),
        ({"drive.current_bandwidth": 1e5}, "drive.current_bandwidth"),
        ({"drive.current_bandwidth": 4400.0}, "drive.current_bandwidth"),  # x 0.25 ms = 1.1
        ({"motor.inductance": 9.12490875e-4}, "motor.inductance"),  # L/R 1e-5 short of 0.25 ms
        ({"load.inertia": 1.0}, "load.inertia"),
        ({"dc_bus.external": 0.5}, "dc_bus.external"),
        ({"no.such": 1.0}, "no.such"),
    ],
)
def test_invalid_parameters_name_the_variable(changes: dict, field: str) -> None:  # type: ignore[type-arg]
    values = record_values(load_plant(PLANTS / "cartesian_axis.toml")) | changes
    with pytest.raises(InputError) as error:
        Drivetrain(DrivetrainParameters("belt", values))
    assert error.value.field == field


POSITIVE = Parameter("x", 1.0, "V", "a positive value")
NON_NEGATIVE = Parameter("x", 0.0, "A", "a non-negative value", "non_negative")
FRACTION = Parameter("x", 1.0, "1", "a fraction", maximum=1.0)
ANGLE = Parameter("x", 0.0, "rad", "an angle", "any", maximum=1.5, minimum=-1.5)


@pytest.mark.parametrize(
    ("parameter", "value", "reason"),
    [
        (POSITIVE, 1e-300, None),
        (POSITIVE, 0.0, "must be a finite number > 0 (V)"),
        (POSITIVE, -1.0, "must be a finite number > 0 (V)"),
        (POSITIVE, math.inf, "must be a finite number > 0 (V)"),
        (POSITIVE, math.nan, "must be a finite number > 0 (V)"),
        (NON_NEGATIVE, 0.0, None),
        (NON_NEGATIVE, 2.0, None),
        (NON_NEGATIVE, -1e-300, "must be a finite number >= 0 (A)"),
        (NON_NEGATIVE, math.inf, "must be a finite number >= 0 (A)"),
        (FRACTION, 1.0, None),
        (FRACTION, 1.0 + 1e-15, "must be <= 1 (1)"),
        (FRACTION, 0.0, "must be a finite number > 0 (1)"),
        (ANGLE, -1.5, None),
        (ANGLE, 0.0, None),
        (ANGLE, 1.5, None),
        (ANGLE, 1.5 + 1e-15, "must be <= 1.5 (rad)"),
        (ANGLE, -1.5 - 1e-15, "must be >= -1.5 (rad)"),
        (ANGLE, -math.inf, "must be a finite number (rad)"),
        (ANGLE, math.nan, "must be a finite number (rad)"),
    ],
)
def test_a_parameter_refuses_by_its_rule_and_names_its_unit(
    parameter: Parameter, value: float, reason: str | None
) -> None:
    """Each bound (> 0, >= 0, any) and limit (<= maximum, >= minimum), at and just past its edge."""
    assert parameter.refusal(value) == reason


def test_optional_ratings_are_passed_on_and_zero_where_absent() -> None:
    """``motor.max_speed``, ``max_torque``, ``rated_torque`` and ``inductance``: the record's value
    (SI), or 0 (none) where the record has none."""
    bench, table = load_plant(PLANTS / "servo_bench_direct.toml"), load_plant(PLANTS / "index_table.toml")
    for record in (bench, table):
        values = record_values(record)
        motor = record.motor
        for name, value in (
            ("motor.max_speed", motor.max_speed),
            ("motor.max_torque", motor.max_torque),
            ("motor.rated_torque", motor.rated_torque),
            ("motor.inductance", motor.inductance),
        ):
            assert values[name] == (0.0 if value is None else value), name
    assert bench.motor.rated_torque is None and table.motor.rated_torque is not None
    assert bench.motor.inductance is None and table.motor.inductance is not None
    assert bench.motor.max_speed is None


@pytest.mark.parametrize(
    ("record", "changes"),
    [
        ("index_table", {"load.unbalance_angle": 0.4, "motor.max_speed": 0.0}),
        ("cartesian_axis", {"load.incline": 0.2, "transmission.inertia": 3e-5, "brake.torque": 7.0}),
    ],
)
def test_the_axis_model_is_the_load_side_of_the_simulated_drivetrain(record: str, changes: dict) -> None:  # type: ignore[type-arg]
    """The closed form's load-side model and the simulated plant's motor-side one are written
    apart; they must describe one machine: ``j_m = j_rotor + j_transmission``, ``M Kr^2`` the
    load's inertia at the motor, ``Kr (f_c + T_l)`` and ``Kr^2 f_v`` the friction there, ``Kr
    G(q)`` the holding gravity torque at every ``q`` (an unbalance's angle included), and the
    motor limits: a speed limit of 0 is none (None, the drive's inf), the torque limit the drive's
    current limit times K_t."""
    plant_record = load_plant(PLANTS / f"{record}.toml")
    values = record_values(plant_record) | changes
    parameters = DrivetrainParameters(plant_record.transmission.kind, values)
    axis, plant = parameters.axis(), Drivetrain(parameters)
    kr = axis.ratio
    assert kr == plant.ratio
    assert axis.motor_inertia == pytest.approx(plant.rotor_inertia, rel=1e-15, abs=0.0)
    assert axis.motor_inertia > values["motor.inertia"]
    assert axis.load_inertia * kr**2 == pytest.approx(plant.load_inertia, rel=1e-15, abs=0.0)
    assert axis.resisting_force * kr == pytest.approx(plant.friction.breakaway, rel=1e-15, abs=0.0)
    assert axis.viscous * kr**2 == pytest.approx(plant.friction.viscous, rel=1e-15, abs=0.0)
    assert axis.efficiency == plant.transmission.efficiency
    for theta in (0.0, 30.0, 77.0):
        holding = plant.transmission.gravity_torque(theta, theta)
        assert kr * float(axis.gravity(kr * theta)) == pytest.approx(holding, rel=1e-12, abs=1e-15)
    assert (axis.max_speed or math.inf) == plant.drive.max_speed
    assert axis.max_torque == pytest.approx(plant.drive.current_limit * plant.winding.torque_constant)
    assert axis.rated_torque == (values["motor.rated_torque"] or None)


def test_an_unset_inductance_is_the_resistance_times_one_millisecond() -> None:
    """``motor.inductance = 0`` (the paper gives none) is the estimate ``L = R x 1 ms``: an
    electrical time constant ``L/R`` of 1 ms; a value set is taken as it is."""
    values = record_values(load_plant(PLANTS / "cartesian_axis.toml"))
    assert values["motor.inductance"] == 0.0 and values["motor.resistance"] == 3.65
    estimated = Drivetrain(DrivetrainParameters("belt", values)).winding
    assert estimated.inductance / estimated.resistance == pytest.approx(1e-3, rel=1e-15, abs=0.0)
    given = Drivetrain(DrivetrainParameters("belt", values | {"motor.inductance": 2e-3})).winding
    assert given.inductance == 2e-3


def test_a_swept_axis_model_is_the_axis_model_of_each_point() -> None:
    """Values as arrays (a design sweep) give, point by point, the axis model of the scalars; a
    motor limit of 0 is inf there, None for one plant and for a sweep none of whose points has it."""
    values = record_values(load_plant(PLANTS / "index_table.toml"))
    swept = {
        **values,
        "motor.max_torque": np.array([0.0, 0.8, 6.0]),  # N m
        "load.unbalance": np.array([0.2, 0.8, 0.0]),
        "load.unbalance_angle": np.array([0.3, -1.0, 0.0]),
    }
    model = axis_model("gear", swept)
    for n in range(3):
        point = axis_model("gear", {name: np.asarray(v)[n] if np.ndim(v) else v for name, v in swept.items()})
        assert float(model.gravity(0.5)[n]) == pytest.approx(float(point.gravity(0.5)), rel=1e-15, abs=0.0)
        assert model.max_torque[n] == (point.max_torque or math.inf)  # type: ignore[index]
    assert axis_model("gear", values | {"motor.max_torque": 0.0}).max_torque is None
    assert axis_model("gear", swept | {"motor.rated_torque": np.zeros(3)}).rated_torque is None


def test_the_fmu_parameters_and_the_record_give_one_axis_model() -> None:
    """The FMU's parameter values (every parameter, defaults filled) and the record's values give
    the same closed-form energy (both pass through ``axis_model``; that it is the simulated
    plant's load side is the load-side test's)."""
    record = load_plant(PLANTS / "servo_bench_planetary.toml")
    axis = DrivetrainParameters("gear", record_values(record)).axis()
    move = get_law("trapezoidal").plan(1.0, 3.0, 1.0)
    assert move_energy(move_coefficients(axis), move) == pytest.approx(
        move_energy(move_coefficients(record.axis()), move), rel=1e-15
    )
