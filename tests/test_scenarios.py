"""Scenario files and the run / export-ssp commands: contracts, bad files, atomic output."""

from __future__ import annotations

import json
import subprocess
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, cli
from servo_energy import shipped
from servo_energy.drive.parameters import MAX_SUBSTEPS
from servo_energy.errors import InputError, ScenarioError
from servo_energy.machine_cycle import is_machine_cycle
from servo_energy.scenario import MAX_STEPS, Scenario, load_scenario

GOOD = (ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml").read_text()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(text.replace("../plants/", f"{ROOT / 'plants'}/"))
    return path


def test_a_shipped_scenario_is_found_by_its_name_with_or_without_toml() -> None:
    """``run NAME`` finds the shipped scenario file of that stem or file name; any other name is
    none (and then read as a path)."""
    found = shipped.scenario("cartesian_trapezoidal_test_T")
    assert found == shipped.folder("scenarios") / "cartesian_trapezoidal_test_T.toml" and found.is_file()
    assert shipped.scenario("cartesian_trapezoidal_test_T.toml") == found
    assert shipped.scenario("cartesian_trapezoidal_test") is None
    assert load_scenario(found).profile == "trapezoidal"


def test_shipped_scenarios_load() -> None:
    expected = {
        "cartesian": (10, 0.25),
        "bench_direct": (5, 314.159),
        "bench_planetary": (5, 104.72),
        "ballscrew_z": (4, 0.2),
        "index_table": (4, 1.5708),
    }
    for path in sorted(p for p in (ROOT / "scenarios").glob("*.toml") if not is_machine_cycle(p)):
        scenario = load_scenario(path)
        prefix = next(k for k in expected if path.name.startswith(k))
        assert scenario.round_trips == expected[prefix][0]
        assert scenario.distance == pytest.approx(expected[prefix][1], rel=1e-4)
        assert len(scenario.points()) >= 6


def test_table_2_grids() -> None:
    test_t = load_scenario(ROOT / "scenarios" / "cartesian_cycloidal_test_T.toml")
    assert test_t.values[0] == 0.7 and test_t.values[-1] == 2.0 and len(test_t.values) == 14
    assert test_t.points()[3].t1 == pytest.approx(1.0 / 3.0)
    test_t1 = load_scenario(ROOT / "scenarios" / "cartesian_trapezoidal_test_t1.toml")
    assert test_t1.values[0] == 0.25 and test_t1.values[-1] == 0.5
    assert {p.duration for p in test_t1.points()} == {1.0}


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ('plant = "../plants/cartesian_axis.toml"', 'plant = "../plants/missing.toml"', "plant"),
        ("dwell = 0.2", "dwell = 0.2\nspeed = 3", "motion.speed"),
        ("round_trips = 10", "round_trips = 0", "motion.round_trips"),
        ('vary = "T"', 'vary = "L"', "sweep.vary"),
        ("stop = 2.0", "stop = 0.5", "sweep.stop"),
        ("step = 0.1", "step = -0.1", "sweep.step"),
        ('profile = "trapezoidal"', 'profile = "zigzag"', "motion.profile"),
        ("t1_ratio = 0.3333333333333333", "t1_ratio = 0.7", "motion.t1_ratio"),
        ("step = 0.001", "step = 0", "cosim.step"),
        ('name = "Cartesian axis, trapezoidal, Test T"', 'title = "x"', "title"),
        # [parameters] by the ServoPlant's own rules, before any FMU is instantiated
        (
            "[cosim]",
            '[parameters]\n"drive.speed_bandwidth" = 0.0\n[cosim]',
            "parameters.drive.speed_bandwidth",
        ),
        ("[cosim]", '[parameters]\n"dc_bus.capacitance" = 0.0\n[cosim]', "parameters.dc_bus.capacitance"),
        (
            "[cosim]",
            '[parameters]\n"drive.inverter_efficiency" = 1.5\n[cosim]',
            "parameters.drive.inverter_efficiency",
        ),
        ("[cosim]", '[parameters]\n"drive.substep" = 1.0\n[cosim]', "drive.current_bandwidth"),
        ("[cosim]", '[parameters]\n"drive.substep" = 1e-300\n[cosim]', "parameters.drive.substep"),
        ("[cosim]", '[parameters]\n"dc_bus.chopper_on" = 500.0\n[cosim]', "parameters.dc_bus.chopper_on"),
    ],
)
def test_bad_scenarios_name_file_key_and_value(tmp_path: Path, old: str, new: str, field: str) -> None:
    assert old in GOOD, old
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    message = str(error.value)
    assert message.startswith(str(path)) and f"{field} = " in message and "\n" not in message


