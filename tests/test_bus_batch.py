"""The vectorised bus closed form's numerical kernels, each against a reference of its own.

``bus_batch`` finds the interpolants' real roots from its own batched companion matrices, the
instants the capacitor empties or fills by batched bisection, and the largest power from the
derivative's roots. Newton's polish and the pieces' sums hide many of their faults from the
schedule-by-schedule comparison (a root found only near enough is polished onto the true one;
splitting a piece of one sign changes no energy), so each kernel is checked here on series with
known answers: roots placed by construction, crossings by a bracketing root finder on the
antiderivative, largest values by dense sampling, the capacitor's steady state in closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import Chebyshev, Polynomial
from numpy.polynomial import chebyshev as cheb
from scipy.optimize import brentq

from conftest import periodic_capacitor, random_capacitor_cycles
from servo_energy.bus_batch import _crossing, _degrees, _largest_where, _real_roots, _scan
from servo_energy.bus_cycle import NODES


def series_with_roots(real: np.ndarray, complex_pairs: int, rng: np.random.Generator) -> np.ndarray:
    """Chebyshev coefficients (padded to ``NODES``) of ``prod (x - r) * prod ((x - a)^2 + b^2)``:
    the real roots ``real`` in (-1, 1) and ``complex_pairs`` pairs off the real axis (b >= 0.3)."""
    polynomial = Polynomial.fromroots(real) if len(real) else Polynomial([1.0])
    for _ in range(complex_pairs):
        a, b = rng.uniform(-1.0, 1.0), rng.uniform(0.3, 1.0)
        polynomial = polynomial * Polynomial([a * a + b * b, -2.0 * a, 1.0])
    coefficients = polynomial.convert(kind=Chebyshev).coef * rng.uniform(0.5, 2.0) * rng.choice([-1.0, 1.0])
    return np.concatenate([coefficients, np.zeros(NODES - len(coefficients))])


def well_separated(count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` sorted points in (-0.95, 0.95), at least 0.08 apart."""
    while True:
        points = np.sort(rng.uniform(-0.95, 0.95, count))
        if count < 2 or np.min(np.diff(points)) >= 0.08:
            return points


def test_the_batched_real_roots_are_the_series_roots_in_the_open_interval() -> None:
    """Every degree from 1 to 23, 0 to 8 real roots inside and the rest complex or outside:
    exactly those inside, sorted, NaN-padded to NODES - 1 (1e-9)."""
    rng = np.random.default_rng(11)
    rows, expected, degrees = [], [], []
    for degree in range(1, NODES):
        for _ in range(4):
            inside = int(rng.integers(0, min(degree, 8) + 1))
            outside = int(rng.integers(0, degree - inside + 1)) if (degree - inside) % 2 else 0
            outside += (degree - inside - outside) % 2
            pairs = (degree - inside - outside) // 2
            real = well_separated(inside, rng)
            beyond = rng.choice([-1.0, 1.0], outside) * rng.uniform(1.2, 3.0, outside)
            rows.append(series_with_roots(np.concatenate([real, beyond]), pairs, rng))
            expected.append(np.concatenate([real, np.full(NODES - 1 - inside, np.nan)]))
            degrees.append(degree)
    coefficients = np.array(rows).reshape(4, NODES - 1, NODES)  # leading axes as bus_batch's
    found = _real_roots(coefficients, np.array(degrees).reshape(4, NODES - 1))
    assert found.shape == (4, NODES - 1, NODES - 1)
    np.testing.assert_allclose(found.reshape(-1, NODES - 1), np.array(expected), atol=1e-9, rtol=0.0)


def test_a_constant_series_has_no_roots_and_its_degree_is_its_last_coefficient_above_rounding() -> None:
    scale = np.array([2.0])
    coefficients = np.zeros((1, 3, NODES))
    coefficients[0, 0, 0] = 1.0  # a constant
    coefficients[0, 1, :6] = [0.3, 1.0, 0.0, 0.5, 1e-16, 1e-14]  # degree 5: 1e-14 > 1e-15 * 2
    coefficients[0, 2, :4] = [0.0, 1.0, 1e-15, 1.9e-15]  # degree 1: the tail is below 1e-15 * 2
    assert _degrees(coefficients, scale).tolist() == [[0, 5, 1]]
    assert np.all(np.isnan(_real_roots(coefficients[:, :1], np.array([[0]]))))


