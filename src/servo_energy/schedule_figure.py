"""Grid energy against the offset between two axes, the best offset marked.

At the programmed durations, every move as early as it may
(:func:`servo_energy.schedule.place` with fractions 0) except one, whose fraction sweeps [0, 1]:
it starts from as early to as late as the rest allows, what follows it moving with it.  Drawn
against its offset from the end of the moves it follows (its start where it follows none), with
the exact bus closed form at each point (grid energy, J per cycle, steady state); the best
offset, every move as early as it may (fraction 0) and the schedule found are marked.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ._types import FloatArray
from .bus_cycle import bus_cycle
from .figures import save_figure
from .machine_cycle import MachineCycle, Schedule
from .schedule import ScheduleResult, place

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["OFFSET_POINTS", "draw_offset", "offset_curve", "plot_offset"]

OFFSET_POINTS = 101
"""Fractions evaluated across [0, 1]."""


def offset_curve(
    result: ScheduleResult, move: int, points: int = OFFSET_POINTS
) -> tuple[FloatArray, FloatArray]:
    """``(offsets s, grid energy J per cycle)`` as move ``move`` slides from its earliest to its
    latest start, the programmed durations kept."""
    cycle, durations = result.cycle, result.programmed.schedule.durations
    fractions = np.zeros((points, len(cycle.moves)))
    fractions[:, move] = np.linspace(0.0, 1.0, points)
    starts, _ = place(cycle, durations, fractions)
    energies = np.array([bus_cycle(cycle, Schedule(row, durations)).grid for row in starts])
    return offset(cycle, move, starts, durations), energies


def offset(cycle: MachineCycle, move: int, starts: FloatArray, durations: FloatArray) -> FloatArray:
    """The move's start less the latest end of the moves it follows, s (its start where none);
    ``starts`` (schedules, moves)."""
    before = list(cycle.moves[move].after)
    if not before:
        alone: FloatArray = starts[:, move]
        return alone
    following: FloatArray = starts[:, move] - np.max(starts[:, before] + durations[before], axis=1)
    return following


def plot_offset(
    result: ScheduleResult, move: int, target: Path, curve: tuple[FloatArray, FloatArray]
) -> Path:
    """Draw ``curve``, :func:`offset_curve`'s ``(offsets, energies)``, to ``target`` (PNG); return it."""
    figure, ax = draw_offset(result, move, curve)
    return save_figure(figure, ax, target)


def draw_offset(
    result: ScheduleResult, move: int, curve: tuple[FloatArray, FloatArray]
) -> tuple[Figure, Axes]:
    """The figure of ``curve`` against move ``move``'s offset, not yet written: the best offset, every
    move as early as it may and the schedule found marked (grid energy per cycle, J)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cycle = result.cycle
    offsets, energies = curve
    name = cycle.moves[move].name
    before = " and ".join(cycle.moves[k].name for k in cycle.moves[move].after)
    best = int(np.argmin(energies))
    figure, ax = plt.subplots(figsize=(7.0, 4.4), dpi=130)
    ax.plot(offsets, energies, "-", color="tab:blue", label="bus closed form, the programmed durations")
    ax.plot(offsets[best], energies[best], "o", color="tab:red", label=f"best offset {offsets[best]:.3f} s")
    ax.plot(offsets[0], energies[0], "s", color="0.3", label="every move as early as it may")
    ax.axhline(result.scheduled.bus.grid, color="tab:green", ls="--", label="the schedule found (all free)")
    label = f"start of {name} after the end of {before}, s" if before else f"start of {name}, s"
    ax.set_xlabel(label)
    ax.set_ylabel("grid energy per cycle, J")
    ax.set_title(f"{cycle.name}: grid energy against {name}'s offset", fontsize=10)
    return figure, ax
