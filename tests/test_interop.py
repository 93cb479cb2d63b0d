"""Interop, tested in the other tools: the exported SSP of every shipped scenario in libcosim,
fmpy.ssp and OMSimulator's CLI gets our numbers; every FMU passes the FMU Compliance Checker;
a refused parameter is an fmi2Error the host survives.

OMSimulator and the checker come from ``../shared/tools`` (built for this machine); where
they are absent (a user's machine) their tests skip with the reason.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT, scenario_copy
from servo_energy.fmi.build import BUILDS, FmuBuild
from servo_energy.machine_cycle import is_machine_cycle
from servo_energy.scenario import load_scenario
from servo_energy.ssp import export_ssp, identifier
from servo_energy.sweep import run_point
from ssp_hosts import (
    TOOLS,
    clean_verdict,
    omsimulator_values,
    run_checker,
    run_omsimulator,
    stop_time,
    tool,
)

SCENARIOS = sorted(p.stem for p in (ROOT / "scenarios").glob("*.toml") if not is_machine_cycle(p))
Exported = dict[str, tuple[Path, dict[str, float]]]
COMPARED = ("meter.motor_energy", "meter.grid_energy", "meter.brake_energy", "plant.energy_electrical")


def unpacked_tool(tmp_path_factory: pytest.TempPathFactory, name: str, binary: str) -> Path:
    path = tool(name, binary, tmp_path_factory.mktemp(name))
    if path is None:
        pytest.skip(f"{TOOLS / name} is absent: {name} is tested where the project's shared tools are")
    return path


@pytest.fixture(scope="session")
def omsimulator(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return unpacked_tool(tmp_path_factory, "omsimulator", "bin/OMSimulator")


@pytest.fixture(scope="session")
def fmucheck(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return unpacked_tool(tmp_path_factory, "fmucheck", "bin/fmuCheck.linux64")


@pytest.fixture(scope="session")
def exported(fmus: Path, tmp_path_factory: pytest.TempPathFactory) -> Exported:
    """Per shipped scenario (one round trip, its first point): the SSP and our master's energies, J."""
    folder = tmp_path_factory.mktemp("ssp")
    out = {}
    for name in SCENARIOS:
        scenario = load_scenario(scenario_copy(folder, name)).with_round_trips(1)
        point = scenario.points()[0]
        ours = run_point(scenario, point, fmus)
        final = {name: float(ours.trace[name][-1]) for name in COMPARED}
        out[name] = (export_ssp(scenario, point, fmus, folder / f"{name}.ssp"), final)
    return out


def in_host(host: str, *packages: Path) -> list[dict]:  # type: ignore[type-arg]
    done = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "ssp_hosts.py"), host, *map(str, packages)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


def assert_our_numbers(values: dict[str, float], ours: dict[str, float]) -> None:
    for name in COMPARED:
        assert values[name] == pytest.approx(ours[name], rel=1e-3, abs=1e-6), name


def test_the_ssp_is_readable_and_names_an_identifier(exported: Exported) -> None:
    package, _ = exported["cartesian_trapezoidal_test_T"]
    assert package.stat().st_mode & 0o777 == 0o666 & ~_umask()
    with zipfile.ZipFile(package) as archive:
        ssd = archive.read("SystemStructure.ssd").decode()
        assert {"resources/planner.ssv", "resources/plant.ssv", "resources/belt_ServoPlant.fmu"} <= set(
            archive.namelist()
        )
    assert 'name="cartesian_trapezoidal_test_T"' in ssd and "Cartesian axis, trapezoidal, Test T" in ssd
    assert 'type="com.opensimulationplatform"' in ssd and 'type="org.openmodelica"' in ssd
    assert "ssc:String" not in ssd and "Enumeration" not in ssd
    assert identifier("3 axes, Test T!") == "_3_axes_Test_T"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_every_scenario_runs_unchanged_in_libcosim(exported: Exported) -> None:
    results = in_host("libcosim", *(exported[name][0] for name in SCENARIOS))
    for name, result in zip(SCENARIOS, results, strict=True):
        assert result["ok"], (name, result["error"])
        assert_our_numbers(result["values"], exported[name][1])


def test_every_scenario_runs_in_fmpy_ssp(exported: Exported) -> None:
    for name in SCENARIOS:
        (result,) = in_host("fmpy", exported[name][0])
        assert result["ok"], (name, result["error"])
        assert_our_numbers(result["values"], exported[name][1])


def test_every_scenario_runs_unchanged_in_omsimulator(
    exported: Exported, omsimulator: Path, tmp_path: Path
) -> None:
    for name in SCENARIOS:
        package, ours = exported[name]
        result = tmp_path / f"{name}.csv"
        done = run_omsimulator(omsimulator, package, result)
        # pythonfmu's teardown can corrupt the heap at exit, after the results are written
        # (docs/fmus.md): judge the run by its results, and accept only that abort
        exit_abort = done.returncode == -signal.SIGABRT and "corrupted" in done.stderr
        assert done.returncode == 0 or exit_abort, (name, done.stdout[-2000:], done.stderr[-2000:])
        last_time, values = omsimulator_values(result, identifier(name))
        assert last_time == pytest.approx(stop_time(str(package)))
        assert_our_numbers(values, ours)


def broken(package: Path, target: Path, component: str, name: str, value: str) -> Path:
    """A copy of ``package`` whose ``component``.``name`` is ``value``."""
    with zipfile.ZipFile(package) as source, zipfile.ZipFile(target, "w") as copy:
        for entry in source.namelist():
            data = source.read(entry)
            if entry == f"resources/{component}.ssv":
                text = data.decode()
                text, count = re.subn(
                    rf'(name="{re.escape(name)}">\s*<ssv:\w+ value=")[^"]*', rf"\g<1>{value}", text
                )
                assert count == 1
                data = text.encode()
            copy.writestr(entry, data)
    return target


