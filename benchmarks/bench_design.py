"""The design sweep of the README, evaluated and written: seconds, combinations/s, wall, memory.

Run:  python benchmarks/bench_design.py

50 x 50 x 20 Cartesian-axis plants (rotor inertia, load mass, viscous friction) x 5 laws x
20 move times, with the record's speed and torque limits, as ``servo-energy design`` runs it:
the evaluation (``design_sweep``) and the table (``write_table``, CSV) timed apart, and the
process's peak memory.  Prints the figures for docs/performance.md.
"""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from servo_energy.design import Baseline, design_sweep, write_table
from servo_energy.plant_record import load_plant

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    plant = load_plant(ROOT / "plants" / "cartesian_axis.toml")
    varied = {
        "motor.inertia": np.linspace(0.002, 0.03, 50),
        "load.mass": np.linspace(20.0, 300.0, 50),
        "friction.viscous": np.linspace(0.0, 100.0, 20),
    }
    durations = np.linspace(0.3, 3.0, 20)
    start = time.perf_counter()
    result = design_sweep(plant, 0.25, varied, durations, Baseline("trapezoidal", 1.0, 0.3333))
    evaluated = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as scratch:
        write_table(result, Path(scratch) / "design.csv")
    total = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        "| design sweep (README example, limits checked) | combinations | evaluation / s "
        "| with the table / s | table / evaluation | combinations/s | peak memory / MB |"
    )
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {len(result.baseline_energy)} plants x 5 laws x 20 T | {result.combinations:,} "
        f"| {evaluated:.2f} | {total:.2f} | {total / evaluated:.2f}x "
        f"| {result.combinations / evaluated:,.0f} | {peak:.0f} |"
    )
    print(f"\nfeasible choices: {int(np.sum(result.best.feasible))} of {len(result.baseline_energy)} plants")


if __name__ == "__main__":
    main()
