"""Scenario files (``scenarios/*.toml``): a plant, a motion, a sweep, co-simulation settings.

Schema (SI units; see ``docs/scenarios.md``)::

    name = "..."                      # required
    plant = "../plants/x.toml"        # required, relative to the scenario file
    [motion]                          # required
    profile = "trapezoidal"           # any law of the core
    distance = 0.25                   # m (belt) | rad (gear), > 0
    T = 1.0                           # s, fixed move time (required when t1 is swept)
    t1_ratio = 0.3333                 # t1 = t3 = t1_ratio T when T is swept (ramp laws)
    round_trips = 10                  # >= 1
    dwell = 0.2                       # s, rest after each move, >= 0
    [sweep]                           # required
    vary = "T"                        # "T" or "t1" (t1 = t3)
    values = [0.7, 0.8]               # s; or start, stop, step (stop included)
    [cosim]                           # optional
    step = 0.001                      # s, communication step
    [parameters]                      # optional: ServoPlant parameter overrides, e.g. "drive.speed_bandwidth"
    [paper]                           # optional: the paper's values, drawn by --plot
    optimum = 1.37                    # s (T, or t1 for a t1 sweep); energy = 137.9 J per round trip
    experimental_optimum = 1.40       # s; experimental_energy = 139.0 J per round trip
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .cycle import CycleSettings
from .drive.drivetrain import Drivetrain, DrivetrainParameters
from .drive.parameters import MAX_SUBSTEPS, PARAMETERS, record_values
from .errors import InputError, PlantRecordError, ScenarioError
from .laws import PROFILES, has_ramp_times
from .plant import Plant
from .plant_record import load_plant
from .toml_file import named_record, number, refuse_unknown

__all__ = ["Scenario", "SweepPoint", "load_scenario"]

_TOP = {"name", "description", "plant", "motion", "sweep", "cosim", "parameters", "paper"}
_PAPER = {"source", "optimum", "energy", "experimental_optimum", "experimental_energy"}
_MOTION = {"profile", "distance", "T", "t1_ratio", "round_trips", "dwell"}
_SWEEP = {"vary", "values", "start", "stop", "step"}
_COSIM = {"step"}
_MAX_POINTS = 10_000
MAX_STEPS = 10_000_000
"""Communication steps per sweep point at most: its traces (20 signals) stay within 1.6 GB."""


@dataclass(frozen=True)
class SweepPoint:
    """One co-simulation of a sweep: the move time and ramp times, s."""

    index: int
    varied: str
    duration: float
    t1: float | None
    t3: float | None

    @property
    def label(self) -> str:
        """``T=1.2`` or ``t1=0.3``: the swept value, for file names and tables."""
        value = self.duration if self.varied == "T" else self.t1
        return f"{self.varied}={value:.6g}"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    path: Path
    plant_path: Path
    plant: Plant
    profile: str
    distance: float
    vary: str
    values: tuple[float, ...]
    round_trips: int
    dwell: float
    duration: float | None = None
    t1_ratio: float | None = None
    step: float = 1e-3
    parameters: Mapping[str, float] = field(default_factory=dict)
    description: str = ""
    paper: Mapping[str, float] = field(default_factory=dict)

    def points(self) -> list[SweepPoint]:
        """The sweep, point by point."""
        ramp = has_ramp_times(self.profile)
        out = []
        for k, value in enumerate(self.values):
            if self.vary == "T":
                t1 = self.t1_ratio * value if ramp and self.t1_ratio is not None else None
                out.append(SweepPoint(k, "T", value, t1, t1))
            else:
                assert self.duration is not None
                out.append(SweepPoint(k, "t1", self.duration, value, value))
        return out

    def cycle(self, point: SweepPoint) -> CycleSettings:
        """The planner settings of ``point``."""
        return CycleSettings(
            profile=self.profile,
            distance=self.distance,
            duration=point.duration,
            t1=point.t1 or 0.0,
            t3=point.t3 or 0.0,
            timing="given",
            dwell=self.dwell,
            round_trips=self.round_trips,
        )

    def steps_per_point(self) -> int:
        """Communication steps of the longest sweep point (all its round trips)."""
        longest = max(p.duration for p in self.points())
        return int(round(self.round_trips * 2.0 * (longest + self.dwell) / self.step))

    def with_round_trips(self, round_trips: int) -> Scenario:
        """The same scenario with another number of round trips (the size bound still holds)."""
        if round_trips < 1:
            raise InputError("--round-trips", round_trips, "must be >= 1")
        changed = replace(self, round_trips=round_trips)
        if (steps := changed.steps_per_point()) > MAX_STEPS:
            raise InputError(
                "--round-trips", round_trips, f"gives {steps} steps per point, at most {MAX_STEPS}"
            )
        return changed


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (and the plant record it names).

    Raises
    ------
    ScenarioError
        Any violation, naming the file, the key and the value.
    """
    where, data, name = named_record(path, _TOP, ScenarioError)
    plant_path = _plant_path(data, Path(path), where)
    try:
        plant = load_plant(plant_path)
    except PlantRecordError as error:
        raise ScenarioError(
            where, "plant", str(plant_path), f"is not a valid plant record ({error})"
        ) from None
    motion = _table(data, "motion", where, _MOTION, required=True)
    sweep = _table(data, "sweep", where, _SWEEP, required=True)
    cosim = _table(data, "cosim", where, _COSIM, required=False)
    profile = motion.get("profile")
    if profile not in PROFILES:
        raise ScenarioError(where, "motion.profile", profile, f"must be one of {', '.join(PROFILES)}")
    distance = number(
        motion.get("distance"), "motion.distance", where, ScenarioError, unit="m or rad", positive=True
    )
    round_trips = motion.get("round_trips", 1)
    if isinstance(round_trips, bool) or not isinstance(round_trips, int) or round_trips < 1:
        raise ScenarioError(where, "motion.round_trips", round_trips, "must be an integer >= 1")
    dwell = number(motion.get("dwell", 0.0), "motion.dwell", where, ScenarioError, unit="s")
    vary = sweep.get("vary")
    if vary not in ("T", "t1"):
        raise ScenarioError(where, "sweep.vary", vary, 'must be "T" or "t1"')
    values = _values(sweep, where)
    ramp = has_ramp_times(profile)
    duration = t1_ratio = None
    if vary == "T":
        if ramp:
            t1_ratio = number(
                motion.get("t1_ratio"), "motion.t1_ratio", where, ScenarioError, unit="1", positive=True
            )
            if t1_ratio > 0.5:
                raise ScenarioError(where, "motion.t1_ratio", t1_ratio, "must be <= 0.5 (t1 + t3 <= T)")
        elif "t1_ratio" in motion:
            raise ScenarioError(
                where, "motion.t1_ratio", motion["t1_ratio"], f"profile {profile} has no ramp"
            )
    else:
        if not ramp:
            raise ScenarioError(where, "sweep.vary", vary, f"profile {profile} has no ramp time to vary")
        duration = number(motion.get("T"), "motion.T", where, ScenarioError, unit="s", positive=True)
        bad = [v for v in values if 2.0 * v > duration]
        if bad:
            raise ScenarioError(where, "sweep.values", bad[0], f"t1 = t3 must be <= T/2 = {duration / 2} s")
    step = number(cosim.get("step", 1e-3), "cosim.step", where, ScenarioError, unit="s", positive=True)
    parameters = _parameters(data, where)
    _check_plant(plant, parameters, step, where)
    shortest = min(values) if vary == "T" else duration
    assert shortest is not None
    if step > shortest / 10.0:
        raise ScenarioError(where, "cosim.step", step, f"must be <= T / 10 = {shortest / 10.0:g} s")
    scenario = Scenario(
        name=name,
        path=Path(path),
        plant_path=plant_path,
        plant=plant,
        profile=profile,
        distance=distance,
        vary=vary,
        values=values,
        round_trips=round_trips,
        dwell=dwell,
        duration=duration,
        t1_ratio=t1_ratio,
        step=step,
        parameters=parameters,
        description=str(data.get("description", "")),
        paper=_paper(data, where),
    )
    if (steps := scenario.steps_per_point()) > MAX_STEPS:
        raise ScenarioError(
            where,
            "motion.round_trips",
            round_trips,
            f"with dwell {dwell} s, cosim.step {step} s: {steps} steps per point, at most {MAX_STEPS}",
        )
    return scenario


