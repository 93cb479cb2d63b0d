"""The ``servo-energy`` command line.

Every command prints a short human table, or one JSON object with ``--json``.
A user's mistake (bad argument, bad plant file) prints one line on stderr and
exits with status 2; nothing is written.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from . import __version__, interrupts, shipped
from .coefficients import round_trip
from .design import CLOSED_FORM_KEYS
from .drive.parameters import record_values
from .energy import report
from .errors import BuildError, FmuError, InputError
from .laws import PROFILES, get_law
from .machine_cycle import OBJECTIVES
from .optimize import MODES, optimize
from .output import optimum_record, print_records, report_record, reproduction_records
from .plant_record import load_plant
from .regeneration import NET, BusModel, Policy
from .reproduction import default_plants_dir, reproduce
from .schedule import MAX_SCHEDULES

if TYPE_CHECKING:
    from .machine_cycle import MachineCycle
    from .rerun_log import RerunStream
    from .scenario import Scenario
    from .sweep import PointResult

__all__ = ["main"]

USAGE_ERROR = 2
INTERRUPTED = 130  # 128 + SIGINT, as shells report Ctrl-C


def default_fmus() -> Path:
    """Where the FMUs are built by default: the user's cache (absolute, so Dask workers agree)."""
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return (cache / "servo-energy" / "fmus").absolute()


DEFAULT_FMUS = default_fmus()


def _positive(text: str) -> float:
    """An argument that must be a finite number > 0 (argparse names the flag in its error)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number > 0")
    return value


def _count(most: int) -> Callable[[str], int]:
    """An argument that must be a whole number in 1..``most`` (the bound is in the message)."""

    def parse(text: str) -> int:
        if not text.isdigit() or not 1 <= int(text) <= most:
            raise argparse.ArgumentTypeError(f"{text!r}: must be a whole number from 1 to {most}")
        return int(text)

    return parse


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message}\n")


def _policy(text: str) -> Policy:
    """A ``--regeneration`` argument: net, consumed, efficiency:RHO or bus."""
    try:
        return Policy.parse(text)
    except InputError as error:
        raise argparse.ArgumentTypeError(f"{text!r}: {error.reason}") from None


def _non_negative(text: str) -> float:
    """An argument that must be a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number >= 0")
    return value


def _add_cycle_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--regeneration",
        type=_policy,
        default=NET,
        metavar="POLICY",
        help="what regenerated energy is worth: net (recovered, default), consumed (Eq. 11, burnt), "
        "efficiency:RHO (a fraction RHO recovered) or bus (the DC bus's capacitor and chopper, "
        "from the record's [drive] and [dc_bus])",
    )
    parser.add_argument(
        "--dwell",
        type=_non_negative,
        default=0.0,
        help="rest after each move, s (holding current, RMS torque)",
    )


