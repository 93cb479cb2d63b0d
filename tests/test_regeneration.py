"""The regeneration policies on round trips whose pieces are known numbers: parsing, labels, the
split into moves and dwells, and the DC bus's capacitor scanned to its periodic state.

Each expected value is worked out by hand in the test's docstring or comment, from the policy's
definition in :mod:`servo_energy.regeneration`.
"""

from __future__ import annotations

import numpy as np
import pytest

from servo_energy.errors import InputError
from servo_energy.regeneration import NET, BusModel, CycleEnergy, Policy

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


def fresh(text: str) -> str:
    """``text`` as a string object of its own, as a name read from a file or the command line
    is (not the interned literal of the same value)."""
    built = "".join(list(text))
    assert built == text and built is not text
    return built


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
    (5, 10, ..., 35 after trip 7), so the scan must run on to the trip that fills it: the
    periodic trip draws nothing and burns 5 J.  The first 8
    trips burn 5 J in all (only the 8th: 35 + 10 > 40)."""
    cycle = cycle_of([-10.0, 5.0])
    assert [float(x) for x in cycle.bus(IDEAL_BUS)] == pytest.approx([0.0, 5.0], abs=1e-12)
    assert [float(x) for x in cycle.bus(IDEAL_BUS, 8)] == pytest.approx([0.0, 5.0 / 8.0], abs=1e-12)


def test_a_sweep_of_buses_is_priced_round_trip_by_round_trip() -> None:
    """The two round trips above side by side (a sweep along the second axis): each keeps its own
    grid and chopper energy, (0, 10) J and (0, 5) J."""
    cycle = cycle_of([[5.0, -10.0], [-15.0, 5.0]])
    grid, chopper = cycle.bus(IDEAL_BUS)
    assert grid.tolist() == pytest.approx([0.0, 0.0], abs=1e-12)
    assert chopper.tolist() == pytest.approx([10.0, 5.0], abs=1e-12)
    assert cycle.net.tolist() == [-10.0, -5.0]
    assert cycle.consumed.tolist() == [5.0, 5.0]
    assert cycle.regenerated.tolist() == [15.0, 10.0]
