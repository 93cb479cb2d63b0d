"""A machine's DC bus over its cycle, exactly: each axis's power, their sum, the capacitor.

Axis ``k``'s motor takes ``p_k = e i`` (:func:`servo_energy.piecewise.torque_along` while it
moves, ``R (tau_hold / Kt)^2`` while it holds its load); its inverter draws ``d_k = p_k / eta_k``
from the bus while ``p_k > 0`` and returns ``d_k = eta_k p_k`` while ``p_k < 0``.  The bus carries
``P = sum_k d_k``.  Behind a diode rectifier the capacitor's usable energy ``E`` (above the supply
level, at most ``E_max = C (V_on^2 - V_s^2) / 2``) is the only state::

    dE/dt = -P          while 0 < E < E_max, or while P pushes it back inside
    grid    = P         where E = 0 and P > 0    (the rectifier supplies)
    chopper = -P        where E = E_max, P < 0   (the PWM chopper burns)

Behind a regenerative supply ``grid = P / eta_s`` while ``P > 0`` and ``eta_s P`` while ``P < 0``.

Exact to rounding: the cycle is cut wherever some ``d_k`` is not smooth (each move's pieces of
one sign of ``F``, ``i`` and ``e``, :func:`~servo_energy.piecewise.piece_bounds`, its start and
end, and ``MOVE_SUBDIVISIONS`` equal parts of it).  On each segment ``P`` is a Chebyshev
interpolant on ``NODES`` first-kind nodes, halved until its last coefficients fall below
``TAIL`` of the largest power (exact for the polynomial laws; converged for the cycloid's
trigonometric terms and the optimal law's ``sinh``) or to the rounding noise of ``P`` itself
(:func:`unconverged`).  Its real roots (companion-matrix eigenvalues) cut it into pieces of one
sign, integrated by the interpolant's antiderivative; the capacitor's level is a running sum over
those pieces, clipped at empty and full (its second cycle from
:func:`~servo_energy.regeneration.steady_start` is the periodic steady state), and the instants
it empties or fills are roots of the antiderivative (safeguarded Newton).  The peak grid power is
the interpolant's largest value where the rectifier supplies.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as cheb

from ._types import BoolArray, FloatArray, Real
from .laws import Move
from .machine import MachineBus
from .machine_cycle import MachineCycle, Schedule
from .piecewise import holding_torque, piece_bounds, resting_power, torque_along
from .plant import AxisModel
from .regeneration import steady_start

__all__ = [
    "AxisEnergy",
    "AxisTimeline",
    "BusCycle",
    "BusPower",
    "PlacedMove",
    "bus_cycle",
    "chopper_free_capacity",
    "placed_moves",
    "timelines",
]

NODES = 24
"""Chebyshev nodes per segment: degree 23."""

TAIL = 1e-13
"""A segment is halved while its last three coefficients exceed this fraction of the peak |P|."""

MAX_HALVINGS = 24
"""Halvings of a segment at most (a 2^-24 part of it)."""

NOISE = 1e-10
"""Coefficients below this fraction of a segment's largest ``|P|`` that no longer decay are the
rounding noise of evaluating ``P``: halving cannot lower them."""

MOVE_SUBDIVISIONS = 8
"""Equal parts every move is cut into at least (the cycloid's terms span a quarter period each)."""

_THETA = np.pi * (np.arange(NODES) + 0.5) / NODES
_NODES = np.cos(_THETA)
_TO_COEFFICIENTS = (2.0 / NODES) * np.cos(np.outer(np.arange(NODES), _THETA))
_TO_COEFFICIENTS[0] *= 0.5
_INTEGRAL = _TO_COEFFICIENTS.T @ np.array([2.0 / (1.0 - k * k) if k % 2 == 0 else 0.0 for k in range(NODES)])
"""Weights of the node values giving the interpolant's integral over [-1, 1] (Fejer's first rule)."""


def inverter_dc_power(power: FloatArray, efficiency: Real) -> FloatArray:
    """What a converter of ``efficiency`` takes from its DC side for ``power`` on its other side:
    ``p / eta`` while ``p > 0``, ``eta p`` while ``p < 0``, W (or J: it is linear on each sign)."""
    dc: FloatArray = np.where(power > 0.0, power / efficiency, power * efficiency)
    return dc


def unconverged(values: FloatArray, coefficients: FloatArray, scale: FloatArray | float) -> BoolArray:
    """The segments (every axis but the last of ``values``, W, and their Chebyshev
    ``coefficients``) still to be halved: the tail ``max |c_21..c_23|`` exceeds ``TAIL * scale``
    (``scale``: the largest ``|P|``, broadcast against the segments), unless it is noise: at least
    a tenth of ``max |c_12..c_20|`` (the series stopped decaying) with those below ``NOISE`` of
    the segment's own largest ``|P|``.  (Without that exception a segment whose evaluation is
    noisier than ``TAIL`` doubles at every halving: 2^24 parts.)"""
    tail = np.max(np.abs(coefficients[..., -3:]), axis=-1)
    band = np.max(np.abs(coefficients[..., NODES // 2 : -3]), axis=-1)
    noise = (tail >= 0.1 * band) & (band <= NOISE * np.max(np.abs(values), axis=-1))
    result: BoolArray = (tail > TAIL * scale) & ~noise
    return result


def node_times(a: FloatArray, b: FloatArray) -> FloatArray:
    """The interpolation nodes of every segment ``[a, b]`` (leading axes), s: (..., NODES)."""
    times: FloatArray = (0.5 * (a + b))[..., None] + (0.5 * (b - a))[..., None] * _NODES
    return times


@dataclass(frozen=True)
class PlacedMove:
    """A move of one axis placed in the cycle: the law over ``|L|``, its sign, its origin (m or rad)
    and its start (s)."""

    move: Move
    direction: int
    origin: float
    start: float

    @property
    def end(self) -> float:
        """start + T, s."""
        return self.start + float(self.move.duration)


class AxisTimeline:
    """One axis over one cycle: its moves in time order, resting (holding its load) between them."""

    def __init__(
        self,
        name: str,
        axis: AxisModel,
        inverter_efficiency: float,
        moves: Sequence[PlacedMove],
    ) -> None:
        self.name, self.axis, self.efficiency = name, axis, inverter_efficiency
        self.moves = tuple(sorted(moves, key=lambda m: m.start))
        first = self.moves[0].origin if self.moves else 0.0
        positions = [first] + [m.origin + m.direction * float(m.move.distance) for m in self.moves]
        self.hold_torques = np.array([float(holding_torque(axis, q)) for q in positions])
        self.holds = resting_power(axis, self.hold_torques)

    def motor_power(self, t: FloatArray) -> FloatArray:
        """``p = e i`` at the times ``t`` in [0, period], W."""
        return self._along(t, "power", self.holds)

    def motor_torque(self, t: FloatArray) -> FloatArray:
        """``tau`` at the times ``t`` in [0, period], N m (holding: ``Kr G(q) / eta``)."""
        return self._along(t, "torque", self.hold_torques)

    def _along(self, t: FloatArray, name: str, resting: FloatArray) -> FloatArray:
        """``name`` of :class:`~servo_energy.piecewise.Forces` while moving, ``resting`` per rest."""
        ends = np.array([m.end for m in self.moves])
        values: FloatArray = resting[np.searchsorted(ends, t, side="right")]
        for placed in self.moves:
            inside = (t >= placed.start) & (t < placed.end)
            if np.any(inside):
                local = t[inside] - placed.start
                forces = torque_along(self.axis, placed.move, placed.direction, local, placed.origin)
                values[inside] = getattr(forces, name)
        return values

    def dc_power(self, t: FloatArray) -> FloatArray:
        """What the inverter draws from the bus: ``p / eta`` motoring, ``eta p`` generating, W."""
        return inverter_dc_power(self.motor_power(t), self.efficiency)

    def breakpoints(self) -> list[float]:
        """Times where ``p`` may not be smooth, and each move's equal parts, s."""
        times: list[float] = []
        for placed in self.moves:
            times += list(placed.start + _move_breakpoints(self.axis, placed))
        return times


_BREAKPOINTS: dict[tuple[object, ...], FloatArray] = {}
_CACHED_MOVES = 4096


def _move_breakpoints(axis: AxisModel, placed: PlacedMove) -> FloatArray:
    """A move's piece bounds and equal parts from its own start, s (cached: a schedule search
    shifts the same moves about)."""
    move = placed.move
    key = (
        axis,
        move.law.name,
        move.distance,
        move.duration,
        move.t1,
        move.t3,
        placed.direction,
        placed.origin,
    )
    if key not in _BREAKPOINTS:
        if len(_BREAKPOINTS) >= _CACHED_MOVES:
            _BREAKPOINTS.clear()
        a, b = piece_bounds(axis, move, placed.direction, placed.origin)
        parts = np.linspace(0.0, 1.0, MOVE_SUBDIVISIONS + 1) * float(move.duration)
        _BREAKPOINTS[key] = np.concatenate([a, b, parts])
    return _BREAKPOINTS[key]


def placed_moves(cycle: MachineCycle, schedule: Schedule) -> list[PlacedMove]:
    """Every move of ``cycle`` at ``schedule`` (1-D: one schedule), in the cycle's order, each from
    where its axis stands after its moves before it."""
    models = [spec.model() for spec in cycle.machine.axes]
    position = [0.0] * len(models)
    placed = []
    for k, move in enumerate(cycle.moves):
        model = models[move.axis]
        law = move.move(float(schedule.durations[k]), model)
        placed.append(PlacedMove(law, move.direction, position[move.axis], float(schedule.starts[k])))
        position[move.axis] += move.distance
    return placed


def timelines(cycle: MachineCycle, schedule: Schedule) -> list[AxisTimeline]:
    """Every axis of ``cycle``'s machine with its moves at ``schedule`` (1-D: one schedule)."""
    placed = placed_moves(cycle, schedule)
    return [
        AxisTimeline(
            spec.name,
            spec.model(),
            spec.inverter_efficiency,
            [placed[j] for j in cycle.moves_of(k)],
        )
        for k, spec in enumerate(cycle.machine.axes)
    ]


@dataclass(frozen=True)
class BusPower:
    """The bus power over one cycle as Chebyshev interpolants on segments ``[a, b]`` (s, W)."""

    a: FloatArray
    b: FloatArray
    coefficients: FloatArray  # (segments, NODES)
    scale: float  # the largest |P| at the nodes, W

    def cumulative(self, t: FloatArray) -> FloatArray:
        """``int_0^t P dt`` at the times ``t`` in [0, period], J."""
        half = 0.5 * (self.b - self.a)
        antiderivatives = [cheb.chebint(c, lbnd=-1.0) for c in self.coefficients]
        whole = np.array([h * cheb.chebval(1.0, w) for h, w in zip(half, antiderivatives, strict=True)])
        before = np.concatenate([[0.0], np.cumsum(whole)])
        k = np.clip(np.searchsorted(self.b, t, side="left"), 0, len(self.b) - 1)
        x = np.clip((2.0 * t - self.a[k] - self.b[k]) / (self.b[k] - self.a[k]), -1.0, 1.0)
        partial = np.array(
            [half[j] * cheb.chebval(xj, antiderivatives[j]) for xj, j in zip(x, k, strict=True)]
        )
        total: FloatArray = before[k] + partial
        return total


@dataclass(frozen=True)
class AxisEnergy:
    """One axis over one cycle, J: its motor's net ``int p`` and consumed ``int max(p, 0)``, the DC
    energy ``int d`` its inverter takes from the bus, and its RMS torque over the cycle
    ``sqrt(int tau^2 dt / period)``, N m (what its motor's rated torque bounds)."""

    name: str
    motor: float
    consumed: float
    dc: float
    rms_torque: float


@dataclass(frozen=True)
class BusCycle:
    """The bus over one cycle (J per cycle, W): the steady state, or the mean of ``cycles`` from empty.

    Attributes
    ----------
    grid : float              energy from the grid (behind a regenerative supply: drawn - returned), J
    returned : float          energy returned to the grid (regenerative supply), J
    chopper : float           energy burnt in the chopper, J
    load : float              ``int P dt``: what the inverters take from the bus, J
    stored : float            the capacitor's usable energy at the cycle's start, J
    stored_end : float        ... at its end (the last cycle's), J
    peak_grid_power : float   largest grid power, W
    peak_chopper_power : float  largest chopper power, W
    axes : tuple              each axis's :class:`AxisEnergy`
    levels : FloatArray       (time s, stored J) at every piece's end and every instant the
                              capacitor empties or fills, in the last cycle (0 behind a
                              regenerative supply)
    cycles : int              cycles the means are over (1 in the steady state)
    """

    grid: float
    returned: float
    chopper: float
    load: float
    stored: float
    stored_end: float
    peak_grid_power: float
    peak_chopper_power: float
    axes: tuple[AxisEnergy, ...]
    levels: FloatArray
    cycles: int

    @property
    def balance_residual(self) -> float:
        """``grid - chopper - load - (stored_end - stored) / cycles`` (J): 0 to rounding."""
        return self.grid - self.chopper - self.load - (self.stored_end - self.stored) / self.cycles

    def objective(self, name: str) -> float:
        """The grid energy (J), the chopper energy (J) or the peak grid power (W)."""
        return {"grid": self.grid, "chopper": self.chopper, "peak": self.peak_grid_power}[name]


def cycle_cuts(axes: Sequence[AxisTimeline], period: float) -> FloatArray:
    """0, ``period`` and every axis's breakpoints in between, sorted, s; cuts closer than 1e-12 of
    the period merged (the segments ``P`` is interpolated on before any halving)."""
    times = np.clip([0.0, period, *(t for axis in axes for t in axis.breakpoints())], 0.0, period)
    unique = np.unique(times)
    cuts: FloatArray = unique[np.concatenate([[True], np.diff(unique) > 1e-12 * period])]
    cuts[-1] = period
    return cuts


def bus_power(axes: Sequence[AxisTimeline], period: float) -> BusPower:
    """Cut the cycle into segments on which ``P`` is smooth and interpolate it to rounding."""
    cuts = cycle_cuts(axes, period)
    a, b = cuts[:-1], cuts[1:]
    for halvings in range(MAX_HALVINGS + 1):
        values = _bus_values(axes, a, b)
        coefficients = values @ _TO_COEFFICIENTS.T
        scale = float(np.max(np.abs(values))) or 1.0
        halve = unconverged(values, coefficients, scale)
        if halvings == MAX_HALVINGS or not np.any(halve):
            break  # the segments a, b are those the coefficients were computed on
        middle = 0.5 * (a + b)
        a = np.sort(np.concatenate([a, middle[halve]]))
        b = np.sort(np.concatenate([b, middle[halve]]))
    return BusPower(a, b, coefficients, scale)


def _bus_values(axes: Sequence[AxisTimeline], a: FloatArray, b: FloatArray) -> FloatArray:
    """``P`` at each segment's nodes, (segments, NODES), W."""
    t = node_times(a, b)
    total: FloatArray = sum((axis.dc_power(t.ravel()) for axis in axes), np.zeros(t.size)).reshape(t.shape)
    return total


def _axis_energies(axes: Sequence[AxisTimeline], power: BusPower) -> tuple[AxisEnergy, ...]:
    """Each axis's integrals on the bus's segments (on each, ``p_k`` has one sign)."""
    t = node_times(power.a, power.b)
    half = 0.5 * (power.b - power.a)
    out = []
    period = float(power.b[-1])
    for axis in axes:
        p = axis.motor_power(t.ravel()).reshape(t.shape)
        d = inverter_dc_power(p, axis.efficiency)
        motor, dc = half * (p @ _INTEGRAL), half * (d @ _INTEGRAL)
        squared = float(np.sum(half * (axis.motor_torque(t.ravel()).reshape(t.shape) ** 2 @ _INTEGRAL)))
        consumed = float(np.sum(np.maximum(motor, 0.0)))
        rms = math.sqrt(squared / period)
        out.append(AxisEnergy(axis.name, float(np.sum(motor)), consumed, float(np.sum(dc)), rms))
    return tuple(out)


@dataclass(frozen=True)
class _Piece:
    """A part of one segment where ``P`` has one sign: its segment, [x0, x1] in [-1, 1], energy (J)."""

    segment: int
    x0: float
    x1: float
    energy: float
    end_time: float


def _pieces(power: BusPower) -> list[_Piece]:
    """The cycle's pieces of one sign of ``P``, in time order."""
    pieces = []
    for k, c in enumerate(power.coefficients):
        trimmed = _trim(c, power.scale)
        edges = [-1.0, *_roots_inside(trimmed, -1.0, 1.0), 1.0]
        antiderivative = cheb.chebint(trimmed, lbnd=-1.0)
        values = cheb.chebval(np.array(edges), antiderivative)
        half = 0.5 * (power.b[k] - power.a[k])
        for j in range(len(edges) - 1):
            end = power.a[k] + half * (edges[j + 1] + 1.0)
            pieces.append(
                _Piece(k, edges[j], edges[j + 1], float(half * (values[j + 1] - values[j])), float(end))
            )
    return pieces


def _trim(c: FloatArray, scale: float) -> FloatArray:
    """The coefficients without a tail below rounding (at least degree 0)."""
    big = np.nonzero(np.abs(c) > 1e-15 * scale)[0]
    trimmed: FloatArray = c[: (big[-1] + 1 if len(big) else 1)]
    return trimmed


def _roots_inside(c: FloatArray, lo: float, hi: float) -> list[float]:
    """Real roots of the Chebyshev series ``c`` strictly inside (lo, hi), sorted, Newton-polished."""
    if len(c) < 2:
        return []
    roots = cheb.chebroots(c)
    real = np.real(roots[np.abs(np.imag(roots)) <= 1e-7 * (1.0 + np.abs(roots))])
    derivative = cheb.chebder(c)
    for _ in range(3):
        slope = cheb.chebval(real, derivative)
        step = np.where(slope != 0.0, cheb.chebval(real, c) / np.where(slope != 0.0, slope, 1.0), 0.0)
        real = real - step
    inside = real[(real > lo) & (real < hi)]
    return sorted(set(np.round(inside, 15).tolist()))


def _largest(c: FloatArray, lo: float, hi: float) -> float:
    """The largest value of the series ``c`` on [lo, hi]."""
    slope: FloatArray = np.asarray(cheb.chebder(c), dtype=float)
    candidates = [lo, hi, *_roots_inside(slope, lo, hi)] if len(c) > 1 else [lo, hi]
    return float(np.max(cheb.chebval(np.array(candidates), c)))


def _crossing(c: FloatArray, half: float, x0: float, x1: float, energy: float) -> float:
    """``x`` in [x0, x1] where ``half int_x0^x P = energy`` (``P`` of one sign there): safeguarded Newton."""
    antiderivative = cheb.chebint(c, lbnd=-1.0)
    base = float(cheb.chebval(x0, antiderivative))

    def residual(x: float) -> float:
        return float(half * (cheb.chebval(x, antiderivative) - base) - energy)

    lo, hi = x0, x1
    rising = residual(hi) > 0.0
    x = x0 + (x1 - x0) * energy / (half * (float(cheb.chebval(x1, antiderivative)) - base))
    for _ in range(60):
        x = min(max(x, lo), hi)
        r = residual(x)
        if (r > 0.0) == rising:
            hi = x
        else:
            lo = x
        slope = half * float(cheb.chebval(x, c))
        newton = x - r / slope if slope != 0.0 else 0.5 * (lo + hi)
        x = newton if lo < newton < hi else 0.5 * (lo + hi)
        if hi - lo <= 4e-16 * max(1.0, abs(x)):
            break
    return x


@dataclass
class _Pass:
    grid: float = 0.0
    chopper: float = 0.0
    peak_grid: float = 0.0
    peak_chopper: float = 0.0


def _scan(
    power: BusPower, pieces: list[_Piece], capacity: float, stored: float
) -> tuple[_Pass, float, list[tuple[float, float]]]:
    """One cycle of the capacitor from ``stored`` J: the energies, the peaks, and the level after
    each piece and at each instant it empties (0) or fills (``capacity``), in time order."""
    result, levels = _Pass(), []
    for piece in pieces:
        c = _trim(power.coefficients[piece.segment], power.scale)
        a, half = power.a[piece.segment], 0.5 * (power.b[piece.segment] - power.a[piece.segment])
        if piece.energy > 0.0:
            if stored >= piece.energy:
                stored -= piece.energy
            else:
                x = _crossing(c, half, piece.x0, piece.x1, stored) if stored > 0.0 else piece.x0
                if stored > 0.0:
                    levels.append((float(a + half * (x + 1.0)), 0.0))  # it empties here
                result.grid += piece.energy - stored
                result.peak_grid = max(result.peak_grid, _largest(c, x, piece.x1))
                stored = 0.0
        elif piece.energy < 0.0:
            room = capacity - stored
            if room >= -piece.energy:
                stored -= piece.energy
            else:
                x = _crossing(c, half, piece.x0, piece.x1, -room) if room > 0.0 else piece.x0
                if room > 0.0:
                    levels.append((float(a + half * (x + 1.0)), capacity))  # it fills here
                result.chopper += -piece.energy - room
                result.peak_chopper = max(result.peak_chopper, _largest(-c, x, piece.x1))
                stored = capacity
        levels.append((piece.end_time, stored))
    return result, stored, levels


def bus_cycle(cycle: MachineCycle, schedule: Schedule, cycles: int | None = None) -> BusCycle:
    """The bus of ``cycle`` at ``schedule``: per cycle in the periodic steady state, or the mean of
    ``cycles`` cycles from an empty capacitor (as co-simulated)."""
    axes = timelines(cycle, schedule)
    return evaluate(axes, cycle.period, cycle.machine.bus, cycles)


def chopper_free_capacity(cycle: MachineCycle, schedule: Schedule) -> float:
    """The least usable capacitor energy ``E_max`` (J) at which ``schedule`` burns nothing in the
    chopper in the steady state: the largest rise of the level ``-int P dt`` above its running
    minimum over two cycles (a capacitor that never fills and empties where it must); infinite
    where the cycle regenerates more than it draws."""
    power = bus_power(timelines(cycle, schedule), cycle.period)
    energies = np.array([p.energy for p in _pieces(power)])
    if np.sum(energies) < 0.0:
        return math.inf
    level = np.concatenate([[0.0], np.cumsum(-np.concatenate([energies, energies]))])
    return float(np.max(level - np.minimum.accumulate(level)))


def evaluate(
    axes: Sequence[AxisTimeline], period: float, bus: MachineBus, cycles: int | None = None
) -> BusCycle:
    """The bus of ``axes`` over one ``period`` (see :func:`bus_cycle`)."""
    power = bus_power(axes, period)
    pieces = _pieces(power)
    energies = np.array([p.energy for p in pieces])
    load = float(np.sum(energies))
    axis_energies = _axis_energies(axes, power)
    if bus.supply == "regenerative":
        eta = bus.supply_efficiency
        drawn, returned = (
            float(np.sum(np.maximum(energies, 0.0))) / eta,
            float(np.sum(np.maximum(-energies, 0.0))) * eta,
        )
        peak = max(
            (
                _largest(_trim(power.coefficients[p.segment], power.scale), p.x0, p.x1)
                for p in pieces
                if p.energy > 0
            ),
            default=0.0,
        )
        ends = [(p.end_time, 0.0) for p in pieces]
        return BusCycle(
            drawn - returned, returned, 0.0, load, 0.0, 0.0, peak / eta, 0.0, axis_energies, np.array(ends), 1
        )
    capacity = bus.storable_energy
    if cycles is None:  # the second cycle from steady_start is the steady state (see it)
        start = _scan(power, pieces, capacity, float(steady_start(load, capacity)))[1]
        result, stored, levels = _scan(power, pieces, capacity, start)
        return BusCycle(
            result.grid,
            0.0,
            result.chopper,
            load,
            start,
            stored,
            result.peak_grid,
            result.peak_chopper,
            axis_energies,
            np.array(levels),
            1,
        )
    stored, totals = 0.0, _Pass()
    for _ in range(cycles):
        result, stored, levels = _scan(power, pieces, capacity, stored)
        totals.grid += result.grid
        totals.chopper += result.chopper
        totals.peak_grid = max(totals.peak_grid, result.peak_grid)
        totals.peak_chopper = max(totals.peak_chopper, result.peak_chopper)
    return BusCycle(
        totals.grid / cycles,
        0.0,
        totals.chopper / cycles,
        load,
        0.0,
        stored,
        totals.peak_grid,
        totals.peak_chopper,
        axis_energies,
        np.array(levels),
        cycles,
    )
