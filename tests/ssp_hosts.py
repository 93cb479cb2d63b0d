"""Our FMUs and SSPs in the other tools: libcosim, fmpy.ssp, OMSimulator's CLI, the FMU checker.

As a script, an SSP package in another master, in its own process; the final values as JSON:

    python ssp_hosts.py libcosim SYSTEM.ssp [SYSTEM.ssp ...]
    python ssp_hosts.py fmpy SYSTEM.ssp

Each package is run as its master reads it (libcosim: ``from_ssp_file`` with no
step size; fmpy.ssp: the step given, the components' own ParameterBindings
collected, since fmpy applies only a parameter set it is handed).  One JSON
object per package: ``{"ok": bool, "error": str, "values": {"component.variable": float}}``.
A process per run: libcosim and fmpy unload the FMUs' libraries, which pythonfmu's
binary does not survive cleanly (docs/fmus.md).

As a module (tests/test_interop.py, benchmarks/host_matrix.py): the shared tools unpacked, and
OMSimulator's CLI and the checker run and read the same way.
"""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
TOOLS = Path(__file__).resolve().parents[2] / "shared" / "tools"
LIBPYTHON = os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))
"""This Python's shared library: a non-Python host preloads it for the pythonfmu FMUs."""


def tool(name: str, binary: str, into: Path) -> Path | None:
    """The shared tool ``name`` unpacked into ``into``: its ``binary``, or None where it is absent."""
    archive = TOOLS / name / f"{name}-linux64.tar.xz"
    if not archive.is_file():
        return None
    with tarfile.open(archive) as packed:
        packed.extractall(into, filter="data")
    path = next(into.rglob(binary))
    path.chmod(0o755)
    return path


def run_omsimulator(omsimulator: Path, package: Path, result: Path) -> subprocess.CompletedProcess[str]:
    """OMSimulator's CLI on ``package``, its stop time the SSD's (the CLI's own default is 1 s)."""
    return subprocess.run(
        [str(omsimulator), str(package), f"--stopTime={stop_time(str(package))!r}", f"--resultFile={result}"],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=result.parent,
        env={**os.environ, "LD_PRELOAD": LIBPYTHON},
    )


def omsimulator_values(result: Path, ssd_name: str) -> tuple[float, dict[str, float]]:
    """(the last time, s; ``component.variable`` -> its last value) of OMSimulator's result file."""
    with result.open() as table:
        rows = list(csv.reader(table, skipinitialspace=True))
    prefix = f"{ssd_name}.servo_system."
    columns = zip(rows[0], rows[-1], strict=True)
    return float(rows[-1][0]), {h[len(prefix) :]: float(x) for h, x in columns if h.startswith(prefix)}


def run_checker(fmucheck: Path, fmu: Path, scratch: Path, python: bool) -> tuple[str, int]:
    """(the log, the exit status) of the FMU Compliance Checker: 2 s at 1 ms, log level 4."""
    log = scratch / "check.log"
    done = subprocess.run(
        [
            str(fmucheck),
            "-h",
            "1e-3",
            "-s",
            "2",
            "-l",
            "4",
            "-o",
            str(scratch / "out.csv"),
            "-e",
            str(log),
            str(fmu),
        ],
        capture_output=True,
        timeout=300,
        env={**os.environ, "LD_PRELOAD": LIBPYTHON} if python else {"PATH": "/usr/bin:/bin"},
    )
    return log.read_text(), done.returncode


def clean_verdict(log: str) -> bool:
    """The checker's verdict: the simulation finished, 0 warnings and errors from the FMU and from it."""
    return bool(
        "Simulation finished successfully at time 2" in log
        and re.search(r"FMU reported:\s*0 warning\(s\) and error\(s\)", log)
        and re.search(r"Checker reported:\s*0 Warning\(s\)\s*0 Error\(s\)", log)
    )


def stop_time(package: str) -> float:
    """The DefaultExperiment's stop time, s."""
    with zipfile.ZipFile(package) as archive:
        root = ElementTree.fromstring(archive.read("SystemStructure.ssd"))
    experiment = root.find(f"{SSD}DefaultExperiment")
    assert experiment is not None
    return float(experiment.get("stopTime", "nan"))


def run_libcosim(package: str) -> dict[str, float]:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    execution = CosimExecution.from_ssp_file(package)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    if not execution.simulate_until(target_time=int(round(stop_time(package) * 1e9))):
        raise RuntimeError("simulate_until returned False")
    values = {}
    for info in execution.slave_infos():
        reals = [v for v in execution.slave_variables(info.index) if v.type == CosimVariableType.REAL.value]
        numbers = observer.last_real_values(info.index, [v.reference for v in reals])
        name = info.name.decode()
        values.update({f"{name}.{v.name.decode()}": x for v, x in zip(reals, numbers, strict=True)})
    return values


def run_fmpy(package: str) -> dict[str, float]:
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import ParameterSet, read_ssd, read_ssv

    bindings = ParameterSet(name="bindings")
    bindings.parameters = []
    for component in read_ssd(package).system.elements:
        for binding in component.parameterBindings:
            for parameter in read_ssv(package, resource=binding.source).parameters:
                parameter.name = f"{component.name}.{parameter.name}"
                bindings.parameters.append(parameter)
    rows = simulate_ssp(package, stop_time=stop_time(package), step_size=1e-3, parameter_set=bindings)
    return {name: float(rows[name][-1]) for name in rows.dtype.names if name != "time"}


def main() -> None:
    host, packages = sys.argv[1], sys.argv[2:]
    run = {"libcosim": run_libcosim, "fmpy": run_fmpy}[host]
    for package in packages:
        try:
            print(json.dumps({"ok": True, "error": "", "values": run(package)}), flush=True)
        except Exception as error:  # the test reads what went wrong; the process must go on
            failure = {"ok": False, "error": f"{type(error).__name__}: {error}", "values": {}}
            print(json.dumps(failure), flush=True)


if __name__ == "__main__":
    main()
