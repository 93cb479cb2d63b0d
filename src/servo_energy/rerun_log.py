"""Stream a sweep to Rerun: per point, position, speed, current, voltage, powers, bus, energy.

Entity paths read as sentences: ``/<point>/position/reference``, ``/<point>/power/grid``,
``/<point>/energy/motor``, with ``<point>`` like ``T_1.4s``; the sweep's energy against the
swept variable is ``/sweep/energy/{closed_form,cosim,consumed}`` on a timeline named after it.
Series styles and each point's static facts (plant, planned timing, closed-form energy) are
logged once, as static; the samples go in bulk through ``send_columns`` on ``sim_time``.
The blueprint comes from ``viz/blueprint.py`` (see :func:`load_blueprint`).
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import importlib.util
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .errors import InputError
from .scenario import Scenario, SweepPoint
from .shipped import folder
from .sweep import PointResult

__all__ = [
    "MODES",
    "SIGNALS",
    "check_mode",
    "entity",
    "finish",
    "has_display",
    "load_blueprint",
    "log_point",
    "log_summary",
    "open_recording",
    "serve_until_stopped",
    "serve_viewer",
]

MODES = ("spawn", "save", "serve")
"""Where a recording goes: a spawned viewer, a .rrd file, a served web viewer."""


def check_mode(mode: str) -> None:
    """Refuse a recording ``mode`` other than :data:`MODES`, naming ``--rerun``."""
    if mode not in MODES:
        raise InputError("--rerun", mode, "must be spawn, save PATH.rrd or serve")


# (group, name, trace signal, colour): /<point>/<group>/<name>
SIGNALS: tuple[tuple[str, str, str, tuple[int, int, int]], ...] = (
    ("position", "reference", "planner.q_ref", (120, 120, 120)),
    ("position", "actual", "plant.q", (31, 119, 180)),
    ("speed", "reference", "planner.v_ref", (120, 120, 120)),
    ("speed", "actual", "plant.v", (31, 119, 180)),
    ("motor", "current", "plant.motor_current", (214, 39, 40)),
    ("motor", "voltage", "plant.motor_voltage", (148, 103, 189)),
    ("power", "motor", "plant.motor_power", (214, 39, 40)),
    ("power", "brake", "plant.brake_power", (44, 160, 44)),
    ("power", "grid", "plant.grid_power", (255, 127, 14)),
    ("power", "chopper", "plant.chopper_power", (140, 86, 75)),
    ("dc_bus", "voltage", "plant.dc_bus_voltage", (148, 103, 189)),
    ("energy", "motor", "meter.motor_energy", (214, 39, 40)),
    ("energy", "consumed", "meter.motor_energy_consumed", (227, 119, 194)),
    ("energy", "grid", "meter.grid_energy", (255, 127, 14)),
)
GROUPS = tuple(dict.fromkeys(group for group, *_ in SIGNALS))
SUMMARY = (("closed_form", (120, 120, 120)), ("cosim", (31, 119, 180)), ("consumed", (227, 119, 194)))


def entity(point: SweepPoint) -> str:
    """The entity path part of a sweep point, e.g. ``T_1.4s`` or ``t1_0.325s``."""
    value = point.duration if point.varied == "T" else point.t1
    return f"{point.varied}_{value:.6g}s"


WEB_PORT = 9090
"""Default port of the served web viewer; its gRPC data server listens on the next port."""


LOOPBACK = "127.0.0.1"
"""Where a served viewer listens unless ``--host`` says otherwise."""


def _reachable(host: str) -> str:
    """The address to connect to a server bound on ``host`` (a wildcard: loopback)."""
    return LOOPBACK if host in ("0.0.0.0", "::", "") else host


def viewer_url(web_port: int, host: str = LOOPBACK) -> str:
    """The web viewer's address, connected to the recording served beside it."""
    address = _reachable(host)
    return f"http://{address}:{web_port}/?url=rerun+http://{address}:{web_port + 1}/proxy"


