"""The reference tables in docs/ are the declarations they document: what a user reads is what runs.

A row's default, unit, range and meaning are compared with the declaration, so a change to
either side alone fails here; the figures the text quotes at the defaults are recomputed.
"""

from __future__ import annotations

import math
import re

import pytest

from conftest import ROOT
from servo_energy.drive.parameters import COORDINATE_UNITS, DEFAULTS, PARAMETERS, Parameter
from servo_energy.fmi.enumerations import ENUMERATIONS, MOTION_LAW, SUPPLY, TIMING, TRANSMISSION_KIND

DOCS = ROOT / "docs"
ANGLES = {"pi": math.pi, "pi/2": math.pi / 2, "-pi": -math.pi, "-pi/2": -math.pi / 2}
"""The limits the range column writes as multiples of pi, rad."""


def table(document: str, header: str) -> dict[str, list[str]]:
    """The rows of the table in ``document`` under the header row ``header``, keyed by their first
    cell without its backticks, each the list of its other cells."""
    lines = (DOCS / document).read_text(encoding="utf-8").splitlines()
    assert lines.count(header) == 1, f"{document}: {lines.count(header)} tables under {header}"
    rows: dict[str, list[str]] = {}
    for line in lines[lines.index(header) + 2 :]:
        if not line.startswith("|"):
            break
        first, *cells = (cell.strip() for cell in line.strip("|").split("|"))
        assert first not in rows, f"{document}: {first} twice"
        rows[first.replace("`", "")] = cells
    return rows


def documented_unit(unit: str) -> str:
    """A load-side placeholder unit as the docs write it, the belt build's then the gear build's."""
    belt, gear = COORDINATE_UNITS["belt"], COORDINATE_UNITS["gear"]
    return f"{belt[unit]} or {gear[unit]}" if unit in belt else unit


def documented_range(text: str) -> tuple[str, float | None, float | None]:
    """``> 0``, ``>= 0``, either with ``, <= max``, or ``in [min, max]``: (bound, minimum, maximum)."""
    interval = re.fullmatch(r"in \[(\S+), (\S+)\]", text)
    if interval:
        return "any", ANGLES[interval[1]], ANGLES[interval[2]]
    bound, _, maximum = text.partition(", <= ")
    return {"> 0": "positive", ">= 0": "non_negative"}[bound], None, float(maximum) if maximum else None


def assert_documents(cells: list[str], parameter: Parameter) -> None:
    default, unit, bounds, meaning = cells
    assert float(default) == parameter.default, parameter.name
    assert unit == documented_unit(parameter.unit), parameter.name
    assert documented_range(bounds) == (parameter.bound, parameter.minimum, parameter.maximum), parameter.name
    assert meaning == parameter.description, parameter.name


def test_the_fmu_guide_tables_every_plant_parameter_in_its_declared_order() -> None:
    rows = table("fmus.md", "| variable | default | unit | range | meaning |")
    assert list(rows) == [parameter.name for parameter in PARAMETERS]
    for parameter in PARAMETERS:
        assert_documents(rows[parameter.name], parameter)


def test_the_record_guide_tables_the_drive_and_bus_keys_a_record_may_set() -> None:
    rows = table("plant-records.md", "| key | default | unit | range | meaning |")
    settable = {p.name: p for p in PARAMETERS if p.name.startswith(("drive.", "dc_bus."))}
    assert set(rows) == set(settable) - {"dc_bus.external"}  # the FMU's switch, not a record key
    for name, cells in rows.items():
        assert_documents(cells, settable[name])


def test_the_energy_the_record_guide_says_the_capacitor_stores_at_the_defaults() -> None:
    text = (DOCS / "plant-records.md").read_text(encoding="utf-8")
    quoted = re.search(r"C \(chopper_on\^2 - supply_voltage\^2\) / 2` of regenerated energy \((\S+) J", text)
    assert quoted is not None
    stored = (
        0.5
        * DEFAULTS["dc_bus.capacitance"]
        * (DEFAULTS["dc_bus.chopper_on"] ** 2 - DEFAULTS["dc_bus.supply_voltage"] ** 2)
    )
    assert float(quoted[1]) == pytest.approx(stored, abs=0.05)


def test_the_fmu_guide_tables_every_choice_with_its_numbers() -> None:
    rows = table("fmus.md", "| variable | type | values |")
    variables = {
        "transmission.kind": TRANSMISSION_KIND,
        "profile": MOTION_LAW,
        "timing": TIMING,
        "dc_bus.supply (DcBus)": SUPPLY,
    }
    assert set(variables.values()) == set(ENUMERATIONS)
    assert rows == {name: [f"`{kind.name}`", kind.legend()] for name, kind in variables.items()}