def _add_move_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("plant", type=Path, help="plant record (TOML), e.g. plants/cartesian_axis.toml")
    parser.add_argument("--profile", required=True, choices=PROFILES, help="motion law")
    parser.add_argument("--distance", required=True, type=_positive, help="L, m (linear axes) or rad (gear)")
    _add_cycle_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _add_schedule_arguments(parser: argparse.ArgumentParser, plans: tuple[str, ...], verb: str) -> None:
    """``--schedule`` (which of a machine cycle's plans) and ``--schedules`` (the optimiser's screen)."""
    parser.add_argument(
        "--schedule",
        choices=plans,
        default="programmed",
        help=f"a machine cycle: {verb} its {', '.join(plans)} schedule (the optimiser's: scheduled)",
    )
    parser.add_argument(
        "--schedules",
        type=_count(MAX_SCHEDULES),
        default=100_000,
        help="a machine cycle's optimiser: schedules screened (default 100000)",
    )


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="servo-energy",
        description="Minimum-energy point-to-point motion for servo axes: closed-form energy and optimal "
        "timing of a move, the FMUs (planner, compiled plant, meter), co-simulated scenarios, Rerun traces.",
    )
    parser.add_argument("--version", action="version", version=f"servo-energy {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    energy = commands.add_parser("energy", help="closed-form energy of one move and its round trip")
    _add_move_arguments(energy)
    energy.add_argument("--T", dest="duration", required=True, type=_positive, help="move time T, s")
    energy.add_argument("--t1", type=_positive, help="acceleration time, s (trapezoidal, cycloidal)")
    energy.add_argument("--t3", type=_positive, help="deceleration time, s (default: t1)")
    energy.set_defaults(run=_energy)

    best = commands.add_parser("optimize", help="minimum round-trip energy timing")
    _add_move_arguments(best)
    best.add_argument("--vary", required=True, choices=("T", "t1", "both"), help="what is free")
    best.add_argument("--t1-ratio", type=_positive, help="t1/T = t3/T when T varies (e.g. 0.3333)")
    best.add_argument("--T", dest="duration", type=_positive, help="fixed T, s, when t1 varies")
    best.add_argument("--asymmetric", action="store_true", help="with --vary both: t1 and t3 free apart")
    best.add_argument(
        "--unconstrained", action="store_true", help="ignore max_speed / max_torque / rated_torque"
    )
    best.add_argument("--max-T", dest="max_duration", type=_positive, help="cycle-time bound: T <= MAX_T, s")
    best.set_defaults(run=_optimize)

    build = commands.add_parser("build-fmus", help="build the planner, plant and meter FMUs")
    build.add_argument("--out", type=Path, default=DEFAULT_FMUS, help=f"folder (default: {DEFAULT_FMUS})")
    build.add_argument("--json", action="store_true", help="print one JSON object")
    build.set_defaults(run=_build_fmus)

    run = commands.add_parser("run", help="co-simulate a scenario's sweep through the FMUs")
    run.add_argument(
        "scenario",
        type=Path,
        nargs="?",  # may also follow --rerun's arguments (taken back from them)
        help="scenario file, or the name of a shipped one (servo-energy examples), "
        "e.g. cartesian_trapezoidal_test_T",
    )
    run.add_argument("--out", type=Path, help="write result.json, points.csv and traces/ here")
    run.add_argument("--fmus", type=Path, default=DEFAULT_FMUS, help="built FMUs (built here when missing)")
    run.add_argument(
        "--round-trips", type=_count(10_000), help="override the scenario's number of round trips"
    )
    run.add_argument("--workers", type=_count(256), default=1, help="local worker processes (default 1)")
    run.add_argument("--scheduler", help="address of a Dask distributed scheduler, e.g. tcp://host:8786")
    run.add_argument("--resume", action="store_true", help="with --out: keep finished points, run the rest")
    run.add_argument(
        "--rerun",
        nargs="+",
        metavar="MODE",
        help="stream traces to Rerun: spawn | save PATH.rrd | serve [WEB_PORT]",
    )
    run.add_argument("--viz", type=Path, help="blueprint file (default: viz/blueprint.py)")
    run.add_argument(
        "--host",
        default="127.0.0.1",
        help="with --rerun serve: the address to listen on (default 127.0.0.1, this machine only)",
    )
    run.add_argument("--plot", type=Path, help="draw energy against the swept variable to this PNG")
    _add_schedule_arguments(run, ("programmed", "scheduled", "both"), "co-simulate")
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.set_defaults(run=_run)

    ssp = commands.add_parser(
        "export-ssp", help="the scenario's system (one axis, or a whole machine) as an SSP 1.0 package"
    )
    ssp.add_argument("scenario", type=Path, help="scenario file, or the name of a shipped one")
    ssp.add_argument("-o", "--output", type=Path, required=True, help="the .ssp file to write")
    ssp.add_argument("--point", type=int, default=0, help="which sweep point's parameters (default 0)")
    _add_schedule_arguments(ssp, ("programmed", "scheduled"), "export")
    ssp.add_argument("--fmus", type=Path, default=DEFAULT_FMUS, help="built FMUs (built here when missing)")
    ssp.add_argument("--json", action="store_true", help="print one JSON object")
    ssp.set_defaults(run=_export_ssp)

    plan = commands.add_parser(
        "schedule",
        help="a machine cycle on one DC bus: when and how fast each axis moves for the least grid energy",
        description="The bus closed form of a machine cycle (scenarios with machine = ...) for the program "
        "as written, each move at its own optimum, and the schedule found by screening a grid of "
        "schedules and refining the best exactly. Energies are J per cycle in the steady state.",
    )
    plan.add_argument(
        "cycle", type=Path, help="machine cycle file, or a shipped one's name: gantry_pick_place"
    )
    plan.add_argument(
        "--objective", choices=OBJECTIVES, help="minimise grid or chopper energy, or peak grid power"
    )
    plan.add_argument(
        "--schedules",
        type=_count(MAX_SCHEDULES),
        default=1_000_000,
        help=f"schedules in the screen's grid (default 1000000, at most {MAX_SCHEDULES})",
    )
    plan.add_argument(
        "--capacitance",
        metavar="C1,C2,...",
        help="also every plan on the same bus with these capacitances, F (at most "
        f"{MAX_CAPACITANCES}), and the least one that needs no chopper",
    )
    plan.add_argument("--plot", type=Path, help="draw grid energy against one move's start to this PNG")
    plan.add_argument(
        "--offset", metavar="MOVE", help="the move whose start --plot varies (default: the last)"
    )
    plan.add_argument("--json", action="store_true", help="print one JSON object")
    plan.set_defaults(run=_schedule)

    examples = commands.add_parser("examples", help="list the shipped plant records and scenarios")
    examples.add_argument("--copy", type=Path, metavar="DIR", help="copy them into DIR (plants/, scenarios/)")
    examples.add_argument("--json", action="store_true", help="print one JSON object")
    examples.set_defaults(run=_examples)

    design = commands.add_parser(
        "design",
        help="closed-form sweep: plant parameters x laws x T",
        description="Every plant of the --vary grid x every law x every T, in closed form, the motor's "
        "limits checked; per plant the least-energy feasible law and T and the saving against the "
        "baseline move. Energies are J per round trip.",
        epilog="--vary keys (plant-record keys, SI): " + ", ".join(CLOSED_FORM_KEYS),
    )
    design.add_argument("plant", type=Path, help="plant record (the values not varied)")
    design.add_argument("--distance", required=True, type=_positive, help="L, m (belt) or rad (gear)")
    design.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=START:STOP:COUNT",
        help="a plant-record key (e.g. motor.inertia, load.mass, friction.viscous) over COUNT values "
        "from START to STOP (or KEY=V1,V2,...); repeat for more; at most 10^7 plants x laws x T",
    )
    design.add_argument(
        "--T", dest="durations", required=True, metavar="START:STOP:COUNT", help="move times, s"
    )
    design.add_argument(
        "--profiles",
        default=",".join(PROFILES),
        help=f"comma-separated laws to compare, from {','.join(PROFILES)} (default: all)",
    )
    design.add_argument("--t1-ratio", type=_positive, default=1.0 / 3.0, help="t1/T = t3/T of the ramp laws")
    design.add_argument(
        "--baseline",
        required=True,
        metavar="PROFILE:T[:T1_RATIO]",
        help="the move to compare with, e.g. trapezoidal:1.0:0.3333",
    )
    design.add_argument(
        "--max-T", dest="max_duration", type=_positive, help="cycle-time bound: T <= MAX_T, s"
    )
    _add_cycle_arguments(design)
    design.add_argument("-o", "--output", type=Path, required=True, help="table: .csv or .parquet")
    design.add_argument("--json", action="store_true", help="print one JSON object")
    design.set_defaults(run=_design)

    table = commands.add_parser("reproduce", help="the paper's Tables 2 and 4, paper beside ours")
    table.add_argument("--plants", type=Path, help="folder of plant records (default: the shipped plants/)")
    table.add_argument(
        "--regeneration",
        type=_policy,
        default=NET,
        metavar="POLICY",
        help="net (the paper's tables, default), consumed, efficiency:RHO or bus",
    )
    table.add_argument("--json", action="store_true", help="print one JSON object")
    table.set_defaults(run=_reproduce)
    return parser