def serve_viewer(host: str, web_port: int, timeout: float = 30.0) -> subprocess.Popen[bytes]:
    """Rerun's web viewer on ``web_port`` and its gRPC proxy on ``web_port + 1``, bound to ``host``.

    Run by rerun's own CLI (``--serve-web --bind``): the SDK's ``serve_grpc`` binds every
    interface and takes no address.  Returns once the proxy accepts connections; refuses ports
    another program holds first (its socket would answer in the viewer's place).
    """
    busy = [port for port in (web_port, web_port + 1) if _in_use(host, port)]
    if busy:
        raise InputError(
            "--rerun serve",
            web_port,
            f"port {' and '.join(map(str, busy))} on {host} is in use: choose another WEB_PORT",
        )
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rerun",
            "--serve-web",
            "--bind",
            host,
            "--port",
            str(web_port + 1),
            "--web-viewer-port",
            str(web_port),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: rerun's launcher runs the viewer as a child
    )
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            break
        try:
            socket.create_connection((_reachable(host), web_port + 1), timeout=0.5).close()
            return process
        except OSError:
            time.sleep(0.1)
    stop_server(process)
    raise InputError(
        "--rerun serve",
        web_port,
        f"the viewer did not start listening on {host} (ports {web_port}, {web_port + 1}): "
        "is it an address of this machine?",
    )


def _in_use(host: str, port: int) -> bool:
    """Whether another program holds ``port`` on ``host`` (a bind there fails with EADDRINUSE; an
    address not of this machine is left to the viewer, which then does not start)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError as error:
            return error.errno == errno.EADDRINUSE
    return False


def stop_server(process: subprocess.Popen[bytes], grace: float = 10.0) -> None:
    """Stop a :func:`serve_viewer` server and the viewer process it launched: SIGTERM to its
    process group, SIGKILL to what is left after ``grace`` s; returns once the whole group is
    gone, so that its ports are free.  A server already reaped is left alone: its group id may
    since belong to another program."""
    if process.returncode is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGTERM)
    deadline = time.monotonic() + grace
    while _group_alive(process) and time.monotonic() < deadline:
        time.sleep(0.05)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()


def _group_alive(process: subprocess.Popen[bytes]) -> bool:
    """Whether any process of ``process``'s group (its own session) is still running."""
    process.poll()  # reap the leader once it has ended
    try:
        os.killpg(process.pid, 0)
    except ProcessLookupError:
        return False
    return True


