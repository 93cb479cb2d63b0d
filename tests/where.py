"""A sweep point's co-simulation that also says where and when it ran, for the tests of where
points run (``tests/test_parallel.py``): importable by the worker processes and Dask workers, which
unpickle it by name."""

from __future__ import annotations

import os
import time
from pathlib import Path

from servo_energy.scenario import Scenario, SweepPoint
from servo_energy.sweep import PointResult, run_point

#: a folder where each run leaves a file named by its point's index, if set
RAN = "SERVO_ENERGY_TEST_RAN"


def run_point_and_say_where(
    scenario: Scenario, point: SweepPoint, fmus: Path
) -> tuple[int, float, PointResult]:
    """``(process id, monotonic start time s, the point's result)``."""
    started = time.monotonic()
    if RAN in os.environ:
        (Path(os.environ[RAN]) / str(point.index)).touch()
    return os.getpid(), started, run_point(scenario, point, fmus)
