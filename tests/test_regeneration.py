"""The regeneration policies and the round trip they price: parsing, labels, the split into
moves and dwells, the DC bus's capacitor scanned to its periodic state (on round trips whose
pieces are known numbers), a peak torque set by a dwell, and a timing sweep element by element.

Each expected value is worked out by hand in the test's docstring or comment, from the policy's
definition in :mod:`servo_energy.regeneration`.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import fresh, periodic_capacitor, random_capacitor_cycles
from servo_energy._types import Real
from servo_energy.errors import InputError
from servo_energy.laws import Move, get_law
from servo_energy.piecewise import holding_torque, move_profile
from servo_energy.plant import AxisModel
from servo_energy.regeneration import NET, BusModel, CycleEnergy, Policy, cycle_energy

IDEAL_BUS = BusModel(inverter_efficiency=1.0, storable_energy=40.0)


def cycle_of(pieces: list[float] | list[list[float]], forward_pieces: int = 1) -> CycleEnergy:
    """A round trip of the given signed piece energies, J (a second axis is a sweep)."""
    return CycleEnergy(
        pieces=np.array(pieces),
        forward_pieces=forward_pieces,
        period=1.0,
        torque_squared=0.0,
        peak_torque=0.0,
    )


@pytest.mark.parametrize(("text", "recovered"), [("efficiency:0", 0.0), ("efficiency:1", 1.0)])
def test_the_recovered_fraction_takes_both_ends_of_its_interval(text: str, recovered: float) -> None:
    policy = Policy.parse(text)
    assert (policy.name, policy.recovered) == ("efficiency", recovered)


@pytest.mark.parametrize(
    "text",
    [
        "efficiency:-0.1",
        "efficiency:1.1",
        "efficiency:nan",
        "efficiency:",
        "efficiency:x",
        "net:0.5",
        "bus:1",
        "regen",
    ],
)
def test_a_policy_outside_its_words_is_refused_naming_it(text: str) -> None:
    with pytest.raises(InputError) as refused:
        Policy.parse(text)
    assert (refused.value.field, refused.value.value) == ("regeneration", text)
    assert "\n" not in str(refused.value)


@pytest.mark.parametrize("name", ["net", "consumed", "bus"])
def test_a_policy_read_at_run_time_keeps_its_label(name: str) -> None:
    assert Policy.parse(fresh(name)).label == name
    assert Policy(fresh("efficiency"), 0.4).label == "efficiency:0.4"
    assert NET.label == "net"


def test_a_policy_read_at_run_time_prices_as_its_literal() -> None:
    """+5 J drawn, 15 J regenerated, 40 J of capacity, an ideal inverter: net -10 J, consumed 5 J,
    efficiency:0.4 5 - 0.4 * 15 = -1 J, bus 0 J (the capacitor, full in the periodic state, gives
    the 5 J back)."""
    cycle = cycle_of([5.0, -15.0])
    expected = {"net": -10.0, "consumed": 5.0, "efficiency": -1.0, "bus": 0.0}
    for name, energy in expected.items():
        policy = Policy(fresh(name), 0.4)
        assert float(cycle.priced(policy, IDEAL_BUS)) == pytest.approx(energy, abs=1e-12)


def test_a_round_trip_splits_into_its_moves_and_its_dwells() -> None:
    """Pieces in time order: 2 of the forward move, the dwell at L, 3 of the return move, the dwell
    at 0; powers of two, so that any piece counted in the wrong place shows.  A sweep of two such
    round trips, the second the first times 3, splits element by element."""
    pieces = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0]
    cycle = cycle_of([[p, 3.0 * p] for p in pieces], forward_pieces=2)
    forward, backward, dwells = cycle.split(cycle.pieces)
    assert forward.tolist() == [3.0, 9.0]
    assert backward.tolist() == [56.0, 168.0]
    assert dwells.tolist() == [68.0, 204.0]


def test_a_bus_that_regenerates_first_is_scanned_until_it_fills() -> None:
    """-10 J regenerated, then 5 J drawn, 40 J of capacity: from empty each trip ends 5 J fuller
    (5, 10, ..., 35 after trip 7) until a return fills it; the periodic trip (the second from
    full) draws nothing and burns 5 J.  The first 8 trips from empty burn 5 J in all (only the
    8th: 35 + 10 > 40)."""
    cycle = cycle_of([-10.0, 5.0])
    assert [float(x) for x in cycle.bus(IDEAL_BUS)] == pytest.approx([0.0, 5.0], abs=1e-12)
    assert [float(x) for x in cycle.bus(IDEAL_BUS, 8)] == pytest.approx([0.0, 5.0 / 8.0], abs=1e-12)


def test_the_mean_of_round_trips_from_empty_counts_the_grid_of_each() -> None:
    """5 J drawn, then 3 J regenerated: from empty the first trip takes all 5 J from the grid, each
    later one 2 J (the 3 J stored go first): 11 J over 4 trips, 2.75 J each; the steady state 2 J."""
    cycle = cycle_of([5.0, -3.0])
    assert [float(x) for x in cycle.bus(IDEAL_BUS, 4)] == pytest.approx([2.75, 0.0], abs=1e-12)
    assert [float(x) for x in cycle.bus(IDEAL_BUS)] == pytest.approx([2.0, 0.0], abs=1e-12)


def test_a_bus_that_needs_hundreds_of_round_trips_from_empty_is_taken_in_its_steady_state() -> None:
    """-10 J regenerated, then 5 J drawn, on 1000 J of capacity: from empty it takes 199 round
    trips to fill.  The steady state is the trip from full: nothing drawn, 5 J burnt."""
    grid, chopper = cycle_of([-10.0, 5.0]).bus(BusModel(inverter_efficiency=1.0, storable_energy=1000.0))
    assert (float(grid), float(chopper)) == pytest.approx((0.0, 5.0), abs=1e-12)


@pytest.mark.parametrize("pieces", [2, 3, 5, 9])
def test_the_bus_steady_state_is_the_periodic_round_trip(pieces: int) -> None:
    """200 random round trips side by side (either overall sign), each on its own capacitor and
    inverter efficiency: each piece's grid and chopper energy is that of the round trip that
    repeats itself exactly, found cycle after cycle from empty (some take hundreds)."""
    energies, capacities = random_capacitor_cycles(pieces, 200, pieces)
    efficiencies = np.random.default_rng(pieces).uniform(0.6, 1.0, size=len(energies))
    for energy, capacity, eta in zip(energies, capacities, efficiencies, strict=True):
        bus = BusModel(inverter_efficiency=float(eta), storable_energy=float(capacity))
        grid, chopper = cycle_of(list(energy)).bus_pieces(bus)
        dc_side = np.where(energy > 0.0, energy / eta, energy * eta)
        expected_grid, expected_chopper, _ = periodic_capacitor(dc_side, float(capacity))
        scale = float(np.sum(np.abs(dc_side)))
        assert np.max(np.abs(grid - expected_grid)) <= 1e-12 * scale
        assert np.max(np.abs(chopper - expected_chopper)) <= 1e-12 * scale


def test_a_sweep_of_buses_is_priced_round_trip_by_round_trip() -> None:
    """Two round trips side by side (a sweep along the second axis), each keeping its own grid and
    chopper energy: the first above (5 J drawn, 15 J regenerated: 0 J from the grid, 10 J burnt);
    8 J drawn, 2 J regenerated (the 2 J stored give back 2 of the next 8: 6 J from the grid, none
    burnt)."""
    cycle = cycle_of([[5.0, 8.0], [-15.0, -2.0]])
    grid, chopper = cycle.bus(IDEAL_BUS)
    assert grid.tolist() == pytest.approx([0.0, 6.0], abs=1e-12)
    assert chopper.tolist() == pytest.approx([10.0, 0.0], abs=1e-12)
    assert cycle.net.tolist() == [-10.0, 6.0]
    assert cycle.consumed.tolist() == [5.0, 8.0]
    assert cycle.regenerated.tolist() == [15.0, 2.0]


@pytest.mark.parametrize(
    ("unbalance", "angle", "held_at"),
    [(2.0, -np.pi / 2, "L"), (-2.0, 0.0, "0")],
)
def test_the_round_trips_peak_torque_may_be_a_dwells(unbalance: float, angle: float, held_at: str) -> None:
    """A direct-drive arm whose unbalance ``U cos(q + phi)`` is largest (2 N m) where it rests, at
    q = L = pi/2 or at q = 0, and zero at the other end; a slow trapezoid: every moving sample
    of ``|tau|`` is below the holding torque ``|U| / eta`` (eta = 0.9: ``F qd = 0`` counts as
    driving), which is the round trip's peak."""
    axis = AxisModel(
        1.0, 1e-4, 0.01, 0.0, 0.0, 0.0, 0.5, 0.5, 1.0,
        efficiency=0.9, unbalance_torque=unbalance, unbalance_angle=angle,
    )  # fmt: skip
    move = get_law("trapezoidal").plan(np.pi / 2, 10.0, 2.0)
    cycle = cycle_energy(axis, move, 0.5)
    moving = max(float(move_profile(axis, move, d).peak_torque) for d in (1, -1))
    held = 2.0 / 0.9
    assert moving < held * (1.0 - 1e-4)
    assert float(cycle.peak_torque) == pytest.approx(held, rel=1e-12, abs=0.0)
    position = np.pi / 2 if held_at == "L" else 0.0
    assert float(holding_torque(axis, position)) == pytest.approx(np.sign(unbalance) * held, rel=1e-12)


