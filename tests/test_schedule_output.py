"""What ``schedule`` and a machine ``run`` print, in process: each field is the plan's bus closed
form under its name and unit, the savings and the capacitor follow from first principles, and the
tables show the record's numbers under their labels.

The result is built from real plans of the shipped gantry (``made_up.screened_gantry``).
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from typing import Any

import pytest

from conftest import PLANTS
from made_up import GANTRY, SCREEN_SECONDS, plan_of, screened_gantry
from servo_energy.bus_cycle import bus_cycle
from servo_energy.schedule import ScheduleResult
from servo_energy.schedule_output import (
    PLANS,
    capacitance_sweep,
    print_machine_runs,
    print_schedule,
    schedule_record,
)


@pytest.fixture(scope="module")
def result() -> ScheduleResult:
    return screened_gantry()


def test_the_record_is_each_plans_bus_and_the_savings_follow(result: ScheduleResult) -> None:
    record = schedule_record(result)
    cycle = result.cycle
    written = tomllib.loads(GANTRY.read_text())
    bus = tomllib.loads((PLANTS / "cartesian_gantry.toml").read_text())["dc_bus"]
    assert (record["cycle"], record["machine"], record["objective"]) == (
        cycle.name,
        cycle.machine.name,
        "grid",
    )
    assert (record["period_s"], record["duty_h_per_year"]) == (written["period"], written["duty"])
    storable = 0.5 * bus["capacitance"] * (bus["chopper_on"] ** 2 - bus["supply_voltage"] ** 2)
    assert record["storable_energy_J"] == pytest.approx(storable, rel=1e-12, abs=0)  # C (V_on^2 - V_s^2) / 2
    for name in PLANS:
        plan, shown = getattr(result, name), record[name]
        found = plan.bus
        assert (shown["grid_J"], shown["chopper_J"], shown["load_J"]) == (
            found.grid,
            found.chopper,
            found.load,
        )
        assert (shown["peak_grid_W"], shown["peak_chopper_W"]) == (
            found.peak_grid_power,
            found.peak_chopper_power,
        )
        assert shown["stored_at_start_J"] == found.stored
        assert list(shown["axes"]) == [axis.name for axis in cycle.machine.axes]
        for axis in found.axes:
            assert shown["axes"][axis.name] == {
                "motor_J": axis.motor,
                "consumed_J": axis.consumed,
                "dc_J": axis.dc,
                "rms_torque_Nm": axis.rms_torque,
            }
        assert list(shown["moves"]) == [move.name for move in cycle.moves]
        for k, move in enumerate(cycle.moves):
            assert shown["moves"][move.name] == {
                "start_s": float(plan.schedule.starts[k]),
                "T_s": float(plan.schedule.durations[k]),
            }
        assert shown["within_rated_torque"] is True
    cycles_per_year = written["duty"] * 3600.0 / written["period"]
    for baseline in ("programmed", "own_optimum"):
        saving = record[f"saving_against_{baseline}"]
        saved = record[baseline]["grid_J"] - record["scheduled"]["grid_J"]
        assert saving["per_cycle"] == pytest.approx(saved, rel=1e-12, abs=0)
        assert saving["percent"] == pytest.approx(
            100.0 * saved / record[baseline]["grid_J"], rel=1e-12, abs=0
        )
        assert saving["kWh_per_year"] == pytest.approx(saved * cycles_per_year / 3.6e6, rel=1e-12, abs=0)
        assert (saving["of"], saving["unit"]) == ("grid", "J per cycle")
    assert record["saving_against_programmed"]["per_cycle"] > 0.0
    assert (record["screened_schedules"], record["screen_s"], record["refine_s"]) == (
        result.screened,
        SCREEN_SECONDS,
        1.5,
    )
    assert record["screened_per_s"] == result.screened / SCREEN_SECONDS
    assert record["exact_evaluations"] == 7
    assert record["shortest_T_s"] == {m.name: float(result.shortest[k]) for k, m in enumerate(cycle.moves)}
    untimed = schedule_record(replace(result, screen_seconds=0.0))
    assert untimed["screened_per_s"] == 0.0  # no rate from a screen too quick to time


def test_the_schedule_table_shows_the_record(
    result: ScheduleResult, capsys: pytest.CaptureFixture[str]
) -> None:
    record = schedule_record(result) | {"capacitance_sweep": capacitance_sweep(result, [3e-4, 1e-3])}
    print_schedule(record)
    lines = capsys.readouterr().out.splitlines()
    title, setting, header, *rest = lines
    assert title == f"{record['cycle']}  on  {record['machine']}"
    assert setting == (
        "period 4.8 s, minimising grid; the capacitor holds "
        f"{record['storable_energy_J']:.4g} J; energies J per cycle"
    )
    axes = list(record["programmed"]["axes"])
    assert header.split() == ["grid", "chopper", "peak", "grid", "W"] + [w for a in axes for w in (a, "DC")]
    for line, name in zip(rest[:3], PLANS, strict=True):
        label, grid, chopper, peak, *dc = line.split()
        plan = record[name]
        assert label == name
        assert float(grid) == pytest.approx(plan["grid_J"], rel=0, abs=0.005)
        assert float(chopper) == pytest.approx(plan["chopper_J"], rel=0, abs=0.005)
        assert float(peak) == pytest.approx(plan["peak_grid_W"], rel=0, abs=0.05)
        assert [float(x) for x in dc] == pytest.approx(
            [plan["axes"][a]["dc_J"] for a in axes], rel=0, abs=0.005
        )
    for line, baseline in zip(rest[3:5], ("programmed", "own_optimum"), strict=True):
        s = record[f"saving_against_{baseline}"]
        assert line == (
            f"saving against {baseline}: {s['per_cycle']:.2f} J per cycle of grid ({s['percent']:.1f} %), "
            f"{s['kWh_per_year']:.1f} kWh per year"
        )
    assert rest[5].split() == ["move", "programmed", "(start,", "T)", "scheduled", "(start,", "T)"]
    moves = rest[6 : 6 + len(record["scheduled"]["moves"])]
    for line, (move, scheduled) in zip(moves, record["scheduled"]["moves"].items(), strict=True):
        programmed = record["programmed"]["moves"][move]
        name, *times = line.split()
        assert name == move
        expected = [programmed["start_s"], programmed["T_s"], scheduled["start_s"], scheduled["T_s"]]
        assert [float(t) for t in times] == pytest.approx(expected, rel=0, abs=5e-4)
    screened, *sweep = rest[6 + len(moves) :]
    assert screened == (
        f"screened {result.screened} schedules in 0.70 s, refined by 7 exact closed forms in 1.50 s"
    )
    assert len(sweep) == len(record["capacitance_sweep"]) == 3
    for line, row in zip(sweep, record["capacitance_sweep"], strict=True):
        pairs = [pair.split() for pair in line.strip().split(", ")]
        assert [key for key, _ in pairs] == list(row)
        assert [float(value) for _, value in pairs] == pytest.approx(list(row.values()), rel=5e-4, abs=0)


@pytest.mark.parametrize("supply_voltage", [540.0, 450.0])
def test_a_capacitance_sweep_holds_each_plan_on_each_bus_and_the_chopper_free_capacitance(
    result: ScheduleResult, supply_voltage: float
) -> None:
    """More capacitance stores more of the regenerated energy: less in the chopper, less from the
    grid.  At the capacitance named chopper-free each plan burns nothing; 1 % below it, it does.
    On the gantry's 540 V bus, and on 450 V, where the chopper's 673 V squared is more than twice
    the supply's (``V_on^2 - V_s^2`` then differs from ``V_on^2 mod V_s^2``)."""
    cycle = result.cycle.with_bus(supply_voltage=supply_voltage)
    plans = {name: plan_of(cycle, getattr(result, name).schedule) for name in PLANS}
    result = replace(result, cycle=cycle, **plans)  # type: ignore[arg-type]
    sweep = capacitance_sweep(result, [3e-4, 1e-3, 5e-3])
    *rows, needed = sweep
    assert [row["capacitance_F"] for row in rows] == [3e-4, 1e-3, 5e-3]
    for name in PLANS:
        grids = [row[f"{name}_grid_J"] for row in rows]
        choppers = [row[f"{name}_chopper_J"] for row in rows]
        assert grids == sorted(grids, reverse=True) and choppers == sorted(choppers, reverse=True)
        assert choppers[0] > 0.0 and choppers[-1] == 0.0
        schedule = getattr(result, name).schedule
        for row in rows:
            found = bus_cycle(cycle.with_bus(capacitance=row["capacitance_F"]), schedule)
            assert (row[f"{name}_grid_J"], row[f"{name}_chopper_J"]) == (found.grid, found.chopper)
        free = needed[f"{name}_chopper_free_F"]
        assert rows[0]["capacitance_F"] < free < rows[-1]["capacitance_F"]
        at = bus_cycle(cycle.with_bus(capacitance=free * (1 + 1e-9)), schedule)
        below = bus_cycle(cycle.with_bus(capacitance=free * 0.99), schedule)
        assert at.chopper <= 1e-9 * at.grid < below.chopper
    assert set(needed) == {f"{name}_chopper_free_F" for name in PLANS}
    assert capacitance_sweep(result, []) == [needed]


