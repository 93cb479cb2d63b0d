"""Machines on one DC bus: records, cycles, the bus closed form, the schedule optimiser.

The bus closed form (Chebyshev interpolants, eigenvalue roots, antiderivative events) is checked
against a fine simulation of the same powers written independently: 3-point Gauss-Legendre on a
10 us grid through every axis's breakpoints, each interval where the bus power changes sign
split at its root by bisection, and the capacitor clipped step by step, cycle after cycle to the
steady state.
"""

from __future__ import annotations

import json
import math
import time
import tomllib
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

import servo_energy.bus_batch as bus_batch_module
import servo_energy.bus_cycle as bus_cycle_module
import servo_energy.schedule as schedule_module
from conftest import cli
from machine_cases import CYCLE, one_axis_cycle, random_cycle, with_axis_plant, with_profile
from servo_energy.bus_batch import bus_cycles
from servo_energy.bus_cycle import (
    NODES,
    AxisTimeline,
    BusCycle,
    PlacedMove,
    _largest,
    _roots_inside,
    bus_cycle,
    bus_power,
    chopper_free_capacity,
    cycle_cuts,
    evaluate,
    placed_moves,
    timelines,
)
from servo_energy.coefficients import round_trip
from servo_energy.drive.components import DcBus
from servo_energy.drive.parameters import DEFAULTS, record_values
from servo_energy.energy import Peaks, motor_peaks
from servo_energy.errors import InputError, ScenarioError
from servo_energy.laws import get_law
from servo_energy.machine import MachineBus, MachineRecordError, load_machine
from servo_energy.machine_cycle import MachineCycle, Schedule, load_machine_cycle
from servo_energy.piecewise import holding_torque, resting_power
from servo_energy.plant_record import load_plant
from servo_energy.regeneration import BusModel, cycle_energy
from servo_energy.scenario import MAX_STEPS
from servo_energy.schedule import (
    CHUNK,
    FINAL_STEP,
    REFINED,
    SCREEN_CELLS,
    ScheduleResult,
    _blocks,
    _cell_bus,
    _cell_objective,
    _grid,
    _move_cost,
    _start_cells,
    fitted,
    optimise_schedule,
    own_optimum,
    place,
    screen,
    shortest_durations,
    within_rated_torque,
)
from servo_energy.schedule_output import PLANS

ROOT = Path(__file__).resolve().parents[1]
GANTRY = ROOT / "plants" / "cartesian_gantry.toml"
BUS_KEYS = ("capacitance", "supply_voltage", "supply_resistance", "chopper_on", "chopper_resistance")


def fine_simulation(
    axes: list[AxisTimeline],
    period: float,
    bus: MachineBus,
    step: float = 1e-5,
    events: list[tuple[float, float]] | None = None,
    cycles: int | None = None,
) -> tuple[float, float, float, float]:
    """``(grid, chopper, peak grid power, peak chopper power)`` per cycle in the steady state, or
    the mean (and the largest peaks) of ``cycles`` cycles from an empty capacitor, integrated
    numerically (3-point Gauss-Legendre on each interval; the peaks sampled at the intervals'
    middles)."""
    edges = np.unique(
        np.clip(
            np.concatenate([np.arange(0.0, period, step), [period], *(a.breakpoints() for a in axes)]),
            0,
            period,
        )
    )

    def power(t: np.ndarray) -> np.ndarray:
        return sum((a.dc_power(t) for a in axes), np.zeros(np.shape(t)))

    lo, hi = edges[:-1], edges[1:]
    inset = 1e-13 * (hi - lo)
    p_lo, p_hi = power(lo + inset), power(hi - inset)
    change = np.nonzero((p_lo > 0.0) != (p_hi > 0.0))[0]
    a, b, fa = lo[change] + inset[change], hi[change] - inset[change], p_lo[change]
    for _ in range(60):  # bisection, vectorised over the intervals that change sign
        middle = 0.5 * (a + b)
        same = (power(middle) > 0.0) == (fa > 0.0)
        a, b = np.where(same, middle, a), np.where(same, b, middle)
    edges = np.sort(np.concatenate([edges, 0.5 * (a + b)]))
    lo, hi = edges[:-1], edges[1:]
    keep = hi > lo
    middle, half = 0.5 * (lo[keep] + hi[keep]), 0.5 * (hi[keep] - lo[keep])
    offset = math.sqrt(0.6) * half  # 3-point Gauss-Legendre: the ends, where P may jump, are not used
    energies = (
        half / 9.0 * (5.0 * power(middle - offset) + 8.0 * power(middle) + 5.0 * power(middle + offset))
    )
    peak_candidates = power(middle)
    if bus.supply == "regenerative":
        eta = bus.supply_efficiency
        drawn = np.sum(np.maximum(energies, 0.0)) / eta
        return (
            float(drawn - eta * np.sum(np.maximum(-energies, 0.0))),
            0.0,
            float(np.max(peak_candidates) / eta),
            0.0,
        )
    capacity, stored = bus.storable_energy, 0.0
    previous = -1.0
    lows, widths = middle - half, 2.0 * half
    per_cycle = []  # (grid, chopper, peak, chopper peak) of each cycle
    for _ in range(cycles or 64):
        start, grid, chopper, peak, chopper_peak = stored, 0.0, 0.0, 0.0, 0.0
        found: list[tuple[float, float]] = []  # (time, level) where it empties or fills, interpolated
        for energy, p, low, width in zip(
            energies.tolist(), peak_candidates.tolist(), lows, widths, strict=True
        ):
            if energy > 0.0:
                supplied = max(energy - stored, 0.0)
                if 0.0 < stored < energy:
                    found.append((low + width * stored / energy, 0.0))
                stored = max(stored - energy, 0.0)
                grid += supplied
                if supplied > 0.0:
                    peak = max(peak, p)
            else:
                burnt = max(stored - energy - capacity, 0.0)
                if stored < capacity < stored - energy:
                    found.append((low + width * (capacity - stored) / -energy, capacity))
                stored = min(stored - energy, capacity)
                chopper += burnt
                if burnt > 0.0:
                    chopper_peak = max(chopper_peak, -p)
        per_cycle.append((grid, chopper, peak, chopper_peak))
        if cycles is None and abs(stored - start) <= 1e-12 * capacity and previous >= 0.0:
            break
        previous = start
    if events is not None:
        events.extend(found)
    if cycles is not None:
        grids, choppers, peaks, chopper_peaks = zip(*per_cycle, strict=True)
        return sum(grids) / cycles, sum(choppers) / cycles, max(peaks), max(chopper_peaks)
    return grid, chopper, peak, chopper_peak


@pytest.mark.parametrize(
    ("seed", "capacitance"),
    # (1, 5e-5): a 4 J capacitor that fills within the first of a segment's two pieces (0.888 s)
    [(1, 2.0e-4), (2, 5.5e-4), (3, 1.0e-3), (4, 3.0e-3), (5, 3.0e-4), (1, 5.0e-5)],
)
def test_bus_closed_form_equals_a_fine_simulation(seed: int, capacitance: float) -> None:
    cycle, schedule = random_cycle(seed, capacitance)
    exact = bus_cycle(cycle, schedule)
    events: list[tuple[float, float]] = []
    grid, chopper, peak, chopper_peak = fine_simulation(
        timelines(cycle, schedule), cycle.period, cycle.machine.bus, events=events
    )
    assert exact.grid == pytest.approx(grid, rel=1e-9)
    assert exact.chopper == pytest.approx(chopper, rel=1e-9, abs=1e-9 * grid)
    assert exact.peak_grid_power == pytest.approx(peak, rel=1e-3)  # the simulation's peaks are sampled
    assert exact.peak_chopper_power == pytest.approx(chopper_peak, rel=1e-3)
    levels = exact.levels[:, 1]
    capacity = cycle.machine.bus.storable_energy
    if capacitance < 1e-3:  # these small capacitors both fill and empty within the cycle
        assert np.any(levels >= capacity * (1 - 1e-12)) and np.any(levels <= 1e-12 * capacity)
        assert exact.chopper > 1.0
    # the instants it empties and fills: the closed form's roots, the simulation's interpolated steps
    found = [(t, level) for t, level in exact.levels.tolist() if level in (0.0, capacity)]
    for instant, level in events:
        nearest = min(found, key=lambda event: abs(event[0] - instant) + (event[1] != level))
        assert nearest[1] == level and nearest[0] == pytest.approx(instant, abs=2e-6)
    assert len(events) > 0 or capacitance > 1e-3
    assert exact.returned == 0.0  # a rectifier
    assert exact.cycles == 1 and exact.stored_end == exact.stored  # one cycle, periodic: bit for bit
    # every empty and fill instant is recorded, so between two levels strictly inside (0, E_max)
    # the capacitor changed by what the inverters took, -int P dt: the levels' times are theirs
    times = exact.levels[:, 0]
    assert np.all(np.diff(times) >= 0.0) and times[0] > 0.0 and times[-1] == cycle.period
    drawn = bus_power(timelines(cycle, schedule), cycle.period).cumulative(times)
    inner = (levels > 0.0) & (levels < capacity)
    between = inner[:-1] & inner[1:]
    assert np.count_nonzero(between) >= (5 if capacitance < 1e-4 else 10)  # 4 J: mostly empty or full
    assert np.diff(levels)[between] == pytest.approx(-np.diff(drawn)[between], rel=0.0, abs=1e-9 * capacity)


@pytest.mark.parametrize(
    ("series", "roots", "largest"),
    [
        ([3.0], [], 3.0),  # a constant: no root, its value
        ([0.2, 1.0], [-0.2], 1.2),  # 0.2 + x
        ([0.5, -2.0], [0.25], 2.5),  # 0.5 - 2 x: largest at x = -1
        ([0.0, 0.0, 1.0], [-(0.5**0.5), 0.5**0.5], 1.0),  # T2 = 2 x^2 - 1
        ([0.0, 4.0, 0.0, 1.0], [0.0], 5.0),  # 4 T1 + T3 = 4 x^3 + x: one real root
        ([0.0, 1.0, 0.0, 1.0], [-(0.5**0.5), 0.0, 0.5**0.5], 2.0),  # T1 + T3 = 4 x^3 - 2 x
    ],
)
def test_the_roots_and_largest_value_of_a_low_degree_series(
    series: list[float], roots: list[float], largest: float
) -> None:
    """The bus's kernels on Chebyshev series of degree 0 to 3 (a segment's ``P``, trimmed below
    rounding, may be of any degree down to 0): the real roots strictly inside (-1, 1) and the
    largest value on [-1, 1], in closed form."""
    c = np.array(series)
    assert _roots_inside(c, -1.0, 1.0) == pytest.approx(roots, abs=1e-15)
    assert _largest(c, -1.0, 1.0) == pytest.approx(largest, rel=1e-15)


