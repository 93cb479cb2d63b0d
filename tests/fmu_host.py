"""A small FMI host for the tests: an FMU instance by variable name, with its log captured."""

from __future__ import annotations

from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from servo_energy.cosim import logging_callbacks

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
        self.callbacks = logging_callbacks(lambda *entry: self.log.append(entry))
        self.slave.instantiate(loggingOn=True, callbacks=self.callbacks)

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
