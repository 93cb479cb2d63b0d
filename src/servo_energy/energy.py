"""Closed-form energy of a move and of a round trip, with peaks, RMS torque and feasibility.

One move: ``E = c4 T + c3 L + c2 int v^2 dt + c1 int a^2 dt`` (J), the paper's
Eq. (4) integrated.  A round trip is the forward move plus the return move with
the same timing; see :func:`servo_energy.coefficients.round_trip`.  It is exact where
the transmission is lossless and gravity constant (``AxisModel.lossless``); otherwise,
and for every regeneration policy but ``net``, the round trip is integrated piece by
piece (:mod:`servo_energy.piecewise`, :mod:`servo_energy.regeneration`).

The RMS motor torque over a cycle (moves and dwells), lossless::

    int tau^2 dt = Kr^2 (J_eq^2 int a^2 + f_v^2 int v^2 + F_c^2 T + 2 f_v F_c L)   per move
    tau_rms = sqrt((both moves + 2 dwell (Kr G)^2) / (2 (T + dwell)))
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from ._types import FloatArray, Real
from .coefficients import EnergyCoefficients, move_coefficients
from .laws import Move
from .piecewise import sweep_shape
from .plant import AxisModel
from .regeneration import DEFAULT_BUS, NET, BusModel, CycleEnergy, Policy, cycle_energy

__all__ = [
    "MoveReport",
    "Peaks",
    "cycle_peaks",
    "holding_energy",
    "motor_peaks",
    "move_energy",
    "report",
    "rms_torque",
]

PEAK_CHUNK = 65536
"""Moves whose peaks are evaluated at once: bounds memory to ~PEAK_CHUNK x 20 floats per array."""


def move_energy(coefficients: EnergyCoefficients, move: Move) -> Real:
    """``E = c4 T + c3 L + c2 int v^2 + c1 int a^2`` (J) for one rest-to-rest move."""
    int_v2, int_a2 = move.law.integrals(move)
    return (
        coefficients.c4 * move.duration
        + coefficients.c3 * move.distance
        + coefficients.c2 * int_v2
        + coefficients.c1 * int_a2
    )


@dataclass(frozen=True)
class Peaks:
    """Peak motor torque (N m, |tau| over the round trip), peak speed (rad/s) and RMS torque (N m)
    over the cycle (moves and dwells; None where no ``rated_torque`` asks for it)."""

    torque: FloatArray
    speed: FloatArray
    rms: FloatArray | None = None

    def margins(self, axis: AxisModel) -> FloatArray:
        """``max(speed / max_speed, torque / max_torque, rms / rated_torque) - 1``: > 0 where infeasible."""
        margin = np.full(np.shape(self.torque), -np.inf)
        if axis.max_speed is not None:
            margin = np.maximum(margin, self.speed / np.asarray(axis.max_speed) - 1.0)
        if axis.max_torque is not None:
            margin = np.maximum(margin, self.torque / np.asarray(axis.max_torque) - 1.0)
        if axis.rated_torque is not None and self.rms is not None:
            margin = np.maximum(margin, self.rms / np.asarray(axis.rated_torque) - 1.0)
        return margin

    def feasible(self, axis: AxisModel) -> FloatArray:
        """True where the peaks respect ``max_speed``, ``max_torque`` and ``rated_torque`` (when given)."""
        ok: FloatArray = np.asarray(self.margins(axis) <= 1e-12, dtype=bool)
        return ok


def peak_times(axis: AxisModel, move: Move, shape: tuple[int, ...]) -> FloatArray:
    """Where the peaks can be (leading axis): the phase boundaries from both sides, ``T / 2``,
    and the law's critical times of ``J_eq a + f_v v`` (``MotionLaw.critical_times``)."""
    edges = np.stack([np.broadcast_to(b, shape) for b in move.breakpoints()])
    # take each boundary from both sides so a jump in acceleration is seen whole
    nudge = 1e-12 * np.asarray(move.duration)
    critical = move.law.critical_times(move, axis.equivalent_inertia, axis.viscous)
    inside = np.stack([np.broadcast_to(t, shape) for t in [np.asarray(move.duration) / 2.0, *critical]])
    return np.concatenate([edges - nudge, edges + nudge, edges, inside])


def holding_energy(axis: AxisModel, dwell: Real) -> Real:
    """Both dwells of a lossless round trip holding the load: ``2 dwell R (Kr G / Kt)^2``, J."""
    current = axis.ratio * axis.gravity_force / axis.torque_constant
    dwells: FloatArray = np.asarray(dwell, dtype=float)
    return 2.0 * dwells * axis.resistance * current**2


def rms_torque(axis: AxisModel, move: Move, dwell: Real = 0.0) -> FloatArray:
    """RMS motor torque over the cycle (moves and dwells), N m, in closed form (lossless axes)."""
    kr, jeq, fv = np.asarray(axis.ratio), axis.equivalent_inertia, axis.viscous
    int_v2, int_a2 = move.law.integrals(move)
    total = 0.0 * np.asarray(move.duration)
    for direction in (1, -1):
        fc = axis.constant_force(direction)
        total = (
            total + jeq**2 * int_a2 + fv**2 * int_v2 + fc**2 * move.duration + 2.0 * fv * fc * move.distance
        )
    total = total + 2.0 * dwell * np.asarray(axis.gravity_force) ** 2
    rms: FloatArray = kr * np.sqrt(total / (2.0 * (np.asarray(move.duration) + dwell)))
    return rms