GRID = (
    "start = 0.7                           # s\n"
    "stop = 2.0                            # s\n"
    "step = 0.1                            # s"
)
T1_SWEEP = (ROOT / "scenarios" / "cartesian_trapezoidal_test_t1.toml").read_text()


@pytest.mark.parametrize(
    ("text", "old", "new", "expected"),
    [
        (GOOD, "round_trips = 10", "round_trips = 1.5", "motion.round_trips = 1.5: must be an integer >= 1"),
        (GOOD, "round_trips = 10", "round_trips = true", "motion.round_trips = True: must be an integer"),
        (GOOD, "distance = 0.25", "distance = 0", "motion.distance = 0: must be > 0 (m or rad)"),
        (GOOD, "t1_ratio = 0.3333333333333333", "t1_ratio = 0", "motion.t1_ratio = 0: must be > 0 (1)"),
        (GOOD, "step = 0.001", "step = 0.08", "cosim.step = 0.08: must be <= T / 10 = 0.07 s"),
        (GOOD, 'plant = "../plants/cartesian_axis.toml"', "plant = ''", "plant = '': required: path"),
        (GOOD, 'plant = "../plants/cartesian_axis.toml"', "plant = 5", "plant = 5: required: path"),
        (GOOD, GRID, "values = []", "sweep.values = []: must be a non-empty list of times (s)"),
        (GOOD, GRID, "values = 5", "sweep.values = 5: must be a non-empty list of times (s)"),
        (GOOD, GRID, "values = [" + "1.0, " * 10_001 + "]", "'10001 values': at most 10000 points"),
        (GOOD, GRID, "start = 1.0\nstop = 11.0\nstep = 0.001", "gives 10001 points (more than 10000)"),
        (GOOD, "optimum = 1.37", "optimum = 0", "paper.optimum = 0: must be > 0 (s or J)"),
        (T1_SWEEP, "\nT = 1.0", "\nT = 0", "motion.T = 0: must be > 0 (s)"),
        (GOOD, "step = 0.001", "step = 0.075", "cosim.step = 0.075: must be <= T / 10 = 0.07 s"),
        (GOOD, GRID, "values = [0.0, 1.0]", "sweep.values = 0.0: must be > 0 (s)"),
        (GOOD, "start = 0.7", "start = 0", "sweep.start = 0: must be > 0 (s)"),
        (GOOD, "[motion]", "[cosim.motion]", "[motion] = None: required table is missing"),
        (GOOD, "[sweep]", "[cosim.sweep]", "[sweep] = None: required table is missing"),
        (
            GOOD,
            "[cosim]",
            '[parameters]\n"drive.substep" = ' + repr(1e-3 / (MAX_SUBSTEPS + 0.6)) + "\n[cosim]",
            f"would need more than {MAX_SUBSTEPS} sub-steps per step",
        ),
        (T1_SWEEP, "stop = 0.5", "stop = 0.6", "sweep.values = 0.525: t1 = t3 must be <= T/2 = 0.5 s"),
    ],
)
def test_bad_scenarios_in_full(tmp_path: Path, text: str, old: str, new: str, expected: str) -> None:
    """The whole reason, its bound and its unit, for each rule of the scenario schema (a missing
    table written as a subtable of [cosim], so that no unknown key is named first)."""
    assert old in text, old
    with pytest.raises(ScenarioError) as error:
        load_scenario(write(tmp_path, text.replace(old, new, 1)))
    assert expected in str(error.value)


