"""What the CLI prints, run in process: each JSON field is the quantity its name and unit say, and
the human tables show the JSON record's numbers under the right labels."""

from __future__ import annotations

import json
import re
import tomllib
from typing import Any

import pytest

from conftest import PLANTS, ROOT
from made_up import made_up_points
from servo_energy.cli import main
from servo_energy.coefficients import round_trip
from servo_energy.drive.parameters import record_values
from servo_energy.energy import report
from servo_energy.laws import get_law
from servo_energy.optimize import optimize
from servo_energy.output import UNITS, optimum_record, print_records
from servo_energy.plant_record import load_plant
from servo_energy.regeneration import BusModel, Policy
from servo_energy.reproduction import reproduce
from servo_energy.scenario import load_scenario
from servo_energy.sweep import SweepResult

CARTESIAN = str(PLANTS / "cartesian_axis.toml")
BALLSCREW = str(PLANTS / "ballscrew_z.toml")
UNLIMITED = str(PLANTS / "servo_bench_direct.toml")
#: the printed tables show 6 significant digits
SHOWN = 5e-6


def printed(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    assert main(list(argv)) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    return captured.out


def record_of(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    return json.loads(printed(capsys, *argv, "--json"))  # type: ignore[no-any-return]


def table_rows(text: str) -> dict[str, str]:
    """``key  rest`` per line of a record's human table."""
    rows = {}
    for line in text.splitlines():
        key, rest = line.split(maxsplit=1)
        rows[key] = rest
    return rows


def assert_shown(cell: str, value: Any) -> None:
    """A table cell (without its unit) shows ``value``: 6 significant digits, ``-`` for None."""
    if value is None:
        assert cell == "-"
    elif isinstance(value, bool | str):
        assert cell == str(value)
    else:
        assert float(cell) == pytest.approx(value, rel=SHOWN, abs=0)


def assert_table_shows(text: str, record: dict[str, Any]) -> None:
    """Every field but ``units`` has its row: the value, then its unit unless the value is None;
    a nested record as ``name=value`` pairs in order."""
    rows = table_rows(text)
    assert list(rows) == [key for key in record if key != "units"]
    for key, rest in rows.items():
        value = record[key]
        if isinstance(value, dict):
            pairs = [pair.split("=", 1) for pair in rest.split(", ")]
            assert [name for name, _ in pairs] == list(value)
            for name, cell in pairs:
                assert_shown(cell, value[name])
        elif isinstance(value, str):
            assert rest == value
        else:
            unit = UNITS.get(key, "") if value is not None else ""
            cell = rest.removesuffix(unit).rstrip() if unit else rest
            assert rest == f"{cell} {unit}".rstrip()
            assert_shown(cell, value)


def test_energy_record_is_the_report_under_its_names_and_units(capsys: pytest.CaptureFixture[str]) -> None:
    """A vertical ball screw (gravity: the return move costs less than the lift; holding at rest
    costs energy) under the ``consumed`` policy, dwelling 0.3 s."""
    move_args = ("--profile", "trapezoidal", "--distance", "0.2", "--T", "0.8", "--t1", "0.2", "--t3", "0.3")
    argv = ("energy", BALLSCREW, *move_args, "--dwell", "0.3", "--regeneration", "consumed")
    record = record_of(capsys, *argv)
    plant = load_plant(BALLSCREW)
    axis = plant.axis()
    move = get_law("trapezoidal", round_trip(axis)).plan(0.2, 0.8, 0.2, 0.3)
    policy = Policy.parse("consumed")
    found = report(axis, move, dwell=0.3, policy=policy, bus=BusModel.from_values(record_values(plant)))
    motor = tomllib.loads((PLANTS / "ballscrew_z.toml").read_text())["motor"]

    assert (record["profile"], record["regeneration"], record["plant"]) == (
        "trapezoidal",
        "consumed",
        plant.name,
    )
    assert (record["T"], record["t1"], record["t3"], record["distance"], record["dwell"]) == (
        0.8,
        0.2,
        0.3,
        0.2,
        0.3,
    )
    for field in ("energy_one_way", "energy_return", "energy_dwell", "energy_round_trip"):
        assert record[field] == float(getattr(found, field)), field
    assert record["energy_return"] < record["energy_one_way"]  # gravity helps the way down
    assert record["energy_dwell"] > 0.0
    assert record["energy_round_trip"] == pytest.approx(
        record["energy_one_way"] + record["energy_return"] + record["energy_dwell"], rel=1e-12, abs=0
    )
    assert record["energies"] == {name: float(value) for name, value in found.energies.items()}
    assert record["energies"]["consumed"] == pytest.approx(record["energy_round_trip"], rel=1e-12, abs=0)
    assert record["energies"]["consumed"] - record["energies"]["net"] == pytest.approx(
        record["energies"]["regenerated"], rel=1e-9, abs=0
    )
    assert (record["peak_torque"], record["peak_speed"]) == (
        float(found.peaks.torque),
        float(found.peaks.speed),
    )
    assert record["rms_torque"] == float(found.cycle.rms_torque)
    assert (record["max_torque"], record["max_speed"], record["rated_torque"]) == (
        motor["max_torque"],
        motor["max_speed"],
        motor["rated_torque"],
    )
    margin = 100.0 * (motor["rated_torque"] - record["rms_torque"]) / motor["rated_torque"]
    assert record["rms_torque_margin_percent"] == pytest.approx(margin, rel=1e-12, abs=0)
    assert 0.0 < margin < 100.0
    assert record["feasible"] is True
    numbers = {key for key, value in record.items() if isinstance(value, float | dict) and key != "units"}
    assert numbers <= set(record["units"]) == set(UNITS)
    assert_table_shows(printed(capsys, *argv), record)


def test_a_plant_without_limits_prints_none_and_an_infeasible_move_says_so(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The direct bench names no speed, torque or rated torque: null in JSON (never infinity),
    ``-`` without a unit in the table.  The Cartesian axis cannot do 0.25 m in 0.3 s within
    11.4 N m."""
    argv = ("energy", UNLIMITED, "--profile", "cycloidal", "--distance", "1", "--T", "1", "--t1", "0.25")
    unlimited = record_of(capsys, *argv)
    for field in ("max_torque", "max_speed", "rated_torque", "rms_torque_margin_percent"):
        assert unlimited[field] is None, field
    assert unlimited["feasible"] is True
    rows = table_rows(printed(capsys, *argv))
    assert [rows[field] for field in ("max_torque", "max_speed", "rated_torque")] == ["-", "-", "-"]
    assert rows["rms_torque_margin_percent"] == "-"

    argv = (
        "energy",
        CARTESIAN,
        "--profile",
        "trapezoidal",
        "--distance",
        "0.25",
        "--T",
        "0.3",
        "--t1",
        "0.1",
    )
    infeasible = record_of(capsys, *argv)
    assert infeasible["peak_torque"] > infeasible["max_torque"] == 11.4
    assert infeasible["feasible"] is False
    assert_table_shows(printed(capsys, *argv), infeasible)


def optimum_of(capsys: pytest.CaptureFixture[str], *extra: str) -> dict[str, Any]:
    return record_of(capsys, "optimize", CARTESIAN, "--profile", "trapezoidal", "--distance", "0.25", *extra)


def test_optimum_record_says_which_bound_decided(capsys: pytest.CaptureFixture[str]) -> None:
    """Test T with t1 = T/3 lands at T* = 1.37 s (Table 2); ``--max-T 1.2`` then decides T.  At
    T = 0.52 s the free t1* = T/3 needs more than 11.4 N m: the torque limit moves t1, and the
    record keeps the free optimum beside it, infeasible and cheaper."""
    free = optimum_of(capsys, "--vary", "T", "--t1-ratio", "0.3333333333333333", "--dwell", "0.5")
    assert free["T"] == pytest.approx(1.37, abs=0.005)
    assert (free["mode"], free["dwell"], free["max_T"]) == ("T", 0.5, None)
    assert (free["max_T_active"], free["constraint_active"], free["feasible"]) == (False, False, True)
    assert {key: free["unconstrained"][key] for key in ("T", "t1", "t3", "energy_round_trip")} == {
        key: free[key] for key in ("T", "t1", "t3", "energy_round_trip")
    }

    bounded = optimum_of(capsys, "--vary", "T", "--t1-ratio", "0.3333333333333333", "--max-T", "1.2")
    assert bounded["T"] == pytest.approx(1.2, rel=1e-9, abs=0)
    assert (bounded["max_T"], bounded["max_T_active"], bounded["constraint_active"]) == (1.2, True, False)
    assert bounded["energy_round_trip"] > free["energy_round_trip"]

    limited = optimum_of(capsys, "--vary", "t1", "--T", "0.52")
    unconstrained = limited["unconstrained"]
    assert (limited["constraint_active"], limited["feasible"], unconstrained["feasible"]) == (
        True,
        True,
        False,
    )
    assert limited["peak_torque"] == pytest.approx(11.4, rel=1e-6, abs=0)
    assert unconstrained["t1"] / unconstrained["T"] == pytest.approx(1 / 3, rel=1e-4, abs=0)
    assert unconstrained["energy_round_trip"] < limited["energy_round_trip"]
    assert (limited["max_T"], limited["max_T_active"]) == (None, False)
    assert_table_shows(
        printed(
            capsys,
            "optimize",
            CARTESIAN,
            "--profile",
            "trapezoidal",
            "--distance",
            "0.25",
            "--vary",
            "t1",
            "--T",
            "0.52",
        ),
        limited,
    )

    hopeless = optimum_of(capsys, "--vary", "t1", "--T", "0.4")
    assert (hopeless["feasible"], hopeless["unconstrained"]["feasible"]) == (False, False)


def column_starts(line: str) -> list[int]:
    """Where each cell of a table row begins: cells are parted by two spaces or more."""
    return [match.start() for match in re.finditer(r"(?:^|(?<=  ))\S", line)]


def test_reproduction_entries_set_paper_beside_ours(capsys: pytest.CaptureFixture[str]) -> None:
    """Each entry is one published optimum and ours, deviations ours minus paper; the table prints
    them at its precision, a note in parentheses only where the paper's entry has one."""
    record = record_of(capsys, "reproduce")
    rows = reproduce()
    assert len(record["entries"]) == len(rows) == 8
    for entry, row in zip(record["entries"], rows, strict=True):
        paper = row.published
        assert (entry["table"], entry["plant"], entry["profile"], entry["test"], entry["basis"]) == (
            paper.table,
            paper.plant,
            paper.profile,
            paper.test,
            paper.basis,
        )
        assert entry["location_name"] == ("T" if paper.test == "T" else "t1/T")
        assert (entry["paper_location"], entry["location"]) == (paper.location, row.location)
        assert entry["location_deviation"] == pytest.approx(row.location - paper.location, rel=1e-12, abs=0)
        assert (entry["paper_energy"], entry["energy"]) == (paper.energy, row.energy)
        assert entry["energy_deviation"] == pytest.approx(row.energy - paper.energy, rel=1e-12, abs=0)
        percent = 100.0 * (row.energy - paper.energy) / paper.energy
        assert entry["energy_deviation_percent"] == pytest.approx(percent, rel=1e-12, abs=0)
        assert entry["experimental"] == (None if paper.experimental is None else list(paper.experimental))
        assert entry["note"] == paper.note
    tests = {entry["test"] for entry in record["entries"]}
    assert tests == {"T", "t1"}
    assert {entry["experimental"] is None for entry in record["entries"]} == {True, False}
    assert {entry["note"] == "" for entry in record["entries"]} == {True, False}

    header, *lines, footer = printed(capsys, "reproduce").splitlines()
    assert header.split() == [
        "table",
        "plant",
        "profile",
        "test",
        "paper",
        "ours",
        "paper",
        "E/J",
        "ours",
        "E/J",
        "dE/J",
        "dE/%",
    ]
    assert footer == "Energies: Table 2 per round trip, Table 4 per move. Reading: docs/reproduction.md"
    starts = column_starts(header)
    for line, entry in zip(lines, record["entries"], strict=True):
        cells, _, note = line.partition("  (")
        assert column_starts(cells) == starts, line  # each cell under its label
        table, plant, profile, test, paper_at, ours_at, paper_e, ours_e, dev, dev_percent = cells.split()
        assert (int(table), plant, profile, test) == (
            entry["table"],
            entry["plant"].removesuffix(".toml"),
            entry["profile"],
            entry["test"],
        )
        for cell, value in ((paper_at, entry["paper_location"]), (ours_at, entry["location"])):
            name, shown = cell.split("=")
            assert name == entry["location_name"]
            assert float(shown) == pytest.approx(value, rel=5e-4, abs=0)
        assert float(paper_e) == pytest.approx(entry["paper_energy"], rel=0, abs=0.05)
        assert float(ours_e) == pytest.approx(entry["energy"], rel=0, abs=0.005)
        assert float(dev) == pytest.approx(entry["energy_deviation"], rel=0, abs=0.005)
        assert float(dev_percent) == pytest.approx(entry["energy_deviation_percent"], rel=0, abs=0.005)
        assert note == (f"{entry['note']})" if entry["note"] else "")


COLUMNS = (
    ("T", "T/s"),
    ("t1", "t1/s"),
    ("energy_cosim", "co-sim"),
    ("energy_closed_form", "closed"),
    ("deviation_percent", "dev/%"),
    ("energy_consumed", "consumed"),
    ("closed_consumed", "closed"),
    ("energy_grid", "grid"),
    ("closed_bus_grid", "bus"),
    ("grid_deviation_percent", "dev/%"),
)


@pytest.mark.parametrize(
    ("name", "round_trips", "cheapest_closed", "cheapest_cosim"),
    [("cartesian_trapezoidal_test_T.toml", 1, 6, 2), ("cartesian_cycloidal_test_t1.toml", 3, 4, 4)],
)
def test_sweep_table_shows_each_point_under_its_column(
    capsys: pytest.CaptureFixture[str], name: str, round_trips: int, cheapest_closed: int, cheapest_cosim: int
) -> None:
    """The sweep table: one row per point, each column the field its header names (T and t1 to 4
    significant digits, energies and deviations to 1 mJ and 0.001 %), then the best grid point by
    the closed form and by co-simulation."""
    scenario = load_scenario(ROOT / "scenarios" / name).with_round_trips(round_trips)
    points = made_up_points(scenario, cheapest_closed=cheapest_closed, cheapest_cosim=cheapest_cosim)
    result = SweepResult(scenario, points)
    record = result.record()
    print_records(record)
    title, legend, header, *rows, best = capsys.readouterr().out.splitlines()
    plural = "s" if round_trips != 1 else ""
    assert title == f"{result.scenario.name}  (energies per round trip, J; {round_trips} round trip{plural})"
    assert legend.startswith("co-sim: motor terminals, net; consumed: Eq. 11")
    assert header.split() == [label for _, label in COLUMNS]
    assert len(rows) == len(record["points"]) > 2
    for row, point in zip(rows, record["points"], strict=True):
        for cell, (field, _) in zip(row.split(), COLUMNS, strict=True):
            value = point[field]
            if field in ("T", "t1"):
                assert float(cell) == pytest.approx(value, rel=5e-4, abs=0), field
            else:
                assert float(cell) == pytest.approx(value, rel=0, abs=5e-4), field
    varied = result.scenario.vary
    shown = "T" if varied == "T" else "t1"
    closed = record["points"][cheapest_closed]
    cosim = record["points"][cheapest_cosim]
    assert best == (
        f"best grid point ({varied}): closed form {shown} = {closed[shown]:.4g} s "
        f"({closed['energy_closed_form']:.3f} J), co-simulated {shown} = {cosim[shown]:.4g} s "
        f"({cosim['energy_cosim']:.3f} J); same grid point: {cheapest_closed == cheapest_cosim}"
    )


def test_optimum_record_called_without_a_dwell_prices_none() -> None:
    """The library call ``optimum_record(plant, axis, found)``: no dwell, no duration bound."""
    plant = load_plant(CARTESIAN)
    axis = plant.axis()
    law = get_law("cycloidal", round_trip(axis))
    found = optimize(axis, law, 0.25, "T", t1_ratio=1 / 3)
    record = optimum_record(plant, axis, found)
    assert (record["dwell"], record["max_T"], record["max_T_active"]) == (0.0, None, False)
    assert record["energy_round_trip"] == float(report(axis, found.move).energy_round_trip)
