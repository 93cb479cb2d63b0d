"""What the slave scripts in ``fmu_src/`` share: variable registration, parameters, errors, state.

pythonfmu's loader finds a slave by the literal ``class Name(Fmi2Slave):`` in
its script, so the scripts subclass ``Fmi2Slave`` directly and call these
functions instead of inheriting them.

Errors: pythonfmu 0.7's binary turns any Python exception into fmi2Fatal, logged
with a NULL category (which aborts OMSimulator's process), and ``False`` from
``do_step`` into fmi2Discard.  So no exception leaves a slave: :func:`guard` logs
it as fmi2Error with the category ``logStatusError``, remembers it, and every
later step returns ``False`` (fmi2Discard) with the same message.  Numpy-free.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterable, MutableMapping, Sequence
from pathlib import Path
from typing import Any

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from ..drive.parameters import PARAMETERS
from ..errors import InputError
from ..names import coordinate
from .enumerations import TRANSMISSION_KIND
from .interfaces import Variable

__all__ = [
    "built_kind",
    "check_coordinate",
    "check_finite",
    "check_step",
    "get_state",
    "guard",
    "plant_values",
    "register",
    "set_state",
    "setup_planner",
    "start_references",
    "step_references",
]

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "Enumeration": Integer}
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
        slave.register_variable(
            _TYPES[var.kind](
                var.name,
                causality=_CAUSALITY[var.causality],
                variability=Fmi2Variability[var.variability],
                description=var.description,  # the build writes the unit in (model_description.complete)
                getter=_getter(store, var.name),
                setter=None if var.causality == "output" else _setter(store, var.name),
            ),
            nested=False,
        )


def _zero(var: Variable) -> Any:
    return {"Real": 0.0, "Integer": 0, "Boolean": False, "Enumeration": 1}[var.kind]


def _getter(store: MutableMapping[str, Any], name: str) -> Callable[[], Any]:
    return lambda: store[name]


def _setter(store: MutableMapping[str, Any], name: str) -> Callable[[Any], None]:
    def assign(value: Any) -> None:
        store[name] = value

    return assign


def plant_values(store: MutableMapping[str, Any]) -> tuple[str, dict[str, float]]:
    """``(transmission.kind, {parameter: value})`` from the FMU's variables."""
    kind = TRANSMISSION_KIND.item("transmission.kind", store["transmission.kind"])
    return kind, {p.name: float(store[p.name]) for p in PARAMETERS}


def built_kind(slave: Fmi2Slave) -> str | None:
    """The transmission kind this FMU was built for (``None`` outside a built FMU)."""
    if slave.resources is None:
        return None
    path = Path(slave.resources) / COORDINATE_FILE
    return path.read_text().strip() if path.is_file() else None


def check_coordinate(slave: Fmi2Slave, kind: str) -> None:
    """Refuse a transmission kind other than the one whose units the FMU declares."""
    built = built_kind(slave)
    if built is not None and coordinate(kind) != built:
        raise InputError(
            "transmission.kind",
            kind,
            f'this FMU declares units for "{built}"; use the {built} build or the other one',
        )


def check_step(step_size: float) -> None:
    """Refuse a communication step that is not a finite number > 0 s."""
    if not (math.isfinite(step_size) and step_size > 0.0):
        raise InputError("communicationStepSize", step_size, "must be a finite number > 0 s")


def check_finite(names: Sequence[str], values: Sequence[float]) -> None:
    """Refuse the first of ``values`` that is not a finite number, by its name (cheap when all are)."""
    if all(map(math.isfinite, values)):
        return
    name, value = next((n, v) for n, v in zip(names, values, strict=True) if not math.isfinite(v))
    raise InputError(name, value, "must be a finite number")


def guard(slave: Any, call: str, action: Callable[..., None], *args: float) -> bool:
    """Run ``action(*args)``; on any exception log it as fmi2Error and return False (module docstring).

    After one failure the instance stays failed: ``slave.failure`` holds the message.
    """
    if getattr(slave, "failure", None) is None:
        try:
            action(*args)
            return True
        except Exception as error:  # every exception: none may reach pythonfmu's binary
            reason = str(error) if isinstance(error, InputError) else f"{type(error).__name__}: {error}"
            slave.failure = f"{call}: {reason}"
    slave.log(f"{slave.instance_name}: {slave.failure}", Fmi2Status.error, "logStatusError")
    return False


def setup_planner(slave: Any, variables: Iterable[Variable]) -> None:
    """A planner slave's ``__init__``: its variables registered into ``slave.values``, the
    transmission kind it was built for, no failure and no references planned yet."""
    slave.values = {}
    register(slave, variables, slave.values)
    slave.values["transmission.kind"] = TRANSMISSION_KIND.value(built_kind(slave) or "belt")
    slave.failure = None
    slave.sampler = None


def start_references(slave: Any, motion: Any) -> None:
    """Sample ``motion`` (its ``at_times``) from now on; the references at t = 0 into ``slave.values``."""
    from ..cycle import CycleSampler  # numpy: the planners only, never the meter

    values = slave.values
    values["q_ref"], values["v_ref"], values["a_ref"], values["finished"] = motion.at_time(0.0)
    slave.sampler = CycleSampler(motion)


def step_references(slave: Any, current_time: float, step_size: float) -> None:
    """A planner's ``fmi2DoStep``: the references at the step's end into ``slave.values``."""
    check_step(step_size)
    if slave.sampler is None:
        raise RuntimeError("fmi2DoStep before fmi2ExitInitializationMode")
    q, v, a, finished = slave.sampler.sample(current_time + step_size, step_size)
    check_finite(("q_ref", "v_ref", "a_ref"), (q, v, a))
    values = slave.values
    values["q_ref"], values["v_ref"], values["a_ref"], values["finished"] = q, v, a, finished


def get_state(base: dict[str, Any], hidden: Any) -> dict[str, Any]:
    """The FMU state: the registered variables plus the model's hidden state."""
    state = dict(base)
    state[HIDDEN] = copy.deepcopy(hidden)
    return state


def set_state(state: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """Split a state from :func:`get_state` into (variables, hidden state)."""
    variables = {k: v for k, v in state.items() if k != HIDDEN}
    return variables, copy.deepcopy(state.get(HIDDEN))
