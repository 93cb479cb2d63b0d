"""Regeneration policies: what a round trip's regenerated energy is worth, and the cycle it belongs to.

A round trip is the forward move, a dwell at ``L``, the return move and a dwell at 0.  Its
motor-terminal power ``p = e i`` (J per piece, :mod:`servo_energy.piecewise`) is priced by a
policy (the CLI's ``--regeneration``):

- ``net``: ``int p dt`` (regeneration fully recovered, the paper's closed form);
- ``consumed``: ``int max(p, 0) dt`` (the paper's Eq. 11: a drive that burns it in a resistor);
- ``efficiency:RHO``: ``consumed - RHO regenerated`` (a fraction recovered);
- ``bus``: the grid energy of a DC bus with a capacitor: the inverter draws ``p / eta_inv``
  while motoring and returns ``eta_inv p`` while generating; the capacitor stores up to
  ``C (V_on^2 - V_s^2) / 2`` of it and gives it back to the next motoring pieces; the rest is
  burnt in the chopper.  Exact: the capacitor's level is a running sum over the pieces, each
  of one sign, clipped at empty and full.  Per round trip in the periodic steady state, or
  averaged over a given number of round trips from an empty capacitor (as co-simulated).

Dwelling, the drive holds the load against gravity with ``tau = Kr G(q) / eta`` (``F qd = 0``
counts as driving), which costs ``R (tau / Kt)^2`` per second.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._types import FloatArray, Real
from .errors import InputError
from .laws import Move
from .piecewise import consumed_energy, holding_torque, move_profile, regenerated_energy, resting_power
from .plant import AxisModel

__all__ = [
    "DEFAULT_BUS",
    "NET",
    "POLICIES",
    "BusModel",
    "CycleEnergy",
    "Policy",
    "capacitor_cycle",
    "cycle_energy",
    "steady_cycle",
    "steady_start",
]

PolicyName = Literal["net", "consumed", "efficiency", "bus"]
POLICIES: tuple[PolicyName, ...] = ("net", "consumed", "efficiency", "bus")


def steady_start(load: FloatArray | float, capacity: float) -> FloatArray:
    """The capacitor's level (J) from which the *second* cycle is the periodic steady state: empty
    where a cycle's pieces draw at least what they return (``load = sum of p_k dt >= 0``, J), full
    where they return more.  Elementwise.

    Why: let ``L0(t)`` be the level over a cycle from empty and ``L1(t)`` over the next one, from
    ``L0``'s end ``s1 >= 0``.  Clipping at 0 and ``capacity`` keeps ``L1 >= L0`` and lets the
    end level of a cycle rise with its start, so the second cycle ends at ``s2 >= s1``.  If
    ``L1`` empties at some instant, there ``0 <= L0 <= L1 = 0``: from then on the two cycles are
    the same, and the second ends at ``s1``, where it began.  If it never empties, it draws
    nothing from the grid and ends at ``s2 = s1 - load - chopper``, which ``s2 >= s1`` allows
    only with ``load = 0`` and nothing burnt: again where it began.  From full, for ``load < 0``,
    the same with empty and full exchanged."""
    return np.where(np.asarray(load) < 0.0, capacity, 0.0)


def capacitor_cycle(
    drawn_all: FloatArray, returned_all: FloatArray, capacity: float, stored: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """One cycle of the capacitor from ``stored`` J over the DC side's pieces (leading axis) drawn
    and returned (J, both >= 0), elementwise over the other axes: each piece's grid and chopper
    energy and the level before it, J, and the level at the end, J."""
    grid, chopper, before = (np.zeros(np.shape(drawn_all)) for _ in range(3))
    for k, (drawn, returned) in enumerate(zip(drawn_all, returned_all, strict=True)):
        before[k] = stored
        used = np.minimum(stored, drawn)  # motoring: the capacitor first, then the grid
        kept = np.minimum(capacity - stored + used, returned)  # generating: up to full
        grid[k], chopper[k] = drawn - used, returned - kept
        stored = stored - used + kept
    return grid, chopper, before, stored


def steady_cycle(
    drawn_all: FloatArray, returned_all: FloatArray, capacity: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The capacitor's periodic steady state over the pieces (as :func:`capacitor_cycle`): the
    second cycle from :func:`steady_start`, ``(grid, chopper, level before each piece, level at
    the cycle's start)``, J."""
    start = steady_start(np.sum(drawn_all - returned_all, axis=0), capacity)
    start = capacitor_cycle(drawn_all, returned_all, capacity, start)[3]
    grid, chopper, before, _ = capacitor_cycle(drawn_all, returned_all, capacity, start)
    return grid, chopper, before, start


