"""Rerun traces: saved to .rrd, read back, checked against the co-simulation's own results."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from conftest import ROOT, run_command, scenario_copy
from servo_energy.rerun_log import SIGNALS, entity, load_blueprint
from servo_energy.scenario import load_scenario
from servo_energy.store import PointStore


def read(path: Path) -> tuple[dict[str, np.ndarray], set[str]]:
    """Every temporal series of a recording (entity -> values) and its static entities."""
    series: dict[str, list[np.ndarray]] = {}
    static: set[str] = set()
    for chunk in RrdReader(path).stream():
        if chunk.is_static:
            static.add(chunk.entity_path)
            continue
        batch = chunk.to_record_batch()
        values = np.concatenate(batch.column("Scalars:scalars").to_numpy(zero_copy_only=False))
        series.setdefault(chunk.entity_path, []).append(values)
    return {k: np.concatenate(v) for k, v in series.items()}, static


def test_saved_recording_holds_every_series_of_every_point(fmus: Path, tmp_path: Path) -> None:
    small = scenario_copy(tmp_path, "bench_planetary_test_t1", ("stop = 1.5", "stop = 0.6"))
    rrd, out = tmp_path / "sweep.rrd", tmp_path / "out"
    command = run_command(small, fmus, "--out", str(out), "--rerun", "save", str(rrd), "--json")
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    series, static = read(rrd)
    scenario = dataclasses.replace(load_scenario(small), round_trips=1)
    results = PointStore(out, scenario).completed()
    assert len(results) == 3
    for result in results.values():
        root = f"/{entity(result.point)}"
        assert f"{root}/info" in static
        rows = len(result.trace.time)
        for group, name, signal, _ in SIGNALS:
            path = f"{root}/{group}/{name}"
            assert path in static  # the series' name and colour, logged once
            assert len(series[path]) == rows
            np.testing.assert_array_equal(series[path], result.trace[signal])
    ordered = [results[k] for k in sorted(results)]
    np.testing.assert_array_equal(series["/sweep/energy/cosim"], [r.energy_cosim for r in ordered])
    np.testing.assert_array_equal(
        series["/sweep/energy/closed_form"], [r.energy_closed_form for r in ordered]
    )
    assert "/plant" in static  # the plant record, once
    assert "/t1_0.3s/position/reference" in series and "/T_3s/position/reference" not in series


def test_blueprint_lives_in_viz_and_is_user_replaceable(tmp_path: Path) -> None:
    blueprint = load_blueprint()(["T_1s", "T_2s"], "T")
    assert type(blueprint).__name__ == "Blueprint"
    custom = tmp_path / "mine.py"
    custom.write_text(
        "import rerun.blueprint as rrb\n\ndef blueprint(points, varied):\n"
        "    return rrb.Blueprint(rrb.TimeSeriesView(origin='/sweep'))\n"
    )
    assert type(load_blueprint(custom)(["x"], "T")).__name__ == "Blueprint"
    broken = tmp_path / "broken.py"
    broken.write_text("x = 1\n")
    with pytest.raises(ValueError, match="defines no blueprint"):
        load_blueprint(broken)


def test_rerun_argument_errors_exit_2() -> None:
    scenario = str(ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml")
    for args, needle in (
        (["--rerun", "save", "trace.txt"], "ending in .rrd"),
        (["--rerun", "show"], "--rerun"),
        (["--rerun", "spawn", "x"], "takes spawn"),
    ):
        done = subprocess.run(
            [sys.executable, "-m", "servo_energy", "run", scenario, *args],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=ROOT,
        )
        assert done.returncode == 2 and needle in done.stderr and len(done.stderr.strip().splitlines()) == 1
