"""Sweeps at scale: worker processes and a real Dask cluster give the serial results; resume."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import pytest
from distributed import LocalCluster

from conftest import ROOT, run_command, scenario_copy
from servo_energy.scenario import load_scenario
from servo_energy.store import PointStore
from servo_energy.sweep import run_scenario

SCENARIO = ROOT / "scenarios" / "cartesian_cycloidal_test_t1.toml"


def small():  # type: ignore[no-untyped-def]
    scenario = load_scenario(SCENARIO).with_round_trips(1)
    return dataclasses.replace(scenario, values=scenario.values[:4])


def records(result) -> list[dict]:  # type: ignore[no-untyped-def,type-arg]
    return [p.record() for p in result.points]


def test_workers_and_dask_equal_the_serial_run_point_by_point(fmus: Path) -> None:
    scenario = small()
    serial = run_scenario(scenario, fmus)
    pooled = run_scenario(scenario, fmus, workers=2)
    assert records(pooled) == records(serial)  # exactly: the same FMUs, the same arithmetic
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        distributed = run_scenario(scenario, fmus, scheduler=cluster.scheduler_address)
    assert records(distributed) == records(serial)
    for a, b in zip(serial.points, distributed.points, strict=True):
        assert (a.trace.time == b.trace.time).all()
        assert all((a.trace[k] == b.trace[k]).all() for k in a.trace.signals)


def test_an_interrupted_sweep_keeps_its_points_and_resume_runs_only_the_rest(
    fmus: Path, tmp_path: Path
) -> None:
    scenario = small()
    out = tmp_path / "out"
    store = PointStore(out, scenario)
    store.open(resume=False)

    class Interrupted(Exception):
        pass

    def interrupt_after_two(result) -> None:  # type: ignore[no-untyped-def]
        store.save(result)
        if len(list((out / "points").glob("*.json"))) == 2:
            raise Interrupted

    with pytest.raises(Interrupted):
        run_scenario(scenario, fmus, finished=interrupt_after_two)
    assert len(store.completed()) == 2 and not (out / "result.json").exists()
    ran = []
    resumed = run_scenario(
        scenario, fmus, done=store.completed(), finished=lambda r: ran.append(r.point.index)
    )
    assert ran == [2, 3]  # only the missing points
    store.finish(resumed)
    assert records(resumed) == records(run_scenario(scenario, fmus))
    # a changed scenario does not pick up the old points
    other = dataclasses.replace(scenario, dwell=0.3)
    assert PointStore(out, other).completed() == {}


def test_run_cli_with_workers_out_and_resume(fmus: Path, tmp_path: Path) -> None:
    scenario = scenario_copy(tmp_path, "cartesian_cycloidal_test_t1", ("stop = 0.5", "stop = 0.3"))
    out = tmp_path / "out"
    args = run_command(scenario, fmus, "--out", str(out), "--json")
    first = subprocess.run([*args, "--workers", "2"], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert first.stderr == ""  # quiet under --json: no progress bar
    (out / "points" / "001_t1=0.275.json").unlink()  # as if interrupted before that point finished
    again = subprocess.run([*args, "--resume"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["points"] == json.loads(first.stdout)["points"]
    bad = subprocess.run([*args[:-3], "--resume"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--resume" in bad.stderr
