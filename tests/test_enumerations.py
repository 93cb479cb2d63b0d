"""The FMUs' enumerations (``fmi/enumerations.py``) and unit table (``fmi/units.py``), in process.

An enumeration's item ``k`` (from 0) is carried as the Integer ``k + 1``, both ways, and every
value outside 1..n is refused with a message naming the variable, the value and the legal ones.
A unit resolves to itself, or for a load-coordinate placeholder to the kind's SI unit.
"""

from __future__ import annotations

import pytest

from servo_energy.drive.parameters import COORDINATE_UNITS
from servo_energy.errors import InputError
from servo_energy.fmi.enumerations import (
    ENUMERATIONS,
    MOTION_LAW,
    SUPPLY,
    TIMING,
    TRANSMISSION_KIND,
    Enumeration,
)
from servo_energy.fmi.units import BASE_UNITS, resolve
from servo_energy.names import LINEAR_KINDS, PROFILES, TIMINGS, TRANSMISSION_KINDS, coordinate


def test_the_enumerations_carry_the_names_users_choose_between() -> None:
    assert ENUMERATIONS == (TRANSMISSION_KIND, MOTION_LAW, TIMING, SUPPLY)
    assert TRANSMISSION_KIND.items == TRANSMISSION_KINDS == ("belt", "gear", "screw", "rack")
    assert MOTION_LAW.items == PROFILES
    assert TIMING.items == TIMINGS == ("given", "T", "t1", "both")
    assert SUPPLY.items == ("rectifier", "regenerative")
    assert len({e.name for e in ENUMERATIONS}) == len(ENUMERATIONS)
    assert TRANSMISSION_KIND.legend() == "1 belt, 2 gear, 3 screw, 4 rack"


@pytest.mark.parametrize("enumeration", ENUMERATIONS, ids=lambda e: e.name)
def test_item_k_is_the_integer_k_plus_one_both_ways(enumeration: Enumeration) -> None:
    for k, item in enumerate(enumeration.items):
        assert enumeration.value(item) == k + 1
        assert enumeration.item("x", k + 1) == item
    assert enumeration.legend().split(", ")[-1] == f"{len(enumeration.items)} {enumeration.items[-1]}"


def test_an_unknown_item_is_refused_with_the_choices() -> None:
    with pytest.raises(InputError) as refused:
        MOTION_LAW.value("sinusoidal")
    assert str(refused.value) == (
        "MotionLaw = 'sinusoidal': must be one of trapezoidal, cycloidal, poly345, poly4567, optimal"
    )


@pytest.mark.parametrize("value", [0, 5, -1, 2.0, "2"])
def test_a_value_outside_its_items_is_refused_naming_the_variable(value: object) -> None:
    with pytest.raises(InputError) as refused:
        TRANSMISSION_KIND.item("transmission.kind", value)  # type: ignore[arg-type]
    assert str(refused.value) == (
        f"transmission.kind = {value!r}: must be one of 1 (belt), 2 (gear), 3 (screw), 4 (rack)"
    )


def test_the_last_item_is_reached_and_one_past_it_refused() -> None:
    assert SUPPLY.item("dc_bus.supply", 2) == "regenerative"
    with pytest.raises(InputError, match=r"dc_bus.supply = 3: must be one of 1 \(rectifier\), 2 "):
        SUPPLY.item("dc_bus.supply", 3)


def test_a_load_coordinate_takes_its_kinds_units() -> None:
    assert [coordinate(kind) for kind in TRANSMISSION_KINDS] == ["belt", "gear", "belt", "belt"]
    assert set(LINEAR_KINDS) == set(TRANSMISSION_KINDS) - {"gear"}
    for kind in TRANSMISSION_KINDS:
        for placeholder, unit in COORDINATE_UNITS[coordinate(kind)].items():
            assert resolve(placeholder, kind) == unit
            assert unit in BASE_UNITS


def test_a_unit_resolves_to_itself_and_an_unknown_one_is_refused() -> None:
    for unit in BASE_UNITS:
        assert [resolve(unit, kind) for kind in (None, *TRANSMISSION_KINDS)] == [unit] * 5
    assert (resolve("force", "gear"), resolve("force", "rack"), resolve("ratio", "screw")) == (
        "N.m",
        "N",
        "m/rad",
    )
    with pytest.raises(KeyError, match="unit 'furlong' has no definition"):
        resolve("furlong", "belt")
    with pytest.raises(KeyError, match="unit 'q' has no definition"):
        resolve("q", None)  # a placeholder needs a kind
