"""A closed-form design-space sweep: plant parameters x motion laws x move times.

For every combination of the varied plant parameters (plant-record keys, e.g.
``motor.inertia``), every law and every T on the grid, the round-trip energy
``E = c4 T + c3 L + c2 int v^2 + c1 int a^2`` is evaluated in one broadcast per
law (ramp laws at ``t1 = t3 = t1_ratio T``), and, where the plant has a speed or
torque limit, whether the move keeps within it (exact peaks, ``energy.motor_peaks``).
Per plant the least-energy feasible (law, T) is reported beside a baseline move and
the saving against it, with a flag where that T lies on the grid's edge (widen it).

A lossy or unbalanced plant, a rated (RMS) torque or a regeneration policy other than
``net`` are evaluated on the piecewise round trip instead (:mod:`servo_energy.regeneration`),
``MAX_PIECEWISE_COMBINATIONS`` at most.  ``max_duration`` keeps the T grid at or below it.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._types import FloatArray
from .atomic import write_atomically
from .coefficients import EnergyCoefficients, round_trip
from .drive.drivetrain import DrivetrainParameters, axis_model
from .drive.parameters import PARAMETERS, record_values
from .energy import holding_energy, motor_peaks, move_energy
from .errors import InputError
from .laws import PROFILES, Move, get_law
from .plant import AxisModel, Plant
from .regeneration import DEFAULT_BUS, NET, BusModel, Policy, cycle_energy

__all__ = ["Baseline", "DesignResult", "design_sweep", "parse_grid"]


@dataclass(frozen=True)
class Baseline:
    """The move a design is compared with: a law, its T (s) and t1/T (ramp laws)."""

    profile: str
    duration: float
    t1_ratio: float = 1.0 / 3.0


@dataclass(frozen=True)
class Choice:
    """The least-energy feasible law and T per plant on the grid (the least-energy one where none is)."""

    profile: list[str]
    duration: FloatArray  # s
    energy: FloatArray  # J per round trip
    feasible: NDArray[np.bool_]  # within the motor's limits
    on_edge: NDArray[np.bool_]  # T is the grid's first or last: the optimum may lie beyond it
    at_bound: NDArray[np.bool_]  # T is the largest the cycle-time bound allows, and the bound cut the grid


@dataclass(frozen=True)
class DesignResult:
    """Per plant (one row per combination of the varied parameters)."""

    parameters: dict[str, FloatArray]  # varied key -> value per plant (SI)
    best: Choice  # over every law evaluated
    best_standard: Choice | None  # over the laws a drive runs (all but "optimal"), when both were evaluated
    baseline_energy: FloatArray  # J per round trip
    baseline_feasible: NDArray[np.bool_]
    combinations: int  # plants x laws x T evaluated

    def saving_percent(self, choice: Choice) -> FloatArray:
        """``100 (1 - E_choice / E_baseline)`` per plant."""
        saving: FloatArray = 100.0 * (1.0 - choice.energy / self.baseline_energy)
        return saving

    def columns(self) -> dict[str, list[float | str | bool]]:
        """The table by column (SI; energies J per round trip), each computed once: linear time."""
        choices = [("best", self.best)] + ([("standard", self.best_standard)] if self.best_standard else [])
        table: dict[str, list[float | str | bool]] = {key: v.tolist() for key, v in self.parameters.items()}
        table["baseline_energy"] = self.baseline_energy.tolist()
        table["baseline_feasible"] = self.baseline_feasible.tolist()
        for prefix, choice in choices:
            assert choice is not None
            table[f"{prefix}_profile"] = list(choice.profile)
            table[f"{prefix}_T"] = choice.duration.tolist()
            table[f"{prefix}_energy"] = choice.energy.tolist()
            table[f"{prefix}_feasible"] = choice.feasible.tolist()
            table[f"{prefix}_T_on_grid_edge"] = choice.on_edge.tolist()
            table[f"{prefix}_T_at_max_T"] = choice.at_bound.tolist()
            table[f"{prefix}_saving_percent"] = self.saving_percent(choice).tolist()
        return table

    def rows(self) -> list[dict[str, float | str | bool]]:
        """The table, one dict per plant."""
        table = self.columns()
        names = list(table)
        return [dict(zip(names, values, strict=True)) for values in zip(*table.values(), strict=True)]


CLOSED_FORM_KEYS = (
    "motor.inertia",
    "motor.torque_constant",
    "motor.back_emf_constant",
    "motor.resistance",
    "motor.max_speed",
    "motor.max_torque",
    "transmission.ratio",
    "load.mass",
    "load.inertia",
    "load.incline",
    "friction.coulomb",
    "friction.viscous",
    "brake.torque",
    "motor.rated_torque",
    "transmission.efficiency",
    "transmission.inertia",
    "load.unbalance",
    "load.unbalance_angle",
)
"""The plant-record keys a design may vary: those of the energy and the limits (SI)."""

MAX_COMBINATIONS = 10_000_000
"""Plants x laws x T evaluated at most (memory: a few arrays of that size per law)."""

MAX_PIECEWISE_COMBINATIONS = 200_000
"""Plants x laws x T at most where the round trip is piecewise (about 10^4 per second)."""


def parse_grid(text: str, flag: str = "--vary") -> tuple[str, FloatArray]:
    """``KEY=START:STOP:COUNT`` (linear, both ends included) or ``KEY=V1,V2,...`` -> (key, values)."""
    key, _, spec = text.partition("=")
    form = "START:STOP:COUNT or V1,V2,..." if flag == "--T" else "KEY=START:STOP:COUNT or KEY=V1,V2,..."
    shown = spec if flag == "--T" else text
    parts = spec.split(":")
    if len(parts) == 3 and parts[2].isdigit() and not 1 <= int(parts[2]) <= MAX_COMBINATIONS:
        raise InputError(flag, shown, f"COUNT must be a whole number from 1 to {MAX_COMBINATIONS}")
    try:
        if ":" in spec:
            start, stop, count = parts
            values = np.linspace(float(start), float(stop), int(count))
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise InputError(flag, shown, f"must be {form}") from None
    if not key or not np.all(np.isfinite(values)):
        raise InputError(flag, shown, f"must be {form}")
    return key, values


def design_sweep(
    plant: Plant,
    distance: float,
    varied: Mapping[str, FloatArray],
    durations: FloatArray,
    baseline: Baseline,
    profiles: Sequence[str] = PROFILES,
    t1_ratio: float = 1.0 / 3.0,
    *,
    policy: Policy = NET,
    bus: BusModel = DEFAULT_BUS,
    dwell: float = 0.0,
    max_duration: float | None = None,
) -> DesignResult:
    """Evaluate every plant x law x T; the best choice per plant and its saving (J per round trip)."""
    for key in varied:
        if key not in CLOSED_FORM_KEYS:
            raise InputError(
                "--vary", key, f"does not enter the closed form; one of {', '.join(CLOSED_FORM_KEYS)}"
            )
    for name in (*profiles, baseline.profile):
        if name not in PROFILES:
            raise InputError("profile", name, f"unknown; choose from {', '.join(PROFILES)}")
    if not (math.isfinite(distance) and distance > 0.0):
        raise InputError("--distance", distance, "must be a finite number > 0")
    if not np.all(durations > 0.0):
        raise InputError("--T", float(np.min(durations)), "move times must be > 0 s")
    cut = False
    if max_duration is not None:
        allowed = durations[durations <= max_duration * (1.0 + 1e-12)]
        if allowed.size == 0:
            raise InputError(
                "--max-T", max_duration, f"is below every --T (the least is {np.min(durations):g} s)"
            )
        cut, durations = allowed.size < durations.size, allowed
    count = int(np.prod([len(v) for v in varied.values()])) * len(profiles) * np.size(durations)
    if count > MAX_COMBINATIONS:
        raise InputError("--vary/--T/--profiles", count, f"combinations: at most {MAX_COMBINATIONS}")
    grid = [dict(zip(varied, combo, strict=True)) for combo in itertools.product(*varied.values())]
    values: dict[str, FloatArray] = {key: np.asarray([g[key] for g in grid], dtype=float) for key in varied}
    base = {key: value for key, value in record_values(plant).items()}
    columns = {key: np.full(len(grid), float(value)) for key, value in base.items()}
    columns.update(values)
    _check_plants(plant.transmission.kind, columns, varied)
    axis = axis_model(plant.transmission.kind, columns)
    coefficients = round_trip(axis)
    per_plant = len(grid)
    column = {
        k: np.reshape(np.broadcast_to(v, (per_plant,)), (per_plant, 1)) for k, v in vars(coefficients).items()
    }
    shaped = type(coefficients)(**column)
    shaped_axis = replace(
        axis,
        **{
            f.name: np.reshape(np.broadcast_to(value, (per_plant,)), (per_plant, 1))
            for f in fields(axis)
            if (value := getattr(axis, f.name)) is not None
        },
    )
    times = np.reshape(np.asarray(durations, dtype=float), (1, -1))
    closed_form = policy.name == "net" and axis.lossless and axis.rated_torque is None
    if not closed_form and count > MAX_PIECEWISE_COMBINATIONS:
        raise InputError(
            "--vary/--T/--profiles",
            count,
            f"combinations: at most {MAX_PIECEWISE_COMBINATIONS} where the round trip is piecewise "
            "(a lossy or unbalanced plant, a rated_torque, or --regeneration other than net)",
        )

    def energy(move: Move) -> FloatArray:
        """The round trip's energy under the policy, dwells included (J)."""
        if closed_form:
            return np.asarray(move_energy(shaped, move) + holding_energy(shaped_axis, dwell))
        return np.asarray(cycle_energy(shaped_axis, move, dwell).priced(policy, bus))

    energies = {name: energy(_moves(shaped, name, distance, times, t1_ratio)) for name in profiles}

    def check(name: str, rows: NDArray[np.intp], durations: FloatArray) -> NDArray[np.bool_]:
        """Whether law ``name`` at ``durations`` keeps plants ``rows`` within their limits."""
        part_coefficients = _rows(coefficients, rows)
        move = _moves(part_coefficients, name, distance, durations, t1_ratio)
        return _feasible(_rows(axis, rows), move, dwell)

    limited = check if axis.has_limits else None
    standard = [name for name in profiles if name != "optimal"]
    baseline_move = _moves(
        shaped, baseline.profile, distance, np.full((1, 1), baseline.duration), baseline.t1_ratio
    )
    both = bool(standard) and len(standard) < len(profiles)
    return DesignResult(
        parameters=values,
        best=_choose(energies, list(profiles), times[0], limited, cut),
        best_standard=_choose(energies, standard, times[0], limited, cut) if both else None,
        baseline_energy=energy(baseline_move)[:, 0],
        baseline_feasible=_feasible(shaped_axis, baseline_move, dwell)[:, 0],
        combinations=per_plant * len(profiles) * times.size,
    )


