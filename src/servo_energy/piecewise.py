"""Piecewise-exact energy of a move: lossy transmission, unbalanced gravity, the sign of the power.

The paper's closed form (:mod:`servo_energy.coefficients`) needs ``eta = 1`` and a constant
load force.  In general (the loss law of :class:`~servo_energy.plant.AxisModel`)::

    F(t)   = M a + f_v v + F_c + d G(q)                  along the move (d = +1 forward, -1 return)
    tau(t) = (j / Kr) a + Kr g F,   g = 1/eta (F >= 0) | eta (F < 0)
    i = tau / Kt,   e = R i + (Ke / Kr) v,   p = e i

With a constant ``G``, each of ``F``, ``i`` (per branch ``g``) and ``e`` is ``J a + b v + c`` for
some ``J``, ``b``, ``c``, whose stationary points the law gives in closed form
(:meth:`~servo_energy.laws.MotionLaw.critical_times`).  Cut at those points and at the phase
edges, each is monotone on every interval, so it has at most one root there, found by the
Illinois method: the root of ``F`` (where ``g`` switches), then those of ``i`` and ``e`` on
either side of it.  ``p = e i`` has one sign on each piece between them, which is what the
regeneration policies need (:mod:`servo_energy.regeneration`), and a smooth integrand,
integrated by ``NODES``-point Gauss-Legendre quadrature: exact for the polynomial laws (the
integrand is a polynomial of degree < 2 NODES), converged to rounding for the cycloid, and for
the optimal law on the intervals its ``quadrature_cuts`` ask for (its ``sinh`` boundary layers).

With an unbalanced rotary load ``G(q) = U cos(q + phi)`` is not of that form: each phase is
then also cut into equal intervals (``SUBDIVISIONS`` at least, one per ``UNBALANCE_STEP`` rad
of the move), and a sign excursion of ``F``, ``i`` or ``e`` that begins and ends inside one of
them is not seen (its energy is of the order of its width cubed); the quadrature of those
terms converges to better than 1e-12 relative (tests/test_piecewise.py doubles it).

The trapezoid under a constant gravity needs none of this: per phase ``a`` is constant and ``v``
linear, so ``F``, ``i`` and ``e`` are linear in t and every root and integral is explicit
(:func:`trapezoid_profile`, about 70 times faster); the cycloid's are trigonometric, with
elementary integrals (:func:`cycloid_profile`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import NDArray

from ._types import FloatArray, Real
from .laws import Cycloidal, Move, Trapezoidal
from .plant import AxisModel

__all__ = [
    "NODES",
    "SUBDIVISIONS",
    "MoveProfile",
    "holding_torque",
    "consumed_energy",
    "move_profile",
    "piece_bounds",
    "resting_power",
    "regenerated_energy",
    "sweep_shape",
    "torque_along",
    "cycloid_profile",
    "trapezoid_profile",
]

SUBDIVISIONS = 4
"""Equal intervals per phase at least where gravity depends on position (an unbalanced rotary load);
more where the load turns far: one per ``UNBALANCE_STEP`` of the move's distance."""

UNBALANCE_STEP = 0.25
"""rad of load rotation per quadrature interval where gravity is ``U cos(q + phi)``."""

MAX_SUBDIVISIONS = 256
"""The most equal intervals per phase (a 64 rad move)."""

NODES = 8
"""Gauss-Legendre nodes per piece: exact for polynomial integrands of degree < 16."""

ROOT_ITERATIONS = 16
"""Illinois steps per root: the bracket's estimate converges super-linearly (a root's error
enters the energy squared, as the integrand vanishes there)."""

PEAK_STEPS = 4
"""Parabolic steps refining an unbalanced move's largest sampled ``|tau|`` to its maximum (each
roughly squares the bracket's relative error)."""

_X, _W = np.polynomial.legendre.leggauss(NODES)


