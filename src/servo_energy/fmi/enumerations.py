"""The FMUs' enumerations: named choices carried as Integers, so that every host can set them.

Strings are not settable in every FMI host (fmpy.ssp and OMSimulator never pass
them on), and libcosim ignores FMI 2.0 Enumeration variables, so the motion law,
the timing mode, the transmission kind and the bus's supply are Integer variables of a declared
type (``TypeDefinitions``: min 1, max the item count, the items named in its
description), item ``k`` numbered ``k + 1`` in the order below.  An SSP carries
them as ``ssv:Integer``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..names import PROFILES, TIMINGS, TRANSMISSION_KINDS

__all__ = ["ENUMERATIONS", "MOTION_LAW", "SUPPLY", "TIMING", "TRANSMISSION_KIND", "Enumeration"]


@dataclass(frozen=True)
class Enumeration:
    """An FMI enumeration type: its name and items, item ``k`` having the value ``k + 1``."""

    name: str
    items: tuple[str, ...]
    description: str

    def value(self, item: str) -> int:
        """The Integer value of ``item``."""
        if item not in self.items:
            raise InputError(self.name, item, f"must be one of {', '.join(self.items)}")
        return self.items.index(item) + 1

    def item(self, field: str, value: int) -> str:
        """The item whose value is ``value``; ``field`` names the variable in the error."""
        if not (isinstance(value, int) and 1 <= value <= len(self.items)):
            legal = ", ".join(f"{k} ({name})" for k, name in enumerate(self.items, start=1))
            raise InputError(field, value, f"must be one of {legal}")
        return self.items[value - 1]

    def legend(self) -> str:
        """``1 belt, 2 gear``: the items with their values, for descriptions."""
        return ", ".join(f"{k} {name}" for k, name in enumerate(self.items, start=1))


TRANSMISSION_KIND = Enumeration("TransmissionKind", TRANSMISSION_KINDS, "belt: q in m; gear: q in rad")
MOTION_LAW = Enumeration("MotionLaw", PROFILES, "the speed profile of each move")
TIMING = Enumeration("Timing", TIMINGS, 'given, or minimum energy over "T", "t1" or "both"')
SUPPLY = Enumeration(
    "Supply", ("rectifier", "regenerative"), "the DC bus's supply: a diode rectifier or an active front end"
)

ENUMERATIONS: tuple[Enumeration, ...] = (TRANSMISSION_KIND, MOTION_LAW, TIMING, SUPPLY)
