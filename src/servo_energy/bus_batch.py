"""The bus closed form of many schedules at once: :mod:`servo_energy.bus_cycle`, vectorised.

The schedules share their moves' durations (a sweep of start times, as the optimiser makes), so
each move has the same shape and the same piece bounds in every schedule, shifted by its start.
Every step of the exact closed form then runs on arrays of (schedules, segments, ...):

- the cuts: each move's piece bounds and equal parts plus its start, sorted per schedule (the
  same count in every schedule; coinciding cuts leave empty segments, which integrate to 0);
- a segment is halved in every schedule where it is unconverged in any one of them
  (:func:`servo_energy.bus_cycle.unconverged`);
- the interpolants' real roots: companion-matrix eigenvalues, batched per degree;
- the pieces of one sign, their energies from the batched antiderivative;
- the capacitor's running sum over the pieces, clipped, vectorised across the schedules: its
  steady state, :func:`~servo_energy.regeneration.steady_cycle`;
- the instants the capacitor empties or fills (batched safeguarded bisection on the
  antiderivative) and the largest power after them (the derivative's roots, batched).

It equals :func:`servo_energy.bus_cycle.bus_cycle` schedule by schedule (tests/test_machines.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as cheb

from ._types import FloatArray
from .bus_cycle import (
    _INTEGRAL,
    _TO_COEFFICIENTS,
    MAX_HALVINGS,
    AxisTimeline,
    PlacedMove,
    _move_breakpoints,
    inverter_dc_power,
    node_times,
    placed_moves,
    unconverged,
)
from .machine_cycle import MachineCycle, Schedule
from .piecewise import torque_along
from .plant import AxisModel
from .regeneration import steady_cycle

__all__ = ["BusBatch", "bus_cycles"]


@dataclass(frozen=True)
class BusBatch:
    """Per schedule (leading axis), in the periodic steady state: J per cycle, W, N m.

    Attributes
    ----------
    grid, chopper, load : FloatArray           (schedules,)
    stored : FloatArray                        the capacitor's usable energy at the cycle's start
    peak_grid_power, peak_chopper_power : FloatArray
    motor, consumed, dc, rms_torque : FloatArray   (schedules, axes)
    """

    grid: FloatArray
    chopper: FloatArray
    load: FloatArray
    stored: FloatArray
    peak_grid_power: FloatArray
    peak_chopper_power: FloatArray
    motor: FloatArray
    consumed: FloatArray
    dc: FloatArray
    rms_torque: FloatArray


def bus_cycles(cycle: MachineCycle, starts: FloatArray, durations: FloatArray) -> BusBatch:
    """The bus closed form of every schedule ``starts`` (schedules, moves) at ``durations`` (moves)."""
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    period, count = cycle.period, len(starts)
    placed = placed_moves(cycle, Schedule(np.zeros(len(cycle.moves)), durations))
    models = [spec.model() for spec in cycle.machine.axes]
    columns = [np.zeros((count, 1)), np.full((count, 1), period)]
    for k, move in enumerate(placed):
        relative = _move_breakpoints(models[cycle.moves[k].axis], move)
        columns.append(starts[:, k, None] + relative[None, :])
    cuts = np.sort(np.clip(np.concatenate(columns, axis=1), 0.0, period), axis=1)
    a, b = cuts[:, :-1], cuts[:, 1:]
    for halvings in range(MAX_HALVINGS + 1):
        values, axis_values = _values(cycle, placed, models, starts, a, b)
        coefficients = values @ _TO_COEFFICIENTS.T  # (schedules, segments, NODES)
        scale = np.maximum(np.max(np.abs(values), axis=(1, 2)), 1e-300)
        tail = unconverged(values, coefficients, scale[:, None])
        tail &= (b - a) > 1e-12 * period  # a sliver between coinciding cuts holds no energy
        halve = np.any(tail, axis=0)
        if halvings == MAX_HALVINGS or not np.any(halve):
            break  # the segments a, b are those the values were computed on
        middle = 0.5 * (a + b)[:, halve]
        a = np.sort(np.concatenate([a, middle], axis=1), axis=1)
        b = np.sort(np.concatenate([b, middle], axis=1), axis=1)
    half = 0.5 * (b - a)
    motor, consumed, dc, rms = _axis_integrals(cycle, axis_values, half, period)
    edges, energies, coefficients, degrees = _pieces(coefficients, half, scale)
    bus = cycle.machine.bus
    if bus.supply == "regenerative":
        eta = bus.supply_efficiency
        drawn = np.sum(np.maximum(energies, 0.0), axis=(1, 2)) / eta
        returned = np.sum(np.maximum(-energies, 0.0), axis=(1, 2)) * eta
        peak = _largest_where(coefficients, degrees, edges, energies > 0.0, None) / eta
        zero = np.zeros(count)
        load = np.sum(energies, axis=(1, 2))
        return BusBatch(drawn - returned, zero, load, zero, peak, zero, motor, consumed, dc, rms)
    pieces = energies.reshape(count, -1)
    held = np.any(pieces != 0.0, axis=0)  # the rest (padding, slivers) leave the capacitor as it is
    grid, chopper, stored, before_held = _scan(pieces[:, held], bus.storable_energy)
    flat_before = np.zeros(pieces.shape)
    flat_before[:, held] = before_held
    before = flat_before.reshape(energies.shape)
    supplied = (energies > 0.0) & (before < energies)
    burnt = (energies < 0.0) & (bus.storable_energy - before < -energies)
    grid_from = _crossing(coefficients, half, edges, np.where(supplied, before, 0.0), supplied)
    room = bus.storable_energy - before
    chopper_from = _crossing(coefficients, half, edges, np.where(burnt, -room, 0.0), burnt)
    peak_grid = _largest_where(coefficients, degrees, edges, supplied, grid_from)
    peak_chopper = _largest_where(-coefficients, degrees, edges, burnt, chopper_from)
    load = np.sum(energies, axis=(1, 2))
    return BusBatch(grid, chopper, load, stored, peak_grid, peak_chopper, motor, consumed, dc, rms)


def _values(
    cycle: MachineCycle,
    placed: list[PlacedMove],
    models: list[AxisModel],
    starts: FloatArray,
    a: FloatArray,
    b: FloatArray,
) -> tuple[FloatArray, list[tuple[FloatArray, FloatArray]]]:
    """``P`` at every segment's nodes (schedules, segments, NODES), W, and each axis's ``(p, tau)``."""
    t = node_times(a, b)
    total = np.zeros(t.shape)
    per_axis = []
    for index, spec in enumerate(cycle.machine.axes):
        moves = cycle.moves_of(index)
        timeline = AxisTimeline(
            spec.name, models[index], spec.inverter_efficiency, [placed[k] for k in moves]
        )
        ends = starts[:, moves] + np.array([float(placed[k].move.duration) for k in moves])
        rest = np.sum(t[..., None] >= ends[:, None, None, :], axis=-1)
        power, torque = timeline.holds[rest], timeline.hold_torques[rest]
        for k in moves:
            local = t - starts[:, k, None, None]
            inside = (local >= 0.0) & (local < float(placed[k].move.duration))
            if np.any(inside):
                forces = torque_along(
                    models[index], placed[k].move, placed[k].direction, local[inside], placed[k].origin
                )
                power[inside], torque[inside] = forces.power, forces.torque
        total += inverter_dc_power(power, spec.inverter_efficiency)
        per_axis.append((power, torque))
    return total, per_axis


def _axis_integrals(
    cycle: MachineCycle, axis_values: list[tuple[FloatArray, FloatArray]], half: FloatArray, period: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Each axis's net, consumed and DC energy (J) and RMS torque (N m), (schedules, axes)."""
    out: tuple[list[FloatArray], ...] = ([], [], [], [])
    for spec, (power, torque) in zip(cycle.machine.axes, axis_values, strict=True):
        motor = half * (power @ _INTEGRAL)
        dc_power = inverter_dc_power(power, spec.inverter_efficiency)
        out[0].append(np.sum(motor, axis=1))
        out[1].append(np.sum(np.maximum(motor, 0.0), axis=1))
        out[2].append(np.sum(half * (dc_power @ _INTEGRAL), axis=1))
        out[3].append(np.sqrt(np.sum(half * (torque**2 @ _INTEGRAL), axis=1) / period))
    motor, consumed, dc, rms = (np.stack(values, axis=1) for values in out)
    return motor, consumed, dc, rms