@pytest.mark.parametrize("cycles", [1, 2, 5])
def test_the_mean_of_cycles_from_an_empty_capacitor_equals_a_fine_simulation(cycles: int) -> None:
    """As co-simulated: ``cycles`` cycles from an empty capacitor, their grid and chopper energy
    the mean per cycle and their peaks the largest; a rectifier returns nothing.  The capacitor
    holds 5.755 J at the steady cycle's start, which the grid supplies once, in the first cycle:
    ``grid = load + chopper + stored_end / cycles``, ``stored_end / cycles`` above the steady state."""
    cycle, schedule = random_cycle(2, 2.0e-4)
    found = bus_cycle(cycle, schedule, cycles=cycles)
    grid, chopper, peak, chopper_peak = fine_simulation(
        timelines(cycle, schedule), cycle.period, cycle.machine.bus, cycles=cycles
    )
    assert (found.cycles, found.returned, found.stored) == (cycles, 0.0, 0.0)
    assert found.grid == pytest.approx(grid, rel=1e-9)
    assert found.chopper == pytest.approx(chopper, rel=1e-9, abs=1e-9 * grid)
    assert found.peak_grid_power == pytest.approx(peak, rel=1e-3)
    assert found.peak_chopper_power == pytest.approx(chopper_peak, rel=1e-3)
    steady = bus_cycle(cycle, schedule)
    assert steady.stored == pytest.approx(5.755, abs=1e-3)
    assert found.stored_end == pytest.approx(steady.stored)
    assert found.grid == pytest.approx(found.load + found.chopper + found.stored_end / cycles, rel=1e-12)
    assert found.grid - steady.grid == pytest.approx(steady.stored / cycles, rel=1e-9)


@pytest.mark.parametrize(
    ("seed", "capacitance", "supply", "profile"),
    [
        (1, 2e-4, "rectifier", "trapezoidal"),
        (3, 1e-3, "rectifier", "trapezoidal"),
        (7, 5.5e-4, "regenerative", "trapezoidal"),
        (2, 3e-4, "rectifier", "cycloidal"),
        (4, 2e-4, "rectifier", "poly4567"),
        (5, 5.5e-4, "rectifier", "optimal"),
        (4, 3e-3, "rectifier", "cycloidal"),  # the capacitor covers the largest powers
        (6, 5e-5, "rectifier", "cycloidal"),  # 4 J: single pieces fill it from below half
        (8, 5.5e-4, "regenerative", "cycloidal"),
    ],
)
def test_the_vectorised_closed_form_equals_it_schedule_by_schedule(
    seed: int, capacitance: float, supply: str, profile: str
) -> None:
    """Many schedules at once (bus_batch): every energy, peak and axis figure as one by one, for
    the trapezoid's piecewise-quadratic power and the smooth laws' interpolants of high degree."""
    cycle, schedule = random_cycle(seed, capacitance, supply)
    assert_batch_equals_single(with_profile(cycle, profile), schedule, np.random.default_rng(seed), 12)


def test_the_vectorised_closed_form_of_a_machine_of_nanowatts() -> None:
    """The gantry frictionless, level and its moves 1e-6 as long: every power 1e-12 as large (at
    most about 1 nW).  Its interpolants are still converged and trimmed relative to its own largest
    power, as one by one (rel 1e-10), not against a fixed watt (against 1 W: 5e-7 off)."""
    cycle, schedule = random_cycle(3, 1e-3)
    for index, axis in enumerate(cycle.machine.axes):
        level = replace(axis.plant.load, incline=0.0, unbalance=0.0)
        plant = replace(
            axis.plant, load=level, friction=replace(axis.plant.friction, coulomb=0.0, viscous=0.0)
        )
        cycle = with_axis_plant(cycle, index, plant)
    cycle = replace(cycle, moves=tuple(replace(move, distance=1e-6 * move.distance) for move in cycle.moves))
    largest = bus_cycle(cycle, schedule).peak_grid_power
    assert 1e-10 < largest < 1e-9
    assert_batch_equals_single(with_profile(cycle, "cycloidal"), schedule, np.random.default_rng(3), 8)


def regenerative_from_file(tmp_path: Path, seed: int) -> tuple[MachineCycle, Schedule]:
    """``random_cycle(seed, 5.5e-4)`` on the gantry with a regenerative supply (efficiency 0.9)
    read from its file: the supply's kind a string parsed from TOML, not the literal."""
    path = tmp_path / "machine.toml"
    path.write_text(
        _gantry_text(tmp_path).replace(
            'supply = "rectifier"', 'supply = "regenerative"\nsupply_efficiency = 0.9'
        )
    )
    cycle, schedule = random_cycle(seed, 5.5e-4)
    return cycle.with_machine(load_machine(path)), schedule


def test_the_vectorised_closed_form_of_a_regenerative_machine_read_from_its_file(tmp_path: Path) -> None:
    cycle, schedule = regenerative_from_file(tmp_path, 8)
    assert_batch_equals_single(with_profile(cycle, "cycloidal"), schedule, np.random.default_rng(8), 6)


def assert_batch_equals_single(
    cycle: MachineCycle, schedule: Schedule, rng: np.random.Generator, count: int
) -> None:
    """``bus_cycles`` of ``count`` random placements of ``schedule``'s durations against
    ``bus_cycle`` of each (rel 1e-10)."""
    starts, fits = place(cycle, schedule.durations, rng.uniform(0.0, 1.0, (count, len(cycle.moves))))
    assert np.count_nonzero(fits) >= 2
    batch = bus_cycles(cycle, starts[fits], schedule.durations)
    for row, starts_row in enumerate(starts[fits]):
        single = bus_cycle(cycle, Schedule(starts_row, schedule.durations))
        scale = single.grid
        for name in ("grid", "chopper", "load", "stored", "peak_grid_power", "peak_chopper_power"):
            reference = getattr(single, name)
            assert getattr(batch, name)[row] == pytest.approx(reference, rel=1e-10, abs=1e-12 * scale), name
        for name in ("motor", "consumed", "dc", "rms_torque"):
            expected = [getattr(axis, name) for axis in single.axes]
            assert getattr(batch, name)[row] == pytest.approx(expected, rel=1e-10), name


def with_unbalanced_axis(index: int, distances: tuple[float, ...]) -> tuple[MachineCycle, Schedule]:
    """The gantry with axis ``index`` on the index table's motor and unbalanced fixture (0.8 kg m)
    at 1:1, lossless, its moves turning ``distances`` rad (summing to 0: the cycle comes back)."""
    cycle, schedule = random_cycle(1, 2e-4)
    table = load_plant(ROOT / "plants" / "index_table.toml")
    plant = replace(
        table,
        transmission=replace(table.transmission, ratio=1.0, efficiency=1.0),
        load=replace(table.load, mass_or_inertia=1e-3),
    )
    cycle = with_axis_plant(cycle, index, plant)
    turns = iter(distances)
    moves = tuple(replace(move, distance=next(turns)) if move.axis == index else move for move in cycle.moves)
    return replace(cycle, moves=moves), schedule


def spinning_unbalance(turned: float) -> tuple[MachineCycle, Schedule]:
    """X on that unbalanced direct drive turning ``turned`` rad out and back: gravity ``U cos q``
    swings so often within one segment that its degree-23 interpolant has not converged, and the
    bus closed form halves it."""
    return with_unbalanced_axis(0, (turned, -turned))


def test_the_vectorised_closed_form_holds_an_unbalanced_axis_where_each_move_leaves_it() -> None:
    """Z stops at -3, -2 and -4 rad between its moves, each with its own holding torque
    ``U g cos q``: the holding powers in the order the moves leave it (read backwards they differ)."""
    cycle, schedule = with_unbalanced_axis(2, (-3.0, 1.0, -2.0, 4.0))
    assert_batch_equals_single(cycle, schedule, np.random.default_rng(9), 3)


def test_an_axis_without_moves_holds_its_load_at_its_origin() -> None:
    """An idle axis (no move in the cycle) rests at 0 all period: an unbalanced arm holds
    ``U g cos 0`` and takes ``R (tau / Kt)^2`` at every instant."""
    cycle, _ = with_unbalanced_axis(2, (-3.0, 1.0, -2.0, 4.0))
    spec = cycle.machine.axes[2]
    axis = spec.model()
    idle = AxisTimeline("idle", axis, spec.inverter_efficiency, [])
    torque = float(holding_torque(axis, 0.0))
    assert idle.hold_torques.tolist() == [torque] and abs(torque) > 1.0
    expected = float(resting_power(axis, torque))
    times = np.linspace(0.0, cycle.period, 9)
    assert idle.motor_power(times) == pytest.approx(np.full(9, expected), rel=1e-15, abs=0.0)


def test_an_unbalanced_axis_holds_its_load_where_each_move_leaves_it() -> None:
    """Z turns -3, +1, -2 and +4 rad from 0, so it rests at 0, -3, -2, -4 and 0 rad (by hand), each
    rest holding ``U g cos q`` and taking ``R (tau / Kt)^2`` at every instant of it."""
    cycle, schedule = with_unbalanced_axis(2, (-3.0, 1.0, -2.0, 4.0))
    z = timelines(cycle, schedule)[2]
    held = [float(holding_torque(z.axis, q)) for q in (0.0, -3.0, -2.0, -4.0, 0.0)]
    assert z.hold_torques == pytest.approx(held, rel=1e-15, abs=0.0)
    assert len({round(torque, 6) for torque in held}) == 4  # cos 0, cos 3, cos 2 and cos 4 differ
    rests = zip([0.0, *(m.end for m in z.moves)], [*(m.start for m in z.moves), cycle.period], strict=True)
    for (begin, end), torque in zip(rests, held, strict=True):
        if end > begin:
            inside = np.linspace(begin, end, 5)[1:-1]
            assert z.motor_torque(inside) == pytest.approx(np.full(3, torque), rel=1e-15, abs=0.0)
            expected = float(resting_power(z.axis, torque))
            assert z.motor_power(inside) == pytest.approx(np.full(3, expected), rel=1e-15, abs=0.0)


def very_viscous_optimal(viscous: float) -> tuple[MachineCycle, Schedule]:
    """The gantry with Y's guide ``viscous`` N s/m and its moves on the optimal law: ``w T / 2``
    in the hundreds, where evaluating its scaled exponentials leaves noise of about 1e-12 of
    ``P`` on the segments at the move's ends."""
    cycle, schedule = random_cycle(1, 2e-4)
    y = cycle.machine.axes[1].plant
    cycle = with_axis_plant(cycle, 1, replace(y, friction=replace(y.friction, viscous=viscous)))
    return with_profile(cycle, "optimal", axis=1), schedule


def cut_count(axes: list[AxisTimeline], period: float) -> int:
    """The segments the bus closed form starts from, before any halving."""
    return len(cycle_cuts(axes, period)) - 1


def assert_equals_fine_simulation(cycle: MachineCycle, schedule: Schedule) -> None:
    """The bus closed form's grid and chopper energy against the fine simulation (rel 1e-9)."""
    exact = bus_cycle(cycle, schedule)
    grid, chopper, _, _ = fine_simulation(timelines(cycle, schedule), cycle.period, cycle.machine.bus)
    assert exact.grid == pytest.approx(grid, rel=1e-9, abs=0.0)
    assert exact.chopper == pytest.approx(chopper, rel=1e-9, abs=1e-12 * grid)


def test_a_segment_whose_interpolant_has_not_converged_is_halved() -> None:
    """6000 rad per move: about 590 segments are halved, and the bus still equals the fine
    simulation."""
    cycle, schedule = spinning_unbalance(6000.0)
    axes = timelines(cycle, schedule)
    assert len(bus_power(axes, cycle.period).a) > cut_count(axes, cycle.period) + 100
    assert_equals_fine_simulation(cycle, schedule)