def _energy(args: argparse.Namespace) -> dict[str, Any]:
    plant = load_plant(args.plant)
    axis = plant.axis()
    law = get_law(args.profile, round_trip(axis))
    move = law.plan(args.distance, args.duration, args.t1, args.t3)
    bus = BusModel.from_values(record_values(plant))
    return report_record(plant, axis, report(axis, move, dwell=args.dwell, policy=args.regeneration, bus=bus))


def _optimize(args: argparse.Namespace) -> dict[str, Any]:
    plant = load_plant(args.plant)
    axis = plant.axis()
    law = get_law(args.profile, round_trip(axis))
    mode = args.vary
    if args.asymmetric:
        if mode != "both":
            raise InputError("--asymmetric", True, "goes with --vary both")
        mode = "asymmetric"
    if mode != "T" and args.t1_ratio is not None:
        raise InputError("--t1-ratio", args.t1_ratio, "goes with --vary T")
    if mode != "t1" and args.duration is not None:
        raise InputError("--T", args.duration, "goes with --vary t1")
    if mode == "T" and law.has_ramp_times and args.t1_ratio is None:
        raise InputError("--t1-ratio", None, f"required with --vary T for {law.name} (t1 = t3 = ratio x T)")
    if mode == "t1" and args.duration is None:
        raise InputError("--T", None, "required with --vary t1 (the fixed move time, s)")
    assert mode in MODES
    bus = BusModel.from_values(record_values(plant))
    found = optimize(
        axis,
        law,
        args.distance,
        mode,
        t1_ratio=args.t1_ratio,
        duration=args.duration,
        constrained=not args.unconstrained,
        policy=args.regeneration,
        bus=bus,
        dwell=args.dwell,
        max_duration=args.max_duration,
    )
    return optimum_record(plant, axis, found, dwell=args.dwell, bus=bus, max_duration=args.max_duration)


