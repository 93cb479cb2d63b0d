"""The machines users have: screws, racks, lossy gears, unbalanced loads, datasheet motors,
regeneration policies, cycle-time and thermal limits -- in the records, the optimiser, the CLI
and the co-simulated plant, which must agree with the closed form."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import PLANTS, ROOT, cli, quickest_within_torque
from servo_energy.drive.parameters import record_values
from servo_energy.energy import motor_peaks, report
from servo_energy.errors import InputError, PlantRecordError
from servo_energy.laws import get_law
from servo_energy.optimize import optimize
from servo_energy.plant_record import datasheet_motor, load_plant
from servo_energy.regeneration import BusModel, Policy
from servo_energy.scenario import load_scenario
from servo_energy.sweep import run_point

SCREW = """
name = "screw"
source = "made up"
[motor]
inertia = 3e-4
torque_constant_rms = 1.4
back_emf_line_krpm = 88.0
resistance_line = 2.6
[transmission]
kind = "screw"
lead = 0.01
efficiency = 0.9
inertia = 3e-4
[load]
mass = 50.0
incline = 1.5707963267948966
[friction]
coulomb = 40.0
viscous = 20.0
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "plant.toml"
    path.write_text(text)
    return path


def test_the_datasheet_form_is_the_dc_equivalent(tmp_path: Path) -> None:
    # the paper's 0.726 V s/rad is a line-to-line 76.0 V_rms/krpm in V s/rad; with i the phase
    # current the three-phase back-emf power is sqrt(3) times that
    converted = datasheet_motor(
        {"torque_constant_rms": 1.15, "back_emf_line_krpm": 76.0, "resistance_line": 2.0}
    )
    assert converted["back_emf_constant"] / math.sqrt(3) == pytest.approx(0.7257, rel=1e-4)
    assert converted["torque_constant"] == 1.15 and converted["resistance"] == 3.0
    plant = load_plant(write(tmp_path, SCREW))
    assert plant.motor.back_emf_constant == pytest.approx(math.sqrt(3) * 88.0 * 60 / (2 * math.pi * 1000))
    assert plant.motor.resistance == pytest.approx(3.9)
    assert plant.transmission.ratio == pytest.approx(0.01 / (2 * math.pi))  # lead / 2 pi
    axis = plant.axis()
    assert axis.motor_inertia == pytest.approx(6e-4)  # rotor + screw, not behind eta
    assert axis.gravity_force == pytest.approx(50 * 9.80665)  # vertical, +q up


def test_a_rack_and_pinion_and_a_lossy_gear_keep_their_units(tmp_path: Path) -> None:
    rack = load_plant(
        write(
            tmp_path, SCREW.replace('kind = "screw"', 'kind = "rack"').replace("lead = 0.01", "radius = 0.03")
        )
    )
    assert rack.transmission.ratio == 0.03 and rack.linear  # q in m: ratio = pinion radius
    assert rack.axis().gravity_force == pytest.approx(50 * 9.80665)
    values = record_values(rack)
    assert values["transmission.ratio"] == 0.03 and values["load.mass"] == 50.0


