"""A motion cycle: forward move, dwell, return move, dwell, repeated (the paper's round trips).

``plan_cycle`` picks the timing (as given, or the minimum-energy T, t1 = t3, or
both, by the closed form) and returns a :class:`Cycle` whose ``at_time(t)``
gives the references.  With ``P = 2 (T + dwell)`` and ``tau = t mod P``::

    tau < T:                 q = q*(tau),                  forward
    T <= tau < T + d:        q = L,                        dwell
    T + d <= tau < 2T + d:   q = L - q*(tau - T - d),      return (v, a mirrored)
    otherwise:               q = 0,                        dwell

After ``round_trips`` periods the axis rests at 0 and the cycle is finished.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ._types import FloatArray
from .coefficients import round_trip
from .energy import report
from .errors import InputError
from .laws import Move, get_law
from .names import TIMINGS, Timing
from .optimize import optimize
from .plant import AxisModel

__all__ = ["Cycle", "CycleSampler", "CycleSettings", "Motion", "Timing", "plan_cycle"]


@dataclass(frozen=True)
class CycleSettings:
    """What to move, and how the timing is chosen.

    Parameters
    ----------
    profile : str        motion law (see :data:`servo_energy.laws.PROFILES`)
    distance : float     L, m or rad
    duration : float     T, s (used by timing "given" and "t1")
    t1 : float | None    acceleration time, s (timing "given", ramp laws; None: t1_ratio T)
    t3 : float           deceleration time, s (timing "given"; 0: as t1)
    timing : Timing      "given", or optimise "T" (t1 = t3 = t1_ratio T), "t1" (at T), "both"
    t1_ratio : float     t1/T for timing "T", and for "given" without t1
    dwell : float        rest after each move, s
    round_trips : int    number of round trips (>= 1)
    """

    profile: str
    distance: float
    duration: float = 1.0
    t1: float | None = None
    t3: float = 0.0
    timing: Timing = "given"
    t1_ratio: float = 1.0 / 3.0
    dwell: float = 0.0
    round_trips: int = 1


@dataclass(frozen=True)
class Cycle:
    """A planned cycle; times in s, positions in the load unit."""

    move: Move
    dwell: float
    round_trips: int
    energy_round_trip: float

    @property
    def period(self) -> float:
        """One round trip with its dwells, ``2 (T + dwell)``, s."""
        return 2.0 * (float(self.move.duration) + self.dwell)

    @property
    def duration(self) -> float:
        """The whole cycle, s."""
        return self.round_trips * self.period

    def at_times(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
        """``(q_ref, v_ref, a_ref, finished)`` at the times ``times`` (s), vectorised."""
        duration, distance = float(self.move.duration), float(self.move.distance)
        tau = times - np.floor(times / self.period) * self.period
        back = tau - duration - self.dwell
        forward = self.move.at_time(tau)  # the law: 0 before its start; q = L, v = a = 0 after T
        backward = self.move.at_time(back)
        returning = back >= 0.0
        finished = times >= self.duration
        q = np.where(returning, distance - backward.q, forward.q)
        v = np.where(returning, -backward.v, forward.v)
        a = np.where(returning, -backward.a, forward.a)
        return np.where(finished, 0.0, q), np.where(finished, 0.0, v), np.where(finished, 0.0, a), finished

    def at_time(self, t: float) -> tuple[float, float, float, bool]:
        """``(q_ref, v_ref, a_ref, finished)`` at time ``t`` (s)."""
        q, v, a, finished = self.at_times(np.array([t], dtype=float))
        return float(q[0]), float(v[0]), float(a[0]), bool(finished[0])


class Motion(Protocol):
    """Anything with references at times: a :class:`Cycle`, a machine axis's motion."""

    def at_times(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
        """``(q_ref, v_ref, a_ref, finished)`` at ``times`` (s)."""
        ...


class CycleSampler:
    """A motion sampled on a communication grid, evaluated ahead in blocks (the same formula).

    ``sample(t)`` returns ``motion.at_time(t)``; when ``t`` continues the grid of the
    last block it is a lookup, otherwise a new block starts at ``t``.
    """

    def __init__(self, cycle: Motion, block: int = 1024) -> None:
        self.cycle, self.block = cycle, block
        self._start, self._step = math.nan, math.nan
        self._values: tuple[list[float], list[float], list[float], list[bool]] = ([], [], [], [])

    def sample(self, t: float, step: float) -> tuple[float, float, float, bool]:
        """The references at ``t``, assuming later samples follow every ``step`` seconds."""
        k = round((t - self._start) / self._step) if step == self._step else -1
        if not (0 <= k < self.block and abs(self._start + k * self._step - t) <= 1e-9 * max(step, abs(t))):
            self._start, self._step, k = t, step, 0
            times = t + step * np.arange(self.block, dtype=float)
            q, v, a, finished = self.cycle.at_times(times)
            self._values = (q.tolist(), v.tolist(), a.tolist(), finished.tolist())
        q_list, v_list, a_list, done = self._values
        return q_list[k], v_list[k], a_list[k], done[k]


def plan_cycle(settings: CycleSettings, axis: AxisModel) -> Cycle:
    """Plan the cycle on ``axis`` (whose coefficients the optimising timings use).

    The optimising timings are the unconstrained optimum of the net round-trip energy, as in
    the paper (closed form where the axis is lossless).  ``energy_round_trip`` is the net
    energy of one round trip, dwells holding the load included (J).

    Raises
    ------
    InputError
        An unknown profile or timing, or a timing the law cannot have.
    """
    if settings.timing not in TIMINGS:
        raise InputError("timing", settings.timing, f"must be one of {', '.join(TIMINGS)}")
    if settings.round_trips < 1:
        raise InputError("round_trips", settings.round_trips, "must be >= 1")
    if not (math.isfinite(settings.dwell) and settings.dwell >= 0.0):
        raise InputError("dwell", settings.dwell, "must be >= 0 s")
    coefficients = round_trip(axis)
    law = get_law(settings.profile, coefficients)
    ramp = law.has_ramp_times
    if settings.timing == "given":
        t1 = (settings.t1_ratio * settings.duration if settings.t1 is None else settings.t1) if ramp else None
        t3 = (settings.t3 or t1) if ramp else None
        move = law.plan(settings.distance, settings.duration, t1, t3)
    else:
        best = optimize(
            axis,
            law,
            settings.distance,
            settings.timing,
            t1_ratio=settings.t1_ratio if ramp and settings.timing == "T" else None,
            duration=settings.duration if settings.timing == "t1" else None,
            constrained=False,
            dwell=settings.dwell,
        )
        move = _scalar(best.move)
    energy = float(report(axis, move, dwell=settings.dwell).energy_round_trip)
    return Cycle(move=move, dwell=settings.dwell, round_trips=settings.round_trips, energy_round_trip=energy)


def _scalar(move: Move) -> Move:
    """The move with plain-float fields (optimisers return 0-d arrays)."""

    def number(value: object) -> float | None:
        return None if value is None else float(value)  # type: ignore[arg-type]

    return Move(move.law, float(move.distance), float(move.duration), number(move.t1), number(move.t3))
