"""The piecewise round trip of an unbalanced rotary load against the same load balanced, per law,
side by side in one run.

Run:  python benchmarks/bench_unbalance.py [MOVES]     (default 2000)

The shipped index table (plants/index_table.toml: 7.85 N m of unbalance, eta = 0.92), a sweep of
MOVES distances over 0.5 ... 3 rad in 1 s, both directions, one vectorised ``move_profile`` call
per direction; and the same table with ``unbalance_torque = 0``.  Interleaved, best of 5.  The
unbalanced load takes every law to the Gauss-Legendre pieces (the trapezoid and the cycloid
leave their closed forms), cuts each phase at every ``UNBALANCE_STEP`` of rotation, and refines
every piece's peak.  Prints a markdown table for docs/performance.md.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from servo_energy.coefficients import round_trip
from servo_energy.laws import PROFILES, get_law
from servo_energy.piecewise import move_profile
from servo_energy.plant import AxisModel
from servo_energy.plant_record import load_plant

ROOT = Path(__file__).resolve().parents[1]
UNBALANCED = load_plant(ROOT / "plants" / "index_table.toml").axis()
BALANCED = replace(UNBALANCED, unbalance_torque=0.0)
REPEATS = 5


def round_trip_seconds(axis: AxisModel, name: str, distances: np.ndarray) -> tuple[float, float]:
    """``(seconds, mean consumed energy in J)`` of the forward and return moves over ``distances``."""
    law = get_law(name, round_trip(axis))
    ramp = 1.0 / 3.0 if law.has_ramp_times else None
    move = law.plan(distances, 1.0, ramp, ramp)
    start = time.perf_counter()
    consumed = sum(move_profile(axis, move, direction).consumed for direction in (1, -1))
    return time.perf_counter() - start, float(np.mean(consumed))


def main() -> None:
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    distances = np.linspace(0.5, 3.0, count)
    print(
        f"| law | {count} round trips, balanced: s | unbalanced: s | ratio | "
        "mean consumed, balanced / unbalanced: J |\n|---|---:|---:|---:|---:|"
    )
    for name in PROFILES:
        best = {"balanced": np.inf, "unbalanced": np.inf}
        energy = {}
        for _ in range(REPEATS):
            for label, axis in (("balanced", BALANCED), ("unbalanced", UNBALANCED)):
                seconds, energy[label] = round_trip_seconds(axis, name, distances)
                best[label] = min(best[label], seconds)
        print(
            f"| {name} | {best['balanced']:.3f} | {best['unbalanced']:.3f} | "
            f"{best['unbalanced'] / best['balanced']:.1f}x | "
            f"{energy['balanced']:.2f} / {energy['unbalanced']:.2f} |"
        )


if __name__ == "__main__":
    main()