def test_reproduce_under_every_policy() -> None:
    from servo_energy.reproduction import reproduce

    net = {(r.published.plant, r.published.profile, r.published.test): r.energy for r in reproduce()}
    consumed = {
        (r.published.plant, r.published.profile, r.published.test): r.energy
        for r in reproduce(policy=Policy.parse("consumed"))
    }
    for key, energy in net.items():
        assert consumed[key] >= energy * (1 - 1e-9)  # each is its own optimum: never below net's
    # the Cartesian axis regenerates nothing at its Test T optimum: the paper's number either way
    assert consumed[("cartesian_axis.toml", "trapezoidal", "T")] == pytest.approx(
        net[("cartesian_axis.toml", "trapezoidal", "T")]
    )


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ("efficiency = 0.9", "efficiency = 0.0", "transmission.efficiency = 0.0: must be in (0, 1]"),
        ("efficiency = 0.9", "efficiency = 1.2", "transmission.efficiency = 1.2: must be in (0, 1]"),
        ("inertia = 3e-4\n[load]", "inertia = -1.0\n[load]", "transmission.inertia = -1.0: must be >= 0"),
        ("lead = 0.01", "ratio = 0.01", "transmission.ratio = 0.01: not used with a screw"),
        ("lead = 0.01", "", "transmission.lead = None: required for a screw"),
        ('kind = "screw"', 'kind = "rack"', "transmission.lead = 0.01: not used with a rack"),
        ('kind = "screw"', 'kind = "chain"', "transmission.kind = 'chain': must be one of"),
        ("incline = 1.5707963267948966", "incline = 20.0", "load.incline = 20.0: must be in [-pi/2, pi/2]"),
        ("incline = 1.5707963267948966", "unbalance = 0.5", "load.unbalance = 0.5: a gear only"),
        ("resistance_line = 2.6", "resistance_line = 2.6\nresistance = 1.0", "motor.resistance = 1.0: give"),
        ("resistance_line = 2.6", "", "motor.resistance_line = None: required with"),
        ("torque_constant_rms = 1.4", "torque_constant_rms = -1.4", "motor.torque_constant_rms = -1.4: must"),
        ("[friction]", "[drive]\nposition_gain = -3.0\n[friction]", "drive.position_gain = -3.0: must be"),
        ("[friction]", "[drive]\nspeed = 3.0\n[friction]", "drive.speed = 3.0: unknown key; [drive] takes"),
        (
            "[friction]",
            "[dc_bus]\nchopper_on = 500.0\n[friction]",
            "dc_bus.chopper_on = 500.0: must be above",
        ),
        ("[friction]", "[motor.x]\n[friction]", "motor.x"),
    ],
)
def test_record_errors_name_the_file_key_and_value(tmp_path: Path, old: str, new: str, needle: str) -> None:
    assert old in SCREW
    path = write(tmp_path, SCREW.replace(old, new, 1))
    with pytest.raises(PlantRecordError) as error:
        load_plant(path)
    assert str(error.value).startswith(str(path)) and needle in str(error.value), str(error.value)
    assert "\n" not in str(error.value)


def test_inductance_drive_and_bus_reach_the_plant(tmp_path: Path) -> None:
    text = SCREW.replace("resistance_line = 2.6", "resistance_line = 2.6\ninductance_line = 0.02")
    text += "[drive]\ninverter_efficiency = 0.95\n[dc_bus]\ncapacitance = 1e-3\n"
    values = record_values(load_plant(write(tmp_path, text)))
    assert values["motor.inductance"] == pytest.approx(0.03)
    assert values["drive.inverter_efficiency"] == 0.95 and values["dc_bus.capacitance"] == 1e-3
    bus = BusModel.from_values(values)
    assert bus.storable_energy == pytest.approx(0.5 * 1e-3 * (600.0**2 - 540.0**2))


def test_rotary_unbalance_and_its_angle(tmp_path: Path) -> None:
    plant = load_plant(PLANTS / "index_table.toml")
    axis = plant.axis()
    assert axis.unbalance_torque == pytest.approx(0.8 * 9.80665)
    # horizontal at q = 0 and lifted as q grows: full torque at 0, none at pi/2, against it past the top
    assert float(axis.gravity(0.0)) == pytest.approx(0.8 * 9.80665)
    assert float(axis.gravity(math.pi / 2)) == pytest.approx(0.0, abs=1e-12)
    assert float(axis.gravity(math.pi)) == pytest.approx(-0.8 * 9.80665)


@pytest.mark.parametrize("policy", ["net", "consumed", "efficiency:0.6", "bus"])
def test_the_optimiser_minimises_the_chosen_policy_against_brute_force(policy: str) -> None:
    plant = load_plant(PLANTS / "ballscrew_z.toml")
    axis, bus, law = plant.axis(), BusModel.from_values(record_values(plant)), get_law("trapezoidal")
    chosen = Policy.parse(policy)
    found = optimize(axis, law, 0.2, "T", t1_ratio=1 / 3, policy=chosen, bus=bus, dwell=0.5)
    grid = np.linspace(0.5, 2.5, 401)
    energies = [
        float(report(axis, law.plan(0.2, t, t / 3), dwell=0.5, policy=chosen, bus=bus).energy_round_trip)
        for t in grid
    ]
    assert float(found.energy_round_trip) <= min(energies) + 1e-9 * abs(min(energies))
    assert abs(float(found.move.duration) - grid[int(np.argmin(energies))]) <= 2 * (grid[1] - grid[0])
    assert bool(found.feasible)


