"""Each built FMU's modelDescription.xml against FMI 2.0 and its declaration (``fmi/interfaces.py``).

fmpy validates every description against the standard's schema and its model structure.  Every
variable then carries its declaration: causality, variability, type (an Enumeration as an Integer
of a declared type), start, unit, bounds; every unit's base-unit exponents follow from the SI
definitions written out below; the outputs and initial unknowns are exactly the outputs; the
value references are unique per base type (the compiled FMUs' counted from 0); the build's
identity (version, hash, coordinate) is recorded.
"""

from __future__ import annotations

import dataclasses
import re
import uuid
import zipfile
from collections import Counter
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy import read_model_description

from fmu_host import Loaded
from servo_energy import __version__
from servo_energy.drive.parameters import PARAMETERS
from servo_energy.fmi.build import BUILDS, FmuBuild, build_hash, default_source
from servo_energy.fmi.c_plant import COMPILED
from servo_energy.fmi.enumerations import MOTION_LAW, TRANSMISSION_KIND
from servo_energy.fmi.interfaces import INTERFACES, Variable
from servo_energy.fmi.model_description import BuildInfo, build_hash_of, complete, skeleton, value_references
from servo_energy.fmi.units import resolve

#: SI base units, and each derived unit the FMUs use from its definition (exponents of kg, m, s,
#: A and rad)
SI = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "A": {"A": 1},
    "rad": {"rad": 1},
}
DERIVED = {
    "N": "kg.m/s2",  # F = m a
    "J": "N.m",  # work
    "W": "J/s",  # power
    "V": "W/A",  # P = V I
    "Ohm": "V/A",
    "H": "V.s/A",  # V = L di/dt
    "F": "A.s/V",  # I = C dV/dt
}


def exponents(unit: str) -> dict[str, int]:
    """The base-unit exponents of a unit name such as ``N.m.s/rad`` or ``m/s2`` (``1``: none)."""
    total: Counter[str] = Counter()
    numerator, _, denominator = unit.partition("/")
    for sign, part in ((1, numerator), (-1, denominator)):
        for factor in filter(None, part.split(".")):
            if factor == "1":
                continue
            symbol, power = re.fullmatch(r"([A-Za-z]+)(\d*)", factor).groups()  # type: ignore[union-attr]
            base = SI[symbol] if symbol in SI else exponents(DERIVED[symbol])
            for name, exponent in base.items():
                total[name] += sign * int(power or 1) * exponent
    return {name: exponent for name, exponent in total.items() if exponent}


def description_of(fmus: Path, job: FmuBuild) -> ElementTree.Element:
    with zipfile.ZipFile(job.path(fmus)) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


def job_id(job: FmuBuild) -> str:
    return f"{job.kind or 'any'}-{job.model}"


@pytest.mark.parametrize("job", BUILDS, ids=job_id)
def test_the_description_is_valid_fmi_2(fmus: Path, job: FmuBuild) -> None:
    description = read_model_description(str(job.path(fmus)), validate=True, validate_model_structure=True)
    assert description.fmiVersion == "2.0" and description.coSimulation is not None
    assert [v.name for v in description.modelVariables] == [v.name for v in INTERFACES[job.model]]


@pytest.mark.parametrize("job", BUILDS, ids=job_id)
def test_every_variable_carries_its_declaration(fmus: Path, job: FmuBuild) -> None:
    root = description_of(fmus, job)
    declared = INTERFACES[job.model]
    elements = root.findall("ModelVariables/ScalarVariable")
    assert [e.get("name") for e in elements] == [v.name for v in declared]
    types = {t.get("name"): t for t in root.findall("TypeDefinitions/SimpleType")}
    used = set()
    for element, spec in zip(elements, declared, strict=True):
        assert element.get("causality") == spec.causality, spec.name
        fixed = spec.causality == "parameter"
        assert element.get("variability") == (
            "fixed" if fixed else "continuous" if spec.kind == "Real" else "discrete"
        ), spec.name
        (value,) = list(element)
        assert value.tag == ("Integer" if spec.kind == "Enumeration" else spec.kind), spec.name
        if spec.enumeration is not None:
            assert value.get("declaredType") == spec.enumeration.name
            simple = types[spec.enumeration.name]
            (integer,) = list(simple)
            assert (integer.tag, integer.get("min"), integer.get("max")) == (
                "Integer",
                "1",
                str(len(spec.enumeration.items)),
            )
            assert all(f"{n} {item}" in simple.get("description", "") for n, item in _items(spec))
        assert_start(value, spec, job.kind)
        if spec.unit is None:
            assert value.get("unit") is None and not element.get("description", "").endswith("]")
        else:
            unit = resolve(spec.unit, job.kind)
            assert value.get("unit") == unit, spec.name
            assert element.get("description") == f"{spec.description} [{unit}]"
            used.add(unit)
        for bound, attribute in ((spec.minimum, "min"), (spec.maximum, "max")):
            assert (None if value.get(attribute) is None else float(value.get(attribute, ""))) == bound, (
                spec.name,
                attribute,
            )
    assert set(types) == {v.enumeration.name for v in declared if v.enumeration is not None}
    units = {u.get("name"): u for u in root.findall("UnitDefinitions/Unit")}
    assert set(units) == used
    for name, unit in units.items():
        (base,) = list(unit)
        assert {k: int(v) for k, v in base.attrib.items()} == exponents(name), name


