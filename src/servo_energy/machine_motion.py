"""One axis's motion over a machine cycle: its moves at their start times, resting between them.

With ``tau = t mod period``, the axis at ``tau`` is inside at most one move ``j`` (start ``s_j``,
law ``q*_j`` over ``|L_j|``, direction ``d_j``, from ``q_j``)::

    s_j <= tau < s_j + T_j:   q = q_j + d_j q*_j(tau - s_j),   v = d_j v*_j,   a = d_j a*_j
    otherwise:                q = where its last move ended (0 before the first), v = a = 0

The moves chain (the first from 0, each from where the one before ended, the last back at 0), so
every period starts and ends at rest at 0.  After ``cycles`` periods the axis rests at 0 and the
motion is finished.  The AxisSchedule FMU samples this (``fmu_src/servo_axis_schedule.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._types import FloatArray
from .bus_cycle import PlacedMove
from .errors import InputError

__all__ = ["AxisMotion"]


@dataclass(frozen=True)
class AxisMotion:
    """An axis's moves in one period (s), repeated ``cycles`` times."""

    moves: tuple[PlacedMove, ...]
    period: float
    cycles: int

    @classmethod
    def of(cls, moves: Sequence[PlacedMove], period: float, cycles: int) -> AxisMotion:
        """The motion of ``moves`` (sorted by start): the first from 0, each from where the one
        before ended, the last back at 0, so that every period starts and ends at rest at 0.

        Raises
        ------
        InputError
            A move starts before 0 or before the one it follows ends, starts away from where the
            axis stands, the last does not end at 0, or ends after the period; the period is not
            a finite number > 0 s.
        """
        if not (math.isfinite(period) and period > 0.0):
            raise InputError("period", period, "must be a finite number > 0 s")
        ordered = tuple(sorted(moves, key=lambda m: m.start))
        previous, position = 0.0, 0.0
        scale = max((float(m.move.distance) for m in ordered), default=1.0)
        for k, move in enumerate(ordered):
            name = f"move{k + 1}"
            if move.start < previous - 1e-12 * period:
                why = "the move before ends" if k else "the period starts"
                raise InputError(f"{name}.start", move.start, f"must be >= {previous} s ({why})")
            if abs(move.origin - position) > 1e-12 * scale:
                raise InputError(f"{name}.origin", move.origin, f"must be {position} (where the axis stands)")
            previous, position = move.end, move.origin + move.direction * float(move.move.distance)
        if abs(position) > 1e-12 * scale:
            last = ordered[-1]
            raise InputError(
                f"move{len(ordered)}.distance",
                last.direction * float(last.move.distance),
                f"ends the period at {position:.6g}, not 0: the moves' distances must sum to 0",
            )
        if previous > period * (1.0 + 1e-12):
            raise InputError("period", period, f"must be >= {previous} s: the last move's end")
        if cycles < 1:
            raise InputError("cycles", cycles, "must be >= 1")
        return cls(ordered, period, cycles)

    @property
    def duration(self) -> float:
        """All cycles, s."""
        return self.cycles * self.period

    def at_times(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
        """``(q_ref, v_ref, a_ref, finished)`` at the times ``times`` (s), vectorised."""
        tau = times - np.floor(times / self.period) * self.period
        q, v, a = np.zeros_like(tau), np.zeros_like(tau), np.zeros_like(tau)
        for placed in self.moves:  # a later move's references replace an earlier one's
            started = tau >= placed.start
            kin = placed.move.at_time(np.where(started, tau - placed.start, 0.0))  # after T: L, 0, 0
            q = np.where(started, placed.origin + placed.direction * kin.q, q)
            v = np.where(started, placed.direction * kin.v, v)
            a = np.where(started, placed.direction * kin.a, a)
        finished = times >= self.duration
        return np.where(finished, 0.0, q), np.where(finished, 0.0, v), np.where(finished, 0.0, a), finished

    def at_time(self, t: float) -> tuple[float, float, float, bool]:
        """``(q_ref, v_ref, a_ref, finished)`` at time ``t`` (s)."""
        q, v, a, finished = self.at_times(np.array([t], dtype=float))
        return float(q[0]), float(v[0]), float(a[0]), bool(finished[0])