def test_max_T_bounds_the_optimum_and_says_so() -> None:
    axis = load_plant(PLANTS / "cartesian_axis.toml").axis()
    law = get_law("trapezoidal")
    free = optimize(axis, law, 0.25, "both")
    assert not bool(free.duration_bound_active)
    bounded = optimize(axis, law, 0.25, "both", max_duration=1.0)
    assert float(bounded.move.duration) == pytest.approx(1.0) and bool(bounded.duration_bound_active)
    assert float(bounded.energy_round_trip) > float(free.energy_round_trip)
    # at fixed T the best ramp is the closed form's: no other rho does better
    rho = float(np.asarray(bounded.move.t1)) / 1.0
    for other in (rho * 0.97, rho * 1.03):
        assert float(report(axis, law.plan(0.25, 1.0, other)).energy_round_trip) > float(
            bounded.energy_round_trip
        )
    with pytest.raises(InputError, match="max_T"):
        optimize(axis, law, 0.25, "T", t1_ratio=1 / 3, max_duration=-1.0)


def test_max_T_that_a_torque_limit_cannot_meet_is_reported() -> None:
    """A torque limit at 0.9 of the free optimum's peak on the Cartesian axis.  With t1 = T/3 it
    needs a longer T than 1.5 s: that bound cannot be met, so the move is the quickest that keeps
    the torque, reported infeasible, with the bound active; under a bound of 2 s or 100 s that
    same move is feasible and the bound inactive.  With t1 free as well ("both") 1.2 s cannot be met: the
    move is the quickest torque-feasible one over every ramp (brute force), reported infeasible;
    1.5 s can be: T at the bound, feasible."""
    axis = load_plant(PLANTS / "cartesian_axis.toml").axis()
    law = get_law("trapezoidal")
    free = optimize(axis, law, 0.25, "T", t1_ratio=1 / 3)
    limited = replace(axis, max_torque=0.9 * float(motor_peaks(axis, free.move).torque))
    at_third = quickest_within_torque(limited, 0.25, np.array([1 / 3]))[0]
    assert at_third > 1.5
    for bound, met in ((1.5, False), (2.0, True), (100.0, True)):
        found = optimize(limited, law, 0.25, "T", t1_ratio=1 / 3, max_duration=bound)
        assert float(found.move.duration) == pytest.approx(at_third, rel=1e-9)
        assert (bool(found.feasible), bool(found.duration_bound_active)) == (met, not met)
    quickest, ramp = quickest_within_torque(limited, 0.25, np.linspace(0.3, 0.5, 41))
    assert 1.2 < quickest < 1.5
    unmet = optimize(limited, law, 0.25, "both", max_duration=1.2)
    assert float(unmet.move.duration) == pytest.approx(quickest, rel=1e-6)
    assert float(np.asarray(unmet.move.t1)) / float(unmet.move.duration) == pytest.approx(ramp, abs=1e-3)
    assert (bool(unmet.feasible), bool(unmet.duration_bound_active)) == (False, True)
    met = optimize(limited, law, 0.25, "both", max_duration=1.5)
    assert float(met.move.duration) == pytest.approx(1.5, rel=1e-9)
    assert (bool(met.feasible), bool(met.duration_bound_active)) == (True, True)


def test_a_rated_torque_makes_hot_cycles_infeasible() -> None:
    plant = load_plant(PLANTS / "ballscrew_z.toml")
    axis = replace(plant.axis(), rated_torque=1.0)  # below the fast moves' RMS
    law = get_law("trapezoidal")
    hot = report(axis, law.plan(0.2, 0.6, 0.2), dwell=0.0)
    assert float(hot.cycle.rms_torque) > 1.0 and not bool(hot.feasible)
    found = optimize(axis, law, 0.2, "T", t1_ratio=1 / 3, dwell=0.0)
    assert bool(found.feasible)
    assert float(report(axis, found.move).cycle.rms_torque) <= 1.0 * (1 + 1e-9)


