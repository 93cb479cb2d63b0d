"""The exported SSP as the other masters read it: the system our master runs, element by element.

Each component names its FMU (the same bytes) and binds its own parameter set, whose values read
back to ours exactly; each connector is a variable of that FMU with the FMU's causality and type
(Enumerations as Integers); the connections are ours; the step and stop time are declared where
libcosim and OMSimulator read them.  ``tests/test_interop.py`` runs the same packages in those
tools; this checks what they read, quickly enough to run under mutation.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy import read_model_description

from conftest import PLANTS, ROOT, cli
from servo_energy.cosim import Component, Connection, Master
from servo_energy.machine_cosim import machine_system
from servo_energy.machine_cycle import load_machine_cycle
from servo_energy.scenario import load_scenario
from servo_energy.schedule import optimise_schedule
from servo_energy.ssp import (
    INSPECTED,
    MACHINE_INSPECTED,
    _parameter_set,
    export_machine_ssp,
    export_ssp,
    identifier,
)
from servo_energy.sweep import system
from ssp_hosts import SSD

SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
OSP = "{http://opensimulationplatform.com/SSP/OSPAnnotations}"
OMS = "{https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd}"
#: the gantry's inspected outputs: the bus's, and each axis's plant and meter
GANTRY = {
    "bus": MACHINE_INSPECTED["bus"],
    "bus_meter": MACHINE_INSPECTED["bus_meter"],
    **{f"{axis}_{part}": MACHINE_INSPECTED[part] for axis in "xyz" for part in ("plant", "meter")},
}
#: an FMU variable's type as an SSP connector carries it
CARRIED = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}


def read_value(element: ElementTree.Element) -> float | int | bool:
    """An ``ssv`` value element as the master would set it."""
    kind, text = element.tag.removeprefix(SSV), element.get("value", "")
    if kind == "Boolean":
        assert text in ("true", "false"), text
        return text == "true"
    return int(text) if kind == "Integer" else float(text)


def assert_standard_prefixes(files: dict[str, bytes]) -> None:
    """Every element is written with the standard's prefix bound to its namespace: OMSimulator
    matches names such as ``ssd:Component`` literally."""
    for entry, prefixes in (("SystemStructure.ssd", {"ssd", "ssc", "osp", "oms"}),) + tuple(
        (name, {"ssv"}) for name in files if name.endswith(".ssv")
    ):
        text = files[entry].decode()
        assert set(re.findall(r"<(\w+):\w+", text)) == prefixes, entry
        for prefix in prefixes:
            uri = {"ssd": SSD, "ssc": SSC, "ssv": SSV, "osp": OSP, "oms": OMS}[prefix].strip("{}")
            assert f'xmlns:{prefix}="{uri}"' in text, (entry, prefix)


def assert_package_is_the_system(
    package: Path,
    master: Master,
    stop: float,
    name: str,
    title: str,
    inspected: dict[str, tuple[str, ...]],
    tmp_path: Path,
) -> None:
    with zipfile.ZipFile(package) as archive:
        files = {entry: archive.read(entry) for entry in archive.namelist()}
    assert_standard_prefixes(files)
    root = ElementTree.fromstring(files.pop("SystemStructure.ssd"))
    assert (root.tag, root.get("version"), root.get("name")) == (
        f"{SSD}SystemStructureDescription",
        "1.0",
        name,
    )
    (system_element,) = root.findall(f"{SSD}System")
    assert system_element.get("description") == title

    elements = system_element.findall(f"{SSD}Elements/{SSD}Component")
    assert [e.get("name") for e in elements] == [c.name for c in master.components]
    used = set()
    for element, component in zip(elements, master.components, strict=True):
        source = element.get("source", "")
        assert source.startswith("resources/") and element.get("type") == "application/x-fmu-sharedlibrary"
        same = files[source] == component.fmu.read_bytes()  # not in the assertion: no diff of MBs
        assert same, source
        used.add(source)
        unpacked = tmp_path / f"{component.name}.fmu"
        unpacked.write_bytes(files[source])
        variables = {v.name: v for v in read_model_description(str(unpacked)).modelVariables}

        connectors = element.findall(f"{SSD}Connectors/{SSD}Connector")
        names = [c.get("name") for c in connectors]
        assert len(names) == len(set(names)), names
        kinds = {}
        for connector in connectors:
            variable = variables[connector.get("name")]
            assert connector.get("kind") == variable.causality, variable.name
            (carried,) = list(connector)
            assert carried.tag == f"{SSC}{CARRIED[variable.type]}", variable.name
            kinds[variable.name] = connector.get("kind")
        wanted = {c.output: "output" for c in master.connections if c.source == component.name}
        wanted |= {c.input: "input" for c in master.connections if c.target == component.name}
        wanted |= {port: "output" for port in inspected.get(component.name, ())}
        wanted |= {parameter: "parameter" for parameter in component.parameters}
        assert kinds == wanted

        bindings = element.findall(f"{SSD}ParameterBindings/{SSD}ParameterBinding")
        if not component.parameters:
            assert bindings == [] and f"resources/{component.name}.ssv" not in files
            continue
        (binding,) = bindings
        assert binding.get("source") == f"resources/{component.name}.ssv"
        assert binding.get("prefix") is None  # names relative to the component (libcosim)
        parameter_set = ElementTree.fromstring(files[binding.get("source", "")])
        used.add(binding.get("source"))
        assert parameter_set.get("name") == component.name
        values = {}
        for parameter in parameter_set.findall(f"{SSV}Parameters/{SSV}Parameter"):
            (value,) = list(parameter)
            assert value.tag == f"{SSV}{CARRIED[variables[parameter.get('name', '')].type]}"
            values[parameter.get("name")] = read_value(value)
        assert values == dict(component.parameters)
        assert [type(v) for v in values.values()] == [type(v) for v in component.parameters.values()]
    assert used == set(files), "every file in the package is an FMU or a parameter set in use"

    links = system_element.findall(f"{SSD}Connections/{SSD}Connection")
    assert [
        Connection(
            c.get("startElement", ""),
            c.get("startConnector", ""),
            c.get("endElement", ""),
            c.get("endConnector", ""),
        )
        for c in links
    ] == list(master.connections)

    (fixed_step,) = system_element.findall(
        f"{SSD}Annotations/{SSC}Annotation[@type='org.openmodelica']/{OMS}Annotations/"
        f"{OMS}SimulationInformation/{OMS}FixedStepMaster"
    )
    assert float(fixed_step.get("stepSize", "")) == master.step
    (experiment,) = root.findall(f"{SSD}DefaultExperiment")
    assert (float(experiment.get("startTime", "")), float(experiment.get("stopTime", ""))) == (0.0, stop)
    (algorithm,) = experiment.findall(
        f"{SSD}Annotations/{SSC}Annotation[@type='com.opensimulationplatform']/{OSP}Algorithm/"
        f"{OSP}FixedStepAlgorithm"
    )
    assert float(algorithm.get("baseStepSize", "")) == master.step


@pytest.mark.parametrize("name", ["cartesian_trapezoidal_test_T", "bench_planetary_test_t1"])
def test_a_scenarios_package_is_the_system_our_master_runs(name: str, fmus: Path, tmp_path: Path) -> None:
    """A belt axis and a geared bench with its brake motor, each at its last sweep point."""
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    point = scenario.points()[-1]
    master, stop = system(scenario, point, fmus)
    package = export_ssp(scenario, point, fmus, tmp_path / "system.ssp")
    assert package == tmp_path / "system.ssp"
    assert_package_is_the_system(package, master, stop, name, scenario.name, INSPECTED, tmp_path)


def assert_machine_package(cycle_file: Path, fmus: Path, tmp_path: Path) -> Master:
    """Export a machine cycle's package and check it against the machine our master runs."""
    cycle = load_machine_cycle(cycle_file)
    master, stop = machine_system(cycle, cycle.programmed, fmus)
    package = export_machine_ssp(cycle, cycle.programmed, fmus, tmp_path / "machine.ssp")
    assert_package_is_the_system(package, master, stop, cycle_file.stem, cycle.name, GANTRY, tmp_path)
    return master