def _check_plants(kind: str, columns: Mapping[str, FloatArray], varied: Mapping[str, FloatArray]) -> None:
    """Every plant of the grid by the plant's own rules (``--vary`` named for the first refused),
    and no varied key the transmission kind does not use (e.g. ``load.unbalance`` on a belt)."""
    rules = {p.name: p for p in PARAMETERS}
    for key, value in columns.items():
        for candidate in np.unique(value):  # the grid's distinct values
            if (reason := rules[key].refusal(float(candidate))) is not None:
                where = "--vary" if key in varied else "plant"
                raise InputError(f"{where} {key}", float(candidate), reason)
    largest = {key: float(value[np.argmax(np.abs(value))]) for key, value in columns.items()}
    try:
        DrivetrainParameters(kind, largest)
    except InputError as error:
        where = "--vary" if error.field in varied else "plant"
        raise InputError(f"{where} {error.field}", error.value, error.reason) from None


def _rows(record: Any, rows: NDArray[np.intp]) -> Any:
    """The plants ``rows`` of a per-plant dataclass (its array fields indexed, scalars kept)."""
    changes = {
        f.name: np.asarray(value)[rows]
        for f in fields(record)
        if isinstance(value := getattr(record, f.name), np.ndarray) and value.ndim
    }
    return replace(record, **changes)


