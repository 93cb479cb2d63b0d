"""The FMUs' modelDescription.xml: written whole for the compiled plant, completed for pythonfmu's.

Both end with the same content, from one declaration (:mod:`.interfaces`):
UnitDefinitions with SI base units and a ``unit`` on every physical Real; each
enumeration as an Integer of a declared type (min 1, max the item count, the
items named in its description: libcosim ignores FMI Enumeration variables);
min/max wherever a value is bounded; outputs with ``dependencies=""`` (no output
depends directly on an input: every output is a state or a step mean, so hosts see
no false algebraic loop); InitialUnknowns; a 1 ms default experiment; the package
version, author, license and copyright;
the build's content hash in ``VendorAnnotations``; and a GUID derived from the
whole description (the same build gives the same GUID, belt and gear differ).
"""

from __future__ import annotations

import hashlib
import uuid
from collections.abc import Iterable
from dataclasses import dataclass
from xml.etree import ElementTree

from .. import __version__
from ..xml_text import pretty
from .enumerations import Enumeration
from .interfaces import Variable
from .units import BASE_UNITS, resolve

__all__ = ["BuildInfo", "build_hash_of", "complete", "skeleton", "value_references"]

TOOL = "servo-energy"
AUTHOR = "the servo_energy developers"
LOG_CATEGORIES = {"logStatusError": "refused calls and parameters", "logAll": "every message"}


@dataclass(frozen=True)
class BuildInfo:
    """What every FMU of one build records: the content hash of its sources and the package."""

    build_hash: str
    version: str = __version__


def value_references(variables: tuple[Variable, ...]) -> dict[str, int]:
    """Value references counted from 0 per FMI base type (Enumerations share the Integers')."""
    counters: dict[str, int] = {}
    references = {}
    for var in variables:
        base = "Integer" if var.kind == "Enumeration" else var.kind
        references[var.name] = counters.get(base, 0)
        counters[base] = references[var.name] + 1
    return references


def skeleton(model: str, description: str, variables: tuple[Variable, ...]) -> ElementTree.Element:
    """A bare modelDescription of a compiled co-simulation FMU, shaped as pythonfmu writes its own."""
    root = ElementTree.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=model,
        guid="",
        description=description,
        variableNamingConvention="structured",
    )
    ElementTree.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=model,
        needsExecutionTool="false",
        canHandleVariableCommunicationStepSize="true",
        canInterpolateInputs="false",
        canBeInstantiatedOnlyOncePerProcess="false",
        canGetAndSetFMUstate="true",
        canSerializeFMUstate="true",
        canNotUseMemoryManagementFunctions="true",
        providesDirectionalDerivative="false",
    )
    listing = ElementTree.SubElement(root, "ModelVariables")
    references = value_references(variables)
    for var in variables:
        element = ElementTree.SubElement(
            listing,
            "ScalarVariable",
            name=var.name,
            valueReference=str(references[var.name]),
            causality=var.causality,
            variability=var.variability,
        )
        typed = ElementTree.SubElement(element, "Integer" if var.kind == "Enumeration" else var.kind)
        if var.causality != "output":
            typed.set("start", _number(var.start if var.start is not None else 0.0))
    ElementTree.SubElement(ElementTree.SubElement(root, "ModelStructure"), "Outputs")
    return root