def _items(spec: Variable) -> list[tuple[int, str]]:
    assert spec.enumeration is not None
    return list(enumerate(spec.enumeration.items, start=1))


def assert_start(value: ElementTree.Element, spec: Variable, kind: str | None) -> None:
    """An input's or a parameter's start is its declared one (0 where none is declared), and a
    build's ``transmission.kind`` its own kind, the only one it accepts; an output has none (its
    initial value is calculated)."""
    if spec.causality == "output":
        assert value.get("start") is None, spec.name
        return
    text = value.get("start", "")
    start = 0 if spec.start is None else spec.start
    if spec.name == "transmission.kind" and kind is not None:
        start = TRANSMISSION_KIND.value(kind)
    if value.tag == "Boolean":
        assert text == str(start).lower(), spec.name
    elif value.tag == "Integer":
        assert int(text) == start, spec.name
    else:
        assert float(text) == start, spec.name


@pytest.mark.parametrize("job", BUILDS, ids=job_id)
def test_the_structure_lists_every_output_and_nothing_else(fmus: Path, job: FmuBuild) -> None:
    """Outputs and InitialUnknowns: each output's 1-based index, in order; no output depends
    directly on an input."""
    root = description_of(fmus, job)
    outputs = [str(n) for n, v in enumerate(INTERFACES[job.model], start=1) if v.causality == "output"]
    assert outputs
    listed = root.findall("ModelStructure/Outputs/Unknown")
    assert [u.get("index") for u in listed] == outputs
    assert all(u.get("dependencies") == "" for u in listed)
    initial = root.findall("ModelStructure/InitialUnknowns/Unknown")
    assert [u.get("index") for u in initial] == outputs
    assert [child.tag for child in root.find("ModelStructure")] == ["Outputs", "InitialUnknowns"]  # type: ignore[union-attr]


@pytest.mark.parametrize("job", BUILDS, ids=job_id)
def test_value_references_are_unique_per_base_type(fmus: Path, job: FmuBuild) -> None:
    """For the compiled FMUs (``script`` None), counted from 0 per base type in declaration order:
    the C code's tables are indexed by them."""
    root = description_of(fmus, job)
    by_type: dict[str, list[int]] = {}
    for element in root.findall("ModelVariables/ScalarVariable"):
        by_type.setdefault(element[0].tag, []).append(int(element.get("valueReference", "")))
    for kind, references in by_type.items():
        assert len(references) == len(set(references)), kind
        if job.script is None:
            assert references == list(range(len(references))), kind


@pytest.mark.parametrize("job", BUILDS, ids=job_id)
def test_the_description_records_its_build(fmus: Path, job: FmuBuild) -> None:
    root = description_of(fmus, job)
    assert (root.get("fmiVersion"), root.get("version"), root.get("license")) == ("2.0", __version__, "MIT")
    assert root.get("author") == "the servo_energy developers"
    assert root.get("copyright") == "Copyright (c) 2026 the servo_energy developers"
    assert root.get("generationTool") == f"servo-energy {__version__}"
    assert root.get("generationDateAndTime") is None  # the same build gives the same file
    guid = root.get("guid", "")
    assert guid == "{" + str(uuid.UUID(guid.strip("{}"))) + "}"
    (build,) = root.findall("VendorAnnotations/Tool[@name='servo-energy']/Build")
    assert build.attrib == {"hash": build_hash(default_source()), "kind": job.kind or "any"}
    with zipfile.ZipFile(job.path(fmus)) as archive:
        assert build_hash_of(archive.read("modelDescription.xml")) == build.get("hash")
    (experiment,) = root.findall("DefaultExperiment")
    assert experiment.attrib == {"startTime": "0", "stepSize": "0.001"}
    categories = {c.get("name") for c in root.findall("LogCategories/Category")}
    assert "logStatusError" in categories
    cosimulation = root.find("CoSimulation")
    assert cosimulation is not None and cosimulation.get("modelIdentifier") == job.model
    files = [f.get("name") for f in cosimulation.findall("SourceFiles/File")]
    if job.script is None:  # compiled: its C sources listed and shipped, its capabilities ours
        assert files == list(COMPILED[job.model].sources)
        with zipfile.ZipFile(job.path(fmus)) as archive:
            assert {f"sources/{name}" for name in files} <= set(archive.namelist())
        assert categories == {"logStatusError", "logAll"}
        assert cosimulation.get("canGetAndSetFMUstate") == cosimulation.get("canSerializeFMUstate") == "true"
        assert cosimulation.get("needsExecutionTool") == "false"
    else:  # pythonfmu 0.7: its state can be got and set (our slaves restore theirs), not serialised
        assert files == []
        assert cosimulation.get("canGetAndSetFMUstate") == "true"


