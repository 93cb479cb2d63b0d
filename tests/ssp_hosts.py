"""Run an SSP package in another master, in its own process; print the final values as JSON.

    python ssp_hosts.py libcosim SYSTEM.ssp [SYSTEM.ssp ...]
    python ssp_hosts.py fmpy SYSTEM.ssp

Each package is run as its master reads it (libcosim: ``from_ssp_file`` with no
step size; fmpy.ssp: the step given, the components' own ParameterBindings
collected, since fmpy applies only a parameter set it is handed).  One JSON
object per package: ``{"ok": bool, "error": str, "values": {"component.variable": float}}``.
A process per run: libcosim and fmpy unload the FMUs' libraries, which pythonfmu's
binary does not survive cleanly (docs/fmus.md).
"""

from __future__ import annotations

import json
import sys
import zipfile
from xml.etree import ElementTree

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"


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