def complete(
    root: ElementTree.Element,
    variables: tuple[Variable, ...],
    kind: str | None,
    info: BuildInfo,
    source_files: tuple[str, ...] = (),
) -> bytes:
    """Complete ``root`` in place (see the module docstring) and return it serialised with its GUID."""
    root.attrib.update(
        {
            "version": info.version,
            "author": AUTHOR,
            "copyright": f"Copyright (c) 2026 {AUTHOR}",
            "license": "MIT",
            "generationTool": f"{TOOL} {info.version}",
        }
    )
    root.attrib.pop("generationDateAndTime", None)  # the same build gives the same file
    specs = {v.name: v for v in variables}
    used: set[str] = set()
    outputs: list[int] = []
    for index, element in enumerate(root.iter("ScalarVariable"), start=1):
        spec = specs[element.get("name", "")]
        value = element[0]
        text = spec.description
        if spec.unit is not None:
            unit = resolve(spec.unit, kind)
            value.set("unit", unit)
            used.add(unit)
            text = f"{text} [{unit}]"
        element.set("description", text)
        if spec.enumeration is not None:  # an Integer of a declared type: libcosim ignores Enumerations
            value.tag = "Integer"
            value.set("declaredType", spec.enumeration.name)
        if spec.minimum is not None:
            value.set("min", _number(spec.minimum))
        if spec.maximum is not None:
            value.set("max", _number(spec.maximum))
        if spec.causality == "output":
            outputs.append(index)
    cosimulation = root.find("CoSimulation")
    assert cosimulation is not None
    if source_files:
        files = ElementTree.SubElement(cosimulation, "SourceFiles")
        for name in source_files:
            ElementTree.SubElement(files, "File", name=name)
    # schema order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment,
    # VendorAnnotations, ModelVariables, ModelStructure
    categories = root.find("LogCategories")  # pythonfmu declares its own; keep them
    for tag in (
        "UnitDefinitions",
        "TypeDefinitions",
        "LogCategories",
        "DefaultExperiment",
        "VendorAnnotations",
    ):
        for old in root.findall(tag):
            root.remove(old)
    after = _position(root, "CoSimulation") + 1
    sections = [_unit_definitions(sorted(used))]
    enumerations = {v.enumeration.name: v.enumeration for v in variables if v.enumeration is not None}
    if enumerations:
        sections.append(_type_definitions(enumerations.values()))
    sections.append(categories if categories is not None else _log_categories())
    sections.append(ElementTree.Element("DefaultExperiment", startTime="0", stepSize="0.001"))
    tool = ElementTree.Element("Tool", name=TOOL)
    ElementTree.SubElement(tool, "Build", hash=info.build_hash, kind=kind or "any")
    annotations = ElementTree.Element("VendorAnnotations")
    annotations.append(tool)
    sections.append(annotations)
    for offset, section in enumerate(sections):
        root.insert(after + offset, section)
    structure = root.find("ModelStructure")
    assert structure is not None
    for child in list(structure):
        structure.remove(child)
    listed = ElementTree.SubElement(structure, "Outputs")
    initial = ElementTree.SubElement(structure, "InitialUnknowns")
    for index in outputs:
        ElementTree.SubElement(listed, "Unknown", index=str(index), dependencies="")
        ElementTree.SubElement(initial, "Unknown", index=str(index))
    root.set("guid", "")
    root.set("guid", "{" + str(uuid.UUID(bytes=hashlib.sha256(pretty(root)).digest()[:16])) + "}")
    return pretty(root)


def build_hash_of(description: bytes) -> str | None:
    """The build hash recorded in a modelDescription (None: not built by servo-energy)."""
    root = ElementTree.fromstring(description)
    build = root.find(f"VendorAnnotations/Tool[@name='{TOOL}']/Build")
    return None if build is None else build.get("hash")


def _position(root: ElementTree.Element, tag: str) -> int:
    return [child.tag for child in root].index(tag)


def _unit_definitions(units: list[str]) -> ElementTree.Element:
    definitions = ElementTree.Element("UnitDefinitions")
    for name in units:
        unit = ElementTree.SubElement(definitions, "Unit", name=name)
        ElementTree.SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()})
    return definitions


def _type_definitions(enumerations: Iterable[Enumeration]) -> ElementTree.Element:
    definitions = ElementTree.Element("TypeDefinitions")
    for enumeration in enumerations:
        text = f"{enumeration.description}: {enumeration.legend()}"
        simple = ElementTree.SubElement(definitions, "SimpleType", name=enumeration.name, description=text)
        ElementTree.SubElement(simple, "Integer", min="1", max=str(len(enumeration.items)))
    return definitions


def _log_categories() -> ElementTree.Element:
    categories = ElementTree.Element("LogCategories")
    for name, text in LOG_CATEGORIES.items():
        ElementTree.SubElement(categories, "Category", name=name, description=text)
    return categories


def _number(value: float | int | bool) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return str(value)
    return repr(float(value)) if not float(value).is_integer() else str(int(value))
