"""The wheel is complete: installed into a fresh venv, every command works from an empty folder.

The wheel is built from this checkout; the fresh venv gets it with ``--no-deps`` and sees this
environment's dependencies through a ``.pth`` line (a path so added is not a site folder, so the
checkout's editable-install finder does not come along: ``servo_energy`` is the wheel's).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The ``servo-energy`` command of a fresh venv holding only the wheel."""
    folder = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(folder), str(ROOT)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    (wheel,) = folder.glob("servo_energy-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
    for shipped in (
        "plants/cartesian_axis.toml",
        "scenarios/bench_direct_test_T.toml",
        "fmu_src/servo_trajectory_planner.py",
        "fmu_src/servo_plant/drivetrain.c",
        "viz/blueprint.py",
    ):
        assert f"servo_energy/shipped/{shipped}" in names, shipped
    venv = folder / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--no-deps", str(wheel)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    (Path(purelib) / "dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    return venv / "bin" / "servo-energy"


def command(installed: Path, cwd: Path, *arguments: str) -> subprocess.CompletedProcess[str]:
    environment = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    environment["XDG_CACHE_HOME"] = str(cwd / "cache")
    return subprocess.run(
        [str(installed), *arguments], cwd=cwd, capture_output=True, text=True, timeout=900, env=environment
    )


def test_every_command_runs_from_the_wheel_in_an_empty_folder(installed: Path, tmp_path: Path) -> None:
    origin = command(installed, tmp_path, "--version")
    assert origin.returncode == 0, origin.stderr
    where = subprocess.run(
        [str(installed.parent / "python"), "-c", "import servo_energy; print(servo_energy.__file__)"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert str(ROOT) not in where and "site-packages" in where  # the wheel's copy, not the checkout

    reproduced = command(installed, tmp_path, "reproduce", "--json")
    assert reproduced.returncode == 0, reproduced.stderr
    assert "137.8" in reproduced.stdout  # Table 2, trapezoidal Test T

    built = command(installed, tmp_path, "build-fmus", "--json")
    assert built.returncode == 0, built.stderr
    assert all(
        str(tmp_path / "cache" / "servo-energy" / "fmus") in p for p in json.loads(built.stdout)["fmus"]
    )

    copied = command(installed, tmp_path, "examples", "--copy", ".", "--json")
    assert copied.returncode == 0, copied.stderr
    scenario = tmp_path / "scenarios" / "one_point.toml"
    text = (tmp_path / "scenarios" / "cartesian_trapezoidal_test_T.toml").read_text()
    scenario.write_text(
        text.replace("start = 0.7", "values = [1.4]")
        .replace("stop = 2.0", "")
        .replace("step = 0.1                            # s\n", "", 1)
    )
    ran = command(
        installed,
        tmp_path,
        "run",
        str(scenario),
        "--round-trips",
        "1",
        "--rerun",
        "save",
        "run.rrd",
        "--json",
    )
    assert ran.returncode == 0, ran.stderr
    (point,) = json.loads(ran.stdout)["points"]
    assert point["T"] == 1.4 and abs(point["deviation_percent"]) < 0.1
    assert (tmp_path / "run.rrd").stat().st_size > 0

    exported = command(installed, tmp_path, "export-ssp", "bench_direct_test_T", "-o", "bench.ssp", "--json")
    assert exported.returncode == 0, exported.stderr
    assert zipfile.is_zipfile(tmp_path / "bench.ssp")
    # a whole machine: the schedule optimiser and the co-simulation with the compiled DcBus
    scheduled = command(installed, tmp_path, "schedule", "gantry_pick_place", "--schedules", "2000", "--json")
    assert scheduled.returncode == 0, scheduled.stderr
    plans = json.loads(scheduled.stdout)
    assert plans["scheduled"]["grid_J"] <= plans["programmed"]["grid_J"]
    machine = command(installed, tmp_path, "run", "gantry_pick_place", "--json")
    assert machine.returncode == 0, machine.stderr
    assert abs(json.loads(machine.stdout)["runs"]["programmed"]["grid_deviation_percent"]) < 0.5
    assert not (tmp_path / "build").exists()  # nothing written into the working folder unasked