def test_a_scenario_in_numbers(tmp_path: Path) -> None:
    """Test T's points, cycles and steps by hand: 14 T from 0.7 s, t1 = t3 = T/3, 10 round trips of
    2 (T + 0.2 s) at 1 ms; Test t1's at T = 1 s; the bound on round trips at MAX_STEPS."""
    scenario = load_scenario(write(tmp_path, GOOD))
    first = scenario.points()[0]
    assert (first.varied, first.duration, first.label) == ("T", 0.7, "T=0.7")
    assert first.t1 == first.t3 == pytest.approx(0.7 / 3.0)
    cycle = scenario.cycle(first)
    assert cycle.t1 == cycle.t3 == pytest.approx(0.7 / 3.0) and cycle.dwell == 0.2 and cycle.round_trips == 10
    assert scenario.steps_per_point() == 10 * 2 * 2200  # the longest point, T = 2.0 s
    assert scenario.with_round_trips(3).steps_per_point() == 3 * 2 * 2200
    assert scenario.paper == {
        "optimum": 1.37,
        "energy": 137.9,
        "experimental_optimum": 1.4,
        "experimental_energy": 139.0,
    }
    most = MAX_STEPS // 4400
    assert scenario.with_round_trips(most).round_trips == most
    with pytest.raises(
        InputError, match=f"--round-trips = {most + 1}: gives {(most + 1) * 4400} steps per point"
    ):
        scenario.with_round_trips(most + 1)
    with pytest.raises(InputError, match="--round-trips = 0: must be >= 1"):
        scenario.with_round_trips(0)
    assert scenario.with_round_trips(1).steps_per_point() == 2 * 2200
    kept = {f.name: getattr(scenario, f.name) for f in fields(Scenario) if f.name != "step"}
    assert Scenario(**kept).step == 1e-3  # the default: the rig's 1 kHz
    t1_sweep = load_scenario(write(tmp_path, T1_SWEEP))
    point = t1_sweep.points()[1]
    assert (point.varied, point.duration, point.label) == ("t1", 1.0, f"t1={point.t1:.6g}")
    assert t1_sweep.cycle(point).t1 == t1_sweep.cycle(point).t3 == point.t1 > 0.25
    no_ramp = (
        GOOD.replace('profile = "trapezoidal"', 'profile = "poly345"')
        .replace("t1_ratio = 0.3333333333333333", "dwell_extra = 0", 1)
        .replace("dwell_extra = 0", "")
    )
    polynomial = load_scenario(write(tmp_path, no_ramp))
    assert polynomial.points()[0].t1 is None
    assert polynomial.cycle(polynomial.points()[0]).t1 == polynomial.cycle(polynomial.points()[0]).t3 == 0.0


def test_a_scenario_takes_each_bound_it_names(tmp_path: Path) -> None:
    """Defaults (one round trip, no dwell, a 1 ms step without [cosim]) and the edges each rule
    allows: t1_ratio = 0.5, one point (stop = start), 10 000 points, t1 = T/2, a step of exactly
    T/10, steps per point exactly MAX_STEPS."""
    text = GOOD.replace("round_trips = 10\n", "").replace("dwell = 0.2  ", "  ").replace("dwell = 0.2", "")
    text = text.replace("t1_ratio = 0.3333333333333333", "t1_ratio = 0.5")
    text = text[: text.index("[cosim]")] + text[text.index("[paper]") :]
    scenario = load_scenario(write(tmp_path, text))
    assert scenario.round_trips == 1 and scenario.dwell == 0.0 and scenario.step == 1e-3
    assert scenario.points()[0].t1 == pytest.approx(0.35)
    one = load_scenario(write(tmp_path, GOOD.replace("stop = 2.0", "stop = 0.7")))
    assert one.values == (0.7,)
    many = load_scenario(write(tmp_path, GOOD.replace(GRID, "start = 1.0\nstop = 10.999\nstep = 0.001")))
    assert len(many.values) == 10_000 and many.values[-1] == 10.999
    listed = load_scenario(write(tmp_path, GOOD.replace(GRID, "values = [" + "1.0, " * 10_000 + "]")))
    assert len(listed.values) == 10_000
    edge = load_scenario(
        write(tmp_path, GOOD.replace(GRID, "values = [0.5, 1.0]").replace("step = 0.001", "step = 0.05"))
    )
    assert edge.step == 0.05  # exactly T/10
    half = load_scenario(write(tmp_path, T1_SWEEP.replace("step = 0.001", "step = 0.1")))
    assert max(half.values) == 0.5 and half.step == 0.1  # t1 = T/2, and the step bound is T's, not t1's
    full = GOOD.replace(GRID, "values = [2.3]").replace("round_trips = 10", "round_trips = 2000")
    at_most = load_scenario(write(tmp_path, full))
    assert at_most.steps_per_point() == MAX_STEPS and at_most.with_round_trips(2000).round_trips == 2000
    substeps = '[parameters]\n"drive.substep" = 1e-9\n[cosim]'
    assert load_scenario(write(tmp_path, GOOD.replace("[cosim]", substeps))).step == 1e-3  # 10^6 sub-steps
    with pytest.raises(ScenarioError, match="at most 10000000"):
        load_scenario(write(tmp_path, full.replace("round_trips = 2000", "round_trips = 2001")))


