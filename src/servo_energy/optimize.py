"""Minimum-energy timing of a move: Test T, Test t1, both, asymmetric, constrained.

The objective is the round-trip energy (forward + return move, J) from the
closed form; no numerical integration is done here.  For a law whose shape
scales with T (three-phase laws at fixed ``rho = t1/T``, polynomials)::

    E(T) = c4 T + c3 L + c2 L^2 Iv / T + c1 L^2 Ia / T^3
    dE/dT = 0  <=>  c4 T^4 - c2 L^2 Iv T^2 - 3 c1 L^2 Ia = 0     (a quadratic in T^2)

For the optimal law ``dE/dT = c4 - 4 c1 L^2 Psi(wT/2)^2 / T^4``; for the ramp
fraction ``dE/drho = L^2 (c2 dIv/drho / T + c1 dIa/drho / T^3)``.  These are
solved by vectorised bisection, so a sweep over 10^5 plants is one call.

Constraints (the motor's ``max_speed``, ``max_torque``): the energy is
unimodal along each search direction, so the best feasible move is the
unconstrained optimum moved to the nearest feasible boundary.  A cycle-time bound
``T <= max_duration`` clips T the same way (at fixed T the best rho is the closed form's).

Everything else -- a lossy or unbalanced axis, a regeneration policy other than ``net``, a
``rated_torque`` (the RMS torque depends on the dwell) -- is minimised by search
(:mod:`servo_energy.search`) on the piecewise round trip.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal, TypeVar

import numpy as np

from ._types import FloatArray, Real
from .coefficients import EnergyCoefficients, move_coefficients, round_trip
from .energy import holding_energy, motor_peaks, move_energy
from .errors import InputError, ProfileError
from .laws import MotionLaw, Move, OptimalLaw, ThreePhaseLaw
from .laws.optimal import cost_shape_slope
from .plant import AxisModel
from .regeneration import DEFAULT_BUS, NET, BusModel, Policy
from .roots import bisect
from .search import Objective, searched_timing

__all__ = ["MODES", "Mode", "Optimum", "optimize"]

Mode = Literal["T", "t1", "both", "asymmetric"]
MODES: tuple[Mode, ...] = ("T", "t1", "both", "asymmetric")

_RHO_MIN = 1e-9  # smallest ramp fraction t1/T searched
_RHO_GRID = np.linspace(1.0 / 48, 0.5, 48)  # ramp fractions scanned to locate a constraint boundary
_BOUND_SLACK = 1e-12  # relative: a T this close above max_T meets it
_BOUND_DECIDES = 1e-6  # relative: a T this close below max_T was set by it (searches stop ~1e-9 short)


@dataclass(frozen=True)
class Optimum:
    """The minimum-energy (best feasible) move and what it costs.

    Attributes
    ----------
    mode : str                       "T", "t1", "both" or "asymmetric"
    move : Move                      the chosen move (T, t1, t3 in s)
    energy_round_trip : Real         J, forward + return move
    energy_one_way : Real            J, forward move
    unconstrained : Move             the optimum without speed/torque limits
    feasible : FloatArray            True where the chosen move respects the limits
    constraint_active : FloatArray   True where the limits moved the optimum
    duration_bound_active : FloatArray  True where T <= max_duration decided T
    policy : Policy                  the regeneration policy minimised
    """

    mode: str
    move: Move
    energy_round_trip: Real
    energy_one_way: Real
    unconstrained: Move
    feasible: FloatArray
    constraint_active: FloatArray
    duration_bound_active: FloatArray
    policy: Policy


def optimize(
    axis: AxisModel,
    law: MotionLaw,
    distance: Real,
    mode: Mode,
    *,
    t1_ratio: Real | None = None,
    duration: Real | None = None,
    constrained: bool = True,
    policy: Policy = NET,
    bus: BusModel = DEFAULT_BUS,
    dwell: Real = 0.0,
    max_duration: Real | None = None,
) -> Optimum:
    """Minimum round-trip energy timing of ``law`` over ``distance`` on ``axis``.

    Parameters
    ----------
    axis : AxisModel     the plant (fields may be arrays: a sweep)
    law : MotionLaw      the motion law
    distance : Real      L, m or rad
    mode : Mode          "T": T free, t1 = t3 = t1_ratio T;  "t1": t1 = t3 free at fixed
                         ``duration``;  "both": T and t1 = t3 free;  "asymmetric": T, t1, t3 free
    t1_ratio : Real      t1/T for mode "T" (ramp laws only), in (0, 1/2]
    duration : Real      T, s, for mode "t1"
    constrained : bool   honour the motor's max_speed / max_torque / rated_torque when given
    policy : Policy      what regenerated energy is worth (see :mod:`servo_energy.regeneration`)
    bus : BusModel       the drive's inverter and DC bus, for the ``bus`` policy
    dwell : Real         rest after each move, s (holding energy, RMS torque)
    max_duration : Real  the cycle-time bound T <= max_duration, s (None: none)

    Raises
    ------
    InputError, ProfileError
        A mode the law cannot vary, or a missing or out-of-range argument.
    """
    if max_duration is not None:
        _check_bound(max_duration, mode, duration)
    coefficients = round_trip(axis)
    closed_form = policy.name == "net" and axis.lossless and axis.rated_torque is None
    if closed_form:
        unconstrained = _unconstrained(
            coefficients, axis, law, distance, mode, t1_ratio, duration, max_duration
        )
        move = unconstrained
        if constrained and axis.has_limits:
            move = _constrained(axis, coefficients, law, distance, mode, unconstrained, max_duration)
    else:
        move, unconstrained = _searched(
            axis, law, distance, mode, t1_ratio, duration, constrained, policy, bus, dwell, max_duration
        )
    no_limits = np.ones(move.shape, dtype=bool)
    feasible = motor_peaks(axis, move, dwell).feasible(axis) if axis.has_limits else no_limits
    if max_duration is not None:
        feasible = np.asarray(feasible, dtype=bool) & (
            np.asarray(move.duration) <= max_duration * (1.0 + _BOUND_SLACK)
        )
    changed = np.asarray(move.duration) != np.asarray(unconstrained.duration)
    if move.t1 is not None and unconstrained.t1 is not None:
        changed = changed | (np.asarray(move.t1) != np.asarray(unconstrained.t1))
    from .energy import report

    energy: Real
    if closed_form:
        energy = move_energy(coefficients, move) + holding_energy(axis, dwell)
        one_way = move_energy(move_coefficients(axis, 1), move)
    else:
        found = report(axis, move, dwell=dwell, policy=policy, bus=bus)
        energy, one_way = found.energy_round_trip, found.energy_one_way
    bound = np.zeros(move.shape, dtype=bool)
    if max_duration is not None:
        bound = np.asarray(move.duration) >= max_duration * (1.0 - _BOUND_DECIDES)
    return Optimum(
        mode=mode,
        move=move,
        energy_round_trip=energy,
        energy_one_way=one_way,
        unconstrained=unconstrained,
        feasible=feasible,
        constraint_active=changed,
        duration_bound_active=bound,
        policy=policy,
    )


def _check_bound(max_duration: Real, mode: str, duration: Real | None) -> None:
    bound = np.asarray(max_duration, dtype=float)
    if not np.all(np.isfinite(bound) & (bound > 0.0)):
        raise InputError("max_T", float(np.min(bound)), "must be a finite number > 0 s")
    if mode == "t1" and duration is not None and np.any(np.asarray(duration) > bound):
        raise InputError(
            "T", float(np.max(np.asarray(duration))), f"exceeds max_T = {float(np.min(bound)):g} s"
        )


def _searched(
    axis: AxisModel,
    law: MotionLaw,
    distance: Real,
    mode: Mode,
    t1_ratio: Real | None,
    duration: Real | None,
    constrained: bool,
    policy: Policy,
    bus: BusModel,
    dwell: Real,
    max_duration: Real | None,
) -> tuple[Move, Move]:
    """``(best feasible, unconstrained)`` by search on the piecewise round trip."""
    if mode == "asymmetric":
        raise InputError(
            "vary", mode, "asymmetric timing needs the net policy on a lossless axis without rated_torque"
        )
    _unconstrained(round_trip(axis), axis, law, distance, mode, t1_ratio, duration, max_duration)  # validates
    objective = Objective(axis, law, distance, policy, bus, dwell, constrained=False)
    timing = {"t1_ratio": t1_ratio, "duration": duration, "max_duration": max_duration}
    free = searched_timing(objective, mode, **timing)
    if not (constrained and axis.has_limits):
        return free, free
    free_feasible = np.asarray(motor_peaks(axis, free, dwell).feasible(axis), dtype=bool)
    if np.all(free_feasible):
        return free, free  # the free optimum keeps within the limits: it is the constrained one
    if mode == "both":  # each plant whose free optimum breaks a limit: T(rho) grown to feasible
        return _searched_ramp_moves(objective, free, free_feasible, max_duration), free
    bounded = searched_timing(replace(objective, constrained=True), mode, **timing)
    # each plant alone: its free optimum where that is feasible, else the bounded one where that is,
    # else the free one in mode "t1" (T fixed) and in mode "T" (nothing feasible within max_T or the
    # search's bracket) the quickest feasible move, as the closed form gives
    bounded_feasible = np.asarray(motor_peaks(axis, bounded, dwell).feasible(axis), dtype=bool)
    keep = bounded_feasible & ~free_feasible
    if mode == "t1":
        ramp = np.where(keep, np.asarray(bounded.t1), np.asarray(free.t1))
        return law.plan(distance, free.duration, ramp, ramp), free
    rho = None if free.t1 is None else np.asarray(free.t1) / np.asarray(free.duration)
    quickest = _feasible_duration(axis, law, distance, free.duration, rho, dwell=dwell)
    return _plan(law, distance, np.where(keep, bounded.duration, quickest), rho), free


def _searched_ramp_moves(
    objective: Objective, free: Move, free_feasible: np.ndarray, max_duration: Real | None
) -> Move:
    """Mode "both" on the search path: ``free`` where it is feasible; elsewhere, plant by plant,
    the ramp fraction whose T(rho) costs least, T(rho) being the searched free optimum at rho (at
    most max_T) grown until feasible (``_ramp_move_within_limits``)."""
    law = objective.law
    assert isinstance(law, ThreePhaseLaw)
    shape = free_feasible.shape
    duration, t1 = np.array(free.duration, dtype=float), np.array(free.t1, dtype=float)
    lengths, dwells = np.broadcast_to(objective.distance, shape), np.broadcast_to(objective.dwell, shape)
    bounds = np.broadcast_to(np.inf if max_duration is None else max_duration, shape)
    for i in np.ndindex(shape):
        if free_feasible[i]:
            continue
        axis, length, bound = _take(objective.axis, i), float(lengths[i]), float(bounds[i])
        plant = replace(objective, axis=axis, distance=length, dwell=float(dwells[i]))

        def free_duration(rho: Real, plant: Objective = plant, bound: float = bound) -> FloatArray:
            """The searched least-energy T at ``t1 = t3 = rho T``, s (at most ``bound``)."""
            along = replace(plant, distance=np.full(np.shape(rho), plant.distance))
            found = searched_timing(along, "T", t1_ratio=rho, duration=None, max_duration=bound)
            return np.asarray(found.duration)

        def energy(move: Move, plant: Objective = plant) -> FloatArray:
            return np.asarray(
                plant(np.asarray(move.duration), np.asarray(move.t1) / np.asarray(move.duration))
            )

        move = _ramp_move_within_limits(axis, law, length, free_duration, energy, bound, plant.dwell)
        if move is not None:
            duration[i], t1[i] = float(move.duration), float(np.asarray(move.t1))
    return law.plan(free.distance, duration, t1, t1)


def _unconstrained(
    coefficients: EnergyCoefficients,
    axis: AxisModel,
    law: MotionLaw,
    distance: Real,
    mode: Mode,
    t1_ratio: Real | None,
    duration: Real | None,
    max_duration: Real | None = None,
) -> Move:
    if mode not in MODES:
        raise InputError("vary", mode, "must be T, t1, both or asymmetric")
    if mode == "T":
        if law.has_ramp_times:
            if t1_ratio is None:
                raise InputError("t1_ratio", None, f"required to vary T with profile '{law.name}'")
            _check_ratio(t1_ratio)
        elif t1_ratio is not None:
            raise ProfileError("t1_ratio", t1_ratio, f"profile '{law.name}' has no ramp time")
        best = optimal_duration(coefficients, law, distance, t1_ratio)
        if max_duration is not None:
            best = np.minimum(best, max_duration)
        return _plan(law, distance, _finite(best, coefficients), t1_ratio)
    if not isinstance(law, ThreePhaseLaw):
        raise ProfileError("vary", mode, f"profile '{law.name}' has no ramp time; vary T")
    if mode == "t1":
        if duration is None:
            raise InputError("T", None, "required to vary t1")
        law.plan(distance, duration, 0.5 * np.asarray(duration))  # validates L and T
        rho = optimal_ramp_fraction(coefficients, law, distance, duration)
        return _plan(law, distance, duration, rho)
    if mode == "both":
        rho = _joint_ramp_fraction(coefficients, law, distance)
        best = optimal_duration(coefficients, law, distance, rho)
        if max_duration is not None:  # E(T) with its best rho falls up to T*: the bound is the optimum
            bounded = best > max_duration
            best = np.where(bounded, max_duration, best)
            rho = np.where(bounded, optimal_ramp_fraction(coefficients, law, distance, best), rho)
        return _plan(law, distance, _finite(best, coefficients), rho)
    return _asymmetric(coefficients, axis, law, distance, limits=False, max_duration=max_duration)


def _finite(duration: FloatArray, coefficients: EnergyCoefficients) -> FloatArray:
    """Refuse a sweep with a plant that has no finite optimum: ``c4 = 0`` (no constant force), or
    so small that ``T*`` overflows; the message gives the first such plant's ``c4``."""
    finite = np.isfinite(duration)
    if not np.all(finite):
        c4 = np.broadcast_to(np.asarray(coefficients.c4, dtype=float), np.shape(duration))
        raise InputError(
            "c4",
            float(c4[~finite].flat[0]),
            "must be > 0 W, and large enough for a finite minimum-energy T: it is the loss of the "
            "constant force (Coulomb friction, brake or gravity), without which energy falls as T "
            "grows; fix T and vary t1",
        )
    return duration