def reached_within(c: np.ndarray, half: float, x0: float, x1: float, fraction: float) -> tuple[float, float]:
    """``fraction`` of ``|half int_x0^x1 P|`` (J) and the x at which it is reached (Brent's method on
    the antiderivative, to 1e-15)."""
    antiderivative = cheb.chebint(c, lbnd=-1.0)
    base = float(cheb.chebval(x0, antiderivative))

    def reached(x: float) -> float:
        return half * abs(float(cheb.chebval(x, antiderivative)) - base)

    energy = fraction * reached(x1)
    return energy, float(brentq(lambda x: reached(x) - energy, x0, x1, xtol=1e-15))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_batched_crossing_is_where_the_antiderivative_reaches_the_energy(sign: float) -> None:
    """Pieces of one sign of P (a positive or a negative series between its roots): the x where
    ``half int_x0^x P`` reaches the given energy, against Brent's method on the antiderivative
    (1e-12); elsewhere the piece's start."""
    rng = np.random.default_rng(5 if sign > 0 else 6)
    count = 12
    coefficients = np.zeros((2, count, NODES))
    edges = np.zeros((2, count, 4))
    energy = np.zeros((2, count, 3))
    where = np.zeros((2, count, 3), bool)
    expected = np.zeros((2, count, 3))
    half = rng.uniform(1e-3, 0.1, (2, count))
    for s in range(2):
        for g in range(count):
            real = well_separated(2, rng)
            c = series_with_roots(real, 3, rng)
            c = c * np.sign(cheb.chebval(np.mean(real), c)) * sign  # P has ``sign`` between the roots
            coefficients[s, g] = c
            edges[s, g] = [-1.0, real[0], real[1], 1.0]
            energy[s, g, 1], x = reached_within(c, half[s, g], real[0], real[1], rng.uniform(0.05, 0.95))
            where[s, g, 1] = True
            expected[s, g] = [-1.0, x, real[1]]
    found = _crossing(coefficients, half, edges, energy, where)
    np.testing.assert_allclose(found, expected, atol=1e-12, rtol=0.0)


def test_the_batched_largest_value_is_the_largest_of_the_series_on_the_marked_pieces() -> None:
    """Per schedule, the largest value of the series on its marked pieces (each from its start, or
    from a given x): against 400 001 samples of every marked piece (within their spacing's error)."""
    rng = np.random.default_rng(8)
    schedules, count = 3, 10
    coefficients = np.zeros((schedules, count, NODES))
    degrees = np.zeros((schedules, count), int)
    edges = np.zeros((schedules, count, 4))
    where = rng.uniform(size=(schedules, count, 3)) < 0.4
    where[:, 0, 0] = True  # every schedule marks a piece
    start = np.zeros((schedules, count, 3))
    for s in range(schedules):
        for g in range(count):
            degree = int(rng.integers(1, NODES))
            coefficients[s, g, : degree + 1] = rng.normal(size=degree + 1) / (1.0 + np.arange(degree + 1))
            degrees[s, g] = degree
            cuts = np.sort(rng.uniform(-1.0, 1.0, 2))
            edges[s, g] = [-1.0, cuts[0], cuts[1], 1.0]
            start[s, g] = edges[s, g, :-1] + rng.uniform(0.0, 1.0, 3) * np.diff(edges[s, g])
    for given in (None, start):
        found = _largest_where(coefficients, degrees, edges, where, given)
        lows = edges[..., :-1] if given is None else given
        for s in range(schedules):
            sampled = -np.inf
            for g, j in zip(*np.nonzero(where[s]), strict=True):
                x = np.linspace(lows[s, g, j], edges[s, g, j + 1], 400_001)
                sampled = max(sampled, float(np.max(cheb.chebval(x, coefficients[s, g]))))
            assert sampled - 1e-12 <= found[s] <= sampled + 1e-6 * max(1.0, abs(sampled))