def test_the_machine_runs_table_shows_each_plan_under_its_column(capsys: pytest.CaptureFixture[str]) -> None:
    """Co-simulation beside the closed form per plan: each column the field its header names."""
    runs: dict[str, dict[str, Any]] = {
        plan: {
            "cosim_grid_J": 400.0 + 11.0 * k + 0.011,
            "closed_form_grid_J": 401.0 + 11.0 * k + 0.022,
            "grid_deviation_percent": -0.25 + k + 0.0004,
            "cosim_chopper_J": 60.0 + k + 0.033,
            "closed_form_chopper_J": 61.0 + k + 0.044,
            "chopper_deviation_percent": 0.5 - k + 0.0006 if k else None,  # None: no chopper energy
            "balance_residual": 3e-12 * (k + 1),
            "cycles": 4,
        }
        for k, plan in enumerate(PLANS)
    }
    print_machine_runs({"cycle": "gantry", "machine": "three axes", "runs": runs})
    title, header, *lines = capsys.readouterr().out.splitlines()
    assert title == "gantry  on  three axes  (J per cycle, mean over the co-simulated cycles)"
    assert header.split() == ["grid", "closed", "form", "dev", "%", "chopper", "closed", "form", "dev", "%"]
    assert len(lines) == 2 * len(PLANS)
    for (row, balance), (plan, run) in zip(
        zip(lines[::2], lines[1::2], strict=True), runs.items(), strict=True
    ):
        name, *cells = row.split()
        assert name == plan
        fields = (
            ("cosim_grid_J", 0.005),
            ("closed_form_grid_J", 0.005),
            ("grid_deviation_percent", 5e-4),
            ("cosim_chopper_J", 0.005),
            ("closed_form_chopper_J", 0.005),
            ("chopper_deviation_percent", 5e-4),
        )
        for cell, (field, tolerance) in zip(cells, fields, strict=True):
            if run[field] is None:
                assert cell == "n/a", field
            else:
                assert float(cell) == pytest.approx(run[field], rel=0, abs=tolerance), field
        assert balance.split() == [
            "energy",
            "balance",
            "residual",
            f"{run['balance_residual']:.2g}",
            "(relative),",
            "4",
            "cycles",
        ]
