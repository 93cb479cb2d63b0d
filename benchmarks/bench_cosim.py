"""Real-time factor of the three-FMU co-simulation, and the FMI overhead, side by side.

Run:  python benchmarks/bench_cosim.py

The same system twice, at the rigs' 1 ms step, one round trip of the Cartesian
axis at its optimum (T = 1.4 s, t1 = t3 = T/3, 0.2 s dwells):
(a) TrajectoryPlanner -> ServoPlant -> EnergyMeter as FMUs, through servo_energy.cosim
    (fmpy's FMU2Slave), recording the connected outputs;
(b) the same library objects stepped directly in Python (CycleSampler, Drivetrain,
    EnergyMeter), no FMI.
Both must give the same energy.  Prints a markdown table for docs/performance.md.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from servo_energy.cosim import Component, Connection, Master
from servo_energy.cycle import CycleSampler, CycleSettings, plan_cycle
from servo_energy.drive.drivetrain import Drivetrain, DrivetrainParameters
from servo_energy.drive.parameters import record_values
from servo_energy.fmi.build import build_fmus, fmu_paths
from servo_energy.meter import EnergyMeter
from servo_energy.plant_record import load_plant

ROOT = Path(__file__).resolve().parents[1]
STEP = 1e-3
PLANT = load_plant(ROOT / "plants" / "cartesian_axis.toml")
VALUES = record_values(PLANT)
SETTINGS = CycleSettings("trapezoidal", 0.25, duration=1.4, t1=1.4 / 3, dwell=0.2, round_trips=1)
CYCLE = plan_cycle(SETTINGS, PLANT.axis())
STOP = CYCLE.duration


def with_fmi(fmus: Path) -> float:
    paths = fmu_paths(fmus, "belt")
    planner = {
        "profile": SETTINGS.profile,
        "distance": 0.25,
        "T": 1.4,
        "t1": 1.4 / 3,
        "dwell": 0.2,
        "round_trips": 1,
        **VALUES,
    }
    master = Master(
        [
            Component("planner", paths["TrajectoryPlanner"], planner),
            Component("plant", paths["ServoPlant"], VALUES),
            Component("meter", paths["EnergyMeter"], {}),
        ],
        [
            *(Connection("planner", r, "plant", r) for r in ("q_ref", "v_ref", "a_ref")),
            Connection("plant", "motor_power", "meter", "power_in"),
        ],
        record=[("meter", "energy")],
        step=STEP,
    )
    return float(master.run(STOP)["meter.energy"][-1])


def without_fmi() -> float:
    sampler, meter = CycleSampler(CYCLE), EnergyMeter()
    plant = Drivetrain(DrivetrainParameters("belt", VALUES))
    plant.start(*CYCLE.at_time(0.0)[:3])
    for n in range(round(STOP / STEP)):
        q, v, a, _ = sampler.sample((n + 1) * STEP, STEP)
        plant.step(STEP, q, v, a)
        meter.add(plant.state.motor_power, STEP)
    return meter.energy


def best_of(function, repeats: int = 3) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    best, value = float("inf"), 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - start)
    return value, best


def main() -> None:
    with tempfile.TemporaryDirectory() as scratch:
        fmus = Path(scratch)
        build_fmus(fmus)
        fmi_energy, fmi_seconds = best_of(lambda: with_fmi(fmus))
        py_energy, py_seconds = best_of(without_fmi)
    assert abs(fmi_energy - py_energy) <= 1e-9 * py_energy, (fmi_energy, py_energy)
    steps = round(STOP / STEP)
    print(f"| {STOP:.2f} s simulated at 1 ms ({steps} steps) | wall / s | real-time factor | us per step |")
    print("|---|---|---|---|")
    print(
        f"| three FMUs (fmpy FMU2Slave) | {fmi_seconds:.3f} | {STOP / fmi_seconds:.1f}x | "
        f"{1e6 * fmi_seconds / steps:.0f} |"
    )
    print(
        f"| same components in Python, no FMI | {py_seconds:.3f} | {STOP / py_seconds:.1f}x | "
        f"{1e6 * py_seconds / steps:.0f} |"
    )
    print(f"\nFMI overhead: {fmi_seconds / py_seconds:.2f}x; energy {fmi_energy:.6f} J in both.")


if __name__ == "__main__":
    main()
