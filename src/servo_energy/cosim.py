"""A co-simulation master over fmpy's FMU2Slave: fixed step, Gauss-Seidel, records every connection.

Like ``fmpy/ssp/simulation.py``: instantiate, set parameters, initialise, then
per step set inputs, step each FMU in order, copy connections, record.  Names
are resolved to value references once; time is ``t0 + n h``.

Each FMU file is extracted once per process, into that process's own folder (a forked child
gets one of its own), and its library is never unloaded:
pythonfmu's binary finalises its Python state when unloaded, which corrupts a
Python host's heap (PythonFMU issue #228; fmpy's advice in FMPy #147 is not to
free the library).  Instances are freed after every run.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from ctypes import Array, byref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Fatal,
    fmi2Real,
    fmi2ValueReference,
    fmi2Warning,
)
from fmpy.logging import addLoggerProxy

from . import interrupts
from ._types import FloatArray
from .errors import FmuError

__all__ = ["Component", "Connection", "Master", "Trace", "logging_callbacks"]

Value = float | int | bool


@dataclass(frozen=True)
class Component:
    """One FMU instance of the system: its name, file and parameter values (SI)."""

    name: str
    fmu: Path
    parameters: Mapping[str, Value] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    """``source.variable -> target.variable``, both Real."""

    source: str
    output: str
    target: str
    input: str


@dataclass(frozen=True)
class Trace:
    """Recorded signals: ``time`` (s) and ``signals["component.variable"]`` arrays (SI)."""

    time: FloatArray
    signals: dict[str, FloatArray]

    def __getitem__(self, name: str) -> FloatArray:
        return self.signals[name]


class FMU2ResidentSlave(FMU2Slave):  # type: ignore[misc]
    """An FMU2Slave that leaves its shared library loaded (see the module docstring).

    fmpy derives the FMI version from the class name, hence the "FMU2" prefix.
    """

    def freeLibrary(self) -> None:  # noqa: N802 (fmpy's name)
        pass


_EXTRACTED: dict[tuple[int, str, int], Path] = {}
_WORKDIRS: dict[int, Path] = {}


def _workdir() -> Path:
    """This process's folder of extracted FMUs, made on first use and removed when it exits.

    One per process id: a forked child that unzipped into the folder it inherited would write
    over a library its parent or a sibling has mapped there (they die of SIGBUS), and removing
    the folder at its exit would take the parent's FMUs with it."""
    pid = os.getpid()
    if pid not in _WORKDIRS:
        _WORKDIRS[pid] = Path(tempfile.mkdtemp(prefix="servo_energy_fmus_"))
        atexit.register(_remove_workdir, pid)
    return _WORKDIRS[pid]


def _remove_workdir(pid: int) -> None:
    """Remove process ``pid``'s folder, only in that process (a forked child inherits the call)."""
    if os.getpid() == pid:
        shutil.rmtree(_WORKDIRS[pid], ignore_errors=True)


def _extracted(fmu: Path) -> Path:
    """``fmu`` unzipped once per process (a rebuilt file is extracted again)."""
    key = (os.getpid(), str(fmu.resolve()), fmu.stat().st_mtime_ns)
    if key not in _EXTRACTED:
        target = _workdir() / f"{len(_EXTRACTED):03d}_{fmu.stem}"
        _EXTRACTED[key] = Path(extract(str(fmu), unzipdir=str(target)))
    return _EXTRACTED[key]


