"""The names users choose between, in one numpy-free place (the FMUs' enumerations use them).

``PROFILES``: the motion laws; ``TIMINGS``: how a cycle's timing is chosen;
``TRANSMISSION_KINDS``: belt (load coordinate in m) or gear (in rad).
"""

from __future__ import annotations

from typing import Literal

__all__ = ["PROFILES", "TIMINGS", "TRANSMISSION_KINDS", "Timing"]

PROFILES = ("trapezoidal", "cycloidal", "poly345", "poly4567", "optimal")
"""Names accepted by :func:`servo_energy.laws.get_law` and the CLI's ``--profile``."""

Timing = Literal["given", "T", "t1", "both"]
TIMINGS: tuple[Timing, ...] = ("given", "T", "t1", "both")
"""Given timing, or the minimum-energy T (t1 = t3 = t1_ratio T), t1 (at T), or both."""

TRANSMISSION_KINDS = ("belt", "gear")
"""A belt or rack (q in m, forces in N) or a gear (q in rad, torques in N m)."""
