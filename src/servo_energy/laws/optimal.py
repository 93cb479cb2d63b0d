"""The energy-optimal law: the physical lower bound for a given T.

For ``E = c4 T + c3 L + c2 int v^2 + c1 int a^2`` only the last two terms
depend on the shape.  Minimising them over rest-to-rest moves of duration T
(``q(0) = 0, q(T) = L, v(0) = v(T) = 0``; the end accelerations are free)
gives the Euler-Lagrange equation ``c1 q'''' - c2 q'' = 0``.  With
``w = sqrt(c2/c1)`` (1/s), ``x = w T / 2`` and ``sigma = 2 t / T - 1``::

    v*(t) = (L / T) (cosh x - cosh(x sigma)) / D(x)
    a*(t) = -(2 L / T^2) x sinh(x sigma) / D(x)
    q*(t) = (L / 2) ((sigma + 1) cosh x - (sinh(x sigma) + sinh x) / x) / D(x)
    D(x)  = cosh x - sinh(x) / x

which is ``K [cosh(wT/2) - cosh(w (t - T/2))]`` with
``K = L / (T cosh(wT/2) - (2/w) sinh(wT/2))``.  Integrating ``a^2`` by parts
with ``v'' = w^2 (v - K cosh x)`` gives the minimum::

    c2 int v^2 + c1 int a^2 = c2 L^2 / (T - (2/w) tanh(wT/2)) = 4 c1 L^2 Phi(x) / T^3
    Phi(x) = x^2 / (1 - tanh(x)/x)          (Phi(0) = 3: the cubic q = L (3 s^2 - 2 s^3))

Numerics: for ``x <= 1`` every ratio is evaluated from its power series
(no cancellation, exact limit at ``w = 0``); for ``x > 1`` from tanh and
scaled exponentials (no overflow for any x).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .._types import FloatArray, Real
from .base import Kinematics, MotionLaw, Move, at_rest_outside

__all__ = ["OptimalLaw", "cost_shape", "cost_shape_slope", "shape_integrals"]

_SERIES_LIMIT = 1.0
_TERMS = 11  # series in x <= 1: the first omitted term is below 1e-19 of the sum
_DOUBLED_TERMS = 14  # series in y = 2 x <= 2 (shape_integrals): likewise below 1e-19
_FACT = [float(math.factorial(k)) for k in range(2 * _DOUBLED_TERMS)]


def _split(x: Real) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
    """``(small, xs, xl)``: the series mask, x clipped for the series, x clipped for tanh forms."""
    x = np.asarray(x, dtype=float)
    return x <= _SERIES_LIMIT, np.minimum(x, _SERIES_LIMIT), np.maximum(x, _SERIES_LIMIT)


def _d_over_x2(x: FloatArray) -> FloatArray:
    """``D(x) / x^2 = sum_{n>=1} 2n x^(2n-2) / (2n+1)!`` (series, x <= 1)."""
    x2 = x * x
    return sum(2 * n * x2 ** (n - 1) / _FACT[2 * n + 1] for n in range(1, _TERMS))  # type: ignore[return-value]


def _sinh_over_x(x: FloatArray) -> FloatArray:
    """``sinh(x) / x = sum_{n>=0} x^(2n) / (2n+1)!`` (series, |x| <= 1)."""
    x2 = x * x
    return sum(x2**n / _FACT[2 * n + 1] for n in range(_TERMS))  # type: ignore[return-value]


def _h(x: FloatArray) -> FloatArray:
    """``h(x) = 1 - tanh(x) / x`` (x >= 1)."""
    return 1.0 - np.tanh(x) / x


def _sech2(x: FloatArray) -> FloatArray:
    """``sech(x)^2 = 4 e^(-2x) / (1 + e^(-2x))^2`` without overflow (x >= 0)."""
    e = np.exp(-2.0 * x)
    return 4.0 * e / (1.0 + e) ** 2


def cost_shape(x: Real) -> FloatArray:
    """``Phi(x)``: ``c2 int v^2 + c1 int a^2 = 4 c1 L^2 Phi(x) / T^3``.

    ``Phi = cosh(x) / (D/x^2)`` (series) ``= x^2 / h(x)`` (tanh form); ``Phi(0) = 3``.
    """
    small, xs, xl = _split(x)
    return np.where(small, np.cosh(xs) / _d_over_x2(xs), xl**2 / _h(xl))


def cost_shape_slope(x: Real) -> FloatArray:
    """``Psi(x)`` with ``d/dT (c2 int v^2 + c1 int a^2) = -4 c1 L^2 Psi(x)^2 / T^4``.

    From ``d/dT [T h(wT/2)] = tanh^2(x)``: ``Psi = x tanh(x) / h(x) = (sinh(x)/x) / (D/x^2)``.
    """
    small, xs, xl = _split(x)
    return np.where(small, _sinh_over_x(xs) / _d_over_x2(xs), xl * np.tanh(xl) / _h(xl))


def shape_integrals(x: Real) -> tuple[FloatArray, FloatArray]:
    """``(Iv, Ia)`` with ``int v^2 = L^2/T Iv`` and ``int a^2 = L^2/T^3 Ia``.

    Series (``y = 2x``, ``M = 1 + cosh(y)/2 - 3 sinh(y)/(2y)``)::

        Iv = (M / x^4) / (D/x^2)^2,   M / x^4 = sum_{n>=2} (n-1) 4^n x^(2n-4) / (2n+1)!
        Ia = 2 ((sinh(y)/y - 1) / x^2) / (D/x^2)^2

    tanh forms: ``Iv = (1 - 3 tanh(x)/(2x) + sech^2(x)/2) / h^2``,
    ``Ia = 2 x^2 (tanh(x)/x - sech^2(x)) / h^2``.  They satisfy ``4 x^2 Iv + Ia = 4 Phi``.
    """
    small, xs, xl = _split(x)
    x2 = xs * xs
    m_over_x4 = sum((n - 1) * 4.0**n * x2 ** (n - 2) / _FACT[2 * n + 1] for n in range(2, _DOUBLED_TERMS))
    sinhc_minus_one = sum(4.0**n * x2 ** (n - 1) / _FACT[2 * n + 1] for n in range(1, _DOUBLED_TERMS))
    dn2 = _d_over_x2(xs) ** 2
    hl2, tl, s2 = _h(xl) ** 2, np.tanh(xl) / xl, _sech2(xl)
    int_v2 = np.where(small, m_over_x4 / dn2, (1.0 - 1.5 * tl + 0.5 * s2) / hl2)
    int_a2 = np.where(small, 2.0 * sinhc_minus_one / dn2, 2.0 * xl**2 * (tl - s2) / hl2)
    return int_v2, int_a2


_BOUNDARY_CUTS = 40
"""Quadrature cuts per boundary layer of the optimal law (see ``OptimalLaw.quadrature_cuts``)."""


class OptimalLaw(MotionLaw):
    """The minimum-energy shape for plants with ``w = sqrt(c2 / c1)`` (1/s).

    Parameters
    ----------
    weight_ratio : Real  w, 1/s; 0 gives the cubic ``q = L (3 s^2 - 2 s^3)``
    """

    name = "optimal"

    def __init__(self, weight_ratio: Real) -> None:
        self.weight_ratio = weight_ratio

    def part(self, shape: tuple[int, ...], part: slice) -> OptimalLaw:
        if np.ndim(self.weight_ratio) == 0:
            return self
        return OptimalLaw(np.broadcast_to(self.weight_ratio, shape).reshape(-1)[part])

    def half_argument(self, move: Move) -> FloatArray:
        """``x = w T / 2`` (dimensionless)."""
        return np.asarray(self.weight_ratio * move.duration / 2.0, dtype=float)

    def kinematics(self, move: Move, t: FloatArray) -> Kinematics:
        duration, distance = np.asarray(move.duration), np.asarray(move.distance)
        sigma = np.clip(2.0 * t / duration - 1.0, -1.0, 1.0)
        x = self.half_argument(move)
        small, xs, xl = _split(x)
        sigma_s, sigma_l = np.where(small, sigma, 0.0), np.where(small, 0.0, sigma)
        # series branch, x <= 1
        x2, dn = xs * xs, _d_over_x2(xs)
        nv = sum(x2 ** (n - 1) * (1.0 - sigma_s ** (2 * n)) / _FACT[2 * n] for n in range(1, _TERMS))
        nq = sum(
            x2 ** (n - 1)
            * ((sigma_s + 1.0) / _FACT[2 * n] - (sigma_s ** (2 * n + 1) + 1.0) / _FACT[2 * n + 1])
            for n in range(1, _TERMS)
        )
        v_s = nv / dn
        a_s = sigma_s * _sinh_over_x(xs * sigma_s) / dn
        q_s = nq / dn
        # tanh branch, x > 1: cosh(x sigma)/cosh(x) and sinh(x sigma)/cosh(x), scaled
        edge = np.exp(xl * (np.abs(sigma_l) - 1.0)) / (1.0 + np.exp(-2.0 * xl))
        inner = np.exp(-2.0 * xl * np.abs(sigma_l))
        cosh_ratio, sinh_ratio = edge * (1.0 + inner), np.sign(sigma_l) * edge * (1.0 - inner)
        hl = _h(xl)
        v_l = (1.0 - cosh_ratio) / hl
        a_l = xl * sinh_ratio / hl
        q_l = ((sigma_l + 1.0) - (sinh_ratio + np.tanh(xl)) / xl) / hl
        kin = Kinematics(
            q=distance / 2.0 * np.where(small, q_s, q_l),
            v=distance / duration * np.where(small, v_s, v_l),
            a=-2.0 * distance / duration**2 * np.where(small, a_s, a_l),
        )
        return at_rest_outside(move, t, kin)

    def quadrature_cuts(self, move: Move) -> list[Real]:
        """Where ``u = x (1 - |sigma|) = 1, 2, ... 40`` from each end: ``sinh(x sigma)`` changes by e per
        interval in its boundary layers, and by less than ``e^-40`` over the rest."""
        x = np.asarray(self.half_argument(move), dtype=float)
        duration = np.asarray(move.duration, dtype=float)
        layers = int(min(_BOUNDARY_CUTS, math.ceil(float(np.max(x)))))
        cuts: list[Real] = []
        with np.errstate(divide="ignore"):
            for u in range(1, layers + 1):
                sigma = np.clip(1.0 - u / x, 0.0, 1.0)  # x = 0 in a sweep: -inf, no layer, the cut on T / 2
                cuts += [duration * (1.0 + sigma) / 2.0, duration * (1.0 - sigma) / 2.0]
        return cuts

    def critical_times(self, move: Move, inertia: Real, viscous: Real) -> list[Real]:
        """One, in closed form.  With ``sigma = 2 t / T - 1``, ``a ~ -sinh(x sigma)`` and
        ``j ~ -(2 x / T) cosh(x sigma)``: ``J j + b a = 0`` at ``tanh(x sigma) = z = -2 J x / (b T)``,
        ``sigma = atanh(z) / x = -(2 J / (b T)) atanh(z) / z`` (the cubic's ``-2 J / (b T)`` at
        x = 0); it exists where ``|z| < 1`` and ``|sigma| < 1`` (else: ``T / 2``).
        """
        duration = np.asarray(move.duration, dtype=float)
        x = self.half_argument(move)
        with np.errstate(divide="ignore", invalid="ignore"):  # b = 0: no such point
            ratio = 2.0 * np.asarray(inertia) / (np.asarray(viscous) * duration)  # 2 J / (b T)
            z = -ratio * x
        valid = np.isfinite(z) & (np.abs(z) < 1.0)
        zs = np.where(valid, z, 0.0)
        stretch = np.where(np.abs(zs) > 1e-8, np.arctanh(zs) / np.where(zs == 0.0, 1.0, zs), 1.0)
        sigma = np.where(valid, -ratio * stretch, 0.0)
        sigma = np.where(np.abs(sigma) < 1.0, sigma, 0.0)
        return [duration * (sigma + 1.0) / 2.0]

    def integrals(self, move: Move) -> tuple[Real, Real]:
        iv, ia = shape_integrals(self.half_argument(move))
        scale = move.distance**2 / move.duration
        return iv * scale, ia * scale / move.duration**2