def test_the_batched_largest_value_is_zero_where_no_piece_is_marked() -> None:
    coefficients = np.ones((2, 1, NODES))
    edges = np.array([[[-1.0, 1.0]], [[-1.0, 1.0]]])
    found = _largest_where(coefficients, np.full((2, 1), NODES - 1), edges, np.zeros((2, 1, 1), bool), None)
    assert found.tolist() == [0.0, 0.0]


@pytest.mark.parametrize(("lo", "hi", "expected"), [(-1.0, 0.0, 0.75), (0.8, 1.0, 0.91), (0.0, 0.8, 1.0)])
def test_a_stationary_point_counts_only_inside_its_piece(lo: float, hi: float, expected: float) -> None:
    """``P = 1 - (x - 0.5)^2``: its maximum 1 at x = 0.5 counts only on a piece that holds 0.5; on
    [-1, 0] the largest value is P(0) = 0.75, on [0.8, 1] P(0.8) = 0.91."""
    coefficients = np.zeros((1, 1, NODES))
    coefficients[0, 0, :3] = Polynomial([0.75, 1.0, -1.0]).convert(kind=Chebyshev).coef
    edges = np.array([[[-1.0, lo, hi, 1.0]]])
    where = np.array([[[False, True, False]]])
    for start in (None, np.array([[[-1.0, lo, hi]]])):
        found = _largest_where(coefficients, np.array([[2]]), edges, where, start)
        assert found[0] == pytest.approx(expected, abs=1e-15)


def test_each_schedule_is_scanned_to_its_own_steady_state() -> None:
    """Two schedules' pieces (J; > 0 taken from the capacitor, < 0 returned to it) on a 3 J
    capacitor. The first returns 1 J and takes 0.9 J: from empty it would gain 0.1 J a cycle until
    the return fills it, about 20 cycles on; its steady state starts each cycle at 3 - 0.9 = 2.1 J
    and burns 0.1 J. The second takes 0.5 J and returns 0.2 J: settled from its second cycle, at
    0.2 J with 0.3 J from the grid. (A cycle returning more than it takes needs an external
    source: the scan starts it from full.)"""
    for rows in ([0, 1], [0]):  # each alone and side by side
        grid, chopper, start, before = _scan(np.array([[-1.0, 0.9], [0.5, -0.2]])[rows], 3.0)
        assert grid == pytest.approx([0.0, 0.3][: len(rows)], rel=1e-12, abs=0.0)
        assert chopper == pytest.approx([0.1, 0.0][: len(rows)], rel=1e-12, abs=0.0)
        assert start == pytest.approx([2.1, 0.2][: len(rows)], rel=1e-12, abs=0.0)
        assert before == pytest.approx(np.array([[2.1, 3.0], [0.2, 0.0]])[rows], rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("pieces", [2, 4, 7])
def test_the_scan_is_the_periodic_cycle_of_each_schedule(pieces: int) -> None:
    """200 random cycles (either overall sign) scanned side by side, each on its own capacitor:
    each one's grid and chopper energy, its level at the cycle's start and before each piece are
    those of the cycle that repeats itself exactly, found cycle after cycle from empty."""
    energies, capacities = random_capacitor_cycles(100 + pieces, 200, pieces)
    for energy, capacity in zip(energies, capacities, strict=True):
        grid, chopper, start, before = _scan(energy[None, :], float(capacity))
        expected_grid, expected_chopper, expected_before = periodic_capacitor(energy, float(capacity))
        scale = float(np.sum(np.abs(energy)))
        assert abs(grid[0] - np.sum(expected_grid)) <= 1e-12 * scale
        assert abs(chopper[0] - np.sum(expected_chopper)) <= 1e-12 * scale
        assert abs(start[0] - expected_before[0]) <= 1e-12 * scale
        assert np.max(np.abs(before[0] - expected_before)) <= 1e-12 * scale
