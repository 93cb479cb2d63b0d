"""Made-up results for the output tests.

A sweep's: a scenario's real sweep points, each energy field its own number and each signal its own
ramp, so that a value shown under the wrong label, or a series on the wrong entity, cannot pass.
A schedule's: real plans of the shipped gantry (the program as written, each move at its own
optimum, and the best schedule of a small screen) without the exact refinement, which takes tens of
seconds and is tested in ``tests/test_machines.py``; its timings made up.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from conftest import ROOT
from servo_energy.bus_cycle import bus_cycle
from servo_energy.cosim import Trace
from servo_energy.machine_cycle import MachineCycle, Schedule, load_machine_cycle
from servo_energy.scenario import Scenario
from servo_energy.schedule import Plan, ScheduleResult, fitted, own_optimum, place, screen, shortest_durations
from servo_energy.sweep import PointResult

GANTRY = ROOT / "scenarios" / "gantry_pick_place.toml"
#: the screen's time, s: the rate screened / SCREEN_SECONDS is no whole number (so / is not //)
SCREEN_SECONDS = 0.7


def made_up_points(
    scenario: Scenario, signals: Sequence[str] = (), cheapest_closed: int = 0, cheapest_cosim: int = 0
) -> list[PointResult]:
    """Each point of ``scenario``: energies (J) apart by field and point, the closed form's and the
    co-simulation's least at the points given; the ``j``-th signal ``(j + 1) t + 10 k`` at point
    ``k`` over 50 ms."""
    time = np.arange(50) * 1e-3
    results = []
    for point in scenario.points():
        k = point.index
        results.append(
            PointResult(
                point=point,
                energy_cosim=100.0 + abs(k - cheapest_cosim) + 0.011,
                energy_consumed=110.0 + k + 0.022,
                energy_regenerated=3.0 + k + 0.033,
                energy_grid=120.0 + k + 0.044,
                energy_brake_generated=0.0,
                energy_chopper=0.5 + k,
                energy_closed_form=100.0 + abs(k - cheapest_closed) + 0.066,
                closed_consumed=110.0 + k + 0.077,
                closed_bus_grid=120.0 + k + 0.088,
                closed_bus_chopper=0.5 + k,
                balance_residual=1e-9,
                trace=Trace(time, {name: (j + 1) * time + 10.0 * k for j, name in enumerate(signals)}),
            )
        )
    return results


def plan_of(cycle: MachineCycle, schedule: Schedule) -> Plan:
    return Plan(schedule, bus_cycle(cycle, schedule))


def screened_gantry() -> ScheduleResult:
    """The gantry's programmed plan, its moves' own optima each as early as it may, and the best of
    a screen of 2000 schedules as the one found."""
    cycle = load_machine_cycle(GANTRY)
    shortest = shortest_durations(cycle)
    own = fitted(cycle, shortest, own_optimum(cycle, shortest))
    fractions, _, screened = screen(cycle, own, 2000)
    plans = []
    for chosen in (np.zeros(len(cycle.moves)), fractions[0]):
        starts, fits = place(cycle, own, chosen)
        assert bool(fits)
        plans.append(plan_of(cycle, Schedule(starts, own)))
    return ScheduleResult(
        cycle=cycle,
        programmed=plan_of(cycle, cycle.programmed),
        own_optimum=plans[0],
        scheduled=plans[1],
        shortest=shortest,
        screened=screened,
        screen_seconds=SCREEN_SECONDS,
        refine_seconds=1.5,
        evaluations=7,
        fractions=fractions[0],
    )
