"""Typed errors of servo_energy.

Every error a user can cause carries the offending field and value and prints
as one line, so the CLI can report it verbatim (exit status 2) and an FMU can
log it.  They subclass :class:`ValueError`, as python-control's ``exception.py``
subclasses built-in errors.
"""

from __future__ import annotations

__all__ = [
    "BuildError",
    "FmuError",
    "InputError",
    "PlantRecordError",
    "ProfileError",
    "RecordError",
    "ScenarioError",
]


class InputError(ValueError):
    """A user-supplied value is invalid.

    Parameters
    ----------
    field : str
        Name of the offending field, e.g. ``"T"`` or ``"motor.inertia"``.
    value : object
        The value that was given.
    reason : str
        Why it is refused, e.g. ``"must be > 0 s"``.
    """

    def __init__(self, field: str, value: object, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field} = {value!r}: {reason}")


class RecordError(InputError):
    """A TOML file of ours (plant record, scenario) is malformed; the message names the file."""

    def __init__(self, path: str, field: str, value: object, reason: str) -> None:
        self.path = path
        super().__init__(field, value, reason)
        self.args = (f"{path}: {field} = {value!r}: {reason}",)

    def __str__(self) -> str:
        return str(self.args[0])


class PlantRecordError(RecordError):
    """A plant record (``plants/*.toml``) is malformed."""


class ScenarioError(RecordError):
    """A scenario file (``scenarios/*.toml``) is malformed."""


class ProfileError(InputError):
    """A motion law was asked for something it does not have (e.g. a ramp time)."""


class BuildError(RuntimeError):
    """An FMU cannot be built here (no C compiler, a failed compile); the message says what to do."""


class FmuError(RuntimeError):
    """An FMU refused a call during a co-simulation; the message has what the FMU logged."""
