"""The Rerun stream in process: a sweep's points saved to .rrd and read back, each series on its
entity with its name, colour and time axis; the facts, the plant record and the energy curve; the
viewer's addresses and the stream's refusals.

The points are made up (each signal its own ramp, each energy its own number) so that a series on
the wrong entity or a value from the wrong field cannot pass; ``tests/test_rerun.py`` records a
real co-simulated sweep through the CLI.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from conftest import ROOT, scenario_copy
from made_up import made_up_points
from ports import free_port_pair, listening_addresses
from recordings import NANOSECOND, packed, recorded
from servo_energy.cli import _rerun_target
from servo_energy.errors import InputError
from servo_energy.rerun_log import (
    LOOPBACK,
    SIGNALS,
    RerunStream,
    entity,
    has_display,
    load_blueprint,
    open_recording,
    serve_until_stopped,
    serve_viewer,
    stop_server,
    viewer_url,
)
from servo_energy.scenario import load_scenario
from servo_energy.sweep import SweepResult

TRACED = [traced for _, _, traced, _ in SIGNALS]
NO_RAMPS = (('profile = "trapezoidal"', 'profile = "poly345"'), ("t1_ratio = 0.3333333333333333", ""))


@pytest.mark.parametrize(
    ("name", "replacements"),
    [
        ("cartesian_trapezoidal_test_T", ()),
        ("bench_planetary_test_t1", ()),
        ("cartesian_trapezoidal_test_T", NO_RAMPS),
    ],
    ids=["T", "t1", "no_ramps"],
)
def test_a_saved_stream_holds_every_series_facts_and_the_energy_curve(
    name: str, replacements: tuple[tuple[str, str], ...], tmp_path: Path
) -> None:
    """A T sweep, a t1 sweep, and a law without ramp times (t1 and t3 shown as 0)."""
    scenario = load_scenario(scenario_copy(tmp_path, name, *replacements))
    results = made_up_points(scenario, TRACED)
    path = tmp_path / "sweep.rrd"
    stream = RerunStream(scenario, "save", path, None, announce=False)
    for result in results:
        stream.point(result)
    stream.close(SweepResult(scenario, results))
    series, static = recorded(path)

    assert static["/plant"]["TextDocument:text"] == [f"```toml\n{scenario.plant_path.read_text()}\n```"]
    for result in results:
        root = f"/{entity(result.point)}"
        p = result.point
        (facts,) = static[f"{root}/info"]["TextDocument:text"]
        assert static[f"{root}/info"]["TextDocument:media_type"] == ["text/markdown"]
        assert facts == (
            f"plant: {scenario.plant.name}\n\nprofile: {scenario.profile}, L = {scenario.distance:g}\n\n"
            f"T = {p.duration:g} s, t1 = {p.t1 or 0:g} s, t3 = {p.t3 or 0:g} s, "
            f"{scenario.round_trips} round trips\n\n"
            f"closed form: {result.energy_closed_form:.3f} J per round trip; co-simulated: "
            f"{result.energy_cosim:.3f} J ({result.deviation_percent:+.3f} %)"
        )
        for group, label, traced, colour in SIGNALS:
            path_of = f"{root}/{group}/{label}"
            assert static[path_of] == {"SeriesLines:colors": [packed(colour)], "SeriesLines:names": [label]}
            values, times = series[path_of]
            np.testing.assert_array_equal(values, result.trace[traced])
            assert list(times) == ["sim_time"]
            np.testing.assert_allclose(times["sim_time"], result.trace.time, rtol=0, atol=NANOSECOND)
    varied = [r.point.duration if scenario.vary == "T" else r.point.t1 for r in results]
    curves = {
        "closed_form": [r.energy_closed_form for r in results],
        "cosim": [r.energy_cosim for r in results],
        "consumed": [r.energy_consumed for r in results],
    }
    for curve, energies in curves.items():
        values, times = series[f"/sweep/energy/{curve}"]
        np.testing.assert_array_equal(values, energies)
        assert sorted(times) == sorted({scenario.vary, "sim_time"})
        for timeline in times.values():
            np.testing.assert_allclose(timeline, varied, rtol=0, atol=NANOSECOND)
        assert static[f"/sweep/energy/{curve}"]["SeriesLines:names"] == [curve]
    # each curve in the colour of the series it sums up: the closed form as the references, the
    # co-simulation as the actual signals, the consumed energy as its trace
    colour = {(group, label): packed(c) for group, label, _, c in SIGNALS}
    for curve, series_of in (
        ("closed_form", ("position", "reference")),
        ("cosim", ("position", "actual")),
        ("consumed", ("energy", "consumed")),
    ):
        assert static[f"/sweep/energy/{curve}"]["SeriesLines:colors"] == [colour[series_of]], curve
    expected = {f"/{entity(r.point)}/{group}/{label}" for r in results for group, label, *_ in SIGNALS}
    assert set(series) == expected | {f"/sweep/energy/{curve}" for curve in curves}


def test_an_entity_names_the_swept_value(tmp_path: Path) -> None:
    by_duration = load_scenario(ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml").points()
    by_ramp = load_scenario(ROOT / "scenarios" / "bench_planetary_test_t1.toml").points()
    assert [entity(p) for p in by_duration[:3]] == ["T_0.7s", "T_0.8s", "T_0.9s"]
    assert entity(by_ramp[0]) == f"t1_{by_ramp[0].t1:.6g}s" and by_ramp[0].t1 != by_ramp[0].duration


@pytest.mark.parametrize(
    ("host", "address"),
    [("127.0.0.1", "127.0.0.1"), ("0.0.0.0", "127.0.0.1"), ("::", "127.0.0.1"), ("10.1.2.3", "10.1.2.3")],
)
def test_the_viewer_url_names_its_web_port_and_the_proxy_on_the_next(host: str, address: str) -> None:
    """A wildcard bind is reached on loopback; a named interface by its address.  An odd port too
    (``9201 + 1`` is not ``9201 | 1``); the default is README's."""
    assert viewer_url(9201, host) == f"http://{address}:9201/?url=rerun+http://{address}:9202/proxy"
    assert viewer_url(9090) == "http://127.0.0.1:9090/?url=rerun+http://127.0.0.1:9091/proxy"
    assert _rerun_target(["serve"]) == ("serve", None, 9090)
    assert _rerun_target(["save", "a.rrd"]) == ("save", Path("a.rrd"), 9090)
    for edge in (1024, 65534):  # the ports allowed, both ends (1023 and 65535 are refused)
        assert _rerun_target(["serve", str(edge)]) == ("serve", None, edge)


