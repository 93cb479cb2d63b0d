"""The paper's Figures 3, 4, 7, 8 from a sweep: energy against T (or t1), closed form and co-simulation.

The closed form is drawn as a line over the swept range, the co-simulated points as
markers (net, and the Eq. 11 consumed energy), the closed-form optimum and the
co-simulated grid optimum are marked, and, where the scenario carries them, the
paper's theoretical and experimental optima.  Energies per round trip, J; the closed form is the
sweep record's: the net energy of the round trip on the scenario's axis (exact where it is lossy),
its dwells holding the load included, as the co-simulated net energy is.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .coefficients import round_trip
from .energy import report
from .laws import get_law
from .optimize import optimize
from .sweep import SweepResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["draw_sweep", "plot_sweep", "save_figure"]


def plot_sweep(result: SweepResult, target: Path) -> Path:
    """Draw ``result`` to ``target`` (PNG) and return it."""
    figure, ax = draw_sweep(result)
    return save_figure(figure, ax, target, legend_size=7.5)


def draw_sweep(result: SweepResult) -> tuple[Figure, Axes]:
    """The figure of ``result``, not yet written: the closed-form energy per round trip (J) over the
    swept range, each point's co-simulated energies, both optima and the paper's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenario = result.scenario
    axis = scenario.plant.axis()
    law = get_law(scenario.profile, round_trip(axis))
    varied, dwell = scenario.vary, scenario.dwell
    swept = np.array([p.point.duration if varied == "T" else p.point.t1 for p in result.points], dtype=float)
    grid = np.linspace(swept.min(), swept.max(), 400)
    if varied == "T":
        ramp = None if scenario.t1_ratio is None else scenario.t1_ratio * grid
        moves = (
            law.plan(scenario.distance, grid, ramp, ramp)
            if ramp is not None
            else law.plan(scenario.distance, grid)
        )
        best = optimize(
            axis, law, scenario.distance, "T", t1_ratio=scenario.t1_ratio, constrained=False, dwell=dwell
        )
        best_x = float(best.move.duration)
    else:
        assert scenario.duration is not None
        moves = law.plan(scenario.distance, scenario.duration, grid, grid)
        best = optimize(
            axis, law, scenario.distance, "t1", duration=scenario.duration, constrained=False, dwell=dwell
        )
        best_x = float(best.move.t1)  # type: ignore[arg-type]
    curve = np.asarray(report(axis, moves, dwell=dwell).energy_round_trip)

    figure, ax = plt.subplots(figsize=(7.0, 4.4), dpi=130)
    ax.plot(grid, curve, "--", color="0.35", label="closed form")
    cosim = [p.energy_cosim for p in result.points]
    ax.plot(swept, cosim, "o", color="tab:blue", label="co-simulated (net)")
    consumed = [p.energy_consumed for p in result.points]
    if np.max(np.abs(np.subtract(consumed, cosim))) > 1e-3 * np.max(cosim):
        ax.plot(swept, consumed, "o", mfc="none", color="tab:pink", label="co-simulated, Eq. (11) consumed")
    ax.plot(
        [best_x],
        [float(best.energy_round_trip)],
        "*",
        ms=14,
        color="k",
        label=f"closed-form optimum {varied} = {best_x:.3g} s",
    )
    grid_best = int(np.argmin(cosim))  # the first of equals, as the record's optimum
    grid_x = float(swept[grid_best])
    ax.plot(
        [grid_x],
        [cosim[grid_best]],
        "s",
        ms=11,
        mfc="none",
        mec="tab:blue",
        mew=2,
        label=f"co-simulated optimum {varied} = {grid_x:.3g} s",
    )
    paper = scenario.paper
    if paper:
        lo, hi = grid[0], grid[-1]
        for key, style, text in (
            ("optimum", "v", "paper"),
            ("experimental_optimum", "^", "paper, experimental"),
        ):
            x = paper.get(key)
            if x is None:
                continue
            energy = paper.get("energy" if key == "optimum" else "experimental_energy")
            if energy is not None and lo <= x <= hi:
                ax.plot(
                    [x],
                    [energy],
                    style,
                    ms=10,
                    color="tab:red" if key == "optimum" else "tab:orange",
                    label=f"{text}: {varied} = {x:g} s, {energy:g} J",
                )
            else:
                ax.axvline(
                    min(max(x, lo), hi),
                    ls=":",
                    color="tab:red",
                    label=f"{text}: {varied} = {x:g} s" + ("" if lo <= x <= hi else " (outside)"),
                )
    ax.set_xlabel(f"{varied} / s" if varied == "T" else f"t1 = t3 / s  (T = {scenario.duration:g} s)")
    ax.set_ylabel("energy per round trip / J")
    ax.set_title(scenario.name, fontsize=10)
    return figure, ax


def save_figure(figure: Figure, ax: Axes, target: Path, legend_size: float = 8.0) -> Path:
    """Grid and legend on ``ax``, ``figure`` written to ``target`` (PNG, folders made) and closed."""
    import matplotlib.pyplot as plt

    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size)
    figure.tight_layout()
    target.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(target)
    plt.close(figure)
    return target