def test_every_halved_interpolant_equals_the_power_inside_its_segment() -> None:
    """24 000 rad per move: the axis's own cuts (256 per phase) lie about 31 rad apart, five turns
    of the unbalance's ``U g cos q`` each, which no degree-23 interpolant resolves (unhalved, 3e-5
    of the largest power off). Halved, each segment's interpolant equals ``P = sum_k p_dc,k`` at
    random times inside it to 1e-13 of the largest power, ``TAIL`` (what the peak grid power and
    every root and fill instant are taken from; 9e-15 measured)."""
    cycle, schedule = spinning_unbalance(24000.0)
    axes = timelines(cycle, schedule)
    power = bus_power(axes, cycle.period)
    x = np.random.default_rng(3).uniform(-1.0, 1.0, (len(power.a), 5))
    t = 0.5 * (power.a + power.b)[:, None] + 0.5 * (power.b - power.a)[:, None] * x
    exact = sum(axis.dc_power(t.ravel()) for axis in axes).reshape(t.shape)
    interpolant = np.einsum(
        "skn,sn->sk", np.polynomial.chebyshev.chebvander(x, NODES - 1), power.coefficients
    )
    assert np.max(np.abs(interpolant - exact)) < 1e-13 * power.scale


def test_the_last_halving_allowed_leaves_segments_and_interpolants_matched(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With halvings still wanted when no more are allowed (here none), the interpolants returned are
    those of the segments returned, and the bus still equals the fine simulation (the loop used to
    halve the segments once more after their last interpolation: every piece on the wrong times)."""
    monkeypatch.setattr(bus_cycle_module, "MAX_HALVINGS", 0)
    monkeypatch.setattr(bus_batch_module, "MAX_HALVINGS", 0)
    cycle, schedule = spinning_unbalance(6000.0)
    power = bus_power(timelines(cycle, schedule), cycle.period)
    assert len(power.a) == len(power.b) == len(power.coefficients)
    assert_equals_fine_simulation(cycle, schedule)
    assert_batch_equals_single(cycle, schedule, np.random.default_rng(6), 2)


def test_halving_stops_at_the_rounding_noise_of_the_power() -> None:
    """A segment whose coefficients stopped decaying is not halved: the very viscous optimal law
    needs no halving (one halved at every step made 292 819 segments at the 24th, a hang), and
    its bus equals the fine simulation."""
    cycle, schedule = very_viscous_optimal(3.0e4)
    axes = timelines(cycle, schedule)
    assert len(bus_power(axes, cycle.period).a) == cut_count(axes, cycle.period)
    assert_equals_fine_simulation(cycle, schedule)


@pytest.mark.parametrize(
    ("build", "argument"),
    [(spinning_unbalance, 6000.0), (very_viscous_optimal, 3.0e4)],
    ids=["halved", "noise"],
)
def test_the_vectorised_closed_form_halves_as_one_by_one(
    build: Callable[[float], tuple[MachineCycle, Schedule]], argument: float
) -> None:
    """bus_batch on the two cases above: halving a segment where any schedule needs it, and not
    at the noise, it equals bus_cycle schedule by schedule."""
    cycle, schedule = build(argument)
    assert_batch_equals_single(cycle, schedule, np.random.default_rng(6), 2)


@pytest.mark.parametrize("profile", ["trapezoidal", "cycloidal"])
def test_the_chopper_peak_where_a_deceleration_fills_the_capacitor_from_below_half(profile: str) -> None:
    """X alone on 50 uF (4 J): its decelerations start below half full and fill the capacitor
    partway through. The chopper's peak is the largest power from that instant on (on the
    trapezoid the power at it), against the fine simulation and the vectorised form."""
    cycle, schedule = one_axis_cycle(5e-5, profile)
    exact = bus_cycle(cycle, schedule)
    bus = cycle.machine.bus
    grid, chopper, _, chopper_peak = fine_simulation(timelines(cycle, schedule), cycle.period, bus)
    assert exact.grid == pytest.approx(grid, rel=1e-9, abs=0.0)
    assert exact.chopper == pytest.approx(chopper, rel=1e-9, abs=0.0) and exact.chopper > 1.0
    assert exact.peak_chopper_power == pytest.approx(chopper_peak, rel=1e-3)
    capacity = bus.storable_energy
    levels = exact.levels[:, 1]
    assert np.any(levels[np.roll(levels, -1) == capacity] < 0.5 * capacity)  # filled from below half
    assert_batch_equals_single(cycle, schedule, np.random.default_rng(3), 4)


@pytest.mark.parametrize(
    ("scale", "capacitance", "supply"),
    [(0.005, 5e-5, "rectifier"), (0.005, 5e-5, "regenerative"), (0.6, 1e-6, "rectifier")],
)
def test_the_peaks_in_pieces_of_under_a_joule(scale: float, capacitance: float, supply: str) -> None:
    """X alone moving 1.25 mm (the largest grid power in a piece of under 1 J: Y and Z's 14 W or so of
    holding over a short segment) or 0.15 m onto 1 uF (each piece the chopper burns under 1 J):
    the peaks, against the fine simulation and the vectorised form. A piece counts by its sign,
    whatever its size."""
    cycle, schedule = one_axis_cycle(capacitance, "trapezoidal", scale, supply)
    exact = bus_cycle(cycle, schedule)
    events: list[tuple[float, float]] = []
    grid, chopper, peak, chopper_peak = fine_simulation(
        timelines(cycle, schedule), cycle.period, cycle.machine.bus, events=events
    )
    assert exact.grid == pytest.approx(grid, rel=1e-9, abs=0.0)
    assert exact.chopper == pytest.approx(chopper, rel=1e-9, abs=1e-12 * grid)
    assert exact.peak_grid_power == pytest.approx(peak, rel=1e-3, abs=0.0)
    assert exact.peak_chopper_power == pytest.approx(chopper_peak, rel=1e-3, abs=0.0)
    # each instant the capacitor fills, with less than 1 J of room before, is recorded
    capacity = cycle.machine.bus.storable_energy
    times, levels = exact.levels[:, 0], exact.levels[:, 1]
    filled = times[1:][(levels[1:] == capacity) & (levels[:-1] < capacity)]
    fills = [instant for instant, level in events if level > 0.0]
    assert len(fills) == len(filled) and (len(fills) > 0) == (capacitance == 1e-6)  # 0.08 J: it fills
    assert filled == pytest.approx(fills, abs=2e-6)
    assert_batch_equals_single(cycle, schedule, np.random.default_rng(5), 4)


def test_regenerative_supply_equals_a_fine_simulation() -> None:
    cycle, schedule = random_cycle(7, 5.5e-4, supply="regenerative")
    exact = bus_cycle(cycle, schedule)
    grid, _, peak, _ = fine_simulation(timelines(cycle, schedule), cycle.period, cycle.machine.bus)
    assert exact.grid == pytest.approx(grid, rel=1e-9)
    assert exact.chopper == 0.0 and exact.returned > 1.0
    assert np.all(exact.levels[:, 1] == 0.0) and exact.stored == 0.0 and exact.stored_end == 0.0
    assert exact.peak_chopper_power == 0.0 and exact.cycles == 1
    assert exact.peak_grid_power == pytest.approx(peak, rel=1e-3)


@pytest.mark.parametrize("seed", [1, 3])
def test_the_machine_balances(seed: int) -> None:
    """grid - chopper = the inverters' DC energy (+ the capacitor's change): each axis's DC energy
    is its motor's plus its inverter's loss, at the inverter efficiency both ways."""
    cycle, schedule = random_cycle(seed, 5.5e-4)
    for cycles in (None, 3):
        found = bus_cycle(cycle, schedule, cycles)
        assert abs(found.balance_residual) <= 1e-9 * found.grid
        assert found.load == pytest.approx(sum(a.dc for a in found.axes), rel=1e-11)
    for axis, spec in zip(found.axes, cycle.machine.axes, strict=True):
        eta = spec.inverter_efficiency
        regenerated = axis.consumed - axis.motor
        assert axis.dc == pytest.approx(axis.consumed / eta - eta * regenerated, rel=1e-11)


LAWS = [
    ("ballscrew_z.toml", "trapezoidal", 0.2),
    ("ballscrew_z.toml", "cycloidal", 0.2),
    ("ballscrew_z.toml", "poly345", 0.2),
    ("index_table.toml", "trapezoidal", 1.0),
    ("index_table.toml", "optimal", 1.0),
    ("cartesian_axis.toml", "cycloidal", 0.25),
]


@pytest.mark.parametrize(("record", "profile", "distance"), LAWS)
def test_a_single_axis_machine_is_todays_single_axis(record: str, profile: str, distance: float) -> None:
    """One axis doing the round trip on its own bus: today's piecewise bus policy and net energy."""
    plant = load_plant(ROOT / "plants" / record)
    axis, values = plant.axis(), record_values(plant)
    law = get_law(profile, round_trip(axis))
    duration, dwell = 1.1, 0.4
    ramp = duration / 3 if law.has_ramp_times else None
    move = law.plan(distance, duration, ramp, ramp)
    today = cycle_energy(axis, move, dwell)
    model = BusModel.from_values(values)
    bus = MachineBus(
        "rectifier", DcBus(**{k: values.get(f"dc_bus.{k}", DEFAULTS[f"dc_bus.{k}"]) for k in BUS_KEYS})
    )
    period = 2.0 * (duration + dwell)
    placed = [PlacedMove(move, 1, 0.0, 0.0), PlacedMove(move, -1, distance, duration + dwell)]
    machine = evaluate([AxisTimeline("a", axis, model.inverter_efficiency, placed)], period, bus)
    grid, chopper = today.bus(model)
    assert machine.grid == pytest.approx(float(grid), rel=1e-11)
    assert machine.chopper == pytest.approx(float(chopper), rel=1e-9, abs=1e-11)
    assert machine.axes[0].motor == pytest.approx(float(today.net), rel=1e-11)
    assert machine.axes[0].consumed == pytest.approx(float(today.consumed), rel=1e-11)
    assert machine.axes[0].rms_torque == pytest.approx(float(today.rms_torque), rel=1e-11)


def nearly_lossless(cycle: MachineCycle) -> MachineCycle:
    """``cycle``'s machine with 1e-4 of each motor's resistance, no friction, lossless
    transmissions and inverters."""
    axes = []
    for spec in cycle.machine.axes:
        plant = spec.plant
        plant = replace(
            plant,
            motor=replace(plant.motor, resistance=1e-4 * plant.motor.resistance),
            friction=replace(plant.friction, coulomb=0.0, viscous=0.0),
            transmission=replace(plant.transmission, efficiency=1.0),
        )
        axes.append(replace(spec, plant=plant, inverter_efficiency=1.0))
    return cycle.with_machine(replace(cycle.machine, axes=tuple(axes)))


