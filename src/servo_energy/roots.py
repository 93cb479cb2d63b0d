"""Vectorised bracketed root finding: one call solves a whole sweep."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ._types import FloatArray

__all__ = ["bisect"]


def bisect(
    f: Callable[[FloatArray], FloatArray],
    lo: FloatArray,
    hi: FloatArray,
    *,
    geometric: bool = False,
    iterations: int = 80,
    non_positive_side: bool = False,
) -> FloatArray:
    """Root of ``f`` between ``lo`` and ``hi`` element-wise, where ``f(lo) > 0 >= f(hi)``.

    Each step halves every bracket (in log scale when ``geometric``), so after
    ``iterations`` steps the bracket is ``2**-iterations`` of its start.  The
    sign convention fits a derivative ``-dE/dx`` (positive below the minimum) and
    a constraint margin (positive where infeasible).  ``lo`` may exceed ``hi``.
    With ``non_positive_side`` the final bracket end where ``f <= 0`` is returned
    (e.g. the feasible side of a constraint boundary), else the midpoint.
    """
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    lo, hi = np.broadcast_arrays(lo, hi)
    lo, hi = lo.copy(), hi.copy()
    for _ in range(iterations):
        mid = np.sqrt(lo * hi) if geometric else 0.5 * (lo + hi)
        above = f(mid) > 0.0
        lo = np.where(above, mid, lo)
        hi = np.where(above, hi, mid)
    if non_positive_side:
        return hi
    result: FloatArray = np.sqrt(lo * hi) if geometric else 0.5 * (lo + hi)
    return result
