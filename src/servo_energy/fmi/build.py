"""Build the three FMUs with pythonfmu and complete their modelDescription.

pythonfmu 0.7 writes no ``ModelStructure/InitialUnknowns`` (so ``fmpy validate``
fails) and no units.  After building, the modelDescription gets: UnitDefinitions
with SI base units, a ``unit`` on every physical Real, min/max where meaningful,
InitialUnknowns for every output, and a default experiment at the rigs' 1 ms.

The planner and the plant declare load-coordinate units, so each is built twice:
``belt/`` (q in m, forces in N) and ``gear/`` (q in rad, torques in N m); the
FMU refuses the other kind.  Each FMU carries servo_energy in its resources and
needs a Python host with numpy only.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree

from .interfaces import INTERFACES, Variable
from .slave import COORDINATE_FILE
from .units import BASE_UNITS, resolve

__all__ = ["BUILDS", "FmuBuild", "build_fmus", "default_source", "fmu_paths"]

PACKAGE = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class FmuBuild:
    """One FMU to build: its model name, script, and load coordinate (None: no load units)."""

    model: str
    script: str
    kind: str | None

    def path(self, out: Path) -> Path:
        """Where the built FMU lands under ``out``."""
        return (out / self.kind if self.kind else out) / f"{self.model}.fmu"


BUILDS: tuple[FmuBuild, ...] = (
    FmuBuild("TrajectoryPlanner", "servo_trajectory_planner.py", "belt"),
    FmuBuild("ServoPlant", "servo_plant.py", "belt"),
    FmuBuild("TrajectoryPlanner", "servo_trajectory_planner.py", "gear"),
    FmuBuild("ServoPlant", "servo_plant.py", "gear"),
    FmuBuild("EnergyMeter", "servo_energy_meter.py", None),
)


def default_source() -> Path:
    """``fmu_src/`` of the source tree this package is installed from."""
    return PACKAGE.parents[1] / "fmu_src"


def fmu_paths(out: Path, kind: str) -> dict[str, Path]:
    """The planner, plant and meter FMUs for a plant of transmission ``kind``."""
    return {b.model: b.path(out) for b in BUILDS if b.kind in (kind, None)}


def build_fmus(out: Path, source: Path | None = None) -> list[Path]:
    """Build every FMU into ``out`` and return their paths."""
    from pythonfmu.builder import FmuBuilder  # build-time dependency only

    source = source or default_source()
    built = []
    for job in BUILDS:
        target = job.path(out)
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="servo_energy_fmu_") as scratch:
            extra = [PACKAGE]
            if job.kind:
                marker = Path(scratch) / COORDINATE_FILE
                marker.write_text(job.kind + "\n")
                extra.append(marker)
            produced = FmuBuilder.build_FMU(
                source / job.script, dest=scratch, project_files=extra, canGetAndSetFMUstate=True
            )
            shutil.move(str(produced), target)
        complete_model_description(target, INTERFACES[job.model], job.kind)
        built.append(target)
    return built


def complete_model_description(fmu: Path, variables: tuple[Variable, ...], kind: str | None) -> None:
    """Add units, bounds, InitialUnknowns and a default experiment to ``fmu``'s modelDescription."""
    with zipfile.ZipFile(fmu) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    root = ElementTree.fromstring(entries["modelDescription.xml"])
    specs = {v.name: v for v in variables}
    used: set[str] = set()
    outputs: list[int] = []
    for index, element in enumerate(root.iter("ScalarVariable"), start=1):
        spec = specs[element.get("name", "")]
        value = element[0]
        if spec.unit is not None:
            unit = resolve(spec.unit, kind)
            value.set("unit", unit)
            used.add(unit)
        if spec.minimum is not None:
            value.set("min", _number(spec.minimum))
        if spec.maximum is not None:
            value.set("max", _number(spec.maximum))
        if spec.causality == "output":
            outputs.append(index)
    # schema order: CoSimulation, UnitDefinitions, ..., LogCategories, DefaultExperiment, ModelVariables
    root.insert(_position(root, "CoSimulation") + 1, _unit_definitions(sorted(used)))
    experiment = ElementTree.Element("DefaultExperiment", startTime="0", stepSize="0.001")
    root.insert(_position(root, "ModelVariables"), experiment)
    structure = root.find("ModelStructure")
    assert structure is not None
    unknowns = ElementTree.SubElement(structure, "InitialUnknowns")
    for index in outputs:
        ElementTree.SubElement(unknowns, "Unknown", index=str(index))
    text = minidom.parseString(ElementTree.tostring(root, encoding="UTF-8")).toprettyxml(
        indent="  ", encoding="UTF-8"
    )
    entries["modelDescription.xml"] = b"\n".join(line for line in text.splitlines() if line.strip())
    scratch = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(scratch, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    scratch.replace(fmu)


def _position(root: ElementTree.Element, tag: str) -> int:
    return [child.tag for child in root].index(tag)


def _unit_definitions(units: list[str]) -> ElementTree.Element:
    definitions = ElementTree.Element("UnitDefinitions")
    for name in units:
        unit = ElementTree.SubElement(definitions, "Unit", name=name)
        ElementTree.SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()})
    return definitions


def _number(value: float) -> str:
    return repr(float(value)) if not float(value).is_integer() else str(int(value))