def _fmus(folder: Path, quiet: bool) -> Path:
    """``folder`` with every FMU built and current (rebuilding the missing and the stale ones)."""
    from .fmi.build import ensure_fmus

    rebuilt = ensure_fmus(folder)
    if rebuilt and not quiet:
        names = ", ".join(str(fmu.relative_to(folder)) for fmu in rebuilt)
        print(f"servo-energy: built {names} into {folder} (missing or stale)", file=sys.stderr)
    return folder


def _build_fmus(args: argparse.Namespace) -> dict[str, Any]:
    from .fmi.build import build_fmus

    return {"fmus": [str(p) for p in build_fmus(args.out)]}


def _scenario(path: Path) -> Scenario:
    """The scenario file ``path``, or the shipped scenario of that name."""
    from .scenario import load_scenario

    if not path.exists() and (found := shipped.scenario(str(path))) is not None:
        path = found
    return load_scenario(path)


def _run(args: argparse.Namespace) -> dict[str, Any]:
    from .progress import Progress
    from .store import PointStore
    from .sweep import run_scenario

    if args.scenario is None:  # "--rerun save x.rrd SCENARIO": --rerun took the scenario too
        if not args.rerun or _scenario_after_rerun(args.rerun) is None:
            raise InputError("scenario", None, "required: a scenario file or the name of a shipped one")
        taken = args.rerun.pop()
        if args.rerun[0] == "serve" and not Path(taken).exists() and shipped.scenario(taken) is None:
            raise InputError(
                "--rerun serve",
                taken,
                "neither a web port (an integer in 1024..65534) nor a scenario file or the name of a "
                "shipped one",
            )
        args.scenario = Path(taken)
    if _is_machine_cycle(args.scenario):
        return _run_machine(args)
    scenario = _scenario(args.scenario)
    if args.round_trips is not None:
        scenario = scenario.with_round_trips(args.round_trips)
    if args.plot is not None and args.plot.suffix != ".png":
        raise InputError("--plot", str(args.plot), "must be a .png file")
    if args.resume and args.out is None:
        raise InputError("--resume", True, "needs --out, the folder of the interrupted run")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise InputError("--out", str(args.out), "exists and is not a folder")
    viewer = _viewer(args, scenario)  # before any work: a bad --rerun is refused at once
    fmus = _fmus(args.fmus, args.json)
    store = None
    done = {}
    if args.out is not None:
        store = PointStore(args.out, scenario)
        store.open(resume=args.resume)
        done = store.completed() if args.resume else {}
        if args.resume and not args.json:
            print(f"servo-energy: kept {len(done)} finished points from {args.out}", file=sys.stderr)
    bar = Progress(len(scenario.values), enabled=sys.stderr.isatty() and not args.json)
    for _ in done:
        bar.advance("(kept)")

    def finished(point: PointResult) -> None:
        if store is not None:
            store.save(point)
        if viewer is not None:
            viewer.point(point)

    result = run_scenario(
        scenario,
        fmus,
        lambda r: bar.advance(r.point.label),
        workers=args.workers,
        scheduler=args.scheduler,
        done=done,
        finished=finished,
    )
    _check_finite(result.record(), args)  # before anything is written: no NaN in result.json
    if store is not None:
        store.finish(result)
    if args.plot is not None:
        from .figures import plot_sweep

        plot_sweep(result, args.plot)
        if not args.json:
            print(f"servo-energy: wrote the plot {args.plot}", file=sys.stderr)
    if viewer is not None:
        for kept in done.values():
            viewer.point(kept)
        viewer.close(result)
        args.then = viewer.serve  # after the results are printed
    return result.record()