@dataclass(frozen=True)
class Policy:
    """A regeneration policy: ``net``, ``consumed``, ``efficiency`` (with ``recovered`` = RHO) or ``bus``."""

    name: PolicyName = "net"
    recovered: float = 1.0

    @classmethod
    def parse(cls, text: str) -> Policy:
        """``net``, ``consumed``, ``efficiency:RHO`` (RHO in [0, 1]) or ``bus``.

        Raises
        ------
        InputError
            Another word, or RHO not a number in [0, 1].
        """
        name, _, rho = text.partition(":")
        if name not in POLICIES:
            raise InputError("regeneration", text, "must be net, consumed, efficiency:RHO or bus")
        if name != "efficiency":
            if rho:
                raise InputError("regeneration", text, f"{name} takes no fraction")
            return cls(name)
        try:
            fraction = float(rho)
        except ValueError:
            fraction = math.nan
        if not 0.0 <= fraction <= 1.0:
            raise InputError(
                "regeneration", text, "efficiency:RHO needs RHO, the recovered fraction, in [0, 1]"
            )
        return cls("efficiency", fraction)

    @property
    def label(self) -> str:
        """The policy as the CLI writes it."""
        return f"efficiency:{self.recovered:g}" if self.name == "efficiency" else self.name


@dataclass(frozen=True)
class BusModel:
    """What the ``bus`` policy needs of the drive and its DC bus.

    Parameters
    ----------
    inverter_efficiency : float  eta_inv in (0, 1], both directions
    storable_energy : float      C (V_on^2 - V_s^2) / 2, J: regeneration the capacitor holds
    """

    inverter_efficiency: float
    storable_energy: float

    @classmethod
    def from_values(cls, values: Mapping[str, float]) -> BusModel:
        """From ServoPlant parameter values (``drive.inverter_efficiency``, ``dc_bus.*``; defaults filled)."""
        from .drive.components import DcBus
        from .drive.parameters import DEFAULTS

        def get(name: str) -> float:
            return float(values.get(name, DEFAULTS[name]))

        names = ("capacitance", "supply_voltage", "supply_resistance", "chopper_on", "chopper_resistance")
        bus = DcBus(**{name: get(f"dc_bus.{name}") for name in names})
        return cls(get("drive.inverter_efficiency"), bus.storable_energy)