def _degrees(coefficients: FloatArray, scale: FloatArray) -> np.ndarray:
    """Each interpolant's degree once its tail below rounding is dropped (as ``bus_cycle._trim``)."""
    big = np.abs(coefficients) > 1e-15 * scale[:, None, None]
    last = coefficients.shape[-1] - 1 - np.argmax(big[..., ::-1], axis=-1)
    degrees: np.ndarray = np.where(np.any(big, axis=-1), last, 0)
    return degrees


def _real_roots(coefficients: FloatArray, degrees: np.ndarray) -> FloatArray:
    """The real roots in (-1, 1) of every series (trimmed to its degree), sorted, NaN-padded:
    (..., NODES - 1)."""
    flat, flat_degrees = coefficients.reshape(-1, coefficients.shape[-1]), degrees.reshape(-1)
    roots = np.full((len(flat), coefficients.shape[-1] - 1), np.nan)
    for degree in np.unique(flat_degrees):
        if degree < 1:
            continue
        rows = np.nonzero(flat_degrees == degree)[0]
        c = flat[rows, : degree + 1]
        companion = np.broadcast_to(
            cheb.chebcompanion(np.eye(degree + 1)[degree]), (len(rows), degree, degree)
        ).copy()
        scaling = np.array([1.0] + [math.sqrt(0.5)] * (degree - 1))
        companion[:, :, -1] -= (c[:, :-1] / c[:, -1:]) * (scaling / scaling[-1]) * 0.5
        found = np.linalg.eigvals(companion)
        real = np.where(np.abs(found.imag) <= 1e-7 * (1.0 + np.abs(found)), found.real, np.nan)
        derivative = cheb.chebder(c.T)
        for _ in range(3):
            slope = cheb.chebval(real.T, derivative, tensor=False).T
            value = cheb.chebval(real.T, c.T, tensor=False).T
            real = real - np.where(slope != 0.0, value / np.where(slope != 0.0, slope, 1.0), 0.0)
        real = np.where((real > -1.0) & (real < 1.0), np.round(real, 15), np.nan)
        real = np.sort(real, axis=1)
        duplicate = np.concatenate([np.zeros((len(rows), 1), bool), real[:, 1:] == real[:, :-1]], axis=1)
        real = np.sort(np.where(duplicate, np.nan, real), axis=1)
        roots[rows, :degree] = real
    return roots.reshape(*coefficients.shape[:-1], -1)


