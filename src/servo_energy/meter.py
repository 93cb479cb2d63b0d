"""An energy meter: net, consumed (the paper's Eq. 11) and regenerated energy.

With ``P`` the power over a step ``h`` (W)::

    energy             += P h
    energy_consumed    += max(P, 0) h        (Eq. 11: only P > 0 counts)
    energy_regenerated += max(-P, 0) h

so ``energy = energy_consumed - energy_regenerated`` exactly.  Fed with the
plant's step-mean power the sums are the plant's exact energies; fed with
sampled voltage and current they are the rectangle rule of ``e i``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["EnergyMeter"]


@dataclass
class EnergyMeter:
    """Energies in J since the start."""

    energy: float = 0.0
    energy_consumed: float = 0.0
    energy_regenerated: float = 0.0

    def add(self, power: float, step: float) -> None:
        """Account ``power`` (W) over ``step`` (s)."""
        work = power * step
        self.energy += work
        if work > 0.0:
            self.energy_consumed += work
        else:
            self.energy_regenerated -= work