def test_run_writes_the_table_and_traces(tmp_path: Path, fmus: Path) -> None:
    text = GOOD.replace("start = 0.7", "start = 1.3").replace("stop = 2.0", "stop = 1.5")
    scenario = write(tmp_path, text)
    out = tmp_path / "out"
    done = cli("run", str(scenario), "--round-trips", "1", "--fmus", str(fmus), "--out", str(out), "--json")
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    assert [p["T"] for p in record["points"]] == [1.3, 1.4, 1.5]
    for p in record["points"]:
        assert {"T", "t1", "t3", "energy_cosim", "energy_consumed", "energy_closed_form"} <= p.keys()
    assert record["optimum"]["cosim"]["T"] == 1.4 and record["optimum"]["same_point"]
    assert json.loads((out / "result.json").read_text()) == record
    assert (out / "points.csv").read_text().count("\n") == 4
    assert len(list((out / "traces").glob("*.npz"))) == 3
    human = cli("run", str(scenario), "--round-trips", "1", "--fmus", str(fmus))
    assert human.returncode == 0 and "same grid point: True" in human.stdout


def test_plot_draws_the_papers_figure(tmp_path: Path, fmus: Path) -> None:
    text = GOOD.replace("start = 0.7", "start = 1.2").replace("stop = 2.0", "stop = 1.5")
    scenario = write(tmp_path, text)
    target = tmp_path / "figure.png"
    done = cli(
        "run", str(scenario), "--round-trips", "1", "--fmus", str(fmus), "--plot", str(target), "--json"
    )
    assert done.returncode == 0, done.stderr
    from matplotlib import image

    pixels = image.imread(str(target))
    assert pixels.shape[0] > 400 and pixels.shape[1] > 700
    assert len(np.unique(pixels.reshape(-1, pixels.shape[-1]), axis=0)) > 50  # a drawn figure, not a blank
    bad = cli("run", str(scenario), "--plot", str(tmp_path / "figure.jpg"))
    assert bad.returncode == 2 and "--plot" in bad.stderr


def test_bad_scenario_exits_2_and_writes_nothing(tmp_path: Path, fmus: Path) -> None:
    scenario = write(tmp_path, GOOD.replace("round_trips = 10", "round_trips = -1"))
    out = tmp_path / "out"
    done = cli("run", str(scenario), "--fmus", str(fmus), "--out", str(out))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "motion.round_trips = -1" in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [scenario]
    missing = cli("run", str(tmp_path / "nope.toml"), "--fmus", str(fmus))
    assert missing.returncode == 2 and "cannot be read" in missing.stderr


def test_export_ssp_cli(tmp_path: Path, fmus: Path) -> None:
    target = tmp_path / "system.ssp"

    def export(*point: str) -> subprocess.CompletedProcess[str]:
        scenario = "scenarios/bench_planetary_test_t1.toml"
        return cli("export-ssp", scenario, "-o", str(target), "--fmus", str(fmus), *point, "--json")

    done = export("--point", "2")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["point"] == "t1=0.6"
    assert target.is_file()
    for name in ("bench_planetary_test_t1", "index_table_test_T"):  # 9 points and 6
        last = len(load_scenario(ROOT / "scenarios" / f"{name}.toml").points()) - 1
        bad = cli("export-ssp", name, "-o", str(target), "--fmus", str(fmus), "--point", "99")
        assert bad.returncode == 2
        assert bad.stderr == f"servo-energy: error: --point = 99: must be in 0..{last}\n"
    first = export()
    assert first.returncode == 0, first.stderr
    assert json.loads(first.stdout)["point"] == "t1=0.3"  # by default the sweep's first point, 0


def test_a_scenario_names_a_broken_plant_record(tmp_path: Path) -> None:
    broken = tmp_path / "broken.toml"
    broken.write_text((ROOT / "plants" / "cartesian_axis.toml").read_text().replace("[motor]", "[motors]"))
    text = GOOD.replace('plant = "../plants/cartesian_axis.toml"', f'plant = "{broken}"')
    with pytest.raises(ScenarioError, match=r"plant = '.*broken.toml': is not a valid plant record \("):
        load_scenario(write(tmp_path, text))
