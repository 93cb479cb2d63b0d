"""Minimum-energy timing by search, for what the closed-form optimum does not cover.

The paper's optimum (:mod:`servo_energy.optimize`) minimises the ``net`` energy of a lossless
axis by solving ``dE/dT = 0``.  A lossy transmission, an unbalanced load or another
regeneration policy (``consumed``, ``efficiency``, ``bus``) makes the round trip's energy
piecewise (:mod:`servo_energy.regeneration`), so here it is minimised numerically, every plant
of a sweep at once:

- along T (log scale) or the ramp fraction ``rho = t1/T``: a grid of ``GRID`` points over the
  bracket, then golden-section search between the best grid point's neighbours
  (``GOLDEN_STEPS`` steps: the bracket shrinks to ``0.618^GOLDEN_STEPS`` of a grid cell);
- both: coordinate descent, ``ROUNDS`` alternations of the two.

The bracket in T is ``[T0 / SPAN, T0 * SPAN]`` around the lossless net optimum ``T0``, cut at
``max_duration``.  Infeasible timings (the motor's ``max_speed``, ``max_torque``,
``rated_torque``) cost ``inf``, so the search returns the best feasible timing, which lies on
the feasibility boundary when the limits bind.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ._types import FloatArray, Real
from .coefficients import round_trip
from .energy import cycle_peaks
from .errors import InputError
from .laws import MotionLaw, Move, ThreePhaseLaw
from .piecewise import sweep_shape
from .plant import AxisModel
from .regeneration import BusModel, Policy, cycle_energy

__all__ = ["GOLDEN_STEPS", "GRID", "ROUNDS", "SPAN", "Objective", "searched_timing"]

GRID = 12
"""Grid points per search direction."""

GOLDEN_STEPS = 32
"""Golden-section steps after the grid: 0.618^32 = 2e-7 of a grid cell (the energy, flat at its
minimum, is then exact to ~1e-14)."""

ROUNDS = 3
"""Coordinate-descent rounds (T, then rho) for mode "both"."""

SPAN = 8.0
"""The T bracket spans T0 / SPAN to T0 * SPAN around the lossless net optimum."""

_RHO = (5e-3, 0.5)
_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class Objective:
    """The round trip's energy under a policy, ``inf`` where infeasible (J per round trip)."""

    axis: AxisModel
    law: MotionLaw
    distance: Real
    policy: Policy
    bus: BusModel
    dwell: Real
    constrained: bool

    def plan(self, duration: FloatArray, rho: FloatArray | None) -> Move:
        """The move of ``law`` at T = ``duration`` and ``t1 = t3 = rho T`` (``rho`` None: a law
        without ramp times; the optimiser refuses a ramp fraction for one before the search)."""
        if rho is None:
            return self.law.plan(self.distance, duration)
        ramp = np.asarray(rho) * duration
        return self.law.plan(self.distance, duration, ramp, ramp)

    def __call__(self, duration: FloatArray, rho: FloatArray | None) -> FloatArray:
        move = self.plan(duration, rho)
        cycle = cycle_energy(self.axis, move, self.dwell)
        energy = cycle.priced(self.policy, self.bus)
        if self.constrained and self.axis.has_limits:
            feasible = cycle_peaks(self.axis, move, cycle).feasible(self.axis)
            energy = np.where(feasible, energy, np.inf)
        return energy


