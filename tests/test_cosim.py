"""Co-simulation through the real FMUs: the paper's sweeps and the shared DC bus (SSP: test_interop)."""

from __future__ import annotations

import atexit
import gc
import math
import os
import signal
import subprocess
import sys
import threading
import time
import types
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Fatal, fmi2Real, fmi2ValueReference
from pythonfmu import Fmi2Slave

import servo_energy.cosim as cosim
from conftest import ROOT
from servo_energy import interrupts
from servo_energy.cosim import Component, Master
from servo_energy.errors import FmuError
from servo_energy.fmi.build import fmu_paths
from servo_energy.scenario import load_scenario
from servo_energy.sweep import run_point, run_scenario, system

SCENARIOS = ROOT / "scenarios"
TABLE_2 = [
    "cartesian_trapezoidal_test_T",
    "cartesian_trapezoidal_test_t1",
    "cartesian_cycloidal_test_T",
    "cartesian_cycloidal_test_t1",
]


@pytest.mark.parametrize("name", TABLE_2)
def test_table_2_sweeps_match_the_closed_form(name: str, fmus: Path) -> None:
    """Every point within 1 % (one round trip per point, to keep the suite short), the same optimum."""
    scenario = load_scenario(SCENARIOS / f"{name}.toml").with_round_trips(1)
    result = run_scenario(scenario, fmus)
    for point in result.points:
        assert abs(point.deviation_percent) < 1.0, point.record()
        assert point.balance_residual <= 1e-6
        assert point.energy_consumed >= point.energy_cosim - 1e-9  # Eq. 11 never counts regeneration
    assert result.optimum()["same_point"]
    worst = max(abs(p.deviation_percent) for p in result.points)
    assert worst < 0.1  # measured: 0.03 % (docs/reproduction.md)


def test_ten_round_trips_cost_ten_times_one(fmus: Path) -> None:
    scenario = load_scenario(SCENARIOS / "cartesian_trapezoidal_test_T.toml")
    point = scenario.points()[7]  # T = 1.4 s, the optimum
    one = run_point(scenario.with_round_trips(1), point, fmus)
    ten = run_point(scenario, point, fmus)  # the shipped scenario: 10 round trips
    assert max(one.balance_residual, ten.balance_residual) <= 1e-6
    assert ten.energy_cosim == pytest.approx(one.energy_cosim, rel=1e-3)  # both per round trip


def test_bench_brake_energy_flows_through_the_shared_bus(fmus: Path) -> None:
    scenario = load_scenario(SCENARIOS / "bench_direct_test_T.toml").with_round_trips(1)
    fast, slow = (run_point(scenario, p, fmus) for p in (scenario.points()[0], scenario.points()[8]))
    resistance, torque_constant = 0.26 / np.sqrt(2), 1.46  # the brake motor is the bench's second BMD 170
    for point in (fast, slow):
        trace = point.trace
        assert point.balance_residual <= 1e-6
        # the brake motor turns T_l U of work per move into electricity, less its own winding loss
        brake_joule = resistance * (10.0 / torque_constant) ** 2 * 2 * point.point.duration
        assert point.energy_brake_generated == pytest.approx(2 * 10.0 * 100 * np.pi - brake_joule, rel=2e-3)
        # and the grid supplies only the difference
        assert point.energy_grid < point.energy_cosim - 0.8 * point.energy_brake_generated
        assert point.energy_grid > point.energy_cosim - point.energy_brake_generated  # losses are real
        # while moving, the bus carries the brake's power to the motor: grid power below motor power
        moving = trace["plant.v"] > 1.0
        assert np.all(trace["plant.grid_power"][moving] < trace["plant.motor_power"][moving])
        assert np.all(trace["plant.grid_power"] >= 0.0)  # the diode rectifier never feeds the grid
    # T = 2 s: decelerating the rotors while braking overfills the capacitor; the chopper opens
    assert fast.energy_chopper > 10.0
    # the PWM chopper holds the bus at its 600 V, never above
    assert np.max(fast.trace["plant.dc_bus_voltage"]) == pytest.approx(600.0, abs=1e-9)
    assert slow.energy_chopper == 0.0  # T = 8 s: the capacitor holds it
    assert np.max(slow.trace["plant.dc_bus_voltage"]) < 600.0


