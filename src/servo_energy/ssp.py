"""Export a scenario's system as an SSP 1.0 package: SystemStructure.ssd, the FMUs, parameter values.

The package holds the planner, the plant and the three meters wired as in
:func:`servo_energy.sweep.system`, with one sweep point's parameters in
``resources/parameters.ssv`` bound to the system, so that other FMI tools
import the same experiment.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree

from .cosim import Component, Connection
from .scenario import Scenario, SweepPoint
from .sweep import system

__all__ = ["export_ssp"]

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
ElementTree.register_namespace("ssd", SSD)
ElementTree.register_namespace("ssc", SSC)
ElementTree.register_namespace("ssv", SSV)


def _tag(namespace: str, name: str) -> str:
    return f"{{{namespace}}}{name}"


def export_ssp(scenario: Scenario, point: SweepPoint, fmus: Path, target: Path) -> Path:
    """Write the SSP of ``scenario`` at ``point`` to ``target`` (atomically); return it."""
    master, stop = system(scenario, point, fmus)
    components, connections = master.components, master.connections
    ssd = _system_structure(scenario, components, connections, master.step, stop)
    ssv = _parameter_values(components)
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, scratch = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    os.close(handle)
    try:
        with zipfile.ZipFile(scratch, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("SystemStructure.ssd", _pretty(ssd))
            archive.writestr("resources/parameters.ssv", _pretty(ssv))
            for fmu in sorted({c.fmu for c in components}):
                archive.write(fmu, f"resources/{fmu.name}")
        os.replace(scratch, target)
    except BaseException:
        Path(scratch).unlink(missing_ok=True)
        raise
    return target


def _system_structure(
    scenario: Scenario,
    components: tuple[Component, ...],
    connections: tuple[Connection, ...],
    step: float,
    stop: float,
) -> ElementTree.Element:
    root = ElementTree.Element(_tag(SSD, "SystemStructureDescription"), version="1.0", name=scenario.name)
    system_element = ElementTree.SubElement(root, _tag(SSD, "System"), name="servo_system")
    bindings = ElementTree.SubElement(system_element, _tag(SSD, "ParameterBindings"))
    ElementTree.SubElement(bindings, _tag(SSD, "ParameterBinding"), source="resources/parameters.ssv")
    elements = ElementTree.SubElement(system_element, _tag(SSD, "Elements"))
    for component in components:
        element = ElementTree.SubElement(
            elements,
            _tag(SSD, "Component"),
            name=component.name,
            source=f"resources/{component.fmu.name}",
            type="application/x-fmu-sharedlibrary",
        )
        connectors = ElementTree.SubElement(element, _tag(SSD, "Connectors"))
        ports = [("output", c.output) for c in connections if c.source == component.name]
        ports += [("input", c.input) for c in connections if c.target == component.name]
        for kind, name in dict.fromkeys(ports):
            connector = ElementTree.SubElement(connectors, _tag(SSD, "Connector"), name=name, kind=kind)
            ElementTree.SubElement(connector, _tag(SSC, "Real"))
        if component.name.endswith("meter"):  # expose the meters' energies for inspection
            for name in ("energy", "energy_consumed", "energy_regenerated"):
                connector = ElementTree.SubElement(
                    connectors, _tag(SSD, "Connector"), name=name, kind="output"
                )
                ElementTree.SubElement(connector, _tag(SSC, "Real"))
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
    # SSP 1.0's DefaultExperiment has no step size: the communication step is given to the
    # importing tool (fmpy: simulate_ssp(..., step_size=...)), 1 ms here; see docs/scenarios.md
    del step
    ElementTree.SubElement(root, _tag(SSD, "DefaultExperiment"), startTime="0", stopTime=repr(stop))
    return root


def _parameter_values(components: tuple[Component, ...]) -> ElementTree.Element:
    root = ElementTree.Element(_tag(SSV, "ParameterSet"), version="1.0", name="scenario")
    parameters = ElementTree.SubElement(root, _tag(SSV, "Parameters"))
    for component in components:
        for name, value in component.parameters.items():
            parameter = ElementTree.SubElement(
                parameters, _tag(SSV, "Parameter"), name=f"{component.name}.{name}"
            )
            if isinstance(value, bool):
                ElementTree.SubElement(parameter, _tag(SSV, "Boolean"), value=str(value).lower())
            elif isinstance(value, int):
                ElementTree.SubElement(parameter, _tag(SSV, "Integer"), value=str(value))
            elif isinstance(value, float):
                ElementTree.SubElement(parameter, _tag(SSV, "Real"), value=repr(value))
            else:
                ElementTree.SubElement(parameter, _tag(SSV, "String"), value=str(value))
    return root


def _pretty(root: ElementTree.Element) -> bytes:
    text = ElementTree.tostring(root, encoding="UTF-8")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")