def _plant_path(data: Mapping[str, Any], path: Path, where: str) -> Path:
    plant = data.get("plant")
    if not isinstance(plant, str) or not plant:
        raise ScenarioError(where, "plant", plant, "required: path of a plant record, relative to this file")
    resolved = (path.parent / plant).resolve()
    if not resolved.is_file():
        raise ScenarioError(where, "plant", plant, f"no such file ({resolved})")
    return resolved


def _table(
    data: Mapping[str, Any], name: str, where: str, keys: set[str], *, required: bool
) -> dict[str, Any]:
    table = data.get(name)
    if table is None and not required:
        return {}
    if not isinstance(table, dict):
        raise ScenarioError(where, f"[{name}]", table, "required table is missing")
    refuse_unknown(table, keys, where, f"{name}.", ScenarioError)
    return table


def _values(sweep: Mapping[str, Any], where: str) -> tuple[float, ...]:
    """The swept values, s: a list, or start..stop (included) by step."""
    if "values" in sweep:
        if any(k in sweep for k in ("start", "stop", "step")):
            raise ScenarioError(
                where, "sweep.values", sweep["values"], "give values or start/stop/step, not both"
            )
        raw = sweep["values"]
        if not isinstance(raw, list) or not raw:
            raise ScenarioError(where, "sweep.values", raw, "must be a non-empty list of times (s)")
        if len(raw) > _MAX_POINTS:
            raise ScenarioError(where, "sweep.values", f"{len(raw)} values", f"at most {_MAX_POINTS} points")
        return tuple(number(v, "sweep.values", where, ScenarioError, unit="s", positive=True) for v in raw)
    start, stop, step = (
        number(sweep.get(k), f"sweep.{k}", where, ScenarioError, unit="s", positive=True)
        for k in ("start", "stop", "step")
    )
    if stop < start:
        raise ScenarioError(where, "sweep.stop", stop, f"must be >= sweep.start = {start}")
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > _MAX_POINTS:
        raise ScenarioError(where, "sweep.step", step, f"gives {count} points (more than {_MAX_POINTS})")
    return tuple(round(start + k * step, 12) for k in range(count))


