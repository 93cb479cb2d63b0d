"""Build the compiled FMUs (ServoPlant, DcBus): generate their variable tables, compile, zip.

The C sources (``fmu_src/servo_plant/``: one file per component, the drivetrain, the
bus system, the FMI 2.0 co-simulation layer ``fmi2_slave.c`` with the hooks of ``model.h``,
and the standard FMI 2.0 headers) include ``variables.h``, generated here from the model's
declaration (:data:`~servo_energy.fmi.interfaces.INTERFACES`): value references as C enums
(``P_`` parameters, ``U_`` inputs, ``Y_`` outputs, ``I_`` Integers), start values, bounds and
units, the model's type and header, the built transmission kind and the GUID.  Each FMU
carries the sources it is compiled from, listed in ``<SourceFiles>``, so another tool can
rebuild it.
"""

from __future__ import annotations

import math
import os
import platform
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

from ..atomic import write_zip
from ..drive.parameters import MAX_SUBSTEPS
from ..errors import BuildError
from .enumerations import TRANSMISSION_KIND
from .interfaces import Variable, build_interface
from .model_description import BuildInfo, complete, skeleton
from .units import resolve

__all__ = ["COMPILED", "CompiledModel", "build_compiled", "compiler", "variables_header"]


@dataclass(frozen=True)
class CompiledModel:
    """A compiled FMU: its C model (type and header), the C files it is built from, its sub-step."""

    name: str
    description: str
    model_type: str
    header: str
    sources: tuple[str, ...]
    substep: str
    magic: str


_COMMON = ("fmi2_slave.c", "dc_bus.c")
COMPILED: dict[str, CompiledModel] = {
    "ServoPlant": CompiledModel(
        "ServoPlant",
        "Servo axis: PM motor, belt/gear/screw/rack, friction, brake motor, DC bus or an external "
        "DC link, cascaded drive (SI)",
        "Drivetrain",
        "drivetrain.h",
        (
            *_COMMON,
            "brake_motor.c",
            "cascade_drive.c",
            "drivetrain.c",
            "friction.c",
            "inverter.c",
            "servo_plant.c",
            "transmission.c",
            "winding.c",
        ),
        "drive.substep",
        "SRVPLNT3",
    ),
    "DcBus": CompiledModel(
        "DcBus",
        "A machine's shared DC bus: diode rectifier or regenerative supply, capacitor, PWM brake "
        "chopper, 8 inverter ports (SI)",
        "DcBusSystem",
        "dc_bus_system.h",
        (*_COMMON, "dc_bus_system.c"),
        "dc_bus.substep",
        "SRVDCBS1",
    ),
}
"""The compiled FMUs, by model name."""

