"""Made-up sweep results for the output tests: a scenario's real sweep points, each energy field its
own number and each signal its own ramp, so that a value shown under the wrong label, or a series
on the wrong entity, cannot pass."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from servo_energy.cosim import Trace
from servo_energy.scenario import Scenario
from servo_energy.sweep import PointResult


def made_up_points(
    scenario: Scenario, signals: Sequence[str] = (), cheapest_closed: int = 0, cheapest_cosim: int = 0
) -> list[PointResult]:
    """Each point of ``scenario``: energies (J) apart by field and point, the closed form's and the
    co-simulation's least at the points given; the ``j``-th signal ``(j + 1) t + 10 k`` at point
    ``k`` over 50 ms."""
    time = np.arange(50) * 1e-3
    results = []
    for point in scenario.points():
        k = point.index
        results.append(
            PointResult(
                point=point,
                energy_cosim=100.0 + abs(k - cheapest_cosim) + 0.011,
                energy_consumed=110.0 + k + 0.022,
                energy_regenerated=3.0 + k + 0.033,
                energy_grid=120.0 + k + 0.044,
                energy_brake_generated=0.0,
                energy_chopper=0.5 + k,
                energy_closed_form=100.0 + abs(k - cheapest_closed) + 0.066,
                closed_consumed=110.0 + k + 0.077,
                closed_bus_grid=120.0 + k + 0.088,
                closed_bus_chopper=0.5 + k,
                balance_residual=1e-9,
                trace=Trace(time, {name: (j + 1) * time + 10.0 * k for j, name in enumerate(signals)}),
            )
        )
    return results
