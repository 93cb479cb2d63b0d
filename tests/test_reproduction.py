"""The paper's Table 2 reproduced; Table 4 under the documented reading."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from conftest import PLANTS
from servo_energy.reproduction import ReproducedOptimum, reproduce

Rows = dict[tuple[int, str, str, str], ReproducedOptimum]


@pytest.fixture(scope="module")
def rows() -> Rows:
    """Every published row reproduced, by (table, plant, profile, test).  Built when the first test
    asks, not at import, so that a mutant of the optimiser reaches it (benchmarks/mutation.py)."""
    return {
        (r.published.table, r.published.plant, r.published.profile, r.published.test): r for r in reproduce()
    }


@pytest.mark.parametrize(
    ("profile", "test", "location", "digits", "energy", "experimental"),
    [
        ("trapezoidal", "T", 1.37, 2, 137.9, (1.40, 139.0)),
        ("trapezoidal", "t1", 0.333, 3, 145.9, (0.350, 147.0)),
        ("cycloidal", "T", 1.45, 2, 140.1, (1.40, 137.1)),
        ("cycloidal", "t1", 0.333, 3, 152.2, (0.300, 152.5)),
    ],
)
def test_table_2(
    rows: Rows,
    profile: str,
    test: str,
    location: float,
    digits: int,
    energy: float,
    experimental: tuple[float, float],
) -> None:
    """Ours against the paper's theoretical optimum; the published row as printed (L = 0.250 m,
    Test t1 at T = 1 s, round trips)."""
    row = rows[(2, "cartesian_axis.toml", profile, test)]
    published = row.published
    assert (published.location, published.energy, published.experimental) == (location, energy, experimental)
    assert (published.distance, published.duration, published.basis) == (
        0.25,
        1.0 if test == "t1" else None,
        "round_trip",
    )
    assert round(row.location, digits) == location
    assert abs(row.energy - energy) <= 0.2
    if test == "T":  # Test T energies agree to the printed digit
        assert round(row.energy, 1) == energy


def test_table_2_trapezoidal_test_t_is_exact(rows: Rows) -> None:
    row = rows[(2, "cartesian_axis.toml", "trapezoidal", "T")]
    assert row.location == pytest.approx(1.3713682, abs=1e-6)
    assert row.energy == pytest.approx(2 * 68.935105, abs=1e-5)  # round trip = 2 x one way


def test_table_4_optimum_locations_under_our_reading(rows: Rows) -> None:
    """R = 0.26/sqrt(2) puts both Test T optima at the paper's T (8.25 s; 23.3 s within 1.3%).
    The published rows as printed: U = 100 pi rad at the motor (direct; a third of it at the load
    behind the 3:1 planetary gear), Test t1 at T = 3 s, one way; the deviations ours minus the
    paper's."""
    direct = rows[(4, "servo_bench_direct.toml", "trapezoidal", "T")]
    planetary = rows[(4, "servo_bench_planetary.toml", "trapezoidal", "T")]
    printed = {
        ("servo_bench_direct.toml", "T"): (8.25, 3850.0, None),
        ("servo_bench_direct.toml", "t1"): (0.039, 3932.0, 3.0),
        ("servo_bench_planetary.toml", "T"): (23.3, 1448.0, None),
        ("servo_bench_planetary.toml", "t1"): (0.300, 152.5, 3.0),
    }
    for (plant, test), (location, energy, duration) in printed.items():
        published = rows[(4, plant, "trapezoidal", test)].published
        assert (published.location, published.energy, published.duration) == (location, energy, duration)
        assert published.distance == pytest.approx(
            100 * math.pi / (3.0 if "planetary" in plant else 1.0), 1e-15
        )
        assert (published.basis, published.experimental) == ("one_way", None)
    for row in rows.values():  # ours above and below the paper's
        assert row.location_deviation == row.location - row.published.location
        assert row.energy_deviation == row.energy - row.published.energy
    assert direct.energy_deviation_percent == pytest.approx(100.0 * (direct.energy / 3850.0 - 1.0), rel=1e-12)
    assert round(direct.location, 2) == 8.25
    assert planetary.location == pytest.approx(23.3, rel=0.015)
    # energies: ours are below the paper's by 4-7 %; see docs/reproduction.md
    assert -8.0 < direct.energy_deviation_percent < -5.0
    assert -5.0 < planetary.energy_deviation_percent < -3.0


def test_table_4_test_t1_as_documented(rows: Rows) -> None:
    """docs/reproduction.md's Table 4: t1*/T at T = 3 s 0.0390 (direct) and 0.0212 (planetary),
    E 3653.1 J and 1543.4 J one way."""
    direct = rows[(4, "servo_bench_direct.toml", "trapezoidal", "t1")]
    planetary = rows[(4, "servo_bench_planetary.toml", "trapezoidal", "t1")]
    assert (round(direct.location, 4), round(direct.energy, 1)) == (0.0390, 3653.1)
    assert (round(planetary.location, 4), round(planetary.energy, 1)) == (0.0212, 1543.4)


def test_the_papers_optima_ignore_the_records_ratings(rows: Rows, tmp_path: Path) -> None:
    """The paper's optimum is unconstrained: a rated torque of 3 N m on the Cartesian axis, below
    the peak of its Test T optima (about 3.5 N m; honoured, T* would grow to 1.66 s and 2.08 s),
    leaves every row as it was."""
    for record in PLANTS.glob("*.toml"):
        text = record.read_text()
        if record.name == "cartesian_axis.toml":
            assert "max_torque = 11.4 " in text
            text = text.replace("max_torque = 11.4 ", "max_torque = 3.0 ")
        (tmp_path / record.name).write_text(text)
    for row in reproduce(tmp_path):
        published = row.published
        same = rows[(published.table, published.plant, published.profile, published.test)]
        assert (row.location, row.energy) == (same.location, same.energy)


def test_table_4_case_2_test_t1_entry_is_impossible(rows: Rows) -> None:
    row = rows[(4, "servo_bench_planetary.toml", "trapezoidal", "t1")]
    brake_work = 10.0 * 100 * 3.141592653589793 / 3  # N m * load rad, J
    assert row.published.energy < brake_work < row.energy
