"""The schedule optimiser: when each axis moves, and how fast, for the least grid energy.

A schedule is every move's start and duration.  Parametrised by fractions ``f_j`` in [0, 1],
each move starts ``f_j`` of the way from its earliest start (its window, the moves it follows
less their ``lead``, its axis's previous move) to its latest (the same backwards from the
period), so every grid point keeps every window, order and precedence.

1. **Durations**: a move with ``bounds`` may take any T in them that its axis's limits allow
   (peak torque, peak speed; the shortest allowed T by bisection).  Each starts at its *own
   optimum*: the T minimising ``int_0^T d dt - d_hold T``, what it costs its axis to move rather
   than hold, as a single-axis tool would choose it; where those do not fit in the period, all
   are shortened towards their shortest in one proportion (:func:`fitted`).
2. **Screen** (vectorised): a grid of fractions (``max_schedules`` of them) evaluated on
   ``SCREEN_CELLS`` cells per period: each move's DC energy per cell (exact, from its
   interpolant) shifted to its start cell, summed over the axes, and the capacitor scanned over
   the cells for two periods (the second is the steady state's estimate).
3. **Refinement**: the best ``REFINED`` screen schedules by the exact closed form
   (:mod:`servo_energy.bus_cycle`), then coordinate search over every fraction and free
   duration on the exact closed form, the step halving when no coordinate improves.

Reported beside it: the program as written (in the shipped cycle: every axis moving as soon as
it may, at the programmer's times), each move at its own optimum, and the schedule found.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ._types import BoolArray, FloatArray
from .bus_cycle import AxisTimeline, BusCycle, PlacedMove, bus_cycle, bus_power, placed_moves
from .energy import Peaks, motor_peaks
from .errors import InputError
from .machine_cycle import MachineCycle, Schedule

__all__ = ["MAX_SCHEDULES", "Plan", "ScheduleResult", "optimise_schedule", "screen", "within_rated_torque"]

MAX_SCHEDULES = 10_000_000
"""Screened schedules at most."""

SCREEN_CELLS = 256
"""Cells per period in the screen."""

CHUNK = 4096
"""Schedules screened at once (memory: a few (cells x CHUNK) arrays)."""

REFINED = 4
"""Screen schedules refined exactly."""

REFINE_SWEEPS = 24
"""Coordinate-search sweeps at most (the step halves after a sweep without gain)."""

FINAL_STEP = 1.0 / 512.0
"""The coordinate search's last step, a fraction of each coordinate's range: it stops below it."""


@dataclass(frozen=True)
class Plan:
    """A schedule with its exact bus closed form."""

    schedule: Schedule
    bus: BusCycle


@dataclass(frozen=True)
class ScheduleResult:
    """The optimiser's answer beside the two baselines, and what it took.

    Attributes
    ----------
    programmed, own_optimum, scheduled : Plan
    shortest : FloatArray      the shortest duration each move's axis limits allow, s
    screened : int             schedules in the screen's grid
    screen_seconds, refine_seconds : float
    evaluations : int          exact closed forms evaluated in the refinement
    fractions : FloatArray     the scheduled plan's fractions (see :func:`place`)
    """

    cycle: MachineCycle
    programmed: Plan
    own_optimum: Plan
    scheduled: Plan
    shortest: FloatArray
    screened: int
    screen_seconds: float
    refine_seconds: float
    evaluations: int
    fractions: FloatArray

    def saving(self, baseline: Plan) -> dict[str, float | str]:
        """The scheduled plan's saving against ``baseline`` in the objective's unit (J per cycle, or W
        of peak grid power) and in %; for an energy, also in kWh per year at the cycle's duty."""
        objective = self.cycle.objective
        before, after = baseline.bus.objective(objective), self.scheduled.bus.objective(objective)
        saved = before - after
        record: dict[str, float | str] = {
            "of": objective,
            "unit": "W" if objective == "peak" else "J per cycle",
            "per_cycle": saved,
            "percent": 100.0 * saved / before if before else 0.0,
        }
        if objective != "peak":
            cycles_per_year = self.cycle.duty_hours * 3600.0 / self.cycle.period
            record["kWh_per_year"] = saved * cycles_per_year / 3.6e6
        return record


