"""Read and validate plant records (``plants/*.toml``).

The schema is a contract (see ``docs/plant-records.md``); every violation raises
:class:`~servo_energy.errors.PlantRecordError` naming the file, the key and the
value.  All values are SI and load-side.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import PlantRecordError
from .plant import Brake, Friction, Load, Motor, Plant, Transmission
from .toml_file import read_toml

__all__ = ["load_plant", "plant_from_mapping"]

_POSITIVE = "must be > 0"
_NON_NEGATIVE = "must be >= 0"

# table -> key -> (required, rule, unit); rule None means "any finite number"
_SCHEMA: dict[str, dict[str, tuple[bool, str | None, str]]] = {
    "motor": {
        "inertia": (True, _POSITIVE, "kg m^2"),
        "torque_constant": (True, _POSITIVE, "N m/A"),
        "back_emf_constant": (True, _POSITIVE, "V s/rad"),
        "resistance": (True, _POSITIVE, "ohm"),
        "max_speed": (False, _POSITIVE, "rad/s"),
        "max_torque": (False, _POSITIVE, "N m"),
    },
    "transmission": {"ratio": (True, _POSITIVE, "load unit per motor rad")},
    "load": {
        "mass": (False, _POSITIVE, "kg"),
        "inertia": (False, _NON_NEGATIVE, "kg m^2"),
        "incline": (False, None, "rad"),
    },
    "friction": {
        "coulomb": (True, _NON_NEGATIVE, "N or N m"),
        "viscous": (True, _NON_NEGATIVE, "N s/m or N m s/rad"),
    },
    "brake": {"torque": (True, _NON_NEGATIVE, "N m or N")},
}
_TOP_LEVEL = {"name", "source", "motor", "transmission", "load", "friction", "brake"}


def load_plant(path: str | Path) -> Plant:
    """Load a plant record from a TOML file.

    Raises
    ------
    PlantRecordError
        The file is missing, is not TOML, or breaks the schema.
    """
    return plant_from_mapping(read_toml(path, PlantRecordError), str(path))


def plant_from_mapping(data: Mapping[str, Any], where: str = "<plant>") -> Plant:
    """Build a :class:`Plant` from a parsed record, checking every key."""
    for key in data:
        if key not in _TOP_LEVEL:
            raise PlantRecordError(where, key, data[key], "unknown key")
    name = _text(data, "name", where)
    source = _text(data, "source", where)
    tables = {t: _table(data, t, where, required=t != "brake") for t in _SCHEMA}
    kind = tables["transmission"].get("kind")
    if kind not in ("belt", "gear"):
        raise PlantRecordError(where, "transmission.kind", kind, 'must be "belt" or "gear"')
    values = {t: _numbers(tables[t], t, where) for t in _SCHEMA}
    load = values["load"]
    load_key = "mass" if kind == "belt" else "inertia"
    other_key = "inertia" if kind == "belt" else "mass"
    if other_key in load:
        raise PlantRecordError(
            where,
            f"load.{other_key}",
            load[other_key],
            f"not used with a {kind}: give load.{load_key}",
        )
    if load_key not in load:
        raise PlantRecordError(where, f"load.{load_key}", None, f"required for a {kind}")
    if kind == "gear" and "incline" in load:
        raise PlantRecordError(where, "load.incline", load["incline"], "belt only")
    motor = values["motor"]
    return Plant(
        name=name,
        source=source,
        motor=Motor(
            inertia=motor["inertia"],
            torque_constant=motor["torque_constant"],
            back_emf_constant=motor["back_emf_constant"],
            resistance=motor["resistance"],
            max_speed=motor.get("max_speed"),
            max_torque=motor.get("max_torque"),
        ),
        transmission=Transmission(kind=kind, ratio=values["transmission"]["ratio"]),
        load=Load(mass_or_inertia=load[load_key], incline=load.get("incline", 0.0)),
        friction=Friction(**values["friction"]),
        brake=Brake(**values["brake"]),
    )


def _text(data: Mapping[str, Any], key: str, where: str) -> str:
    value = data.get(key)
    if not isinstance(value, str) or not value.strip():
        raise PlantRecordError(where, key, value, "required, a non-empty string")
    return value


def _table(data: Mapping[str, Any], name: str, where: str, *, required: bool) -> Mapping[str, Any]:
    table = data.get(name)
    if table is None and not required:
        return {}
    if not isinstance(table, Mapping):
        raise PlantRecordError(where, f"[{name}]", table, "required table is missing")
    return table


def _numbers(table: Mapping[str, Any], name: str, where: str) -> dict[str, float]:
    schema = _SCHEMA[name]
    out: dict[str, float] = {}
    for key, value in table.items():
        field = f"{name}.{key}"
        if name == "transmission" and key == "kind":
            continue
        if key not in schema:
            raise PlantRecordError(where, field, value, "unknown key")
        _, rule, unit = schema[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise PlantRecordError(where, field, value, f"must be a finite number ({unit})")
        number = float(value)
        if rule == _POSITIVE and number <= 0.0 or rule == _NON_NEGATIVE and number < 0.0:
            raise PlantRecordError(where, field, value, f"{rule} ({unit})")
        out[key] = number
    for key, (required, _, unit) in schema.items():
        if required and key not in out and (name != "brake" or table):
            raise PlantRecordError(where, f"{name}.{key}", None, f"required ({unit})")
    return out
