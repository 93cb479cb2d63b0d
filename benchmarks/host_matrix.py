"""The host matrix of docs/fmus.md, measured: one scenario point in every master, the checker's exits.

Run:  python benchmarks/host_matrix.py [RUNS]          (RUNS checker runs per FMU, default 20)

1. The Cartesian cycloidal Test T scenario's first point (all 10 round trips) through our master,
   then its exported SSP unchanged in libcosim and fmpy.ssp (``tests/ssp_hosts.py``, a process
   each) and OMSimulator's CLI (``--stopTime`` from the SSD): the motor-terminal and grid energies.
2. Every FMU through the FMU Compliance Checker RUNS times: how often its verdict is clean
   (0 warnings, 0 errors, the simulation finished) and how often the process exits cleanly.
OMSimulator and the checker come from ``../shared/tools`` (skipped, said so, where absent).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from servo_energy.fmi.build import BUILDS, build_fmus
from servo_energy.scenario import load_scenario
from servo_energy.ssp import export_ssp, identifier
from servo_energy.sweep import run_point

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from ssp_hosts import TOOLS, clean_verdict, omsimulator_values, run_checker, run_omsimulator, tool  # noqa: E402

SCENARIO = ROOT / "scenarios" / "cartesian_cycloidal_test_T.toml"
ENERGIES = ("meter.motor_energy", "meter.grid_energy")


def in_ssp_host(host: str, package: Path) -> dict[str, float]:
    done = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "ssp_hosts.py"), host, str(package)],
        capture_output=True,
        text=True,
        check=True,
    )
    result = json.loads(next(line for line in done.stdout.splitlines() if line.startswith("{")))
    assert result["ok"], result["error"]
    return {name: result["values"][name] for name in ENERGIES}


def unpacked(name: str, binary: str, into: Path) -> Path | None:
    found = tool(name, binary, into / name)
    if found is None:
        print(f"({TOOLS / name} is absent: {name} skipped)")
    return found


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    with tempfile.TemporaryDirectory() as folder:
        scratch = Path(folder)
        fmus = scratch / "fmus"
        build_fmus(fmus)
        scenario = load_scenario(SCENARIO)
        point = scenario.points()[0]
        package = export_ssp(scenario, point, fmus, scratch / "system.ssp")
        ours = run_point(scenario, point, fmus).trace
        rows = {"ours": {name: float(ours[name][-1]) for name in ENERGIES}}
        rows["libcosim (from_ssp_file, no step given)"] = in_ssp_host("libcosim", package)
        rows["fmpy.ssp"] = in_ssp_host("fmpy", package)
        omsimulator = unpacked("omsimulator", "bin/OMSimulator", scratch)
        if omsimulator is not None:
            run_omsimulator(omsimulator, package, scratch / "oms.csv")
            _, values = omsimulator_values(scratch / "oms.csv", identifier(SCENARIO.stem))
            rows["OMSimulator CLI"] = {name: values[name] for name in ENERGIES}
        print(
            f"| {scenario.name}, {point.label}, {scenario.round_trips} round trips | motor energy / J "
            "| grid energy / J | vs ours |"
        )
        print("|---|---|---|---|")
        reference = rows["ours"]["meter.motor_energy"]
        for host, values in rows.items():
            motor, grid = values["meter.motor_energy"], values["meter.grid_energy"]
            print(f"| {host} | {motor:.5f} | {grid:.5f} | {motor / reference - 1:+.1e} |")
        fmucheck = unpacked("fmucheck", "bin/fmuCheck.linux64", scratch)
        if fmucheck is not None:
            print(f"\n| FMU Compliance Checker, {runs} runs | clean verdict | clean exit |")
            print("|---|---|---|")
            for job in BUILDS:
                python = job.script is not None
                checks = [run_checker(fmucheck, job.path(fmus), scratch, python) for _ in range(runs)]
                verdicts = sum(clean_verdict(log) for log, _ in checks)
                exits = sum(status == 0 for _, status in checks)
                print(f"| {job.kind or 'any'}/{job.model} | {verdicts}/{runs} | {exits}/{runs} |")


if __name__ == "__main__":
    main()