@dataclass(frozen=True)
class Forces:
    """Load force ``F`` (N or N m), motor torque ``tau`` (N m), current ``i`` (A), voltage ``e`` (V)."""

    force: FloatArray
    torque: FloatArray
    current: FloatArray
    voltage: FloatArray

    @property
    def power(self) -> FloatArray:
        """``p = e i``, W."""
        power: FloatArray = self.voltage * self.current
        return power


def torque_along(
    axis: AxisModel, move: Move, direction: int, t: FloatArray, origin: Real | None = None
) -> Forces:
    """``F``, ``tau`` and ``p`` of the move in its own forward coordinate at times ``t`` (leading axes).

    The load is at ``origin + direction q*(t)``; by default the forward move starts at 0 and
    the return move at ``L``."""
    kin = move.at_time(t)
    start = (0.0 if direction > 0 else move.distance) if origin is None else origin
    position = np.asarray(start) + direction * kin.q
    force = axis.load_inertia * kin.a + axis.viscous * kin.v + axis.resisting_force
    force = force + direction * axis.gravity(position)
    eta = np.asarray(axis.efficiency, dtype=float)
    factor = np.where(force >= 0.0, 1.0 / eta, eta)
    kr = np.asarray(axis.ratio)
    torque = axis.motor_inertia / kr * kin.a + kr * factor * force
    current = torque / axis.torque_constant
    voltage = axis.resistance * current + axis.back_emf_constant / kr * kin.v
    return Forces(force=force, torque=torque, current=current, voltage=voltage)


def holding_torque(axis: AxisModel, position: Real) -> FloatArray:
    """Motor torque holding the load at rest at ``position``: ``Kr G(q) / eta`` (N m; F qd = 0 >= 0)."""
    torque: FloatArray = np.asarray(axis.ratio) * axis.gravity(position) / np.asarray(axis.efficiency)
    return torque


def resting_power(axis: AxisModel, torque: Real) -> FloatArray:
    """``p = e i = R (tau / Kt)^2``: what the motor takes holding ``torque`` at rest, W."""
    power: FloatArray = axis.resistance * (np.asarray(torque) / axis.torque_constant) ** 2
    return power


@dataclass(frozen=True)
class MoveProfile:
    """A move cut into pieces of one sign of power.

    Attributes
    ----------
    energies : FloatArray        signed energy of each piece, in time order (leading axis), J
    torque_squared : FloatArray  ``int tau^2 dt`` over the move, N^2 m^2 s
    peak_torque : FloatArray     largest ``|tau|`` over the move, N m
    """

    energies: FloatArray
    torque_squared: FloatArray
    peak_torque: FloatArray

    @property
    def consumed(self) -> FloatArray:
        """``int max(p, 0) dt``, J."""
        return consumed_energy(self.energies)

    @property
    def regenerated(self) -> FloatArray:
        """``int max(-p, 0) dt``, J (>= 0)."""
        return regenerated_energy(self.energies)


def consumed_energy(pieces: FloatArray) -> FloatArray:
    """The positive pieces' sum (leading axis): ``int max(p, 0) dt``, J."""
    total: FloatArray = np.sum(np.maximum(pieces, 0.0), axis=0)
    return total


def regenerated_energy(pieces: FloatArray) -> FloatArray:
    """The negative pieces' sum, counted positive: ``int max(-p, 0) dt``, J."""
    total: FloatArray = np.sum(np.maximum(-pieces, 0.0), axis=0)
    return total


def sweep_shape(axis: AxisModel, *values: Real | tuple[int, ...]) -> tuple[int, ...]:
    """The broadcast shape of a sweep: the axis's fields and ``values`` (a move's shape or arrays)."""
    shapes = [v if isinstance(v, tuple) else np.shape(v) for v in values]
    return np.broadcast_shapes(*shapes, *(np.shape(v) for v in vars(axis).values() if v is not None))


