"""The design-space sweep against one-plant closed forms; the command's table and errors."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import PLANTS, cli
from servo_energy.coefficients import round_trip
from servo_energy.design import MAX_COMBINATIONS, Baseline, design_sweep, parse_grid, write_table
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
        done = cli(*base, "-o", str(target), "--json")
        assert done.returncode == 0, done.stderr
        assert target.is_file()
    third = tmp_path / "third.csv"  # the ramp laws' t1/T by default: 1/3
    assert cli(*base, "--t1-ratio", repr(1.0 / 3.0), "-o", str(third)).returncode == 0
    assert third.read_bytes() == (tmp_path / "design.csv").read_bytes()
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
        done = cli(*args, *bad, "-o", str(tmp_path / "x.csv"))
        assert done.returncode == 2 and needle in done.stderr
        assert not (tmp_path / "x.csv").exists()


def test_the_choice_honours_the_motor_limits_against_brute_force() -> None:
    """A 3.7 N m torque limit: the least-energy *feasible* law and T, checked move by move. The
    20 and 80 kg loads' cheapest moves break it, so their choices come later in the order of
    energy; no move of the grid carries 400 kg within it, so that choice is the cheapest, marked
    infeasible."""
    from dataclasses import replace

    from servo_energy.energy import motor_peaks

    limited = replace(PLANT, motor=replace(PLANT.motor, max_torque=3.7))
    varied = {"load.mass": np.array([20.0, 80.0, 400.0])}
    times = np.linspace(0.3, 1.5, 25)
    result = design_sweep(limited, 0.25, varied, times, Baseline("trapezoidal", 0.5))
    rows = result.rows()
    for row in rows:
        axis = DrivetrainParameters("belt", record_values(limited) | {"load.mass": row["load.mass"]}).axis()
        feasible = [c for c in grid_moves(axis, times) if bool(motor_peaks(axis, c[3]).feasible(axis))]
        assert row["best_feasible"] == bool(feasible)
        cheapest = min(grid_moves(axis, times), key=lambda c: c[:3])
        energy, name, t, _ = min(feasible, key=lambda c: c[:3]) if feasible else cheapest
        assert (row["best_profile"], row["best_T"]) == (name, t)
        assert row["best_energy"] == pytest.approx(energy, rel=1e-12)
        assert not motor_peaks(axis, cheapest[3]).feasible(axis)
        assert row["best_T_on_grid_edge"] == (row["best_T"] in (times[0], times[-1]))
    assert [row["best_feasible"] for row in rows] == [True, True, False]
    assert not any(row["baseline_feasible"] for row in rows)  # no load makes it in 0.5 s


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
    done = cli(*base, *arguments)
    assert done.returncode == 2, done.stderr
    assert (
        needle in done.stderr
        and len(done.stderr.strip().splitlines()) == 1
        and "Traceback" not in done.stderr
    )
    assert not (tmp_path / "d.csv").exists()


def test_a_grid_is_linear_with_both_ends_or_listed() -> None:
    key, values = parse_grid("motor.inertia=0.002:0.03:15")
    assert key == "motor.inertia" and values.size == 15
    assert (values[0], values[-1]) == (0.002, 0.03)
    assert np.allclose(np.diff(values), (0.03 - 0.002) / 14, rtol=1e-12, atol=0)
    assert parse_grid("load.mass=20,80.5,400")[1].tolist() == [20.0, 80.5, 400.0]
    assert parse_grid("load.mass=7:9:1")[1].tolist() == [7.0]
    assert parse_grid("T=0.5:3:6", flag="--T")[1].tolist() == [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    assert parse_grid(f"load.mass=1:2:{MAX_COMBINATIONS}")[1].size == MAX_COMBINATIONS


VARY_FORM = "must be KEY=START:STOP:COUNT or KEY=V1,V2,..."
T_FORM = "must be START:STOP:COUNT or V1,V2,..."
COUNT = f"COUNT must be a whole number from 1 to {MAX_COMBINATIONS}"


@pytest.mark.parametrize(
    ("text", "flag", "shown", "reason"),
    [
        ("load.mass=1:2:0", "--vary", "load.mass=1:2:0", COUNT),
        (f"load.mass=1:2:{MAX_COMBINATIONS + 1}", "--vary", f"load.mass=1:2:{MAX_COMBINATIONS + 1}", COUNT),
        ("T=0.5:3:0", "--T", "0.5:3:0", COUNT),
        ("load.mass=heavy", "--vary", "load.mass=heavy", VARY_FORM),
        ("load.mass=1:2:2.5", "--vary", "load.mass=1:2:2.5", VARY_FORM),
        ("load.mass=1:2:3:4", "--vary", "load.mass=1:2:3:4", VARY_FORM),
        ("load.mass=1:2:-3", "--vary", "load.mass=1:2:-3", VARY_FORM),
        ("load.mass=", "--vary", "load.mass=", VARY_FORM),
        ("=1,2", "--vary", "=1,2", VARY_FORM),
        ("load.mass=1,inf", "--vary", "load.mass=1,inf", VARY_FORM),
        ("load.mass=0:nan:3", "--vary", "load.mass=0:nan:3", VARY_FORM),
        ("T=0.5,x", "--T", "0.5,x", T_FORM),
        ("T=1,nan", "--T", "1,nan", T_FORM),
        ("load.mass=1:2:0:4", "--vary", "load.mass=1:2:0:4", VARY_FORM),  # four parts, not a count
    ],
)
def test_a_bad_grid_is_refused_by_flag_text_and_form(text: str, flag: str, shown: str, reason: str) -> None:
    with pytest.raises(InputError) as refused:
        parse_grid(text, flag=flag)
    assert (refused.value.field, refused.value.value, refused.value.reason) == (flag, shown, reason)


def design(**changes):  # type: ignore[no-untyped-def]
    """A small sweep of the Cartesian axis over two masses, with ``changes`` to its arguments."""
    arguments = {
        "plant": PLANT,
        "distance": 0.25,
        "varied": {"load.mass": np.array([20.0, 80.0])},
        "durations": np.linspace(0.5, 3.0, 11),
        "baseline": Baseline("trapezoidal", 1.0),
    } | changes
    return design_sweep(**arguments)


@pytest.mark.parametrize(
    ("changes", "field", "value", "reason"),
    [
        ({"distance": 0.0}, "--distance", 0.0, "must be a finite number > 0"),
        ({"distance": -0.25}, "--distance", -0.25, "must be a finite number > 0"),
        ({"distance": math.inf}, "--distance", math.inf, "must be a finite number > 0"),
        ({"durations": np.array([1.0, 0.0, 2.0])}, "--T", 0.0, "move times must be > 0 s"),
        ({"durations": np.array([1.0, -0.5])}, "--T", -0.5, "move times must be > 0 s"),
        ({"max_duration": 0.49}, "--max-T", 0.49, "is below every --T (the least is 0.5 s)"),
        ({"profiles": ["zigzag"]}, "profile", "zigzag", f"unknown; choose from {', '.join(PROFILES)}"),
        (
            {"varied": {"motor.resistance": np.array([1.0, 0.0])}},
            "--vary motor.resistance",
            0.0,
            "must be a finite number > 0",
        ),
        (
            {"varied": {"load.unbalance": np.array([0.0, 1.0])}},
            "--vary load.unbalance",
            1.0,
            "a gear only",
        ),
    ],
)
def test_a_bad_sweep_is_refused_by_field_and_value(
    changes: dict[str, object], field: str, value: object, reason: str
) -> None:
    with pytest.raises(InputError) as refused:
        design(**changes)
    assert (refused.value.field, refused.value.value) == (field, value)
    assert reason in refused.value.reason


def test_a_choice_found_deep_in_the_order_of_energy() -> None:
    """A 2.45 N m limit near the Cartesian axis's friction: only the slowest moves keep it, after
    dozens of cheaper moves of both laws (checked in rounds of every load's next-cheapest); each
    load's choice is the cheapest that keeps it, or its cheapest of all where none does."""
    from dataclasses import replace

    from servo_energy.energy import motor_peaks

    limited = replace(PLANT, motor=replace(PLANT.motor, max_torque=2.45))
    times, laws = np.linspace(1.0, 3.0, 41), ["trapezoidal", "optimal"]
    masses = np.array([5.0, 20.0, 50.0, 100.0, 200.0, 400.0])
    result = design(plant=limited, varied={"load.mass": masses}, durations=times, profiles=laws)
    firsts = []
    for row in result.rows():
        axis = DrivetrainParameters("belt", record_values(limited) | {"load.mass": row["load.mass"]}).axis()
        moves = sorted(c[:3] + (c[3],) for c in grid_moves(axis, times) if c[1] in laws)
        ranks = [k for k, c in enumerate(moves) if bool(motor_peaks(axis, c[3]).feasible(axis))]
        energy, name, t, _ = moves[ranks[0] if ranks else 0]
        assert (row["best_profile"], row["best_T"], row["best_feasible"]) == (name, t, bool(ranks))
        assert row["best_energy"] == pytest.approx(energy, rel=1e-12, abs=0)
        firsts += ranks[:1]
    assert 0 < len(firsts) < len(masses) and max(firsts) > len(laws) + len(times)


def test_the_combinations_are_bounded_by_the_closed_form_and_the_piecewise_limits(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """plants x laws x T at most MAX_COMBINATIONS, and MAX_PIECEWISE_COMBINATIONS where the round
    trip is piecewise (the bounds made small to reach them)."""
    import servo_energy.design as module

    two_laws = {"profiles": ["trapezoidal", "cycloidal"]}  # 2 plants x 2 laws x 11 T = 44
    monkeypatch.setattr(module, "MAX_COMBINATIONS", 44)
    assert design(**two_laws).combinations == 44
    monkeypatch.setattr(module, "MAX_COMBINATIONS", 43)
    with pytest.raises(InputError) as refused:
        design(**two_laws)
    assert (refused.value.field, refused.value.value) == ("--vary/--T/--profiles", 44)
    assert refused.value.reason == "combinations: at most 43"
    monkeypatch.setattr(module, "MAX_COMBINATIONS", 10_000_000)
    lossy = {"varied": {"transmission.efficiency": np.array([0.9, 0.95])}, **two_laws}
    monkeypatch.setattr(module, "MAX_PIECEWISE_COMBINATIONS", 44)
    assert design(**lossy).combinations == 44
    assert design(**two_laws, durations=np.linspace(0.5, 3.0, 12)).combinations == 48  # closed form
    monkeypatch.setattr(module, "MAX_PIECEWISE_COMBINATIONS", 43)
    with pytest.raises(InputError) as refused:
        design(**lossy)
    assert refused.value.value == 44
    assert refused.value.reason.startswith("combinations: at most 43 where the round trip is piecewise")
    monkeypatch.undo()
    many = np.linspace(0.5, 3.0, 100_001)  # 2 plants x 1 law x 100 001 T, refused before evaluating
    with pytest.raises(InputError, match="= 200002: combinations: at most 200000 where the round trip"):
        design(varied=lossy["varied"], profiles=["trapezoidal"], durations=many)
    with pytest.raises(InputError, match="= 10000002: combinations: at most 10000000$"):
        design(profiles=["trapezoidal"], durations=np.linspace(0.5, 3.0, 5_000_001))


def test_a_lossless_axis_is_priced_by_its_policy() -> None:
    """The closed form prices ``net`` only: another policy on a lossless axis is its round trip's
    price under that policy (here the bus, which pays for what net counts as recovered)."""
    from servo_energy.regeneration import DEFAULT_BUS, Policy, cycle_energy

    bus = Policy.parse("bus")
    net, priced = design(profiles=["trapezoidal"]), design(profiles=["trapezoidal"], policy=bus)
    assert np.all(priced.best.energy > net.best.energy)
    for row in priced.rows():
        axis = one_plant({"load.mass": row["load.mass"]})
        move = get_law("trapezoidal").plan(0.25, row["best_T"], row["best_T"] / 3, row["best_T"] / 3)
        expected = float(cycle_energy(axis, move, 0.0).priced(bus, DEFAULT_BUS))
        assert row["best_energy"] == pytest.approx(expected, rel=1e-12, abs=0)


def test_a_cycle_time_bound_cuts_the_grid_and_flags_a_choice_it_holds_back() -> None:
    """Without a bound both loads' optima lie inside the grid; --max-T between them keeps every T
    at or below the bound (the bound itself on the grid is kept, and a T above it by rounding
    alone) and flags the choice it holds back, not the one below it; a bound that cuts nothing
    flags nothing, not even a choice on the grid's last T, which is its edge (as is its first)."""
    trapezoidal = {"profiles": ["trapezoidal"], "varied": {"load.mass": np.array([20.0, 400.0])}}
    times = np.linspace(0.75, 3.0, 10)  # every 0.25 s
    free = design(**trapezoidal, durations=times)
    assert free.best.duration.tolist() == [1.25, 1.75]
    assert not np.any(free.best.at_bound) and not np.any(free.best.on_edge)
    held = design(**trapezoidal, durations=times, max_duration=1.5)  # 0.75 to 1.5 s: 4 of the 10 T
    assert held.best.duration.tolist() == [1.25, 1.5] and held.best.at_bound.tolist() == [False, True]
    assert held.best.on_edge.tolist() == [False, True] and held.combinations == 2 * 4
    rounded = design(**trapezoidal, durations=np.array([0.5, 1.0 + 4e-13]), max_duration=1.0)
    assert rounded.combinations == 2 * 2 and not np.any(rounded.best.at_bound)
    loose = design(**trapezoidal, durations=times, max_duration=3.0)
    assert loose.combinations == free.combinations and not np.any(loose.best.at_bound)
    for durations, edge in (
        (np.linspace(0.6, 0.9, 4), 0.9),
        (np.linspace(2.0, 3.0, 4), 2.0),
        (np.linspace(0.6, 0.9, 300), 0.9),  # more T than Python keeps one int object for
    ):
        past = design(**trapezoidal, durations=durations, max_duration=3.0)  # the optima lie beyond
        assert np.all(past.best.duration == edge) and np.all(past.best.on_edge)
        assert not np.any(past.best.at_bound)
    single = design(**trapezoidal, durations=np.array([1.0]))
    assert single.columns()["best_T_on_grid_edge"] == [True, True]


def test_few_move_times_and_every_law() -> None:
    """Two T and five laws (fewer T than laws): each plant's choice is the least of its ten moves."""
    times = np.array([1.0, 2.0])
    for row in design(durations=times).rows():
        axis = one_plant({"load.mass": row["load.mass"]})
        energy, name, t, _ = min(grid_moves(axis, times), key=lambda c: c[:3])
        assert (row["best_profile"], row["best_T"]) == (name, t)
        assert row["best_energy"] == pytest.approx(energy, rel=1e-12, abs=0)


def test_the_dwells_hold_a_lifted_load_in_the_closed_form() -> None:
    """A vertical belt: each choice is the grid's least move energy + 2 dwell R (Kr m g / Kt)^2."""
    from dataclasses import replace

    unlimited = replace(PLANT, motor=replace(PLANT.motor, max_speed=None, max_torque=None))
    times = np.linspace(0.5, 3.0, 11)
    varied = {"load.incline": np.array([0.0, math.pi / 2])}
    result = design(plant=unlimited, varied=varied, durations=times, dwell=0.4)
    still = design(plant=unlimited, varied=varied, durations=times)  # no dwell unless given
    for row, incline, unheld in zip(result.rows(), varied["load.incline"], still.best.energy, strict=True):
        axis = DrivetrainParameters("belt", record_values(unlimited) | {"load.incline": incline}).axis()
        held = 2 * 0.4 * axis.resistance * (axis.ratio * axis.gravity_force / axis.torque_constant) ** 2
        assert (held > 0) == (incline > 0)
        energy, name, t, _ = min(grid_moves(axis, times), key=lambda c: c[:3])
        assert (row["best_profile"], row["best_T"]) == (name, t)
        assert row["best_energy"] == pytest.approx(energy + held, rel=1e-12, abs=0)
        assert unheld == pytest.approx(energy, rel=1e-12, abs=0)
        baseline = get_law("trapezoidal").plan(0.25, 1.0, 1 / 3, 1 / 3)  # t1 = T / 3 unless given
        baseline_energy = float(move_energy(round_trip(axis), baseline)) + held
        assert row["baseline_energy"] == pytest.approx(baseline_energy, rel=1e-12, abs=0)


def test_standard_laws_are_reported_apart_only_beside_the_optimal_law() -> None:
    for profiles in (["trapezoidal", "cycloidal"], ["optimal"]):
        result = design(profiles=profiles)
        assert result.best_standard is None
        assert not any(column.startswith("standard_") for column in result.columns())
    both = design(profiles=["optimal", "cycloidal"])
    assert both.best_standard is not None and set(both.best_standard.profile) == {"cycloidal"}
    assert set(both.best.profile) == {"optimal"}


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".txt"])
def test_the_table_is_written_as_computed(tmp_path: Path, suffix: str) -> None:
    """As computed, in Parquet for ``.parquet`` and CSV for anything else; the flags are booleans."""
    result = design(profiles=["optimal", "trapezoidal"], max_duration=1.0)
    for name, column in result.columns().items():
        if name.endswith(("_feasible", "_edge", "_max_T")):
            assert {type(value) for value in column} == {bool}, name
    written = write_table(result, tmp_path / f"design{suffix}")
    assert written == tmp_path / f"design{suffix}" and sorted(tmp_path.iterdir()) == [written]
    table = result.columns()
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        assert pq.read_table(written).to_pydict() == table
        return
    with written.open(newline="") as handle:
        header, *rows = list(csv.reader(handle))
    assert header == list(table) and len(rows) == 2
    for row, expected in zip(rows, zip(*table.values(), strict=True), strict=True):
        assert row == [str(value) for value in expected]


def test_the_readme_design_example_runs_in_closed_form(tmp_path: Path) -> None:
    """The README's command as written (5e6 combinations of a lossless axis without a rated
    torque: the closed form, not the piecewise bound of 2e5), its table one row per plant."""
    import shlex

    from conftest import ROOT
    from servo_energy.cli import main

    readme = (ROOT / "README.md").read_text()
    command = readme.split("```bash\nservo-energy design ", 1)[1].split("\n```", 1)[0]
    arguments = shlex.split(command.replace("\\\n", " "))
    arguments[arguments.index("-o") + 1] = str(tmp_path / "design.csv")
    arguments[0] = str(ROOT / arguments[0])
    assert main(["design", *arguments]) == 0
    with (tmp_path / "design.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 50 * 50 * 20
    assert {row["best_profile"] for row in rows} == {"optimal"}
