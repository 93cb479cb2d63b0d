"""What ``servo-energy schedule`` and ``run`` (of a machine cycle) report: the three plans side by
side, the savings, a capacitance sweep; the co-simulated plans beside the bus closed form.

Energies are J per cycle (the periodic steady state), powers W, times s, savings also in kWh per
year at the cycle's duty (``duty`` h per year / ``period`` cycles per hour).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from .bus_cycle import BusCycle, bus_cycle, chopper_free_capacity
from .machine_cycle import MachineCycle
from .schedule import Plan, ScheduleResult

__all__ = ["capacitance_sweep", "print_machine_runs", "print_schedule", "schedule_record"]

PLANS = ("programmed", "own_optimum", "scheduled")


def _bus_record(bus: BusCycle) -> dict[str, Any]:
    return {
        "grid_J": bus.grid,
        "chopper_J": bus.chopper,
        "load_J": bus.load,
        "stored_at_start_J": bus.stored,
        "peak_grid_W": bus.peak_grid_power,
        "peak_chopper_W": bus.peak_chopper_power,
        "axes": {
            a.name: {
                "motor_J": a.motor,
                "consumed_J": a.consumed,
                "dc_J": a.dc,
                "rms_torque_Nm": a.rms_torque,
            }
            for a in bus.axes
        },
    }


def _plan_record(cycle: MachineCycle, plan: Plan) -> dict[str, Any]:
    from .schedule import within_rated_torque

    moves = {
        move.name: {"start_s": float(plan.schedule.starts[k]), "T_s": float(plan.schedule.durations[k])}
        for k, move in enumerate(cycle.moves)
    }
    return {
        **_bus_record(plan.bus),
        "within_rated_torque": within_rated_torque(cycle, plan.bus),
        "moves": moves,
    }


def schedule_record(result: ScheduleResult) -> dict[str, Any]:
    """The JSON record of a schedule optimisation."""
    cycle = result.cycle
    return {
        "cycle": cycle.name,
        "machine": cycle.machine.name,
        "period_s": cycle.period,
        "objective": cycle.objective,
        "duty_h_per_year": cycle.duty_hours,
        "storable_energy_J": cycle.machine.bus.storable_energy,
        **{name: _plan_record(cycle, getattr(result, name)) for name in PLANS},
        "saving_against_programmed": result.saving(result.programmed),
        "saving_against_own_optimum": result.saving(result.own_optimum),
        "screened_schedules": result.screened,
        "screen_s": result.screen_seconds,
        "screened_per_s": result.screened / result.screen_seconds if result.screen_seconds > 0 else 0.0,
        "refine_s": result.refine_seconds,
        "exact_evaluations": result.evaluations,
        "shortest_T_s": {m.name: float(result.shortest[k]) for k, m in enumerate(cycle.moves)},
    }


def capacitance_sweep(result: ScheduleResult, capacitances: Sequence[float]) -> list[dict[str, Any]]:
    """Each plan's grid and chopper energy (J per cycle) on the same bus with each capacitance (F),
    and the capacitance at which each plan needs no chopper (F; absent where none suffices)."""
    cycle, rows = result.cycle, []
    for capacitance in capacitances:
        other = cycle.with_bus(capacitance=capacitance)
        row: dict[str, Any] = {"capacitance_F": capacitance}
        for name in PLANS:
            found = bus_cycle(other, getattr(result, name).schedule)
            row[f"{name}_grid_J"], row[f"{name}_chopper_J"] = found.grid, found.chopper
        rows.append(row)
    needed = {}
    for name in PLANS:
        capacity = chopper_free_capacity(cycle, getattr(result, name).schedule)
        if math.isfinite(capacity):
            needed[f"{name}_chopper_free_F"] = cycle.machine.bus.bus.capacitance_storing(capacity)
    return [*rows, needed] if needed else rows


def print_schedule(record: dict[str, Any]) -> None:
    """A human table of :func:`schedule_record`'s output (and a capacitance sweep, if any)."""
    print(f"{record['cycle']}  on  {record['machine']}")
    print(
        f"period {record['period_s']:g} s, minimising {record['objective']}; the capacitor holds "
        f"{record['storable_energy_J']:.4g} J; energies J per cycle"
    )
    axes = "".join(f"{name + ' DC':>9}" for name in record["programmed"]["axes"])
    print(f"{'':<14}{'grid':>10}{'chopper':>10}{'peak grid W':>13}{axes}")
    for name in PLANS:
        plan = record[name]
        axes = "".join(f"{a['dc_J']:>9.2f}" for a in plan["axes"].values())
        energies = f"{plan['grid_J']:>10.2f}{plan['chopper_J']:>10.2f}{plan['peak_grid_W']:>13.1f}"
        print(f"{name:<14}{energies}{axes}")
    for baseline in ("programmed", "own_optimum"):
        s = record[f"saving_against_{baseline}"]
        per_year = f", {s['kWh_per_year']:.1f} kWh per year" if "kWh_per_year" in s else ""
        amount = f"{s['per_cycle']:.2f} {s['unit']} of {s['of']} ({s['percent']:.1f} %)"
        print(f"saving against {baseline}: {amount}{per_year}")
    print("move            programmed (start, T)   scheduled (start, T)")
    for move, scheduled in record["scheduled"]["moves"].items():
        programmed = record["programmed"]["moves"][move]
        print(
            f"{move:<16}{programmed['start_s']:>8.3f} {programmed['T_s']:>6.3f}        "
            f"{scheduled['start_s']:>8.3f} {scheduled['T_s']:>6.3f}"
        )
    print(
        f"screened {record['screened_schedules']} schedules in {record['screen_s']:.2f} s, "
        f"refined by {record['exact_evaluations']} exact closed forms in {record['refine_s']:.2f} s"
    )
    for row in record.get("capacitance_sweep", []):
        print("  " + ", ".join(f"{k} {v:.4g}" for k, v in row.items()))


def percent(deviation: float | None, spec: str = ".3f") -> str:
    """A deviation (%) formatted by ``spec``; ``n/a`` where none is defined (None: a closed form of 0)."""
    return "n/a" if deviation is None else format(deviation, spec)


def print_machine_runs(record: dict[str, Any]) -> None:
    """A human table of a co-simulated machine cycle: per plan, co-simulation beside the closed form."""
    print(f"{record['cycle']}  on  {record['machine']}  (J per cycle, mean over the co-simulated cycles)")
    print(
        f"{'':<12}{'grid':>10}{'closed form':>13}{'dev %':>9}{'chopper':>10}{'closed form':>13}{'dev %':>9}"
    )
    for plan, run in record["runs"].items():
        grid = f"{run['cosim_grid_J']:>10.2f}{run['closed_form_grid_J']:>13.2f}"
        grid += f"{percent(run['grid_deviation_percent']):>9}"
        chopper = f"{run['cosim_chopper_J']:>10.2f}{run['closed_form_chopper_J']:>13.2f}"
        print(f"{plan:<12}{grid}{chopper}{percent(run['chopper_deviation_percent']):>9}")
        residual = run["balance_residual"]
        print(f"{'':<12}energy balance residual {residual:.2g} (relative), {run['cycles']} cycles")
