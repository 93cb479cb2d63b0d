"""Records the CLI prints: one JSON-ready dict per command, and their human tables."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._types import Real
from .energy import MoveReport, report
from .laws import Move
from .optimize import Optimum
from .plant import AxisModel, Plant
from .regeneration import DEFAULT_BUS, BusModel
from .reproduction import ReproducedOptimum

__all__ = ["optimum_record", "print_records", "report_record", "reproduction_records"]

UNITS = {
    "T": "s",
    "t1": "s",
    "t3": "s",
    "distance": "m or rad",
    "dwell": "s",
    "max_T": "s",
    "energy_one_way": "J",
    "energy_return": "J",
    "energy_dwell": "J, both dwells holding the load",
    "energy_round_trip": "J",
    "energies": "J per round trip",
    "peak_torque": "N m at the motor",
    "peak_speed": "rad/s at the motor",
    "rms_torque": "N m at the motor, over moves and dwells",
    "rms_torque_margin_percent": "% of rated_torque left",
    "max_torque": "N m",
    "max_speed": "rad/s",
    "rated_torque": "N m",
}


def _number(value: Real | None) -> float | None:
    """A finite float, or None (JSON null) for a missing or infinite value."""
    if value is None:
        return None
    number = float(np.asarray(value))
    return number if math.isfinite(number) else None


def _timing(move: Move) -> dict[str, Any]:
    return {
        "profile": move.law.name,
        "T": _number(move.duration),
        "t1": _number(move.t1),
        "t3": _number(move.t3),
        "distance": _number(move.distance),
    }


def report_record(plant: Plant, axis: AxisModel, found: MoveReport) -> dict[str, Any]:
    """``servo-energy energy``: the move, its energies (J) under the policy and under every
    policy, peaks, RMS torque and feasibility."""
    rms, rated = found.cycle.rms_torque, axis.rated_torque
    return {
        "plant": plant.name,
        **_timing(found.move),
        "dwell": _number(found.dwell),
        "regeneration": found.policy.label,
        "energy_one_way": _number(found.energy_one_way),
        "energy_return": _number(found.energy_return),
        "energy_dwell": _number(found.energy_dwell),
        "energy_round_trip": _number(found.energy_round_trip),
        "energies": {name: _number(value) for name, value in found.energies.items()},
        "peak_torque": _number(found.peaks.torque),
        "peak_speed": _number(found.peaks.speed),
        "rms_torque": _number(rms),
        "rms_torque_margin_percent": None if rated is None else _number(100.0 * (1.0 - rms / rated)),
        "max_torque": _number(axis.max_torque),
        "max_speed": _number(axis.max_speed),
        "rated_torque": _number(rated),
        "feasible": bool(np.all(found.feasible)),
        "units": UNITS,
    }


def optimum_record(
    plant: Plant,
    axis: AxisModel,
    found: Optimum,
    *,
    dwell: float = 0.0,
    bus: BusModel = DEFAULT_BUS,
    max_duration: float | None = None,
) -> dict[str, Any]:
    """``servo-energy optimize``: the best (feasible) move, plus the unconstrained one."""
    chosen = report_record(plant, axis, report(axis, found.move, dwell=dwell, policy=found.policy, bus=bus))
    free = report(axis, found.unconstrained, dwell=dwell, policy=found.policy, bus=bus)
    return {
        "mode": found.mode,
        **chosen,
        "feasible": bool(np.all(found.feasible)),
        "constraint_active": bool(np.any(found.constraint_active)),
        "max_T": _number(max_duration),
        "max_T_active": bool(np.any(found.duration_bound_active)),
        "unconstrained": {
            **_timing(found.unconstrained),
            "energy_round_trip": _number(free.energy_round_trip),
            "feasible": bool(np.all(free.feasible)),
        },
    }


def reproduction_records(rows: list[ReproducedOptimum]) -> dict[str, Any]:
    """``servo-energy reproduce``: each table entry, paper beside ours, with deviations."""
    entries = []
    for row in rows:
        paper = row.published
        entries.append(
            {
                "table": paper.table,
                "plant": paper.plant,
                "profile": paper.profile,
                "test": paper.test,
                "location_name": "T" if paper.test == "T" else "t1/T",
                "paper_location": paper.location,
                "location": row.location,
                "location_deviation": row.location_deviation,
                "paper_energy": paper.energy,
                "energy": row.energy,
                "energy_deviation": row.energy_deviation,
                "energy_deviation_percent": row.energy_deviation_percent,
                "basis": paper.basis,
                "experimental": None if paper.experimental is None else list(paper.experimental),
                "note": paper.note,
            }
        )
    return {"entries": entries, "reading": "docs/reproduction.md"}


def print_records(record: dict[str, Any]) -> None:
    """Print a record as a short human table."""
    if "entries" in record:
        _print_reproduction(record["entries"])
        print(f"Energies: Table 2 per round trip, Table 4 per move. Reading: {record['reading']}")
        return
    if "points" in record:
        _print_sweep(record)
        return
    if "scheduled" in record:
        from .schedule_output import print_schedule

        print_schedule(record)
        return
    if "runs" in record:
        from .schedule_output import print_machine_runs

        print_machine_runs(record)
        return
    width = max(len(key) for key in record)
    for key, value in record.items():
        if key == "units":
            continue
        if isinstance(value, dict):
            inner = ", ".join(f"{k}={_show(v)}" for k, v in value.items())
            print(f"{key:<{width}}  {inner}")
        else:
            unit = "" if value is None else UNITS.get(key, "")  # no unit after "-"
            print(f"{key:<{width}}  {_show(value)} {unit}".rstrip())


def _show(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return "-" if value is None else str(value)


def _print_sweep(record: dict[str, Any]) -> None:
    trips = record["round_trips"]
    print(
        f"{record['scenario']}  (energies per round trip, J; {trips} round trip{'s' if trips != 1 else ''})"
    )
    print(
        "co-sim: motor terminals, net; consumed: Eq. 11 (P > 0 only); grid: drawn through the DC bus; "
        "each beside its closed form (net, consumed, the bus policy)"
    )
    header = ("T/s", "t1/s", "co-sim", "closed", "dev/%", "consumed", "closed", "grid", "bus", "dev/%")
    print(" ".join(f"{name:>9}" for name in header))
    for p in record["points"]:
        t1 = "-" if p["t1"] is None else f"{p['t1']:.4g}"
        cells = (
            f"{p['T']:.4g}",
            t1,
            f"{p['energy_cosim']:.3f}",
            f"{p['energy_closed_form']:.3f}",
            f"{p['deviation_percent']:+.3f}",
            f"{p['energy_consumed']:.3f}",
            f"{p['closed_consumed']:.3f}",
            f"{p['energy_grid']:.3f}",
            f"{p['closed_bus_grid']:.3f}",
            f"{p['grid_deviation_percent']:+.3f}",
        )
        print(" ".join(f"{cell:>9}" for cell in cells))
    best = record["optimum"]
    varied = best["varied"]
    key = "T" if varied == "T" else "t1"
    print(
        f"best grid point ({varied}): closed form {key} = {best['closed_form'][key]:.4g} s "
        f"({best['closed_form']['energy_closed_form']:.3f} J), "
        f"co-simulated {key} = {best['cosim'][key]:.4g} s ({best['cosim']['energy_cosim']:.3f} J); "
        f"same grid point: {best['same_point']}"
    )


_COLUMNS = (
    ("table", 5),
    ("plant", 22),
    ("profile", 11),
    ("test", 4),
    ("paper", 12),
    ("ours", 12),
    ("paper E/J", 9),
    ("ours E/J", 9),
    ("dE/J", 8),
    ("dE/%", 7),
)


def _print_reproduction(entries: list[dict[str, Any]]) -> None:
    print("  ".join(f"{name:<{width}}" for name, width in _COLUMNS))
    for e in entries:
        name = e["location_name"]
        cells = (
            str(e["table"]),
            e["plant"].removesuffix(".toml"),
            e["profile"],
            e["test"],
            f"{name}={e['paper_location']:.4g}",
            f"{name}={e['location']:.4g}",
            f"{e['paper_energy']:.1f}",
            f"{e['energy']:.2f}",
            f"{e['energy_deviation']:+.2f}",
            f"{e['energy_deviation_percent']:+.2f}",
        )
        line = "  ".join(f"{cell:<{width}}" for cell, (_, width) in zip(cells, _COLUMNS, strict=True))
        print(line + (f"  ({e['note']})" if e["note"] else ""))