CFLAGS = ("-std=c99", "-O2", "-fPIC", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror")
_BINARY_FOLDERS = {
    "Linux": ("linux64", ".so"),
    "Darwin": ("darwin64", ".dylib"),
    "Windows": ("win64", ".dll"),
}


def compiler() -> str:
    """The C compiler: ``$CC``, else ``cc``; a :class:`BuildError` saying what to install when absent."""
    name = os.environ.get("CC") or "cc"
    found = shutil.which(name)
    if found is None:
        raise BuildError(
            f"no C compiler {name!r} to build the compiled FMUs (ServoPlant, DcBus): install one "
            "(Debian/Ubuntu: apt-get install gcc) or set CC"
        )
    return found


def _prefix(causality: str) -> str:
    return {"parameter": "P_", "input": "U_", "output": "Y_"}[causality]


def _identifier(name: str, causality: str) -> str:
    return _prefix(causality) + name.upper().replace(".", "_")


def _c_number(value: float) -> str:
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(float(value))


def _lower_bound(var: Variable) -> str:
    """The C check's rule for a Real's least value: > 0 or >= 0 where its minimum is 0, else its
    ``minimum`` (``BOUND_ANY``: none, or the one in the table, inclusive as the C check has it)."""
    assert not var.exclusive_minimum or var.minimum == 0.0, f"{var.name}: an exclusive minimum must be 0"
    if var.minimum == 0.0:
        return "BOUND_POSITIVE" if var.exclusive_minimum else "BOUND_NON_NEGATIVE"
    return "BOUND_ANY"


def variables_header(model: CompiledModel, kind: str | None, guid: str) -> str:
    """``variables.h`` of ``model`` (for the ``kind`` build): its variables in value-reference order."""
    variables = build_interface(model.name, kind)
    reals = [v for v in variables if v.kind == "Real"]
    integers = [v for v in variables if v.kind in ("Integer", "Enumeration")]
    enums, rows = [], []
    for k, var in enumerate(reals):
        unit = resolve(var.unit, kind) if var.unit else "1"
        enums.append(f"    {_identifier(var.name, var.causality)} = {k}, /* {var.name}, {unit} */")
        bound = _lower_bound(var)
        start = float(var.start) if var.start is not None else 0.0
        maximum = var.maximum if var.maximum is not None else math.inf
        minimum = var.minimum if var.minimum is not None and bound == "BOUND_ANY" else -math.inf
        role = f"ROLE_{var.causality.upper()}"
        limits = f"{_c_number(maximum)}, {_c_number(minimum)}"
        suffix = "" if unit == "1" else f" {unit}"
        rows.append(f'    {{"{var.name}", {_c_number(start)}, {role}, {bound}, {limits}, "{suffix}"}}')
    integer_enums = [f"    I_{v.name.upper().replace('.', '_')} = {k}," for k, v in enumerate(integers)]
    integer_rows = [_integer_row(v) for v in integers] or ['    {"", 0, 0, 0, ""}']
    kind_lines = (
        [f"#define MODEL_KIND {TRANSMISSION_KIND.value(kind)} /* {TRANSMISSION_KIND.legend()} */"]
        if kind is not None
        else []
    )
    substep = next(k for k, v in enumerate(reals) if v.name == model.substep)
    ports = sum(1 for v in reals if v.name.startswith("port") and v.causality == "input")
    return "\n".join(
        [
            f"/* variables.h: the {model.name} FMU's variables"
            + (f" for the {kind} build" if kind else "")
            + ", generated by servo-energy",
            " * from servo_energy.fmi.interfaces.INTERFACES: do not edit. */",
            "#ifndef SERVO_VARIABLES_H",
            "#define SERVO_VARIABLES_H",
            "",
            "#include <math.h>",
            "",
            f'#define MODEL_NAME "{model.name}"',
            f'#define MODEL_GUID "{guid}"',
            f'#define MODEL_HEADER "{model.header}"',
            f"#define MODEL_TYPE {model.model_type}",
            f'#define STATE_MAGIC "{model.magic}"',
            *kind_lines,
            f"#define MAX_SUBSTEPS {float(MAX_SUBSTEPS)!r} /* sub-steps per communication step */",
            f'#define SUBSTEP_PARAMETER "{model.substep}"',
            f"#define SUBSTEP_REFERENCE {substep}",
            f"#define N_PORTS {ports}",
            "",
            "enum {",
            *enums,
            f"    N_REALS = {len(reals)}",
            "};",
            "",
            "enum {",
            *integer_enums,
            f"    N_INTEGERS = {len(integers)}",
            "};",
            "#define INTEGER_SLOTS (N_INTEGERS > 0 ? N_INTEGERS : 1)",
            "",
            "/* name, start, role, lower bound, maximum, minimum, unit (for checks and messages) */",
            "#define REAL_VARIABLE_TABLE { \\",
            " \\\n".join(f"{row}," for row in rows) + " \\",
            "}",
            "",
            "/* name, start, minimum, maximum, the allowed values in words */",
            "#define INTEGER_VARIABLE_TABLE { \\",
            " \\\n".join(f"{row}," for row in integer_rows) + " \\",
            "}",
            "",
            "#endif",
            "",
        ]
    )


def _integer_row(var: Variable) -> str:
    """``{name, start, min, max, "allowed"}`` of an Integer (an enumeration's items in words)."""
    enumeration = var.enumeration
    # the compiled models' Integers are all choices (:func:`.interfaces.choice`): a start, two items or more
    assert enumeration is not None and var.start is not None, var.name
    items = [f"{k} ({name})" for k, name in enumerate(enumeration.items, start=1)]
    allowed = ", ".join(items[:-1]) + f" or {items[-1]}"
    return f'    {{"{var.name}", {int(var.start)}, 1, {len(enumeration.items)}, "{allowed}"}}'


def build_compiled(
    target: Path, model: CompiledModel, kind: str | None, source: Path, info: BuildInfo
) -> Path:
    """Compile ``model`` (for the ``kind`` build) from ``source`` (``fmu_src/servo_plant``) into
    ``target``."""
    system = platform.system()
    if system not in _BINARY_FOLDERS:
        raise BuildError(f"cannot build the {model.name} FMU on {system}: Linux, macOS or Windows")
    folder, suffix = _BINARY_FOLDERS[system]
    headers = sorted(p for p in source.iterdir() if p.suffix == ".h")
    files = [*headers, *(source / name for name in model.sources)]
    variables = build_interface(model.name, kind)
    description = complete(
        skeleton(model.name, model.description, variables), variables, kind, info, model.sources
    )
    guid = ElementTree.fromstring(description).get("guid", "")
    with tempfile.TemporaryDirectory(prefix="servo_energy_compiled_") as scratch:
        root = Path(scratch)
        sources = root / "sources"
        sources.mkdir()
        for path in files:
            shutil.copyfile(path, sources / path.name)
        (sources / "variables.h").write_text(variables_header(model, kind, guid))
        binary = root / "binaries" / folder / f"{model.name}{suffix}"
        binary.parent.mkdir(parents=True)
        command = [
            compiler(),
            *CFLAGS,
            "-shared",
            "-o",
            str(binary),
            *(str(sources / c) for c in model.sources),
            "-lm",
        ]
        built = subprocess.run(command, capture_output=True, text=True, check=False)
        if built.returncode != 0:
            raise BuildError(f"compiling the {model.name} FMU failed: {built.stderr.strip()}")
        (root / "modelDescription.xml").write_bytes(description)
        entries = {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}
    return write_zip(target, entries)
