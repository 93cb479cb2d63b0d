"""Plant records: the shipped files load; every malformed file fails in one clear line."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import PLANTS
from servo_energy.errors import PlantRecordError
from servo_energy.plant import AxisModel
from servo_energy.plant_record import load_plant

GOOD = """
name = "test axis"
source = "made up"
[motor]
inertia = 1e-3
torque_constant = 0.5
back_emf_constant = 0.5
resistance = 1.0
[transmission]
kind = "belt"
ratio = 0.01
[load]
mass = 10.0
incline = 0.5
[friction]
coulomb = 5.0
viscous = 1.0
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "plant.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", ["cartesian_axis", "servo_bench_direct", "servo_bench_planetary"])
def test_shipped_records_load(name: str) -> None:
    plant = load_plant(PLANTS / f"{name}.toml")
    assert plant.name and plant.source
    assert plant.axis().equivalent_inertia > 0.0


def test_cartesian_axis_matches_table_1() -> None:
    plant = load_plant(PLANTS / "cartesian_axis.toml")
    assert plant.transmission.ratio == pytest.approx(0.250 / (6 * 2 * math.pi), rel=1e-15)
    assert (plant.motor.inertia, plant.load.mass_or_inertia, plant.friction.coulomb) == (1.17e-2, 95.0, 305.5)
    assert plant.motor.max_speed == pytest.approx(3000 * 2 * math.pi / 60)
    assert plant.axis().gravity_force == 0.0


def test_gravity_on_an_incline(tmp_path: Path) -> None:
    plant = load_plant(write(tmp_path, GOOD))
    axis = plant.axis()
    assert axis.gravity_force == pytest.approx(10.0 * 9.80665 * math.sin(0.5), rel=1e-15)
    assert axis.constant_force(-1) == pytest.approx(5.0 - axis.gravity_force, rel=1e-15)


def test_an_unbalance_of_either_sign_makes_gravity_depend_on_position() -> None:
    """``G(q) = m g sin + U cos(q + angle)``: U < 0 is U > 0 half a turn on, not a balanced load."""
    axis = AxisModel(0.1, 1e-3, 0.5, 0.0, 1.0, 3.0, 0.5, 0.5, 1.0, unbalance_torque=-2.0, unbalance_angle=0.3)
    assert axis.unbalanced and not axis.lossless
    q = np.array([0.0, 1.0, 2.5])
    np.testing.assert_allclose(axis.gravity(q), 3.0 - 2.0 * np.cos(q + 0.3), rtol=1e-15)
    balanced = replace(axis, unbalance_torque=0.0)
    assert not balanced.unbalanced and balanced.lossless
    np.testing.assert_array_equal(balanced.gravity(q), 3.0)


@pytest.mark.parametrize("limit", ["max_speed", "max_torque", "rated_torque", None])
def test_any_one_limit_makes_an_axis_limited(limit: str | None) -> None:
    """A speed, a peak torque or a rated (RMS) torque alone puts the optimisers on their limited path."""
    axis = AxisModel(0.1, 1e-3, 0.5, 0.0, 1.0, 0.0, 0.5, 0.5, 1.0)
    limited = axis if limit is None else replace(axis, **{limit: 1.0})
    assert limited.has_limits is (limit is not None)


@pytest.mark.parametrize(
    ("old", "new", "field", "value"),
    [
        ("inertia = 1e-3", "inertia = -1e-3", "motor.inertia", "-0.001"),
        ("resistance = 1.0", "resistance = 0", "motor.resistance", "0"),
        ("ratio = 0.01", 'ratio = "fast"', "transmission.ratio", "'fast'"),
        ("coulomb = 5.0", "coulomb = -5.0", "friction.coulomb", "-5.0"),
        ("viscous = 1.0", "viscous = 1.0\ndamping = 2.0", "friction.damping", "2.0"),
        ('kind = "belt"', 'kind = "chain"', "transmission.kind", "'chain'"),
        ("mass = 10.0", "inertia = 10.0", "load.inertia", "10.0"),
        ("torque_constant = 0.5\n", "", "motor.torque_constant", "None"),
        ("inertia = 1e-3", "inertia = true", "motor.inertia", "True"),
        ('name = "test axis"', 'name = "test axis"\ncolour = "red"', "colour", "'red'"),
        ("[friction]\ncoulomb = 5.0\nviscous = 1.0\n", "", "[friction]", "None"),
        ("inertia = 1e-3", "inertia = nan", "motor.inertia", "nan"),
    ],
)
def test_malformed_record_names_file_key_and_value(
    tmp_path: Path, old: str, new: str, field: str, value: str
) -> None:
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(PlantRecordError) as error:
        load_plant(path)
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    assert f"{field} = {value}" in message


def test_missing_and_broken_files(tmp_path: Path) -> None:
    with pytest.raises(PlantRecordError, match="cannot be read"):
        load_plant(tmp_path / "absent.toml")
    with pytest.raises(PlantRecordError, match="not valid TOML"):
        load_plant(write(tmp_path, "name = "))


def test_gear_refuses_incline(tmp_path: Path) -> None:
    text = GOOD.replace('kind = "belt"', 'kind = "gear"').replace("mass = 10.0", "inertia = 0.1")
    with pytest.raises(PlantRecordError, match="load.incline = 0.5: linear axes only"):
        load_plant(write(tmp_path, text))