def move_profile(axis: AxisModel, move: Move, direction: int) -> MoveProfile:
    """Cut ``move`` (forward: ``direction = +1``, return: ``-1``) into pieces and integrate them.

    The trapezoid and the cycloid under a constant gravity take their closed forms
    (:func:`trapezoid_profile`, :func:`cycloid_profile`)."""
    if not axis.unbalanced:
        if isinstance(move.law, Trapezoidal):
            return trapezoid_profile(axis, move, direction)
        if isinstance(move.law, Cycloidal):
            return cycloid_profile(axis, move, direction)
    shape = sweep_shape(axis, move.shape)
    a, b = piece_bounds(axis, move, direction)
    half, middle = 0.5 * (b - a), 0.5 * (a + b)
    spread = (slice(None),) + (None,) * (1 + len(shape))
    nodes = middle[None] + half[None] * _X[spread]
    at_nodes = torque_along(axis, move, direction, nodes.reshape((-1, *shape)))
    power_nodes = at_nodes.power.reshape(nodes.shape)
    torque_nodes = at_nodes.torque.reshape(nodes.shape)
    energies = half * np.sum(_W[spread] * power_nodes, axis=0)
    torque_squared = np.sum(half * np.sum(_W[spread] * torque_nodes**2, axis=0), axis=0)
    at_ends = torque_along(axis, move, direction, np.concatenate([a, b])).torque
    pieces = len(a)
    times = np.concatenate([a[None], nodes, b[None]])
    torques = np.concatenate([at_ends[None, :pieces], torque_nodes, at_ends[None, pieces:]])
    peak = _peak_torque(axis, move, direction, times, torques)
    return MoveProfile(energies=energies, torque_squared=torque_squared, peak_torque=peak)


def _peak_torque(
    axis: AxisModel, move: Move, direction: int, times: FloatArray, torques: FloatArray
) -> FloatArray:
    """Largest ``|tau|`` over the move, N m, from each piece's samples in time order (its start,
    its quadrature nodes, its end: ``times`` in s and ``torques`` in N m, shaped (samples,
    pieces, *sweep)).

    With a constant gravity the pieces' ends hold every extremum of ``tau``.  With an unbalance
    a maximum can lie inside a piece: each piece's largest sample is refined by ``PEAK_STEPS``
    steps of parabolic interpolation, ``x = x1 - (1/2) [(x1-x0)^2 (f1-f2) - (x1-x2)^2 (f1-f0)] /
    [(x1-x0) (f1-f2) - (x1-x2) (f1-f0)]``, in a bracket around it within its piece, where
    ``|tau|`` is smooth (``tau`` keeps its sign on a piece).  Every piece, not only the one with
    the largest sample: two humps of ``|tau|`` of nearly one height may swap places when refined.
    The result is never below a sample."""
    values = np.abs(torques)
    peak: FloatArray = np.max(values, axis=(0, 1))
    if not axis.unbalanced:
        return peak
    samples = values.shape[0]
    times = np.broadcast_to(times, values.shape)
    centre = np.clip(np.argmax(values, axis=0), 1, samples - 2)  # each piece's, (pieces, *sweep)

    def around(array: FloatArray, offset: int) -> FloatArray:
        taken: FloatArray = np.take_along_axis(array, (centre + offset)[None], axis=0)[0]
        return taken

    x0, x1, x2 = (around(times, d) for d in (-1, 0, 1))
    f0, f1, f2 = (around(values, d) for d in (-1, 0, 1))
    for _ in range(PEAK_STEPS):
        numerator = (x1 - x0) ** 2 * (f1 - f2) - (x1 - x2) ** 2 * (f1 - f0)
        denominator = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0)
        safe = denominator != 0.0
        x = x1 - 0.5 * numerator / np.where(safe, denominator, 1.0)
        x = np.clip(np.where(safe, x, x1), x0, x2)
        f = np.abs(torque_along(axis, move, direction, x).torque)
        peak = np.maximum(peak, np.max(f, axis=0))
        # keep the largest value in the middle of the bracket
        better, left = f > f1, x < x1
        x0, f0, x2, f2 = (
            np.where(better, np.where(left, x0, x1), np.where(left, x, x0)),
            np.where(better, np.where(left, f0, f1), np.where(left, f, f0)),
            np.where(better, np.where(left, x1, x2), np.where(left, x2, x)),
            np.where(better, np.where(left, f1, f2), np.where(left, f2, f)),
        )
        x1, f1 = np.where(better, x, x1), np.where(better, f, f1)
    return peak