@pytest.mark.parametrize("name", ["ballscrew_z_test_T", "index_table_test_T"])
def test_cosimulation_agrees_with_every_policy(fmus: Path, name: str) -> None:
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.toml").with_round_trips(2)
    for point in (scenario.points()[0], scenario.points()[-1]):
        result = run_point(scenario, point, fmus)
        assert abs(result.deviation_percent) < 0.1, result.record()
        assert abs(result.consumed_deviation_percent) < 0.5, result.record()
        assert abs(result.grid_deviation_percent) < 0.5, result.record()
        scale = max(result.energy_regenerated, 1.0)
        assert abs(result.energy_chopper - result.closed_bus_chopper) < 5e-3 * scale, result.record()
        assert result.balance_residual < 1e-6


def test_cli_regeneration_and_max_T() -> None:
    z = str(PLANTS / "ballscrew_z.toml")
    base = [
        "energy",
        z,
        "--profile",
        "trapezoidal",
        "--distance",
        "0.2",
        "--T",
        "1.0",
        "--t1",
        "0.3",
        "--dwell",
        "0.5",
    ]
    records = {}
    for policy in ("net", "consumed", "bus"):
        done = cli(*base, "--regeneration", policy, "--json")
        assert done.returncode == 0, done.stderr
        records[policy] = json.loads(done.stdout)
    energies = records["net"]["energies"]
    assert records["consumed"]["energy_round_trip"] == pytest.approx(energies["consumed"])
    assert records["bus"]["energy_round_trip"] == pytest.approx(energies["bus_grid"])
    assert energies["consumed"] > energies["bus_grid"] > energies["net"]
    assert records["net"]["rms_torque_margin_percent"] > 0.0
    bad = cli(*base, "--regeneration", "efficiency:1.5")
    assert bad.returncode == 2 and "RHO" in bad.stderr and bad.stderr.count("\n") == 1
    optimum = cli(
        "optimize",
        z,
        "--profile",
        "trapezoidal",
        "--distance",
        "0.2",
        "--vary",
        "T",
        "--t1-ratio",
        "0.3333",
        "--max-T",
        "0.7",
        "--regeneration",
        "consumed",
        "--json",
    )
    assert optimum.returncode == 0, optimum.stderr
    found = json.loads(optimum.stdout)
    assert found["T"] == pytest.approx(0.7) and found["max_T_active"] is True


def test_design_prices_policies_and_refuses_keys_the_kind_does_not_use() -> None:
    from servo_energy.design import Baseline, design_sweep

    plant = load_plant(PLANTS / "ballscrew_z.toml")
    bus = BusModel.from_values(record_values(plant))
    durations = np.linspace(0.6, 2.0, 8)
    common = {"profiles": ["trapezoidal"], "bus": bus, "dwell": 0.5}
    base = Baseline("trapezoidal", 0.6)
    varied = {"load.mass": np.array([20.0, 50.0])}
    net = design_sweep(plant, 0.2, varied, durations, base, **common)  # type: ignore[arg-type]
    grid = design_sweep(plant, 0.2, varied, durations, base, policy=Policy.parse("bus"), **common)  # type: ignore[arg-type]
    assert np.all(grid.best.energy > net.best.energy)  # the bus pays for what net counts as recovered
    law = get_law("trapezoidal")
    axis = replace(plant.axis(), load_inertia=50.0, gravity_force=50.0 * 9.80665)
    move = law.plan(0.2, float(grid.best.duration[1]), float(grid.best.duration[1]) / 3)
    expected = report(axis, move, dwell=0.5, policy=Policy.parse("bus"), bus=bus).energy_round_trip
    assert float(grid.best.energy[1]) == pytest.approx(float(expected), rel=1e-12)
    bounded = design_sweep(plant, 0.2, varied, durations, base, max_duration=1.0, **common)  # type: ignore[arg-type]
    assert np.all(bounded.best.duration <= 1.0)
    with pytest.raises(InputError, match="load.unbalance = 1.0: a gear only"):
        design_sweep(plant, 0.2, {"load.unbalance": np.array([0.0, 1.0])}, durations, base)
