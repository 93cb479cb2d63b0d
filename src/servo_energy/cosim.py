"""A co-simulation master over fmpy's FMU2Slave: fixed step, Gauss-Seidel, records every connection.

Like ``fmpy/ssp/simulation.py``: instantiate, set parameters, initialise, then
per step set inputs, step each FMU in order, copy connections, record.  Names
are resolved to value references once; time is ``t0 + n h``.

Each FMU file is extracted once per process and its library is never unloaded:
pythonfmu's binary finalises its Python state when unloaded, which corrupts a
Python host's heap (PythonFMU issue #228; fmpy's advice in FMPy #147 is not to
free the library).  Instances are freed after every run.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

from ._types import FloatArray

__all__ = ["Component", "Connection", "Master", "Trace"]

Value = float | int | bool | str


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


_EXTRACTED: dict[tuple[str, int], Path] = {}
_WORKDIR = Path(tempfile.mkdtemp(prefix="servo_energy_fmus_"))
atexit.register(shutil.rmtree, _WORKDIR, ignore_errors=True)


def _extracted(fmu: Path) -> Path:
    """``fmu`` unzipped once per process (a rebuilt file is extracted again)."""
    key = (str(fmu.resolve()), fmu.stat().st_mtime_ns)
    if key not in _EXTRACTED:
        target = _WORKDIR / f"{len(_EXTRACTED):03d}_{fmu.stem}"
        _EXTRACTED[key] = Path(extract(str(fmu), unzipdir=str(target)))
    return _EXTRACTED[key]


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

    def reference(self, name: str) -> int:
        try:
            return int(self.variables[name].valueReference)
        except KeyError:
            raise KeyError(f"{self.name} has no variable {name!r}") from None

    def reader(self, refs: list[int]) -> Callable[[], list[float]]:
        """A fast ``getReal(refs)``: the ctypes arrays are built once."""
        count = len(refs)
        vr, buffer = (fmi2ValueReference * count)(*refs), (fmi2Real * count)()
        call, component = self.slave.fmi2GetReal, self.slave.component

        def read() -> list[float]:
            call(component, vr, count, buffer)
            values: list[float] = buffer[:]
            return values

        return read

    def writer(self, refs: list[int]) -> Callable[[list[float]], None]:
        """A fast ``setReal(refs, values)``: the reference array is built once."""
        count = len(refs)
        vr, array = (fmi2ValueReference * count)(*refs), fmi2Real * count
        call, component = self.slave.fmi2SetReal, self.slave.component

        def write(values: list[float]) -> None:
            call(component, vr, count, array(*values))

        return write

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
            "String": self.slave.setString,
        }
        for kind, (refs, values) in by_type.items():
            setters[kind](refs, values)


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
            for component in self.components:
                instance = _Instance(component)
                instance.slave.instantiate()
                instances.append(instance)
            return self._simulate({i.name: i for i in instances}, start_time, stop_time)
        finally:
            for instance in instances:
                with contextlib.suppress(Exception):  # a failed instance cannot terminate
                    instance.slave.terminate()
                instance.slave.freeInstance()

    def _simulate(self, by_name: dict[str, _Instance], start: float, stop: float) -> Trace:
        for instance in by_name.values():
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
        slots = [(f"{c}.{n}", c, reads[c].index(n)) for c, n in self.record]
        values: dict[str, list[float]] = {}
        readers = {i.name: i.reader(read_refs[i.name]) for i in order if read_refs[i.name]}
        writers = {i.name: i.writer(feeds[i.name][0]) for i in order if feeds[i.name][0]}

        def advance(instance: _Instance, t: float | None) -> None:
            name = instance.name
            if name in writers:
                writers[name]([values[s][k] for s, k in feeds[name][1]])
            if t is None:
                instance.slave.exitInitializationMode()
            else:
                instance.slave.fmi2DoStep(instance.slave.component, t, self.step, 1)
            values[name] = readers[name]() if name in readers else []

        def sample(row: int) -> None:
            for column, component, k in slots:
                columns[column][row] = values[component][k]

        for instance in order:  # initial values flow in order, as the steps do
            advance(instance, None)
        sample(0)
        for n in range(steps):
            t = start + n * self.step
            for instance in order:
                advance(instance, t)
            sample(n + 1)
        time: FloatArray = start + self.step * np.arange(steps + 1, dtype=float)
        return Trace(time=time, signals=columns)