def _is_machine_cycle(path: Path) -> bool:
    """Whether ``path`` (or the shipped scenario of that name) is a machine cycle."""
    from .machine_cycle import is_machine_cycle

    if not path.exists() and (found := shipped.scenario(str(path))) is not None:
        path = found
    return path.is_file() and is_machine_cycle(path)


def _run_machine(args: argparse.Namespace) -> dict[str, Any]:
    """Co-simulate a machine cycle (its programmed schedule, the optimiser's, or both) beside its
    bus closed form; with ``--rerun``, stream every axis and the bus."""
    from .atomic import write_atomically
    from .machine_cosim import run_machine

    unsupported = {"--round-trips": args.round_trips, "--resume": args.resume, "--plot": args.plot}
    unsupported |= {"--scheduler": args.scheduler, "--workers": args.workers if args.workers != 1 else None}
    for flag, value in unsupported.items():
        if value:
            raise InputError(flag, value, "is for single-axis sweeps; a machine cycle sets its cycles itself")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise InputError("--out", str(args.out), "exists and is not a folder")
    cycle = _machine_cycle(args.scenario)
    recording = _machine_recording(args, cycle)
    fmus = _fmus(args.fmus, args.json)
    schedules = {"programmed": cycle.programmed}
    if args.schedule in ("scheduled", "both"):
        from .schedule import optimise_schedule

        schedules["scheduled"] = optimise_schedule(cycle, args.schedules).scheduled.schedule
        if args.schedule == "scheduled":
            del schedules["programmed"]
    record: dict[str, Any] = {"cycle": cycle.name, "machine": cycle.machine.name, "period_s": cycle.period}
    record["runs"] = {}
    for plan, schedule in schedules.items():
        run = run_machine(cycle, schedule, fmus)
        record["runs"][plan] = run.record()
        if recording is not None:
            from .machine_rerun import log_machine_run

            log_machine_run(recording[0], plan, run)
    _check_finite(record, args)
    if args.out is not None:
        text = json.dumps(record, indent=2, allow_nan=False) + "\n"
        args.out.mkdir(parents=True, exist_ok=True)
        write_atomically(args.out / "result.json", lambda scratch: scratch.write_text(text))
    if recording is not None:
        from .rerun_log import finish, serve_until_stopped

        finish(recording[0], recording[2])
        server = recording[1]
        if server is not None:
            args.then = lambda: serve_until_stopped(server, announce=not args.json)
    return record