def test_a_machines_package_is_the_system_our_master_runs(fmus: Path, tmp_path: Path) -> None:
    """The gantry: three axes, their meters, the DcBus and the bus meter, on one DC link."""
    assert_machine_package(ROOT / "scenarios" / "gantry_pick_place.toml", fmus, tmp_path)


def test_export_ssp_of_a_machine_packs_the_plan_asked_for(fmus: Path, tmp_path: Path) -> None:
    """``servo-energy export-ssp`` of a machine cycle: by default the programmed schedule's system,
    with ``--schedule scheduled`` the optimiser's (their planners' parameters differ)."""
    cycle_file = ROOT / "scenarios" / "gantry_pick_place.toml"
    cycle = load_machine_cycle(cycle_file)
    plans = {"programmed": ((), cycle.programmed)}
    scheduled = optimise_schedule(cycle, 16).scheduled.schedule
    plans["scheduled"] = (("--schedule", "scheduled", "--schedules", "16"), scheduled)
    for plan, (extra, schedule) in plans.items():
        target, unpacked = tmp_path / f"{plan}.ssp", tmp_path / plan
        done = cli("export-ssp", str(cycle_file), "-o", str(target), "--fmus", str(fmus), *extra, "--json")
        assert done.returncode == 0, done.stderr
        expected = {"ssp": str(target), "scenario": cycle.name, "schedule": plan, "cycles": cycle.cycles}
        assert json.loads(done.stdout) == expected
        master, stop = machine_system(cycle, schedule, fmus)
        unpacked.mkdir()
        assert_package_is_the_system(target, master, stop, cycle_file.stem, cycle.name, GANTRY, unpacked)