_STATUS = {2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal"}


def logging_callbacks(log: Callable[[int, str, str], None]) -> fmi2CallbackFunctions:
    """FMI callbacks whose logger calls ``log(status, category, message)`` (nothing is printed)."""

    def logger(environment: object, instance: bytes, status: int, category: bytes, message: bytes) -> None:
        log(status, (category or b"").decode(errors="replace"), message.decode(errors="replace"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))  # formats the FMU's variadic message
    return callbacks


class _Instance:
    """An instantiated FMU with its value references."""

    def __init__(self, component: Component) -> None:
        self.name = component.name
        description = read_model_description(str(component.fmu))
        self.variables = {v.name: v for v in description.modelVariables}
        unzipped = str(_extracted(component.fmu))
        self.slave = FMU2ResidentSlave(
            guid=description.guid,
            unzipDirectory=unzipped,
            modelIdentifier=description.coSimulation.modelIdentifier,
            instanceName=component.name,
        )
        self.parameters = component.parameters
        self.fatal = False
        self.errors: list[str] = []  # the FMU's logged errors, for the message of a failed call
        self.callbacks = logging_callbacks(self._keep_error)

    def _keep_error(self, status: int, category: str, message: str) -> None:
        if status > fmi2Warning:
            self.errors.append(message)

    def instantiate(self) -> None:
        """fmi2Instantiate with a logger that keeps the FMU's error messages (nothing is printed).

        pythonfmu's binary puts the FMU's ``resources`` folder first on ``sys.path`` to import its
        slave, and leaves it there; it is taken off again, or every process spawned afterwards
        (a sweep's workers) would import the FMU's bundled copy of this package from a temporary
        folder instead of this one."""
        search_path = list(sys.path)
        try:
            self.slave.instantiate(callbacks=self.callbacks)
        finally:
            sys.path[:] = search_path

    @contextlib.contextmanager
    def reporting(self) -> Iterator[None]:
        """Turn fmpy's exception for a failed call into :class:`FmuError` with the FMU's message."""
        try:
            yield
        except FMICallException as error:
            self.fatal = self.fatal or error.status == fmi2Fatal
            raise self.failure(str(error.function), int(error.status)) from None

    def failure(self, function: str, status: int) -> FmuError:
        """The error of a failed call, with what the FMU logged."""
        said = self.errors[-1] if self.errors else "no message logged"
        return FmuError(f"{self.name}: {function} returned {_STATUS.get(status, status)}: {said}")

    def reference(self, name: str) -> int:
        try:
            return int(self.variables[name].valueReference)
        except KeyError:
            raise KeyError(f"{self.name} has no variable {name!r}") from None

    def call(self, function: str) -> Callable[..., int]:
        """The FMU's raw ``function`` (fmpy's argtypes), raising on a status above fmi2Warning.

        fmpy's wrappers cost a Python call each; the master calls these per step.  After
        fmi2Fatal the instance is marked, and nothing is called into it again (``fatal``).
        """
        raw = getattr(self.slave.dll, function)
        component = self.slave.component

        def checked(*args: Any) -> int:
            status: int = raw(component, *args)
            if status > fmi2Warning:
                self.fatal = self.fatal or status == fmi2Fatal
                raise self.failure(function, status)
            return status

        return checked

    def reader(self, refs: list[int]) -> tuple[Callable[[], int], Array[fmi2Real]]:
        """A ``getReal(refs)`` into a buffer built once: (the call, the buffer it fills)."""
        count = len(refs)
        vr, buffer = (fmi2ValueReference * count)(*refs), (fmi2Real * count)()
        call = self.call("fmi2GetReal")
        return (lambda: call(vr, count, buffer)), buffer

    def writer(self, refs: list[int]) -> tuple[Callable[[], int], Array[fmi2Real]]:
        """A ``setReal(refs)`` from a buffer built once: (the call, the buffer it sends)."""
        count = len(refs)
        vr, buffer = (fmi2ValueReference * count)(*refs), (fmi2Real * count)()
        call = self.call("fmi2SetReal")
        return (lambda: call(vr, count, buffer)), buffer

    def set_parameters(self) -> None:
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in self.parameters.items():
            kind = self.variables[name].type if name in self.variables else None
            if kind is None:
                raise KeyError(f"{self.name} has no parameter {name!r}")
            refs, values = by_type.setdefault(kind, ([], []))
            refs.append(self.reference(name))
            values.append(value)
        setters = {
            "Real": self.slave.setReal,
            "Integer": self.slave.setInteger,
            "Boolean": self.slave.setBoolean,
        }
        for kind, (refs, values) in by_type.items():
            setters[kind](refs, values)


class _Stage(NamedTuple):
    """One instance's work per step: copy the connected outputs in, set, step, get."""

    copies: list[tuple[int, Array[fmi2Real], int]]  # (input slot, source buffer, source slot)
    inputs: Array[fmi2Real]
    set_inputs: Callable[[], int] | None
    do_step: Callable[..., int]
    get_outputs: Callable[[], int] | None


class Master:
    """Fixed-step Gauss-Seidel co-simulation of ``components`` in the given order."""

    def __init__(
        self,
        components: Sequence[Component],
        connections: Sequence[Connection],
        record: Sequence[tuple[str, str]] = (),
        step: float = 1e-3,
    ) -> None:
        if not (math.isfinite(step) and step > 0.0):
            raise ValueError(f"step = {step!r}: must be > 0 s")
        self.components, self.connections, self.step = tuple(components), tuple(connections), step
        wanted = [(c.source, c.output) for c in connections] + list(record)
        self.record = list(dict.fromkeys(wanted))

    def run(self, stop_time: float, start_time: float = 0.0) -> Trace:
        """Simulate from ``start_time`` to ``stop_time`` (s); return the recorded signals."""
        instances: list[_Instance] = []
        try:
            with interrupts.deferred():
                for component in self.components:
                    instance = _Instance(component)
                    instance.instantiate()
                    instances.append(instance)
                return self._simulate({i.name: i for i in instances}, start_time, stop_time)
        finally:
            for instance in instances:
                if instance.fatal:  # FMI: after fmi2Fatal, no call into the instance is allowed
                    continue
                with contextlib.suppress(Exception):  # a failed instance cannot terminate
                    instance.slave.terminate()
                instance.slave.freeInstance()

    def _simulate(self, by_name: dict[str, _Instance], start: float, stop: float) -> Trace:
        for instance in by_name.values():
            with instance.reporting():
                instance.slave.setupExperiment(startTime=start)
                instance.slave.enterInitializationMode()
                instance.set_parameters()
        order = list(by_name.values())
        # per instance: the outputs read once per step (for connections and the record) ...
        reads: dict[str, list[str]] = {i.name: [] for i in order}
        for component, name in [(c.source, c.output) for c in self.connections] + self.record:
            if name not in reads[component]:
                reads[component].append(name)
        read_refs = {n: [by_name[n].reference(v) for v in names] for n, names in reads.items()}
        # ... and the inputs set from them: (input refs, [(source, position in its read list)])
        feeds: dict[str, tuple[list[int], list[tuple[str, int]]]] = {i.name: ([], []) for i in order}
        for c in self.connections:
            refs, sources = feeds[c.target]
            refs.append(by_name[c.target].reference(c.input))
            sources.append((c.source, reads[c.source].index(c.output)))
        steps = int(round((stop - start) / self.step))
        columns = {f"{c}.{n}": np.empty(steps + 1) for c, n in self.record}
        readers = {i.name: i.reader(read_refs[i.name]) for i in order}
        writers = {i.name: i.writer(feeds[i.name][0]) for i in order}
        slots = [(columns[f"{c}.{n}"], readers[c][1], reads[c].index(n)) for c, n in self.record]
        stages = []
        for instance in order:
            set_inputs, inputs = writers[instance.name]
            copies = [(k, readers[s][1], j) for k, (s, j) in enumerate(feeds[instance.name][1])]
            stages.append(
                _Stage(
                    copies,
                    inputs,
                    set_inputs if copies else None,
                    instance.call("fmi2DoStep"),
                    readers[instance.name][0] if read_refs[instance.name] else None,
                )
            )

        def sample(row: int) -> None:
            for column, buffer, k in slots:
                column[row] = buffer[k]

        for stage in stages:  # outputs as calculated in initialization mode: what a back edge carries in
            if stage.get_outputs is not None:
                stage.get_outputs()
        for instance, stage in zip(order, stages, strict=True):
            for k, source, j in stage.copies:  # initial values flow in order, as the steps do
                stage.inputs[k] = source[j]
            if stage.set_inputs is not None:
                stage.set_inputs()
            with instance.reporting():
                instance.slave.exitInitializationMode()
            if stage.get_outputs is not None:
                stage.get_outputs()
        sample(0)
        h = self.step
        for n in range(steps):
            interrupts.raise_pending()
            t = start + n * h
            for copies, inputs, put, do_step, get in stages:
                for k, source, j in copies:
                    inputs[k] = source[j]
                if put is not None:
                    put()
                do_step(t, h, 1)
                if get is not None:
                    get()
            sample(n + 1)
        interrupts.raise_pending()  # one that came during the last step
        time: FloatArray = start + self.step * np.arange(steps + 1, dtype=float)
        return Trace(time=time, signals=columns)