def _machine_recording(args: argparse.Namespace, cycle: MachineCycle) -> tuple[Any, Any, str] | None:
    """The Rerun recording of ``--rerun`` for a machine cycle, its served viewer (or None) and its
    mode; None without ``--rerun``."""
    if args.rerun is None:
        return None
    from .machine_rerun import machine_blueprint
    from .rerun_log import open_recording

    mode, path, port = _rerun_target(args.rerun)
    plans = {"programmed": ["programmed"], "scheduled": ["scheduled"], "both": ["programmed", "scheduled"]}
    blueprint = machine_blueprint(args.viz, plans[args.schedule], [a.name for a in cycle.machine.axes])
    recording, server = open_recording(mode, path, web_port=port, host=args.host)
    recording.send_blueprint(blueprint)
    return recording, server, mode


def _viewer(args: argparse.Namespace, scenario: Scenario) -> RerunStream | None:
    """The Rerun stream of ``--rerun``, or None."""
    if args.rerun is None:
        return None
    from .rerun_log import RerunStream

    mode, path, port = _rerun_target(args.rerun)
    return RerunStream(scenario, mode, path, args.viz, announce=not args.json, web_port=port, host=args.host)


MODE_WORDS = {"spawn": 0, "save": 1, "serve": 1}
"""The most words ``--rerun`` takes after each mode: save's PATH.rrd, serve's WEB_PORT."""


def _scenario_after_rerun(words: list[str]) -> str | None:
    """The scenario ``--rerun`` took as its last word (``spawn SCENARIO``, ``save PATH.rrd
    SCENARIO``, ``serve [WEB_PORT] SCENARIO``), or None where every word is the mode's own."""
    from .rerun_log import check_mode

    mode, *rest = words
    check_mode(mode)
    own = MODE_WORDS[mode]
    if mode == "serve" and not (rest and rest[0].isdigit()):
        own = 0  # served on the default port
    return rest[-1] if len(rest) > own else None


def _rerun_target(words: list[str]) -> tuple[str, Path | None, int]:
    """``--rerun spawn | save PATH.rrd | serve [WEB_PORT]`` as ``(mode, path, web port)``."""
    from .rerun_log import WEB_PORT

    mode, *rest = words
    if len(rest) > MODE_WORDS.get(mode, 1):
        raise InputError("--rerun", " ".join(words), "takes spawn, save PATH.rrd or serve [WEB_PORT]")
    if mode != "serve":
        return mode, Path(rest[0]) if rest else None, WEB_PORT
    port = rest[0] if rest else str(WEB_PORT)
    if not port.isdigit() or not 1024 <= int(port) < 65535:
        raise InputError(
            "--rerun serve", port, "the web port must be an integer in 1024..65534 (its proxy takes the next)"
        )
    return mode, None, int(port)


def _export_ssp(args: argparse.Namespace) -> dict[str, Any]:
    from .ssp import export_machine_ssp, export_ssp

    if _is_machine_cycle(args.scenario):
        cycle = _machine_cycle(args.scenario)
        schedule = cycle.programmed
        if args.schedule == "scheduled":
            from .schedule import optimise_schedule

            schedule = optimise_schedule(cycle, args.schedules).scheduled.schedule
        target = export_machine_ssp(cycle, schedule, _fmus(args.fmus, args.json), args.output)
        return {"ssp": str(target), "scenario": cycle.name, "schedule": args.schedule, "cycles": cycle.cycles}
    scenario = _scenario(args.scenario)
    points = scenario.points()
    if not 0 <= args.point < len(points):
        raise InputError("--point", args.point, f"must be in 0..{len(points) - 1}")
    target = export_ssp(scenario, points[args.point], _fmus(args.fmus, args.json), args.output)
    return {"ssp": str(target), "scenario": scenario.name, "point": points[args.point].label}


