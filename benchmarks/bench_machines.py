"""Machines on one DC bus: schedules per second, the optimiser on the gantry, the co-simulation's speed.

Run:  python benchmarks/bench_machines.py [SCHEDULES]     (default 1000000)

The shipped gantry cycle (scenarios/gantry_pick_place.toml: X, Y, Z, eight moves, 4.8 s), side by
side in one run:

- the screen: ``SCHEDULES`` schedules of the programmed durations on the cell grid, per second;
- the exact bus closed form, one schedule at a time (:func:`servo_energy.bus_cycle.bus_cycle`) and
  vectorised over many (:func:`servo_energy.bus_batch.bus_cycles`), schedules per second;
- the optimiser (``optimise_schedule``): screen and refinement, s, and what it found;
- the three-axis co-simulation through the FMUs (3 AxisSchedule, 3 ServoPlant, DcBus, 4 meters),
  its real-time factor, beside the closed form of the same cycles.

Prints a markdown table for docs/performance.md.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from servo_energy.bus_batch import bus_cycles
from servo_energy.bus_cycle import bus_cycle
from servo_energy.fmi.build import build_fmus
from servo_energy.machine_cosim import run_machine
from servo_energy.machine_cycle import Schedule, load_machine_cycle
from servo_energy.schedule import optimise_schedule, place, screen

ROOT = Path(__file__).resolve().parents[1]
CYCLE = load_machine_cycle(ROOT / "scenarios" / "gantry_pick_place.toml")


def main() -> None:
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    durations = CYCLE.programmed.durations
    screen(CYCLE, durations, 1000)  # warm up
    start = time.perf_counter()
    _, _, screened = screen(CYCLE, durations, count)
    screen_seconds = time.perf_counter() - start
    rng = np.random.default_rng(1)
    starts, fits = place(CYCLE, durations, rng.uniform(0.0, 1.0, (60, len(CYCLE.moves))))
    start = time.perf_counter()
    for row in starts[fits]:
        bus_cycle(CYCLE, Schedule(row, durations))
    exact_rate = int(np.sum(fits)) / (time.perf_counter() - start)
    many, many_fits = place(CYCLE, durations, rng.uniform(0.0, 1.0, (500, len(CYCLE.moves))))
    bus_cycles(CYCLE, many[many_fits][:5], durations)  # warm up
    start = time.perf_counter()
    bus_cycles(CYCLE, many[many_fits], durations)
    batch_rate = int(np.sum(many_fits)) / (time.perf_counter() - start)
    start = time.perf_counter()
    result = optimise_schedule(CYCLE, count)
    optimiser_seconds = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as folder:
        fmus = Path(folder)
        build_fmus(fmus)
        run_machine(CYCLE, CYCLE.programmed, fmus)  # warm up: extract and load the FMUs
        start = time.perf_counter()
        run = run_machine(CYCLE, CYCLE.programmed, fmus)
        cosim_seconds = time.perf_counter() - start
    start = time.perf_counter()
    bus_cycle(CYCLE, CYCLE.programmed, CYCLE.cycles)
    closed_seconds = time.perf_counter() - start
    simulated = CYCLE.period * CYCLE.cycles
    steps = simulated / CYCLE.step
    record = run.record()
    print("| what | measured |")
    print("|---|---|")
    print(
        f"| screen, {screened} schedules (cells of {CYCLE.period / 256 * 1e3:.2f} ms) | "
        f"{screen_seconds:.2f} s: {screened / screen_seconds:.3g} schedules/s |"
    )
    print(
        f"| exact bus closed form, one schedule | {exact_rate:.0f} schedules/s "
        f"({1e3 / exact_rate:.1f} ms each) |"
    )
    print(
        f"| exact bus closed form, vectorised over {int(np.sum(many_fits))} schedules | "
        f"{batch_rate:.0f} schedules/s ({batch_rate / exact_rate:.1f}x one by one) |"
    )
    print(
        f"| optimiser on the gantry ({count} screened) | {optimiser_seconds:.1f} s: "
        f"screen {result.screen_seconds:.1f} s, "
        f"refinement {result.refine_seconds:.1f} s ({result.evaluations} exact closed forms) |"
    )
    print(
        f"| grid energy found | programmed {result.programmed.bus.grid:.2f} J, own optimum "
        f"{result.own_optimum.bus.grid:.2f} J, scheduled {result.scheduled.bus.grid:.2f} J per cycle |"
    )
    print(
        f"| 3-axis co-simulation, {simulated:g} s at {CYCLE.step * 1e3:g} ms | {cosim_seconds:.2f} s: "
        f"{simulated / cosim_seconds:.1f}x real time, {cosim_seconds / steps * 1e6:.0f} us per step |"
    )
    print(
        f"| the closed form of the same {CYCLE.cycles} cycles | {closed_seconds * 1e3:.0f} ms "
        f"({cosim_seconds / closed_seconds:.0f}x faster than co-simulating) |"
    )
    print(
        f"| co-simulated vs closed form | grid {record['grid_deviation_percent']:+.3f} %, "
        f"chopper {record['chopper_deviation_percent']:+.3f} %, balance {record['balance_residual']:.1g} |"
    )


if __name__ == "__main__":
    main()
