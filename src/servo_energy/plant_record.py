"""Read and validate plant records (``plants/*.toml``).

The schema is a contract (see ``docs/plant-records.md``); every violation raises
:class:`~servo_energy.errors.PlantRecordError` naming the file, the key and the
value.  All values are SI and load-side.  A record may give its motor as the
DC equivalent (``torque_constant``, ``back_emf_constant``, ``resistance``) or as a
three-phase datasheet prints it (:func:`datasheet_motor`), and may carry its
drive's and DC bus's parameters in ``[drive]`` and ``[dc_bus]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import InputError, PlantRecordError
from .names import LINEAR_KINDS, TRANSMISSION_KINDS
from .plant import Brake, Friction, Load, Motor, Plant, Transmission
from .toml_file import checked, read_toml

__all__ = ["DATASHEET_KEYS", "datasheet_motor", "load_plant", "plant_from_mapping"]

_POSITIVE = "must be > 0"
_NON_NEGATIVE = "must be >= 0"
_EFFICIENCY = "must be in (0, 1]"
_INCLINE = "must be in [-pi/2, pi/2]"
_ANGLE = "must be in [-pi, pi]"

# table -> key -> (required, rule, unit); rule None means "any finite number"
_SCHEMA: dict[str, dict[str, tuple[bool, str | None, str]]] = {
    "motor": {
        "inertia": (True, _POSITIVE, "kg m^2"),
        "torque_constant": (False, _POSITIVE, "N m/A"),
        "back_emf_constant": (False, _POSITIVE, "V s/rad"),
        "resistance": (False, _POSITIVE, "ohm"),
        "inductance": (False, _POSITIVE, "H"),
        "torque_constant_rms": (False, _POSITIVE, "N m/A_rms"),
        "back_emf_line_krpm": (False, _POSITIVE, "V_rms per 1000 rpm, line to line"),
        "resistance_line": (False, _POSITIVE, "ohm, line to line"),
        "inductance_line": (False, _POSITIVE, "H, line to line"),
        "max_speed": (False, _POSITIVE, "rad/s"),
        "max_torque": (False, _POSITIVE, "N m"),
        "rated_torque": (False, _POSITIVE, "N m"),
    },
    "transmission": {
        "ratio": (False, _POSITIVE, "load unit per motor rad"),
        "lead": (False, _POSITIVE, "m per revolution"),
        "radius": (False, _POSITIVE, "m"),
        "efficiency": (False, _EFFICIENCY, "1"),
        "inertia": (False, _NON_NEGATIVE, "kg m^2, motor side"),
    },
    "load": {
        "mass": (False, _POSITIVE, "kg"),
        "inertia": (False, _NON_NEGATIVE, "kg m^2"),
        "incline": (False, _INCLINE, "rad"),
        "unbalance": (False, _NON_NEGATIVE, "kg m"),
        "unbalance_angle": (False, _ANGLE, "rad"),
    },
    "friction": {
        "coulomb": (True, _NON_NEGATIVE, "N or N m"),
        "viscous": (True, _NON_NEGATIVE, "N s/m or N m s/rad"),
    },
    "brake": {"torque": (True, _NON_NEGATIVE, "N m or N")},
}
_DRIVE_TABLES = ("drive", "dc_bus")
_TOP_LEVEL = {"name", "source", *_SCHEMA, *_DRIVE_TABLES}

DC_EQUIVALENT_KEYS = ("torque_constant", "back_emf_constant", "resistance")
DATASHEET_KEYS = ("torque_constant_rms", "back_emf_line_krpm", "resistance_line")
"""A datasheet motor's keys (``inductance_line`` optional), in place of :data:`DC_EQUIVALENT_KEYS`."""

# the key each transmission kind takes in place of the others, and what it becomes
_RATIO_KEYS = {"belt": "ratio", "gear": "ratio", "screw": "lead", "rack": "radius"}
_LIMITS = {_INCLINE: math.pi / 2, _ANGLE: math.pi}


def datasheet_motor(values: Mapping[str, float]) -> dict[str, float]:
    """The DC equivalent of a three-phase PM servo motor's datasheet, with ``i`` the phase current (A_rms).

    ``K_t = k_T`` (N m/A_rms);  ``K_e = sqrt(3) k_E / (1000 * 2 pi / 60)`` (V s/rad) from the
    line-to-line back-emf ``k_E`` in V_rms per 1000 rpm, since the electromagnetic power is
    ``3 E_phase I = sqrt(3) E_line I``;  ``R = 1.5 R_line`` and ``L = 1.5 L_line``, since the copper
    loss is ``3 R_phase I^2`` with ``R_phase = R_line / 2`` (star).  An ideal motor then has
    ``K_t = K_e``; a real one ``K_t`` a few % below (its iron and friction losses).
    """
    krpm = 1000.0 * 2.0 * math.pi / 60.0  # rad/s per 1000 rpm
    out = {
        "torque_constant": values["torque_constant_rms"],
        "back_emf_constant": math.sqrt(3.0) * values["back_emf_line_krpm"] / krpm,
        "resistance": 1.5 * values["resistance_line"],
    }
    if "inductance_line" in values:
        out["inductance"] = 1.5 * values["inductance_line"]
    return out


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
    tables = {
        t: _table(data, t, where, required=t not in ("brake", *_DRIVE_TABLES))
        for t in _TOP_LEVEL - {"name", "source"}
    }
    kind = tables["transmission"].get("kind")
    if kind not in TRANSMISSION_KINDS:
        choices = ", ".join(f'"{k}"' for k in TRANSMISSION_KINDS)
        raise PlantRecordError(where, "transmission.kind", kind, f"must be one of {choices}")
    values = {t: _numbers(tables[t], t, where) for t in _SCHEMA}
    plant = Plant(
        name=name,
        source=source,
        motor=_motor(values["motor"], where),
        transmission=_transmission(kind, values["transmission"], where),
        load=_load(kind, values["load"], where),
        friction=Friction(**values["friction"]),
        brake=Brake(**values["brake"]),
        drive=_drive(tables, where),
    )
    _check_composes(plant, where)
    return plant