@dataclass(frozen=True)
class CycleEnergy:
    """A round trip's energies under every policy, J per round trip (fields may be arrays).

    Attributes
    ----------
    pieces : FloatArray          signed energy of each piece in time order (leading axis), J: the
                                 forward move's, the dwell at L, the return move's, the dwell at 0
    forward_pieces : int         how many of them are the forward move's
    period : Real                2 (T + dwell), s
    torque_squared : FloatArray  int tau^2 dt over the round trip, N^2 m^2 s
    peak_torque : FloatArray     largest |tau| over the round trip, N m
    """

    pieces: FloatArray
    forward_pieces: int
    period: Real
    torque_squared: FloatArray
    peak_torque: FloatArray

    @property
    def net(self) -> FloatArray:
        """``int p dt``, J."""
        total: FloatArray = np.sum(self.pieces, axis=0)
        return total

    @property
    def consumed(self) -> FloatArray:
        """``int max(p, 0) dt`` (Eq. 11), J."""
        return consumed_energy(self.pieces)

    @property
    def regenerated(self) -> FloatArray:
        """``int max(-p, 0) dt``, J (>= 0)."""
        return regenerated_energy(self.pieces)

    @property
    def rms_torque(self) -> FloatArray:
        """``sqrt(int tau^2 dt / period)`` over moves and dwells, N m."""
        rms: FloatArray = np.sqrt(self.torque_squared / self.period)
        return rms

    def bus_pieces(self, bus: BusModel, round_trips: int | None = None) -> tuple[FloatArray, FloatArray]:
        """``(grid, chopper)`` energy of each piece, J: in the steady state, or the mean over
        ``round_trips`` round trips from an empty capacitor."""
        eta, capacity = bus.inverter_efficiency, bus.storable_energy
        drawn_all = np.maximum(self.pieces, 0.0) / eta
        returned_all = np.maximum(-self.pieces, 0.0) * eta
        if round_trips is None:
            grid, chopper, _, _ = steady_cycle(drawn_all, returned_all, capacity)
            return grid, chopper
        stored = np.zeros(np.shape(self.pieces)[1:])
        grid_sum, chopper_sum = np.zeros(np.shape(self.pieces)), np.zeros(np.shape(self.pieces))
        for _ in range(round_trips):
            grid, chopper, _, stored = capacitor_cycle(drawn_all, returned_all, capacity, stored)
            grid_sum += grid
            chopper_sum += chopper
        return grid_sum / round_trips, chopper_sum / round_trips

    def bus(self, bus: BusModel, round_trips: int | None = None) -> tuple[FloatArray, FloatArray]:
        """``(grid, chopper)`` energy per round trip, J (see :meth:`bus_pieces`)."""
        grid, chopper = self.bus_pieces(bus, round_trips)
        return np.sum(grid, axis=0), np.sum(chopper, axis=0)

    def priced_pieces(self, policy: Policy, bus: BusModel, round_trips: int | None = None) -> FloatArray:
        """Each piece's energy under ``policy``, J."""
        if policy.name == "net":
            return self.pieces
        positive, negative = np.maximum(self.pieces, 0.0), np.maximum(-self.pieces, 0.0)
        if policy.name == "consumed":
            return positive
        if policy.name == "efficiency":
            value: FloatArray = positive - policy.recovered * negative
            return value
        return self.bus_pieces(bus, round_trips)[0]

    def priced(self, policy: Policy, bus: BusModel, round_trips: int | None = None) -> FloatArray:
        """The round trip's energy under ``policy``, J."""
        total: FloatArray = np.sum(self.priced_pieces(policy, bus, round_trips), axis=0)
        return total

    def split(self, priced: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(forward move, return move, both dwells)`` of priced pieces, J."""
        n = self.forward_pieces
        forward, backward = np.sum(priced[:n], axis=0), np.sum(priced[n + 1 : -1], axis=0)
        return forward, backward, priced[n] + priced[-1]

    def energies(self, bus: BusModel, round_trips: int | None = None) -> dict[str, FloatArray]:
        """Every policy side by side, J per round trip (efficiency:RHO is consumed - RHO regenerated)."""
        grid, chopper = self.bus(bus, round_trips)
        return {
            "net": self.net,
            "consumed": self.consumed,
            "regenerated": self.regenerated,
            "bus_grid": grid,
            "bus_chopper": chopper,
        }


NET = Policy()
"""The default policy: regeneration fully recovered (today's numbers)."""

DEFAULT_BUS = BusModel.from_values({})
"""The drive and bus of the ServoPlant's defaults."""


def cycle_energy(axis: AxisModel, move: Move, dwell: Real = 0.0) -> CycleEnergy:
    """The round trip of ``move`` on ``axis`` with ``dwell`` seconds of rest after each move."""
    forward, backward = move_profile(axis, move, 1), move_profile(axis, move, -1)
    distance = np.asarray(move.distance, dtype=float)
    holds = [holding_torque(axis, distance), holding_torque(axis, 0.0 * distance)]
    dwell_energy = [resting_power(axis, h) * dwell for h in holds]
    shape = np.broadcast_shapes(np.shape(forward.energies)[1:], np.shape(dwell_energy[0]))
    pieces = np.concatenate(
        [
            np.broadcast_to(forward.energies, (len(forward.energies), *shape)),
            np.broadcast_to(dwell_energy[0], shape)[None],
            np.broadcast_to(backward.energies, (len(backward.energies), *shape)),
            np.broadcast_to(dwell_energy[1], shape)[None],
        ]
    )
    torque_squared = (
        forward.torque_squared + backward.torque_squared + (holds[0] ** 2 + holds[1] ** 2) * dwell
    )
    peak = np.maximum(
        np.maximum(forward.peak_torque, backward.peak_torque), np.maximum(np.abs(holds[0]), np.abs(holds[1]))
    )
    period = 2.0 * (np.asarray(move.duration) + dwell)
    return CycleEnergy(
        pieces=pieces,
        forward_pieces=len(forward.energies),
        period=period,
        torque_squared=torque_squared,
        peak_torque=peak,
    )
