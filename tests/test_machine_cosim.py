"""The machine co-simulated: the compiled DcBus and the plant's external DC link against their
Python specifications, then whole machine cycles through the FMUs against the bus closed form."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

from fmu_host import Loaded
from machine_cases import CYCLE, one_axis_cycle, random_cycle
from servo_energy.cosim import Trace
from servo_energy.drive.bus_system import BusSystem
from servo_energy.drive.drivetrain import Drivetrain, DrivetrainParameters
from servo_energy.drive.parameters import record_values
from servo_energy.errors import InputError
from servo_energy.fmi.enumerations import SUPPLY, TRANSMISSION_KIND
from servo_energy.fmi.interfaces import BUS_PORTS, DC_BUS, MAX_AXIS_MOVES, PLANT
from servo_energy.machine_cosim import MachineRun, machine_system, run_machine
from servo_energy.machine_cycle import Schedule, load_machine_cycle
from servo_energy.plant_record import load_plant
from test_rerun import read

ROOT = Path(__file__).resolve().parents[1]
BUS_OUTPUTS = [v.name for v in DC_BUS if v.causality == "output"]
PLANT_OUTPUTS = [v.name for v in PLANT if v.causality == "output"]
BUS_VALUES = {
    "dc_bus.capacitance": 5.5e-4,
    "dc_bus.supply_voltage": 540.0,
    "dc_bus.supply_resistance": 0.5,
    "dc_bus.chopper_on": 673.0,
    "dc_bus.chopper_resistance": 20.0,
    "dc_bus.supply_efficiency": 0.95,
    "dc_bus.substep": 5e-5,
}


def port_powers(steps: int) -> np.ndarray:
    """Each port's power per step, W: motoring bursts and braking bursts that fill the capacitor,
    then 100 quiet steps of a fraction of a watt either way (the supply's sign tests at 0)."""
    t = np.arange(steps) * 1e-3
    powers = np.zeros((steps, BUS_PORTS))
    powers[:, 0] = 3000.0 * np.sin(2.0 * np.pi * t / 0.4)
    powers[:, 1] = -2500.0 * (np.sin(2.0 * np.pi * t / 0.3) > 0.2)
    powers[:, BUS_PORTS - 1] = 400.0  # the last port counts too
    powers[-100:] = 0.0
    powers[-100:-50, 0], powers[-50:, 0] = 0.6, -0.6
    return powers


@pytest.mark.parametrize(
    ("supply", "changed"),
    [
        ("rectifier", {}),
        ("rectifier", {"dc_bus.chopper_resistance": 500.0}),
        ("regenerative", {}),
        ("rectifier", {"dc_bus.substep": None}),  # its default, 5e-5 s; BusSystem's supply by default
        ("regenerative", {"dc_bus.supply_efficiency": None}),  # the FMU's default, 1
        ("rectifier", {"dc_bus.substep": 1e-3}),  # one sub-step per step
        ("rectifier", {"dc_bus.substep": 3e-3}),  # longer than the step: still one
    ],
)
def test_compiled_bus_equals_its_specification(
    fmus: Path, supply: str, changed: dict[str, float | None]
) -> None:
    """Every output at every step, and before the first; with a 500 ohm resistor the chopper
    saturates (at most V^2 / R_ch, 906 W at 673 V, against 2.5 kW of braking) and the bus rises
    above V_on.  Unset parameters take the FMU's defaults on both sides."""
    steps = 1200
    powers = port_powers(steps)
    values = {k: v for k, v in {**BUS_VALUES, **changed}.items() if v is not None}
    chopper_resistance = values["dc_bus.chopper_resistance"]
    specification = BusSystem(values, regenerative=True) if supply == "regenerative" else BusSystem(values)
    bus = Loaded(fmus / "DcBus.fmu", "bus")
    bus.start({**values, "dc_bus.supply": SUPPLY.value(supply)})
    inputs = [bus.refs[f"port{k}_power"] for k in range(1, BUS_PORTS + 1)]
    outputs = [bus.refs[name] for name in BUS_OUTPUTS]
    compiled, expected = np.empty((steps + 1, len(outputs))), np.empty((steps + 1, len(outputs)))
    compiled[0] = bus.slave.getReal(outputs)
    expected[0] = [specification.outputs()[name] for name in BUS_OUTPUTS]
    for n in range(steps):
        bus.slave.setReal(inputs, list(powers[n]))
        bus.step(n * 1e-3, 1e-3)
        specification.step(1e-3, list(powers[n]))
        compiled[n + 1] = bus.slave.getReal(outputs)
        expected[n + 1] = [specification.outputs()[name] for name in BUS_OUTPUTS]
    bus.close()
    assert not expected[0, [BUS_OUTPUTS.index(n) for n in BUS_OUTPUTS if n.endswith("_power")]].any()
    scale = np.maximum(np.max(np.abs(expected), axis=0), 1e-300)
    worst = dict(zip(BUS_OUTPUTS, np.max(np.abs(compiled - expected), axis=0) / scale, strict=True))
    assert all(w <= 1e-9 for name, w in worst.items() if name != "energy_balance_residual"), worst
    grid = expected[:, BUS_OUTPUTS.index("energy_grid")]
    for balance in (compiled, expected):  # each closes to rounding
        assert np.max(np.abs(balance[:, BUS_OUTPUTS.index("energy_balance_residual")])) <= 1e-11 * np.max(
            np.abs(grid)
        )
    voltage = compiled[:, BUS_OUTPUTS.index("dc_link_voltage")]
    if supply == "rectifier":  # the braking bursts fill the capacitor: the chopper holds V_on
        assert compiled[-1, BUS_OUTPUTS.index("energy_chopper")] > 10.0
        if chopper_resistance == 20.0:
            assert np.max(voltage) == pytest.approx(673.0, rel=1e-9)
        else:  # saturated: the chopper burns at most V^2 / R_ch, and the bus rises above V_on
            chopper = compiled[:, BUS_OUTPUTS.index("chopper_power")]
            assert np.max(voltage) > 680.0
            highest = np.maximum(voltage, np.concatenate([[540.0], voltage[:-1]]))  # over each step
            assert np.all(chopper <= highest**2 / chopper_resistance * (1 + 1e-9))
    else:
        assert compiled[-1, BUS_OUTPUTS.index("energy_returned")] > 10.0


@pytest.mark.parametrize(
    ("values", "needle"),
    [
        ({"dc_bus.supply": 3}, "dc_bus.supply = 3: must be 1 (rectifier) or 2 (regenerative)"),
        # declared min="0" in the modelDescription; the 0 itself is refused too (a division by it)
        ({"dc_bus.supply_efficiency": -0.5}, "dc_bus.supply_efficiency = -0.5: must be > 0"),
        ({"dc_bus.supply_efficiency": 0.0}, "dc_bus.supply_efficiency = 0: must be > 0"),
        ({"dc_bus.supply_efficiency": 1.5}, "dc_bus.supply_efficiency = 1.5: must be <= 1"),
        ({"dc_bus.substep": -1e-4}, "dc_bus.substep = -0.0001 s: must be > 0"),
        ({"dc_bus.substep": 0.0}, "dc_bus.substep = 0 s: must be > 0"),
        ({"dc_bus.capacitance": 0.0}, "dc_bus.capacitance = 0 F: must be > 0"),
    ],
)
def test_bus_refuses_a_bad_parameter_naming_it(fmus: Path, values: dict[str, float], needle: str) -> None:
    bus = Loaded(fmus / "DcBus.fmu", "bus")
    bus.slave.setupExperiment(startTime=0.0)
    bus.slave.enterInitializationMode()
    with pytest.raises(FMICallException) as refused:
        bus.set({"dc_bus.supply": SUPPLY.value("regenerative"), **values})
    assert refused.value.status == fmi2Error
    assert any(needle in m for _, _, m in bus.log), bus.log


def test_external_dc_link_equals_the_specification(fmus: Path) -> None:
    """The plant on a bus voltage that sags and swells: C against Python, every output, every step."""
    plant_record = load_plant(ROOT / "plants" / "ballscrew_z.toml")
    # a low speed limit: the drive clips its speed command both ways
    values = {**record_values(plant_record), "dc_bus.external": 1.0, "motor.max_speed": 100.0}
    specification = Drivetrain(DrivetrainParameters("screw", values))
    steps = 1500
    t = np.arange(steps + 1) * 1e-3
    q = 0.05 * (1.0 - np.cos(2.0 * np.pi * t / 1.5))
    v = 0.05 * 2.0 * np.pi / 1.5 * np.sin(2.0 * np.pi * t / 1.5)
    a = 0.05 * (2.0 * np.pi / 1.5) ** 2 * np.cos(2.0 * np.pi * t / 1.5)
    voltage = 560.0 + 60.0 * np.sin(2.0 * np.pi * t / 0.7)
    q, v, a, voltage = q.tolist(), v.tolist(), a.tolist(), voltage.tolist()  # the specification takes floats
    plant = Loaded(fmus / "belt" / "ServoPlant.fmu", "plant")
    parameters = {"transmission.kind": TRANSMISSION_KIND.value("screw"), **values}
    plant.start({**parameters, "q_ref": q[0], "v_ref": v[0], "a_ref": a[0], "dc_link_voltage": voltage[0]})
    specification.start(q[0], v[0], a[0], voltage[0])
    inputs = [plant.refs[n] for n in ("q_ref", "v_ref", "a_ref", "dc_link_voltage")]
    outputs = [plant.refs[n] for n in PLANT_OUTPUTS]
    compiled, expected = np.empty((steps, len(outputs))), np.empty((steps, len(outputs)))
    for n in range(steps):
        plant.slave.setReal(inputs, [q[n + 1], v[n + 1], a[n + 1], voltage[n]])
        plant.step(n * 1e-3, 1e-3)
        specification.step(1e-3, q[n + 1], v[n + 1], a[n + 1], voltage[n])
        compiled[n] = plant.slave.getReal(outputs)
        expected[n] = [specification.outputs()[name] for name in PLANT_OUTPUTS]
    plant.close()
    scale = np.maximum(np.max(np.abs(expected), axis=0), 1e-300)
    worst = dict(zip(PLANT_OUTPUTS, np.max(np.abs(compiled - expected), axis=0) / scale, strict=True))
    assert all(w <= 1e-9 for w in worst.values()), {k: w for k, w in worst.items() if w > 1e-9}
    column = {name: compiled[:, k] for k, name in enumerate(PLANT_OUTPUTS)}
    assert np.all(column["energy_grid"] == 0.0) and np.all(column["energy_capacitor"] == 0.0)
    assert np.allclose(column["dc_bus_voltage"], voltage[:-1], rtol=1e-15)
    # the DC link carries what the inverter draws: the motor's energy plus the inverter's loss
    link = column["energy_dc_link"][-1]
    assert link == pytest.approx(column["energy_electrical"][-1] + column["energy_inverter"][-1], rel=1e-9)
    assert abs(link) > 1.0
    speed = column["motor_speed"]
    assert np.max(speed) > 95.0 and np.min(speed) < -95.0  # the limit binds in both directions


def test_the_shipped_gantry_cosimulated(fmus: Path) -> None:
    cycle = load_machine_cycle(CYCLE)
    run = run_machine(cycle, cycle.programmed, fmus)
    record = run.record()
    assert abs(record["grid_deviation_percent"]) <= 0.5
    assert abs(record["chopper_deviation_percent"]) <= 0.5
    assert record["closed_form_chopper_J"] > 50.0  # the capacitor fills: the chopper works
    assert run.balance_residual <= 1e-9 and run.plant_residual <= 1e-9
    for name, axis in record["axes"].items():
        assert axis["cosim_dc_J"] == pytest.approx(axis["closed_form_dc_J"], rel=5e-3), name
    # every axis's reference returns to 0 and the bus rests above the supply voltage
    assert np.max(run.trace["bus.dc_link_voltage"]) <= 673.0 * (1 + 1e-9)


@pytest.mark.parametrize(
    ("seed", "capacitance", "supply_voltage"), [(11, 3e-4, 520.0), (12, 1.5e-3, 540.0), (13, 5.5e-4, 600.0)]
)
def test_random_machine_cycles_cosimulated(
    fmus: Path, seed: int, capacitance: float, supply_voltage: float
) -> None:
    """Random durations, offsets and ramps (t1/T of each trapezoid in [0.2, 0.5]), on buses of
    520 to 600 V: the grid, chopper and each axis's DC-link energy against the closed form
    (0.5 %), both balances, each meter against its component's own integral, each plant on the
    shared bus's voltage (from its start: not the plant input's default 540 V)."""
    cycle, schedule = random_cycle(seed, capacitance, supply_voltage=supply_voltage)
    ratios = iter(np.random.default_rng(seed).uniform(0.2, 0.5, len(cycle.moves)))
    cycle = replace(cycle, moves=tuple(replace(m, t1_ratio=float(next(ratios))) for m in cycle.moves))
    run = run_machine(cycle, schedule, fmus)
    record = run.record()
    assert abs(record["grid_deviation_percent"]) <= 0.5
    chopper = record["closed_form_chopper_J"]
    assert abs(record["cosim_chopper_J"] - chopper) <= 5e-3 * max(
        chopper, 0.01 * record["closed_form_grid_J"]
    )
    assert run.balance_residual <= 1e-9 and run.plant_residual <= 1e-9
    trace, cycles = run.trace, cycle.cycles
    for name, axis in record["axes"].items():
        assert axis["cosim_dc_J"] == pytest.approx(axis["closed_form_dc_J"], rel=5e-3), name
        own = float(trace[f"{name}_plant.energy_dc_link"][-1]) / cycles
        assert axis["cosim_dc_J"] == pytest.approx(own, rel=1e-9), name
        # Gauss-Seidel: each plant starts on the bus's initial voltage (copied in before the
        # initialisation ends), then each step runs on the voltage the bus ended the step before with
        bus = trace["bus.dc_link_voltage"]
        seen = trace[f"{name}_plant.dc_bus_voltage"]
        np.testing.assert_array_equal(seen, np.concatenate((bus[:1], bus[:-1])), err_msg=name)
    assert run.grid == pytest.approx(float(trace["bus.energy_grid"][-1]) / cycles, rel=1e-9)
    for name in ("grid", "chopper"):
        cosim, closed = record[f"cosim_{name}_J"], record[f"closed_form_{name}_J"]
        expected = pytest.approx(100.0 * (cosim / closed - 1.0), abs=1e-9) if closed else None
        assert record[f"{name}_deviation_percent"] == expected, name
    assert run.chopper == pytest.approx(float(trace["bus.energy_chopper"][-1]) / cycles, rel=1e-9, abs=1e-12)


def test_the_residuals_report_a_known_imbalance_as_itself(fmus: Path) -> None:
    """A chopper that books ``d`` more from the middle of the run on puts the machine's balance
    ``d`` off from there (reported as ``d / grid``); a plant whose own residual reads ``d`` at one
    step reports ``d / |its DC-link energy|``: each ``1e-3`` of its scale, to 1e-11 (the runs' own
    residuals are below 1e-12). The plant is Z's, whose DC-link energy still changes in the last
    step. Where the grid's or Z's energy nets to 0 at the end, each is relative to the largest
    energy its balance reached (a residual in J would otherwise pass for a relative one)."""
    cycle, schedule = random_cycle(13, 5.5e-4)
    run = run_machine(cycle, schedule, fmus)
    signals = dict(run.trace.signals)
    grid = float(signals["bus.energy_grid"][-1])
    chopper = signals["bus.energy_chopper"].copy()
    chopper[len(chopper) // 2 :] += 1e-3 * grid
    z = f"{cycle.machine.axes[2].name}_plant"
    link = signals[f"{z}.energy_dc_link"]
    assert link[-1] != link[-2]
    residual = signals[f"{z}.energy_balance_residual"].copy()
    residual[len(residual) // 3] += 1e-3 * abs(float(link[-1]))
    signals |= {"bus.energy_chopper": chopper, f"{z}.energy_balance_residual": residual}
    booked = MachineRun(cycle, schedule, Trace(run.trace.time, signals), run.closed)
    assert booked.balance_residual == pytest.approx(1e-3, abs=1e-11)
    assert booked.plant_residual == pytest.approx(1e-3, abs=1e-11)
    # the same books with the grid's energy moved into the supply's account, so that the grid nets
    # to 0 (as a regenerative supply's can): the imbalance is relative to the largest energy in
    # the balance, not the grid's 0 (the residual in J would pass for a relative one)
    signals["bus.energy_supply"] = signals["bus.energy_supply"] - signals["bus.energy_grid"]
    signals["bus.energy_grid"] = np.zeros_like(signals["bus.energy_grid"])
    links = sum(signals[f"{a.name}_plant.energy_dc_link"] for a in cycle.machine.axes)
    capacitor = signals["bus.energy_capacitor"] - signals["bus.energy_capacitor"][0]
    accounts = ("bus.energy_supply", "bus.energy_chopper")
    largest = max(
        [float(np.max(np.abs(signals[k]))) for k in accounts]
        + [float(np.max(np.abs(e))) for e in (links, capacitor)]
    )
    netted = MachineRun(cycle, schedule, Trace(run.trace.time, signals), run.closed)
    assert netted.balance_residual == pytest.approx(1e-3 * grid / largest, rel=1e-8)  # 1.0006e-3, not 1.8 J
    # and Z's DC-link energy netted to 0 at the end: its residual relative to the largest it reached
    end = abs(float(link[-1]))
    signals[f"{z}.energy_dc_link"] = np.append(link[:-1], 0.0)
    netted = MachineRun(cycle, schedule, Trace(run.trace.time, signals), run.closed)
    assert netted.plant_residual == pytest.approx(1e-3 * end / float(np.max(np.abs(link[:-1]))), rel=1e-8)


def test_an_axis_takes_as_many_moves_as_its_planner_and_no_more(fmus: Path) -> None:
    """X alone, its out-and-back pair four times in a period four times as long: its
    ``MAX_AXIS_MOVES`` moves co-simulate and equal the closed form; a ninth is refused by name."""
    cycle, schedule = one_axis_cycle(2e-4, "trapezoidal")
    repeats = MAX_AXIS_MOVES // len(cycle.moves)
    period = repeats * cycle.period
    cycle = replace(cycle, moves=cycle.moves * repeats, period=period, cycles=1)
    starts = np.concatenate([schedule.starts + k * period / repeats for k in range(repeats)])
    schedule = Schedule(starts, np.tile(schedule.durations, repeats))
    assert len(cycle.moves_of(0)) == MAX_AXIS_MOVES
    record = run_machine(cycle, schedule, fmus).record()
    assert abs(record["grid_deviation_percent"]) <= 0.5
    x = record["axes"]["x"]
    assert x["cosim_dc_J"] == pytest.approx(x["closed_form_dc_J"], rel=5e-3)
    extra = replace(cycle, moves=(*cycle.moves, cycle.moves[0]))
    longer = Schedule(np.append(starts, starts[0]), np.append(schedule.durations, schedule.durations[0]))
    with pytest.raises(InputError, match=f"^axis x = 9: has more moves per cycle than {MAX_AXIS_MOVES}$"):
        machine_system(extra, longer, fmus)


def test_run_command_cosimulates_a_machine_cycle(fmus: Path, tmp_path: Path) -> None:
    """``run`` of a machine cycle: the JSON, result.json (into an existing folder, whose other
    files stay; run again without a recording into folders not yet made, and with neither: the
    same record), and a Rerun recording read back whose grid power integrates to the
    co-simulated grid energy and whose axes return to 0."""
    out, rrd = tmp_path / "out", tmp_path / "machine.rrd"
    out.mkdir()
    (out / "notes.txt").write_text("a user's own file\n")
    command = [sys.executable, "-m", "servo_energy", "run", "gantry_pick_place", "--fmus", str(fmus)]
    command += ["--out", str(out), "--rerun", "save", str(rrd), "--json"]
    done = subprocess.run(command, capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    run = record["runs"]["programmed"]
    assert abs(run["grid_deviation_percent"]) <= 0.5
    assert json.loads((out / "result.json").read_text()) == record
    assert (out / "notes.txt").read_text() == "a user's own file\n"
    nested = tmp_path / "new" / "nested"  # without a recording, into folders not yet made
    unrecorded = [*command[:-6], "--out", str(nested), "--json"]
    again = subprocess.run(unrecorded, capture_output=True, text=True, check=False, timeout=600)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout) == record == json.loads((nested / "result.json").read_text())
    bare = subprocess.run([*command[:-6], "--json"], capture_output=True, text=True, check=False, timeout=600)
    assert bare.returncode == 0, bare.stderr  # neither --out nor --rerun
    assert json.loads(bare.stdout) == record
    series, static = read(rrd)
    grid = series["/programmed/bus/power/grid"]
    cycle = load_machine_cycle(CYCLE)
    assert np.sum(grid[1:]) * cycle.step / cycle.cycles == pytest.approx(run["cosim_grid_J"], rel=1e-9)
    for axis in ("x", "y", "z"):
        actual, reference = (
            series[f"/programmed/{axis}/position/actual"],
            series[f"/programmed/{axis}/position/reference"],
        )
        assert len(actual) == len(grid) and abs(reference[-1]) <= 1e-12
        assert np.max(np.abs(actual - reference)) <= 0.01  # the drive follows its reference
    assert np.max(series["/programmed/bus/voltage"]) <= 673.0 * (1 + 1e-9)
    assert "/programmed/info" in static