@pytest.mark.parametrize("lossless", [False, True])
def test_chopper_free_capacitance(lossless: bool) -> None:
    """The least capacitor on which the steady state burns nothing: none at it, some 0.1 % below.
    Also for a nearly lossless machine, whose cycle draws only about 8 mJ more than it returns
    (281 J, 170 J of it burnt on 0.55 mF): finite all the same (it is infinite only where a cycle
    returns more than it draws)."""
    cycle, schedule = random_cycle(2, 5.5e-4)
    if lossless:
        cycle = nearly_lossless(cycle)
        steady = bus_cycle(cycle, schedule)
        assert 0.0 < steady.load < 1e-2 and steady.chopper > 100.0  # J: 281 J returned, 170 J burnt
    capacity = chopper_free_capacity(cycle, schedule)
    span = cycle.machine.bus.bus.chopper_on**2 - cycle.machine.bus.bus.supply_voltage**2
    for factor, burns in ((1.0 + 1e-6, False), (1.0 - 1e-3, True)):
        found = bus_cycle(cycle.with_bus(capacitance=2 * capacity * factor / span), schedule)
        assert (found.chopper > 1e-9) == burns


def small_cycle(tmp_path: Path, objective: str = "grid") -> MachineCycle:
    """Two axes of the gantry, three moves free in start, fixed durations: a grid brute force can
    cover; its ``objective`` as the file gives it."""
    text = CYCLE.read_text().replace('objective = "grid"', f'objective = "{objective}"')
    moves = text.split("[[move]]")
    keep = [moves[0]] + [
        m for m in moves[1:] if '"y"' in m.split("profile")[0] or '"z"' in m.split("profile")[0]
    ]
    body = "[[move]]".join(keep).replace('after = ["x_out", "y_out"]', 'after = ["y_out"]')
    body = body.replace('after = ["x_back", "y_back"]', 'after = ["y_back"]')
    body = "\n".join(line for line in body.splitlines() if not line.startswith("bounds"))
    path = tmp_path / "small.toml"
    path.write_text(body.replace('machine = "../plants/', f'machine = "{ROOT / "plants"}/'))
    return load_machine_cycle(path)


@pytest.mark.parametrize("objective", ["chopper", "peak"])
def test_the_other_objectives(tmp_path: Path, objective: str) -> None:
    """Minimising the chopper energy or the peak grid power (the objective read from the file):
    never worse than the program; the saving against it in the objective's unit and in %; a
    peak's in W, with no energy per year, the chopper's also in kWh per year (4000 h of 4.8 s
    cycles)."""
    cycle = small_cycle(tmp_path, objective)
    result = optimise_schedule(cycle, 2048)
    assert_a_local_optimum(cycle, result)
    before = result.programmed.bus.objective(objective)
    after = result.scheduled.bus.objective(objective)
    assert after <= before + 1e-9
    saving = result.saving(result.programmed)
    assert saving["unit"] == ("W" if objective == "peak" else "J per cycle")
    assert saving["per_cycle"] == pytest.approx(before - after, rel=1e-12, abs=0.0)
    assert saving["percent"] == pytest.approx(100.0 * (before - after) / before, rel=1e-12, abs=1e-12)
    if objective == "peak":  # here no schedule found has a lower peak than the program
        assert "kWh_per_year" not in saving
    else:
        assert before - after > 0.01
        year = (before - after) * 4000.0 * 3600.0 / 4.8 / 3.6e6
        assert saving["kWh_per_year"] == pytest.approx(year, rel=1e-12, abs=0.0)


def test_a_saving_against_nothing_is_zero_percent(tmp_path: Path) -> None:
    """The chopper energy minimised on a 50 mF bus, which burns nothing whatever the schedule:
    0 J saved, 0 % (not a division by zero, nor any other number)."""
    cycle = small_cycle(tmp_path, "chopper")
    result = optimise_schedule(cycle.with_bus(capacitance=0.05), 256)
    saving = result.saving(result.programmed)
    assert result.programmed.bus.chopper == 0.0 and saving["per_cycle"] == 0.0
    assert saving["percent"] == 0.0 and saving["kWh_per_year"] == 0.0


def screened_and_exact(
    cycle: MachineCycle, durations: np.ndarray, schedules: int, best: int
) -> list[tuple[float, float]]:
    """The screen's ``best`` of ``schedules`` at 2048 cells: each one's screened objective beside
    its exact one (the bus closed form at its starts)."""
    fractions, values, _ = screen(cycle, durations, schedules, cells=2048)
    pairs = []
    for f, value in zip(fractions[:best], values[:best], strict=True):
        starts, _ = place(cycle, durations, f)
        pairs.append((float(value), bus_cycle(cycle, Schedule(starts, durations)).objective(cycle.objective)))
    return pairs


@pytest.mark.parametrize(("objective", "tolerance"), [("grid", 2e-3), ("chopper", 5e-3)])
def test_the_screen_agrees_with_the_exact_closed_form(
    tmp_path: Path, objective: str, tolerance: float
) -> None:
    """The screen's five best of the small cycle against the exact form, its objective read from
    the file (the chopper's within 5e-3: about 100 J burnt, the screen 2.8e-3 under it)."""
    cycle = small_cycle(tmp_path, objective)
    for value, exact in screened_and_exact(cycle, cycle.programmed.durations, 4096, 5):
        assert value == pytest.approx(exact, rel=tolerance, abs=0.0)


def test_the_screen_holds_an_unbalanced_axis_where_each_move_leaves_it() -> None:
    """Z unbalanced, stopping at -3, -2 and -4 rad, each stop with its own holding power: the
    screen's five best against the exact form within 1e-4 (they agree to 1.3e-5)."""
    cycle, schedule = with_unbalanced_axis(2, (-3.0, 1.0, -2.0, 4.0))
    for value, exact in screened_and_exact(cycle, schedule.durations, 2048, 5):
        assert value == pytest.approx(exact, rel=1e-4, abs=0.0)