def _paper(data: Mapping[str, Any], where: str) -> dict[str, float]:
    """The paper's values to draw beside ours: optima in s, energies in J per round trip."""
    table = _table(data, "paper", where, _PAPER, required=False)
    return {
        key: number(value, f"paper.{key}", where, ScenarioError, unit="s or J", positive=True)
        for key, value in table.items()
        if key != "source"
    }


def _check_plant(plant: Plant, parameters: Mapping[str, float], step: float, where: str) -> None:
    """The plant as the ServoPlant FMU will be configured, checked by the rules it applies.

    The Python drivetrain is the plant's executable specification, so composing it applies
    exactly the FMU's checks, before any FMU is instantiated.
    """
    values = {**record_values(plant), **parameters}
    try:
        drivetrain = Drivetrain(DrivetrainParameters(plant.transmission.kind, values))
    except InputError as error:
        field = f"parameters.{error.field}" if error.field in parameters else error.field
        raise ScenarioError(where, field, error.value, error.reason) from None
    if round(step / drivetrain.substep) > MAX_SUBSTEPS:
        raise ScenarioError(
            where,
            "parameters.drive.substep",
            drivetrain.substep,
            f"cosim.step = {step} s would need more than {MAX_SUBSTEPS} sub-steps per step",
        )


def _parameters(data: Mapping[str, Any], where: str) -> dict[str, float]:
    table = data.get("parameters", {})
    if not isinstance(table, dict):
        raise ScenarioError(where, "[parameters]", table, "must be a table of ServoPlant parameters")
    known = {
        p.name: p.unit
        for p in PARAMETERS
        if p.name.startswith(("drive.", "dc_bus.", "motor.inductance", "brake."))
    }
    out = {}
    for key, value in table.items():
        if key not in known:
            raise ScenarioError(where, f"parameters.{key}", value, "not a drive, DC-bus or brake parameter")
        out[key] = number(value, f"parameters.{key}", where, ScenarioError, unit=known[key])
    return out
