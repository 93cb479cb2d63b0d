"""A co-simulated machine cycle's Rerun stream, in process: a made-up run saved and read back,
each axis's and the bus's series on its entity with its name, colour and times, and the plan's
facts as two paragraphs.  ``tests/test_machine_cosim.py`` records a real run through the CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from conftest import ROOT
from recordings import NANOSECOND, packed, recorded
from servo_energy.bus_cycle import bus_cycle
from servo_energy.cosim import Trace
from servo_energy.machine_cosim import MachineRun
from servo_energy.machine_cycle import load_machine_cycle
from servo_energy.machine_rerun import AXIS_SIGNALS, BUS_SIGNALS, log_machine_run, machine_blueprint
from servo_energy.rerun_log import finish


class Ramps(dict[str, np.ndarray]):
    """Signals made up on first read: the k-th name asked for is ``k t`` (its own ramp)."""

    def __init__(self, time: np.ndarray) -> None:
        super().__init__()
        self.time = time

    def __missing__(self, name: str) -> np.ndarray:
        self[name] = (len(self) + 1) * self.time
        return self[name]


def test_a_machine_run_is_saved_axis_by_axis_with_its_facts(tmp_path: Path) -> None:
    cycle = load_machine_cycle(ROOT / "scenarios" / "gantry_pick_place.toml")
    time = np.arange(40) * 1e-3
    run = MachineRun(cycle, cycle.programmed, Trace(time, Ramps(time)), bus_cycle(cycle, cycle.programmed))
    record = run.record()
    path = tmp_path / "machine.rrd"
    recording = rr.RecordingStream("servo_energy")
    recording.save(path)
    log_machine_run(recording, "programmed", run)
    finish(recording, "save")
    series, static = recorded(path)

    (facts,) = static["/programmed/info"]["TextDocument:text"]
    assert facts.split("\n\n") == [
        f"{cycle.name} on {cycle.machine.name}, programmed, {cycle.cycles} cycles of {cycle.period:g} s",
        f"grid {record['cosim_grid_J']:.2f} J per cycle co-simulated, {record['closed_form_grid_J']:.2f} J "
        f"closed form ({record['grid_deviation_percent']:+.3f} %); chopper {record['cosim_chopper_J']:.2f} J "
        f"({record['chopper_deviation_percent']:+.3f} %)",
    ]
    expected = {
        f"/programmed/{axis.name}/{entity}": (f"{axis.name}_{signal}", colour)
        for axis in cycle.machine.axes
        for entity, signal, colour in AXIS_SIGNALS
    }
    expected |= {
        f"/programmed/bus/{entity}": (f"bus.{signal}", colour) for entity, signal, colour in BUS_SIGNALS
    }
    assert set(series) == set(expected)
    for entity, (signal, colour) in expected.items():
        values, times = series[entity]
        np.testing.assert_array_equal(values, run.trace[signal])
        np.testing.assert_allclose(times["sim_time"], time, rtol=0, atol=NANOSECOND)
        assert static[entity] == {
            "SeriesLines:colors": [packed(colour)],
            "SeriesLines:names": [entity.rsplit("/", 1)[-1]],
        }


def test_the_machine_blueprint_comes_from_the_blueprint_file(tmp_path: Path) -> None:
    assert isinstance(machine_blueprint(None, ["programmed", "scheduled"], ["x", "y", "z"]), rrb.Blueprint)
    mine = tmp_path / "mine.py"
    mine.write_text("def machine_blueprint(plans, axes):\n    return ('mine', plans, axes)\n")
    assert machine_blueprint(mine, ("scheduled",), ("x",)) == ("mine", ["scheduled"], ["x"])
