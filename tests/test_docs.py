"""The reference tables in docs/ are the declarations they document: what a user reads is what runs.

``docs/fmu-variables.md`` is the generator's output (``servo_energy.fmi.reference``); its plant
parameters, the record guide's ``[drive]`` and ``[dc_bus]`` table and the FMU guide's choices are
read back and compared with the declarations' own fields, so a change to either side alone fails
here; the figures the text quotes at the defaults are recomputed.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys

import pytest

from conftest import ROOT
from servo_energy.drive.parameters import DEFAULTS, PARAMETERS, Parameter
from servo_energy.fmi.enumerations import ENUMERATIONS, MOTION_LAW, SUPPLY, TIMING, TRANSMISSION_KIND
from servo_energy.fmi.reference import HEADER, markdown, unit_text

DOCS = ROOT / "docs"
ANGLES = {"pi": math.pi, "pi/2": math.pi / 2, "-pi": -math.pi, "-pi/2": -math.pi / 2}
"""The limits the range column writes as multiples of pi, rad."""


def table(document: str, header: str, section: str = "") -> dict[str, list[str]]:
    """The rows of the table in ``document`` (after the heading ``section``, if given) under the
    header row ``header``, keyed by their first cell without its backticks, each the list of its
    other cells."""
    lines = (DOCS / document).read_text(encoding="utf-8").splitlines()
    lines = lines[lines.index(section) :] if section else lines
    assert header in lines, f"{document}: no table under {header} after {section!r}"
    rows: dict[str, list[str]] = {}
    for line in lines[lines.index(header) + 2 :]:
        if not line.startswith("|"):
            break
        first, *cells = (cell.strip() for cell in line.strip("|").split("|"))
        assert first not in rows, f"{document}: {first} twice"
        rows[first.replace("`", "")] = cells
    return rows


def documented_range(text: str) -> tuple[float | None, bool, float | None]:
    """``> 0``, ``>= min``, ``<= max``, joined by ", ": (minimum, whether it is refused, maximum)."""
    minimum, exclusive, maximum = None, False, None
    for limit in text.split(", "):
        sign, value = limit.split(" ")
        number = ANGLES.get(value) or float(value)
        if sign == "<=":
            maximum = number
        else:
            minimum, exclusive = number, sign == ">"
    return minimum, exclusive, maximum


def assert_documents(default: str, unit: str, bounds: str, meaning: str, parameter: Parameter) -> None:
    """The row's default, unit, range and meaning are ``parameter``'s, read from its own fields."""
    minimum = parameter.minimum if parameter.bound == "any" else 0.0
    assert float(default) == parameter.default, parameter.name
    assert unit == unit_text(parameter.unit), parameter.name
    expected = (minimum, parameter.bound == "positive", parameter.maximum)
    assert documented_range(bounds) == expected, parameter.name
    assert meaning == parameter.description, parameter.name


def test_the_fmu_reference_is_the_one_the_declarations_give() -> None:
    assert (DOCS / "fmu-variables.md").read_text(encoding="utf-8") == markdown()


@pytest.mark.parametrize("model", ["TrajectoryPlanner", "ServoPlant", "AxisSchedule"])
def test_the_fmu_reference_tables_every_plant_parameter_as_declared(model: str) -> None:
    rows = table("fmu-variables.md", HEADER, section=f"## {model}")
    reals = {name: cells for name, cells in rows.items() if cells[:2] == ["parameter", "Real"]}
    plant = [name for name in reals if name in DEFAULTS]
    assert plant == [parameter.name for parameter in PARAMETERS]
    for parameter in PARAMETERS:
        _, _, default, unit, bounds, meaning = reals[parameter.name]
        assert_documents(default, unit, bounds, meaning, parameter)


def test_the_record_guide_tables_the_drive_and_bus_keys_a_record_may_set() -> None:
    rows = table("plant-records.md", "| key | default | unit | range | meaning |")
    settable = {p.name: p for p in PARAMETERS if p.name.startswith(("drive.", "dc_bus."))}
    assert set(rows) == set(settable) - {"dc_bus.external"}  # the FMU's switch, not a record key
    for name, cells in rows.items():
        assert_documents(*cells, settable[name])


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


def test_the_command_the_reference_names_writes_it_and_an_import_writes_nothing() -> None:
    def output(*args: str) -> str:
        return subprocess.run([sys.executable, *args], capture_output=True, text=True, check=True).stdout

    reference = (DOCS / "fmu-variables.md").read_text(encoding="utf-8")
    assert output("-m", "servo_energy.fmi.reference") == reference
    assert output("-c", "import servo_energy.fmi.reference") == ""