def _feasible(axis: AxisModel, move: Move, dwell: float) -> NDArray[np.bool_]:
    """Within the motor's speed, torque and rated (RMS) torque limits (all True where it has none)."""
    shape = np.broadcast_shapes(move.shape, np.shape(axis.motor_inertia))
    if not axis.has_limits:
        return np.ones(shape, dtype=bool)
    ok: NDArray[np.bool_] = np.broadcast_to(motor_peaks(axis, move, dwell).feasible(axis), shape)
    return ok


Check = Callable[[str, NDArray[np.intp], FloatArray], NDArray[np.bool_]]


def _choose(
    energies: Mapping[str, FloatArray],
    names: Sequence[str],
    times: FloatArray,
    check: Check | None,
    cut: bool,
) -> Choice:
    """Per plant, the feasible law and T of least energy among ``names`` (the least-energy one
    where no combination is feasible, marked so).

    Feasibility is checked lazily, in order of energy: each round checks every undecided
    plant's next-cheapest (law, T), so peaks are computed for about one move per plant.
    """
    stacked = np.stack([energies[name] for name in names])  # law x plant x T
    laws, plants, count = stacked.shape
    flat = stacked.transpose(1, 0, 2).reshape(plants, laws * count)
    cheapest = np.argmin(flat, axis=1)
    index, any_ok = cheapest.copy(), np.ones(plants, dtype=bool)
    if check is not None:
        order = np.argsort(flat, axis=1, kind="stable")
        rank = np.zeros(plants, dtype=np.intp)
        any_ok[:] = False
        undecided = np.arange(plants)
        while undecided.size:
            candidate = order[undecided, rank[undecided]]
            good = np.zeros(undecided.size, dtype=bool)
            for law in np.unique(candidate // count):
                these = candidate // count == law
                good[these] = check(names[law], undecided[these], times[candidate[these] % count])
            index[undecided[good]], any_ok[undecided[good]] = candidate[good], True
            rank[undecided] += 1
            undecided = undecided[~good & (rank[undecided] < laws * count)]
        index = np.where(any_ok, index, cheapest)
    position = index % count
    return Choice(
        profile=[names[i] for i in index // count],
        duration=times[position],
        energy=flat[np.arange(plants), index],
        feasible=any_ok,
        on_edge=(position == 0) | (position == count - 1),
        at_bound=(position == count - 1) & cut,
    )


def _moves(
    coefficients: EnergyCoefficients, name: str, distance: float, times: FloatArray, t1_ratio: float
) -> Move:
    """The law's moves over the grid of ``times`` (ramp laws at t1 = t3 = t1_ratio T)."""
    law = get_law(name, coefficients)
    if law.has_ramp_times:
        return law.plan(distance, times, t1_ratio * times, t1_ratio * times)
    return law.plan(distance, times)


def write_table(result: DesignResult, target: Path) -> Path:
    """Write the per-plant table as CSV (or Parquet for ``.parquet``), atomically, in linear time."""
    table = result.columns()

    def write(scratch: Path) -> None:
        if target.suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            pq.write_table(pa.table(table), scratch)
        else:
            with open(scratch, "w", newline="") as stream:
                writer = csv.writer(stream)
                writer.writerow(table)
                writer.writerows(zip(*table.values(), strict=True))

    return write_atomically(target, write)