@pytest.mark.parametrize("name", ["trapezoidal", "poly345"])
def test_a_timing_sweep_on_one_axis_is_its_round_trips_one_by_one(name: str) -> None:
    """Durations x distances (a 2 x 3 sweep) on one lossy lifting axis, whose dwells' holding
    energy is then one number for the whole sweep: each element equals its own round trip."""
    axis = AxisModel(1.0, 1e-4, 0.01, 0.001, 0.1, 0.3, 0.5, 0.5, 1.0, efficiency=0.9)
    law = get_law(name)
    durations, distances = np.array([[0.8], [1.2]]), np.array([0.5, 1.0, 1.5])

    def plan(distance: Real, duration: Real) -> Move:
        ramp = np.asarray(duration) / 3.0
        return (
            law.plan(distance, duration, ramp, ramp) if law.has_ramp_times else law.plan(distance, duration)
        )

    together = cycle_energy(axis, plan(distances, durations), 0.3)
    assert np.shape(together.net) == (2, 3)
    for (i, j), duration in np.ndenumerate(np.broadcast_to(durations, (2, 3))):
        alone = cycle_energy(axis, plan(float(distances[j]), float(duration)), 0.3)
        for field in ("net", "consumed", "regenerated", "rms_torque", "peak_torque"):
            assert float(getattr(together, field)[i, j]) == pytest.approx(
                float(getattr(alone, field)), rel=1e-12, abs=0.0
            )


def test_a_round_trip_has_no_dwell_unless_asked() -> None:
    """On a lifting axis, whose rest costs ``R (Kr G / eta / Kt)^2`` per second: the default round
    trip is the two moves alone, period 2 T; a 0.5 s dwell adds that power for 2 x 0.5 s."""
    axis = AxisModel(1.0, 1e-4, 0.01, 0.001, 0.1, 0.3, 0.5, 0.5, 1.0, efficiency=0.9)
    move = get_law("poly345").plan(1.0, 0.8)
    plain, rested = cycle_energy(axis, move), cycle_energy(axis, move, 0.5)
    assert float(plain.period) == 1.6 and float(rested.period) == 2.6
    holding = 1.0 * (0.3 / 0.9 / 0.5) ** 2  # W
    assert float(rested.net - plain.net) == pytest.approx(2 * 0.5 * holding, rel=1e-12, abs=0.0)
    assert float(plain.net) == float(cycle_energy(axis, move, 0.0).net)
