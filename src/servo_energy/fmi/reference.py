"""Every FMU's variables as a Markdown reference (``docs/fmu-variables.md``), from their declaration.

``python -m servo_energy.fmi.reference > docs/fmu-variables.md`` writes it, and a test holds the
file to it: a change to an FMU's interface (a name, a start value, a unit, a bound) shows in
review as a change to the reference a user reads.
"""

from __future__ import annotations

import math

from ..drive.parameters import COORDINATE_UNITS
from .interfaces import INTERFACES, Variable

__all__ = ["HEADER", "markdown", "range_text", "unit_text"]

_ANGLES = {math.pi: "pi", math.pi / 2: "pi/2", -math.pi: "-pi", -math.pi / 2: "-pi/2"}

HEADER = "| variable | causality | type | start | unit | range | description |"


def _number(value: float) -> str:
    """``value`` as the reference writes it: a multiple of pi by name (rad), else to 10 digits."""
    return _ANGLES.get(value, f"{value:.10g}")


def unit_text(unit: str | None) -> str:
    """A unit as the reference writes it: a load-coordinate placeholder as "belt unit or gear unit"."""
    belt, gear = COORDINATE_UNITS["belt"], COORDINATE_UNITS["gear"]
    if unit is None:
        return ""
    return f"{belt[unit]} or {gear[unit]}" if unit in belt else unit


def range_text(variable: Variable) -> str:
    """The values ``variable`` takes: an enumeration's items, else ``> 0`` or ``>= min`` and ``<= max``."""
    if variable.enumeration is not None:
        return variable.enumeration.legend()
    limits = []
    if variable.minimum is not None:
        sign = ">" if variable.exclusive_minimum else ">="
        limits.append(f"{sign} {_number(variable.minimum)}")
    if variable.maximum is not None:
        limits.append(f"<= {_number(variable.maximum)}")
    return ", ".join(limits)


def _start_text(variable: Variable) -> str:
    """A start value, a choice's with its item: ``1 (belt)``; none for an output (calculated)."""
    if variable.start is None:
        return ""
    if variable.enumeration is not None:
        return f"{variable.start} ({variable.enumeration.item(variable.name, int(variable.start))})"
    return _number(variable.start)


def _row(variable: Variable) -> str:
    kind = variable.enumeration.name if variable.enumeration is not None else variable.kind
    cells = (
        f"`{variable.name}`",
        variable.causality,
        kind,
        _start_text(variable),
        unit_text(variable.unit),
        range_text(variable),
        variable.description,
    )
    return "| " + " | ".join(cells) + " |"


def markdown() -> str:
    """The reference: one table per FMU, its variables in declaration (value-reference) order."""
    lines = [
        "# The FMUs' variables",
        "",
        "Generated from `servo_energy.fmi.interfaces` by `python -m servo_energy.fmi.reference`: do",
        "not edit. Units are SI; a load-side unit is the `belt/` build's, then the `gear/` build's. A",
        "choice is an Integer of the type named (its values in the range column); `transmission.kind`",
        "starts at each build's own kind. A range `> 0` refuses the 0 that FMI's inclusive `min` allows.",
    ]
    for model, variables in INTERFACES.items():
        lines += ["", f"## {model}", "", HEADER, "|---|---|---|---:|---|---|---|"]
        lines += [_row(variable) for variable in variables]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
