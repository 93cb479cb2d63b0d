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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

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
        # per target: (refs to set) fed from (source instance, refs to get); per instance: record refs
        feeds: dict[str, list[tuple[_Instance, list[int], list[int]]]] = {}
        for target in order:
            groups: dict[str, tuple[list[int], list[int]]] = {}
            for c in self.connections:
                if c.target == target.name:
                    outs, ins = groups.setdefault(c.source, ([], []))
                    outs.append(by_name[c.source].reference(c.output))
                    ins.append(target.reference(c.input))
            feeds[target.name] = [(by_name[s], o, i) for s, (o, i) in groups.items()]
        recorded = {i.name: [n for (c, n) in self.record if c == i.name] for i in order}
        record_refs = {name: [by_name[name].reference(v) for v in names] for name, names in recorded.items()}
        steps = int(round((stop - start) / self.step))
        columns = {f"{c}.{n}": np.empty(steps + 1) for c, n in self.record}

        def transfer(target: _Instance) -> None:
            for source, outs, ins in feeds[target.name]:
                target.slave.setReal(ins, source.slave.getReal(outs))

        def sample(row: int) -> None:
            for instance in order:
                refs = record_refs[instance.name]
                if refs:
                    for name, value in zip(
                        recorded[instance.name], instance.slave.getReal(refs), strict=True
                    ):
                        columns[f"{instance.name}.{name}"][row] = value

        for instance in order:  # initial values flow in order, as the steps do
            transfer(instance)
            instance.slave.exitInitializationMode()
        sample(0)
        for n in range(steps):
            t = start + n * self.step
            for instance in order:
                transfer(instance)
                instance.slave.doStep(currentCommunicationPoint=t, communicationStepSize=self.step)
            sample(n + 1)
        time: FloatArray = start + self.step * np.arange(steps + 1, dtype=float)
        return Trace(time=time, signals=columns)