@pytest.fixture
def servers() -> Iterator[list[subprocess.Popen[bytes]]]:
    """The viewers a test starts, killed at its end whatever the code under test did."""
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for server in started:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(server.pid, signal.SIGKILL)
        server.wait()


def test_a_served_viewer_listens_on_loopback_until_stopped(servers: list[subprocess.Popen[bytes]]) -> None:
    """Both servers (web viewer on the port, data proxy on the next) on 127.0.0.1 only; stopped,
    neither listens; a stopped server stops again quietly."""
    port = free_port_pair()
    recording, server = open_recording("serve", None, web_port=port)
    assert server is not None
    servers.append(server)
    assert server.poll() is None
    try:
        assert listening_addresses(port) == {"127.0.0.1"} == listening_addresses(port + 1)
        recording.log("/probe", rr.TextDocument("served"))
        recording.flush()
        recording.disconnect()  # before the server goes: no transport error from the SDK
    finally:
        stop_server(server)
    assert server.poll() is not None
    assert listening_addresses(port) == set() == listening_addresses(port + 1)
    stop_server(server)


def test_serving_until_stopped_returns_when_the_server_ends(servers: list[subprocess.Popen[bytes]]) -> None:
    port = free_port_pair()
    server = serve_viewer(LOOPBACK, port)
    servers.append(server)
    serving = threading.Thread(target=serve_until_stopped, args=(server,))
    serving.start()
    serving.join(timeout=1.5)
    assert serving.is_alive() and server.poll() is None  # it serves while the server runs
    os.killpg(server.pid, signal.SIGTERM)
    serving.join(timeout=10.0)
    assert not serving.is_alive() and server.poll() is not None


