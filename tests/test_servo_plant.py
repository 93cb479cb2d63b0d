"""The compiled ServoPlant FMU: the Python drivetrain is its executable specification.

Every output of the C plant, at every step of every shipped scenario, equals the
Python drivetrain's fed with the same references; it runs in a plain C host with
no Python; it refuses bad parameters, inputs, steps and call orders with fmi2Error
and a logged message; its state round-trips; fmpy rebuilds it from its sources.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

from conftest import PLANTS, ROOT, scenario_copy
from fmu_host import Loaded
from servo_energy.cycle import CycleSampler, plan_cycle
from servo_energy.drive.drivetrain import Drivetrain, DrivetrainParameters
from servo_energy.drive.parameters import record_values
from servo_energy.errors import BuildError, InputError
from servo_energy.fmi.build import BUILDS, build_fmus, build_hash, default_source, ensure_fmus
from servo_energy.fmi.c_plant import COMPILED, build_compiled
from servo_energy.fmi.enumerations import TRANSMISSION_KIND
from servo_energy.fmi.interfaces import PLANT
from servo_energy.fmi.model_description import BuildInfo
from servo_energy.machine_cycle import is_machine_cycle
from servo_energy.names import coordinate
from servo_energy.plant_record import load_plant
from servo_energy.scenario import load_scenario

SCENARIOS = sorted(p for p in (ROOT / "scenarios").glob("*.toml") if not is_machine_cycle(p))
OUTPUTS = [v.name for v in PLANT if v.causality == "output"]


def specification_run(
    scenario_path: Path, step: float = 1e-3, changes: dict[str, float] | None = None
) -> tuple[dict[str, float], np.ndarray, np.ndarray]:
    """(parameters, references per step, the Python drivetrain's outputs per step) of one round trip,
    the scenario's parameter values updated by ``changes``."""
    scenario = load_scenario(scenario_path)
    point = scenario.points()[len(scenario.points()) // 2]
    kind = scenario.plant.transmission.kind
    values = {**record_values(scenario.plant), **scenario.parameters, **(changes or {})}
    parameters = DrivetrainParameters(kind, values)
    settings = scenario.cycle(point)
    cycle = plan_cycle(settings, parameters.axis())
    sampler = CycleSampler(cycle)
    plant = Drivetrain(parameters)
    start = cycle.at_time(0.0)[:3]
    plant.start(*start)
    steps = int(round(2.0 * (settings.duration + settings.dwell) / step))
    references = np.empty((steps + 1, 3))
    outputs = np.empty((steps + 1, len(OUTPUTS)))
    references[0] = start
    outputs[0] = [plant.outputs()[name] for name in OUTPUTS]
    for n in range(steps):
        q, v, a, _ = sampler.sample((n + 1) * step, step)
        plant.step(step, q, v, a)
        references[n + 1] = (q, v, a)
        outputs[n + 1] = [plant.outputs()[name] for name in OUTPUTS]
    return {"transmission.kind": TRANSMISSION_KIND.value(kind), **values}, references, outputs


def compiled_run(fmu: Path, parameters: dict[str, float], references: np.ndarray, step: float) -> np.ndarray:
    """The C plant's outputs per step, fed ``references``."""
    plant = Loaded(fmu, "plant")
    plant.slave.setupExperiment(startTime=0.0)
    plant.slave.enterInitializationMode()
    plant.set({**parameters, **dict(zip(("q_ref", "v_ref", "a_ref"), references[0], strict=True))})
    plant.slave.exitInitializationMode()
    refs = [plant.refs[n] for n in ("q_ref", "v_ref", "a_ref")]
    outs = [plant.refs[n] for n in OUTPUTS]
    result = np.empty((len(references), len(OUTPUTS)))
    result[0] = plant.slave.getReal(outs)
    for n in range(1, len(references)):
        plant.slave.setReal(refs, list(references[n]))
        plant.step((n - 1) * step, step)
        result[n] = plant.slave.getReal(outs)
    plant.close()
    return result


def assert_same_traces(compiled: np.ndarray, specification: np.ndarray, rel: float = 1e-9) -> None:
    """Every output within ``rel`` of its own scale (its largest magnitude over the run)."""
    scale = np.maximum(np.max(np.abs(specification), axis=0), 1e-300)
    worst = np.max(np.abs(compiled - specification), axis=0) / scale
    bad = {name: float(w) for name, w in zip(OUTPUTS, worst, strict=True) if w > rel}
    assert not bad, bad


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda p: p.stem)
def test_compiled_plant_equals_the_python_specification(fmus: Path, scenario: Path) -> None:
    parameters, references, specification = specification_run(scenario)
    kind = TRANSMISSION_KIND.item("kind", int(parameters["transmission.kind"]))
    compiled = compiled_run(fmus / coordinate(kind) / "ServoPlant.fmu", parameters, references, 1e-3)
    assert_same_traces(compiled, specification)
    # and the balance closes in the compiled plant
    electrical = np.max(np.abs(compiled[:, OUTPUTS.index("energy_electrical")]))
    assert np.max(np.abs(compiled[:, OUTPUTS.index("energy_balance_residual")])) <= 1e-12 * electrical


OFF_DEFAULTS = {
    "drive.position_gain": 45.0,  # 1/s
    "drive.speed_bandwidth": 150.0,  # rad/s: its integral gain 37.5 /s is not a whole number
    "drive.current_bandwidth": 2500.0,  # rad/s
    "drive.position_window": 2e-5,  # rad
    "drive.current_limit": 1.2,  # A: binds (the move draws up to 1.36 A without it)
    "drive.inverter_efficiency": 0.95,
    "drive.substep": 2e-4,  # s
    "dc_bus.capacitance": 1.5e-3,  # F
    "dc_bus.supply_voltage": 560.0,  # V
    "dc_bus.supply_resistance": 0.4,  # Ohm
    "dc_bus.chopper_on": 620.0,  # V
    "dc_bus.chopper_resistance": 40.0,  # Ohm
    "load.unbalance_angle": 0.3,  # rad
    "brake.torque": 2.0,  # N m, load side
    "brake.torque_constant": 0.5,  # N m/A
    "brake.resistance": 2.0,  # Ohm
}


def test_compiled_plant_with_every_drive_bus_and_brake_value_off_its_default_equals_the_specification(
    fmus: Path,
) -> None:
    """The shipped scenarios leave the drive's gains, window, limit and sub-step, the bus and the
    brake motor at their defaults; here every one differs (the unbalanced index table, its fixture
    tilted 0.3 rad), so a value the compiled plant ignored or read as another would show."""
    scenario = ROOT / "scenarios" / "index_table_test_T.toml"
    parameters, references, specification = specification_run(scenario, changes=OFF_DEFAULTS)
    compiled = compiled_run(fmus / "gear" / "ServoPlant.fmu", parameters, references, 1e-3)
    assert_same_traces(compiled, specification)
    assert specification[-1, OUTPUTS.index("energy_brake")] > 0.0
    # the limit binds: the peak current falls from 1.36 A to within 2 % of the 1.2 A command limit
    assert 1.2 < np.max(np.abs(specification[:, OUTPUTS.index("motor_current")])) < 1.2 * 1.02


@pytest.mark.parametrize(
    ("brake", "coulomb", "duration"),
    [("0.1", "0.8961", "5.0"), ("0.0", "0.0", "5.0"), ("10.0", "0.8961", "2.0")],
)
def test_compiled_plant_with_a_small_brake_or_none_equals_the_specification(
    fmus: Path, tmp_path: Path, brake: str, coulomb: str, duration: str
) -> None:
    """The bench with a 0.1 N m brake (1 N m of constant torque with its friction: the brake
    motor's share 0.1 / 0.996), with neither friction nor brake (no 0/0 share), and with its
    10 N m brake at T = 2 s, where the brake generates more than the motor draws and the chopper's
    duty holds the bus at V_on (at the shipped scenario's middle point, 5 s, it never opens)."""
    record = (PLANTS / "servo_bench_direct.toml").read_text()
    changes = (("torque = 10.0 ", f"torque = {brake} "), ("coulomb = 0.8961 ", f"coulomb = {coulomb} "))
    for old, new in changes:
        assert old in record, old
        record = record.replace(old, new)
    (tmp_path / "bench.toml").write_text(record)
    plant = (f"{PLANTS}/servo_bench_direct.toml", "bench.toml")
    shipped = "values = [2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0]"
    scenario = scenario_copy(tmp_path, "bench_direct_test_T", plant, (shipped, f"values = [{duration}]"))
    parameters, references, specification = specification_run(scenario)
    compiled = compiled_run(fmus / "gear" / "ServoPlant.fmu", parameters, references, 1e-3)
    assert_same_traces(compiled, specification)
    chopper = specification[:, OUTPUTS.index("energy_chopper")]
    assert (chopper[-1] > 0.0) == (duration == "2.0")


def test_binary_needs_no_python_and_only_old_glibc(fmus: Path) -> None:
    binary = Path(extract(str(fmus / "belt" / "ServoPlant.fmu"))) / "binaries" / "linux64" / "ServoPlant.so"
    needed = subprocess.run(["objdump", "-p", str(binary)], capture_output=True, text=True, check=True).stdout
    libraries = {line.split()[1] for line in needed.splitlines() if line.strip().startswith("NEEDED")}
    assert libraries <= {"libm.so.6", "libc.so.6"}, libraries
    symbols = subprocess.run(
        ["objdump", "-T", str(binary)], capture_output=True, text=True, check=True
    ).stdout
    versions = {(int(major), int(minor)) for major, minor in re.findall(r"GLIBC_(\d+)\.(\d+)", symbols)}
    assert versions
    assert max(versions) <= (2, 14), versions  # docs/fmus.md states this floor


def test_a_plain_c_host_runs_it_without_python(fmus: Path, tmp_path: Path) -> None:
    host = tmp_path / "c_host"
    compiled = subprocess.run(
        ["cc", "-std=c99", "-O2", "-o", str(host), str(ROOT / "tests" / "c_host.c"), "-ldl"],
        capture_output=True,
        text=True,
    )
    assert compiled.returncode == 0, compiled.stderr
    scenario = ROOT / "scenarios" / "bench_direct_test_T.toml"
    parameters, references, specification = specification_run(scenario)
    fmu = fmus / "gear" / "ServoPlant.fmu"
    unzipped = Path(extract(str(fmu)))
    description = read_model_description(str(fmu))
    reals = {v.name: v.valueReference for v in description.modelVariables if v.type == "Real"}
    lines = [f"{reals[name]} {value!r}" for name, value in parameters.items() if name in reals]
    lines += ["run"] + [" ".join(repr(float(x)) for x in row) for row in references[1:]]
    binary = unzipped / "binaries" / "linux64" / "ServoPlant.so"
    inputs = [str(reals[name]) for name in ("q_ref", "v_ref", "a_ref")]
    done = subprocess.run(
        [str(host), str(binary), description.guid, "0.001", str(len(reals)), *inputs],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        env={"PATH": "/usr/bin:/bin"},  # no Python anywhere near it
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    table = np.array([[float(x) for x in row.split()] for row in done.stdout.splitlines()])
    assert table.shape == (len(references), len(reals))
    ours = table[:, [reals[n] for n in OUTPUTS]]
    assert_same_traces(ours, specification)


CARTESIAN = {
    "transmission.kind": 1,
    **record_values(load_scenario(ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml").plant),
}


@pytest.mark.parametrize(
    ("values", "needle"),
    [
        ({"motor.inertia": -1.0}, "motor.inertia = -1 kg.m2: must be > 0"),
        ({"drive.inverter_efficiency": 1.5}, "drive.inverter_efficiency = 1.5: must be <= 1"),
        ({"load.incline": float("nan")}, "load.incline = nan rad: must be finite"),
        ({"transmission.kind": 2}, "transmission.kind = 2 (gear): this FMU declares units for a linear"),
        ({"transmission.kind": 7}, "kind = 7: must be 1 (belt), 2 (gear), 3 (screw) or 4 (rack)"),
        ({"load.incline": 2.0}, "load.incline = 2 rad: must be <= 1.5707963"),
        ({"load.incline": -2.0}, "load.incline = -2 rad: must be >= -1.5707963"),
        ({"transmission.efficiency": 1.5}, "transmission.efficiency = 1.5: must be <= 1"),
        ({"motor.resistance": 0.0}, "motor.resistance = 0 Ohm: must be > 0"),
    ],
)
def test_invalid_parameters_return_fmi2error_with_a_logged_reason(
    fmus: Path, values: dict, needle: str
) -> None:  # type: ignore[type-arg]
    plant = Loaded(fmus / "belt" / "ServoPlant.fmu", "bad")
    plant.slave.setupExperiment(startTime=0.0)
    plant.slave.enterInitializationMode()
    with pytest.raises(FMICallException) as refused:
        plant.set({**CARTESIAN, **values})
        plant.slave.exitInitializationMode()
    assert refused.value.status == fmi2Error
    assert any(
        status == fmi2Error and category == "logStatusError" and needle in message
        for status, category, message in plant.log
    ), plant.log
    # in the error state it refuses to step, and it can be reset and used again
    with pytest.raises(FMICallException):
        plant.step(0.0, 1e-3)
    plant.slave.reset()
    plant.start(CARTESIAN)
    plant.step(0.0, 1e-3)
    plant.close()


INDEX_TABLE = {"transmission.kind": 2, **record_values(load_plant(PLANTS / "index_table.toml"))}


@pytest.mark.parametrize(
    ("build", "values", "mistake"),
    [
        ("belt", CARTESIAN, {"load.inertia": 0.5}),
        ("gear", INDEX_TABLE, {"load.mass": 2.0}),
        ("gear", INDEX_TABLE, {"load.incline": -0.1}),
        ("belt", CARTESIAN, {"load.unbalance": 0.3}),
        ("belt", CARTESIAN, {"load.unbalance_angle": -0.5}),
        ("belt", CARTESIAN, {"dc_bus.external": 0.5}),
        ("gear", INDEX_TABLE, {"dc_bus.chopper_on": 500.0}),
        ("belt", CARTESIAN, {"dc_bus.supply_voltage": 600.0, "dc_bus.chopper_on": 600.0}),
        ("belt", CARTESIAN, {"drive.substep": 1e-2}),
        ("gear", INDEX_TABLE, {"motor.inductance": 1e-5}),
    ],
)
def test_a_rule_across_parameters_is_refused_as_the_specification_refuses_it(
    fmus: Path, build: str, values: dict[str, float], mistake: dict[str, float]
) -> None:
    """The rules that take more than one parameter (the load of the other kind of axis, the bus's
    thresholds, the inner loops' stability): the compiled plant logs the field, value and reason
    of the Python drivetrain's refusal, with the unit its modelDescription declares."""
    chosen = {**values, **mistake}
    with pytest.raises(InputError) as specification:
        Drivetrain(DrivetrainParameters(build, {k: v for k, v in chosen.items() if k != "transmission.kind"}))
    field, value, reason = specification.value.field, specification.value.value, specification.value.reason
    plant = Loaded(fmus / build / "ServoPlant.fmu", "rule")
    unit = plant.variables[field].unit
    expected = f"{field} = {value:.16g}{'' if unit == '1' else ' ' + unit}: {reason}"
    plant.slave.setupExperiment(startTime=0.0)
    plant.slave.enterInitializationMode()
    plant.set(chosen)
    with pytest.raises(FMICallException) as refused:
        plant.slave.exitInitializationMode()
    assert refused.value.status == fmi2Error
    assert (fmi2Error, "logStatusError", expected) in plant.log, plant.log
    plant.close()


@pytest.mark.parametrize(
    ("action", "needle"),
    [
        (lambda p: p.set({"q_ref": float("nan")}), "q_ref = nan m: must be finite"),
        (lambda p: p.set({"dc_link_voltage": -5.0}), "dc_link_voltage = -5 V: must be >= 0"),
        (lambda p: p.step(0.0, 0.0), "communicationStepSize = 0 s"),
        (lambda p: p.step(0.0, float("inf")), "communicationStepSize = inf s"),
        (lambda p: p.step(0.0, 1e3), "needs 4000000 sub-steps of drive.substep = 0.00025 s, at most 1000000"),
        (lambda p: p.set({"motor.inertia": 0.01}), "motor.inertia = 0.01 kg.m2: a fixed parameter"),
        (lambda p: p.slave.setString([0], ["belt"]), "fmi2SetString: value reference 0 does not exist"),
    ],
)
def test_bad_inputs_and_steps_are_refused(fmus: Path, action, needle: str) -> None:  # type: ignore[no-untyped-def]
    plant = Loaded(fmus / "belt" / "ServoPlant.fmu", "plant")
    plant.start(CARTESIAN)
    with pytest.raises(FMICallException) as refused:
        action(plant)
    assert refused.value.status == fmi2Error
    assert any(needle in message for _, _, message in plant.log), plant.log
    plant.close()


def test_calls_in_the_wrong_state_are_refused(fmus: Path) -> None:
    plant = Loaded(fmus / "belt" / "ServoPlant.fmu", "early")
    with pytest.raises(FMICallException):
        plant.step(0.0, 1e-3)  # before initialisation
    with pytest.raises(FMICallException):
        plant.slave.exitInitializationMode()
    assert any("fmi2DoStep: not allowed in state instantiated" in m for _, _, m in plant.log)
    plant.start(CARTESIAN)
    plant.step(0.0, 1e-3)
    assert all(np.isfinite(plant.get(*OUTPUTS)))
    plant.close()


def test_outputs_are_calculated_in_initialization_mode_from_what_is_set_so_far(fmus: Path) -> None:
    """FMI 2.0 lets a master read outputs before an instance leaves initialization (a back edge
    of a Gauss-Seidel master, an initial-value solver): the bus's voltage is the supply voltage
    set, the plant's bus voltage the external link's, each as last set and as after the exit; a
    refused parameter is refused there too, with its reason."""
    bus = Loaded(fmus / "DcBus.fmu", "bus")
    bus.slave.setupExperiment(startTime=0.0)
    bus.slave.enterInitializationMode()
    for voltage in (560.0, 580.0):
        bus.set({"dc_bus.supply_voltage": voltage})
        assert bus.get("dc_link_voltage", "energy_grid", "energy_capacitor") == [
            voltage,
            0.0,
            0.5 * bus.get("dc_bus.capacitance")[0] * voltage**2,
        ]
    calculated = bus.get("dc_link_voltage", "energy_capacitor")
    bus.slave.exitInitializationMode()
    assert bus.get("dc_link_voltage", "energy_capacitor") == calculated
    bus.close()
    plant = Loaded(fmus / "belt" / "ServoPlant.fmu", "plant")
    plant.slave.setupExperiment(startTime=0.0)
    plant.slave.enterInitializationMode()
    plant.set({**CARTESIAN, "dc_bus.external": 1.0, "dc_link_voltage": 600.0})
    assert plant.get("dc_bus_voltage") == [600.0]
    plant.slave.exitInitializationMode()
    assert plant.get("dc_bus_voltage") == [600.0]
    plant.close()
    refused = Loaded(fmus / "belt" / "ServoPlant.fmu", "refused")
    refused.slave.setupExperiment(startTime=0.0)
    refused.slave.enterInitializationMode()
    refused.set({**CARTESIAN, "dc_bus.chopper_on": 500.0})
    with pytest.raises(FMICallException):
        refused.get("dc_bus_voltage")
    assert any("dc_bus.chopper_on = 500 V: must be above" in m for _, _, m in refused.log)
    refused.slave.freeInstance()


def test_diverging_parameters_are_refused_not_returned_as_nan(fmus: Path) -> None:
    plant = Loaded(fmus / "belt" / "ServoPlant.fmu", "unstable")
    # a DC bus of 1e300 V: its capacitor energy C V^2 / 2 overflows
    plant.start({**CARTESIAN, "dc_bus.supply_voltage": 1e300, "dc_bus.chopper_on": 1e301})
    plant.set({"q_ref": 0.01, "v_ref": 0.1})
    with pytest.raises(FMICallException) as refused:
        for n in range(50):
            plant.step(n * 1e-3, 1e-3)
    assert refused.value.status == fmi2Error
    assert any("the ServoPlant diverged" in m for _, _, m in plant.log)
    plant.close()


def test_state_get_set_and_serialize_round_trip_exactly(fmus: Path) -> None:
    plant = Loaded(fmus / "belt" / "ServoPlant.fmu", "stateful")
    plant.start(CARTESIAN)
    plant.set({"q_ref": 0.002})
    for n in range(100):
        plant.step(n * 1e-3, 1e-3)
    saved = plant.slave.getFMUstate()
    serialized = plant.slave.serializeFMUstate(saved)

    def run_on() -> list[float]:
        for n in range(100, 250):
            plant.step(n * 1e-3, 1e-3)
        return plant.get(*OUTPUTS)

    after = run_on()
    plant.slave.setFMUstate(saved)
    assert run_on() == after  # the hidden state (integrators, current, bus) came back exactly
    other = Loaded(fmus / "belt" / "ServoPlant.fmu", "restored")
    restored = other.slave.deSerializeFMUstate(serialized)
    other.slave.setFMUstate(restored)
    for n in range(100, 250):
        other.step(n * 1e-3, 1e-3)
    assert other.get(*OUTPUTS) == after  # a serialized state restores in another instance
    for fmu, state in ((plant, saved), (other, restored)):
        fmu.slave.freeFMUstate(state)
    with pytest.raises(FMICallException):
        other.slave.deSerializeFMUstate(serialized[:-1])
    plant.close()
    other.close()


def test_instances_are_independent_and_reset_restarts(fmus: Path) -> None:
    first = Loaded(fmus / "belt" / "ServoPlant.fmu", "first")
    second = Loaded(fmus / "belt" / "ServoPlant.fmu", "second")
    first.start(CARTESIAN)
    second.start({**CARTESIAN, "load.mass": 10.0})
    for plant in (first, second):
        plant.set({"q_ref": 0.001})
        for n in range(200):
            plant.step(n * 1e-3, 1e-3)
    q1, e1 = first.get("q", "energy_electrical")
    assert q1 == pytest.approx(0.001, abs=2e-5) and second.get("q")[0] == pytest.approx(0.001, abs=2e-5)
    assert e1 != second.get("energy_electrical")[0]
    first.slave.reset()
    first.start(CARTESIAN)
    assert first.get("q", "energy_electrical") == [0.0, 0.0]
    first.set({"q_ref": 0.001})
    for n in range(200):
        first.step(n * 1e-3, 1e-3)
    assert first.get("q", "energy_electrical") == [q1, e1]
    first.close()
    second.close()


@pytest.mark.parametrize("fmu", ["belt/ServoPlant.fmu", "gear/ServoPlant.fmu", "DcBus.fmu"])
def test_each_compiled_fmu_carries_exactly_the_sources_it_is_built_from(fmus: Path, fmu: str) -> None:
    """Its C files (the ``<SourceFiles>`` of its description), every header and the generated
    ``variables.h``: no C file of the other model, nothing else."""
    model = COMPILED[Path(fmu).stem]
    headers = {p.name for p in (default_source() / "servo_plant").glob("*.h")}
    with zipfile.ZipFile(fmus / fmu) as archive:
        carried = {n.removeprefix("sources/") for n in archive.namelist() if n.startswith("sources/")}
        description = ElementTree.fromstring(archive.read("modelDescription.xml"))
    listed = [f.get("name") for f in description.iterfind("CoSimulation/SourceFiles/File")]
    assert carried == headers | set(model.sources) | {"variables.h"}
    assert listed == list(model.sources)


def test_fmpy_rebuilds_it_from_its_sources_alone(fmus: Path, tmp_path: Path) -> None:
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None:
        pytest.skip("fmpy's rebuild needs cmake (apt-get install cmake)")
    fmu = fmus / "belt" / "ServoPlant.fmu"
    stripped = tmp_path / "ServoPlant.fmu"
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(stripped, "w") as target:
        for name in source.namelist():
            if not name.startswith("binaries/"):
                target.writestr(name, source.read(name))
    unzipped = tmp_path / "unzipped"
    extract(str(stripped), unzipdir=str(unzipped))
    build_platform_binary(unzipped)
    assert (unzipped / "binaries" / "linux64" / "ServoPlant.so").is_file()
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as archive:
        for path in sorted(p for p in unzipped.rglob("*") if p.is_file()):
            archive.write(path, path.relative_to(unzipped).as_posix())
    parameters, references, _ = specification_run(ROOT / "scenarios" / "cartesian_cycloidal_test_T.toml")
    ours = compiled_run(fmu, parameters, references[:800], 1e-3)
    theirs = compiled_run(rebuilt, parameters, references[:800], 1e-3)
    assert np.array_equal(ours, theirs)


def sources_copy(folder: Path) -> Path:
    """A copy of the shipped FMU sources in ``folder``, without bytecode."""
    source = folder / "fmu_src"
    shutil.copytree(default_source(), source, ignore=shutil.ignore_patterns("__pycache__"))
    return source


def change_a_source(source: Path) -> None:
    """A comment appended to one C file of ``source``: its content, so its build hash, changes."""
    with (source / "servo_plant" / "winding.c").open("a") as changed:
        changed.write("/* a change */\n")


def test_guid_is_derived_from_the_content_and_stale_fmus_are_rebuilt(fmus: Path, tmp_path: Path) -> None:
    guids = {job.path(fmus): read_model_description(str(job.path(fmus))).guid for job in BUILDS}
    assert guids[fmus / "belt" / "ServoPlant.fmu"] != guids[fmus / "gear" / "ServoPlant.fmu"]
    again = tmp_path / "again"
    plant_jobs = tuple(job for job in BUILDS if job.script is None)
    build_fmus(again, jobs=plant_jobs)
    for job in plant_jobs:
        assert read_model_description(str(job.path(again))).guid == guids[job.path(fmus)]
    # up to date: nothing is rebuilt; a changed source: everything is
    assert ensure_fmus(fmus) == []
    source = sources_copy(tmp_path)
    change_a_source(source)
    assert build_hash(source) != build_hash(default_source())
    rebuilt = ensure_fmus(again, source)
    assert sorted(rebuilt) == sorted(job.path(again) for job in BUILDS)


def test_bytecode_beside_the_sources_does_not_change_the_build_hash(tmp_path: Path) -> None:
    """Importing a pythonfmu script leaves ``__pycache__`` in ``fmu_src``; the hash skips it, so
    the FMUs are not rebuilt for it (and a changed source after it still counts)."""
    source = sources_copy(tmp_path)
    clean = build_hash(source)
    cache = source / "__pycache__"
    cache.mkdir()
    (cache / "servo_trajectory_planner.cpython-312.pyc").write_bytes(b"bytecode")
    build_hash.cache_clear()  # the hash is kept per folder: computed again
    assert build_hash(source) == clean
    change_a_source(source)
    build_hash.cache_clear()
    assert build_hash(source) != clean


def test_no_c_compiler_is_one_line_saying_what_to_install(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "servo_energy", "build-fmus", "--out", str(tmp_path / "fmus")],
        capture_output=True,
        text=True,
        env={**os.environ, "CC": "no-such-compiler-cc"},
        timeout=300,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert (
        len(lines) == 1
        and "no C compiler 'no-such-compiler-cc'" in lines[0]
        and "apt-get install gcc" in lines[0]
    )


@pytest.mark.parametrize(
    ("script", "reason"),
    [
        ('echo "drivetrain.c:1:1: error: boom" >&2; exit 1', "drivetrain.c:1:1: error: boom"),
        ('echo "internal compiler error" >&2; kill -SEGV $$', "internal compiler error"),  # crashed
    ],
)
def test_a_failing_compiler_is_a_build_error_with_its_own_message(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, script: str, reason: str
) -> None:
    compiler = tmp_path / "failing-cc"
    compiler.write_text(f"#!/bin/sh\n{script}\n")
    compiler.chmod(0o755)
    monkeypatch.setenv("CC", str(compiler))
    target = tmp_path / "ServoPlant.fmu"
    with pytest.raises(BuildError) as failed:
        build_compiled(
            target, COMPILED["ServoPlant"], "belt", default_source() / "servo_plant", BuildInfo("h")
        )
    assert str(failed.value) == f"compiling the ServoPlant FMU failed: {reason}"
    assert not target.exists()