def _design(args: argparse.Namespace) -> dict[str, Any]:
    import time

    import numpy as np

    from .design import Baseline, design_sweep, parse_grid, write_table

    if args.output.suffix not in (".csv", ".parquet"):
        raise InputError("--output", str(args.output), "must end in .csv or .parquet")
    plant = load_plant(args.plant)
    varied = dict(parse_grid(text) for text in args.vary)
    _, durations = parse_grid(f"T={args.durations}", flag="--T")
    parts = args.baseline.split(":")
    try:
        baseline = Baseline(parts[0], float(parts[1]), float(parts[2]) if len(parts) > 2 else 1.0 / 3.0)
    except (IndexError, ValueError):
        raise InputError("--baseline", args.baseline, "must be PROFILE:T[:T1_RATIO]") from None
    start = time.perf_counter()
    result = design_sweep(
        plant,
        args.distance,
        varied,
        durations,
        baseline,
        profiles=args.profiles.split(","),
        t1_ratio=args.t1_ratio,
        policy=args.regeneration,
        bus=BusModel.from_values(record_values(plant)),
        dwell=args.dwell,
        max_duration=args.max_duration,
    )
    seconds = time.perf_counter() - start
    write_table(result, args.output)
    chosen = result.best_standard or result.best
    saving = result.saving_percent(chosen)
    return {
        "plants": len(result.baseline_energy),
        "combinations": result.combinations,
        "seconds": seconds,
        "table": str(args.output),
        "chosen_from": "the laws a drive runs (not the optimal law)" if result.best_standard else "every law",
        "regeneration": args.regeneration.label,
        "dwell": args.dwell,
        "max_T": args.max_duration,
        "energies": "J per round trip",
        "mean_saving_percent": float(np.mean(saving)),
        "max_saving_percent": float(np.max(saving)),
        "laws_chosen": {name: chosen.profile.count(name) for name in sorted(set(chosen.profile))},
        "plants_with_a_feasible_choice": int(np.sum(chosen.feasible)),
        "plants_whose_best_T_is_on_the_grid_edge": int(np.sum(chosen.on_edge)),
        "plants_whose_best_T_is_at_max_T": int(np.sum(chosen.at_bound)),
        "plants_whose_baseline_is_infeasible": int(np.sum(~result.baseline_feasible)),
    }


def _machine_cycle(path: Path) -> MachineCycle:
    """The machine cycle file ``path``, or the shipped one of that name."""
    from .machine_cycle import load_machine_cycle

    if not path.exists() and (found := shipped.scenario(str(path))) is not None:
        path = found
    return load_machine_cycle(path)


def _schedule(args: argparse.Namespace) -> dict[str, Any]:
    from dataclasses import replace

    from .schedule import optimise_schedule
    from .schedule_figure import offset_curve, plot_offset
    from .schedule_output import capacitance_sweep, schedule_record

    cycle = _machine_cycle(args.cycle)
    if args.objective:
        cycle = replace(cycle, objective=args.objective)
    names = [m.name for m in cycle.moves]
    offset = args.offset or names[-1]
    if offset not in names:
        raise InputError("--offset", offset, f"must be a move of the cycle: {', '.join(names)}")
    capacitances = _capacitances(args.capacitance) if args.capacitance else []
    if args.plot is not None and args.plot.suffix != ".png":
        raise InputError("--plot", str(args.plot), "must end in .png")
    result = optimise_schedule(cycle, args.schedules)
    record = schedule_record(result)
    if capacitances:
        record["capacitance_sweep"] = capacitance_sweep(result, capacitances)
    if args.plot is not None:
        offsets, energies = offset_curve(result, names.index(offset))
        record["plot"] = str(plot_offset(result, names.index(offset), args.plot, (offsets, energies)))
        record["offset"] = {
            "move": offset,
            "grid_J_lowest": float(np.min(energies)),
            "grid_J_highest": float(np.max(energies)),
            "best_offset_s": float(offsets[int(np.argmin(energies))]),
        }
    return record