def piece_bounds(
    axis: AxisModel, move: Move, direction: int, origin: Real | None = None
) -> tuple[FloatArray, FloatArray]:
    """``(start, end)`` of each piece of the move (leading axis, time order, s from the move's start).

    Cut at the law's critical times and phase edges, then at the roots of ``F`` (where the lossy
    transmission's factor switches) and of ``i`` and ``e``: on each piece ``F``, ``i`` and
    ``e`` keep their signs, so ``p = e i`` has one sign and every term is smooth.  A root that
    does not exist gives an empty piece.  ``origin``: see :func:`torque_along`."""
    shape = sweep_shape(axis, move.shape)
    cuts = _cut_times(axis, move, shape)
    lo, hi = cuts[:-1], cuts[1:]

    def root(name: str, a: FloatArray, b: FloatArray) -> FloatArray:
        return _root(lambda t: getattr(torque_along(axis, move, direction, t, origin), name), a, b)

    lossy = not np.all(np.asarray(axis.efficiency) == 1.0)
    switch = root("force", lo, hi) if lossy else hi
    bounds = []
    for a, b in ((lo, switch), (switch, hi)) if lossy else ((lo, hi),):
        first, second = root("current", a, b), root("voltage", a, b)
        bounds += [a, np.minimum(first, second), np.maximum(first, second)]
    starts = np.stack(bounds)  # (pieces per interval, intervals, ...)
    ends = np.concatenate([starts[1:], hi[None]])
    return starts.swapaxes(0, 1).reshape((-1, *shape)), ends.swapaxes(0, 1).reshape((-1, *shape))


def trapezoid_profile(axis: AxisModel, move: Move, direction: int) -> MoveProfile:
    """The trapezoid's pieces in closed form (a constant gravity): per phase ``a`` is constant and
    ``v`` linear, so ``F``, ``tau``, ``i`` and ``e`` are linear in t, their roots explicit, and
    ``int e i dt`` and ``int tau^2 dt`` over each piece the integrals of quadratics."""
    shape = sweep_shape(axis, move.shape)
    t1, t3, duration = (
        np.broadcast_to(np.asarray(x, dtype=float), shape) for x in (move.t1, move.t3, move.duration)
    )
    top = np.broadcast_to(np.asarray(Trapezoidal.cruise_speed(move), dtype=float), shape)
    kr, eta = np.asarray(axis.ratio), np.asarray(axis.efficiency)
    rotor = axis.motor_inertia / kr
    constant = axis.resisting_force + direction * axis.gravity_force
    phases = (
        (np.zeros(shape), t1, np.zeros(shape), top / t1),
        (t1, duration - t3, top, np.zeros(shape)),
        (duration - t3, duration, top, -top / t3),
    )
    energies, torque_squared, peak = [], np.zeros(shape), np.zeros(shape)
    for start, end, v0, a in phases:
        force0 = axis.load_inertia * a + axis.viscous * v0 + constant  # F(t) = force0 + force1 (t - start)
        force1 = axis.viscous * a
        switch = _linear_root(force0, force1, start, end)
        for lo, hi in ((start, switch), (switch, end)):
            middle = 0.5 * (lo + hi) - start
            g = np.where(force0 + force1 * middle >= 0.0, 1.0 / eta, eta)
            torque0, torque1 = rotor * a + kr * g * force0, kr * g * force1  # tau = torque0 + torque1 s
            current0, current1 = torque0 / axis.torque_constant, torque1 / axis.torque_constant
            voltage0 = axis.resistance * current0 + axis.back_emf_constant / kr * v0
            voltage1 = axis.resistance * current1 + axis.back_emf_constant / kr * a
            first = _linear_root(current0, current1, lo, hi, start)
            second = _linear_root(voltage0, voltage1, lo, hi, start)
            cuts = [lo, np.minimum(first, second), np.maximum(first, second), hi]
            for a_, b_ in zip(cuts[:-1], cuts[1:], strict=True):
                sa, sb = a_ - start, b_ - start
                energies.append(_quadratic(current0, current1, voltage0, voltage1, sa, sb))
                torque_squared = torque_squared + _quadratic(torque0, torque1, torque0, torque1, sa, sb)
                peak = np.maximum(
                    peak, np.maximum(np.abs(torque0 + torque1 * sa), np.abs(torque0 + torque1 * sb))
                )
    return MoveProfile(energies=np.stack(energies), torque_squared=torque_squared, peak_torque=peak)


