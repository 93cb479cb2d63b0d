"""What the slave scripts in ``fmu_src/`` share: variable registration, parameters, errors, state.

pythonfmu's loader finds a slave by the literal ``class Name(Fmi2Slave):`` in
its script, so the scripts subclass ``Fmi2Slave`` directly and call these
functions instead of inheriting them.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable, MutableMapping
from pathlib import Path
from typing import Any

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from ..drive.parameters import PARAMETERS
from ..errors import InputError
from .interfaces import Variable

__all__ = ["coordinate", "fail", "get_state", "plant_values", "register", "set_state"]

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
}
HIDDEN = "__model_state__"
COORDINATE_FILE = "coordinate.txt"


def register(slave: Fmi2Slave, variables: Iterable[Variable], store: MutableMapping[str, Any]) -> None:
    """Register ``variables`` on ``slave``, each reading and writing ``store[name]``."""
    for var in variables:
        store[var.name] = var.start if var.start is not None else _zero(var)
        if var.causality == "parameter":
            variability = Fmi2Variability.fixed
        elif var.kind == "Real":
            variability = Fmi2Variability.continuous
        else:
            variability = Fmi2Variability.discrete
        text = f"{var.description} [{var.unit}]" if var.unit else var.description
        slave.register_variable(
            _TYPES[var.kind](
                var.name,
                causality=_CAUSALITY[var.causality],
                variability=variability,
                description=text,
                getter=_getter(store, var.name),
                setter=None if var.causality == "output" else _setter(store, var.name),
            ),
            nested=False,
        )


def _zero(var: Variable) -> Any:
    return {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}[var.kind]


def _getter(store: MutableMapping[str, Any], name: str) -> Callable[[], Any]:
    return lambda: store[name]


def _setter(store: MutableMapping[str, Any], name: str) -> Callable[[Any], None]:
    def assign(value: Any) -> None:
        store[name] = value

    return assign


def plant_values(store: MutableMapping[str, Any]) -> tuple[str, dict[str, float]]:
    """``(transmission.kind, {parameter: value})`` from the FMU's variables."""
    return str(store["transmission.kind"]), {p.name: float(store[p.name]) for p in PARAMETERS}


def coordinate(slave: Fmi2Slave) -> str | None:
    """The transmission kind this FMU was built for (``None`` outside a built FMU)."""
    if slave.resources is None:
        return None
    path = Path(slave.resources) / COORDINATE_FILE
    return path.read_text().strip() if path.is_file() else None


def check_coordinate(slave: Fmi2Slave, kind: str) -> None:
    """Refuse a transmission kind other than the one whose units the FMU declares."""
    built = coordinate(slave)
    if built is not None and kind != built:
        raise InputError(
            "transmission.kind",
            kind,
            f'this FMU declares units for "{built}"; use the {built} build or the other one',
        )


def fail(slave: Fmi2Slave, error: InputError) -> None:
    """Log ``error`` (naming the variable and value) as an fmi2Error message, then abort the call.

    pythonfmu 0.7 returns fmi2Fatal for any Python exception; the message is in
    the log with status fmi2Error and the host process keeps running.
    """
    slave.log(f"{slave.instance_name}: {error}", Fmi2Status.error)
    raise error


def get_state(base: dict[str, Any], hidden: Any) -> dict[str, Any]:
    """The FMU state: the registered variables plus the model's hidden state."""
    state = dict(base)
    state[HIDDEN] = copy.deepcopy(hidden)
    return state


def set_state(state: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """Split a state from :func:`get_state` into (variables, hidden state)."""
    variables = {k: v for k, v in state.items() if k != HIDDEN}
    return variables, copy.deepcopy(state.get(HIDDEN))
