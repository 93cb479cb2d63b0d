"""Sweeps at scale: worker processes and a real Dask cluster give the serial results; resume."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from distributed import Client, LocalCluster

import servo_energy
import where
from conftest import ROOT, run_command, scenario_copy
from servo_energy import parallel
from servo_energy.errors import InputError
from servo_energy.parallel import CONNECT_TIMEOUT, run_points
from servo_energy.scenario import Scenario, SweepPoint, load_scenario
from servo_energy.store import PointStore
from servo_energy.sweep import run_scenario

SCENARIO = ROOT / "scenarios" / "cartesian_cycloidal_test_t1.toml"


def small():  # type: ignore[no-untyped-def]
    scenario = load_scenario(SCENARIO).with_round_trips(1)
    return dataclasses.replace(scenario, values=scenario.values[:4])


def records(result) -> list[dict]:  # type: ignore[no-untyped-def,type-arg]
    return [p.record() for p in result.points]


def test_workers_and_dask_equal_the_serial_run_point_by_point(fmus: Path) -> None:
    scenario = small()
    serial = run_scenario(scenario, fmus)
    pooled = run_scenario(scenario, fmus, workers=2)
    assert records(pooled) == records(serial)  # exactly: the same FMUs, the same arithmetic
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        distributed = run_scenario(scenario, fmus, scheduler=cluster.scheduler_address)
    assert records(distributed) == records(serial)
    for a, b in zip(serial.points, distributed.points, strict=True):
        assert (a.trace.time == b.trace.time).all()
        assert all((a.trace[k] == b.trace[k]).all() for k in a.trace.signals)


def test_an_interrupted_sweep_keeps_its_points_and_resume_runs_only_the_rest(
    fmus: Path, tmp_path: Path
) -> None:
    scenario = small()
    out = tmp_path / "out"
    store = PointStore(out, scenario)
    store.open(resume=False)

    class Interrupted(Exception):
        pass

    def interrupt_after_two(result) -> None:  # type: ignore[no-untyped-def]
        store.save(result)
        if len(list((out / "points").glob("*.json"))) == 2:
            raise Interrupted

    with pytest.raises(Interrupted):
        run_scenario(scenario, fmus, finished=interrupt_after_two)
    assert len(store.completed()) == 2 and not (out / "result.json").exists()
    ran = []
    resumed = run_scenario(
        scenario, fmus, done=store.completed(), finished=lambda r: ran.append(r.point.index)
    )
    assert ran == [2, 3]  # only the missing points
    store.finish(resumed)
    assert records(resumed) == records(run_scenario(scenario, fmus))
    # a changed scenario does not pick up the old points
    other = dataclasses.replace(scenario, dwell=0.3)
    assert PointStore(out, other).completed() == {}


def test_run_cli_with_workers_out_and_resume(fmus: Path, tmp_path: Path) -> None:
    scenario = scenario_copy(tmp_path, "cartesian_cycloidal_test_t1", ("stop = 0.5", "stop = 0.3"))
    out = tmp_path / "out"
    args = run_command(scenario, fmus, "--out", str(out), "--json")
    first = subprocess.run([*args, "--workers", "2"], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert first.stderr == ""  # quiet under --json: no progress bar
    (out / "points" / "001_t1=0.275.json").unlink()  # as if interrupted before that point finished
    again = subprocess.run([*args, "--resume"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["points"] == json.loads(first.stdout)["points"]
    bad = subprocess.run([*args[:-3], "--resume"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--resume" in bad.stderr


def t_sweep(points: int) -> tuple[Scenario, list[SweepPoint]]:
    """The first ``points`` of a T sweep (0.7 s, 0.8 s, ...), one round trip each."""
    scenario = load_scenario(ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml").with_round_trips(1)
    return scenario, scenario.points()[:points]


def test_points_run_where_asked_and_the_longest_are_handed_out_first(
    fmus: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """In this process by default and with one worker, in order; in worker processes with two;
    on the Dask cluster's workers with a scheduler, handed out longest first (one worker thread
    runs them in the order given).  A run
    in this process leaves ``sys.path`` as it was (pythonfmu puts each FMU's resources first), and
    the workers import this package even where another copy comes first on it (as a pythonfmu FMU
    run by another host in this process leaves its bundled one)."""
    monkeypatch.setattr(parallel, "run_point", where.run_point_and_say_where)
    scenario, points = t_sweep(5)
    here, search_path = os.getpid(), list(sys.path)
    for kwargs in ({}, {"workers": 1}):
        ran = list(run_points(scenario, points, fmus, **kwargs))  # type: ignore[arg-type]
        assert [run.pid for run in ran] == [here] * 5
        assert [run.result.point for run in ran] == points
        assert sys.path == search_path
    other = tmp_path / "resources" / "servo_energy"
    other.mkdir(parents=True)
    (other / "__init__.py").write_text('raise ImportError("an FMU\'s bundled copy")\n')
    with monkeypatch.context() as patched:
        patched.syspath_prepend(str(other.parent))
        pooled = list(run_points(scenario, points, fmus, workers=2))
    assert here not in {run.pid for run in pooled} and len({run.pid for run in pooled}) <= 2
    assert {run.package for run in pooled} == {servo_energy.__file__}
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster.scheduler_address) as client:  # type: ignore[no-untyped-call]
            workers = set(client.run(os.getpid).values())  # type: ignore[no-untyped-call]
        distributed = list(run_points(scenario, points, fmus, scheduler=cluster.scheduler_address))
    assert {run.pid for run in distributed} <= workers and here not in workers
    assert sorted(run.result.point.index for run in distributed) == [p.index for p in points]
    in_turn = sorted(distributed, key=lambda run: run.started)
    assert [run.result.point for run in in_turn] == points[::-1]  # 1.1 s first, 0.7 s last


def test_a_sweep_stopped_early_cancels_the_points_not_yet_started(
    fmus: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """Closing the results after the first (an error, Ctrl-C, a reader gone) leaves the points
    queued behind the two running ones unrun."""
    monkeypatch.setattr(parallel, "run_point", where.run_point_and_say_where)
    monkeypatch.setenv(where.RAN, str(tmp_path))
    scenario, points = t_sweep(12)
    results = run_points(scenario, points, fmus, workers=2)
    next(results)
    results.close()
    assert 2 <= len(list(tmp_path.iterdir())) <= 6 < len(points)


def test_a_scheduler_that_never_answers_is_refused_after_the_connect_timeout(fmus: Path) -> None:
    """A port that accepts connections and says nothing: refused after CONNECT_TIMEOUT, 10 s, as
    docs/scenarios.md says, naming the address and the wait.  The thread still waiting on it is a
    daemon: it never keeps the process from exiting."""
    scenario, points = t_sweep(1)
    with socket.create_server(("127.0.0.1", 0)) as silent:
        address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        started = time.monotonic()
        with pytest.raises(InputError) as refused:
            next(run_points(scenario, points, fmus, scheduler=address))
        waited = time.monotonic() - started
        connecting = [t for t in threading.enumerate() if t.name == "servo-energy dask connect"]
        assert connecting and all(t.daemon for t in connecting)
    assert CONNECT_TIMEOUT == 10.0 and CONNECT_TIMEOUT <= waited < 3 * CONNECT_TIMEOUT
    assert str(refused.value) == f"--scheduler = '{address}': no Dask scheduler answered within 10.0 s"


class DelayingProxy:
    """A TCP port that accepts at once and joins each connection to ``upstream`` only after
    ``delay`` s: a scheduler that answers late.  Counts the bytes it passed back."""

    def __init__(self, upstream: str, delay: float) -> None:
        host, port = upstream.removeprefix("tcp://").rsplit(":", 1)
        self.upstream, self.delay, self.answered = (host, int(port)), delay, 0
        self.server = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp://127.0.0.1:{self.server.getsockname()[1]}"
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                client, _ = self.server.accept()
            except OSError:  # closed
                return
            threading.Thread(target=self._join, args=(client,), daemon=True).start()

    def _join(self, client: socket.socket) -> None:
        time.sleep(self.delay)
        try:
            upstream = socket.create_connection(self.upstream)
        except OSError:  # the scheduler stopped first: a retry that outlived its test
            client.close()
            return
        threading.Thread(target=self._pipe, args=(client, upstream, False), daemon=True).start()
        self._pipe(upstream, client, True)

    def _pipe(self, source: socket.socket, sink: socket.socket, answers: bool) -> None:
        with contextlib.suppress(OSError):  # the other side gone
            while data := source.recv(65536):
                self.answered += len(data) if answers else 0
                sink.sendall(data)
            sink.shutdown(socket.SHUT_WR)


def test_a_scheduler_that_answers_too_late_is_refused_and_the_connection_ends_quietly(
    fmus: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A scheduler behind a port that answers after 2.5 s, with CONNECT_TIMEOUT at 1 s: refused
    after 1 s.  The connecting thread's own failure, later, is not raised in it (nothing printed)
    and leaves no client on the scheduler."""
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT", 1.0)
    raised: list[threading.ExceptHookArgs] = []
    monkeypatch.setattr(threading, "excepthook", raised.append)
    scenario, points = t_sweep(1)
    with LocalCluster(
        n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        before = set(cluster.scheduler.clients)
        late = DelayingProxy(cluster.scheduler_address, 2.5)
        already = set(threading.enumerate())
        started = time.monotonic()
        with pytest.raises(InputError, match=r"no Dask scheduler answered within 1.0 s$"):
            next(run_points(scenario, points, fmus, scheduler=late.address))
        assert 1.0 <= time.monotonic() - started < 2.5
        (connecting,) = [
            t for t in set(threading.enumerate()) - already if t.name == "servo-energy dask connect"
        ]
        connecting.join(timeout=20.0)
        late.server.close()
        assert not connecting.is_alive() and late.answered > 0
        assert set(cluster.scheduler.clients) == before
    assert not raised


def test_a_refused_scheduler_is_refused_with_its_reason_and_no_workers_at_all(fmus: Path) -> None:
    """distributed retries a refused address for half of CONNECT_TIMEOUT, 5 s, and its reason is
    passed on.  No workers at all are refused before any run."""
    scenario, points = t_sweep(1)
    started = time.monotonic()
    with pytest.raises(InputError) as refused:
        next(run_points(scenario, points, fmus, scheduler="tcp://127.0.0.1:9"))
    assert CONNECT_TIMEOUT / 2 <= time.monotonic() - started < CONNECT_TIMEOUT
    assert str(refused.value) == (
        "--scheduler = 'tcp://127.0.0.1:9': no Dask scheduler answered (Timed out trying to connect to "
        "tcp://127.0.0.1:9 after 5 s)"
    )
    with pytest.raises(InputError, match=r"^workers = 0: must be >= 1$"):
        next(run_points(scenario, points, fmus, workers=0))
