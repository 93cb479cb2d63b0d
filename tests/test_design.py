"""The design-space sweep against one-plant closed forms; the command's table and errors."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import PLANTS
from servo_energy.coefficients import round_trip
from servo_energy.design import Baseline, design_sweep
from servo_energy.drive.drivetrain import DrivetrainParameters
from servo_energy.drive.parameters import record_values
from servo_energy.energy import move_energy
from servo_energy.errors import InputError
from servo_energy.laws import PROFILES, get_law
from servo_energy.optimize import optimize
from servo_energy.plant_record import load_plant

PLANT = load_plant(PLANTS / "cartesian_axis.toml")


def one_plant(values: dict[str, float]):  # type: ignore[no-untyped-def]
    return DrivetrainParameters("belt", record_values(PLANT) | values).axis()


def grid_moves(axis, times):  # type: ignore[no-untyped-def]
    """Every law x T of the grid, one move at a time: (energy J, law, T, move)."""
    coefficients = round_trip(axis)
    for name in PROFILES:
        law = get_law(name, coefficients)
        for t in times:
            move = law.plan(0.25, t, t / 3, t / 3) if law.has_ramp_times else law.plan(0.25, t)
            yield float(move_energy(coefficients, move)), name, t, move


def test_every_plant_gets_the_least_energy_choice_of_the_grid() -> None:
    varied = {"motor.inertia": np.array([2e-3, 1.17e-2, 3e-2]), "friction.viscous": np.array([0.0, 20.0])}
    times = np.linspace(0.5, 3.0, 51)
    result = design_sweep(PLANT, 0.25, varied, times, Baseline("cycloidal", 1.0, 0.25))
    assert result.combinations == 6 * len(PROFILES) * 51
    rows = result.rows()
    assert len(rows) == 6  # 3 inertias x 2 viscous frictions, one row each
    for row in rows:
        axis = one_plant({"motor.inertia": row["motor.inertia"], "friction.viscous": row["friction.viscous"]})
        coefficients = round_trip(axis)
        energy, name, t, _ = min(grid_moves(axis, times), key=lambda c: c[:3])
        assert (row["best_profile"], row["best_T"]) == (name, t)
        assert row["best_energy"] == pytest.approx(energy, rel=1e-12)
        assert row["best_profile"] == "optimal"  # the physical lower bound wins every plant
        # the grid choice is never below the law's continuous optimum
        law = get_law(str(row["standard_profile"]), coefficients)
        ratio = 1 / 3 if law.has_ramp_times else None
        exact = optimize(axis, law, 0.25, "T", t1_ratio=ratio, constrained=False)
        assert row["standard_energy"] >= float(exact.energy_round_trip) * (1 - 1e-12)
        baseline = get_law("cycloidal").plan(0.25, 1.0, 0.25, 0.25)
        assert row["baseline_energy"] == pytest.approx(float(move_energy(coefficients, baseline)), rel=1e-12)
        assert row["standard_saving_percent"] == pytest.approx(
            100 * (1 - row["standard_energy"] / row["baseline_energy"]), rel=1e-12
        )


def test_unknown_keys_and_laws_are_refused() -> None:
    with pytest.raises(InputError, match="motor.colour"):
        design_sweep(
            PLANT, 0.25, {"motor.colour": np.array([1.0])}, np.array([1.0]), Baseline("trapezoidal", 1.0)
        )
    with pytest.raises(InputError, match="zigzag"):
        design_sweep(PLANT, 0.25, {}, np.array([1.0]), Baseline("zigzag", 1.0))


def test_design_command_writes_csv_and_parquet(tmp_path: Path) -> None:
    base = [
        sys.executable,
        "-m",
        "servo_energy",
        "design",
        str(PLANTS / "cartesian_axis.toml"),
        "--distance",
        "0.25",
        "--vary",
        "load.mass=20:200:10",
        "--vary",
        "motor.inertia=0.005,0.0117",
        "--T",
        "0.5:3:26",
        "--baseline",
        "trapezoidal:1.0:0.3333",
    ]
    for suffix in (".csv", ".parquet"):
        target = tmp_path / f"design{suffix}"
        done = subprocess.run(
            [*base, "-o", str(target), "--json"], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0, done.stderr
        assert target.is_file()
    with (tmp_path / "design.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 20 and {r["standard_profile"] for r in rows} <= set(PROFILES)
    import pyarrow.parquet as pq

    assert pq.read_table(tmp_path / "design.parquet").num_rows == 20
    for bad, needle in (
        (["--vary", "load.mass=heavy"], "--vary"),
        (["--baseline", "trapezoidal"], "--baseline"),
    ):
        args = (
            [a for a in base if a not in ("--baseline", "trapezoidal:1.0:0.3333")]
            if "--baseline" in bad
            else base
        )
        done = subprocess.run(
            [*args, *bad, "-o", str(tmp_path / "x.csv")], capture_output=True, text=True, timeout=60
        )
        assert done.returncode == 2 and needle in done.stderr
        assert not (tmp_path / "x.csv").exists()


def test_the_choice_honours_the_motor_limits_against_brute_force() -> None:
    """A 2 N m torque limit: the least-energy *feasible* law and T, checked move by move."""
    from dataclasses import replace

    from servo_energy.energy import motor_peaks

    limited = replace(PLANT, motor=replace(PLANT.motor, max_torque=2.0))
    varied = {"load.mass": np.array([20.0, 80.0, 400.0])}
    times = np.linspace(0.3, 1.5, 25)
    result = design_sweep(limited, 0.25, varied, times, Baseline("trapezoidal", 0.5))
    rows = result.rows()
    for row in rows:
        axis = DrivetrainParameters("belt", record_values(limited) | {"load.mass": row["load.mass"]}).axis()
        feasible = [c for c in grid_moves(axis, times) if bool(motor_peaks(axis, c[3]).feasible(axis))]
        assert row["best_feasible"] == bool(feasible)
        if feasible:
            energy, name, t, _ = min(feasible, key=lambda c: c[:3])
            assert (row["best_profile"], row["best_T"]) == (name, t)
            assert row["best_energy"] == pytest.approx(energy, rel=1e-12)
        assert row["best_T_on_grid_edge"] == (row["best_T"] in (times[0], times[-1]))
    assert any(not row["baseline_feasible"] for row in rows)  # the heavy load cannot make it in 0.5 s
    assert not rows[-1]["best_feasible"] or rows[-1]["best_T"] > rows[0]["best_T"]


@pytest.mark.parametrize(
    ("arguments", "needle"),
    [
        (
            ["--vary", "motor.inertia=0.002:0.03:10000000000000"],
            "COUNT must be a whole number from 1 to 10000000",
        ),
        (["--vary", "motor.resistance=0:1:3"], "--vary motor.resistance = 0.0: must be a finite number > 0"),
        (
            ["--vary", "friction.viscous=-5:10:3"],
            "--vary friction.viscous = -5.0: must be a finite number >= 0",
        ),
        (["--T", "0.3:3:x"], "--T = '0.3:3:x'"),
        (["--vary", "motor.inertia=0.002:0.03:2000", "--vary", "load.mass=1:2:2000"], "at most 10000000"),
    ],
)
def test_design_refuses_bad_grids_in_one_line(tmp_path: Path, arguments: list[str], needle: str) -> None:
    base = [
        "design",
        str(PLANTS / "cartesian_axis.toml"),
        "--distance",
        "0.25",
        "--T",
        "0.3:3:20",
        "--baseline",
        "trapezoidal:1.0",
        "-o",
        str(tmp_path / "d.csv"),
    ]
    if "--T" in arguments:
        base[base.index("--T") + 1] = arguments[1]
        arguments = []
    done = subprocess.run(
        [sys.executable, "-m", "servo_energy", *base, *arguments], capture_output=True, text=True
    )
    assert done.returncode == 2, done.stderr
    assert (
        needle in done.stderr
        and len(done.stderr.strip().splitlines()) == 1
        and "Traceback" not in done.stderr
    )
    assert not (tmp_path / "d.csv").exists()
