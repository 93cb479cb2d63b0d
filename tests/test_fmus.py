"""The built FMUs in fmpy: validation, units and enumerations of all five; the pythonfmu planner and meter.

The compiled ServoPlant has its own tests (test_servo_plant.py)."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from conftest import PLANTS
from fmu_host import Loaded
from servo_energy.cycle import CycleSettings, plan_cycle
from servo_energy.drive.parameters import record_values
from servo_energy.fmi.build import BUILDS
from servo_energy.fmi.enumerations import MOTION_LAW, TIMING, TRANSMISSION_KIND
from servo_energy.fmi.interfaces import INTERFACES, METER_CHANNELS
from servo_energy.plant_record import load_plant

CARTESIAN = record_values(load_plant(PLANTS / "cartesian_axis.toml"))
FMI_DISCARD = 2


def all_fmus(folder: Path) -> list[Path]:
    return [job.path(folder) for job in BUILDS]


def test_every_fmu_validates_with_zero_problems(fmus: Path) -> None:
    for fmu in all_fmus(fmus):
        problems = validate_fmu(str(fmu))
        assert problems == [], (fmu, problems)


def test_every_physical_real_declares_a_defined_si_unit(fmus: Path) -> None:
    for job in BUILDS:
        with zipfile.ZipFile(job.path(fmus)) as archive:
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
        {
            "distance": 0.25,
            "dwell": 0.1,
            **CARTESIAN,
            "profile": MOTION_LAW.value("cycloidal"),
            "timing": TIMING.value("T"),
            "round_trips": 2,
        }
    )
    cycle = plan_cycle(
        CycleSettings("cycloidal", 0.25, timing="T", dwell=0.1, round_trips=2),
        load_plant(PLANTS / "cartesian_axis.toml").axis(),
    )
    assert planner.get("planned_T")[0] == pytest.approx(float(cycle.move.duration), rel=1e-12)
    assert planner.get("energy_round_trip")[0] == pytest.approx(140.10305877307644, rel=1e-9)  # Table 2
    for n in range(1, 400):
        planner.step((n - 1) * 0.01, 0.01)
        expected = cycle.at_time(n * 0.01)
        assert planner.get("q_ref", "v_ref", "a_ref") == pytest.approx(expected[:3], abs=1e-12)
    planner.close()


def test_no_fmu_has_a_string_and_choices_are_enumerations(fmus: Path) -> None:
    for job in BUILDS:
        with zipfile.ZipFile(job.path(fmus)) as archive:
            root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        assert root.find(".//ScalarVariable/String") is None, job
        types = {t.get("name"): t for t in root.iter("SimpleType")}
        for variable in root.iter("ScalarVariable"):
            spec = next(v for v in INTERFACES[job.model] if v.name == variable.get("name"))
            if spec.enumeration is not None:  # an Integer of a declared type that names the items
                element = variable.find("Integer")
                assert element is not None
                declared = types[element.get("declaredType")]
                assert declared.find("Integer").get("max") == str(len(spec.enumeration.items))
                assert all(item in declared.get("description") for item in spec.enumeration.items)
        assert root.get("version") and root.get("license") == "MIT"
        assert root.get("generationTool", "").startswith("servo-energy ")
        outputs = root.find("ModelStructure/Outputs")
        assert outputs is not None and all(u.get("dependencies") == "" for u in outputs)


def test_meter_integrates_each_channel_per_eq_11(fmus: Path) -> None:
    """Known power signals: the energies in closed form (rectangles of the step means)."""
    meter = Loaded(fmus / "EnergyMeter.fmu", "meter")
    meter.start({})
    h = 0.01
    signals = {
        "motor": lambda t: 100.0 * math.sin(2.0 * math.pi * t),
        "grid": lambda t: 50.0,
        "brake": lambda t: -20.0,
    }
    expected = {c: [0.0, 0.0, 0.0] for c in METER_CHANNELS}
    for n in range(100):
        powers = {c: f((n + 0.5) * h) for c, f in signals.items()}
        meter.set({f"{c}_power": p for c, p in powers.items()})
        meter.step(n * h, h)
        for c, p in powers.items():
            expected[c][0] += p * h
            expected[c][1] += max(p, 0.0) * h
            expected[c][2] += max(-p, 0.0) * h
    for c in METER_CHANNELS:
        got = meter.get(f"{c}_energy", f"{c}_energy_consumed", f"{c}_energy_regenerated")
        assert got == pytest.approx(expected[c], rel=1e-12, abs=1e-12)
        assert got[0] == pytest.approx(got[1] - got[2], abs=1e-12)
    # one full sine period: net 0, consumed = regenerated = 100 W x 1 s / pi
    assert meter.get("motor_energy")[0] == pytest.approx(0.0, abs=1e-9)
    assert meter.get("motor_energy_consumed")[0] == pytest.approx(100.0 / math.pi, rel=2e-3)
    assert meter.get("grid_energy", "brake_energy_regenerated") == pytest.approx([50.0, 20.0])
    meter.close()


@pytest.mark.parametrize(
    ("fmu", "values", "needle"),
    [
        ("belt/TrajectoryPlanner.fmu", {"T": 1.0, "t1": 0.6}, "t1 + t3 = 1.2"),
        ("belt/TrajectoryPlanner.fmu", {"profile": 9}, "profile = 9: must be one of 1 (trapezoidal)"),
        (
            "belt/TrajectoryPlanner.fmu",
            {"transmission.kind": 2},
            "bad: fmi2ExitInitializationMode: transmission.kind = 'gear': "
            'this FMU declares units for "belt"',
        ),
        (
            "gear/TrajectoryPlanner.fmu",
            {"transmission.kind": 1},
            "bad: fmi2ExitInitializationMode: transmission.kind = 'belt': "
            'this FMU declares units for "gear"',
        ),
        # an exception not of ours: named by its type
        (
            "belt/TrajectoryPlanner.fmu",
            {"distance": 1e300},
            "bad: fmi2ExitInitializationMode: OverflowError: ",
        ),
        (  # an axis that would jump back by 0.1 m at every period
            "belt/AxisSchedule.fmu",
            {"moves": 2, "period": 3.0, "move1.distance": 0.3, "move2.start": 1.5, "move2.distance": -0.2},
            "move2.distance = -0.2: ends the period at 0.1, not 0: the moves' distances must sum to 0",
        ),
        ("belt/AxisSchedule.fmu", {"period": 0.0}, "period = 0.0: must be a finite number > 0 s"),  # no moves
    ],
)
def test_planner_refusals_are_logged_as_errors_and_steps_discarded(fmus, fmu, values, needle) -> None:  # type: ignore[no-untyped-def]
    planner = Loaded(fmus / fmu, "bad")
    planner.start({**CARTESIAN, **values})  # pythonfmu cannot return fmi2Error here: it logs and goes on
    with pytest.raises(FMICallException) as discarded:
        planner.step(0.0, 1e-3)
    assert discarded.value.status == FMI_DISCARD
    errors = [(category, message) for status, category, message in planner.log if status == 3]
    assert errors and all(category == "logStatusError" for category, _ in errors)
    assert any(needle in message for _, message in errors), errors
    assert all(math.isfinite(x) for x in planner.get("q_ref", "v_ref", "a_ref"))
    planner.close()


@pytest.mark.parametrize(
    ("fmu", "inputs", "step", "needle"),
    [
        ("EnergyMeter.fmu", {"motor_power": math.nan}, 1e-3, "motor_power = nan: must be a finite number"),
        ("EnergyMeter.fmu", {}, 0.0, "communicationStepSize = 0.0: must be a finite number > 0 s"),
        ("EnergyMeter.fmu", {}, -1.0, "communicationStepSize = -1.0"),
        ("belt/TrajectoryPlanner.fmu", {}, math.inf, "communicationStepSize = inf"),
    ],
)
def test_bad_inputs_and_steps_are_discarded_with_a_logged_error(fmus, fmu, inputs, step, needle) -> None:  # type: ignore[no-untyped-def]
    loaded = Loaded(fmus / fmu, "bad")
    loaded.start(CARTESIAN if "Planner" in fmu else {})
    loaded.set(inputs)
    with pytest.raises(FMICallException) as discarded:
        loaded.step(0.0, step)
    assert discarded.value.status == FMI_DISCARD
    assert any(s == 3 and c == "logStatusError" and needle in m for s, c, m in loaded.log), loaded.log
    loaded.close()


@pytest.mark.parametrize("kind", ["belt", "gear"])
def test_a_planner_starts_as_its_build_and_at_rest_until_it_plans(fmus: Path, kind: str) -> None:
    """Each build's planners default to their own transmission kind (1 belt, 2 gear); read in
    initialization mode (FMI lets a master read outputs there), before the plan is made at its
    exit, every output is 0 and not finished."""
    for name in ("TrajectoryPlanner", "AxisSchedule"):
        planner = Loaded(fmus / kind / f"{name}.fmu", "planner")
        assert planner.slave.getInteger([planner.refs["transmission.kind"]]) == [
            TRANSMISSION_KIND.value(kind)
        ]
        planner.slave.setupExperiment(startTime=0.0)
        planner.slave.enterInitializationMode()
        outputs = [v for v in planner.description.modelVariables if v.causality == "output"]
        reals = [v.valueReference for v in outputs if v.type == "Real"]
        booleans = [v.valueReference for v in outputs if v.type == "Boolean"]
        assert planner.slave.getReal(reals) == [0.0] * len(reals) and len(reals) >= 3, name
        assert planner.slave.getBoolean(booleans) == [False], name
        planner.slave.exitInitializationMode()
        planner.close()


def test_the_meter_reads_no_energy_in_initialization_mode(fmus: Path) -> None:
    meter = Loaded(fmus / "EnergyMeter.fmu", "meter")
    meter.slave.setupExperiment(startTime=0.0)
    meter.slave.enterInitializationMode()
    energies = [v.valueReference for v in meter.description.modelVariables if v.causality == "output"]
    assert meter.slave.getReal(energies) == [0.0] * 15
    meter.slave.exitInitializationMode()
    meter.close()


def test_meter_state_round_trips(fmus: Path) -> None:
    meter = Loaded(fmus / "EnergyMeter.fmu", "meter")
    meter.start({})
    meter.set({"motor_power": 10.0, "grid_power": -3.0})
    for n in range(10):
        meter.step(n * 0.1, 0.1)
    saved = meter.slave.getFMUstate()
    names = [f"{c}_{q}" for c in METER_CHANNELS for q in ("energy", "energy_consumed", "energy_regenerated")]
    at_save = meter.get(*names)
    for n in range(10, 20):
        meter.step(n * 0.1, 0.1)
    after = meter.get(*names)
    meter.set({"motor_power": 99.0})
    meter.slave.setFMUstate(saved)
    # the variables come back at once (outputs and inputs), not only at the next step
    assert meter.get(*names) == at_save and meter.get("motor_power", "grid_power") == [10.0, -3.0]
    for n in range(10, 20):
        meter.step(n * 0.1, 0.1)
    assert meter.get(*names) == after
    meter.close()


def without(module: str) -> str:
    """Python source that makes ``module`` unimportable in the process that runs it."""
    return textwrap.dedent(f"""
        import sys
        class Without:
            def find_spec(self, name, path=None, target=None):
                if name == {module!r} or name.startswith({module + "."!r}):
                    raise ImportError("{module} is not installed on this host")
        sys.meta_path.insert(0, Without())
    """)


def test_planner_fmu_needs_numpy_only(fmus: Path) -> None:
    """In a process where scipy cannot be imported, the planner still optimises T (closed form)."""
    script = without("scipy") + textwrap.dedent(f"""
        from fmpy import simulate_fmu
        start = {{"timing": 2, "profile": 1, **{CARTESIAN!r}}}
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


def test_meter_fmu_needs_python_only(fmus: Path, tmp_path: Path) -> None:
    """The meter's slave, loaded from the FMU's resources as pythonfmu loads it, with numpy unimportable."""
    resources = Path(extract(str(fmus / "EnergyMeter.fmu"), unzipdir=str(tmp_path))) / "resources"
    script = without("numpy") + textwrap.dedent(f"""
        sys.path.insert(0, {str(resources)!r})
        from servo_energy_meter import EnergyMeter
        meter = EnergyMeter(instance_name="meter", resources={str(resources)!r})
        meter.values["grid_power"] = 20.0
        for n in range(10):
            assert meter.do_step(n * 0.1, 0.1)
        import servo_energy
        print(meter.values["grid_energy"], "numpy" in sys.modules, servo_energy.__file__)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    energy, numpy_loaded, origin = done.stdout.split()[-3:]
    assert float(energy) == pytest.approx(20.0) and numpy_loaded == "False"
    assert str(resources) in origin  # the copy of servo_energy inside the FMU
