"""Machine cycles (``scenarios/*.toml`` with ``machine =``): every axis's moves in one period.

Schema (SI units; see ``docs/machines.md``)::

    name = "..."                          # required
    machine = "../plants/gantry.toml"     # required: a machine record, relative to this file
    period = 4.0                          # s, the cycle repeats every period
    cycles = 4                            # cycles co-simulated from an empty capacitor, >= 1
    objective = "grid"                    # what `schedule` minimises: "grid", "chopper" or "peak"
    duty = 4000.0                         # h per year the machine runs (savings per year)
    [[move]]                              # 1 to MAX_MOVES, each axis's in the order it makes them
    name = "x_out"                        # required, unique
    axis = "x"                            # an axis of the machine
    profile = "trapezoidal"               # any law of the core
    distance = 0.5                        # m or rad, signed: the axis's displacement (!= 0)
    duration = 0.8                        # s, as programmed
    bounds = [0.6, 1.6]                   # s, optional: the scheduler chooses T within them
    t1_ratio = 0.3333                     # t1 = t3 = t1_ratio T (ramp laws)
    start = 0.0                           # s from the cycle's start, as programmed
    earliest = 0.0                        # s, optional: the scheduler starts it no earlier
    latest = 4.0                          # s, optional: it ends by then (default: the period)
    after = ["x_out", "y_out"]            # optional: moves listed before it that it follows
    lead = 0.1                            # s, optional: it may start this long before they end
                                          # (negative: it waits that long after)
    [cosim]
    step = 0.001                          # s, communication step

Every axis starts the cycle at 0 and is back at 0 when it ends (its distances sum to 0); it
rests (holding its load) between its moves, which it makes in the order listed.  Moves stay
inside ``[0, period]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ._types import BoolArray, FloatArray
from .coefficients import round_trip
from .errors import ScenarioError
from .laws import PROFILES, Move, get_law, has_ramp_times
from .machine import Machine, MachineRecordError, load_machine
from .plant import AxisModel
from .scenario import MAX_STEPS
from .toml_file import checked, named_record, number, read_toml, refuse_unknown

__all__ = [
    "MAX_MOVES",
    "MachineCycle",
    "MachineMove",
    "Objective",
    "Schedule",
    "is_machine_cycle",
    "load_machine_cycle",
    "plan_move",
]

MAX_MOVES = 32
"""Moves per cycle at most."""

MAX_CYCLES = 10_000
"""Cycles co-simulated at most."""

Objective = Literal["grid", "chopper", "peak"]
OBJECTIVES: tuple[Objective, ...] = ("grid", "chopper", "peak")
_TOP = {"name", "description", "machine", "period", "cycles", "objective", "duty", "move", "cosim"}
_MOVE = {
    "name",
    "axis",
    "profile",
    "distance",
    "duration",
    "bounds",
    "t1_ratio",
    "start",
    "earliest",
    "latest",
    "after",
    "lead",
}
_TOLERANCE = 1e-9
"""s: a schedule may touch its bounds within this."""


@dataclass(frozen=True)
class MachineMove:
    """One move of one axis in the cycle (SI).

    Attributes
    ----------
    name, axis : str, int        its name; its axis's index in the machine
    profile : str                motion law
    distance : float             signed displacement, m or rad
    duration : float             T as programmed, s
    bounds : tuple | None        (min, max) of T the scheduler may choose, s; None: fixed
    t1_ratio : float             t1 = t3 = t1_ratio T (ramp laws)
    start : float                start as programmed, s
    earliest, latest : float     window: start >= earliest, start + T <= latest, s
    after : tuple[int, ...]      indices of the moves it follows: start >= their end - lead
    lead : float                 s
    """

    name: str
    axis: int
    profile: str
    distance: float
    duration: float
    bounds: tuple[float, float] | None
    t1_ratio: float
    start: float
    earliest: float
    latest: float
    after: tuple[int, ...]
    lead: float

    @property
    def direction(self) -> int:
        """+1 or -1: the sign of the displacement."""
        return 1 if self.distance > 0.0 else -1

    def move(self, duration: float, axis: AxisModel) -> Move:
        """The law planned over ``|distance|`` in ``duration`` s on ``axis`` (:func:`plan_move`)."""
        return plan_move(self.profile, self.distance, duration, self.t1_ratio, axis)


def plan_move(profile: str, distance: float, duration: float, t1_ratio: float, axis: AxisModel) -> Move:
    """``profile`` over ``|distance|`` in ``duration`` s, t1 = t3 = ``t1_ratio`` T for the ramp
    laws, on ``axis`` (the optimal law's shape depends on it)."""
    law = get_law(profile, round_trip(axis))
    ramp = t1_ratio * duration if law.has_ramp_times else None
    return law.plan(abs(distance), duration, ramp, ramp)


@dataclass(frozen=True)
class Schedule:
    """Start times and durations of every move, s (arrays: one schedule per row)."""

    starts: FloatArray
    durations: FloatArray

    @property
    def ends(self) -> FloatArray:
        """start + T, s."""
        ends: FloatArray = self.starts + self.durations
        return ends


@dataclass(frozen=True)
class MachineCycle:
    """A machine cycle: the machine, its moves, the period, what is minimised."""

    name: str
    path: Path
    machine: Machine
    moves: tuple[MachineMove, ...]
    period: float
    cycles: int
    objective: Objective
    duty_hours: float
    step: float
    description: str = ""

    @property
    def programmed(self) -> Schedule:
        """The schedule as written in the file."""
        return Schedule(np.array([m.start for m in self.moves]), np.array([m.duration for m in self.moves]))

    def moves_of(self, axis: int) -> list[int]:
        """Indices of the axis's moves, in order."""
        return [k for k, m in enumerate(self.moves) if m.axis == axis]

    def violation(self, schedule: Schedule) -> FloatArray:
        """How far each schedule breaks the windows, the precedences and each axis's order, s (0: none).

        Vectorised over leading axes of ``schedule``'s arrays (last axis: the moves)."""
        starts, ends = schedule.starts, schedule.ends
        worst = np.zeros(np.shape(starts)[:-1])
        for k, move in enumerate(self.moves):
            worst = np.maximum(worst, move.earliest - starts[..., k])
            worst = np.maximum(worst, ends[..., k] - move.latest)
            for before in move.after:
                worst = np.maximum(worst, ends[..., before] - move.lead - starts[..., k])
            if move.bounds is not None:
                worst = np.maximum(worst, move.bounds[0] - schedule.durations[..., k])
                worst = np.maximum(worst, schedule.durations[..., k] - move.bounds[1])
        for axis in range(len(self.machine.axes)):
            order = self.moves_of(axis)
            for first, second in zip(order, order[1:], strict=False):
                worst = np.maximum(worst, ends[..., first] - starts[..., second])
        result: FloatArray = np.maximum(worst, 0.0)
        return result

    def feasible(self, schedule: Schedule) -> BoolArray:
        """Schedules that keep every window, precedence and order (within 1e-9 s)."""
        return self.violation(schedule) <= _TOLERANCE

    def with_machine(self, machine: Machine) -> MachineCycle:
        """The same cycle on another machine."""
        return replace(self, machine=machine)

    def with_bus(self, **changes: float) -> MachineCycle:
        """The same cycle with ``changes`` to its machine's DC bus (``capacitance`` F,
        ``supply_voltage`` V, ...)."""
        bus = self.machine.bus
        return self.with_machine(replace(self.machine, bus=replace(bus, bus=replace(bus.bus, **changes))))


def is_machine_cycle(path: str | Path) -> bool:
    """Whether the scenario file ``path`` describes a machine cycle (it names a ``machine``), not one axis."""
    return "machine" in read_toml(path, ScenarioError)


def load_machine_cycle(path: str | Path) -> MachineCycle:
    """Read and validate a machine cycle file and the machine record it names.

    Raises
    ------
    ScenarioError
        Any violation, naming the file, the key and the value.
    """
    where, data, name = named_record(path, _TOP, ScenarioError)
    record = data.get("machine")
    if not isinstance(record, str) or not record:
        raise ScenarioError(
            where, "machine", record, "required: path of a machine record, relative to this file"
        )
    resolved = (Path(path).parent / record).resolve()
    if not resolved.is_file():
        raise ScenarioError(where, "machine", record, f"no such file ({resolved})")
    try:
        machine = load_machine(resolved)
    except MachineRecordError as error:
        raise ScenarioError(where, "machine", record, f"is not a valid machine record ({error})") from None
    period = number(data.get("period"), "period", where, ScenarioError, unit="s", positive=True)
    cycles = data.get("cycles", 1)
    if isinstance(cycles, bool) or not isinstance(cycles, int) or not 1 <= cycles <= MAX_CYCLES:
        raise ScenarioError(where, "cycles", cycles, f"must be an integer in [1, {MAX_CYCLES}]")
    objective = data.get("objective", "grid")
    if objective not in OBJECTIVES:
        raise ScenarioError(where, "objective", objective, 'must be "grid", "chopper" or "peak"')
    duty = number(data.get("duty", 8760.0), "duty", where, ScenarioError, unit="h per year")
    if duty > 8760.0:
        raise ScenarioError(where, "duty", duty, "must be <= 8760 h per year")
    cosim = data.get("cosim", {})
    if not isinstance(cosim, Mapping):
        raise ScenarioError(where, "[cosim]", cosim, "must be a table")
    refuse_unknown(cosim, {"step"}, where, "cosim.", ScenarioError)
    step = number(cosim.get("step", 1e-3), "cosim.step", where, ScenarioError, unit="s", positive=True)
    tables = data.get("move")
    if not isinstance(tables, list) or not 1 <= len(tables) <= MAX_MOVES:
        count = len(tables) if isinstance(tables, list) else tables
        raise ScenarioError(where, "[[move]]", count, f"required: 1 to {MAX_MOVES} move tables")
    moves = _moves(tables, machine, period, where)
    cycle = MachineCycle(
        name,
        Path(path),
        machine,
        moves,
        period,
        cycles,
        objective,
        duty,
        step,
        str(data.get("description", "")),
    )
    _check_cycle(cycle, where)
    return cycle


def _moves(tables: list[Any], machine: Machine, period: float, where: str) -> tuple[MachineMove, ...]:
    names: list[str] = []
    for k, table in enumerate(tables):
        if not isinstance(table, Mapping):
            raise ScenarioError(where, f"move[{k}]", table, "must be a table")
        refuse_unknown(table, _MOVE, where, f"move[{k}].", ScenarioError)
        move_name = table.get("name")
        if not isinstance(move_name, str) or not move_name or move_name in names:
            raise ScenarioError(where, f"move[{k}].name", move_name, "required, a unique non-empty string")
        names.append(move_name)
    return tuple(_move(table, k, names, machine, period, where) for k, table in enumerate(tables))


def _move(
    table: Mapping[str, Any], k: int, names: list[str], machine: Machine, period: float, where: str
) -> MachineMove:
    field = f"move[{k}]"
    try:
        axis = machine.index(table.get("axis"))  # type: ignore[arg-type]
    except KeyError:
        axes = ", ".join(a.name for a in machine.axes)
        raise ScenarioError(where, f"{field}.axis", table.get("axis"), f"must be one of {axes}") from None
    profile = table.get("profile")
    if profile not in PROFILES:
        raise ScenarioError(where, f"{field}.profile", profile, f"must be one of {', '.join(PROFILES)}")
    distance = checked(table.get("distance"), f"{field}.distance", where, ScenarioError, unit="m or rad")
    if distance == 0.0:
        raise ScenarioError(where, f"{field}.distance", distance, "must be != 0 (m or rad)")

    def seconds(key: str, default: float | None = None) -> float:
        return number(table.get(key, default), f"{field}.{key}", where, ScenarioError, unit="s")

    duration = number(
        table.get("duration"), f"{field}.duration", where, ScenarioError, unit="s", positive=True
    )
    bounds = _bounds(table.get("bounds"), duration, f"{field}.bounds", where)
    ramp = has_ramp_times(profile)
    t1_ratio = 0.0
    if ramp:
        t1_ratio = number(
            table.get("t1_ratio", 1.0 / 3.0), f"{field}.t1_ratio", where, ScenarioError, unit="1"
        )
        if not 0.0 < t1_ratio <= 0.5:
            raise ScenarioError(where, f"{field}.t1_ratio", t1_ratio, "must be in (0, 0.5] (t1 + t3 <= T)")
    elif "t1_ratio" in table:
        raise ScenarioError(where, f"{field}.t1_ratio", table["t1_ratio"], f"profile {profile} has no ramp")
    after = table.get("after", [])
    after = [after] if isinstance(after, str) else after
    if not isinstance(after, list) or any(name not in names[:k] for name in after):
        raise ScenarioError(
            where, f"{field}.after", table.get("after"), "must name moves listed before this one"
        )
    earliest, latest = seconds("earliest", 0.0), seconds("latest", period)
    if latest > period:
        raise ScenarioError(where, f"{field}.latest", latest, f"must be <= period = {period} s")
    return MachineMove(
        name=names[k],
        axis=axis,
        profile=profile,
        distance=distance,
        duration=duration,
        bounds=bounds,
        t1_ratio=t1_ratio,
        start=seconds("start"),
        earliest=earliest,
        latest=latest,
        after=tuple(names.index(name) for name in after),
        # how long before its predecessors end a move may start, s (negative: how long it waits)
        lead=checked(table.get("lead", 0.0), f"{field}.lead", where, ScenarioError, unit="s"),
    )


def _bounds(value: Any, duration: float, field: str, where: str) -> tuple[float, float] | None:
    """``[min, max]`` of T (s), around the programmed ``duration``; None where absent."""
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(where, field, value, "must be [min, max] (s)")
    low, high = (number(v, field, where, ScenarioError, unit="s", positive=True) for v in value)
    if not low <= duration <= high:
        raise ScenarioError(where, field, value, f"must have min <= duration = {duration} <= max (s)")
    return low, high


def _check_cycle(cycle: MachineCycle, where: str) -> None:
    """Each axis returns to 0; the programmed schedule keeps its windows; the step fits every move."""
    for axis, spec in enumerate(cycle.machine.axes):
        total = sum(cycle.moves[k].distance for k in cycle.moves_of(axis))
        scale = max((abs(cycle.moves[k].distance) for k in cycle.moves_of(axis)), default=1.0)
        if abs(total) > 1e-12 * scale:
            raise ScenarioError(
                where,
                f"axis {spec.name}",
                total,
                "its moves' distances must sum to 0 (it starts and ends at 0)",
            )
    programmed = cycle.programmed
    violation = float(cycle.violation(programmed))
    if violation > _TOLERANCE:
        k = int(np.argmax([_move_violation(cycle, programmed, j) for j in range(len(cycle.moves))]))
        move = cycle.moves[k]
        raise ScenarioError(
            where,
            f"move[{k}].start",
            move.start,
            f"the programmed schedule breaks a window, an order or a precedence by {violation:.6g} s",
        )
    shortest = min(m.bounds[0] if m.bounds else m.duration for m in cycle.moves)
    if cycle.step > shortest / 10.0:
        raise ScenarioError(
            where, "cosim.step", cycle.step, f"must be <= the shortest T / 10 = {shortest / 10:g} s"
        )
    steps = round(cycle.period * cycle.cycles / cycle.step)  # as the master counts them
    if steps > MAX_STEPS:
        raise ScenarioError(
            where, "cycles", cycle.cycles, f"gives {steps} co-simulation steps, at most {MAX_STEPS}"
        )


def _move_violation(cycle: MachineCycle, schedule: Schedule, k: int) -> float:
    """The violation with only move ``k``'s own constraints (to name the culprit)."""
    move = cycle.moves[k]
    start, end = float(schedule.starts[k]), float(schedule.ends[k])
    parts = [move.earliest - start, end - move.latest]
    parts += [float(schedule.ends[before]) - move.lead - start for before in move.after]
    order = cycle.moves_of(move.axis)
    position = order.index(k)
    if position > 0:
        parts.append(float(schedule.ends[order[position - 1]]) - start)
    return max(parts)