def test_a_machine_of_belt_and_gear_axes_packs_both_plants(fmus: Path, tmp_path: Path) -> None:
    """The gantry with its X axis an index table: the belt and the gear build of ServoPlant are two
    FMUs of one name, and the package must keep both."""
    machine = (PLANTS / "cartesian_gantry.toml").read_text()
    for old, new in (("cartesian_axis.toml", "index_table.toml"), ("ballscrew_z.toml", "ballscrew_z.toml")):
        assert f'plant = "{old}"' in machine  # X swapped, Z's path made absolute
        machine = machine.replace(f'plant = "{old}"', f'plant = "{PLANTS / new}"')
    (tmp_path / "machine.toml").write_text(machine)
    text = (ROOT / "scenarios" / "gantry_pick_place.toml").read_text()
    cycle_file = tmp_path / "mixed.toml"
    cycle_file.write_text(
        text.replace('machine = "../plants/cartesian_gantry.toml"', 'machine = "machine.toml"')
    )
    master = assert_machine_package(cycle_file, fmus, tmp_path)
    plants = {c.fmu for c in master.components if c.name.endswith("_plant")}
    assert plants == {fmus / "gear" / "ServoPlant.fmu", fmus / "belt" / "ServoPlant.fmu"}


def test_a_parameter_set_writes_each_type_as_ssp_reads_it(tmp_path: Path) -> None:
    """Booleans as ``true``/``false`` (none of our FMUs has one; the master sets them), Integers
    as integers, Reals so that they read back to the same double."""
    component = Component("x", tmp_path / "x.fmu", {"on": True, "off": False, "count": 3, "gain": 0.1 + 0.2})
    parameter_set = _parameter_set(component)
    parameters = parameter_set.findall(f"{SSV}Parameters/{SSV}Parameter")
    read = {p.get("name"): (list(p)[0].tag.removeprefix(SSV), list(p)[0].get("value")) for p in parameters}
    assert read == {
        "on": ("Boolean", "true"),
        "off": ("Boolean", "false"),
        "count": ("Integer", "3"),
        "gain": ("Real", "0.30000000000000004"),
    }


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("cartesian_trapezoidal_test_T", "cartesian_trapezoidal_test_T"),
        ("3 axes, Test T!", "_3_axes_Test_T"),
        ("--pick & place--", "pick_place"),
        ("äöü", "system"),
        ("", "system"),
    ],
)
def test_an_ssd_name_is_an_identifier(text: str, expected: str) -> None:
    assert identifier(text) == expected
