"""A sweep point's co-simulation that also says where and when it ran, for the tests of where
points run (``tests/test_parallel.py``): importable by the worker processes and Dask workers, which
unpickle it by name."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import NamedTuple

import servo_energy
from servo_energy.scenario import Scenario, SweepPoint
from servo_energy.sweep import PointResult, run_point

#: a folder where each run leaves a file named by its point's index, if set
RAN = "SERVO_ENERGY_TEST_RAN"


class Ran(NamedTuple):
    """Where and when a point ran, and its result."""

    pid: int
    started: float  # monotonic, s
    package: str  # the file servo_energy was imported from
    result: PointResult


def run_point_and_say_where(scenario: Scenario, point: SweepPoint, fmus: Path) -> Ran:
    """``run_point``, and where and when it ran."""
    started = time.monotonic()
    if RAN in os.environ:
        (Path(os.environ[RAN]) / str(point.index)).touch()
    return Ran(os.getpid(), started, str(servo_energy.__file__), run_point(scenario, point, fmus))