def test_the_optimiser_beats_brute_force(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """On a grid brute force evaluates exactly, the optimiser's schedule is at least as good; the
    exact evaluations it reports are the bus closed forms it ran (less the program's and the own
    optimum's, counted and timed by a wrapper around the real one), and the screen's and the
    refinement's seconds it reports lie within the times between them."""
    cycle = small_cycle(tmp_path)
    durations = cycle.programmed.durations
    n = len(cycle.moves)
    rng = np.random.default_rng(5)
    grid = rng.uniform(0.0, 1.0, (300, n))
    grid[:, : n // 2] = np.round(grid[:, : n // 2] * 4) / 4
    starts, fits = place(cycle, durations, grid)
    brute = min(bus_cycle(cycle, Schedule(s, durations)).grid for s in starts[fits])
    closed_forms: list[tuple[float, float]] = []  # when each began and ended (perf_counter, s)

    def counted(cycle: MachineCycle, schedule: Schedule) -> BusCycle:
        began = time.perf_counter()
        bus = bus_cycle(cycle, schedule)
        closed_forms.append((began, time.perf_counter()))
        return bus

    monkeypatch.setattr(schedule_module, "bus_cycle", counted)
    result = optimise_schedule(cycle, 4096)
    ended = time.perf_counter()
    assert result.evaluations == len(closed_forms) - 2 > 10
    # the screen runs between the own optimum's closed form and the refinement's first
    (_, own_ended), (refine_began, _) = closed_forms[1], closed_forms[2]
    assert 0.0 < result.screen_seconds <= refine_began - own_ended
    assert closed_forms[-1][1] - refine_began <= result.refine_seconds <= ended - own_ended
    assert_a_local_optimum(cycle, result)
    assert result.scheduled.bus.grid <= brute + 1e-9
    assert result.scheduled.bus.grid <= result.programmed.bus.grid + 1e-9
    assert bool(cycle.feasible(result.scheduled.schedule))
    assert within_rated_torque(cycle, result.scheduled.bus)


def assert_a_local_optimum(cycle: MachineCycle, result: ScheduleResult) -> None:
    """The refinement's end: no schedule one last step away (``FINAL_STEP`` of a start fraction's
    range, or of a free duration's ``[shortest, max]``, each coordinate and sign alone) that fits and keeps
    the rated torques is better, exactly, by more than 1e-12."""
    fractions, durations = result.fractions, result.scheduled.schedule.durations
    value = result.scheduled.bus.objective(cycle.objective)
    free = [k for k, move in enumerate(cycle.moves) if move.bounds is not None]
    neighbours = []
    for k in range(len(cycle.moves)):
        for sign in (1.0, -1.0):
            moved = fractions.copy()
            moved[k] = min(1.0, max(0.0, moved[k] + sign * FINAL_STEP))
            neighbours.append((moved, durations))
    for k in free:
        low, high = result.shortest[k], cycle.moves[k].bounds[1]  # type: ignore[index]
        for sign in (1.0, -1.0):
            longer = durations.copy()
            longer[k] = min(high, max(low, longer[k] + sign * (high - low) * FINAL_STEP))
            neighbours.append((fractions, longer))
    for moved, lasting in neighbours:
        starts, fits = place(cycle, lasting, moved)
        if bool(fits):
            neighbour = bus_cycle(cycle, Schedule(starts, lasting))
            if within_rated_torque(cycle, neighbour):
                assert neighbour.objective(cycle.objective) >= value * (1.0 - 1e-12)


def test_the_search_refines_a_start_between_the_screens_values(tmp_path: Path) -> None:
    """The index table and Z, 256 schedules screened (4 start fractions per move: 0, 1/3, 2/3,
    1): the table's first move is best started about 1/20 into its range, between them; the
    search ends there, at a local optimum, better than the screen's best taken exactly."""
    cycle = table_and_z_cycle(tmp_path)
    result = optimise_schedule(cycle, 256)
    assert_a_local_optimum(cycle, result)
    between = np.abs(result.fractions * 3.0 - np.round(result.fractions * 3.0)) > 1e-6
    assert between.any()
    fractions, _, _ = screen(cycle, result.scheduled.schedule.durations, 256)
    starts, _ = place(cycle, result.scheduled.schedule.durations, fractions[0])
    best_screened = bus_cycle(cycle, Schedule(starts, result.scheduled.schedule.durations)).grid
    assert result.scheduled.bus.grid < best_screened


def with_rated_torque(cycle: MachineCycle, axis: str, rated: float) -> MachineCycle:
    """``cycle`` with ``axis``'s motor rated ``rated`` N m (RMS)."""
    index = cycle.machine.index(axis)
    plant = cycle.machine.axes[index].plant
    return with_axis_plant(cycle, index, replace(plant, motor=replace(plant.motor, rated_torque=rated)))


def test_a_rated_torque_the_schedule_would_exceed_is_kept(tmp_path: Path) -> None:
    """A Z motor rated just above the programmed cycle's RMS torque: the schedule found keeps it."""
    cycle = small_cycle(tmp_path)
    programmed = bus_cycle(cycle, cycle.programmed)
    z = cycle.machine.index("z")
    rated = programmed.axes[z].rms_torque * 1.0001
    tight = with_rated_torque(cycle, "z", rated)
    result = optimise_schedule(tight, 2048)
    assert result.scheduled.bus.axes[z].rms_torque <= rated * (1 + 1e-12)
    assert within_rated_torque(tight, result.scheduled.bus)
    assert not within_rated_torque(
        tight,
        replace(
            programmed,
            axes=tuple(
                replace(a, rms_torque=rated * 1.01) if k == z else a for k, a in enumerate(programmed.axes)
            ),
        ),
    )


def test_a_rated_torque_only_longer_moves_keep_is_searched_for_from_the_own_optimum() -> None:
    """Y rated 0.1 % under its RMS torque with every move at its own optimum: every screened
    schedule shares those durations, so none keeps it (the RMS torque over a fixed period
    depends on the durations alone); the search must take its first schedule that does."""
    cycle = load_machine_cycle(CYCLE)
    unrated = optimise_schedule(cycle, 256)
    assert_a_local_optimum(cycle, unrated)  # its moves' durations free too
    own = unrated.own_optimum.bus
    y = cycle.machine.index("y")
    tight = with_rated_torque(cycle, "y", 0.999 * own.axes[y].rms_torque)
    result = optimise_schedule(tight, 256)
    assert within_rated_torque(tight, result.scheduled.bus)
    assert not within_rated_torque(tight, result.own_optimum.bus)
    assert bool(tight.feasible(result.scheduled.schedule))


def test_a_rated_torque_no_schedule_keeps_is_refused_naming_it() -> None:
    """Z rated at 0.3 of its RMS torque at the own optimum: an InputError naming the axis's rated
    torque and its RMS torque, not a failed assertion."""
    cycle = load_machine_cycle(CYCLE)
    own = optimise_schedule(cycle, 256).own_optimum.bus
    rms = own.axes[cycle.machine.index("z")].rms_torque
    with pytest.raises(InputError, match=r"axis z's RMS torque") as refused:
        optimise_schedule(with_rated_torque(cycle, "z", 0.3 * rms), 256)
    assert refused.value.field == "axis z motor.rated_torque" and refused.value.value == 0.3 * rms
    assert f"{rms:.6g} N m" in str(refused.value)


def test_the_shipped_gantry() -> None:
    machine = load_machine(GANTRY)
    assert [a.name for a in machine.axes] == ["x", "y", "z"]
    assert machine.bus.storable_energy == pytest.approx(0.5 * 5.5e-4 * (673.0**2 - 540.0**2))
    assert (
        machine.axes[0].plant.load.mass_or_inertia == 95.0
        and machine.axes[2].plant.transmission.kind == "screw"
    )
    cycle = load_machine_cycle(CYCLE)
    assert len(cycle.moves) == 8 and cycle.period == 4.8
    assert [m.direction for m in cycle.moves] == [1, 1, -1, 1, -1, -1, -1, 1]  # the distances' signs
    assert bool(cycle.feasible(cycle.programmed))
    # the programmed moves keep every axis's peak torque and speed
    assert np.all(shortest_durations(cycle) <= cycle.programmed.durations + 1e-12)


# an efficiency eta in (0, 1]: (TOML value, as the message shows it, why it is refused)
EFFICIENCIES_REFUSED = [
    *[(bad, bad, "in (0, 1]") for bad in ("0", "-0.5", "1.5", "1.0000001")],
    *[
        (bad, shown, "a finite number")
        for bad, shown in (("nan", "nan"), ("inf", "inf"), ("true", "True"), ('"x"', "'x'"))
    ],
]
X_AXIS = 'name = "x"\nplant = "cartesian_axis.toml"\ninverter_efficiency = 0.97'
BAD_MACHINES = [
    ("[[axis]]", "[[axes]]", "axes"),
    ('supply = "rectifier"', 'supply = "solar"', "dc_bus.supply"),
    ("chopper_on = 673.0", "chopper_on = 500.0", "dc_bus.chopper_on"),
    ("capacitance = 5.5e-4", "capacitance = -1.0", "dc_bus.capacitance"),
    ('name = "y"', 'name = "x"', "axis[1].name"),
    ('plant = "ballscrew_z.toml"', 'plant = "missing.toml"', "axis[2].plant"),
    (
        'inverter_efficiency = 0.97\n\n[[axis]]\nname = "y"',
        'inverter_efficiency = 1.5\n\n[[axis]]\nname = "y"',
        "axis[0].inverter_efficiency",
    ),
    ("mass = 20.0", "mass = -20.0", "load.mass"),
    ('name = "Cartesian gantry: X, Y and Z on one DC bus"', 'name = ""', "name = '': required"),
    ('name = "x"', 'name = "x y"', "axis[0].name = 'x y': required: an identifier"),
    ('name = "x"', "name = 5", "axis[0].name = 5: required: an identifier"),
    ('plant = "cartesian_axis.toml"', "plant = ''", "axis[0].plant = '': required: a plant record's path"),
    ('plant = "cartesian_axis.toml"', "plant = 5", "axis[0].plant = 5: required: a plant record's path"),
    *[
        (
            X_AXIS,
            X_AXIS.replace("0.97", bad),
            f"axis[0].inverter_efficiency = {shown}: must be {reason} (1)",
        )
        for bad, shown, reason in EFFICIENCIES_REFUSED
    ],
    ("capacitance = 5.5e-4", "capacitance = true", "dc_bus.capacitance = True: must be a finite number (F)"),
    ('supply = "rectifier"', 'supply = "rectifier"\nsupply_efficiency = 0.9', "only a regenerative supply"),
    *[
        (
            'supply = "rectifier"',
            f'supply = "regenerative"\nsupply_efficiency = {bad}',
            f"dc_bus.supply_efficiency = {shown}: must be {reason} (1)",
        )
        for bad, shown, reason in EFFICIENCIES_REFUSED
    ],
]


MACHINE = 'machine = "../plants/cartesian_gantry.toml"'
BAD_CYCLES = [
    ("period = 4.8", "period = -1", "period = -1: must be > 0"),
    ("period = 4.8", "period = inf", "period = inf: must be a finite number (s)"),
    ("period = 4.8", 'period = "long"', "period = 'long': must be a finite number (s)"),
    ("duty = 4000.0", "duty = true", "duty = True: must be a finite number (h per year)"),
    ("duty = 4000.0", "duty = -0.5", "duty = -0.5: must be >= 0 (h per year)"),
    ('name = "Cartesian gantry, pick and place"', 'name = "  "', "name = '  ': required"),
    ('name = "Cartesian gantry, pick and place"', "name = 5", "name = 5: required"),
    ("period = 4.8", "period = 3.0", "move[7].start = 3.8"),  # the program's last move passes the period
    ('start = 2.2\nafter = ["z_place_up"]', 'start = 2.0\nafter = ["z_place_up"]', "move[4].start = 2.0"),
    ('axis = "x"', 'axis = "w"', "move[0].axis"),
    ("distance = 0.25", "distance = 0.3", "axis x"),
    ('after = ["x_out", "y_out"]', 'after = ["z_pick_up"]', "move[2].after"),
    ("bounds = [0.6, 1.6]", "bounds = [0.9, 1.6]", "move[0].bounds"),
    ('profile = "trapezoidal"', 'profile = "jerky"', "move[0].profile"),
    ("step = 0.001", "step = 0.5", "cosim.step"),
    ("cycles = 4", "cycles = 0", "cycles"),
    ("cycles = 4", "cycles = 5000", "at most 10000000"),
    ("cycles = 4", "cycles = true", "cycles = True: must be an integer in [1, 10000]"),
    ("cycles = 4", "cycles = 10001", "cycles = 10001: must be an integer in [1, 10000]"),
    # 10 000 cycles pass the cycle bound, and meet the steps' bound
    ("cycles = 4", "cycles = 10000", "cycles = 10000: gives 48000000 co-simulation steps, at most 10000000"),
    *[
        (MACHINE, f"machine = {bad}", f"machine = {bad}: required: path of a machine record")
        for bad in ("5", "''")
    ],
    ("duty = 4000.0", "duty = 8760.5", "duty = 8760.5: must be <= 8760 h per year"),
    ("step = 0.001", "step = 0", "cosim.step = 0: must be > 0 (s)"),
    ("step = 0.001", "step = -0.001", "cosim.step = -0.001: must be > 0 (s)"),
    ("step = 0.001", "step = 0.0505", "cosim.step = 0.0505: must be <= the shortest T / 10 = 0.05 s"),
    (
        MACHINE,
        'machine = "../plants/cartesian_axis.toml"',  # a plant record, not a machine
        "cartesian_axis.toml': is not a valid machine record",
    ),
    ('name = "x_out"', "name = 5", "move[0].name = 5: required, a unique non-empty string"),
    ('name = "x_out"', 'name = ""', "move[0].name = '': required, a unique non-empty string"),
    (
        "duration = 0.8                   # s, as programmed",
        "duration = 0",
        "move[0].duration = 0: must be > 0 (s)",
    ),
    *[
        (
            'profile = "trapezoidal"',
            f'profile = "trapezoidal"\nt1_ratio = {bad}',
            f"move[0].t1_ratio = {bad}: must be in (0, 0.5] (t1 + t3 <= T)",
        )
        for bad in (0.0, 0.6)
    ],
    (
        'profile = "trapezoidal"',
        'profile = "trapezoidal"\nt1_ratio = -0.1',
        "move[0].t1_ratio = -0.1: must be >= 0 (1)",
    ),
    *[
        ("bounds = [0.6, 1.6]", f"bounds = {bad}", f"move[0].bounds = {shown}: must be [min, max] (s)")
        for bad, shown in (("[0.6]", "[0.6]"), ("[0.6, 1.0, 1.6]", "[0.6, 1.0, 1.6]"), ("0.6", "0.6"))
    ],
    ("bounds = [0.6, 1.6]", "bounds = [0, 1.6]", "move[0].bounds = 0: must be > 0 (s)"),
    (
        "bounds = [0.6, 1.6]",
        "bounds = [0.6, 0.7]",
        "move[0].bounds = [0.6, 0.7]: must have min <= duration = 0.8 <= max (s)",
    ),
    ("period = 4.8", "period = 0", "period = 0: must be > 0"),
    ('name = "y_out"', 'name = "x_out"', "move[1].name"),
    ("distance = 0.25", 'distance = "far"', "move[0].distance = 'far': must be a finite number (m or rad)"),
    ("distance = 0.25", "distance = inf", "move[0].distance = inf: must be a finite number (m or rad)"),
    ("distance = 0.25", "distance = 0", "move[0].distance = 0"),
    ('profile = "trapezoidal"', 'profile = "trapezoidal"\nt1_ratio = 0.6', "move[0].t1_ratio = 0.6"),
    (
        "start = 0.0                      # s",
        "start = 0.0\nlatest = 5.0",
        "move[0].latest = 5.0: must be <= period",
    ),
    ("step = 0.001", "step = 0.07", "must be <= the shortest T / 10 = 0.05 s"),
    ("duty = 4000.0", "duty = 9000.0", "duty"),
    ("lead = 0.3", "lead = nan", "move[2].lead = nan: must be a finite number (s)"),
    ("lead = 0.3", "lead = true", "move[2].lead = True: must be a finite number (s)"),
]


CASES = [(GANTRY, "plant", *case) for case in BAD_MACHINES] + [
    (CYCLE, "machine", *case) for case in BAD_CYCLES
]


@pytest.mark.parametrize(("record", "reference", "old", "new", "field"), CASES)
def test_bad_records_name_the_field(
    tmp_path: Path, record: Path, reference: str, old: str, new: str, field: str
) -> None:
    """One line naming the field, for each mistake in a machine record or a machine cycle."""
    text = record.read_text()
    assert old in text
    path = tmp_path / record.name
    plants = ROOT / "plants"
    path.write_text(text.replace(old, new, 1).replace(f'{reference} = "', f'{reference} = "{plants}/'))
    loader, error = (
        (load_machine, MachineRecordError) if record == GANTRY else (load_machine_cycle, ScenarioError)
    )
    with pytest.raises(error) as raised:
        loader(path)
    message = str(raised.value)
    assert field in message and "\n" not in message


def _gantry_text(tmp_path: Path) -> str:
    """The shipped gantry's record with its plant paths made absolute (to load from ``tmp_path``)."""
    return GANTRY.read_text().replace('plant = "', f'plant = "{ROOT / "plants"}/')


def test_a_machine_takes_one_to_eight_axes(tmp_path: Path) -> None:
    """The bounds of [[axis]]: 1 and 8 axes load, 9, none and a non-list do not, each refusal
    naming the bound."""
    text = _gantry_text(tmp_path)
    head, x_axis, rest = text.split("[[axis]]", 2)
    axes = [x_axis.replace('name = "x"', f'name = "axis_{k}"') for k in range(9)]
    bus = "[dc_bus]" + rest.split("[dc_bus]")[1]
    path = tmp_path / "machine.toml"
    path.write_text(head + "".join("[[axis]]" + a for a in axes[:8]) + bus)
    machine = load_machine(path)
    assert len(machine.axes) == 8
    path.write_text(head + "[[axis]]" + axes[0] + bus)
    assert [a.name for a in load_machine(path).axes] == ["axis_0"]
    path.write_text(head + "".join("[[axis]]" + a for a in axes[:8]) + bus)
    machine = load_machine(path)
    assert machine.index("axis_" + str(len(machine.axes) - 1)) == 7  # a name built at run time
    for count, axis_tables in (
        (9, "".join("[[axis]]" + a for a in axes)),
        (0, "axis = []\n"),
        (5, "axis = 5\n"),
    ):
        path.write_text(head + axis_tables + bus)
        with pytest.raises(MachineRecordError) as raised:
            load_machine(path)
        assert f"[[axis]] = {count}: required: 1 to 8 axis tables" in str(raised.value)


def test_the_supplies_edges(tmp_path: Path) -> None:
    """A regenerative supply with an efficiency of 1 and inverters of 1 load; it stores nothing to
    recover later (its returned power goes to the grid), a rectifier its capacitor's window."""
    text = _gantry_text(tmp_path).replace("inverter_efficiency = 0.97", "inverter_efficiency = 1.0", 1)
    path = tmp_path / "machine.toml"
    path.write_text(text.replace('supply = "rectifier"', 'supply = "regenerative"\nsupply_efficiency = 1.0'))
    machine = load_machine(path)
    assert machine.bus.supply == "regenerative" and machine.bus.supply_efficiency == 1.0
    assert machine.axes[0].inverter_efficiency == 1.0
    assert machine.bus.storable_energy == 0.0
    path.write_text(text)
    rectifier = load_machine(path).bus
    assert rectifier.storable_energy == pytest.approx(0.5 * 5.5e-4 * (673.0**2 - 540.0**2))
    assert MachineBus(rectifier.supply, rectifier.bus).supply_efficiency == 1.0  # the default: lossless


def test_schedule_command(tmp_path: Path) -> None:
    figure = tmp_path / "offset.png"
    done = cli(
        "schedule",
        "gantry_pick_place",
        "--schedules",
        "5000",
        "--capacitance",
        "5.5e-4,2e-3",
        "--plot",
        str(figure),
        "--offset",
        "z_place_down",
        "--json",
    )
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    plans = [record[name]["grid_J"] for name in ("programmed", "own_optimum", "scheduled")]
    assert plans[2] <= plans[1] <= plans[0]
    saving = record["saving_against_programmed"]
    assert saving["per_cycle"] == pytest.approx(plans[0] - plans[2])
    year = saving["per_cycle"] * 4000.0 * 3600.0 / 4.8 / 3.6e6
    assert saving["kWh_per_year"] == pytest.approx(year)
    sweep = record["capacitance_sweep"]
    assert sweep[0]["scheduled_grid_J"] == pytest.approx(plans[2])
    assert sweep[1]["programmed_chopper_J"] <= sweep[0]["programmed_chopper_J"]
    assert 5.5e-4 < sweep[-1]["programmed_chopper_free_F"] < 1e-2
    assert figure.stat().st_size > 10_000
    offset = record["offset"]
    assert offset["move"] == "z_place_down" and offset["grid_J_lowest"] <= offset["grid_J_highest"]
    assert offset["best_offset_s"] >= -0.3 - 1e-9  # its lead: it may start 0.3 s before X and Y arrive
    assert all(math.isfinite(v) for v in plans)


def test_schedule_varies_the_last_move_unless_told(tmp_path: Path) -> None:
    """Without ``--offset`` the figure varies the cycle's last move; one capacitance is a sweep of
    one row."""
    figure = str(tmp_path / "offset.png")
    done = cli(
        "schedule",
        "gantry_pick_place",
        "--schedules",
        "16",
        "--plot",
        figure,
        "--capacitance",
        "1e-3",
        "--json",
    )
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    assert record["offset"]["move"] == "z_pick_up"  # the cycle's last of 8 moves
    assert [row["capacitance_F"] for row in record["capacitance_sweep"][:-1]] == [1e-3]


def test_schedule_sweeps_as_many_capacitances_as_allowed() -> None:
    """``--capacitance`` with its most values, 100 (its help says so), from 0.1 mF to 0.2 F: a row
    each, in the order given; each plan's load on the bus (grid - chopper) is the same on every
    capacitor; a larger one dissipates no more in the chopper, and none from where the plan needs
    no chopper.  A 101st is refused, naming the bound."""
    capacitances = [1e-4 * 1.08**k for k in range(100)]
    listed = ",".join(repr(c) for c in capacitances)
    done = cli("schedule", "gantry_pick_place", "--schedules", "16", "--capacitance", listed, "--json")
    assert done.returncode == 0, done.stderr
    *rows, needed = json.loads(done.stdout)["capacitance_sweep"]
    assert [row["capacitance_F"] for row in rows] == capacitances
    for plan in PLANS:
        grid, chopper = (np.array([row[f"{plan}_{kind}_J"] for row in rows]) for kind in ("grid", "chopper"))
        assert np.max(np.abs(grid - chopper - (grid[0] - chopper[0]))) <= 1e-9 * grid[0], plan
        assert np.all(np.diff(chopper) <= 1e-9), plan
        free = needed[f"{plan}_chopper_free_F"]
        assert 1e-4 < free < capacitances[-1]
        assert np.all(chopper[np.array(capacitances) >= free * (1 + 1e-9)] <= 1e-9), plan
    more = cli("schedule", "gantry_pick_place", "--capacitance", f"{listed},0.3")
    assert more.returncode == 2
    assert more.stderr.strip().endswith("must list 1 to 100 capacitances"), more.stderr


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--capacitance", "1e-3,-2"], "--capacitance"),
        (["--capacitance", "big"], "--capacitance"),
        (["--schedules", "0"], "--schedules"),
        (["--offset", "nowhere"], "--offset"),
        (["--plot", "figure.svg"], "--plot"),
    ],
)
def test_schedule_refuses_bad_arguments(args: list[str], field: str) -> None:
    done = cli("schedule", "gantry_pick_place", *args)
    assert done.returncode == 2
    assert (
        field in done.stderr and len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    )