def test_forked_processes_cosimulate_side_by_side(fmus: Path) -> None:
    """Two children forked from this process (as a fork-based process pool makes them) run a point
    at once: each unzips the FMUs into a folder of its own (into a shared one, each overwrote a
    library the other had mapped: SIGBUS), gets this process's result bit for bit, and its exit
    removes its own folder, not the one it inherited."""
    scenario = load_scenario(SCENARIOS / "cartesian_trapezoidal_test_T.toml").with_round_trips(1)
    master, stop = system(scenario, scenario.points()[7], fmus)
    plant = master.components[1].fmu
    children = []
    for _ in range(2):
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns into pytest
            status = 1
            try:
                os.close(read)
                energy = master.run(stop)["plant.energy_electrical"][-1]
                folder = cosim._extracted(plant)
                atexit._run_exitfuncs()  # the handlers of a normal exit, its parent's among them
                os.write(write, f"{energy.hex()} {folder}".encode())
                status = 0
            finally:
                os._exit(status)
        os.close(write)
        children.append((pid, read))
    reports = []
    for pid, read in children:
        with os.fdopen(read) as pipe:
            reports.append(pipe.read().split(" ", 1))
        assert os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) == 0
    expected = master.run(stop)["plant.energy_electrical"][-1]
    ours = cosim._extracted(plant)
    assert ours.is_dir()  # the children's exits left this process's FMUs
    folders = {Path(folder) for _, folder in reports}
    assert len(folders) == 2 and ours not in folders and not any(f.exists() for f in folders)
    assert [float.fromhex(energy) for energy, _ in reports] == [expected, expected]


def test_a_refused_parameter_names_the_component_the_call_and_the_fmus_message(fmus: Path) -> None:
    """The compiled plant refuses ``dc_bus.external = 2`` with fmi2Error: the master's error says
    which component, which call and which status, with the message the FMU logged."""
    plant = fmu_paths(fmus, "belt")["ServoPlant"]
    master = Master([Component("plant", plant, {"dc_bus.external": 2.0})], [], record=[("plant", "q")])
    expected = r"^plant: fmi2SetReal returned fmi2Error: dc_bus\.external = 2: must be <= 1$"
    with pytest.raises(FmuError, match=expected):
        master.run(0.01)


def _live_slaves() -> list[str]:
    """The instance names of pythonfmu's slaves alive in this interpreter (an instance freed by
    fmi2FreeInstance is collected)."""
    gc.collect()
    return sorted(o.instance_name for o in gc.get_objects() if isinstance(o, Fmi2Slave))


def test_a_run_frees_every_instance_it_made(fmus: Path) -> None:
    """pythonfmu's slaves are objects of this interpreter: after each run none of the meter's is
    left alive (fmi2FreeInstance called for every instance that did not fail fatally). Each run
    of 11 steps records 12 samples at ``n h`` (an odd count of steps, as no other test runs)."""
    meter = fmu_paths(fmus, "belt")["EnergyMeter"]
    master = Master([Component("meter", meter)], [], record=[("meter", "grid_energy")])

    before = _live_slaves()
    for _ in range(2):
        trace = master.run(0.011)
        np.testing.assert_allclose(trace.time, np.arange(12) * 1e-3, rtol=0.0, atol=1e-15)
        assert len(trace["meter.grid_energy"]) == 12
        assert _live_slaves() == before


@pytest.mark.parametrize("step", [0.0, -1e-3, math.inf, math.nan])
def test_a_master_refuses_a_step_that_is_not_a_positive_number(step: float) -> None:
    with pytest.raises(ValueError, match=r"^step = .*: must be > 0 s$"):
        Master([], [], step=step)


@pytest.mark.parametrize(
    ("status", "name"), [(2, "fmi2Discard"), (3, "fmi2Error"), (4, "fmi2Fatal"), (5, "5")]
)
def test_a_failed_call_names_its_status(fmus: Path, status: int, name: str) -> None:
    """Discard, Error and Fatal by their FMI names (no FMU of ours returns Discard or Fatal to a
    master that steps it right); a status outside FMI 2.0 by its number."""
    instance = cosim._Instance(Component("meter", fmu_paths(fmus, "belt")["EnergyMeter"]))
    message = str(instance.failure("fmi2DoStep", status))
    assert message == f"meter: fmi2DoStep returned {name}: no message logged"


def _get_unknown_real(instance: cosim._Instance, through: str) -> None:
    """``fmi2GetReal`` of value reference 9999 (no variable has it): ``through`` fmpy's wrapper
    (in :meth:`reporting`, as the master sets up) or the raw call (as the master steps)."""
    if through == "wrapper":
        with instance.reporting():
            instance.slave.getReal([9999])
    else:
        vr, value = (fmi2ValueReference * 1)(9999), (fmi2Real * 1)()
        instance.call("fmi2GetReal")(vr, 1, value)


