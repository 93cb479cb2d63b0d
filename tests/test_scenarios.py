"""Scenario files and the run / export-ssp commands: contracts, bad files, atomic output."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from servo_energy.errors import ScenarioError
from servo_energy.machine_cycle import is_machine_cycle
from servo_energy.scenario import load_scenario

GOOD = (ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml").read_text()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(text.replace("../plants/", f"{ROOT / 'plants'}/"))
    return path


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


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "servo_energy", *args], capture_output=True, text=True, cwd=ROOT, timeout=600
    )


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
    done = cli(
        "export-ssp",
        "scenarios/bench_planetary_test_t1.toml",
        "-o",
        str(target),
        "--fmus",
        str(fmus),
        "--point",
        "2",
        "--json",
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["point"] == "t1=0.6"
    assert target.is_file()
    bad = cli("export-ssp", "scenarios/bench_planetary_test_t1.toml", "-o", str(target), "--point", "99")
    assert bad.returncode == 2 and "--point = 99" in bad.stderr