def _motor(motor: dict[str, float], where: str) -> Motor:
    given = [k for k in DATASHEET_KEYS + ("inductance_line",) if k in motor]
    if given:
        mixed = [k for k in DC_EQUIVALENT_KEYS + ("inductance",) if k in motor]
        if mixed:
            raise PlantRecordError(
                where,
                f"motor.{mixed[0]}",
                motor[mixed[0]],
                f"give the datasheet form ({', '.join(DATASHEET_KEYS)}) or the DC equivalent, not both",
            )
        for key in DATASHEET_KEYS:
            if key not in motor:
                raise PlantRecordError(
                    where, f"motor.{key}", None, f"required with motor.{given[0]} (datasheet form)"
                )
        motor = {**motor, **datasheet_motor(motor)}
    for key in DC_EQUIVALENT_KEYS:
        if key not in motor:
            unit = _SCHEMA["motor"][key][2]
            raise PlantRecordError(where, f"motor.{key}", None, f"required ({unit}), or the datasheet form")
    return Motor(
        inertia=motor["inertia"],
        torque_constant=motor["torque_constant"],
        back_emf_constant=motor["back_emf_constant"],
        resistance=motor["resistance"],
        max_speed=motor.get("max_speed"),
        max_torque=motor.get("max_torque"),
        rated_torque=motor.get("rated_torque"),
        inductance=motor.get("inductance"),
    )


def _transmission(kind: str, table: dict[str, float], where: str) -> Transmission:
    wanted = _RATIO_KEYS[kind]
    for key in set(_RATIO_KEYS.values()) - {wanted}:
        if key in table:
            raise PlantRecordError(
                where,
                f"transmission.{key}",
                table[key],
                f"not used with a {kind}: give transmission.{wanted}",
            )
    if wanted not in table:
        unit = _SCHEMA["transmission"][wanted][2]
        raise PlantRecordError(where, f"transmission.{wanted}", None, f"required for a {kind} ({unit})")
    given = table[wanted]
    ratio = given / (2.0 * math.pi) if kind == "screw" else given
    return Transmission(
        kind=kind,  # type: ignore[arg-type]
        ratio=ratio,
        efficiency=table.get("efficiency", 1.0),
        inertia=table.get("inertia", 0.0),
    )


def _load(kind: str, load: dict[str, float], where: str) -> Load:
    linear = kind in LINEAR_KINDS
    load_key, other_key = ("mass", "inertia") if linear else ("inertia", "mass")
    if other_key in load:
        raise PlantRecordError(
            where, f"load.{other_key}", load[other_key], f"not used with a {kind}: give load.{load_key}"
        )
    if load_key not in load:
        raise PlantRecordError(where, f"load.{load_key}", None, f"required for a {kind}")
    # an incline on a gear, an unbalance on a linear axis: refused by the drivetrain (_check_composes)
    return Load(
        mass_or_inertia=load[load_key],
        incline=load.get("incline", 0.0),
        unbalance=load.get("unbalance", 0.0),
        unbalance_angle=load.get("unbalance_angle", 0.0),
    )


def _drive(tables: Mapping[str, Mapping[str, Any]], where: str) -> tuple[tuple[str, float], ...]:
    """``[drive]`` and ``[dc_bus]``: ServoPlant parameters, each checked by its own rule."""
    from .drive.parameters import PARAMETERS

    known = {p.name: p for p in PARAMETERS}
    out = []
    for table in _DRIVE_TABLES:
        for key, value in tables[table].items():
            field = f"{table}.{key}"
            if field == "dc_bus.external":
                raise PlantRecordError(
                    where, field, value, "set by a machine's co-simulation, not in a record"
                )
            parameter = known.get(field)
            if parameter is None:
                legal = ", ".join(n.split(".", 1)[1] for n in known if n.startswith(table + "."))
                raise PlantRecordError(where, field, value, f"unknown key; [{table}] takes {legal}")
            number = checked(
                value, field, where, PlantRecordError, unit=parameter.unit, refusal=parameter.refusal
            )
            out.append((field, number))
    return tuple(out)


def _check_composes(plant: Plant, where: str) -> None:
    """The rules that involve several keys (e.g. the bus's thresholds): compose the co-simulated plant."""
    from .drive.drivetrain import Drivetrain, DrivetrainParameters
    from .drive.parameters import record_values

    try:
        Drivetrain(DrivetrainParameters(plant.transmission.kind, record_values(plant)))
    except InputError as error:
        raise PlantRecordError(where, error.field, error.value, error.reason) from None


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
        number = checked(value, field, where, PlantRecordError, unit=unit)
        if (
            rule == _POSITIVE
            and number <= 0.0
            or rule == _NON_NEGATIVE
            and number < 0.0
            or rule == _EFFICIENCY
            and not 0.0 < number <= 1.0
            or rule in _LIMITS
            and abs(number) > _LIMITS[rule]
        ):
            raise PlantRecordError(where, field, value, f"{rule} ({unit})")
        out[key] = number
    for key, (required, _, unit) in schema.items():
        if required and key not in out and (name != "brake" or table):
            raise PlantRecordError(where, f"{name}.{key}", None, f"required ({unit})")
    return out