def _pieces(
    coefficients: FloatArray, half: FloatArray, scale: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray]:
    """``(edges, energies, trimmed, degrees)``: each segment's piece edges in [-1, 1] (schedules,
    segments, roots + 2), the pieces' energies (schedules, segments, roots + 1), J, in time order,
    and the interpolants without their tails below rounding, with their degrees."""
    degrees = _degrees(coefficients, scale)
    degrees = np.where(half > 0.5e-12 * np.max(half), degrees, 0)  # a sliver: one piece, its mean
    trimmed = np.where(np.arange(coefficients.shape[-1]) <= degrees[..., None], coefficients, 0.0)
    roots = _real_roots(trimmed, degrees)
    ones = np.ones((*roots.shape[:-1], 1))
    edges = np.concatenate([-ones, np.where(np.isnan(roots), 1.0, roots), ones], axis=-1)
    antiderivative = _antiderivative(trimmed)
    flat = antiderivative.reshape(-1, antiderivative.shape[-1])
    at = cheb.chebval(edges.reshape(-1, edges.shape[-1]).T, flat.T, tensor=False).T.reshape(edges.shape)
    return edges, half[..., None] * np.diff(at, axis=-1), trimmed, degrees


def _antiderivative(coefficients: FloatArray) -> FloatArray:
    """The Chebyshev coefficients of ``int_-1^x`` of each series (last axis)."""
    flat = coefficients.reshape(-1, coefficients.shape[-1])
    integrated: FloatArray = np.asarray(cheb.chebint(flat, lbnd=-1.0, axis=1), dtype=float)
    return integrated.reshape(*coefficients.shape[:-1], -1)


def _scan(energies: FloatArray, capacity: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The capacitor over the pieces (schedules, pieces) in the periodic steady state
    (:func:`~servo_energy.regeneration.steady_cycle`): ``(grid, chopper, stored at the cycle's
    start, stored before each piece)``, J."""
    pieces = energies.T
    grid, chopper, before, start = steady_cycle(np.maximum(pieces, 0.0), np.maximum(-pieces, 0.0), capacity)
    return np.sum(grid, axis=0), np.sum(chopper, axis=0), start, before.T


def _crossing(
    coefficients: FloatArray, half: FloatArray, edges: FloatArray, energy: FloatArray, where: np.ndarray
) -> FloatArray:
    """Per piece where ``where``, the ``x`` in it at which ``half int_x0^x P = energy`` (``P`` of one
    sign there): bisection on the antiderivative, to rounding.  Elsewhere the piece's start."""
    lo, hi = edges[..., :-1].copy(), edges[..., 1:].copy()
    index = np.nonzero(where)
    if not len(index[0]):
        return lo
    segments = _antiderivative(coefficients)[index[0], index[1]]
    a, b, target = lo[index], hi[index], energy[index]
    scale = half[index[0], index[1]]
    base = cheb.chebval(a, segments.T, tensor=False)
    for _ in range(60):
        middle = 0.5 * (a + b)
        reached = scale * np.abs(cheb.chebval(middle, segments.T, tensor=False) - base) >= np.abs(target)
        a, b = np.where(reached, a, middle), np.where(reached, middle, b)
    lo[index] = 0.5 * (a + b)
    return lo


def _largest_where(
    coefficients: FloatArray,
    degrees: np.ndarray,
    edges: FloatArray,
    where: np.ndarray,
    start: FloatArray | None,
) -> FloatArray:
    """Per schedule, the largest value of the (trimmed) series over the pieces where ``where``
    (each from ``start``, or its own start): at the ends and where the derivative vanishes; 0
    where there are none."""
    peak = np.zeros(coefficients.shape[0])
    index = np.nonzero(where)
    if not len(index[0]):
        return peak
    segment = (index[0], index[1])
    c = coefficients[segment]
    lo = (edges[..., :-1] if start is None else start)[index]
    hi = edges[..., 1:][index]
    derivative: FloatArray = np.concatenate([cheb.chebder(c, axis=1), np.zeros((len(c), 1))], axis=1)
    stationary = _real_roots(derivative[None], np.maximum(degrees[segment] - 1, 0)[None])[0]
    inside = (stationary > lo[:, None]) & (stationary < hi[:, None])
    candidates = np.concatenate([lo[:, None], hi[:, None], np.where(inside, stationary, lo[:, None])], axis=1)
    values = cheb.chebval(candidates.T, c.T, tensor=False).T
    np.maximum.at(peak, index[0], np.max(values, axis=1))
    return peak
