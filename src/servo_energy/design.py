"""A closed-form design-space sweep: plant parameters x motion laws x move times.

For every combination of the varied plant parameters (plant-record keys, e.g.
``motor.inertia``), every law and every T on the grid, the round-trip energy
``E = c4 T + c3 L + c2 int v^2 + c1 int a^2`` is evaluated in one broadcast per
law (ramp laws at ``t1 = t3 = t1_ratio T``); per plant the least-energy
(law, T) is reported beside a baseline move and the saving against it.
"""

from __future__ import annotations

import csv
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._types import FloatArray
from .atomic import write_atomically
from .coefficients import round_trip
from .drive.drivetrain import axis_model
from .drive.parameters import PARAMETERS, record_values
from .energy import move_energy
from .errors import InputError
from .laws import PROFILES, get_law
from .plant import Plant

__all__ = ["Baseline", "DesignResult", "design_sweep", "parse_grid"]


@dataclass(frozen=True)
class Baseline:
    """The move a design is compared with: a law, its T (s) and t1/T (ramp laws)."""

    profile: str
    duration: float
    t1_ratio: float = 1.0 / 3.0


@dataclass(frozen=True)
class Choice:
    """The least-energy law and T per plant on the grid."""

    profile: list[str]
    duration: FloatArray  # s
    energy: FloatArray  # J per round trip


@dataclass(frozen=True)
class DesignResult:
    """Per plant (one row per combination of the varied parameters)."""

    parameters: dict[str, FloatArray]  # varied key -> value per plant (SI)
    best: Choice  # over every law evaluated
    best_standard: Choice | None  # over the laws a drive runs (all but "optimal"), when both were evaluated
    baseline_energy: FloatArray  # J per round trip
    combinations: int  # plants x laws x T evaluated

    def saving_percent(self, choice: Choice) -> FloatArray:
        """``100 (1 - E_choice / E_baseline)`` per plant."""
        saving: FloatArray = 100.0 * (1.0 - choice.energy / self.baseline_energy)
        return saving

    def rows(self) -> list[dict[str, float | str]]:
        """The table, one dict per plant."""
        choices = [("best", self.best)] + ([("standard", self.best_standard)] if self.best_standard else [])
        out = []
        for k in range(len(self.baseline_energy)):
            row: dict[str, float | str] = {key: float(v[k]) for key, v in self.parameters.items()}
            row["baseline_energy"] = float(self.baseline_energy[k])
            for prefix, choice in choices:
                assert choice is not None
                row[f"{prefix}_profile"] = choice.profile[k]
                row[f"{prefix}_T"] = float(choice.duration[k])
                row[f"{prefix}_energy"] = float(choice.energy[k])
                row[f"{prefix}_saving_percent"] = float(self.saving_percent(choice)[k])
            out.append(row)
        return out


def parse_grid(text: str) -> tuple[str, FloatArray]:
    """``KEY=START:STOP:COUNT`` (linear, both ends included) or ``KEY=V1,V2,...`` -> (key, values)."""
    key, _, spec = text.partition("=")
    try:
        if ":" in spec:
            start, stop, count = spec.split(":")
            values = np.linspace(float(start), float(stop), int(count))
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise InputError("--vary", text, "must be KEY=START:STOP:COUNT or KEY=V1,V2,...") from None
    if not key or values.size == 0 or not np.all(np.isfinite(values)):
        raise InputError("--vary", text, "must be KEY=START:STOP:COUNT or KEY=V1,V2,...")
    return key, values


def design_sweep(
    plant: Plant,
    distance: float,
    varied: Mapping[str, FloatArray],
    durations: FloatArray,
    baseline: Baseline,
    profiles: Sequence[str] = PROFILES,
    t1_ratio: float = 1.0 / 3.0,
) -> DesignResult:
    """Evaluate every plant x law x T; the best choice per plant and its saving (J per round trip)."""
    known = {p.name for p in PARAMETERS}
    for key in varied:
        if key not in known:
            raise InputError("--vary", key, "is not a plant parameter (e.g. motor.inertia, friction.viscous)")
    for name in (*profiles, baseline.profile):
        if name not in PROFILES:
            raise InputError("profile", name, f"unknown; choose from {', '.join(PROFILES)}")
    if not (distance > 0 and np.all(durations > 0)):
        raise InputError("distance or T", distance, "must be > 0")
    grid = [dict(zip(varied, combo, strict=True)) for combo in itertools.product(*varied.values())]
    values: dict[str, FloatArray] = {key: np.asarray([g[key] for g in grid], dtype=float) for key in varied}
    base = {key: value for key, value in record_values(plant).items()}
    columns = {key: np.full(len(grid), float(value)) for key, value in base.items()}
    columns.update(values)
    axis = axis_model(plant.transmission.kind, columns)
    coefficients = round_trip(axis)
    per_plant = coefficients.c1.shape[0]  # type: ignore[union-attr]
    column = {k: np.reshape(v, (per_plant, 1)) for k, v in vars(coefficients).items()}
    shaped = type(coefficients)(**column)
    times = np.reshape(np.asarray(durations, dtype=float), (1, -1))
    energies = {name: _energies(shaped, name, distance, times, t1_ratio) for name in profiles}
    standard = [name for name in profiles if name != "optimal"]
    baseline_energy = _energies(
        shaped, baseline.profile, distance, np.full((1, 1), baseline.duration), baseline.t1_ratio
    )[:, 0]
    both = bool(standard) and len(standard) < len(profiles)
    return DesignResult(
        parameters=values,
        best=_choose(energies, list(profiles), times[0]),
        best_standard=_choose(energies, standard, times[0]) if both else None,
        baseline_energy=baseline_energy,
        combinations=per_plant * len(profiles) * times.size,
    )


def _choose(energies: Mapping[str, FloatArray], names: Sequence[str], times: FloatArray) -> Choice:
    """Per plant, the law and T of least energy among ``names``."""
    stacked = np.stack([energies[name] for name in names])  # law x plant x T
    laws, plants, count = stacked.shape
    flat = stacked.transpose(1, 0, 2).reshape(plants, laws * count)
    index = np.argmin(flat, axis=1)
    return Choice(
        profile=[names[i] for i in index // count],
        duration=times[index % count],
        energy=flat[np.arange(plants), index],
    )


def _energies(coefficients, name: str, distance: float, times: FloatArray, t1_ratio: float) -> FloatArray:  # type: ignore[no-untyped-def]
    law = get_law(name, coefficients)
    if law.has_ramp_times:
        move = law.plan(distance, times, t1_ratio * times, t1_ratio * times)
    else:
        move = law.plan(distance, times)
    energy: FloatArray = np.asarray(move_energy(coefficients, move))
    return energy


def write_table(result: DesignResult, target: Path) -> Path:
    """Write the per-plant table as CSV (or Parquet for ``.parquet``), atomically."""
    rows = result.rows()

    def write(scratch: Path) -> None:
        if target.suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            pq.write_table(pa.Table.from_pylist(rows), scratch)
        else:
            with open(scratch, "w", newline="") as stream:
                writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)

    return write_atomically(target, write)