def test_the_cycle_measures_each_kind_of_violation() -> None:
    """A window, a precedence and an axis's order broken by a known amount, each reported as it."""
    cycle = load_machine_cycle(CYCLE)
    names = [m.name for m in cycle.moves]
    programmed = cycle.programmed
    assert float(cycle.violation(programmed)) <= 1e-15 and bool(cycle.feasible(programmed))
    early = programmed.starts.copy()
    for amount, feasible in ((1e-9, True), (2e-9, False)):  # a schedule may touch its bounds within 1e-9 s
        early[0] = -amount  # x_out may start at 0 at the earliest
        assert float(cycle.violation(Schedule(early, programmed.durations))) == amount
        assert bool(cycle.feasible(Schedule(early, programmed.durations))) is feasible
    cases = {
        # z_place_down may start 0.3 s before x_out and y_out end (2 of them end at 0.8 s): 0.1 s more
        "precedence": ("z_place_down", 0.8 - 0.3 - 0.1, 0.1),
        # z_pick_up ends at 4.4 s; 0.5 s later it ends after the 4.8 s period
        "window": ("z_pick_up", 3.8 + 0.5, 0.1),
    }
    for kind, (name, start, amount) in cases.items():
        starts = programmed.starts.copy()
        starts[names.index(name)] = start
        broken = Schedule(starts, programmed.durations)
        assert float(cycle.violation(broken)) == pytest.approx(amount, abs=1e-12), kind
        assert not bool(cycle.feasible(broken)), kind


def test_the_loader_takes_what_is_allowed(tmp_path: Path) -> None:
    """A duration on its upper bound and a latest end before the period load; 33 moves do not."""
    text = CYCLE.read_text().replace('machine = "../plants/', f'machine = "{ROOT / "plants"}/')
    edge = text.replace(
        "duration = 0.8                   # s, as programmed\nbounds = [0.6, 1.6]",
        "duration = 0.8\nbounds = [0.6, 0.8]",
        1,
    )
    edge = edge.replace("start = 0.0                      # s", "start = 0.0\nlatest = 4.0", 1)
    edge = edge.replace("duty = 4000.0", "duty = 0.5", 1)
    assert edge != text
    path = tmp_path / "edge.toml"
    path.write_text(edge)
    cycle = load_machine_cycle(path)
    assert cycle.moves[0].bounds == (0.6, 0.8) and cycle.moves[0].latest == 4.0
    assert cycle.duty_hours == 0.5  # h per year: any non-negative number
    head, first = text.split("[[move]]")[:2]
    many = head + "".join("[[move]]" + first.replace('name = "x_out"', f'name = "m{k}"') for k in range(33))
    path.write_text(many)
    with pytest.raises(ScenarioError, match=r"\[\[move\]\] = 33: required: 1 to 32 move tables"):
        load_machine_cycle(path)
    path.write_text(head + "move = []\n")
    with pytest.raises(ScenarioError, match=r"\[\[move\]\] = 0: required: 1 to 32 move tables"):
        load_machine_cycle(path)
    path.write_text(head + "[[move]]" + first)  # one move: counted, but x does not come back
    with pytest.raises(ScenarioError, match="axis x = 0.25: its moves' distances must sum to 0"):
        load_machine_cycle(path)


def cycle_of(moves: list[tuple[str, str, float, float, str]]) -> str:
    """A gantry cycle of the given moves: (name, axis, distance m, start s, more TOML), 0.6 s each."""
    text = (
        CYCLE.read_text()
        .split("[[move]]")[0]
        .replace('machine = "../plants/', f'machine = "{ROOT / "plants"}/')
    )
    for name, axis, distance, start, more in moves:
        text += (
            f'[[move]]\nname = "{name}"\naxis = "{axis}"\nprofile = "trapezoidal"\n'
            f"distance = {distance!r}\nduration = 0.6\nstart = {start!r}\n{more}\n"
        )
    return text


