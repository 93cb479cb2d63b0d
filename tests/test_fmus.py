"""The built FMUs in fmpy: validation, units, instances, reset, state, errors, numpy-only host."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import PLANTS
from servo_energy.cycle import CycleSettings, plan_cycle
from servo_energy.drive.parameters import record_values
from servo_energy.fmi.build import BUILDS
from servo_energy.fmi.interfaces import INTERFACES
from servo_energy.plant_record import load_plant

CARTESIAN = record_values(load_plant(PLANTS / "cartesian_axis.toml"))


class Loaded:
    """An FMU instance with name-based access."""

    def __init__(self, fmu: Path, name: str) -> None:
        self.description = read_model_description(str(fmu))
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.slave = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=extract(str(fmu)),
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.slave.freeLibrary = lambda: None  # pythonfmu's library must stay loaded (see cosim.py)
        self.slave.instantiate(loggingOn=True)

    def start(self, reals: dict[str, float], **others: object) -> None:
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.set(reals, **others)
        self.slave.exitInitializationMode()

    def set(self, reals: dict[str, float], **others: object) -> None:
        self.slave.setReal([self.refs[k] for k in reals], list(reals.values()))
        for name, value in others.items():
            if isinstance(value, str):
                self.slave.setString([self.refs[name]], [value])
            elif isinstance(value, bool):
                self.slave.setBoolean([self.refs[name]], [value])
            else:
                self.slave.setInteger([self.refs[name]], [value])

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.refs[n] for n in names])

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def all_fmus(folder: Path) -> list[Path]:
    return [job.path(folder) for job in BUILDS]


def test_every_fmu_validates_with_zero_problems(fmus: Path) -> None:
    for fmu in all_fmus(fmus):
        problems = validate_fmu(str(fmu))
        assert problems == [], (fmu, problems)


def test_every_physical_real_declares_a_defined_si_unit(fmus: Path) -> None:
    for job in BUILDS:
        with __import__("zipfile").ZipFile(job.path(fmus)) as archive:
            root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        defined = {u.get("name") for u in root.iter("Unit")}
        specs = {v.name: v for v in INTERFACES[job.model]}
        for variable in root.iter("ScalarVariable"):
            real = variable.find("Real")
            if real is None:
                continue
            assert real.get("unit") in defined, variable.get("name")
            assert variable.get("description"), variable.get("name")
            assert specs[variable.get("name")].unit is not None
        if job.kind == "belt":
            q = next(v for v in root.iter("ScalarVariable") if v.get("name") in ("q", "q_ref"))
            assert q.find("Real").get("unit") == "m"
        if job.kind == "gear":
            q = next(v for v in root.iter("ScalarVariable") if v.get("name") in ("q", "q_ref"))
            assert q.find("Real").get("unit") == "rad"


def test_planner_fmu_follows_the_library_cycle(fmus: Path) -> None:
    planner = Loaded(fmus / "belt" / "TrajectoryPlanner.fmu", "planner")
    planner.start(
        {"distance": 0.25, "dwell": 0.1, **CARTESIAN}, profile="cycloidal", timing="T", round_trips=2
    )
    cycle = plan_cycle(
        CycleSettings("cycloidal", 0.25, timing="T", dwell=0.1, round_trips=2),
        load_plant(PLANTS / "cartesian_axis.toml").axis(),
    )
    assert planner.get("planned_T")[0] == pytest.approx(float(cycle.move.duration), rel=1e-12)
    assert planner.get("energy_round_trip")[0] == pytest.approx(140.10305877307644, rel=1e-9)  # Table 2
    for n in range(1, 400):
        planner.slave.doStep(currentCommunicationPoint=(n - 1) * 0.01, communicationStepSize=0.01)
        expected = cycle.at_time(n * 0.01)
        assert planner.get("q_ref", "v_ref", "a_ref") == pytest.approx(expected[:3], abs=1e-12)
    planner.close()


def test_two_plant_instances_in_one_process_and_reset(fmus: Path) -> None:
    first = Loaded(fmus / "belt" / "ServoPlant.fmu", "first")
    second = Loaded(fmus / "belt" / "ServoPlant.fmu", "second")
    first.start(CARTESIAN)
    second.start({**CARTESIAN, "load.mass": 10.0})
    for plant in (first, second):
        plant.set({"q_ref": 0.001, "v_ref": 0.0, "a_ref": 0.0})
        for n in range(200):
            plant.slave.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
    q1, q2 = first.get("q")[0], second.get("q")[0]
    assert q1 == pytest.approx(0.001, abs=2e-5) and q2 == pytest.approx(0.001, abs=2e-5)
    assert first.get("energy_electrical")[0] != second.get("energy_electrical")[0]  # different masses
    # reset and initialise again: back to rest, the same run gives the same numbers
    first.slave.reset()
    first.start(CARTESIAN)
    assert first.get("q", "energy_electrical") == [0.0, 0.0]
    first.set({"q_ref": 0.001})
    for n in range(200):
        first.slave.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
    assert first.get("q")[0] == q1
    first.close()
    second.close()


def test_state_round_trip_includes_the_hidden_plant_state(fmus: Path) -> None:
    plant = Loaded(fmus / "belt" / "ServoPlant.fmu", "stateful")
    plant.start(CARTESIAN)
    plant.set({"q_ref": 0.002})
    for n in range(100):
        plant.slave.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
    saved = plant.slave.getFMUstate()
    names = ("q", "v", "motor_current", "dc_bus_voltage", "energy_electrical", "energy_joule")

    def run_on() -> list[float]:
        for n in range(100, 250):
            plant.slave.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
        return plant.get(*names)

    after = run_on()
    plant.slave.setFMUstate(saved)
    assert plant.get(*names) != after  # restored, outputs included
    assert run_on() == after  # the hidden state (integrators, current, bus) came back exactly
    plant.slave.freeFMUstate(saved)
    plant.close()


@pytest.mark.parametrize(
    ("fmu", "reals", "strings", "needle"),
    [
        ("belt/ServoPlant.fmu", {"motor.inertia": -1.0}, {}, "motor.inertia = -1.0"),
        ("belt/ServoPlant.fmu", {}, {"transmission.kind": "gear"}, "transmission.kind = 'gear'"),
        ("belt/TrajectoryPlanner.fmu", {"T": 1.0, "t1": 0.6}, {}, "t1 + t3 = 1.2"),
        ("belt/TrajectoryPlanner.fmu", {}, {"profile": "zigzag"}, "profile = 'zigzag'"),
    ],
)
def test_invalid_parameters_are_logged_and_refused(fmus, fmu, reals, strings, needle, capsys) -> None:  # type: ignore[no-untyped-def]
    loaded = Loaded(fmus / fmu, "bad")
    loaded.slave.setupExperiment(startTime=0.0)
    loaded.slave.enterInitializationMode()
    loaded.set({**CARTESIAN, **reals}, **strings)
    with pytest.raises(FMICallException) as error:
        loaded.slave.exitInitializationMode()
    # pythonfmu 0.7 returns fmi2Fatal for every Python exception; the message was logged as an error
    assert error.value.status == 4
    logged = capsys.readouterr().out
    assert "[ERROR]" in logged and needle in logged
    # the host keeps running: another instance works
    good = Loaded(fmus / "belt" / "ServoPlant.fmu", "good")
    good.start(CARTESIAN)
    good.close()


def test_planner_fmu_needs_numpy_only(fmus: Path) -> None:
    """In a process where scipy cannot be imported, the planner still optimises T (closed form)."""
    script = textwrap.dedent(f"""
        import sys
        class NoScipy:
            def find_spec(self, name, path=None, target=None):
                if name == "scipy" or name.startswith("scipy."):
                    raise ImportError("scipy is not installed on this host")
        sys.meta_path.insert(0, NoScipy())
        from fmpy import simulate_fmu
        start = {{"timing": "T", "profile": "trapezoidal", **{CARTESIAN!r}}}
        fmu = {str(fmus / "belt" / "TrajectoryPlanner.fmu")!r}
        result = simulate_fmu(fmu, stop_time=0.01, output_interval=0.001, start_values=start,
                              output=["planned_T"])
        import servo_energy
        print(result["planned_T"][-1], "scipy" in sys.modules, servo_energy.__file__)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    planned, scipy_loaded, origin = done.stdout.split()[-3:]
    assert float(planned) == pytest.approx(1.3713682224508494, rel=1e-9)  # Table 2's T*
    assert scipy_loaded == "False"
    assert "resources" in origin  # the copy of servo_energy inside the FMU