def _capacitances(text: str) -> list[float]:
    """``C1,C2,...`` in F: each finite and > 0, at most MAX_CAPACITANCES of them."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError("--capacitance", text, "must be comma-separated numbers (F)") from None
    if not 1 <= len(values) <= MAX_CAPACITANCES:
        raise InputError("--capacitance", text, f"must list 1 to {MAX_CAPACITANCES} capacitances")
    for value in values:
        if not (math.isfinite(value) and value > 0.0):
            raise InputError("--capacitance", value, "must be a finite number > 0 (F)")
    return values


MAX_CAPACITANCES = 100


def _reproduce(args: argparse.Namespace) -> dict[str, Any]:
    directory = args.plants or default_plants_dir()
    if not directory.is_dir():
        raise InputError("--plants", str(directory), "is not a folder of plant records")
    record = reproduction_records(reproduce(directory, args.regeneration))
    return {**record, "regeneration": args.regeneration.label}


def _examples(args: argparse.Namespace) -> dict[str, Any]:
    """The shipped plant records and scenarios; with ``--copy``, copied for the user to edit."""
    listing = {
        name: sorted(p.name for p in shipped.folder(name).glob("*.toml")) for name in ("plants", "scenarios")
    }
    if args.copy is None:
        return listing
    targets = [args.copy / name / file for name, files in listing.items() for file in files]
    existing = [str(t) for t in targets if t.exists()]
    if existing:
        raise InputError("--copy", str(args.copy), f"would overwrite {existing[0]}")
    try:
        for target in targets:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(shipped.folder(target.parent.name) / target.name, target)
    except OSError as error:
        raise InputError("--copy", str(args.copy), f"cannot be written: {error.strerror}") from None
    return {**listing, "copied_to": str(args.copy)}


_OUT_OF_RANGE = "outside the range the closed forms can compute in double precision"
_FLAGS = {"duration": "--T", "durations": "--T", "output": "-o", "plant": "plant", "scenario": "scenario"}
_NOT_INPUTS = {"command", "run", "json", "then"}


def _given(args: argparse.Namespace) -> str:
    """The inputs the user gave, as ``--flag = value`` (for a numeric failure's message)."""
    given = [
        f"{_FLAGS.get(name, '--' + name.replace('_', '-'))} = {value}"
        for name, value in vars(args).items()
        if name not in _NOT_INPUTS and value not in (None, False, [])
    ]
    return ", ".join(given)


def _check_finite(record: Any, args: argparse.Namespace, field: str = "") -> None:
    """Refuse a result that holds a number that is not finite: nothing silently wrong is printed."""
    if isinstance(record, dict):
        for key, value in record.items():
            _check_finite(value, args, f"{field}.{key}" if field else key)
    elif isinstance(record, list | tuple):
        for k, value in enumerate(record):
            _check_finite(value, args, f"{field}[{k}]")
    elif isinstance(record, float) and not math.isfinite(record):
        raise InputError(field, record, f"not finite: {_given(args)} are {_OUT_OF_RANGE}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit status (0, or 2 for a user's mistake)."""
    parser = _parser()
    if not (sys.argv[1:] if argv is None else argv):
        parser.print_help(sys.stderr)
        return USAGE_ERROR
    args = parser.parse_args(argv)
    run: Callable[[argparse.Namespace], dict[str, Any]] = args.run
    # SIGINT and SIGTERM end the run (between FMU steps): finally blocks and exit handlers run
    signal.signal(signal.SIGINT, interrupts.handler)
    signal.signal(signal.SIGTERM, interrupts.handler)
    try:
        with np.errstate(all="ignore"):  # a numeric failure is reported below, never as a warning
            record = run(args)
        _check_finite(record, args)
    except (InputError, BuildError, FmuError) as exc:
        print(f"servo-energy: error: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except (OverflowError, ZeroDivisionError, FloatingPointError, np.linalg.LinAlgError) as exc:
        print(
            f"servo-energy: error: {_given(args)}: {_OUT_OF_RANGE} ({type(exc).__name__}: {exc})",
            file=sys.stderr,
        )
        return USAGE_ERROR
    except OSError as exc:  # an output that cannot be written, an input that cannot be read
        where = exc.filename if exc.filename is not None else ""
        print(f"servo-energy: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        print(
            "servo-energy: interrupted; finished points are kept (--out with --resume goes on)",
            file=sys.stderr,
        )
        return INTERRUPTED
    try:
        if args.json:
            print(json.dumps(record, indent=2, allow_nan=False), flush=True)
        else:
            print_records(record)
            sys.stdout.flush()
    except BrokenPipeError:  # the reader stopped early (e.g. "| head"): nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    then: Callable[[], None] | None = getattr(args, "then", None)
    if then is not None:  # e.g. a served Rerun viewer, until Ctrl-C
        with contextlib.suppress(KeyboardInterrupt):
            then()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