def shortest_durations(cycle: MachineCycle) -> FloatArray:
    """Each move's shortest T its axis's peak torque and speed allow (its lower bound where looser), s.

    Raises
    ------
    InputError
        A move's limits allow no T within its bounds."""
    out = np.empty(len(cycle.moves))
    for k, move in enumerate(cycle.moves):
        low = move.bounds[0] if move.bounds else move.duration
        if move.bounds is None or _allowed(cycle, k, low):
            out[k] = low
            continue
        high = move.bounds[1]
        if not _allowed(cycle, k, high):
            axis = cycle.machine.axes[move.axis].name
            reason = f"axis {axis}'s peak torque and speed allow no T up to {high} s"
            raise InputError(f"move {move.name}.bounds", list(move.bounds), reason)
        for _ in range(50):
            middle = 0.5 * (low + high)
            low, high = (low, middle) if _allowed(cycle, k, middle) else (middle, high)
        out[k] = high
    return out


def _allowed(cycle: MachineCycle, k: int, duration: float) -> bool:
    """Whether move ``k`` in ``duration`` s keeps its axis's peak torque and speed (not the RMS:
    that is the whole cycle's)."""
    model = cycle.machine.axes[cycle.moves[k].axis].model()
    peaks = motor_peaks(model, cycle.moves[k].move(duration, model))
    return bool(Peaks(peaks.torque, peaks.speed).feasible(model))


def own_optimum(cycle: MachineCycle, shortest: FloatArray) -> FloatArray:
    """Each free move's T minimising ``int_0^T d dt - d_hold T`` on its own axis, s (the fixed
    ones keep theirs)."""
    from scipy.optimize import minimize_scalar

    durations = cycle.programmed.durations.copy()
    origins = [placed.origin for placed in placed_moves(cycle, cycle.programmed)]
    for k, move in enumerate(cycle.moves):
        if move.bounds is not None:
            best = minimize_scalar(
                _move_cost,
                bounds=(float(shortest[k]), move.bounds[1]),
                args=(cycle, k, origins[k]),
                method="bounded",
            )
            durations[k] = float(best.x)
    return durations


def _move_cost(duration: float, cycle: MachineCycle, k: int, origin: float) -> float:
    """``int_0^T d dt - d_hold T``: the DC energy move ``k`` costs its axis beyond holding still, J."""
    move = cycle.moves[k]
    spec = cycle.machine.axes[move.axis]
    model = spec.model()
    placed = PlacedMove(move.move(duration, model), move.direction, origin, 0.0)
    timeline = AxisTimeline(spec.name, model, spec.inverter_efficiency, [placed])
    hold = float(timeline.holds[-1]) / spec.inverter_efficiency
    moving = float(bus_power([timeline], duration).cumulative(np.array([duration]))[0])
    return moving - hold * duration


def within_rated_torque(cycle: MachineCycle, bus: BusCycle) -> bool:
    """Whether every axis's RMS torque over the cycle keeps its motor's rated torque (where given)."""
    return not _over_rated_torque(cycle, bus)


def _over_rated_torque(cycle: MachineCycle, bus: BusCycle) -> list[tuple[str, float, float]]:
    """``(axis, RMS torque, rated torque)`` of each axis whose RMS torque over the cycle exceeds
    its motor's rated torque, N m."""
    return [
        (spec.name, axis.rms_torque, limit)
        for spec, axis in zip(cycle.machine.axes, bus.axes, strict=True)
        if (limit := spec.plant.motor.rated_torque) is not None and axis.rms_torque > limit * (1.0 + 1e-12)
    ]


def fitted(cycle: MachineCycle, shortest: FloatArray, durations: FloatArray) -> FloatArray:
    """``durations`` where every move as early as it may fits the period; else each free one
    shortened in proportion, ``T_min + lambda (T - T_min)`` with the largest lambda that fits.

    Raises
    ------
    InputError
        Not even the shortest durations fit."""
    zeros = np.zeros(len(cycle.moves))
    free = np.array([m.bounds is not None for m in cycle.moves])
    low = np.where(free, shortest, durations)

    def fits(fraction: float) -> bool:
        return bool(place(cycle, low + fraction * (durations - low), zeros)[1])

    if fits(1.0):
        return durations
    if not fits(0.0):
        raise InputError("period", cycle.period, "not even the shortest moves the limits allow fit in it")
    lo, hi = 0.0, 1.0
    for _ in range(50):
        lo, hi = ((lo + hi) / 2, hi) if fits((lo + hi) / 2) else (lo, (lo + hi) / 2)
    result: FloatArray = low + lo * (durations - low)
    return result