def test_a_served_stream_announces_its_address_and_serves_until_stopped(
    servers: list[subprocess.Popen[bytes]], capfd: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """Served, the stream says where to look as it opens, and that it still serves as ``serve``
    starts, which then blocks until the server ends.  Saved, it says nothing and does not
    block."""
    scenario = load_scenario(ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml")
    results = made_up_points(scenario, TRACED)[:2]
    quiet = RerunStream(scenario, "save", tmp_path / "quiet.rrd", None, announce=True)
    quiet.close(SweepResult(scenario, results))
    quiet.serve()  # returns at once
    assert capfd.readouterr().err == ""
    port = free_port_pair()
    stream = RerunStream(scenario, "serve", None, None, announce=True, web_port=port)
    assert stream.server is not None
    servers.append(stream.server)
    listening = f"servo-energy: Rerun web viewer listening on 127.0.0.1 at {viewer_url(port)}\n"
    assert capfd.readouterr().err == listening
    stream.close(SweepResult(scenario, results))
    assert capfd.readouterr().err == ""
    stream.recording.disconnect()  # before the server goes: no transport error from the SDK
    threading.Timer(1.0, os.killpg, (stream.server.pid, signal.SIGTERM)).start()
    stream.serve()
    assert stream.server.poll() is not None
    done = "servo-energy: done; still serving the Rerun web viewer, Ctrl-C to stop\n"
    assert capfd.readouterr().err == done


@pytest.mark.parametrize("taken", [0, 1])
def test_a_port_another_program_holds_is_refused_before_a_viewer_starts(taken: int) -> None:
    """Held: the web port, or the proxy's; the refusal names it, and nothing is left running."""
    port = free_port_pair()
    with socket.socket() as holder:
        holder.bind((LOOPBACK, port + taken))
        holder.listen()
        with pytest.raises(InputError) as refused:
            serve_viewer(LOOPBACK, port)
    assert refused.value.field == "--rerun serve" and refused.value.value == port
    assert refused.value.reason == f"port {port + taken} on {LOOPBACK} is in use: choose another WEB_PORT"
    assert listening_addresses(port) == set() == listening_addresses(port + 1)


def test_either_display_lets_a_viewer_spawn(monkeypatch: pytest.MonkeyPatch) -> None:
    """An X11 or a Wayland display, or both; none (unset or empty) refuses ``--rerun spawn``."""
    for x11, wayland, spawns in [
        (None, None, False),
        ("", "", False),
        (":0", None, True),
        (None, "wayland-0", True),
        (":0", "wayland-0", True),
    ]:
        for variable, value in (("DISPLAY", x11), ("WAYLAND_DISPLAY", wayland)):
            if value is None:
                monkeypatch.delenv(variable, raising=False)
            else:
                monkeypatch.setenv(variable, value)
        assert has_display() is spawns, (x11, wayland)


def test_the_stream_refuses_what_it_cannot_do(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each refusal names the argument and the value."""
    for variable in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(variable, raising=False)
    cases = [
        (("spawn", None), "--rerun spawn", "no display here"),
        (("save", tmp_path / "sweep.txt"), "--rerun save", "ending in .rrd"),
        (("save", tmp_path / "sweep.csv"), "--rerun save", "ending in .rrd"),
        (("save", None), "--rerun save", "ending in .rrd"),
        (("stream", None), "--rerun", "must be spawn, save PATH.rrd or serve"),
        (("record", None), "--rerun", "must be spawn, save PATH.rrd or serve"),
    ]
    for (mode, path), field, reason in cases:
        with pytest.raises(InputError) as refused:
            open_recording(mode, path)
        assert refused.value.field == field and reason in refused.value.reason, (mode, path)
    assert not (tmp_path / "sweep.txt").exists()
    saved, server = open_recording("save", tmp_path / "deep" / "er" / "sweep.rrd")
    assert server is None and (tmp_path / "deep" / "er").is_dir()  # the folders are made for the file
    saved.flush()
    assert os.path.getsize(tmp_path / "deep" / "er" / "sweep.rrd") > 0


def test_a_blueprint_file_must_define_the_function(tmp_path: Path) -> None:
    shipped = load_blueprint()
    assert callable(shipped) and shipped.__name__ == "blueprint"
    assert (
        load_blueprint(function="machine_blueprint", arguments="plans, axes").__name__ == "machine_blueprint"
    )
    other = tmp_path / "mine.py"
    other.write_text("def blueprint(points, varied):\n    return (points, varied)\n")
    assert load_blueprint(other)(["a"], "T") == (["a"], "T")
    empty = tmp_path / "empty.py"
    empty.write_text("blueprint = 3\n")
    (tmp_path / "blueprint.txt").write_text("def blueprint(points, varied): ...\n")
    for path, reason in (
        (empty, "defines no blueprint(points, varied) function"),
        (tmp_path / "no.py", "is not a blueprint file"),
        (tmp_path / "blueprint.txt", "is not a blueprint file"),  # no Python suffix: no module spec
    ):
        with pytest.raises(InputError) as refused:
            load_blueprint(path)
        assert (refused.value.field, refused.value.value, refused.value.reason) == (
            "--viz",
            str(path),
            reason,
        )


def test_a_viewer_that_cannot_listen_on_its_host_is_reported_by_name() -> None:
    """An address of no interface here (TEST-NET-1): the viewer exits at once, and the refusal
    names the host and both ports, with nothing left running."""
    port = free_port_pair()
    started = time.monotonic()
    with pytest.raises(InputError) as refused:
        serve_viewer("192.0.2.1", port)
    assert time.monotonic() - started < 20.0  # the viewer's exit is seen; the 30 s are not waited
    assert (refused.value.field, refused.value.value) == ("--rerun serve", port)
    assert refused.value.reason == (
        f"the viewer did not start listening on 192.0.2.1 (ports {port}, {port + 1}): "
        "is it an address of this machine?"
    )