@pytest.mark.parametrize("through", ["wrapper", "raw"])
def test_only_a_fatal_call_marks_its_instance_as_never_to_be_called_again(fmus: Path, through: str) -> None:
    """An unknown value reference: pythonfmu's meter raises inside (fmi2Fatal, nothing logged) and
    is marked fatal (it is never freed); the compiled plant answers fmi2Error with its reason and
    is not (it is freed as usual)."""
    paths = fmu_paths(fmus, "belt")
    meter, plant = (cosim._Instance(Component(name, paths[name])) for name in ("EnergyMeter", "ServoPlant"))
    for instance in (meter, plant):
        instance.instantiate()
    with pytest.raises(FmuError, match=r"^EnergyMeter: fmi2GetReal returned fmi2Fatal: no message logged$"):
        _get_unknown_real(meter, through)
    expected = (
        r"^ServoPlant: fmi2GetReal returned fmi2Error: fmi2GetReal: value reference 9999 does not exist$"
    )
    with pytest.raises(FmuError, match=expected):
        _get_unknown_real(plant, through)
    assert (meter.fatal, plant.fatal) == (True, False)
    plant.slave.freeInstance()


def test_a_failed_call_reports_the_last_error_the_fmu_logged(fmus: Path) -> None:
    """The plant refuses a parameter, then a step in its error state: the step's error names the
    state, not the parameter refused before it."""
    plant = cosim._Instance(Component("plant", fmu_paths(fmus, "belt")["ServoPlant"]))
    plant.instantiate()
    vr, value = (fmi2ValueReference * 1)(plant.reference("dc_bus.external")), (fmi2Real * 1)(2.0)
    with pytest.raises(FmuError, match=r"dc_bus\.external = 2: must be <= 1$"):
        plant.call("fmi2SetReal")(vr, 1, value)
    with pytest.raises(
        FmuError, match=r"^plant: fmi2DoStep returned fmi2Error: fmi2DoStep: not allowed in state"
    ):
        plant.call("fmi2DoStep")(0.0, 1e-3, 1)
    assert len(plant.errors) == 2
    plant.slave.freeInstance()


def test_warnings_and_information_are_not_the_message_of_a_failed_call(fmus: Path) -> None:
    """The logger keeps what an FMU logs above fmi2Warning (status 1) and only that."""
    meter = cosim._Instance(Component("meter", fmu_paths(fmus, "belt")["EnergyMeter"]))
    meter._keep_error(0, "logAll", "information")
    meter._keep_error(1, "logStatusWarning", "a warning")
    assert str(meter.failure("fmi2DoStep", 3)) == "meter: fmi2DoStep returned fmi2Error: no message logged"
    meter._keep_error(3, "logStatusError", "an error")
    assert str(meter.failure("fmi2DoStep", 3)) == "meter: fmi2DoStep returned fmi2Error: an error"


def test_an_unknown_variable_is_named_with_its_component(fmus: Path) -> None:
    meter = cosim._Instance(Component("meter", fmu_paths(fmus, "belt")["EnergyMeter"]))
    with pytest.raises(KeyError, match=r"meter has no variable 'plant\.q'"):
        meter.reference("plant.q")