def has_display() -> bool:
    """Whether a viewer's window can open here: an X11 (``DISPLAY``) or a Wayland
    (``WAYLAND_DISPLAY``) display named in the environment."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def open_recording(
    mode: str,
    path: Path | None,
    application: str = "servo_energy",
    web_port: int = WEB_PORT,
    host: str = LOOPBACK,
) -> tuple[rr.RecordingStream, subprocess.Popen[bytes] | None]:
    """A recording that spawns a viewer, saves to ``path`` (.rrd), or is served on ``host``.

    Served: the web viewer on ``web_port`` and its data on ``web_port + 1`` (open
    :func:`viewer_url`); the server process is returned so that the caller stops it.
    Spawned: fails at once, with a hint, where there is no display.
    """
    check_mode(mode)
    recording = rr.RecordingStream(application)
    server = None
    if mode == "spawn":
        if not has_display():
            raise InputError(
                "--rerun spawn", "", "no display here: use --rerun save PATH.rrd or --rerun serve"
            )
        recording.spawn()
    elif mode == "save":
        if path is None or path.suffix != ".rrd":
            raise InputError("--rerun save", str(path), "needs a file name ending in .rrd")
        path.parent.mkdir(parents=True, exist_ok=True)
        recording.save(path)
    else:  # serve
        server = serve_viewer(host, web_port)
        recording.connect_grpc(f"rerun+http://{_reachable(host)}:{web_port + 1}/proxy")
    return recording, server


def finish(recording: rr.RecordingStream, mode: str) -> None:
    """Flush ``recording``; a saved one is closed too, its file complete (footer written)."""
    recording.flush()
    if mode == "save":
        recording.disconnect()


def log_point(recording: rr.RecordingStream, scenario: Scenario, result: PointResult) -> None:
    """One sweep point: its static facts and styles once, then every signal in bulk."""
    root = f"/{entity(result.point)}"
    p = result.point
    facts = (
        f"plant: {scenario.plant.name}\n\nprofile: {scenario.profile}, L = {scenario.distance:g}\n\n"
        f"T = {p.duration:g} s, t1 = {p.t1 or 0:g} s, t3 = {p.t3 or 0:g} s, "
        f"{scenario.round_trips} round trips\n\n"
        f"closed form: {result.energy_closed_form:.3f} J per round trip; co-simulated: "
        f"{result.energy_cosim:.3f} J ({result.deviation_percent:+.3f} %)"
    )
    recording.log(f"{root}/info", rr.TextDocument(facts, media_type="text/markdown"), static=True)
    time = rr.TimeColumn("sim_time", duration=result.trace.time)
    for group, name, trace_name, colour in SIGNALS:
        path = f"{root}/{group}/{name}"
        recording.log(path, rr.SeriesLines(names=name, colors=[colour]), static=True)
        recording.send_columns(
            path, indexes=[time], columns=rr.Scalars.columns(scalars=result.trace[trace_name])
        )


def log_summary(recording: rr.RecordingStream, scenario: Scenario, results: Sequence[PointResult]) -> None:
    """Energy per round trip against the swept variable, a time in s.

    On a timeline named after it (``T`` or ``t1``), and on ``sim_time`` too, so that the
    default view shows the curve beside the traces.
    """
    varied = np.array(
        [r.point.duration if scenario.vary == "T" else r.point.t1 for r in results], dtype=float
    )
    index = [rr.TimeColumn(scenario.vary, duration=varied), rr.TimeColumn("sim_time", duration=varied)]
    values = {
        "closed_form": [r.energy_closed_form for r in results],
        "cosim": [r.energy_cosim for r in results],
        "consumed": [r.energy_consumed for r in results],
    }
    for name, colour in SUMMARY:
        path = f"/sweep/energy/{name}"
        recording.log(path, rr.SeriesLines(names=name, colors=[colour]), static=True)
        recording.send_columns(
            path, indexes=index, columns=rr.Scalars.columns(scalars=np.asarray(values[name]))
        )


def default_blueprint_file() -> Path:
    """The shipped ``viz/blueprint.py``."""
    return folder("viz") / "blueprint.py"


def load_blueprint(
    path: Path | None = None, function: str = "blueprint", arguments: str = "points, varied"
) -> Callable[..., rrb.Blueprint]:
    """The ``function`` (``blueprint(points, varied)``, or ``machine_blueprint(plans, axes)``) of a
    blueprint file (default ``viz/blueprint.py``)."""
    path = path or default_blueprint_file()
    spec = importlib.util.spec_from_file_location(f"servo_energy_viz_{function}", path)
    if spec is None or spec.loader is None or not path.is_file():
        raise InputError("--viz", str(path), "is not a blueprint file")
    module: ModuleType = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    found: Any = getattr(module, function, None)
    if not callable(found):
        raise InputError("--viz", str(path), f"defines no {function}({arguments}) function")
    return found  # type: ignore[no-any-return]


class RerunStream:
    """A sweep's Rerun stream: the blueprint first, each point as it finishes, the curve last."""

    def __init__(
        self,
        scenario: Scenario,
        mode: str,
        path: Path | None,
        blueprint_file: Path | None,
        *,
        announce: bool,
        web_port: int = WEB_PORT,
        host: str = LOOPBACK,
    ) -> None:
        self.scenario, self.mode, self.announce = scenario, mode, announce
        make_blueprint = load_blueprint(blueprint_file)
        self.recording, self.server = open_recording(mode, path, web_port=web_port, host=host)
        if self.server is not None:
            atexit.register(stop_server, self.server)
            print(
                f"servo-energy: Rerun web viewer listening on {host} at {viewer_url(web_port, host)}",
                file=sys.stderr,
                flush=True,
            )
        points = [entity(p) for p in scenario.points()]
        self.recording.send_blueprint(make_blueprint(points, scenario.vary))
        record = scenario.plant_path.read_text(encoding="utf-8")
        self.recording.log(
            "/plant", rr.TextDocument(f"```toml\n{record}\n```", media_type="text/markdown"), static=True
        )

    def point(self, result: PointResult) -> None:
        """Log one finished point."""
        log_point(self.recording, self.scenario, result)

    def close(self, result: Any) -> None:
        """Log the energy curve and flush; a saved file is then complete, its footer written (a
        served stream goes on serving: :meth:`serve`)."""
        log_summary(self.recording, self.scenario, result.points)
        finish(self.recording, self.mode)

    def serve(self) -> None:
        """Keep serving the viewer until Ctrl-C (or SIGTERM), saying so if it announces; then stop
        its server."""
        if self.server is not None:
            serve_until_stopped(self.server, announce=self.announce)


def serve_until_stopped(server: subprocess.Popen[bytes], announce: bool = False) -> None:
    """Keep ``server`` (a served viewer) running until Ctrl-C (or SIGTERM), saying so on standard
    error first if ``announce``; then stop it.  Said here, not when the work ends, so that a
    Ctrl-C after the message always finds it serving."""
    if announce:
        print(
            "servo-energy: done; still serving the Rerun web viewer, Ctrl-C to stop",
            file=sys.stderr,
            flush=True,
        )
    try:
        while server.poll() is None:
            time.sleep(1.0)
    finally:
        stop_server(server)
