"""Every parameter our masters set is a variable of its FMU, within the range the FMU declares: a
strict host (one that checks ``min`` and ``max``) runs our systems unchanged."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmpy import read_model_description

from conftest import ROOT
from machine_cases import CYCLE
from servo_energy.cosim import Master
from servo_energy.laws import PROFILES
from servo_energy.machine_cosim import machine_system
from servo_energy.machine_cycle import load_machine_cycle
from servo_energy.scenario import load_scenario
from servo_energy.sweep import system


def assert_within_declared_ranges(master: Master) -> int:
    """Each component's parameters against its FMU's description; the count checked."""
    checked = 0
    for component in master.components:
        declared = {v.name: v for v in read_model_description(str(component.fmu)).modelVariables}
        for name, value in component.parameters.items():
            variable = declared[name]
            assert variable.causality == "parameter", (component.name, name)
            low = float(variable.min) if variable.min is not None else -float("inf")
            high = float(variable.max) if variable.max is not None else float("inf")
            assert low <= float(value) <= high, (component.name, name, value, low, high)
            checked += 1
    return checked


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "scenarios").glob("*_test_*.toml")))
def test_a_sweep_sets_what_its_fmus_declare(fmus: Path, name: str) -> None:
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    for point in (scenario.points()[0], scenario.points()[-1]):
        assert assert_within_declared_ranges(system(scenario, point, fmus)[0]) > 20


@pytest.mark.parametrize("profile", PROFILES)
def test_a_machine_cycle_sets_what_its_fmus_declare(fmus: Path, tmp_path: Path, profile: str) -> None:
    """The gantry with every move planned by ``profile``, as a file gives it (a law without ramps
    has no t1/T of its own)."""
    text = CYCLE.read_text().replace('machine = "../plants/', f'machine = "{ROOT / "plants"}/')
    path = tmp_path / "gantry.toml"
    path.write_text(text.replace('profile = "trapezoidal"', f'profile = "{profile}"'))
    cycle = load_machine_cycle(path)
    assert {move.profile for move in cycle.moves} == {profile}
    assert assert_within_declared_ranges(machine_system(cycle, cycle.programmed, fmus)[0]) > 50