def _check_ratio(t1_ratio: Real) -> None:
    ratio = np.asarray(t1_ratio, dtype=float)
    bad = ~((ratio > 0.0) & (ratio <= 0.5))
    if np.any(bad):
        raise InputError(
            "t1_ratio",
            float(np.broadcast_to(ratio, bad.shape)[bad].flat[0]),
            "must be in (0, 0.5] (t1 = t3 = ratio T, t1 + t3 <= T)",
        )


def _plan(law: MotionLaw, distance: Real, duration: Real, rho: Real | None) -> Move:
    if rho is None or not law.has_ramp_times:
        return law.plan(distance, duration)
    ramp = np.asarray(rho) * np.asarray(duration)
    return law.plan(distance, duration, ramp, ramp)


def optimal_duration(
    coefficients: EnergyCoefficients, law: MotionLaw, distance: Real, rho: Real | None
) -> FloatArray:
    """Energy-minimising T (s) at fixed shape (``rho = t1/T`` for ramp laws).

    Scalable laws: ``T^2 = (c2 L^2 Iv + sqrt((c2 L^2 Iv)^2 + 12 c4 c1 L^2 Ia)) / (2 c4)``.
    Optimal law: root of ``sqrt(c4) T^2 = 2 L sqrt(c1) Psi(w T / 2)``.
    ``inf`` where ``c4 = 0`` (no constant force: slower is always cheaper) or so small that T overflows.
    """
    c1, c2, c4 = (np.asarray(c, dtype=float) for c in (coefficients.c1, coefficients.c2, coefficients.c4))
    length = np.asarray(distance, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # c4 = 0 or tiny: inf (_finite)
        if isinstance(law, OptimalLaw):
            w = np.asarray(law.weight_ratio, dtype=float)
            cubic = (36.0 * c1 * length**2 / c4) ** 0.25
            viscous = length * np.sqrt(c2 / c4)

            def excess(duration: FloatArray) -> FloatArray:
                slope = cost_shape_slope(w * duration / 2.0)
                surplus: FloatArray = 2.0 * length * np.sqrt(c1) * slope - np.sqrt(c4) * duration**2
                return surplus

            result = bisect(excess, 0.5 * cubic, 4.0 * (cubic + viscous), geometric=True, iterations=60)
        else:
            iv, ia = law.shape_integrals(rho, rho)  # type: ignore[attr-defined]
            viscous = c2 * length**2 * iv
            result = np.sqrt((viscous + np.sqrt(viscous**2 + 12.0 * c4 * c1 * length**2 * ia)) / (2.0 * c4))
    return np.where(c4 > 0.0, result, np.inf)


def ramp_slope(coefficients: EnergyCoefficients, law: ThreePhaseLaw, duration: Real, rho: Real) -> FloatArray:
    """``-(T^3 / L^2) dE/drho = -(c2 T^2 dIv/drho + c1 dIa/drho)``: positive below the optimum."""
    d_iv, d_ia = law.symmetric_shape_slopes(rho)
    return -np.asarray(coefficients.c2 * duration**2 * d_iv + coefficients.c1 * d_ia, dtype=float)


def optimal_ramp_fraction(
    coefficients: EnergyCoefficients, law: ThreePhaseLaw, distance: Real, duration: Real
) -> FloatArray:
    """Energy-minimising ``rho = t1/T = t3/T`` at fixed T, in closed form.

    ``dE/drho = 0`` is ``c2 T^2 (1 - kappa - kappa rho) rho^2 + c1 lam (3 rho - 1) = 0``
    (for trapezoidal, Eq. (9): ``2 c2 t^3 - T c2 t^2 - 9 c1 t + 3 T c1 = 0``).  With
    ``u = 1/rho`` and ``eps = c2 T^2 / (c1 lam)`` it is the monic cubic
    ``u^3 - 3 u^2 - eps (1 - kappa) u + eps kappa = 0``, whose largest root (> 2) is
    the optimum; ``u = y + 1`` depresses it to ``y^3 + p y + q = 0`` with
    ``p = -(3 + eps (1 - kappa))``, ``q = eps (2 kappa - 1) - 2``, solved by the
    trigonometric formula.  ``eps = 0`` gives ``rho = 1/3``.  ``distance`` does not enter.
    """
    del distance
    eps = np.asarray(coefficients.c2 * duration**2 / (coefficients.c1 * law.lam), dtype=float)
    kappa = law.kappa
    p = -(3.0 + eps * (1.0 - kappa))
    q = eps * (2.0 * kappa - 1.0) - 2.0
    argument = np.clip(1.5 * q / p * np.sqrt(-3.0 / p), -1.0, 1.0)
    y = 2.0 * np.sqrt(-p / 3.0) * np.cos(np.arccos(argument) / 3.0)
    rho: FloatArray = 1.0 / (1.0 + y)
    return rho


def _joint_ramp_fraction(coefficients: EnergyCoefficients, law: ThreePhaseLaw, distance: Real) -> FloatArray:
    """``rho`` where ``dE/drho = 0`` with T at its optimum for that rho (envelope theorem)."""
    shape = np.broadcast(np.asarray(coefficients.c1), np.asarray(distance)).shape

    def slope(rho: FloatArray) -> FloatArray:
        return ramp_slope(coefficients, law, optimal_duration(coefficients, law, distance, rho), rho)

    return bisect(slope, np.full(shape, _RHO_MIN), np.full(shape, 0.5), iterations=60)


def _asymmetric(
    coefficients: EnergyCoefficients,
    axis: AxisModel,
    law: ThreePhaseLaw,
    distance: Real,
    *,
    limits: bool,
    max_duration: Real | None = None,
) -> Move:
    """T, t1, t3 all free: SLSQP on the closed-form energy (one plant at a time).

    Unconstrained, the optimum is symmetric (int v^2 depends on t1 + t3 only and
    1/t1 + 1/t3 is least at t1 = t3); limits, with gravity, can make it asymmetric.
    SLSQP starts from the best feasible symmetric move, or, where that is longer than
    ``max_duration``, from the best feasible shape at T = max_duration (``_asymmetric_start``).
    """
    if np.ndim(coefficients.c1) or np.ndim(distance):
        return _per_element(
            coefficients,
            axis,
            distance,
            lambda i, c, a, d: _asymmetric(c, a, law, d, limits=limits, max_duration=max_duration),
        )
    from scipy import optimize as scipy_optimize  # only here: FMU hosts need numpy alone

    start = _unconstrained(coefficients, axis, law, distance, "both", None, None, max_duration)
    bound = np.inf if max_duration is None else float(max_duration) * (1.0 + _BOUND_SLACK)
    if limits:
        start = _constrained(axis, coefficients, law, distance, "both", start, max_duration)
        if max_duration is not None and float(start.duration) > bound:  # no symmetric move within max_T
            start = _asymmetric_start(axis, coefficients, law, distance, float(max_duration), start)
            if float(start.duration) > bound:  # nor one of the grid's: the caller reports it infeasible
                return start
    t0 = float(start.duration)
    z0 = np.array([0.0, float(np.asarray(start.t1)) / t0, float(np.asarray(start.t3)) / t0])

    def timing(z: FloatArray) -> tuple[float, float, float]:
        """``(T, t1/T, t3/T)``; SLSQP may step past t1 + t3 = T, which is projected back."""
        total = max(float(z[1] + z[2]), 1.0)
        return t0 * float(np.exp(z[0])), float(z[1]) / total, float(z[2]) / total

    def energy(z: FloatArray) -> float:
        duration, r1, r3 = timing(z)
        return float(move_energy(coefficients, law.plan(distance, duration, r1 * duration, r3 * duration)))

    def margin(z: FloatArray) -> float:
        return -float(_margin(axis, law, distance, *timing(z)))

    constraints: list[dict[str, object]] = [{"type": "ineq", "fun": lambda z: 1.0 - z[1] - z[2]}]
    if limits:
        constraints.append({"type": "ineq", "fun": margin})
    result = scipy_optimize.minimize(
        energy,
        z0,
        method="SLSQP",
        bounds=[
            (-5.0, 5.0 if max_duration is None else float(np.log(float(max_duration) / t0))),
            (1e-6, 1.0),
            (1e-6, 1.0),
        ],
        constraints=constraints,
        options={"ftol": 1e-14, "maxiter": 500},
    )
    duration, r1, r3 = timing(result.x)
    if limits:  # the sampled torque peak is not smooth: make SLSQP's answer feasible by growing T
        duration = float(_feasible_duration(axis, law, distance, duration, r1, r3))
    if duration > bound:  # grown past max_T: the start keeps both
        return start
    found = law.plan(distance, duration, r1 * duration, r3 * duration)
    # SLSQP stops within its tolerance: never return worse than the start
    return min((found, start), key=lambda move: float(move_energy(coefficients, move)))


def _asymmetric_start(
    axis: AxisModel,
    coefficients: EnergyCoefficients,
    law: ThreePhaseLaw,
    distance: Real,
    max_duration: float,
    symmetric: Move,
) -> Move:
    """One plant whose quickest feasible symmetric move, ``symmetric``, is longer than
    ``max_duration`` (s): the feasible shape of least energy at T = max_duration on a 0.02 grid of
    (t1/T, t3/T) with ``t1 + t3 <= T``, refined twice on a 41 x 41 grid of a tenth the spacing
    around the best shape so far (two of the coarser steps each way): SLSQP's start, from which,
    on the sampled torque peak, it may not move far.  Else ``symmetric`` (which the caller reports
    infeasible)."""
    fractions = np.linspace(0.02, 0.98, 49)
    best = _best_shape(axis, coefficients, law, distance, max_duration, fractions, fractions)
    if best is None:
        return symmetric
    for spacing in (0.002, 0.0002):
        offsets = spacing * np.arange(-20, 21)
        best = (
            _best_shape(axis, coefficients, law, distance, max_duration, best[0] + offsets, best[1] + offsets)
            or best
        )
    return law.plan(distance, max_duration, best[0] * max_duration, best[1] * max_duration)


def _best_shape(
    axis: AxisModel,
    coefficients: EnergyCoefficients,
    law: ThreePhaseLaw,
    distance: Real,
    duration: float,
    ramp_up: FloatArray,
    ramp_down: FloatArray,
) -> tuple[float, float] | None:
    """The feasible ``(t1/T, t3/T)`` of least energy at T = ``duration`` (s) on the product grid
    ``ramp_up`` x ``ramp_down`` (those with t1, t3 > 0 and t1 + t3 <= T); None if none is."""
    r1, r3 = (r.ravel() for r in np.meshgrid(ramp_up, ramp_down, indexing="ij"))
    inside = (r1 > 0.0) & (r3 > 0.0) & (r1 + r3 <= 1.0)
    r1, r3 = r1[inside], r3[inside]
    feasible = _margin(axis, law, distance, duration, r1, r3) <= 0.0
    if not np.any(feasible):
        return None
    moves = law.plan(distance, duration, r1 * duration, r3 * duration)
    k = int(np.argmin(np.where(feasible, move_energy(coefficients, moves), np.inf)))
    return float(r1[k]), float(r3[k])


def _margin(
    axis: AxisModel,
    law: MotionLaw,
    distance: Real,
    duration: Real,
    r1: Real | None,
    r3: Real | None,
    dwell: Real = 0.0,
) -> FloatArray:
    """``max(speed / max_speed, torque / max_torque, rms / rated_torque) - 1`` of the round trip
    with ``dwell`` s after each move (:meth:`Peaks.margins`): > 0 where infeasible."""
    if law.has_ramp_times:
        move = law.plan(distance, duration, np.asarray(r1) * duration, np.asarray(r3) * duration)
    else:
        move = law.plan(distance, duration)
    return motor_peaks(axis, move, dwell).margins(axis)


def _constrained(
    axis: AxisModel,
    coefficients: EnergyCoefficients,
    law: MotionLaw,
    distance: Real,
    mode: Mode,
    best: Move,
    max_duration: Real | None = None,
) -> Move:
    """The best feasible move near the unconstrained optimum ``best`` (within ``max_duration``)."""
    rho = None if best.t1 is None else np.asarray(best.t1) / np.asarray(best.duration)
    if mode == "T":
        duration = _feasible_duration(axis, law, distance, best.duration, rho)
        return _plan(law, distance, duration, rho)
    assert isinstance(law, ThreePhaseLaw)
    if mode == "asymmetric":
        return _asymmetric(coefficients, axis, law, distance, limits=True, max_duration=max_duration)
    # the plants whose unconstrained optimum is feasible keep it: one vectorised check
    rho_best = np.asarray(best.t1) / np.asarray(best.duration)
    if not np.any(_margin(axis, law, distance, best.duration, rho_best, rho_best) > 0.0):
        return best
    return _per_element(
        coefficients,
        axis,
        distance,
        lambda i, c, a, d: _feasible_ramp_move(a, c, law, d, mode, _take_move(best, i), max_duration),
    )


def _feasible_duration(
    axis: AxisModel,
    law: MotionLaw,
    distance: Real,
    duration: Real,
    rho1: Real | None,
    rho3: Real | None = None,
    dwell: Real = 0.0,
) -> FloatArray:
    """Smallest feasible T >= ``duration`` at fixed ramp fractions: peaks fall as T grows."""
    rho3 = rho1 if rho3 is None else rho3

    def margin(t: FloatArray) -> FloatArray:
        return _margin(axis, law, distance, t, rho1, rho3, dwell)

    lo = np.asarray(duration, dtype=float)
    needs = margin(lo) > 0.0
    if not np.any(needs):
        return lo
    hi = lo.copy()
    for _ in range(60):  # grow the bracket until every element is feasible (or hopeless)
        grow = margin(hi) > 0.0
        if not np.any(grow):
            break
        hi = np.where(grow, 2.0 * hi, hi)
    reachable = margin(hi) <= 0.0
    found = bisect(margin, lo, hi, geometric=True, iterations=60, non_positive_side=True)
    return np.where(needs & reachable, found, lo)


def _feasible_ramp_move(
    axis: AxisModel,
    coefficients: EnergyCoefficients,
    law: ThreePhaseLaw,
    distance: Real,
    mode: Mode,
    best: Move,
    max_duration: Real | None = None,
) -> Move:
    """One plant: the feasible move of least energy for mode "t1" or "both" (within ``max_duration``;
    where no move within it is feasible, the quickest feasible one, which the caller reports
    infeasible)."""
    rho_best = _rho(best)
    if _margin(axis, law, distance, best.duration, rho_best, rho_best) <= 0.0:
        return best
    if mode == "t1":
        duration = float(best.duration)
        return _nearest_feasible_ramp(axis, coefficients, law, float(distance), duration, rho_best)

    bound = np.inf if max_duration is None else float(max_duration)
    move = _ramp_move_within_limits(
        axis,
        law,
        distance,
        lambda rho: optimal_duration(coefficients, law, distance, rho),
        lambda move: np.asarray(move_energy(coefficients, move)),
        bound,
    )
    return best if move is None else move


def _ramp_move_within_limits(
    axis: AxisModel,
    law: ThreePhaseLaw,
    distance: Real,
    free_duration: Callable[[Real], FloatArray],
    energy: Callable[[Move], FloatArray],
    bound: float,
    dwell: Real = 0.0,
) -> Move | None:
    """One plant, T and t1 = t3 = rho T free under its limits and ``T <= bound`` (s): the rho of
    least ``energy`` (J) at T(rho), the least-energy T at rho, ``free_duration(rho)`` (at most the
    bound), grown until feasible (E(T) rises past its minimum, peaks fall as T grows).  Where no
    move within the bound is feasible, the quickest feasible one (``_quickest_ramp_move``, which
    the caller reports infeasible); None where no T is feasible."""

    def timing(rho: Real) -> FloatArray:
        shortest = np.minimum(free_duration(rho), bound)
        return _feasible_duration(axis, law, distance, shortest, rho, dwell=dwell)

    def cost(rho: Real) -> FloatArray:
        """E(T(rho), rho), J; inf where T(rho) breaks a limit or exceeds the bound."""
        duration = timing(rho)
        energies = energy(_plan(law, distance, duration, rho))
        breaks = _margin(axis, law, distance, duration, rho, rho, dwell) > 0.0
        return np.where(breaks | (duration > bound * (1.0 + _BOUND_SLACK)), np.inf, energies)

    energies = cost(_RHO_GRID)  # the whole grid in one vectorised pass
    if np.any(np.isfinite(energies)):
        rho = _best_ramp(cost, energies)
        move = _plan(law, distance, timing(rho), rho)
    elif np.isfinite(bound):  # nothing feasible within max_T: the quickest feasible move
        move = _quickest_ramp_move(axis, law, distance, bound, dwell)
    else:
        return None
    return move if _margin(axis, law, distance, move.duration, _rho(move), _rho(move), dwell) <= 0.0 else None


def _quickest_ramp_move(
    axis: AxisModel, law: ThreePhaseLaw, distance: Real, start: float, dwell: Real = 0.0
) -> Move:
    """One plant: the symmetric move (t1 = t3) of least T >= ``start`` that keeps the limits, with
    ``dwell`` s after each move; at ``start`` where no T does (the caller reports it infeasible)."""

    def timing(rho: Real) -> FloatArray:
        return _feasible_duration(axis, law, distance, start, rho, dwell=dwell)

    rho = _best_ramp(timing, timing(_RHO_GRID))
    return _plan(law, distance, timing(rho), rho)


def _best_ramp(objective: Callable[[Real], FloatArray], values: FloatArray) -> float:
    """The ramp fraction that minimises ``objective``: the best of ``_RHO_GRID`` (``values`` there),
    refined by bounded Brent between its neighbours (kept only where it improves on it)."""
    from scipy import optimize as scipy_optimize  # only here: FMU hosts need numpy alone

    k = int(np.argmin(values))
    bounds = (_RHO_GRID[max(k - 1, 0)], _RHO_GRID[min(k + 1, _RHO_GRID.size - 1)])
    with np.errstate(invalid="ignore"):  # the energy is inf past max_T: Brent's steps may meet it
        refined = scipy_optimize.minimize_scalar(
            lambda r: float(objective(r)), bounds=bounds, method="bounded", options={"xatol": 1e-10}
        )
    return float(refined.x) if refined.fun <= values[k] else float(_RHO_GRID[k])


def _nearest_feasible_ramp(
    axis: AxisModel,
    coefficients: EnergyCoefficients,
    law: ThreePhaseLaw,
    distance: float,
    duration: float,
    rho_best: float,
) -> Move:
    """Fixed T, ``rho_best`` infeasible: E is unimodal in rho, so the best feasible rho is the
    limit's boundary on one side of ``rho_best`` or the other, bisected between ``rho_best`` and
    the feasible point of ``_RHO_GRID`` nearest it on that side."""
    grid = _RHO_GRID

    def margin(rho: FloatArray) -> FloatArray:
        return _margin(axis, law, distance, duration, rho, rho)

    margins = margin(grid)
    candidates = []
    for nearest, side in ((-1, grid < rho_best), (0, grid > rho_best)):
        feasible = np.flatnonzero(side & (margins <= 0.0))
        if feasible.size:
            inner = np.array(grid[feasible[nearest]])
            rho = float(bisect(margin, np.array(rho_best), inner, iterations=60, non_positive_side=True))
            candidates.append(_plan(law, distance, duration, rho))
    if not candidates:
        return _plan(law, distance, duration, rho_best)
    return min(candidates, key=lambda move: float(move_energy(coefficients, move)))


def _rho(move: Move) -> float:
    return float(np.asarray(move.t1) / np.asarray(move.duration))


Solver = Callable[[tuple[int, ...], EnergyCoefficients, AxisModel, float], Move]


def _per_element(coefficients: EnergyCoefficients, axis: AxisModel, distance: Real, solve: Solver) -> Move:
    """Apply a one-plant ``solve(index, coefficients, axis, distance)`` over a sweep."""
    shape = np.broadcast(np.asarray(coefficients.c1), np.asarray(distance)).shape
    if not shape:
        return solve((), coefficients, axis, float(distance))
    moves = [
        solve(i, _take(coefficients, i), _take(axis, i), float(np.broadcast_to(distance, shape)[i]))
        for i in np.ndindex(shape)
    ]
    first = moves[0]

    def stack(name: str) -> FloatArray:
        return np.array([float(getattr(m, name)) for m in moves]).reshape(shape)

    return first.law.plan(stack("distance"), stack("duration"), stack("t1"), stack("t3"))


Record = TypeVar("Record", EnergyCoefficients, AxisModel)


def _take(record: Record, index: tuple[int, ...]) -> Record:
    """Element ``index`` of a dataclass whose fields are scalars or arrays of one shape."""
    values = {
        name: value if value is None or np.ndim(value) == 0 else float(np.asarray(value)[index])
        for name, value in vars(record).items()
    }
    return type(record)(**values)


def _take_move(move: Move, index: tuple[int, ...]) -> Move:
    """Element ``index`` of a planned sweep of moves."""

    def pick(value: Real | None) -> float | None:
        return None if value is None else float(np.broadcast_to(value, move.shape)[index])

    return Move(
        move.law,
        float(np.broadcast_to(move.distance, move.shape)[index]),
        float(np.broadcast_to(move.duration, move.shape)[index]),
        pick(move.t1),
        pick(move.t3),
    )