def test_belt_and_gear_builds_declare_their_load_coordinate(fmus: Path) -> None:
    """The load coordinate's unit: m on a belt (linear axis), rad on a gear."""
    for kind, length in (("belt", "m"), ("gear", "rad")):
        for model in ("TrajectoryPlanner", "AxisSchedule"):
            root = description_of(fmus, FmuBuild(model, "", kind))
            q = next(v for v in root.iter("ScalarVariable") if v.get("name") in ("q_ref", "q"))
            assert q[0].get("unit") == length, (kind, model)


@pytest.mark.parametrize("job", [job for job in BUILDS if job.script is None], ids=job_id)
def test_a_compiled_build_takes_the_start_values_it_declares(fmus: Path, job: FmuBuild) -> None:
    """A host may set every start value of the description before initialising (FMI 2.0 allows
    it); the build must accept them all.  The gear build declared ``transmission.kind = 1``
    (belt) and refused it."""
    loaded = Loaded(job.path(fmus), job_id(job))
    starts = {
        v.name: float(v.start) if v.type == "Real" else int(v.start)  # no Booleans in the compiled FMUs
        for v in loaded.description.modelVariables
        if v.start is not None
    }
    assert "transmission.kind" in starts or job.kind is None
    loaded.start(starts)
    assert [entry for entry in loaded.log if entry[0] != 0] == []
    loaded.close()


#: a declaration with a variable of each kind, causality and start the FMI 2.0 types allow
EVERY_KIND = (
    Variable("gain", "Real", "parameter", "a gain", "1", 0.25),
    Variable("whole", "Real", "parameter", "an integral Real", "m", 2.0),
    Variable("force", "Real", "input", "an input without a start", "N"),
    Variable("speed", "Real", "output", "a Real output", "m/s"),
    Variable("count", "Integer", "parameter", "an Integer", start=3),
    Variable("mode", "Integer", "input", "an Integer input"),
    Variable("law", "Enumeration", "parameter", "a choice", start=2, enumeration=MOTION_LAW),
    Variable("enabled", "Boolean", "input", "a Boolean input", start=True),
    Variable("off", "Boolean", "parameter", "a false Boolean", start=False),
    Variable("done", "Boolean", "output", "a Boolean output"),
)


def test_value_references_count_each_base_type_from_zero() -> None:
    """Enumerations share the Integers' references."""
    assert value_references(EVERY_KIND) == {
        "gain": 0,
        "whole": 1,
        "force": 2,
        "speed": 3,
        "count": 0,
        "mode": 1,
        "law": 2,
        "enabled": 0,
        "off": 1,
        "done": 2,
    }


def test_a_skeleton_of_every_kind_is_valid_fmi_2(tmp_path: Path) -> None:
    """Types, variabilities and start texts of a compiled FMU's description, for every kind (the
    shipped compiled FMUs have no Booleans and no plain Integers), valid by fmpy's schema."""
    info = BuildInfo("0" * 64)
    description = complete(skeleton("Every", "every kind", EVERY_KIND), EVERY_KIND, None, info)
    (tmp_path / "modelDescription.xml").write_bytes(description)
    read = read_model_description(str(tmp_path / "modelDescription.xml"), validate=True)
    assert [(v.name, v.type, v.variability, v.start) for v in read.modelVariables] == [
        ("gain", "Real", "fixed", "0.25"),
        ("whole", "Real", "fixed", "2"),
        ("force", "Real", "continuous", "0"),
        ("speed", "Real", "continuous", None),
        ("count", "Integer", "fixed", "3"),
        ("mode", "Integer", "discrete", "0"),
        ("law", "Integer", "fixed", "2"),
        ("enabled", "Boolean", "discrete", "true"),
        ("off", "Boolean", "fixed", "false"),
        ("done", "Boolean", "discrete", None),
    ]
    assert [v.valueReference for v in read.modelVariables] == list(value_references(EVERY_KIND).values())
    assert build_hash_of(description) == "0" * 64
    assert build_hash_of(b"<fmiModelDescription/>") is None


@pytest.mark.parametrize(
    ("declaration", "field"),
    [
        (MOTION_LAW, "items"),
        (COMPILED["DcBus"], "sources"),
        (INTERFACES["ServoPlant"][0], "start"),
        (PARAMETERS[0], "default"),
        (BUILDS[0], "kind"),
    ],
    ids=["Enumeration", "CompiledModel", "Variable", "Parameter", "FmuBuild"],
)
def test_the_declarations_are_constants_no_caller_can_change(declaration: object, field: str) -> None:
    """Every build and every FMU instance in a process shares them: a change would reach all."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(declaration, field, None)
