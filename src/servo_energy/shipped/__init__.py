"""What ships inside the package: plant records, scenarios, the FMU sources, the Rerun blueprint.

The checkout's top-level folders ``plants/``, ``scenarios/``, ``fmu_src/`` and ``viz/`` are
linked here (``src/servo_energy/shipped/<name>``) and copied into the wheel as package data, so a
wheel install carries them and an editable install reads the checkout; either way they are found
through :mod:`importlib.resources`, from any working directory.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["FOLDERS", "folder", "scenario"]

FOLDERS = ("plants", "scenarios", "fmu_src", "viz")


def folder(name: str) -> Path:
    """The shipped folder ``name`` (one of :data:`FOLDERS`) as a path on disk."""
    if name not in FOLDERS:
        raise KeyError(f"no shipped folder {name!r}: one of {', '.join(FOLDERS)}")
    return Path(str(files(__name__) / name))


def scenario(name: str) -> Path | None:
    """The shipped scenario called ``name`` (file stem or file name), or None."""
    path = folder("scenarios") / (name if name.endswith(".toml") else f"{name}.toml")
    return path if path.is_file() else None