def searched_timing(
    objective: Objective,
    mode: str,
    *,
    t1_ratio: Real | None,
    duration: Real | None,
    max_duration: Real | None,
) -> Move:
    """The least-energy move of mode "T" (at ``t1_ratio``), "t1" (at ``duration``) or "both"."""
    law = objective.law
    shape = sweep_shape(objective.axis, objective.distance)
    if mode == "t1":
        assert duration is not None
        fixed = np.broadcast_to(np.asarray(duration, dtype=float), shape)
        rho = _along_rho(objective, fixed, shape)
        return objective.plan(fixed, rho)
    start = _start_duration(objective, law, t1_ratio, shape)
    top = start * SPAN if max_duration is None else np.minimum(start * SPAN, max_duration)
    bottom = np.minimum(start / SPAN, top / SPAN)
    if mode == "T":
        ratio = None if t1_ratio is None else np.broadcast_to(np.asarray(t1_ratio, dtype=float), shape)
        return objective.plan(_along_duration(objective, ratio, bottom, top), ratio)
    if not isinstance(law, ThreePhaseLaw):
        raise InputError("vary", mode, f"profile '{law.name}' has no ramp time; vary T")
    rho = np.full(shape, 1.0 / 3.0)
    for _ in range(ROUNDS):
        found = _along_duration(objective, rho, bottom, top)
        rho = _along_rho(objective, found, shape)
    return objective.plan(found, rho)


def _start_duration(
    objective: Objective, law: MotionLaw, t1_ratio: Real | None, shape: tuple[int, ...]
) -> FloatArray:
    """``T0``: the closed-form net optimum of the same axis made lossless (its ``c4 = 0``: 1 s)."""
    from .optimize import optimal_duration

    lossless = replace(objective.axis, efficiency=1.0, unbalance_torque=0.0)
    rho = t1_ratio if t1_ratio is not None or not law.has_ramp_times else 1.0 / 3.0
    found = optimal_duration(round_trip(lossless), law, objective.distance, rho)
    return np.broadcast_to(np.where(np.isfinite(found), found, 1.0), shape).astype(float)


def _along_duration(
    objective: Objective, rho: FloatArray | None, lo: FloatArray, hi: FloatArray
) -> FloatArray:
    return _minimise(lambda t: objective(t, rho), lo, hi, geometric=True)


def _along_rho(objective: Objective, duration: FloatArray, shape: tuple[int, ...]) -> FloatArray:
    lo, hi = np.full(shape, _RHO[0]), np.full(shape, _RHO[1])
    return _minimise(lambda r: objective(duration, r), lo, hi, geometric=False)


def _minimise(
    f: Callable[[FloatArray], FloatArray], lo: FloatArray, hi: FloatArray, *, geometric: bool
) -> FloatArray:
    """Element-wise minimiser of ``f`` on ``[lo, hi]``: a grid, then golden section around its best."""
    steps = np.linspace(0.0, 1.0, GRID).reshape((-1,) + (1,) * np.ndim(lo))
    grid = lo * (hi / lo) ** steps if geometric else lo + (hi - lo) * steps
    values = np.stack([f(x) for x in grid])
    best = np.argmin(values, axis=0)
    pick = np.take_along_axis
    a = pick(grid, np.maximum(best - 1, 0)[None], axis=0)[0]
    b = pick(grid, np.minimum(best + 1, GRID - 1)[None], axis=0)[0]
    grid_best, grid_value = pick(grid, best[None], axis=0)[0], pick(values, best[None], axis=0)[0]
    if geometric:
        a, b = np.log(a), np.log(b)

    def at(x: FloatArray) -> FloatArray:
        return f(np.exp(x) if geometric else x)

    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = at(c), at(d)
    for _ in range(GOLDEN_STEPS):
        left = fc <= fd  # the minimum lies in [a, d]
        a, b = np.where(left, a, c), np.where(left, d, b)
        c_new = np.where(left, b - _GOLDEN * (b - a), d)
        d_new = np.where(left, c, a + _GOLDEN * (b - a))
        moved = np.where(left, c_new, d_new)
        f_moved = at(moved)
        fc, fd = np.where(left, f_moved, fd), np.where(left, fc, f_moved)
        c, d = c_new, d_new
    x = np.where(fc <= fd, c, d)
    fx = np.minimum(fc, fd)
    found = np.exp(x) if geometric else x
    result: FloatArray = np.where(fx <= grid_value, found, grid_best)
    return result