BROKEN = "the programmed schedule breaks a window, an order or a precedence by"


@pytest.mark.parametrize(
    ("moves", "named"),
    [
        # the fourth of Z's moves starts 0.1 s before the third ends
        (
            [
                ("down", "z", -0.2, 0.0, ""),
                ("up", "z", 0.2, 1.0, ""),
                ("down2", "z", -0.2, 2.0, ""),
                ("up2", "z", 0.2, 2.5, ""),
            ],
            f"move[3].start = 2.5: {BROKEN} 0.1 s",
        ),
        # the third starts 0.5 s before its earliest; the second starts as the first ends
        (
            [
                ("down", "z", -0.2, 0.0, ""),
                ("up", "z", 0.2, 0.6, ""),
                ("down2", "z", -0.2, 2.0, "earliest = 2.5"),
                ("up2", "z", 0.2, 3.0, ""),
            ],
            f"move[2].start = 2.0: {BROKEN} 0.5 s",
        ),
        # the first starts 0.9 s before its earliest, the second ends 0.1 s after its latest
        (
            [("down", "z", -0.2, 0.0, "earliest = 0.9"), ("up", "z", 0.2, 1.0, "latest = 1.5")],
            f"move[0].start = 0.0: {BROKEN} 0.9 s",
        ),
        # Z starts 0.05 s before X's end less its 0.1 s lead; Z's next waits for it, with a long lead
        (
            [
                ("out", "x", 0.25, 0.0, ""),
                ("down", "z", -0.2, 0.45, 'after = ["out"]\nlead = 0.1'),
                ("up", "z", 0.2, 1.2, 'after = ["down"]\nlead = 1.0'),
                ("back", "x", -0.25, 3.0, ""),
            ],
            f"move[1].start = 0.45: {BROKEN} 0.05 s",
        ),
    ],
)
def test_a_broken_program_names_its_worst_move(
    tmp_path: Path, moves: list[tuple[str, str, float, float, str]], named: str
) -> None:
    path = tmp_path / "broken.toml"
    path.write_text(cycle_of(moves))
    with pytest.raises(ScenarioError) as refused:
        load_machine_cycle(path)
    assert str(refused.value).endswith(named)


def test_a_cycle_loads_on_its_bounds(tmp_path: Path) -> None:
    """What touches a bound loads: t1/T = 0.5, a step of the shortest T / 10, a start 1e-9 s before
    its earliest, distances summing to 0 within 1e-12 of the largest, 10^7 co-simulation steps
    (counted as the master counts them, to the nearest); a lead of 0 s where none is given."""
    text = CYCLE.read_text().replace('machine = "../plants/', f'machine = "{ROOT / "plants"}/')
    path = tmp_path / "bounds.toml"

    def loads(old: str, new: str) -> MachineCycle:
        assert old in text
        path.write_text(text.replace(old, new, 1))
        return load_machine_cycle(path)

    half = loads('profile = "trapezoidal"', 'profile = "trapezoidal"\nt1_ratio = 0.5')
    assert half.moves[0].t1_ratio == 0.5
    assert loads("step = 0.001", "step = 0.05").step == 0.05  # the shortest bound is y's 0.5 s
    assert (
        loads("start = 0.0                      # s", "start = 0.0\nearliest = 1e-9").moves[0].earliest
        == 1e-9
    )
    cycle = loads("lead = 0.3                       # s: may start", "# may start")
    assert cycle.moves[2].lead == 0.0
    early = cycle.programmed.starts.copy()
    early[2] = 0.7  # 0.1 s before x_out and y_out end
    late = float(cycle.violation(Schedule(early, cycle.programmed.durations)))
    assert late == pytest.approx(0.1, abs=1e-12)
    for excess in (0.4, 0.6):  # 4.8 s x 2084 cycles / step = 10^7 + excess steps
        step = 4.8 * 2084 / (MAX_STEPS + excess)
        path.write_text(
            text.replace("step = 0.001", f"step = {step!r}").replace("cycles = 4", "cycles = 2084")
        )
        if excess < 0.5:
            assert load_machine_cycle(path).step == step
            continue
        with pytest.raises(ScenarioError, match=f"cycles = 2084: gives {MAX_STEPS + 1} co-simulation steps"):
            load_machine_cycle(path)
    near = [("down", "z", -0.1, 0.0, ""), ("down2", "z", -0.2, 0.7, ""), ("up", "z", 0.3, 1.4, "")]
    assert sum(move[2] for move in near) != 0.0  # 0.1 + 0.2 != 0.3 in floating point
    path.write_text(cycle_of(near))
    assert len(load_machine_cycle(path).moves) == 3
    path.write_text(cycle_of([("down", "z", -0.3, 0.0, ""), ("up", "z", 0.3 - 6e-13, 1.0, "")]))
    with pytest.raises(ScenarioError, match="axis z = -6.*e-13: its moves' distances must sum to 0"):
        load_machine_cycle(path)


def test_a_cycle_takes_its_defaults_and_thirty_two_moves(tmp_path: Path) -> None:
    """Without cycles, duty and [cosim]: 1 cycle, 8760 h per year, a 1 ms step; a duty of 8760 h
    (the whole year) loads; 32 moves of one axis, out and back, load."""
    text = CYCLE.read_text().replace('machine = "../plants/', f'machine = "{ROOT / "plants"}/')
    head = text.split("[[move]]")[0]
    bare = head.replace("cycles = 4 ", "#").replace("duty = 4000.0", "#")
    assert "cycles =" not in bare and "duty =" not in bare and "[cosim]" not in bare
    moves = "".join(
        f'[[move]]\nname = "m{k}"\naxis = "x"\nprofile = "cycloidal"\ndistance = {(-1) ** k * 0.01}\n'
        f"duration = 0.1\nstart = {0.1 * k}\n\n"
        for k in range(32)
    )
    path = tmp_path / "defaults.toml"
    path.write_text(bare + moves)
    cycle = load_machine_cycle(path)
    assert (cycle.cycles, cycle.duty_hours, cycle.step, len(cycle.moves)) == (1, 8760.0, 1e-3, 32)
    path.write_text(bare.replace("objective", "duty = 8760.0\nobjective") + moves)
    assert load_machine_cycle(path).duty_hours == 8760.0


def test_an_axis_makes_its_moves_in_order(tmp_path: Path) -> None:
    """Two moves of one axis, no precedence between them: starting the second 0.1 s before the
    first ends is a violation of 0.1 s."""
    text = cycle_of([("down", "z", -0.2, 0.0, ""), ("up", "z", 0.2, 1.0, "")])
    path = tmp_path / "order.toml"
    path.write_text(text)
    cycle = load_machine_cycle(path)
    overlapping = Schedule(np.array([0.0, 0.5]), np.array([0.6, 0.6]))
    assert float(cycle.violation(overlapping)) == pytest.approx(0.1, abs=1e-12)
    assert not bool(cycle.feasible(overlapping)) and bool(cycle.feasible(cycle.programmed))
    early, fits_early = place(cycle, cycle.programmed.durations, np.zeros(2))
    late, fits_late = place(cycle, cycle.programmed.durations, np.ones(2))
    assert bool(fits_early) and bool(fits_late)
    assert early[1] == pytest.approx(0.6) and late[0] == pytest.approx(cycle.period - 1.2)  # order, both ways
    path.write_text(text.replace("start = 1.0", "start = 0.5"))  # the program itself overlaps
    with pytest.raises(ScenarioError, match=r"move\[1\]\.start = 0\.5: .* by 0\.1 s"):
        load_machine_cycle(path)


def test_place_spans_each_moves_allowed_range(tmp_path: Path) -> None:
    """Fractions 0 start every move as early as it may, 1 as late: both keep every rule, and
    each move 1 us earlier (later) breaks one, on the gantry and on a cycle without precedence."""
    assert_earliest_and_latest_are_tight(table_and_z_cycle(tmp_path))  # no precedence: order only
    steps = tuple((f"t_{k}", "t", "cycloidal", 0.5 if k < 2 else -0.5, 1.0 * k) for k in range(4))
    assert_earliest_and_latest_are_tight(table_and_z_cycle(tmp_path, steps, 0.6))  # four in order
    cycle = load_machine_cycle(CYCLE)
    durations = cycle.programmed.durations
    n = len(cycle.moves)
    early, fits_early = place(cycle, durations, np.zeros(n))
    late, fits_late = place(cycle, durations, np.ones(n))
    assert bool(fits_early) and bool(fits_late)
    assert early[0] == 0.0  # x_out has no predecessor and earliest 0
    assert late[-1] + durations[-1] == pytest.approx(cycle.period)  # the last move ends at the period
    assert np.all(late >= early - 1e-12)
    # z_place_down as early as it may: 0.3 s before the later of x_out (0.8 s) and y_out (0.6 s)
    assert early[2] == pytest.approx(0.8 - 0.3)
    assert_earliest_and_latest_are_tight(cycle)


def assert_earliest_and_latest_are_tight(cycle: MachineCycle) -> None:
    """Fractions 0 (1) start each move as early (late) as it may: 1 us earlier (later) breaks a rule."""
    durations = cycle.programmed.durations
    for fraction, shift in ((0.0, -1e-6), (1.0, 1e-6)):
        starts, fits = place(cycle, durations, np.full(len(cycle.moves), fraction))
        assert bool(fits)
        for k in range(len(cycle.moves)):
            moved = starts.copy()
            moved[k] += shift
            assert not bool(cycle.feasible(Schedule(moved, durations))), (cycle.moves[k].name, shift)


def test_shortest_durations_are_the_limits() -> None:
    """Where a bound allows a move its axis cannot make, the shortest T is where the peak torque
    or speed just reaches the motor's limit."""
    cycle = load_machine_cycle(CYCLE)
    shortest = shortest_durations(cycle)
    for k, move in enumerate(cycle.moves):
        low = move.bounds[0] if move.bounds else move.duration
        assert shortest[k] >= low
        if shortest[k] > low:  # the limit binds: just there, no margin is left
            model = cycle.machine.axes[move.axis].model()
            peaks = motor_peaks(model, move.move(float(shortest[k]), model))
            margin = float(np.max(Peaks(peaks.torque, peaks.speed).margins(model)))
            assert abs(margin) <= 1e-9, move.name
    assert shortest[[m.name for m in cycle.moves].index("y_out")] > 0.5  # Y's 4 N m binds below 0.59 s


def move_cost_by_quadrature(cycle: MachineCycle, k: int, duration: float, origin: float) -> float:
    """``int_0^T d dt - d_hold T``, J: move ``k`` alone from ``origin``, its axis's DC power
    integrated by adaptive quadrature over the move's phases, less the DC power it holds with
    once it has arrived (sampled 1 s after the move), times ``T``."""
    move = cycle.moves[k]
    spec = cycle.machine.axes[move.axis]
    model = spec.model()
    placed = PlacedMove(move.move(duration, model), move.direction, origin, 0.0)
    timeline = AxisTimeline(spec.name, model, spec.inverter_efficiency, [placed])

    def power(t: float) -> float:
        return float(timeline.dc_power(np.array([t]))[0])

    points = sorted({t for t in timeline.breakpoints() if 0.0 < t < duration})
    moving = quad(power, 0.0, duration, points=points, limit=1000, epsabs=0.0, epsrel=1e-12)[0]
    return moving - power(duration + 1.0) * duration


