"""Hand-made mutants of the compiled C models (the ServoPlant's drivetrain, the DcBus), each run
against the tests that cover them.

Run:  python benchmarks/c_mutants.py [--only NAME ...]

No mutation tool from PyPI mutates C here, so each mutant is one meaningful change a person could
make by mistake (a dropped term, a swapped branch, a wrong sign, a lost bound).  The repository
is cloned to a scratch folder (its committed state), the mutant applied to its ``fmu_src/``, and
the tests run there with ``PYTHONPATH`` on the clone, so the session's FMUs are built from the
mutated sources: killed when a test fails, survived when all pass.  Not in CI (one test run of
about a minute per mutant).  Prints one line per mutant, the score and the time taken, for
docs/testing.md.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = (
    "tests/test_servo_plant.py",
    "tests/test_machine_cosim.py",
    "-k",
    "not run_command and not random_machine and not glibc",
)


@dataclass(frozen=True)
class Mutant:
    """One change to one C file: ``old`` (which must occur once) becomes ``new``."""

    name: str
    file: str
    old: str
    new: str


MUTANTS = (
    Mutant("joule dropped", "drivetrain.c", "joule += h * winding_joule_power(w, im);", "joule += 0.0 * im;"),
    Mutant(
        "dc link without the inverter's loss",
        "drivetrain.c",
        "dc_link += h * load;",
        "dc_link += h * motor_ac;",
    ),
    Mutant(
        "external voltage not taken",
        "drivetrain.c",
        "if (dt->external) s->bus.voltage = dc_link_voltage; /* held over the step */",
        "(void)dc_link_voltage;",
    ),
    Mutant(
        "transmission loss sign",
        "drivetrain.c",
        "transmission_loss += h * ((next.factor - 1.0) * tau_load * wm);",
        "transmission_loss += h * ((1.0 - next.factor) * tau_load * wm);",
    ),
    Mutant(
        "gravity fixed point not iterated",
        "drivetrain.c",
        "if (fabs(updated - tau_g) <= gravity_tolerance || iteration == GRAVITY_ITERATIONS - 1) break;",
        "break;",
    ),
    Mutant(
        "rectifier conducts both ways", "dc_bus.c", "return current > 0.0 ? current : 0.0;", "return current;"
    ),
    Mutant(
        "chopper resistor unbounded",
        "dc_bus.c",
        "if (g_chop > 1.0 / bus->chopper_resistance) {",
        "if (g_chop > 1e300) {",
    ),
    Mutant(
        "grid power at the bus voltage",
        "dc_bus.c",
        "step.grid_power = bus->supply_voltage * dc_bus_rectifier_current(bus, vm);",
        "step.grid_power = vm * dc_bus_rectifier_current(bus, vm);",
    ),
    Mutant(
        "regenerative supply without its efficiency on return",
        "dc_bus_system.c",
        "drawn = load > 0.0 ? load / eta : load * eta;",
        "drawn = load / eta;",
    ),
    Mutant(
        "last port ignored",
        "dc_bus_system.c",
        "for (j = 0; j < ports; j++) load += p[j];",
        "for (j = 0; j < ports - 1; j++) load += p[j];",
    ),
    Mutant(
        "stored energy from zero, not the supply level",
        "dc_bus_system.c",
        "reals[Y_ENERGY_STORED] = capacitor - dc_bus_capacitor_energy(&system->bus, "
        "system->bus.supply_voltage);",
        "reals[Y_ENERGY_STORED] = capacitor;",
    ),
    Mutant(
        "lossy branch swapped",
        "transmission.c",
        "return load_torque * speed >= 0.0 ? 1.0 / t->efficiency : t->efficiency;",
        "return load_torque * speed >= 0.0 ? t->efficiency : 1.0 / t->efficiency;",
    ),
    Mutant(
        "unbalance's sinc dropped",
        "transmission.c",
        "sinc = half != 0.0 ? sin(half) / half : 1.0;",
        "sinc = 1.0;",
    ),
    Mutant(
        "inverter efficiency both ways the same",
        "inverter.c",
        "return ac_power >= 0.0 ? ac_power / inverter->efficiency : ac_power * inverter->efficiency;",
        "return ac_power / inverter->efficiency;",
    ),
    Mutant(
        "brake Joule linear in current",
        "brake_motor.c",
        "return brake->resistance * current * current;",
        "return brake->resistance * current;",
    ),
    Mutant(
        "magnetic energy without its half",
        "winding.c",
        "return 0.5 * winding->inductance * (current * current);",
        "return winding->inductance * (current * current);",
    ),
    Mutant(
        "sticking: breakaway compared with <",
        "friction.c",
        "if (fabs(step.torque) <= breakaway) return step;",
        "if (fabs(step.torque) < 0.5 * breakaway) return step;",
    ),
    Mutant(
        "brake share zero under 1 N m of constant torque",
        "friction.c",
        "return total > 0.0 ? friction->brake / total : 0.0;",
        "return total > 1.0 ? friction->brake / total : 0.0;",
    ),
    Mutant(
        "speed limit one-sided",
        "cascade_drive.c",
        "if (!(w > -drive->max_speed)) w = -drive->max_speed;",
        "",
    ),
    Mutant(
        "the unbalance's angle not read",
        "drivetrain.c",
        "dt->transmission.unbalance_angle = p[P_LOAD_UNBALANCE_ANGLE];",
        "dt->transmission.unbalance_angle = 0.0;",
    ),
    Mutant(
        "the current limit parameter ignored",
        "drivetrain.c",
        "current_limit = p[P_DRIVE_CURRENT_LIMIT];",
        "current_limit = 0.0;",
    ),
    Mutant(
        "the brake motor's torque constant taken as the motor's",
        "drivetrain.c",
        "p[P_BRAKE_TORQUE_CONSTANT] != 0.0 ? p[P_BRAKE_TORQUE_CONSTANT] : dt->winding.torque_constant;",
        "dt->winding.torque_constant;",
    ),
    Mutant(
        "the brake motor's resistance taken as the motor's",
        "drivetrain.c",
        "dt->brake_motor.resistance = p[P_BRAKE_RESISTANCE] != 0.0 ? p[P_BRAKE_RESISTANCE] : resistance;",
        "dt->brake_motor.resistance = resistance;",
    ),
    Mutant(
        "a zero parameter accepted where it must be > 0",
        "fmi2_slave.c",
        'if (v->bound == BOUND_POSITIVE && !(value > 0.0)) return snprintf(reason, size, "must be > 0"), 1;',
        'if (v->bound == BOUND_POSITIVE && !(value >= 0.0)) return snprintf(reason, size, "must be > 0"), 1;',
    ),
    Mutant(
        "an integer's range not checked",
        "fmi2_slave.c",
        "if (value[k] < v->minimum || value[k] > v->maximum)",
        "if (value[k] < v->minimum)",
    ),
    Mutant(
        "outputs not calculated in initialization mode",
        "fmi2_slave.c",
        "if (instance->data.mode == MODE_INITIALIZATION) {",
        "if (0) {",
    ),
    Mutant(
        "a refusal writes the variable's start, not the value refused",
        "fmi2_slave.c",
        '"%s = %.16g%s: %s", REALS[k].name, value, REALS[k].unit_suffix, reason);',
        '"%s = %.16g%s: %s", REALS[k].name, REALS[k].start, REALS[k].unit_suffix, reason);',
    ),
    Mutant(
        "the chopper threshold allowed at the supply voltage",
        "drivetrain.c",
        "if (!(p[P_DC_BUS_SUPPLY_VOLTAGE] < p[P_DC_BUS_CHOPPER_ON]))",
        "if (!(p[P_DC_BUS_SUPPLY_VOLTAGE] <= p[P_DC_BUS_CHOPPER_ON]))",
    ),
    Mutant(
        "a negative incline accepted on a gear",
        "drivetrain.c",
        "if (!linear && p[P_LOAD_INCLINE] != 0.0)",
        "if (!linear && p[P_LOAD_INCLINE] > 0.0)",
    ),
)


def outcome(work: Path, mutant: Mutant) -> str:
    """``killed`` or ``survived``: ``mutant`` applied to the clone ``work``, the tests run, reverted."""
    path = work / "fmu_src" / "servo_plant" / mutant.file
    original = path.read_text()
    if original.count(mutant.old) != 1:
        raise SystemExit(f"c_mutants.py: {mutant.name}: the text to change is not in {mutant.file} once")
    path.write_text(original.replace(mutant.old, mutant.new))
    try:
        done = subprocess.run(
            [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *TESTS],
            cwd=work,
            env={"PATH": "/usr/bin:/bin", "CI": "true", "PYTHONPATH": str(work / "src"), "HOME": str(work)},
            capture_output=True,
            text=True,
            check=False,
        )
    finally:
        path.write_text(original)
    return "survived" if done.returncode == 0 else "killed"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", help="run the mutants with these names only")
    args = parser.parse_args()
    chosen = [m for m in MUTANTS if not args.only or m.name in args.only]
    began = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="servo_energy_c_mutants_") as scratch:
        work = Path(scratch) / "repo"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(work)], check=True)
        results = [(m, outcome(work, m)) for m in chosen]
        for mutant, result in results:
            print(f"{result:<9} {mutant.file:<16} {mutant.name}", flush=True)
    killed = sum(1 for _, r in results if r == "killed")
    score = 100.0 * killed / len(results)
    elapsed = time.monotonic() - began
    print(f"C models: {killed} killed of {len(results)} hand-made mutants ({score:.1f} %), {elapsed:.0f} s")


if __name__ == "__main__":
    main()
