"""Co-simulation speed: the compiled plant alone, the FMU chain and each FMU's share, side by side.

Run:  python benchmarks/bench_cosim.py

One round trip of the Cartesian axis at its optimum (T = 1.4 s, t1 = t3 = T/3, 0.2 s
dwells) at the rigs' 1 ms step, in one run:
(a) the compiled ServoPlant alone in a plain C host (``tests/c_host.c``: set the
    references, fmi2DoStep, get every Real), references read beforehand;
(b) the chain TrajectoryPlanner -> ServoPlant -> EnergyMeter in our master
    (``servo_energy.cosim``, fmpy's FMU2Slave), and the chain cut after the planner
    and after the plant, so that each FMU's cost per step is the difference;
(c) the Python drivetrain (the plant's executable specification) stepped directly.
All give the same energy.  Prints markdown tables for docs/performance.md.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from fmpy import extract, read_model_description

from servo_energy.cosim import Component, Connection, Master
from servo_energy.cycle import CycleSampler, CycleSettings, plan_cycle
from servo_energy.drive.drivetrain import Drivetrain, DrivetrainParameters
from servo_energy.drive.parameters import record_values
from servo_energy.fmi.build import build_fmus, fmu_paths
from servo_energy.fmi.enumerations import MOTION_LAW, TRANSMISSION_KIND
from servo_energy.fmi.interfaces import METER_CHANNELS
from servo_energy.plant_record import load_plant

ROOT = Path(__file__).resolve().parents[1]
STEP = 1e-3
PLANT = load_plant(ROOT / "plants" / "cartesian_axis.toml")
VALUES = record_values(PLANT)
SETTINGS = CycleSettings("trapezoidal", 0.25, duration=1.4, t1=1.4 / 3, dwell=0.2, round_trips=1)
CYCLE = plan_cycle(SETTINGS, PLANT.axis())
STOP = CYCLE.duration
STEPS = round(STOP / STEP)


def master(fmus: Path, stages: int) -> Master:
    """The chain's first ``stages`` FMUs (1: planner, 2: + plant, 3: + meter)."""
    paths = fmu_paths(fmus, "belt")
    kind = {"transmission.kind": TRANSMISSION_KIND.value("belt")}
    planner = {"profile": MOTION_LAW.value("trapezoidal"), "distance": 0.25, "T": 1.4, "t1": 1.4 / 3}
    components = [
        Component("planner", paths["TrajectoryPlanner"], {**planner, "dwell": 0.2, **kind, **VALUES}),
        Component("plant", paths["ServoPlant"], {**kind, **VALUES}),
        Component("meter", paths["EnergyMeter"], {}),
    ][:stages]
    connections = [
        *(Connection("planner", r, "plant", r) for r in ("q_ref", "v_ref", "a_ref")),
        *(Connection("plant", f"{c}_power", "meter", f"{c}_power") for c in METER_CHANNELS),
    ][: (0, 0, 3, 6)[stages]]
    record = [("planner", "q_ref"), ("plant", "energy_electrical"), ("meter", "motor_energy")][:stages]
    return Master(components, connections, record=record, step=STEP)


def specification() -> tuple[float, list[tuple[float, float, float]]]:
    """The Python drivetrain stepped directly: its energy, J, and the references it was fed."""
    sampler = CycleSampler(CYCLE)
    plant = Drivetrain(DrivetrainParameters("belt", VALUES))
    plant.start(*CYCLE.at_time(0.0)[:3])
    references = []
    for n in range(STEPS):
        q, v, a, _ = sampler.sample((n + 1) * STEP, STEP)
        plant.step(STEP, q, v, a)
        references.append((q, v, a))
    return plant.energy.electrical, references


def in_c_host(fmus: Path, references: list[tuple[float, float, float]], scratch: Path) -> float:
    """µs per step of the compiled plant alone in the tests' plain C host (best of 20 runs)."""
    host = scratch / "c_host"
    subprocess.run(
        ["cc", "-O2", "-std=c99", "-o", str(host), str(ROOT / "tests" / "c_host.c"), "-ldl"], check=True
    )
    fmu = fmu_paths(fmus, "belt")["ServoPlant"]
    description = read_model_description(str(fmu))
    reals = {v.name: v.valueReference for v in description.modelVariables if v.type == "Real"}
    binary = Path(extract(str(fmu))) / "binaries" / "linux64" / "ServoPlant.so"
    lines = [f"{reals[k]} {v!r}" for k, v in VALUES.items()] + ["run"]
    lines += [f"{q!r} {v!r} {a!r}" for q, v, a in references]
    inputs = [str(reals[n]) for n in ("q_ref", "v_ref", "a_ref")]
    done = subprocess.run(
        [str(host), str(binary), description.guid, repr(STEP), str(len(reals)), *inputs, "20"],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        check=True,
    )
    return float(done.stdout.split()[0])


def best_of(function: Callable[[], object], repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    energy, references = specification()
    with tempfile.TemporaryDirectory() as folder:
        scratch = Path(folder)
        fmus = scratch / "fmus"
        build_fmus(fmus)
        chain = master(fmus, 3).run(STOP)
        assert abs(chain["meter.motor_energy"][-1] - energy) <= 1e-9 * energy
        assert abs(chain["plant.energy_electrical"][-1] - energy) <= 1e-9 * energy
        c_host = in_c_host(fmus, references, scratch)
        seconds = [best_of(lambda k=k: master(fmus, k).run(STOP)) for k in (1, 2, 3)]
        python = best_of(specification)
    per_step = [1e6 * s / STEPS for s in seconds]
    print(f"| {STOP:.2f} s simulated at 1 ms ({STEPS} steps) | µs per step | real-time factor |")
    print("|---|---|---|")
    print(f"| ServoPlant alone, plain C host | {c_host:.2f} | {1e3 / c_host:.0f}× |")
    print(f"| chain in our master (planner → plant → meter) | {per_step[2]:.1f} | {1e3 / per_step[2]:.0f}× |")
    print(f"| — TrajectoryPlanner (pythonfmu) | {per_step[0]:.1f} | |")
    print(f"| — ServoPlant (compiled, through fmpy) | {per_step[1] - per_step[0]:.1f} | |")
    print(
        f"| — EnergyMeter (pythonfmu, {len(METER_CHANNELS)} channels) | {per_step[2] - per_step[1]:.1f} | |"
    )
    print(f"| Python drivetrain stepped directly (the specification) | {1e6 * python / STEPS:.1f} | |")
    print(f"\nEnergy {energy:.9f} J in all of them.")


if __name__ == "__main__":
    main()
