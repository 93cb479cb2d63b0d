"""Machine records (``plants/*.toml`` with ``[[axis]]`` tables): several axes on one DC bus.

Schema (SI units; see ``docs/machines.md``)::

    name = "..."                          # required
    source = "..."                        # required: where the numbers come from
    [[axis]]                              # 1 to MAX_AXES of them, in the bus's port order
    name = "x"                            # required, an identifier, unique
    plant = "cartesian_axis.toml"         # a plant record, relative to this file, or an inline table
    inverter_efficiency = 0.97            # eta_inv in (0, 1], both directions; default: the plant's
    [dc_bus]                              # required: the bus all axes share
    supply = "rectifier"                  # "rectifier" (diode: draws only) or "regenerative"
    supply_voltage = 540.0                # V_s, V
    capacitance = 4.0e-3                  # C, F
    supply_resistance = 0.5               # R_s, ohm (co-simulation only)
    chopper_on = 700.0                    # V_on, V: the PWM chopper holds the bus at or below it
    chopper_resistance = 27.0             # R_ch, ohm
    supply_efficiency = 0.96              # regenerative supply only: eta_s in (0, 1], both directions

An axis's own ``[dc_bus]`` is replaced by the machine's; its ``[drive]`` keeps its controller.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from .drive.components import DcBus
from .drive.parameters import DEFAULTS, PARAMETERS
from .errors import InputError, PlantRecordError, RecordError
from .plant import AxisModel, Plant
from .plant_record import load_plant, plant_from_mapping
from .toml_file import checked, efficiency_refusal, read_toml, refuse_unknown

__all__ = ["MAX_AXES", "Machine", "MachineAxis", "MachineBus", "MachineRecordError", "load_machine"]

MAX_AXES = 8
"""Axes on one bus at most (the DcBus FMU's ports)."""

SupplyKind = Literal["rectifier", "regenerative"]
SUPPLIES: tuple[SupplyKind, ...] = ("rectifier", "regenerative")
_TOP = {"name", "source", "axis", "dc_bus"}
_AXIS = {"name", "plant", "inverter_efficiency"}
_BUS_KEYS = ("capacitance", "supply_voltage", "supply_resistance", "chopper_on", "chopper_resistance")
_BUS = {"supply", "supply_efficiency", *_BUS_KEYS}
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class MachineRecordError(RecordError):
    """A machine record is malformed."""


@dataclass(frozen=True)
class MachineBus:
    """The shared DC bus: its supply, capacitor and brake chopper (SI).

    Parameters
    ----------
    supply : str                "rectifier" (a diode bridge: energy flows only from the grid) or
                                "regenerative" (an active front end: returns braking energy)
    bus : DcBus                 capacitor C (F), V_s (V), R_s (ohm), V_on (V), R_ch (ohm)
    supply_efficiency : float   eta_s of a regenerative supply, both directions (1 for a rectifier)
    """

    supply: SupplyKind
    bus: DcBus
    supply_efficiency: float = 1.0

    @property
    def storable_energy(self) -> float:
        """Regenerated energy the capacitor holds before the chopper burns it, J.

        ``C (V_on^2 - V_s^2) / 2`` behind a rectifier; 0 behind a regenerative supply, which holds
        the bus at ``V_s`` and returns what the drives regenerate."""
        return self.bus.storable_energy if self.supply == "rectifier" else 0.0

    def parameters(self) -> dict[str, float]:
        """The bus as ServoPlant / DcBus FMU parameter values (``dc_bus.*``)."""
        return {f"dc_bus.{name}": float(getattr(self.bus, name)) for name in _BUS_KEYS}


@dataclass(frozen=True)
class MachineAxis:
    """One axis of a machine: its name, plant record and inverter efficiency eta_inv (1)."""

    name: str
    plant: Plant
    inverter_efficiency: float

    def model(self) -> AxisModel:
        """The load-side model of its plant."""
        return self.plant.axis()


@dataclass(frozen=True)
class Machine:
    """Axes on one DC bus."""

    name: str
    source: str
    axes: tuple[MachineAxis, ...]
    bus: MachineBus
    path: Path | None = None

    def index(self, name: str) -> int:
        """The position of axis ``name`` (its bus port, from 0).

        Raises
        ------
        KeyError
            No axis has that name.
        """
        for k, axis in enumerate(self.axes):
            if axis.name == name:
                return k
        raise KeyError(name)


def load_machine(path: str | Path) -> Machine:
    """Read and validate a machine record and the plant records it names.

    Raises
    ------
    MachineRecordError
        Any violation, naming the file, the key and the value.
    """
    where = str(path)
    data = read_toml(path, MachineRecordError)
    refuse_unknown(data, _TOP, where, "", MachineRecordError)
    name, source = (_text(data, key, where) for key in ("name", "source"))
    tables = data.get("axis")
    if not isinstance(tables, list) or not 1 <= len(tables) <= MAX_AXES:
        count = len(tables) if isinstance(tables, list) else tables
        raise MachineRecordError(where, "[[axis]]", count, f"required: 1 to {MAX_AXES} axis tables")
    axes = tuple(_axis(table, k, Path(path), where) for k, table in enumerate(tables))
    names = [axis.name for axis in axes]
    for k, axis_name in enumerate(names):
        if axis_name in names[:k]:
            raise MachineRecordError(where, f"axis[{k}].name", axis_name, "must be unique")
    return Machine(name, source, axes, _bus(data.get("dc_bus"), where), Path(path))


def _text(data: Mapping[str, Any], key: str, where: str) -> str:
    value = data.get(key)
    if not isinstance(value, str) or not value.strip():
        raise MachineRecordError(where, key, value, "required, a non-empty string")
    return value


def _axis(table: Any, k: int, path: Path, where: str) -> MachineAxis:
    field = f"axis[{k}]"
    if not isinstance(table, Mapping):
        raise MachineRecordError(where, field, table, "must be a table")
    refuse_unknown(table, _AXIS, where, f"{field}.", MachineRecordError)
    name = table.get("name")
    if not isinstance(name, str) or not _IDENTIFIER.match(name):
        raise MachineRecordError(where, f"{field}.name", name, "required: an identifier (letters, digits, _)")
    plant = _plant(table.get("plant"), f"{field}.plant", path, where)
    efficiency = table.get("inverter_efficiency", dict(plant.drive).get("drive.inverter_efficiency"))
    if efficiency is None:
        efficiency = DEFAULTS["drive.inverter_efficiency"]
    eta = checked(
        efficiency,
        f"{field}.inverter_efficiency",
        where,
        MachineRecordError,
        unit="1",
        refusal=efficiency_refusal,
    )
    return MachineAxis(name, plant, eta)


def _plant(value: Any, field: str, path: Path, where: str) -> Plant:
    try:
        if isinstance(value, Mapping):
            return plant_from_mapping(value, f"{where}: {field}")
        if isinstance(value, str) and value:
            resolved = (path.parent / value).resolve()
            if not resolved.is_file():
                raise MachineRecordError(where, field, value, f"no such file ({resolved})")
            return load_plant(resolved)
    except PlantRecordError as error:
        raise MachineRecordError(where, field, value, f"is not a valid plant record ({error})") from None
    raise MachineRecordError(where, field, value, "required: a plant record's path or an inline table")


def _bus(table: Any, where: str) -> MachineBus:
    if not isinstance(table, Mapping):
        raise MachineRecordError(where, "[dc_bus]", table, "required table is missing")
    refuse_unknown(table, _BUS, where, "dc_bus.", MachineRecordError)
    supply = table.get("supply", "rectifier")
    if supply not in SUPPLIES:
        raise MachineRecordError(where, "dc_bus.supply", supply, 'must be "rectifier" or "regenerative"')
    known = {p.name: p for p in PARAMETERS}
    values: dict[str, float] = {}
    for key in _BUS_KEYS:
        parameter = known[f"dc_bus.{key}"]
        values[key] = checked(
            table.get(key, parameter.default),
            parameter.name,
            where,
            MachineRecordError,
            unit=parameter.unit,
            refusal=parameter.refusal,
        )
    field = "dc_bus.supply_efficiency"
    efficiency = checked(
        table.get("supply_efficiency", 1.0),
        field,
        where,
        MachineRecordError,
        unit="1",
        refusal=efficiency_refusal,
    )
    if supply == "rectifier" and "supply_efficiency" in table:
        raise MachineRecordError(where, field, efficiency, "only a regenerative supply has one")
    try:
        bus = DcBus(**values)
    except InputError as error:
        raise MachineRecordError(where, error.field, error.value, error.reason) from None
    return MachineBus(supply, bus, efficiency)
