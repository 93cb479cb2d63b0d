"""Sweeps at scale, side by side in one run: 1 process, 2 worker processes, a 2-worker Dask
cluster; the cost of streaming to Rerun.  (The design sweep: bench_design.py.)

Run:  python benchmarks/bench_scale.py
Prints markdown tables for docs/performance.md.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

from distributed import LocalCluster

from servo_energy.fmi.build import build_fmus
from servo_energy.rerun_log import RerunStream
from servo_energy.scenario import load_scenario
from servo_energy.sweep import run_scenario

ROOT = Path(__file__).resolve().parents[1]
# the shipped Test T sweep (14 points), 2 round trips per point: a sweep long enough that the
# workers' start (a Python process importing numpy, fmpy, the FMUs) is paid once, as in real use
SWEEP = load_scenario(ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml").with_round_trips(2)


def timed(function) -> float:  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def main() -> None:
    with tempfile.TemporaryDirectory() as scratch:
        fmus = Path(scratch) / "fmus"
        build_fmus(fmus)
        run_scenario(dataclasses.replace(SWEEP, values=SWEEP.values[:1]), fmus)  # warm the FMU cache
        serial = timed(lambda: run_scenario(SWEEP, fmus))
        pooled = timed(lambda: run_scenario(SWEEP, fmus, workers=2))
        with LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster:
            address = cluster.scheduler_address
            run_scenario(
                dataclasses.replace(SWEEP, values=SWEEP.values[:2]), fmus, scheduler=address
            )  # warm up
            dask = timed(lambda: run_scenario(SWEEP, fmus, scheduler=address))
        stream = RerunStream(SWEEP, "save", Path(scratch) / "sweep.rrd", None, announce=False)
        streamed = timed(lambda: stream.close(run_scenario(SWEEP, fmus, finished=stream.point)))
        plain = timed(lambda: run_scenario(SWEEP, fmus))
    n = len(SWEEP.values)
    print(
        f"| {n} sweep points (Cartesian axis, 2 round trips) | seconds | points/s | speed-up | efficiency |"
    )
    print("|---|---|---|---|---|")
    for label, seconds in (("1 process", serial), ("2 worker processes", pooled), ("Dask, 2 workers", dask)):
        print(
            f"| {label} | {seconds:.2f} | {n / seconds:.2f} | {serial / seconds:.2f}x | "
            f"{serial / seconds / (1 if label == '1 process' else 2):.0%} |"
        )
    print(
        f"\nStreaming to Rerun (save to .rrd, send_columns per point): {streamed:.2f} s "
        f"against {plain:.2f} s "
        f"without: {100 * (streamed / plain - 1):+.1f} %\n"
    )


if __name__ == "__main__":
    main()