def test_a_moves_own_cost_is_its_energy_beyond_holding_still(tmp_path: Path) -> None:
    """``_move_cost`` (what the own optimum minimises) against quadrature of the axis's DC power:
    every move of the gantry (Z against gravity both ways) and of an index table, which holds
    differently where each move leaves it."""
    for cycle in (load_machine_cycle(CYCLE), table_and_z_cycle(tmp_path)):
        origins = [p.origin for p in placed_moves(cycle, cycle.programmed)]
        for k, move in enumerate(cycle.moves):
            for duration in (move.duration, 1.3 * move.duration):
                expected = move_cost_by_quadrature(cycle, k, duration, origins[k])
                cost = _move_cost(duration, cycle, k, origins[k])
                assert cost == pytest.approx(expected, rel=1e-9, abs=0.0)


def test_own_optimum_is_each_moves_minimum() -> None:
    """Each free move's own optimum against a dense scan of its cost."""
    cycle = load_machine_cycle(CYCLE)
    shortest = shortest_durations(cycle)
    own = own_optimum(cycle, shortest)
    origins = [p.origin for p in placed_moves(cycle, cycle.programmed)]
    for k in (0, 1, 2):  # x_out, y_out, z_place_down
        grid = np.linspace(shortest[k], cycle.moves[k].bounds[1], 61)
        costs = [_move_cost(float(t), cycle, k, origins[k]) for t in grid]
        best = float(np.min(costs))
        assert _move_cost(float(own[k]), cycle, k, origins[k]) <= best + 1e-6 * abs(best)  # xatol 1e-5 s


def test_fitted_shortens_in_one_proportion_to_the_period() -> None:
    cycle = load_machine_cycle(CYCLE)
    shortest = shortest_durations(cycle)
    longest = np.array([m.bounds[1] for m in cycle.moves])
    fitted_durations = fitted(cycle, shortest, longest)
    n = len(cycle.moves)
    assert bool(place(cycle, fitted_durations, np.zeros(n))[1])
    fraction = (fitted_durations - shortest) / (longest - shortest)
    assert np.allclose(fraction, fraction[0], rtol=1e-12)  # one proportion for all
    a_little_longer = shortest + (fraction[0] + 1e-6) * (longest - shortest)
    assert not bool(place(cycle, a_little_longer, np.zeros(n))[1])  # the largest that fits


def test_the_screen_returns_its_best_and_covers_its_grid() -> None:
    cycle = load_machine_cycle(CYCLE)
    fractions, values, size = screen(cycle, cycle.programmed.durations, 5000)
    assert 2500 <= size <= 5000
    assert len(fractions) == min(REFINED * 8, size) and np.all(np.diff(values) >= 0.0)
    grid = _grid(5000, len(cycle.moves), 5000)
    assert len(grid) == size and grid.min() == 0.0 and grid.max() == 1.0


@pytest.mark.parametrize(
    ("limit", "moves"), [(1, 3), (5, 3), (7, 1), (1000, 3), (1001, 3), (4096, 4), (5000, 8), (1_000_000, 8)]
)
def test_the_screens_grid_is_the_largest_even_product_grid_within_its_limit(limit: int, moves: int) -> None:
    """``_grid``: a full product grid (every combination once) of equally spaced values in [0, 1]
    per move, their counts differing by at most one, at most ``limit`` points, and maximal: one
    more value for any move of the fewest would exceed ``limit``."""
    grid = _grid(limit, moves, limit)
    columns = [np.unique(grid[:, k]) for k in range(moves)]
    sizes = [len(c) for c in columns]
    assert len(grid) == math.prod(sizes) <= limit
    assert len(np.unique(grid, axis=0)) == len(grid)
    assert max(sizes) - min(sizes) <= 1
    assert math.prod(sizes) // min(sizes) * (min(sizes) + 1) > limit
    for values in columns:
        expected = np.linspace(0.0, 1.0, len(values)) if len(values) > 1 else [0.0]
        assert values == pytest.approx(expected, abs=1e-15)


def test_the_screen_refuses_a_schedule_count_beyond_its_bounds() -> None:
    """1 to 10 000 000 schedules; the refusal names the bounds."""
    cycle = load_machine_cycle(CYCLE)
    for count in (0, 10_000_002):
        with pytest.raises(InputError, match=r"must be in \[1, 10000000\]"):
            screen(cycle, cycle.programmed.durations, count)
    fractions, _, size = screen(cycle, cycle.programmed.durations, 1)
    assert size == 1 and fractions.shape == (1, len(cycle.moves)) and np.all(fractions == 0.0)


def test_the_screen_keeps_the_best_of_every_chunk() -> None:
    """A grid of 5000 schedules, screened 4096 at a time: the schedules kept are the 32 best of
    the whole grid, as every fitting schedule's cells evaluated at once rank them."""
    cycle = load_machine_cycle(CYCLE)
    durations = cycle.programmed.durations
    fractions, values, size = screen(cycle, durations, 5000)
    grid = _grid(5000, len(cycle.moves), 5000)
    assert size == len(grid) > CHUNK
    starts, fits = place(cycle, durations, grid)
    h = cycle.period / SCREEN_CELLS
    blocks, holds = _blocks(cycle, durations, h)
    first = _start_cells(starts[fits], h, SCREEN_CELLS, blocks)
    every = _cell_objective(cycle, _cell_bus(cycle, blocks, holds, first, SCREEN_CELLS), h)
    best = np.argsort(every, kind="stable")[: REFINED * 8]
    assert values == pytest.approx(every[best], rel=1e-12, abs=0.0)
    assert np.array_equal(fractions, grid[fits][best])


@pytest.mark.parametrize("supply", ["rectifier", "regenerative"])
def test_the_screens_peak_power(supply: str) -> None:
    """The screen's peak grid power (the largest cell mean) against the exact peak: never above it,
    close below it at 2048 cells."""
    cycle, schedule = random_cycle(3, 5.5e-4, supply=supply)
    cycle = replace(cycle, objective="peak")
    for value, exact in screened_and_exact(cycle, schedule.durations, 256, 3):
        assert 0.97 * exact <= value <= exact * (1 + 1e-9)


@pytest.mark.parametrize("supply", ["rectifier", "regenerative"])
@pytest.mark.parametrize(("objective", "tolerance"), [("grid", 1e-6), ("peak", 1e-3), ("chopper", 0.0)])
def test_the_screen_of_a_single_axis_for_every_objective(
    supply: str, objective: str, tolerance: float
) -> None:
    """X alone, moving 1.25 mm on 0.5 mF (about 20 J and 13 W per cycle, nothing burnt), the
    objective as a parsed file gives it: the screen's three best against the exact form (they
    agree to 1.4e-7 and 4.3e-4), a chopper objective zero for every schedule; a screen of at
    most 8 schedules keeps all its grid's 6."""
    cycle, schedule = one_axis_cycle(5e-4, "trapezoidal", 0.005, supply)
    cycle = cycle.with_machine(replace(cycle.machine, axes=cycle.machine.axes[:1]))
    cycle = replace(cycle, objective=tomllib.loads(f'objective = "{objective}"')["objective"])
    fractions, values, screened = screen(cycle, schedule.durations, 256, cells=2048)
    assert screened == 256 and len(values) == len(fractions) == 32
    for value, exact in screened_and_exact(cycle, schedule.durations, 256, 3):
        assert value == pytest.approx(exact, rel=tolerance, abs=0.0)
        assert (exact == 0.0) == (objective == "chopper")
    few, few_values, size = screen(cycle, schedule.durations, 8, cells=2048)  # fewer than it keeps
    assert len(few) == len(few_values) == size == 6  # a 3 x 2 grid, every schedule fitting


def test_the_screen_of_a_regenerative_supply(tmp_path: Path) -> None:
    """Read from its file (efficiency 0.9): the screen's three best against the exact form."""
    cycle, schedule = regenerative_from_file(tmp_path, 7)
    for value, exact in screened_and_exact(cycle, schedule.durations, 2048, 3):
        assert value == pytest.approx(exact, rel=3e-3)


PlannedMoves = tuple[tuple[str, str, str, float, float], ...]  # name, axis, law, distance (rad, m), start (s)
TABLE_AND_Z_MOVES: PlannedMoves = (
    ("t_out", "t", "cycloidal", 1.0, 0.0),
    ("z_down", "z", "trapezoidal", -0.2, 1.2),
    ("t_back", "t", "cycloidal", -1.0, 2.4),
    ("z_up", "z", "trapezoidal", 0.2, 2.6),
)


def table_and_z_cycle(
    tmp_path: Path,
    moves: tuple[tuple[str, str, str, float, float], ...] = TABLE_AND_Z_MOVES,
    duration: float = 1.2,
) -> MachineCycle:
    """An index table (its gravity depends on its angle: it holds differently at 0 and 1 rad)
    beside Z, in a 4 s cycle: by default turning out and back while Z lowers and lifts; each move
    ``duration`` s, free up to 0.3 s longer, none following another."""
    plants = ROOT / "plants"
    machine = tmp_path / "table_machine.toml"
    machine.write_text(
        'name = "Table and Z"\nsource = "test"\n'
        f'[[axis]]\nname = "t"\nplant = "{plants}/index_table.toml"\n'
        f'[[axis]]\nname = "z"\nplant = "{plants}/ballscrew_z.toml"\n'
        "[dc_bus]\nsupply_voltage = 540.0\ncapacitance = 5.5e-4\n"
        "chopper_on = 673.0\nchopper_resistance = 20.0\n"
    )
    text = f'name = "table"\nmachine = "{machine}"\nperiod = 4.0\n'
    for name, axis, profile, distance, start in moves:
        text += (
            f'[[move]]\nname = "{name}"\naxis = "{axis}"\nprofile = "{profile}"\ndistance = {distance}\n'
            f"duration = {duration}\nbounds = [{duration}, {duration + 0.3}]\nstart = {start}\n"
        )
    path = tmp_path / "table_cycle.toml"
    path.write_text(text)
    return load_machine_cycle(path)


def test_an_unbalanced_rotary_axis_on_a_machine_bus(tmp_path: Path) -> None:
    """An index table (gravity depends on its angle, so its holding power differs in each rest)
    beside the Z axis: the screen's rests per cell agree with the exact form (within 1e-4; 3e-6
    measured), which agrees with the fine simulation."""
    cycle = table_and_z_cycle(tmp_path)
    holds = timelines(cycle, cycle.programmed)[0].holds
    assert abs(holds[1] - holds[0]) > 1e-3 * holds[0]  # the rests differ: gravity at 0 and at 1 rad
    exact = bus_cycle(cycle, cycle.programmed)
    grid, chopper, _, _ = fine_simulation(timelines(cycle, cycle.programmed), cycle.period, cycle.machine.bus)
    assert exact.grid == pytest.approx(grid, rel=1e-9) and exact.chopper == pytest.approx(
        chopper, abs=1e-9 * grid
    )
    for value, exact in screened_and_exact(cycle, cycle.programmed.durations, 512, 3):
        assert value == pytest.approx(exact, rel=1e-4)
