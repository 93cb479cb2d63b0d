"""Stream a co-simulated machine cycle to Rerun: one group per axis, the bus, on one timeline.

Entity paths: ``/<plan>/<axis>/position/{reference,actual}``, ``/<plan>/<axis>/current``,
``/<plan>/<axis>/power/{motor,dc_link}``, ``/<plan>/bus/voltage``,
``/<plan>/bus/power/{grid,chopper}``, ``/<plan>/bus/energy/stored``, ``/<plan>/info``, with
``<plan>`` ``programmed`` or ``scheduled``; samples on ``sim_time``.  The blueprint is
``machine_blueprint(plans, axes)`` of ``viz/blueprint.py``.  SI units (m or rad, A, W, V, J).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from .machine_cosim import MachineRun
from .rerun_log import load_blueprint
from .schedule_output import percent

__all__ = ["AXIS_SIGNALS", "BUS_SIGNALS", "log_machine_run", "machine_blueprint"]

# (entity below the axis, plant or planner signal, colour)
AXIS_SIGNALS: tuple[tuple[str, str, tuple[int, int, int]], ...] = (
    ("position/reference", "planner.q_ref", (120, 120, 120)),
    ("position/actual", "plant.q", (31, 119, 180)),
    ("current", "plant.motor_current", (214, 39, 40)),
    ("power/motor", "plant.motor_power", (214, 39, 40)),
    ("power/dc_link", "plant.dc_link_power", (255, 127, 14)),
)
BUS_SIGNALS: tuple[tuple[str, str, tuple[int, int, int]], ...] = (
    ("voltage", "dc_link_voltage", (148, 103, 189)),
    ("power/grid", "grid_power", (255, 127, 14)),
    ("power/chopper", "chopper_power", (140, 86, 75)),
    ("energy/stored", "energy_stored", (44, 160, 44)),
)


def log_machine_run(recording: rr.RecordingStream, plan: str, run: MachineRun) -> None:
    """One co-simulated plan: its facts once, then every axis's and the bus's signals in bulk."""
    record = run.record()
    grid, chopper = (percent(record[f"{name}_deviation_percent"], "+.3f") for name in ("grid", "chopper"))
    facts = (
        f"{run.cycle.name} on {run.cycle.machine.name}, {plan}, {run.cycle.cycles} cycles of "
        f"{run.cycle.period:g} s\n\ngrid {record['cosim_grid_J']:.2f} J per cycle co-simulated, "
        f"{record['closed_form_grid_J']:.2f} J closed form ({grid} %); "
        f"chopper {record['cosim_chopper_J']:.2f} J ({chopper} %)"
    )
    recording.log(f"/{plan}/info", rr.TextDocument(facts, media_type="text/markdown"), static=True)
    time = rr.TimeColumn("sim_time", duration=run.trace.time)
    series = [
        (f"/{plan}/{axis.name}/{path}", f"{axis.name}_{signal}", colour)
        for axis in run.cycle.machine.axes
        for path, signal, colour in AXIS_SIGNALS
    ]
    series += [(f"/{plan}/bus/{path}", f"bus.{signal}", colour) for path, signal, colour in BUS_SIGNALS]
    for path, signal, colour in series:
        recording.log(path, rr.SeriesLines(names=path.rsplit("/", 1)[-1], colors=[colour]), static=True)
        recording.send_columns(path, indexes=[time], columns=rr.Scalars.columns(scalars=run.trace[signal]))


def machine_blueprint(path: Path | None, plans: Sequence[str], axes: Sequence[str]) -> rrb.Blueprint:
    """The blueprint file's ``machine_blueprint(plans, axes)`` (default ``viz/blueprint.py``)."""
    return load_blueprint(path, "machine_blueprint", "plans, axes")(list(plans), list(axes))