def motor_peaks(axis: AxisModel, move: Move, dwell: Real = 0.0) -> Peaks:
    """Peaks of ``tau_m = Kr (J_eq a + f_v v + F_c)`` and ``omega_m = v / Kr`` over a round trip,
    and the RMS torque over the cycle where a ``rated_torque`` asks for it.

    Exact, without sampling: a smooth function's extremes lie at its phases' ends or
    where its derivative vanishes, and each law gives those times in closed form.  The
    return move is the forward move mirrored, so its torque is the same expression with
    the return move's constant force.  Holding the load between the moves takes ``Kr |G|``, never
    more than a move's start from rest: ``Kr (J_eq a(0) + F_s + dir G)`` with ``a(0) >= 0`` along
    the motion, the larger of the two directions ``Kr (J_eq a(0) + F_s + |G|)``.  A sweep is
    evaluated ``PEAK_CHUNK`` moves at a time.
    A lossy or unbalanced axis takes them from its piecewise profile
    (:func:`servo_energy.piecewise.move_profile`: exact there too for a constant gravity;
    sampled at the quadrature nodes and the cuts for an unbalanced load).
    """
    if not axis.lossless:
        return cycle_peaks(axis, move, cycle_energy(axis, move, dwell))
    found = _lossless_peaks(axis, move)
    if axis.rated_torque is None:
        return found
    return replace(found, rms=np.broadcast_to(rms_torque(axis, move, dwell), np.shape(found.torque)))


def cycle_peaks(axis: AxisModel, move: Move, cycle: CycleEnergy) -> Peaks:
    """The peaks and RMS torque of a round trip already integrated piecewise (its ``cycle``)."""
    lossless = replace(axis, efficiency=1.0, unbalance_torque=0.0)  # the speed depends on the motion only
    speed = np.broadcast_to(_lossless_peaks(lossless, move).speed, np.shape(cycle.peak_torque))
    return Peaks(cycle.peak_torque, speed, cycle.rms_torque)


def _lossless_peaks(axis: AxisModel, move: Move) -> Peaks:
    shape = sweep_shape(axis, move.shape)
    size = int(np.prod(shape))
    if size <= PEAK_CHUNK:
        return _peaks(axis, move, shape)
    torque, speed = np.empty(size), np.empty(size)
    for start in range(0, size, PEAK_CHUNK):
        part = slice(start, start + PEAK_CHUNK)
        chunk = replace(_flat_part(move, shape, part), law=move.law.part(shape, part))
        found = _peaks(_flat_part(axis, shape, part), chunk, (len(range(size)[part]),))
        torque[part], speed[part] = found.torque, found.speed
    return Peaks(torque.reshape(shape), speed.reshape(shape))


def _flat_part(record, shape: tuple[int, ...], part: slice):  # type: ignore[no-untyped-def]
    """The ``part`` of a sweep's dataclass, every array field broadcast to ``shape`` and flattened."""
    changes = {
        f.name: np.broadcast_to(value, shape).reshape(-1)[part]
        for f in fields(record)
        if isinstance(value := getattr(record, f.name), float | int | np.ndarray)
    }
    return replace(record, **changes)


def _peaks(axis: AxisModel, move: Move, shape: tuple[int, ...]) -> Peaks:
    kin = move.at_time(peak_times(axis, move, shape))
    dynamic = axis.equivalent_inertia * kin.a + axis.viscous * kin.v
    torque = np.maximum(np.abs(dynamic + axis.constant_force(1)), np.abs(dynamic + axis.constant_force(-1)))
    return Peaks(
        torque=np.max(torque, axis=0) * np.asarray(axis.ratio),
        speed=np.max(np.abs(kin.v), axis=0) / np.asarray(axis.ratio),
    )


@dataclass(frozen=True)
class MoveReport:
    """Energies (J, under ``policy``) of the forward move, the return move, the dwells holding the
    load, and the round trip; every policy side by side; peaks, RMS torque and feasibility."""

    move: Move
    policy: Policy
    dwell: Real
    energy_one_way: Real
    energy_return: Real
    energy_dwell: Real
    energy_round_trip: Real
    energies: dict[str, FloatArray]
    peaks: Peaks
    feasible: FloatArray
    cycle: CycleEnergy


def report(
    axis: AxisModel,
    move: Move,
    *,
    dwell: Real = 0.0,
    policy: Policy = NET,
    bus: BusModel = DEFAULT_BUS,
) -> MoveReport:
    """Evaluate ``move`` on ``axis``: energies under ``policy`` and all policies, peaks, feasibility.

    ``net`` on a lossless axis is the paper's closed form exactly (the holding energy
    ``2 dwell R (Kr G / Kt)^2`` added); everything else is the piecewise round trip.
    """
    cycle = cycle_energy(axis, move, dwell)
    peaks = motor_peaks(axis, move, dwell) if axis.lossless else cycle_peaks(axis, move, cycle)
    if policy.name == "net" and axis.lossless:
        holding = holding_energy(axis, dwell)
        one_way = move_energy(move_coefficients(axis, 1), move)
        back = move_energy(move_coefficients(axis, -1), move)
    else:
        one_way, back, holding = cycle.split(cycle.priced_pieces(policy, bus))
    return MoveReport(
        move=move,
        policy=policy,
        dwell=dwell,
        energy_one_way=one_way,
        energy_return=back,
        energy_dwell=holding,
        energy_round_trip=one_way + back + holding,
        energies=cycle.energies(bus),
        peaks=peaks,
        feasible=peaks.feasible(axis),
        cycle=cycle,
    )