def cycloid_profile(axis: AxisModel, move: Move, direction: int) -> MoveProfile:
    """The cycloid's pieces in closed form (a constant gravity).  On a ramp, with ``theta = pi u``,
    ``v = c + s cos(theta)`` and ``a = w sin(theta)``, so ``F``, ``tau``, ``i`` and ``e`` are each
    ``X0 + Xc cos(theta) + Xs sin(theta)``: stationary at ``atan2(Xs, Xc) mod pi`` (the cuts),
    monotone between (the roots, by the Illinois method on the trigonometric form), and
    ``int e i dt`` over a piece is elementary.  The cruise is constant."""
    shape = sweep_shape(axis, move.shape)
    t1, t3, duration = (
        np.broadcast_to(np.asarray(x, dtype=float), shape) for x in (move.t1, move.t3, move.duration)
    )
    top = np.broadcast_to(np.asarray(Cycloidal.cruise_speed(move), dtype=float), shape)
    kr, eta = np.asarray(axis.ratio), np.asarray(axis.efficiency)
    constant = axis.resisting_force + direction * axis.gravity_force
    back_emf = axis.back_emf_constant / kr
    # the cruise: v = top, a = 0
    force = axis.viscous * top + constant
    torque = kr * np.where(force >= 0.0, 1.0 / eta, eta) * force
    current = torque / axis.torque_constant
    cruise = duration - t1 - t3
    cruise_energy = current * (axis.resistance * current + back_emf * top) * cruise
    torque_squared = torque**2 * cruise
    peak = np.zeros(shape)  # the ramps' ends (a = 0) hold the cruise's torque
    phases: list[list[FloatArray]] = [[], []]  # accelerating, decelerating: each in time order
    for energies, width, offset, sign in ((phases[0], t1, -0.5, 1.0), (phases[1], t3, 0.5, -1.0)):
        c, cs, ws = 0.5 * top, offset * top, sign * top * math.pi / (2.0 * width)
        force_terms = (axis.viscous * c + constant, axis.viscous * cs, axis.load_inertia * ws)
        ramp = (c, cs, ws)
        branches = (
            _ramp_terms(axis, force_terms, ramp, 1.0 / eta),
            _ramp_terms(axis, force_terms, ramp, eta),
        )
        cuts = [np.zeros(shape), np.full(shape, math.pi), _stationary(force_terms)]
        for tau, _, e in branches:
            cuts += [_stationary(tau), _stationary(e)]
        edges = np.sort(np.stack(cuts), axis=0)
        scale = width / math.pi  # dt / dtheta
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            switch = _root(partial(_trig, force_terms), lo, hi)
            for a, b in ((lo, switch), (switch, hi)):
                positive = _trig(force_terms, 0.5 * (a + b)) >= 0.0
                tau, i, e = (
                    _pick(positive, driving, driven) for driving, driven in zip(*branches, strict=True)
                )
                first, second = _root(partial(_trig, i), a, b), _root(partial(_trig, e), a, b)
                bounds = [a, np.minimum(first, second), np.maximum(first, second), b]
                for x0, x1 in zip(bounds[:-1], bounds[1:], strict=True):
                    energies.append(scale * (_trig_product(i, e, x1) - _trig_product(i, e, x0)))
                    torque_squared = torque_squared + scale * (
                        _trig_product(tau, tau, x1) - _trig_product(tau, tau, x0)
                    )
                    peak = np.maximum(peak, np.maximum(np.abs(_trig(tau, x0)), np.abs(_trig(tau, x1))))
    pieces = np.stack([*phases[0], cruise_energy, *phases[1]])  # in time order: the bus scans them so
    return MoveProfile(energies=pieces, torque_squared=torque_squared, peak_torque=peak)


