"""Closed-form energy of a move and of a round trip, with peaks and feasibility.

One move: ``E = c4 T + c3 L + c2 int v^2 dt + c1 int a^2 dt`` (J), the paper's
Eq. (4) integrated.  A round trip is the forward move plus the return move with
the same timing; see :func:`servo_energy.coefficients.round_trip`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from ._types import FloatArray, Real
from .coefficients import EnergyCoefficients, move_coefficients
from .laws import Move
from .plant import AxisModel

__all__ = ["MoveReport", "Peaks", "move_energy", "motor_peaks", "report"]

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
    """Peak motor torque (N m, |tau| over both moves) and speed (rad/s) of a round trip."""

    torque: FloatArray
    speed: FloatArray

    def feasible(self, axis: AxisModel) -> FloatArray:
        """True where the peaks respect ``max_speed`` and ``max_torque`` (when given)."""
        ok = np.ones(np.shape(self.torque), dtype=bool)
        if axis.max_speed is not None:
            ok &= self.speed <= np.asarray(axis.max_speed) * (1.0 + 1e-12)
        if axis.max_torque is not None:
            ok &= self.torque <= np.asarray(axis.max_torque) * (1.0 + 1e-12)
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


def motor_peaks(axis: AxisModel, move: Move) -> Peaks:
    """Peaks of ``tau_m = Kr (J_eq a + f_v v + F_c)`` and ``omega_m = v / Kr`` over a round trip.

    Exact, without sampling: a smooth function's extremes lie at its phases' ends or
    where its derivative vanishes, and each law gives those times in closed form.  The
    return move is the forward move mirrored, so its torque is the same expression with
    the return move's constant force.  A sweep is evaluated ``PEAK_CHUNK`` moves at a time.
    """
    shape = np.broadcast_shapes(move.shape, *(np.shape(getattr(axis, f.name)) for f in fields(axis)))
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
        and not isinstance(value, bool)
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
    """Energy (J) of the forward move and of the round trip, peaks and feasibility."""

    move: Move
    energy_one_way: Real
    energy_return: Real
    peaks: Peaks
    feasible: FloatArray

    @property
    def energy_round_trip(self) -> Real:
        """Forward plus return move, J."""
        return self.energy_one_way + self.energy_return


def report(axis: AxisModel, move: Move) -> MoveReport:
    """Evaluate ``move`` on ``axis``: energies, peak torque and speed, feasibility."""
    peaks = motor_peaks(axis, move)
    return MoveReport(
        move=move,
        energy_one_way=move_energy(move_coefficients(axis, 1), move),
        energy_return=move_energy(move_coefficients(axis, -1), move),
        peaks=peaks,
        feasible=peaks.feasible(axis),
    )
