"""Export a scenario's system as an SSP 1.0 package that other masters run unchanged.

The package holds the planner, the plant and the meter wired as in
:func:`servo_energy.sweep.system`, with one sweep point's parameters; or a whole machine
(every axis's AxisSchedule, ServoPlant and EnergyMeter, the DcBus, the bus meter) wired as in
:func:`servo_energy.machine_cosim.machine_system`.  It is written for the masters users have,
as each of them reads SSP:

- the SSD ``name`` is an identifier (OMSimulator refuses others); the scenario's
  title is the System's ``description``;
- one ParameterBinding per component (``resources/<component>.ssv``, names
  relative to the component): libcosim applies no system-level binding;
- every bound parameter is also a ``kind="parameter"`` connector; Enumerations
  travel as Integers (libcosim refuses ``ssc:Enumeration`` and ``ssv:Enumeration``);
- the communication step is declared where each master reads it: libcosim's
  ``com.opensimulationplatform`` FixedStepAlgorithm on the DefaultExperiment,
  OMSimulator's ``org.openmodelica`` FixedStepMaster on the System (fmpy.ssp reads
  neither: pass ``step_size``; docs/scenarios.md);
- the file is written atomically, readable as the umask allows (0644 by default).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING
from xml.etree import ElementTree

from .atomic import write_zip
from .cosim import Component, Connection, Master, Value
from .scenario import Scenario, SweepPoint
from .sweep import system
from .xml_text import pretty

if TYPE_CHECKING:
    from .machine_cycle import MachineCycle, Schedule

__all__ = ["INSPECTED", "export_machine_ssp", "export_ssp", "identifier"]

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
for _prefix, _uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP), ("oms", OMS)):
    ElementTree.register_namespace(_prefix, _uri)

INSPECTED = {
    "meter": tuple(
        f"{channel}_{quantity}"
        for channel in ("motor", "grid", "brake")
        for quantity in ("energy", "energy_consumed", "energy_regenerated")
    ),
    "plant": ("energy_electrical", "energy_grid", "energy_chopper", "energy_balance_residual"),
    "planner": ("energy_round_trip",),
}
"""Outputs exposed as connectors for inspection in the importing tool, by component."""

MACHINE_INSPECTED = {
    "bus": ("energy_grid", "energy_chopper", "energy_supply", "energy_load", "energy_balance_residual"),
    "bus_meter": ("grid_energy", "chopper_energy"),
    "plant": ("energy_dc_link", "energy_electrical"),
    "meter": ("motor_energy", "dc_link_energy"),
}
"""A machine's inspected outputs: the bus's, and per axis ``<axis>_plant`` and ``<axis>_meter``."""


def _tag(namespace: str, name: str) -> str:
    return f"{{{namespace}}}{name}"


def identifier(text: str) -> str:
    """``text`` as an identifier ``[A-Za-z_][A-Za-z0-9_]*`` (OMSimulator's rule for SSD names)."""
    name = re.sub(r"[^A-Za-z0-9_]+", "_", text).strip("_") or "system"
    return name if not name[0].isdigit() else f"_{name}"


def export_ssp(scenario: Scenario, point: SweepPoint, fmus: Path, target: Path) -> Path:
    """Write the SSP of ``scenario`` at ``point`` to ``target`` (atomically); return it."""
    master, stop = system(scenario, point, fmus)
    return _write(identifier(scenario.path.stem), scenario.name, master, stop, INSPECTED, target)


def export_machine_ssp(cycle: MachineCycle, schedule: Schedule, fmus: Path, target: Path) -> Path:
    """Write the SSP of the machine ``cycle`` at ``schedule`` (all its cycles) to ``target``."""
    from .machine_cosim import machine_system

    master, stop = machine_system(cycle, schedule, fmus)
    inspected = {"bus": MACHINE_INSPECTED["bus"], "bus_meter": MACHINE_INSPECTED["bus_meter"]}
    for axis in cycle.machine.axes:
        inspected[f"{axis.name}_plant"] = MACHINE_INSPECTED["plant"]
        inspected[f"{axis.name}_meter"] = MACHINE_INSPECTED["meter"]
    return _write(identifier(cycle.path.stem), cycle.name, master, stop, inspected, target)


def _write(
    name: str, title: str, master: Master, stop: float, inspected: Mapping[str, tuple[str, ...]], target: Path
) -> Path:
    """The package: the SSD, one parameter set per component, each FMU once."""
    components, connections = master.components, master.connections
    ssd = _system_structure(name, title, components, connections, master.step, stop, inspected)
    entries = {"SystemStructure.ssd": pretty(ssd)}
    entries |= {f"resources/{c.name}.ssv": pretty(_parameter_set(c)) for c in components if c.parameters}
    entries |= {f"resources/{_resource(c)}": c.fmu.read_bytes() for c in components}
    return write_zip(target, entries)


def _resource(component: Component) -> str:
    """The FMU's file in the package: named after its build (``belt``/``gear``) where it has one."""
    build = component.fmu.parent.name
    return f"{build}_{component.fmu.name}" if build in ("belt", "gear") else component.fmu.name


def _system_structure(
    name: str,
    title: str,
    components: tuple[Component, ...],
    connections: tuple[Connection, ...],
    step: float,
    stop: float,
    inspected: Mapping[str, tuple[str, ...]],
) -> ElementTree.Element:
    root = ElementTree.Element(_tag(SSD, "SystemStructureDescription"), version="1.0", name=name)
    system_element = ElementTree.SubElement(root, _tag(SSD, "System"), name="servo_system", description=title)
    elements = ElementTree.SubElement(system_element, _tag(SSD, "Elements"))
    for component in components:
        element = ElementTree.SubElement(
            elements,
            _tag(SSD, "Component"),
            name=component.name,
            source=f"resources/{_resource(component)}",
            type="application/x-fmu-sharedlibrary",
        )
        connectors = ElementTree.SubElement(element, _tag(SSD, "Connectors"))
        ports = [(c.output, "output", 0.0) for c in connections if c.source == component.name]
        ports += [(c.input, "input", 0.0) for c in connections if c.target == component.name]
        ports += [(name, "output", 0.0) for name in inspected.get(component.name, ())]
        ports += [(name, "parameter", value) for name, value in component.parameters.items()]
        for port, (kind, value) in {port: (kind, value) for port, kind, value in ports}.items():
            connector = ElementTree.SubElement(connectors, _tag(SSD, "Connector"), name=port, kind=kind)
            ElementTree.SubElement(connector, _tag(SSC, _ssp_type(value)))
        if component.parameters:
            bindings = ElementTree.SubElement(element, _tag(SSD, "ParameterBindings"))
            ElementTree.SubElement(
                bindings, _tag(SSD, "ParameterBinding"), source=f"resources/{component.name}.ssv"
            )
    links = ElementTree.SubElement(system_element, _tag(SSD, "Connections"))
    for c in connections:
        ElementTree.SubElement(
            links,
            _tag(SSD, "Connection"),
            startElement=c.source,
            startConnector=c.output,
            endElement=c.target,
            endConnector=c.input,
        )
    master = _annotation(ElementTree.SubElement(system_element, _tag(SSD, "Annotations")), "org.openmodelica")
    information = ElementTree.SubElement(
        ElementTree.SubElement(master, _tag(OMS, "Annotations")), _tag(OMS, "SimulationInformation")
    )
    ElementTree.SubElement(
        information, _tag(OMS, "FixedStepMaster"), description="oms-ma", stepSize=repr(step)
    )
    experiment = ElementTree.SubElement(
        root, _tag(SSD, "DefaultExperiment"), startTime="0", stopTime=repr(stop)
    )
    algorithm = _annotation(
        ElementTree.SubElement(experiment, _tag(SSD, "Annotations")), "com.opensimulationplatform"
    )
    ElementTree.SubElement(
        ElementTree.SubElement(algorithm, _tag(OSP, "Algorithm")),
        _tag(OSP, "FixedStepAlgorithm"),
        baseStepSize=repr(step),
    )
    return root


def _annotation(annotations: ElementTree.Element, kind: str) -> ElementTree.Element:
    return ElementTree.SubElement(annotations, _tag(SSC, "Annotation"), type=kind)


def _ssp_type(value: Value) -> str:
    """The SSP type of a value: Enumerations are Integers here (see the module docstring)."""
    if isinstance(value, bool):
        return "Boolean"
    return "Integer" if isinstance(value, int) else "Real"


def _parameter_set(component: Component) -> ElementTree.Element:
    root = ElementTree.Element(_tag(SSV, "ParameterSet"), version="1.0", name=component.name)
    parameters = ElementTree.SubElement(root, _tag(SSV, "Parameters"))
    for name, value in component.parameters.items():
        parameter = ElementTree.SubElement(parameters, _tag(SSV, "Parameter"), name=name)
        kind = _ssp_type(value)
        text = str(value).lower() if kind == "Boolean" else repr(value)  # a float's repr reads back exactly
        ElementTree.SubElement(parameter, _tag(SSV, kind), value=text)
    return root
