"""Machine cycles for the tests: the shipped gantry cycle at random durations, offsets and buses."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from servo_energy.machine import MachineBus
from servo_energy.machine_cycle import MachineCycle, Schedule, load_machine_cycle
from servo_energy.plant import Plant
from servo_energy.schedule import place, shortest_durations

CYCLE = Path(__file__).resolve().parents[1] / "scenarios" / "gantry_pick_place.toml"


def random_cycle(
    seed: int, capacitance: float, supply: str = "rectifier", supply_voltage: float | None = None
) -> tuple[MachineCycle, Schedule]:
    """The shipped gantry cycle on a bus of ``capacitance`` F (and ``supply_voltage`` V, if given),
    with random durations and offsets."""
    rng = np.random.default_rng(seed)
    cycle = load_machine_cycle(CYCLE)
    bus = cycle.machine.bus
    machine = replace(
        cycle.machine,
        bus=MachineBus(
            supply,
            replace(
                bus.bus, capacitance=capacitance, supply_voltage=supply_voltage or bus.bus.supply_voltage
            ),
            0.95 if supply != "rectifier" else 1.0,
        ),
    )
    cycle = cycle.with_machine(machine)
    shortest = shortest_durations(cycle)
    for _ in range(100):
        durations = np.array(
            [
                lo + rng.uniform(0.0, 0.5) * (m.bounds[1] - lo)
                for lo, m in zip(shortest, cycle.moves, strict=True)
            ]
        )
        starts, fits = place(cycle, durations, rng.uniform(0.0, 1.0, len(cycle.moves)))
        if fits:
            return cycle, Schedule(starts, durations)
    raise AssertionError("no random schedule fits")


def with_profile(cycle: MachineCycle, profile: str, axis: int | None = None) -> MachineCycle:
    """``cycle`` with every move (of ``axis``, if given) planned by the law ``profile``."""
    moves = tuple(
        replace(move, profile=profile) if axis is None or move.axis == axis else move for move in cycle.moves
    )
    return replace(cycle, moves=moves)


def one_axis_cycle(
    capacitance: float, profile: str, scale: float = 1.0, supply: str = "rectifier"
) -> tuple[MachineCycle, Schedule]:
    """The gantry cycle's X moves alone (out and back, nothing they follow), ``scale`` times as
    far, planned by ``profile``, on a ``supply`` bus of ``capacitance`` F; Y and Z hold still."""
    cycle, _ = random_cycle(1, capacitance, supply)
    moves = tuple(
        replace(m, after=(), profile=profile, distance=scale * m.distance) for m in cycle.moves if m.axis == 0
    )
    cycle = replace(cycle, moves=moves)
    return cycle, cycle.programmed


def with_axis_plant(cycle: MachineCycle, index: int, plant: Plant) -> MachineCycle:
    """``cycle`` with machine axis ``index`` on ``plant``."""
    axes = list(cycle.machine.axes)
    axes[index] = replace(axes[index], plant=plant)
    return cycle.with_machine(replace(cycle.machine, axes=tuple(axes)))
