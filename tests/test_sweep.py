"""A sweep's results: each field of a point is the co-simulated or closed-form quantity its name
says, per round trip, and a sweep's record holds every point and both optima."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from made_up import made_up_points
from servo_energy.scenario import load_scenario
from servo_energy.sweep import SweepResult, closed_form, run_point, run_scenario

SCENARIOS = ROOT / "scenarios"


def test_a_point_is_its_traces_per_round_trip(fmus: Path) -> None:
    """The lifting screw, two round trips: each energy is its meter's or the plant's last value
    over 2; the closed forms are the point's own; the residual is relative to the electrical
    energy; and the meter's Eq. 11 split closes: consumed = net + regenerated."""
    scenario = load_scenario(SCENARIOS / "ballscrew_z_test_T.toml").with_round_trips(2)
    point = scenario.points()[0]
    result = run_point(scenario, point, fmus)
    trace = result.trace
    assert result.point == point
    for field, signal in (
        ("energy_cosim", "meter.motor_energy"),
        ("energy_consumed", "meter.motor_energy_consumed"),
        ("energy_regenerated", "meter.motor_energy_regenerated"),
        ("energy_grid", "meter.grid_energy"),
        ("energy_brake_generated", "meter.brake_energy"),
        ("energy_chopper", "plant.energy_chopper"),
    ):
        assert getattr(result, field) == float(trace[signal][-1]) / 2, field
    assert result.energy_closed_form == float(trace["planner.energy_round_trip"][-1])
    assert result.energy_regenerated > 1.0  # lowering the load regenerates
    assert result.energy_consumed == pytest.approx(
        result.energy_cosim + result.energy_regenerated, rel=1e-12, abs=0
    )
    closed = closed_form(scenario, point)
    assert (result.closed_consumed, result.closed_bus_grid, result.closed_bus_chopper) == (
        closed["consumed"],
        closed["bus_grid"],
        closed["bus_chopper"],
    )
    residual = np.max(np.abs(trace["plant.energy_balance_residual"]))
    assert result.balance_residual == residual / abs(trace["plant.energy_electrical"][-1]) < 1e-6
    assert trace.time[-1] == pytest.approx(2 * 2 * (point.duration + scenario.dwell), abs=1e-9)


@pytest.mark.parametrize(("cheapest_closed", "cheapest_cosim"), [(3, 3), (1, 5)])
def test_a_sweep_record_is_every_point_and_both_optima(cheapest_closed: int, cheapest_cosim: int) -> None:
    """Each point's record is its fields under their names, the deviations 100 (ours / closed - 1)
    in %; the optimum is the least closed-form and the least co-simulated point, the same or not."""
    scenario = load_scenario(SCENARIOS / "bench_direct_test_t1.toml").with_round_trips(3)
    points = made_up_points(scenario, cheapest_closed=cheapest_closed, cheapest_cosim=cheapest_cosim)
    record = SweepResult(scenario, points).record()
    assert {key: record[key] for key in ("scenario", "file", "vary", "round_trips", "step", "units")} == {
        "scenario": scenario.name,
        "file": str(scenario.path),
        "vary": "t1",
        "round_trips": 3,
        "step": scenario.step,
        "units": "SI; J per round trip",
    }
    assert len(record["points"]) == len(points) > 5
    for row, result in zip(record["points"], points, strict=True):
        p = result.point
        assert (row["index"], row["T"], row["t1"], row["t3"]) == (p.index, p.duration, p.t1, p.t3)
        for field in (
            "energy_cosim",
            "energy_consumed",
            "energy_regenerated",
            "energy_closed_form",
            "closed_consumed",
            "energy_grid",
            "closed_bus_grid",
            "energy_brake_generated",
            "energy_chopper",
            "closed_bus_chopper",
            "balance_residual",
        ):
            assert row[field] == getattr(result, field), field
        for deviation, ours, closed in (
            ("deviation_percent", "energy_cosim", "energy_closed_form"),
            ("consumed_deviation_percent", "energy_consumed", "closed_consumed"),
            ("grid_deviation_percent", "energy_grid", "closed_bus_grid"),
        ):
            expected = 100.0 * (row[ours] / row[closed] - 1.0)
            assert row[deviation] == pytest.approx(expected, rel=1e-12, abs=0), deviation
        assert len(row) == 18
    optimum = record["optimum"]
    assert optimum["closed_form"] == record["points"][cheapest_closed]
    assert optimum["cosim"] == record["points"][cheapest_cosim]
    assert optimum["same_point"] is (cheapest_closed == cheapest_cosim)
    assert optimum["varied"] == "t1"


def test_a_resumed_sweep_runs_only_the_missing_points(fmus: Path) -> None:
    """Points already done are kept as they are; each missing one is co-simulated, stored
    (``finished``) and then reported (``progress``); the result is every point in order."""
    scenario = load_scenario(SCENARIOS / "cartesian_trapezoidal_test_T.toml").with_round_trips(1)
    made_up = made_up_points(scenario)
    missing = {2, 5}
    done = {p.point.index: p for p in made_up if p.point.index not in missing}
    calls: list[tuple[str, int]] = []
    result = run_scenario(
        scenario,
        fmus,
        lambda r: calls.append(("progress", r.point.index)),
        done=done,
        finished=lambda r: calls.append(("finished", r.point.index)),
    )
    assert [r.point.index for r in result.points] == [p.index for p in scenario.points()]
    assert sorted(calls) == sorted((kind, k) for kind in ("finished", "progress") for k in missing)
    assert [kind for kind, _ in calls] == ["finished", "progress"] * 2
    for r in result.points:
        if r.point.index in missing:
            assert abs(r.deviation_percent) < 1.0 and r.trace.time.size > 100
        else:
            assert r is done[r.point.index]
    again = run_scenario(scenario, fmus, done={r.point.index: r for r in result.points})
    assert [r.point.index for r in again.points] == [p.index for p in scenario.points()]
