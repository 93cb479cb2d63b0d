"""Build the FMUs, and rebuild any whose recorded content hash is stale.

- **ServoPlant** and **DcBus**, compiled C (:mod:`.c_plant`): they need nothing at run time.
- **TrajectoryPlanner**, **AxisSchedule** (a machine axis's moves) and **EnergyMeter**, pythonfmu
  slaves from ``fmu_src/``:
  they carry servo_energy in their resources and need a Python 3 host with numpy
  (the meter: Python only).  pythonfmu 0.7 writes no InitialUnknowns, units or
  enumerations; :func:`~.model_description.complete` adds them.

The planners and the plant declare load-coordinate units, so each is built twice:
``belt/`` (q in m, forces in N) and ``gear/`` (q in rad, torques in N m); each
refuses the other kind.  Every FMU records the build hash (its sources and the
package, with the version) in its modelDescription; :func:`ensure_fmus` rebuilds
the FMUs whose hash differs from the installed package's.
"""

from __future__ import annotations

import hashlib
import tempfile
import zipfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from xml.etree import ElementTree

from .. import __version__
from ..atomic import write_zip
from ..names import coordinate
from ..shipped import folder
from .c_plant import COMPILED, build_compiled
from .interfaces import build_interface
from .model_description import BuildInfo, build_hash_of, complete
from .slave import COORDINATE_FILE

__all__ = ["BUILDS", "FmuBuild", "build_fmus", "build_hash", "default_source", "ensure_fmus", "fmu_paths"]

PACKAGE = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class FmuBuild:
    """One FMU to build: its model, its pythonfmu script (None: the compiled plant), its load coordinate."""

    model: str
    script: str | None
    kind: str | None

    def path(self, out: Path) -> Path:
        """Where the built FMU lands under ``out``."""
        return (out / self.kind if self.kind else out) / f"{self.model}.fmu"


BUILDS: tuple[FmuBuild, ...] = (
    FmuBuild("TrajectoryPlanner", "servo_trajectory_planner.py", "belt"),
    FmuBuild("ServoPlant", None, "belt"),
    FmuBuild("AxisSchedule", "servo_axis_schedule.py", "belt"),
    FmuBuild("TrajectoryPlanner", "servo_trajectory_planner.py", "gear"),
    FmuBuild("ServoPlant", None, "gear"),
    FmuBuild("AxisSchedule", "servo_axis_schedule.py", "gear"),
    FmuBuild("EnergyMeter", "servo_energy_meter.py", None),
    FmuBuild("DcBus", None, None),
)


def default_source() -> Path:
    """The FMU sources shipped with the package (``fmu_src/`` of the checkout)."""
    return folder("fmu_src")


def fmu_paths(out: Path, kind: str) -> dict[str, Path]:
    """The planner, plant and meter FMUs for a plant of transmission ``kind`` (built per coordinate)."""
    return {b.model: b.path(out) for b in BUILDS if b.kind in (coordinate(kind), None)}


@cache
def build_hash(source: Path) -> str:
    """SHA-256 of the FMU sources under ``source``, the package's Python files and its version."""
    digest = hashlib.sha256(__version__.encode())
    files = [(f"fmu_src/{p.relative_to(source)}", p) for p in source.rglob("*") if p.is_file()]
    package = [p for p in PACKAGE.rglob("*.py") if "shipped" not in p.relative_to(PACKAGE).parts]
    files += [(f"servo_energy/{p.relative_to(PACKAGE)}", p) for p in package]
    for name, path in sorted(files):
        if "__pycache__" in path.parts:
            continue
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def build_fmus(out: Path, source: Path | None = None, jobs: tuple[FmuBuild, ...] = BUILDS) -> list[Path]:
    """Build ``jobs`` (default: every FMU) into ``out`` and return their paths."""
    source = source or default_source()
    info = BuildInfo(build_hash(source))
    built = []
    for job in jobs:
        target = job.path(out)
        target.parent.mkdir(parents=True, exist_ok=True)
        if job.script is None:
            build_compiled(target, COMPILED[job.model], job.kind, source / "servo_plant", info)
        else:
            _build_python(job, source, target, info)
        built.append(target)
    return built


def ensure_fmus(out: Path, source: Path | None = None) -> list[Path]:
    """Build the FMUs under ``out`` that are missing or stale; return the paths rebuilt."""
    source = source or default_source()
    wanted = build_hash(source)
    stale = tuple(job for job in BUILDS if _recorded_hash(job.path(out)) != wanted)
    return build_fmus(out, source, stale) if stale else []


def _recorded_hash(fmu: Path) -> str | None:
    try:
        with zipfile.ZipFile(fmu) as archive:
            return build_hash_of(archive.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ElementTree.ParseError):
        return None


def _build_python(job: FmuBuild, source: Path, target: Path, info: BuildInfo) -> None:
    """Build a pythonfmu slave and complete its modelDescription."""
    from pythonfmu.builder import FmuBuilder  # build-time dependency only

    assert job.script is not None
    with tempfile.TemporaryDirectory(prefix="servo_energy_fmu_") as scratch:
        extra = [PACKAGE]
        if job.kind:
            marker = Path(scratch) / COORDINATE_FILE
            marker.write_text(job.kind + "\n")
            extra.append(marker)
        produced = FmuBuilder.build_FMU(
            source / job.script, dest=scratch, project_files=extra, canGetAndSetFMUstate=True
        )
        with zipfile.ZipFile(produced) as archive:
            entries = {name: archive.read(name) for name in archive.namelist() if "__pycache__" not in name}
        root = ElementTree.fromstring(entries["modelDescription.xml"])
        entries["modelDescription.xml"] = complete(root, build_interface(job.model, job.kind), job.kind, info)
    write_zip(target, entries)