def test_a_process_removes_its_own_extraction_folder_and_no_other(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The exit call each process registers (and a forked child inherits) removes only the folder
    of the process that runs it, whichever side of it the other's id lies."""
    own = os.getpid()
    folders = {pid: tmp_path / str(pid) for pid in (own - 1, own, own + 1)}
    for pid, folder in folders.items():
        folder.mkdir()
        monkeypatch.setitem(cosim._WORKDIRS, pid, folder)
        cosim._remove_workdir(pid)
    assert [folder.exists() for folder in folders.values()] == [True, False, True]
    cosim._remove_workdir(own)  # a folder already gone (a cleaned /tmp): the exit stays quiet


def test_a_warning_is_not_a_failed_call(fmus: Path) -> None:
    """The master stops on a status above fmi2Warning (1) only. No FMU of ours warns, so a
    stand-in for the library's fmi2DoStep returns it."""
    meter = cosim._Instance(Component("meter", fmu_paths(fmus, "belt")["EnergyMeter"]))
    meter.slave.dll = types.SimpleNamespace(fmi2DoStep=lambda component, *args: 1)
    assert meter.call("fmi2DoStep")(0.0, 1e-3, 1) == 1
    assert meter.errors == [] and not meter.fatal


def test_a_run_from_a_later_start_takes_its_own_steps(fmus: Path) -> None:
    """From 2 s to 2.011 s: 11 steps of 1 ms, recorded at ``2 + n h`` (the count is of the span,
    not of the stop time)."""
    meter = fmu_paths(fmus, "belt")["EnergyMeter"]
    trace = Master([Component("meter", meter)], [], record=[("meter", "grid_energy")]).run(2.011, 2.0)
    np.testing.assert_allclose(trace.time, 2.0 + np.arange(12) * 1e-3, rtol=0.0, atol=1e-12)
    assert len(trace["meter.grid_energy"]) == 12


def test_ctrl_c_during_a_run_ends_it_between_two_steps(fmus: Path) -> None:
    """SIGINT while the master steps pythonfmu's meter (whose Python code runs in this
    interpreter): only noted inside a call, raised as KeyboardInterrupt between two steps (never
    inside the FMU, where it would be fmi2Fatal), every instance freed; the next run is not
    interrupted; outside a run the handler raises at once."""
    meter = fmu_paths(fmus, "belt")["EnergyMeter"]
    master = Master([Component("meter", meter)], [], record=[("meter", "grid_energy")])

    previous = signal.signal(signal.SIGINT, interrupts.handler)
    try:
        before = _live_slaves()
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
        began = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            master.run(1000.0)  # a million steps: far longer than the half second
        assert time.monotonic() - began < 30.0 and _live_slaves() == before
        assert len(master.run(0.005)["meter.grid_energy"]) == 6
        with pytest.raises(KeyboardInterrupt):
            interrupts.handler(signal.SIGINT, None)
    finally:
        signal.signal(signal.SIGINT, previous)


def test_a_signal_while_deferred_waits_for_the_master_and_is_raised_once() -> None:
    """Inside :func:`interrupts.deferred` the handler only notes a signal; the master's
    ``raise_pending`` raises it once; after the block the handler raises at once again."""
    with interrupts.deferred():
        interrupts.handler(signal.SIGTERM, None)
        interrupts.handler(signal.SIGINT, None)
        with pytest.raises(KeyboardInterrupt):
            interrupts.raise_pending()
        interrupts.raise_pending()  # noted once: nothing left to raise
    with pytest.raises(KeyboardInterrupt):
        interrupts.handler(signal.SIGINT, None)
    with pytest.raises(RuntimeError), interrupts.deferred():
        raise RuntimeError("a failed run")
    with pytest.raises(KeyboardInterrupt):  # the block ended by an error: no longer deferring
        interrupts.handler(signal.SIGINT, None)


def test_after_an_instance_fails_fatally_the_others_are_still_freed(
    fmus: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """FMI forbids any call into an instance after fmi2Fatal, so the master leaves that one alone
    and frees the rest. No FMU of ours fails fatally in a run, so a stand-in ends the first
    meter's initialization with fmi2Fatal; the second, a real one, must still be freed."""
    meter = fmu_paths(fmus, "belt")["EnergyMeter"]
    exit_initialization = cosim.FMU2ResidentSlave.exitInitializationMode

    def fatal_for_the_first(slave: cosim.FMU2ResidentSlave) -> int:
        if slave.instanceName == "first":
            raise FMICallException("fmi2ExitInitializationMode", fmi2Fatal)
        return int(exit_initialization(slave))

    monkeypatch.setattr(cosim.FMU2ResidentSlave, "exitInitializationMode", fatal_for_the_first)
    master = Master(
        [Component("first", meter), Component("second", meter)], [], record=[("second", "grid_energy")]
    )

    before = _live_slaves()
    with pytest.raises(FmuError, match=r"^first: fmi2ExitInitializationMode returned fmi2Fatal"):
        master.run(0.01)
    assert _live_slaves() == sorted([*before, "first"])  # the first is left alone, the second freed


def test_a_fresh_process_neither_defers_nor_holds_a_signal() -> None:
    """Before any run: nothing pending (the first run is not interrupted at its first step) and a
    signal raised at once (a fresh process, as the CLI starts)."""
    code = (
        "from servo_energy import interrupts\n"
        "interrupts.raise_pending()\n"
        "try:\n    interrupts.handler(2, None)\nexcept KeyboardInterrupt:\n    print('raised')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60.0
    )
    assert done.stdout == "raised\n"
