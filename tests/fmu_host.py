"""A small FMI host for the tests: an FMU instance by variable name, with its log captured."""

from __future__ import annotations

from ctypes import byref
from pathlib import Path

from fmpy import calloc, extract, free, read_model_description  # type: ignore[attr-defined]
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

_EXTRACTED: dict[Path, str] = {}


class Loaded:
    """An instantiated FMU: ``set``/``get`` by name; ``log`` holds (status, category, message)."""

    def __init__(self, fmu: Path, name: str) -> None:
        self.description = read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.refs = {name: v.valueReference for name, v in self.variables.items()}
        if fmu not in _EXTRACTED:
            _EXTRACTED[fmu] = extract(str(fmu))
        self.slave = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=_EXTRACTED[fmu],
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.slave.freeLibrary = lambda: None  # pythonfmu's library must stay loaded (see cosim.py)
        self.log: list[tuple[int, str, str]] = []
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(self._record)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        self.callbacks = callbacks
        self.slave.instantiate(loggingOn=True, callbacks=callbacks)

    def _record(self, environment, instance, status, category, message) -> None:  # type: ignore[no-untyped-def]
        self.log.append((status, (category or b"").decode(), message.decode()))

    def start(self, values: dict[str, float | int | bool]) -> None:
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.set(values)
        self.slave.exitInitializationMode()

    def set(self, values: dict[str, float | int | bool]) -> None:
        for name, value in values.items():
            kind = self.variables[name].type
            if kind == "Real":
                self.slave.setReal([self.refs[name]], [float(value)])
            elif kind == "Boolean":
                self.slave.setBoolean([self.refs[name]], [bool(value)])
            else:  # Integer (the enumerations too)
                self.slave.setInteger([self.refs[name]], [int(value)])

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.refs[n] for n in names])

    def step(self, time: float, size: float) -> None:
        self.slave.doStep(currentCommunicationPoint=time, communicationStepSize=size)

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
