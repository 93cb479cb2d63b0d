"""The published numbers of the paper (Tables 2 and 4), as data.

Table 2 energies are per round trip (the experiments run round trips);
Table 4 energies are read as per single move (see docs/reproduction.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["PublishedOptimum", "TABLE_2", "TABLE_4"]


@dataclass(frozen=True)
class PublishedOptimum:
    """One theoretical entry: where the optimum is and what it costs.

    Attributes
    ----------
    table : int                 2 or 4
    plant : str                 plant record file name in plants/
    profile : str               motion law
    test : "T" | "t1"           Test T (T free, t1 = t3 = T/3) or Test t1 (t1 = t3 free, T fixed)
    distance : float            L, m or rad (load side)
    duration : float | None     fixed T of Test t1, s
    location : float            T* (s) for Test T, t1*/T for Test t1
    energy : float              J
    basis : "round_trip" | "one_way"
    experimental : tuple[float, float] | None   (location, energy) measured, where printed
    note : str                  caveat on the printed entry
    """

    table: int
    plant: str
    profile: str
    test: Literal["T", "t1"]
    distance: float
    duration: float | None
    location: float
    energy: float
    basis: Literal["round_trip", "one_way"]
    experimental: tuple[float, float] | None = None
    note: str = ""


_AXIS = "cartesian_axis.toml"
_L = 0.250  # m
_U_MOTOR = 314.1592653589793  # rad, U = 100 pi at the motor shaft

TABLE_2 = (
    PublishedOptimum(2, _AXIS, "trapezoidal", "T", _L, None, 1.37, 137.9, "round_trip", (1.40, 139.0)),
    PublishedOptimum(2, _AXIS, "trapezoidal", "t1", _L, 1.0, 0.333, 145.9, "round_trip", (0.350, 147.0)),
    PublishedOptimum(2, _AXIS, "cycloidal", "T", _L, None, 1.45, 140.1, "round_trip", (1.40, 137.1)),
    PublishedOptimum(2, _AXIS, "cycloidal", "t1", _L, 1.0, 0.333, 152.2, "round_trip", (0.300, 152.5)),
)

TABLE_4 = (
    PublishedOptimum(
        4, "servo_bench_direct.toml", "trapezoidal", "T", _U_MOTOR, None, 8.25, 3850.0, "one_way"
    ),
    PublishedOptimum(
        4,
        "servo_bench_direct.toml",
        "trapezoidal",
        "t1",
        _U_MOTOR,
        3.0,
        0.039,
        3932.0,
        "one_way",
        note="t1/T used to estimate the rotor inertia: not an independent check",
    ),
    PublishedOptimum(
        4, "servo_bench_planetary.toml", "trapezoidal", "T", _U_MOTOR / 3.0, None, 23.3, 1448.0, "one_way"
    ),
    PublishedOptimum(
        4,
        "servo_bench_planetary.toml",
        "trapezoidal",
        "t1",
        _U_MOTOR / 3.0,
        3.0,
        0.300,
        152.5,
        "one_way",
        note="printed entry repeats Table 2 (cycloidal Test t1, exp.); impossible: brake work is 1047 J",
    ),
)