Terms = tuple[FloatArray, FloatArray, FloatArray]


def _ramp_terms(
    axis: AxisModel, force: Terms, ramp: Terms, g: FloatArray | float
) -> tuple[Terms, Terms, Terms]:
    """``tau``, ``i`` and ``e`` of a cycloid ramp as (X0, Xc, Xs), on the transmission's branch ``g``:
    ``v = c + s cos``, ``a = w sin`` (``ramp = (c, s, w)``), ``F`` as ``force``."""
    c, cs, ws = ramp
    kr = np.asarray(axis.ratio)
    tau = (kr * g * force[0], kr * g * force[1], axis.motor_inertia / kr * ws + kr * g * force[2])
    i = (tau[0] / axis.torque_constant, tau[1] / axis.torque_constant, tau[2] / axis.torque_constant)
    back_emf = axis.back_emf_constant / kr
    e = (
        axis.resistance * i[0] + back_emf * c,
        axis.resistance * i[1] + back_emf * cs,
        axis.resistance * i[2],
    )
    return tau, i, e


def _pick(positive: NDArray[np.bool_], driving: Terms, driven: Terms) -> Terms:
    """The terms of the branch the load force's sign selects (``driving`` where ``F >= 0``)."""
    return (
        np.where(positive, driving[0], driven[0]),
        np.where(positive, driving[1], driven[1]),
        np.where(positive, driving[2], driven[2]),
    )


def _trig(terms: tuple[FloatArray, ...], theta: FloatArray) -> FloatArray:
    """``X0 + Xc cos(theta) + Xs sin(theta)``."""
    value: FloatArray = terms[0] + terms[1] * np.cos(theta) + terms[2] * np.sin(theta)
    return value


def _stationary(terms: tuple[FloatArray, ...]) -> FloatArray:
    """Where ``Xc cos + Xs sin`` is stationary in [0, pi): ``atan2(Xs, Xc) mod pi``."""
    theta: FloatArray = np.mod(np.arctan2(terms[2], terms[1]), math.pi)
    return theta


def _trig_product(p: tuple[FloatArray, ...], q: tuple[FloatArray, ...], x: FloatArray) -> FloatArray:
    """An antiderivative of ``(P0 + Pc cos + Ps sin)(Q0 + Qc cos + Qs sin)`` at ``x``."""
    p0, pc, ps = p
    q0, qc, qs = q
    sin, cos, sin2 = np.sin(x), np.cos(x), np.sin(2.0 * x)
    value: FloatArray = (
        p0 * q0 * x
        + (p0 * qc + pc * q0) * sin
        - (p0 * qs + ps * q0) * cos
        + pc * qc * (x / 2.0 + sin2 / 4.0)
        + ps * qs * (x / 2.0 - sin2 / 4.0)
        + (pc * qs + ps * qc) * sin**2 / 2.0
    )
    return value


def _linear_root(
    c0: FloatArray, c1: FloatArray, lo: FloatArray, hi: FloatArray, origin: FloatArray | None = None
) -> FloatArray:
    """Where ``c0 + c1 (t - origin)`` crosses zero inside ``(lo, hi)``; elsewhere ``hi``."""
    origin = lo if origin is None else origin
    with np.errstate(divide="ignore", invalid="ignore"):
        root = origin - c0 / c1
    inside = np.isfinite(root) & (root > lo) & (root < hi)
    result: FloatArray = np.where(inside, root, hi)
    return result