def place(cycle: MachineCycle, durations: FloatArray, fractions: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Starts of the schedules given by ``fractions`` (..., moves) at ``durations``, and which fit.

    Forward: the earliest start of move j given the starts before it; backward: its latest
    start given the period, its window and the latest starts of what follows it."""
    n = len(cycle.moves)
    latest = np.array([m.latest for m in cycle.moves]) - durations
    for k in reversed(range(n)):  # what follows k was listed after it
        move = cycle.moves[k]
        for before in move.after:
            latest[before] = min(latest[before], latest[k] + move.lead - durations[before])
        order = cycle.moves_of(move.axis)
        position = order.index(k)
        if position > 0:
            previous = order[position - 1]
            latest[previous] = min(latest[previous], latest[k] - durations[previous])
    starts = np.zeros(np.shape(fractions))
    for k, move in enumerate(cycle.moves):
        earliest = np.full(np.shape(fractions)[:-1], move.earliest)
        for before in move.after:
            earliest = np.maximum(earliest, starts[..., before] + durations[before] - move.lead)
        order = cycle.moves_of(move.axis)
        position = order.index(k)
        if position > 0:
            previous = order[position - 1]
            earliest = np.maximum(earliest, starts[..., previous] + durations[previous])
        starts[..., k] = earliest + fractions[..., k] * np.maximum(latest[k] - earliest, 0.0)
    fits = cycle.feasible(Schedule(starts, np.broadcast_to(durations, np.shape(starts))))
    return starts, fits


def _grid(count: int, moves: int, limit: int) -> FloatArray:
    """Fractions of a product grid of at most ``limit`` points (values per move as equal as can be)."""
    per = max(1, int(math.floor(limit ** (1.0 / moves) + 1e-9)))
    sizes = [per] * moves
    for k in range(moves):
        if math.prod(sizes) // per * (per + 1) <= limit:
            sizes[k] = per + 1
    axes = [np.linspace(0.0, 1.0, s) if s > 1 else np.array([0.0]) for s in sizes]
    index = np.arange(min(count, math.prod(sizes)))
    return np.stack([axes[k][i] for k, i in enumerate(np.unravel_index(index, sizes))], axis=-1)


def _blocks(
    cycle: MachineCycle, durations: FloatArray, h: float
) -> tuple[list[FloatArray], list[FloatArray]]:
    """Each move's DC energy per cell from a cell edge (J; its last cell finished holding), and each
    axis's holding DC energy per cell in each of its rests (J)."""
    blocks, holds = [], []
    placed = placed_moves(cycle, Schedule(np.zeros(len(cycle.moves)), durations))
    for axis_index, spec in enumerate(cycle.machine.axes):
        mine = [placed[k] for k in cycle.moves_of(axis_index)]
        rests = AxisTimeline(spec.name, spec.model(), spec.inverter_efficiency, mine)
        holds.append(rests.holds / spec.inverter_efficiency * h)
    for k, move in enumerate(cycle.moves):
        spec = cycle.machine.axes[move.axis]
        cells = int(math.ceil(durations[k] / h - 1e-9))
        timeline = AxisTimeline(spec.name, spec.model(), spec.inverter_efficiency, [placed[k]])
        edges = np.arange(cells + 1, dtype=float) * h
        blocks.append(np.diff(bus_power([timeline], cells * h).cumulative(edges)))
    return blocks, holds


def screen(
    cycle: MachineCycle, durations: FloatArray, max_schedules: int, cells: int = SCREEN_CELLS
) -> tuple[FloatArray, FloatArray, int]:
    """``(fractions, objective)`` of the grid's best schedules (sorted, best first) and the grid's size.

    The bus per cell: each axis holds in its rests (a running sum of its level changes) and
    makes its moves from their start cells (starts rounded to a cell); the capacitor is scanned
    cell by cell over two periods (:func:`_scan_cells`)."""
    if not 1 <= max_schedules <= MAX_SCHEDULES:
        raise InputError("schedules", max_schedules, f"must be in [1, {MAX_SCHEDULES}]")
    n, h = len(cycle.moves), cycle.period / cells
    blocks, holds = _blocks(cycle, durations, h)
    fractions = _grid(max_schedules, n, max_schedules)
    best_f, best_value = np.empty((0, n)), np.empty(0)
    for begin in range(0, len(fractions), CHUNK):
        part = fractions[begin : begin + CHUNK]
        starts, fits = place(cycle, durations, part)
        part, starts = part[fits], starts[fits]
        if not len(part):
            continue
        first = _start_cells(starts, h, cells, blocks)
        value = _cell_objective(cycle, _cell_bus(cycle, blocks, holds, first, cells), h)
        merged_f, merged_v = np.concatenate([best_f, part]), np.concatenate([best_value, value])
        keep = np.argsort(merged_v, kind="stable")[: REFINED * 8]
        best_f, best_value = merged_f[keep], merged_v[keep]
    return best_f, best_value, len(fractions)


def _start_cells(starts: FloatArray, h: float, cells: int, blocks: list[FloatArray]) -> np.ndarray:
    """Each move's start cell (schedules, moves): its start (s) rounded to a cell of ``h`` s, no
    later than its block (:func:`_blocks`) allows within the ``cells`` of the period."""
    lengths = np.array([len(block) for block in blocks])
    first: np.ndarray = np.minimum(np.rint(starts / h).astype(int), cells - lengths)
    return first


def _cell_bus(
    cycle: MachineCycle, blocks: list[FloatArray], holds: list[FloatArray], first: np.ndarray, cells: int
) -> FloatArray:
    """The bus's DC energy per cell, (cells, schedules), J, for moves starting at the cells ``first``.

    An axis holds ``hold_0`` and each of its moves adds, from its start cell on, its block less
    the hold it replaces, then the change of hold after it: a fixed vector whose window
    ``[cells - first, 2 cells - first)`` is the move's contribution, gathered for every schedule."""
    bus = np.full((len(first), cells), sum(float(hold[0]) for hold in holds), dtype=np.float32)
    for axis_index in range(len(cycle.machine.axes)):
        hold = holds[axis_index]
        for rest, k in enumerate(cycle.moves_of(axis_index)):
            change = np.full(cells, hold[rest + 1] - hold[rest])
            padded = np.concatenate([np.zeros(cells), blocks[k] - hold[rest], change]).astype(np.float32)
            bus += sliding_window_view(padded, cells)[cells - first[:, k]]
    transposed: FloatArray = np.ascontiguousarray(bus.T)
    return transposed


def _cell_objective(cycle: MachineCycle, bus: FloatArray, h: float) -> FloatArray:
    """The objective of each schedule (column) of ``bus``'s cell energies."""
    machine_bus = cycle.machine.bus
    if machine_bus.supply == "regenerative":
        return _regenerative(bus, machine_bus.supply_efficiency, cycle.objective, h)
    return _scan_cells(bus, machine_bus.storable_energy, cycle.objective, h)


def _scan_cells(bus: FloatArray, capacity: float, objective: str, h: float) -> FloatArray:
    """The capacitor over the cells, two periods from empty; the second period's objective.

    Per cell of energy ``x``: ``y = E - x``; the grid supplies ``max(-y, 0)``, the chopper burns
    ``max(y - E_max, 0)`` and ``E`` becomes ``clip(y, 0, E_max)``."""
    stored = np.zeros(bus.shape[1])
    y, part = np.empty_like(stored), np.empty_like(stored)
    total, peak = np.zeros_like(stored), np.zeros_like(stored)
    for energy in bus:  # the first period: only where the capacitor stands
        np.subtract(stored, energy, out=y)
        np.clip(y, 0.0, capacity, out=stored)
    for energy in bus:
        np.subtract(stored, energy, out=y)
        if objective == "chopper":
            np.subtract(y, capacity, out=part)
        else:
            np.negative(y, out=part)
        np.maximum(part, 0.0, out=part)
        total += part
        if objective == "peak":
            np.maximum(peak, part, out=peak)
        np.clip(y, 0.0, capacity, out=stored)
    result: FloatArray = peak / h if objective == "peak" else total
    return result


def _regenerative(bus: FloatArray, eta: float, objective: str, h: float) -> FloatArray:
    """A regenerative supply per cell: drawn / eta_s - eta_s returned."""
    drawn, returned = np.maximum(bus, 0.0), np.maximum(-bus, 0.0)
    values = {
        "grid": np.sum(drawn, axis=0) / eta - eta * np.sum(returned, axis=0),
        "chopper": np.zeros(bus.shape[1]),
        "peak": np.max(drawn, axis=0) / (eta * h),
    }
    result: FloatArray = values[objective]
    return result


def optimise_schedule(cycle: MachineCycle, max_schedules: int = 1_000_000) -> ScheduleResult:
    """Screen ``max_schedules`` schedules, refine the best exactly, and report beside the baselines.

    Raises
    ------
    InputError
        No schedule tried keeps every axis's RMS torque within its motor's rated torque."""
    shortest = shortest_durations(cycle)
    programmed = Plan(cycle.programmed, bus_cycle(cycle, cycle.programmed))
    own = fitted(cycle, shortest, own_optimum(cycle, shortest))
    own_schedule = Schedule(place(cycle, own, np.zeros(len(cycle.moves)))[0], own)
    own_plan = Plan(own_schedule, bus_cycle(cycle, own_schedule))
    began = time.perf_counter()
    fractions, _, screened = screen(cycle, own, max_schedules)
    screened_at = time.perf_counter()
    free = [k for k, m in enumerate(cycle.moves) if m.bounds is not None]
    low = np.array([shortest[k] for k in free])
    high = np.array([cycle.moves[k].bounds[1] for k in free])  # type: ignore[index]
    evaluations = 0

    def exact(f: FloatArray, durations: FloatArray) -> tuple[float, Plan | None]:
        nonlocal evaluations
        starts, fits = place(cycle, durations, f)
        if not bool(fits):
            return math.inf, None
        evaluations += 1
        plan = Plan(Schedule(starts, durations), bus_cycle(cycle, Schedule(starts, durations)))
        if not within_rated_torque(cycle, plan.bus):
            return math.inf, None
        return plan.bus.objective(cycle.objective), plan

    starting_points = [*fractions[:REFINED], np.zeros(len(cycle.moves))]  # and the own optimum's
    candidates = [(*exact(f, own), f, own) for f in starting_points]
    value, plan, f, durations = min(candidates, key=lambda c: c[0])
    step = 0.25
    for _ in range(REFINE_SWEEPS):
        improved = False
        for coordinate in range(len(cycle.moves) + len(free)):
            for sign in (1.0, -1.0):
                f_try, d_try = f.copy(), durations.copy()
                if coordinate < len(cycle.moves):
                    f_try[coordinate] = min(1.0, max(0.0, f_try[coordinate] + sign * step))
                else:
                    j = coordinate - len(cycle.moves)
                    k = free[j]
                    d_try[k] = min(high[j], max(low[j], d_try[k] + sign * step * (high[j] - low[j])))
                trial, trial_plan = exact(f_try, d_try)
                if trial < (value - 1e-12 * abs(value) if math.isfinite(value) else math.inf):
                    value, plan, f, durations, improved = trial, trial_plan, f_try, d_try, True
                    break
        if not improved:
            step *= 0.5
            if step < FINAL_STEP:
                break
    if plan is None:
        axis, rms, rated = _over_rated_torque(cycle, own_plan.bus)[0]
        reason = (
            f"no schedule tried keeps axis {axis}'s RMS torque under it ({rms:.6g} N m with every move at"
            " its own optimum)"
        )
        raise InputError(f"axis {axis} motor.rated_torque", rated, reason)
    return ScheduleResult(
        cycle=cycle,
        programmed=programmed,
        own_optimum=own_plan,
        scheduled=plan,
        fractions=f,
        shortest=shortest,
        screened=screened,
        screen_seconds=screened_at - began,
        refine_seconds=time.perf_counter() - screened_at,
        evaluations=evaluations,
    )
