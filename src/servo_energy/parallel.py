"""Where sweep points run: in this process, in local worker processes, or on a Dask cluster.

Each point is independent (its own FMU instances), so the backends only differ
in where :func:`servo_energy.sweep.run_point` is called; results are identical
point by point.  Worker processes are *spawned*, not forked: pythonfmu's
library must not be inherited half-initialised.  On a Dask cluster the FMU
folder must be readable by the workers (a shared file system).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import queue
import sys
import threading
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import InputError
from .scenario import Scenario, SweepPoint
from .sweep import PointResult, run_point

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["run_points"]


def run_points(
    scenario: Scenario,
    points: Sequence[SweepPoint],
    fmus: Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
) -> Iterator[PointResult]:
    """Co-simulate ``points``, yielding each result as it finishes (in any order): here, in
    ``workers`` local processes (>= 1), or on the Dask cluster whose scheduler is at ``scheduler``."""
    if workers < 1:
        raise InputError("workers", workers, "must be >= 1")
    if scheduler is not None or workers > 1:
        # longest first: the last points to start are the short ones, so the workers finish together
        ordered = sorted(points, key=lambda p: p.duration, reverse=True)
        if scheduler is not None:
            yield from _dask(scenario, ordered, fmus.absolute(), scheduler)  # workers have other cwds
        else:
            yield from _processes(scenario, ordered, fmus, workers)
    else:
        for point in points:
            yield run_point(scenario, point, fmus)


def _processes(
    scenario: Scenario, points: Sequence[SweepPoint], fmus: Path, workers: int
) -> Iterator[PointResult]:
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        with _spawning_this_package():  # the workers are started as the points are submitted
            futures = [pool.submit(run_point, scenario, point, fmus) for point in points]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.cancel()


PACKAGE_FOLDER = str(Path(__file__).resolve().parents[1])
"""The folder this package is imported from (site-packages, or a checkout's ``src``)."""


@contextlib.contextmanager
def _spawning_this_package() -> Iterator[None]:
    """``sys.path`` with this package's folder first, for the workers spawned meanwhile, which
    are given the parent's ``sys.path``: a process that ran a pythonfmu FMU of ours (fmpy's
    ``simulate_fmu``, say) has that FMU's ``resources`` folder first on it, and there the copy of
    this package the FMU was built with."""
    saved = list(sys.path)
    sys.path.insert(0, PACKAGE_FOLDER)
    try:
        yield
    finally:
        sys.path[:] = saved


CONNECT_TIMEOUT = 10.0
"""Seconds to wait for a Dask scheduler before saying it cannot be reached."""


def _connect(address: str) -> Client:
    """A client of the Dask scheduler at ``address``, connected within CONNECT_TIMEOUT s.

    distributed bounds the TCP connection by its timeout, but not the handshake after it: a port
    that accepts and never answers would be waited on for ever.  So the client connects in a
    thread, with half that time for distributed's own retries (a refused or unreachable address
    is refused with its reason), and is given up after CONNECT_TIMEOUT s (closed if it connects
    later).

    Raises
    ------
    InputError
        No answer in time, or the connection refused."""
    from distributed import Client

    answers: queue.Queue[Client | Exception] = queue.Queue()
    given_up = threading.Event()
    answering = threading.Lock()

    def connect() -> None:
        try:
            answer: Client | Exception = Client(address, timeout=CONNECT_TIMEOUT / 2)  # type: ignore[no-untyped-call]
        except Exception as error:  # the caller's to raise: nothing printed from this thread
            answer = error
        with answering:
            if not given_up.is_set():
                answers.put(answer)
                return
        if isinstance(answer, Client):  # connected after all, too late
            answer.close()  # type: ignore[no-untyped-call]

    threading.Thread(target=connect, name="servo-energy dask connect", daemon=True).start()
    answer: Client | Exception | None
    try:
        answer = answers.get(timeout=CONNECT_TIMEOUT)
    except queue.Empty:
        with answering:
            given_up.set()
            answer = None if answers.empty() else answers.get_nowait()
    if isinstance(answer, Client):
        return answer
    if answer is None:
        raise InputError("--scheduler", address, f"no Dask scheduler answered within {CONNECT_TIMEOUT} s")
    if isinstance(answer, (OSError, TimeoutError)):
        raise InputError("--scheduler", address, f"no Dask scheduler answered ({answer})")
    raise answer


def _dask(
    scenario: Scenario, points: Sequence[SweepPoint], fmus: Path, address: str
) -> Iterator[PointResult]:
    from distributed import as_completed as dask_completed

    with _connect(address) as client:
        futures = [client.submit(run_point, scenario, point, fmus, pure=False) for point in points]
        try:
            for future in dask_completed(futures):  # type: ignore[no-untyped-call]
                yield future.result()
        finally:
            client.cancel(futures)