def _quadratic(
    p0: FloatArray, p1: FloatArray, q0: FloatArray, q1: FloatArray, sa: FloatArray, sb: FloatArray
) -> FloatArray:
    """``int_sa^sb (p0 + p1 s)(q0 + q1 s) ds``."""

    def antiderivative(s: FloatArray) -> FloatArray:
        value: FloatArray = p0 * q0 * s + (p0 * q1 + p1 * q0) * s**2 / 2.0 + p1 * q1 * s**3 / 3.0
        return value

    return antiderivative(sb) - antiderivative(sa)


def _cut_times(axis: AxisModel, move: Move, shape: tuple[int, ...]) -> FloatArray:
    """Sorted times (leading axis) between which ``F``, ``i`` and ``e`` are monotone: the phase
    edges, just inside them (the law may jump there), and the stationary points of each."""
    edges = np.stack([np.broadcast_to(np.asarray(b, dtype=float), shape) for b in move.breakpoints()])
    inset = 1e-14 * np.asarray(move.duration)
    times = [edges[0] + inset, edges[-1] - inset, *(edges[1:-1] - inset), *(edges[1:-1] + inset)]
    if axis.unbalanced:
        turns = float(np.max(np.asarray(move.distance))) / UNBALANCE_STEP
        count = int(min(MAX_SUBDIVISIONS, max(SUBDIVISIONS, np.ceil(turns))))
        fractions = np.linspace(0.0, 1.0, count + 1)[1:-1]
        times += [e + f * (n - e) for e, n in zip(edges[:-1], edges[1:], strict=True) for f in fractions]
    times += move.law.quadrature_cuts(move)
    kr, eta = np.asarray(axis.ratio), np.asarray(axis.efficiency)
    rotor = axis.motor_inertia / kr**2
    back_emf = axis.back_emf_constant * axis.torque_constant / (axis.resistance * kr**2)
    pairs = [(axis.load_inertia, axis.viscous)]  # F
    for g in (1.0 / eta, eta):  # i, then e, on each branch of the transmission
        pairs += [(rotor + g * axis.load_inertia, g * axis.viscous)]
        pairs += [(rotor + g * axis.load_inertia, g * axis.viscous + back_emf)]
    with np.errstate(all="ignore"):  # a massless load has no stationary point of its own
        for inertia, viscous in pairs:
            times += move.law.critical_times(move, inertia, viscous)
    stacked = np.stack([np.broadcast_to(np.asarray(t, dtype=float), shape) for t in times])
    low, high = edges[0] + inset, edges[-1] - inset
    cuts: FloatArray = np.sort(np.clip(np.where(np.isfinite(stacked), stacked, low), low, high), axis=0)
    return cuts


def _root(f, lo: FloatArray, hi: FloatArray) -> FloatArray:  # type: ignore[no-untyped-def]
    """Where ``f`` changes sign between ``lo`` and ``hi``, its root (Illinois); elsewhere ``hi``."""
    f_lo, f_hi = f(lo), f(hi)
    change = (f_lo > 0.0) != (f_hi > 0.0)
    if not np.any(change):
        return hi
    a, b, fa, fb = lo.copy(), hi.copy(), f_lo.copy(), f_hi.copy()
    side = np.zeros(np.shape(a), dtype=np.int8)
    for _ in range(ROOT_ITERATIONS):
        denominator = fb - fa
        safe = change & (denominator != 0.0)
        x = np.where(safe, (a * fb - b * fa) / np.where(safe, denominator, 1.0), 0.5 * (a + b))
        x = np.clip(x, np.minimum(a, b), np.maximum(a, b))
        fx = f(x)
        left = (fx > 0.0) == (fa > 0.0)  # the root lies in [x, b]
        a, fa, b, fb = (
            np.where(left, x, a),
            np.where(left, fx, fa),
            np.where(left, b, x),
            np.where(left, fb, fx),
        )
        # Illinois: halve the stale end's value when the same end stays twice in a row
        fb = np.where(left & (side == 1), 0.5 * fb, fb)
        fa = np.where(~left & (side == -1), 0.5 * fa, fa)
        side = np.where(left, 1, -1).astype(np.int8)
    result: FloatArray = np.where(change, x, hi)
    return result