DATASHEET = GOOD.replace(
    "torque_constant = 0.5\nback_emf_constant = 0.5\nresistance = 1.0",
    "torque_constant_rms = 1.4\nback_emf_line_krpm = 90.0",
)


@pytest.mark.parametrize(
    ("text", "old", "new", "expected"),
    [
        (GOOD, "inertia = 1e-3\n", "", "motor.inertia = None: required (kg m^2)"),
        (GOOD, "inertia = 1e-3", "inertia = 0", "motor.inertia = 0: must be > 0 (kg m^2)"),
        (GOOD, "inertia = 1e-3", "inertia = -0.5", "motor.inertia = -0.5: must be > 0 (kg m^2)"),
        (GOOD, "coulomb = 5.0\n", "", "friction.coulomb = None: required (N or N m)"),
        (GOOD, "viscous = 1.0\n", "", "friction.viscous = None: required (N s/m or N m s/rad)"),
        (GOOD, "coulomb = 5.0\nviscous = 1.0\n", "", "friction.coulomb = None: required (N or N m)"),
        (GOOD, "resistance = 1.0\n", "", "motor.resistance = None: required (ohm), or the datasheet form"),
        (GOOD, "[motor]\n", '[motor]\nkind = "x"\n', "motor.kind = 'x': unknown key"),
        (GOOD, 'name = "test axis"', 'name = ""', "name = '': required, a non-empty string"),
        (GOOD, "incline = 0.5", "incline = 1.6", "load.incline = 1.6: must be in [-pi/2, pi/2] (rad)"),
        (GOOD, "ratio = 0.01", "ratio = 0.01\nefficiency = -0.5", "efficiency = -0.5: must be in (0, 1]"),
        (GOOD, "ratio = 0.01", "ratio = 0.01\nefficiency = 1.5", "efficiency = 1.5: must be in (0, 1] (1)"),
        (
            GOOD.replace('kind = "belt"', 'kind = "screw"'),
            "ratio = 0.01",
            "",
            "transmission.lead = None: required for a screw (m per revolution)",
        ),
        (
            GOOD,
            "torque_constant = 0.5\nback_emf_constant = 0.5",
            "torque_constant_rms = 1.4\ntorque_constant = 0.5\nback_emf_constant = 0.6",
            "motor.torque_constant = 0.5: give the datasheet form",
        ),
        (
            DATASHEET,  # two of the datasheet's three keys
            "[motor]",
            "[motor]",
            "motor.resistance_line = None: required with motor.torque_constant_rms (datasheet form)",
        ),
        (GOOD, "[friction]", "[dc_bus]\nexternal = 1\n[friction]", "dc_bus.external = 1: set by a machine's"),
        (GOOD, "[friction]", "[drive]\ninverter_efficiency = true\n[friction]", "= True: must be a finite"),
        (GOOD, "[friction]", '[drive]\ninverter_efficiency = "x"\n[friction]', "= 'x': must be a finite"),
        *[
            (GOOD, "[friction]", f"[{table}]\n{key} = {bad}\n[friction]", f"{table}.{key} = {bad}: {reason}")
            for table, key, bad, reason in (
                ("drive", "inverter_efficiency", "nan", "must be a finite number (1)"),
                ("drive", "inverter_efficiency", "1.5", "must be <= 1 (1)"),
                ("drive", "inverter_efficiency", "0", "must be a finite number > 0 (1)"),
                ("dc_bus", "supply_voltage", "inf", "must be a finite number (V)"),
            )
        ],
    ],
)
def test_malformed_record_messages_in_full(
    tmp_path: Path, text: str, old: str, new: str, expected: str
) -> None:
    """The whole reason, its bound and its unit: each rule of the record schema by its own message."""
    assert old in text
    with pytest.raises(PlantRecordError) as error:
        load_plant(write(tmp_path, text.replace(old, new, 1)))
    assert expected in str(error.value)


def test_an_unknown_drive_key_lists_the_keys_its_table_takes(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD.replace("[friction]", "[drive]\nvoltage = 1.0\n[friction]"))
    with pytest.raises(PlantRecordError) as error:
        load_plant(path)
    message = str(error.value)
    assert "drive.voltage = 1.0: unknown key; [drive] takes " in message
    assert "inverter_efficiency" in message and "drive.inverter_efficiency" not in message


def test_a_record_takes_each_bound_it_names(tmp_path: Path) -> None:
    """The edges the rules allow: zero friction, a lossless transmission (efficiency = 1), a
    negative incline below pi/2 in size, a fractional positive value."""
    text = GOOD.replace("coulomb = 5.0", "coulomb = 0.0").replace("viscous = 1.0", "viscous = 0")
    text = text.replace("incline = 0.5", "incline = -1.5").replace(
        "ratio = 0.01", "ratio = 0.01\nefficiency = 1.0"
    )
    plant = load_plant(write(tmp_path, text.replace("inertia = 1e-3", "inertia = 0.5")))
    assert plant.friction.coulomb == 0.0 and plant.friction.viscous == 0.0
    assert plant.transmission.efficiency == 1.0 and plant.motor.inertia == 0.5
    assert plant.load.incline == -1.5