def test_libcosim_survives_a_refused_planner_logs_a_refused_plant(exported: Exported, tmp_path: Path) -> None:
    package, ours = exported["cartesian_trapezoidal_test_T"]
    # the pythonfmu planner: an error logged, its steps discarded: libcosim stops that run, goes on
    bad_planner = broken(package, tmp_path / "planner.ssp", "planner", "distance", "1e300")
    failed, good = in_host("libcosim", bad_planner, package)
    assert not failed["ok"] and good["ok"]
    assert_our_numbers(good["values"], ours)
    # the compiled plant returns fmi2Error, as FMI says; libcosim (libcosimpy 0.0.6) logs our message,
    # then its worker's exception ends the process (std::terminate): a libcosim limit, docs/fmus.md
    bad_plant = broken(package, tmp_path / "plant.ssp", "plant", "motor.inertia", "-1.0")
    done = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "ssp_hosts.py"), "libcosim", str(bad_plant)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert "motor.inertia = -1 kg.m2: must be > 0" in done.stdout + done.stderr


def test_omsimulator_survives_refused_parameters(
    exported: Exported, omsimulator: Path, tmp_path: Path
) -> None:
    package, _ = exported["cartesian_trapezoidal_test_T"]
    for component, name, value, needle in (
        ("plant", "motor.inertia", "-1.0", "motor.inertia = -1 kg.m2: must be > 0"),
        ("planner", "distance", "1e300", "fmi2ExitInitializationMode"),
    ):
        bad = broken(package, tmp_path / f"{component}.ssp", component, name, value)
        done = run_omsimulator(omsimulator, bad, tmp_path / f"{component}.csv")
        assert done.returncode >= 0, f"OMSimulator died of signal {-done.returncode}"  # it survives
        assert needle in done.stdout + done.stderr, (done.stdout[-2000:], done.stderr[-2000:])


@pytest.mark.parametrize("job", BUILDS, ids=lambda job: f"{job.kind or 'any'}/{job.model}")
def test_every_fmu_passes_the_compliance_checker(
    job: FmuBuild, fmus: Path, fmucheck: Path, tmp_path: Path
) -> None:
    log, status = run_checker(fmucheck, job.path(fmus), tmp_path, python=job.script is not None)
    assert clean_verdict(log), log[-2000:]
    if job.model not in ("TrajectoryPlanner", "AxisSchedule"):  # docs/fmus.md: pythonfmu exits with numpy
        assert status == 0, (status, log[-2000:])


MACHINE_COMPARED = (
    "bus.energy_grid",
    "bus.energy_chopper",
    "bus_meter.grid_energy",
    "z_plant.energy_dc_link",
)


@pytest.fixture(scope="session")
def machine_exported(
    fmus: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, dict[str, float], float]:
    """The shipped gantry cycle's SSP, our master's final values, and the closed-form grid energy (J)."""
    from servo_energy.machine_cosim import run_machine
    from servo_energy.machine_cycle import load_machine_cycle
    from servo_energy.ssp import export_machine_ssp

    folder = tmp_path_factory.mktemp("machine_ssp")
    cycle = load_machine_cycle(ROOT / "scenarios" / "gantry_pick_place.toml")
    ours = run_machine(cycle, cycle.programmed, fmus)
    final = {name: float(ours.trace[name][-1]) for name in MACHINE_COMPARED}
    package = export_machine_ssp(cycle, cycle.programmed, fmus, folder / "gantry_pick_place.ssp")
    return package, final, ours.closed.grid * cycle.cycles


def assert_machine_numbers(values: dict[str, float], ours: dict[str, float], closed_grid: float) -> None:
    for name in MACHINE_COMPARED:
        assert values[name] == pytest.approx(ours[name], rel=1e-3), name
    assert values["bus.energy_grid"] == pytest.approx(closed_grid, rel=5e-3)
    assert abs(values["bus.energy_balance_residual"]) <= 1e-9 * values["bus.energy_grid"]


def test_the_machine_runs_unchanged_in_libcosim(
    machine_exported: tuple[Path, dict[str, float], float],
) -> None:
    package, ours, closed = machine_exported
    (result,) = in_host("libcosim", package)
    assert result["ok"], result["error"]
    assert_machine_numbers(result["values"], ours, closed)


def test_the_machine_runs_in_fmpy_ssp(machine_exported: tuple[Path, dict[str, float], float]) -> None:
    package, ours, closed = machine_exported
    (result,) = in_host("fmpy", package)
    assert result["ok"], result["error"]
    assert_machine_numbers(result["values"], ours, closed)


def test_the_machine_runs_unchanged_in_omsimulator(
    machine_exported: tuple[Path, dict[str, float], float], omsimulator: Path, tmp_path: Path
) -> None:
    package, ours, closed = machine_exported
    result = tmp_path / "gantry.csv"
    done = run_omsimulator(omsimulator, package, result)
    exit_abort = done.returncode == -signal.SIGABRT and "corrupted" in done.stderr  # as above
    assert done.returncode == 0 or exit_abort, (done.stdout[-2000:], done.stderr[-2000:])
    last_time, values = omsimulator_values(result, "gantry_pick_place")
    assert last_time == pytest.approx(stop_time(str(package)))
    assert_machine_numbers(values, ours, closed)
