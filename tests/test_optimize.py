"""Optimisers against brute force on the closed form, vectorised against scalar, constraints."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import PLANTS, axes, fresh, log_uniform, quickest_within_torque, shortest_within_torque
from servo_energy.coefficients import round_trip
from servo_energy.energy import motor_peaks, move_energy, report
from servo_energy.errors import InputError, ProfileError
from servo_energy.laws import PROFILES, Move, get_law
from servo_energy.optimize import optimize
from servo_energy.plant import AxisModel
from servo_energy.plant_record import load_plant
from servo_energy.regeneration import Policy

AXIS = AxisModel(0.0066, 0.0117, 95.0, 0.161, 305.5, 0.0, 1.15, 0.726, 3.65)
LOSSY = replace(AXIS, efficiency=0.9)
"""AXIS behind a transmission of 90 % efficiency: the optimiser searches the piecewise round trip."""


def energy_at(axis, law, distance, duration, rho=None):  # type: ignore[no-untyped-def]
    duration = np.asarray(duration, dtype=float)
    if law.has_ramp_times:
        move = law.plan(distance, duration, rho * duration, rho * duration)
    else:
        move = law.plan(distance, duration)
    return move_energy(round_trip(axis), move)


@settings(max_examples=60, deadline=None)
@given(axes(), st.sampled_from(PROFILES), log_uniform(1e-2, 5.0), st.floats(0.05, 0.5))
def test_duration_optimum_beats_a_dense_grid(axis, name, distance, rho) -> None:  # type: ignore[no-untyped-def]
    law = get_law(name, round_trip(axis))
    ratio = rho if law.has_ramp_times else None
    assume(not 0.0 < round_trip(axis).c4 < 1e-200)  # a gravity of ~1e-150 N: T* may overflow (tested below)
    if round_trip(axis).c4 == 0.0:
        with pytest.raises(InputError, match="c4 = 0.0: must be > 0 W"):
            optimize(axis, law, distance, "T", t1_ratio=ratio)
        return
    best = optimize(axis, law, distance, "T", t1_ratio=ratio)
    t_star = float(best.move.duration)
    grid = t_star * np.geomspace(0.2, 5.0, 4001)
    energies = energy_at(axis, law, distance, grid, rho)
    assert float(best.energy_round_trip) <= float(np.min(energies)) * (1 + 1e-12)
    # stationary: the neighbours cost more
    for factor in (1 - 1e-4, 1 + 1e-4):
        assert float(energy_at(axis, law, distance, t_star * factor, rho)) >= float(
            best.energy_round_trip
        ) * (1 - 1e-13)


@settings(max_examples=60, deadline=None)
@given(axes(), st.sampled_from(["trapezoidal", "cycloidal"]), log_uniform(1e-2, 5.0), log_uniform(0.1, 20.0))
def test_ramp_optimum_beats_a_dense_grid(axis, name, distance, duration) -> None:  # type: ignore[no-untyped-def]
    law = get_law(name)
    best = optimize(axis, law, distance, "t1", duration=duration)
    rho_star = float(best.move.t1) / duration
    grid = np.linspace(1e-4, 0.5, 5001)
    energies = energy_at(axis, law, distance, np.full_like(grid, duration), grid)
    assert float(best.energy_round_trip) <= float(np.min(energies)) * (1 + 1e-12)
    # stationary (or on the t1 = t3 = T/2 edge): its neighbours never cost less
    for neighbour in (rho_star * (1 - 1e-3), min(0.5, rho_star * (1 + 1e-3))):
        assert float(energy_at(axis, law, distance, duration, neighbour)) >= float(best.energy_round_trip) * (
            1 - 1e-13
        )


@settings(max_examples=30, deadline=None)
@given(axes(), st.sampled_from(["trapezoidal", "cycloidal"]), log_uniform(1e-2, 5.0))
def test_joint_optimum_beats_a_2d_grid_and_asymmetric_is_symmetric(axis, name, distance) -> None:  # type: ignore[no-untyped-def]
    law = get_law(name)
    assume(not 0.0 < round_trip(axis).c4 < 1e-200)  # a gravity of ~1e-150 N: T* may overflow (tested above)
    if round_trip(axis).c4 == 0.0:
        return
    both = optimize(axis, law, distance, "both")
    t_star, rho_star = float(both.move.duration), float(both.move.t1) / float(both.move.duration)
    durations, rhos = np.meshgrid(t_star * np.geomspace(0.3, 3.0, 301), np.linspace(1e-3, 0.5, 300))
    energies = energy_at(axis, law, distance, durations, rhos)
    assert float(both.energy_round_trip) <= float(np.min(energies)) * (1 + 1e-12)
    free = optimize(axis, law, distance, "asymmetric")
    # unconstrained, t1 = t3 is optimal (the paper's claim, found numerically here)
    assert float(free.move.t1) == pytest.approx(float(free.move.t3), rel=1e-3)
    assert float(free.energy_round_trip) == pytest.approx(float(both.energy_round_trip), rel=1e-9)
    assert float(energy_at(axis, law, distance, t_star, rho_star)) == pytest.approx(
        float(both.energy_round_trip), rel=1e-12
    )  # the reported energy is the move's


def test_trapezoidal_ramp_optimum_solves_the_papers_cubic() -> None:
    """Eq. (9): 2 c2 t^3 - T c2 t^2 - 9 c1 t + 3 T c1 = 0 (here for round-trip coefficients)."""
    c = round_trip(AXIS)
    best = optimize(AXIS, get_law("trapezoidal"), 0.25, "t1", duration=1.0)
    t = float(best.move.t1)
    residual = 2 * c.c2 * t**3 - c.c2 * t**2 - 9 * c.c1 * t + 3 * c.c1
    assert abs(residual) < 1e-12 * 3 * c.c1


def test_vectorised_optimisation_equals_one_at_a_time() -> None:
    rng = np.random.default_rng(7)
    n = 64
    sweep = AxisModel(
        ratio=rng.uniform(0.003, 0.01, n),
        motor_inertia=rng.uniform(1e-3, 2e-2, n),
        load_inertia=rng.uniform(10, 200, n),
        viscous=rng.uniform(0.0, 50, n),
        resisting_force=rng.uniform(10, 500, n),
        gravity_force=0.0,
        torque_constant=1.0,
        back_emf_constant=0.8,
        resistance=rng.uniform(0.5, 5, n),
    )
    for name in PROFILES:
        law = get_law(name, round_trip(sweep))
        ramp = law.has_ramp_times
        modes = [("T", {"t1_ratio": 1 / 3 if ramp else None})]
        if ramp:
            modes += [("t1", {"duration": 1.0}), ("both", {})]
        for mode, extra in modes:
            many = optimize(sweep, law, 0.25, mode, **extra)  # type: ignore[arg-type]
            for k in (0, 31, 63):
                one_axis = AxisModel(
                    **{f: (v if np.ndim(v) == 0 else float(v[k])) for f, v in vars(sweep).items()}
                )
                one = optimize(one_axis, get_law(name, round_trip(one_axis)), 0.25, mode, **extra)  # type: ignore[arg-type]
                durations = np.broadcast_to(many.move.duration, many.move.shape)
                assert durations[k] == pytest.approx(float(one.move.duration), rel=1e-10)
                if ramp:
                    ramps = np.broadcast_to(many.move.t1, many.move.shape)
                    assert ramps[k] == pytest.approx(float(one.move.t1), rel=1e-10)
                assert many.energy_round_trip[k] == pytest.approx(float(one.energy_round_trip), rel=1e-12)


def _torque_limited(axis: AxisModel, move: Move, fraction: float) -> AxisModel:
    """``axis`` with its ``max_torque`` at ``fraction`` of ``move``'s peak motor torque, N m."""
    return replace(axis, max_torque=fraction * float(motor_peaks(axis, move).torque))


def _limited(max_speed=None, max_torque=None, gravity=0.0) -> AxisModel:  # type: ignore[no-untyped-def]
    return AxisModel(0.0066, 0.0117, 95.0, 0.161, 305.5, gravity, 1.15, 0.726, 3.65, max_speed, max_torque)


@pytest.mark.parametrize("name", ["trapezoidal", "cycloidal", "poly345", "optimal"])
def test_speed_limit_moves_the_optimum_to_the_boundary(name: str) -> None:
    free = optimize(
        _limited(),
        get_law(name, round_trip(_limited())),
        1.0,
        "T",
        t1_ratio=1 / 3 if name in ("trapezoidal", "cycloidal") else None,
    )
    peak = float(motor_peaks(_limited(), free.move).speed)
    axis = _limited(max_speed=0.6 * peak)
    law = get_law(name, round_trip(axis))
    best = optimize(axis, law, 1.0, "T", t1_ratio=1 / 3 if law.has_ramp_times else None)
    assert bool(best.constraint_active) and bool(best.feasible)
    assert float(motor_peaks(axis, best.move).speed) == pytest.approx(0.6 * peak, rel=1e-6)
    assert float(best.move.duration) > float(free.move.duration)


def test_torque_limit_on_the_ramp_time_and_both() -> None:
    """At T = 1 s the peak torque is 4.70 N m at t1/T = 1/3 and 4.40 N m at best (t1/T = 1/2)."""
    limit = 4.5
    axis = _limited(max_torque=limit)
    law = get_law("trapezoidal")
    free = optimize(axis, law, 0.25, "t1", duration=1.0, constrained=False)
    assert float(motor_peaks(axis, free.move).torque) > limit
    best = optimize(axis, law, 0.25, "t1", duration=1.0)
    assert bool(best.feasible) and bool(best.constraint_active)
    assert float(motor_peaks(axis, best.move).torque) == pytest.approx(limit, rel=1e-4)
    assert best.energy_round_trip > free.energy_round_trip
    grid = np.linspace(0.01, 0.5, 2000)
    moves = law.plan(0.25, 1.0, grid, grid)
    feasible = motor_peaks(axis, moves).torque <= limit
    energies = move_energy(round_trip(axis), moves)
    assert float(best.energy_round_trip) <= float(np.min(energies[feasible])) * (1 + 1e-9)
    # T and t1 free under the same limit: feasible, never worse than the fixed-T answer
    joint = optimize(axis, law, 0.25, "both")
    assert bool(joint.feasible)
    assert joint.energy_round_trip <= best.energy_round_trip


def test_asymmetric_pays_off_under_a_torque_limit_with_gravity() -> None:
    """Lifting: the accel phase needs more torque than the decel, so t1 > t3 is cheaper."""
    axis = _limited(max_torque=4.5, gravity=95.0 * 9.81 * np.sin(0.3))
    law = get_law("trapezoidal")
    symmetric = optimize(axis, law, 0.25, "both")
    free = optimize(axis, law, 0.25, "asymmetric")
    assert bool(symmetric.feasible) and bool(free.feasible)
    assert float(free.move.t1) > float(free.move.t3)
    assert float(free.energy_round_trip) < float(symmetric.energy_round_trip)


def test_unreachable_limit_is_reported_infeasible() -> None:
    """No T keeps a torque below the friction's: the move returned is the unconstrained optimum,
    reported infeasible, not one the limit moved."""
    axis = _limited(max_torque=1.0)  # below Kr * f_s = 2.03 N m: no move can be done
    best = optimize(axis, get_law("trapezoidal"), 0.25, "T", t1_ratio=1 / 3)
    assert not bool(best.feasible) and not bool(best.constraint_active)
    free = optimize(_limited(), get_law("trapezoidal"), 0.25, "T", t1_ratio=1 / 3)
    assert float(best.move.duration) == float(best.unconstrained.duration) == float(free.move.duration)


@pytest.mark.parametrize("mode", ["T", "both"])
def test_a_constant_force_too_small_for_a_finite_optimum_is_refused_by_its_loss(mode: str) -> None:
    """A gravity of 1e-155 N leaves the round trip's ``c4`` at 2e-314 W (> 0, subnormal): ``T*``
    overflows, and the refusal gives that c4, not a zero force."""
    axis = AxisModel(0.01, 0.1, 0.1, 1.0, 0.0, 1e-155, 1.0, 1.0, 1.0)
    c4 = float(round_trip(axis).c4)
    assert 0.0 < c4 < 1e-300
    with pytest.raises(InputError, match=f"^c4 = {c4!r}: must be > 0 W, and large enough for a finite"):
        optimize(axis, get_law("trapezoidal"), 0.25, mode, t1_ratio=0.25 if mode == "T" else None)


def test_refusals_name_the_field() -> None:
    with pytest.raises(ProfileError, match="poly4567"):
        optimize(AXIS, get_law("poly4567"), 0.25, "t1", duration=1.0)
    for ratio in (0.7, 0.5000001, 0.0, -0.1):  # t1_ratio in (0, 1/2]: refused by its own name
        with pytest.raises(InputError, match=r"^t1_ratio = \S+: must be in \(0, 0.5\]"):
            optimize(AXIS, get_law("trapezoidal"), 0.25, "T", t1_ratio=ratio)
    with pytest.raises(InputError, match="T"):
        optimize(AXIS, get_law("trapezoidal"), 0.25, "t1")


def test_a_triangular_move_is_a_valid_ramp_fraction() -> None:
    """t1_ratio = 1/2 (no cruise) is inside the interval: T* by the closed form, the motor's peak
    speed a triangle's, 2 L / (T Kr)."""
    best = optimize(AXIS, get_law("trapezoidal"), 0.25, "T", t1_ratio=0.5)
    assert float(best.move.t1) == float(best.move.t3) == 0.5 * float(best.move.duration)
    speed = 2.0 * 0.25 / (float(best.move.duration) * AXIS.ratio)
    assert float(motor_peaks(AXIS, best.move).speed) == pytest.approx(speed, rel=1e-12, abs=0.0)
    grid = float(best.move.duration) * np.geomspace(0.5, 2.0, 2001)
    energies = energy_at(AXIS, get_law("trapezoidal"), 0.25, grid, 0.5)
    assert float(best.energy_round_trip) <= float(np.min(energies))


def test_max_T_is_a_finite_positive_time_and_bounds_a_given_T() -> None:
    law = get_law("trapezoidal")
    for bound in (0.0, -0.5, np.inf, np.nan):
        with pytest.raises(InputError, match=r"^max_T = .*: must be a finite number > 0 s$"):
            optimize(AXIS, law, 0.25, "T", t1_ratio=1 / 3, max_duration=bound)
    with pytest.raises(InputError, match=r"^T = 2\.0: exceeds max_T = 1 s$"):
        optimize(AXIS, law, 0.25, "t1", duration=2.0, max_duration=1.0)
    at_bound = optimize(AXIS, law, 0.25, "t1", duration=1.0, max_duration=1.0)
    assert float(at_bound.move.duration) == 1.0 and bool(at_bound.duration_bound_active)


@pytest.mark.parametrize("distance", [0.25, 0.01])
@pytest.mark.parametrize("axis", [AXIS, LOSSY], ids=["closed form", "search"])
def test_a_max_T_above_the_optimum_changes_nothing(axis: AxisModel, distance: float) -> None:
    """T* = 1.376 s over 0.25 m and 0.27 s over 0.01 m (t1 = T/3) on AXIS: bounds of 1.5 T* and
    100 s leave the optimum as it is, in every mode that varies T, and are reported inactive; on
    the lossy axis too, whose optimum the search finds (no asymmetric timing there) to its
    precision: a bound changes the search's grid, so T agrees to 1e-6 and the energy, flat there,
    to 1e-12."""
    law = get_law("trapezoidal")
    modes = (("T", 1 / 3), ("both", None), ("asymmetric", None))
    tolerance = 1e-9 if axis is AXIS else 1e-6
    for mode, ratio in modes if axis is AXIS else modes[:2]:
        free = optimize(axis, law, distance, mode, t1_ratio=ratio)  # type: ignore[arg-type]
        for bound in (1.5 * float(free.move.duration), 100.0):
            bounded = optimize(axis, law, distance, mode, t1_ratio=ratio, max_duration=bound)  # type: ignore[arg-type]
            assert float(bounded.move.duration) == pytest.approx(float(free.move.duration), rel=tolerance)
            assert float(np.asarray(bounded.move.t1)) == pytest.approx(
                float(np.asarray(free.move.t1)), rel=1e-6
            )
            assert float(bounded.energy_round_trip) == pytest.approx(
                float(free.energy_round_trip), rel=1e-12, abs=0
            )
            assert not bool(bounded.duration_bound_active) and bool(bounded.feasible)


def test_without_a_constant_force_the_searched_optimum_is_max_T() -> None:
    """A lossy axis without friction or gravity (c4 = 0): its energy falls as T grows, so the
    search (started at T0 = 1 s, the closed form having none) ends exactly at max_T, reported
    active; without max_T it is refused (there is no minimum)."""
    law = get_law("trapezoidal")
    frictionless = replace(LOSSY, viscous=0.0, resisting_force=0.0)
    for bound in (2.0, 0.4):
        found = optimize(frictionless, law, 0.25, "T", t1_ratio=1 / 3, max_duration=bound)
        assert float(found.move.duration) == bound and bool(found.duration_bound_active)
    with pytest.raises(InputError, match=r"^c4 = 0\.0: must be > 0 W"):
        optimize(frictionless, law, 0.25, "T", t1_ratio=1 / 3)


def test_a_max_T_far_below_the_optimum_is_where_the_search_ends() -> None:
    """A bound below an eighth of the lossless optimum (0.1 s against T0 / 8 = 0.17 s) on the
    lossy axis: the search's bracket ends at the bound, not at T0 / 8 above it, and T = max_T."""
    law = get_law("trapezoidal")
    for mode, ratio in (("T", 1 / 3), ("both", None)):
        found = optimize(LOSSY, law, 0.25, mode, t1_ratio=ratio, max_duration=0.1)  # type: ignore[arg-type]
        assert float(found.move.duration) == 0.1 and bool(found.duration_bound_active)


def bounded_minimum(f: Callable[[float], float], low: float, high: float) -> Any:
    """The minimum of ``f`` on ``[low, high]`` by bounded scalar minimisation (``.x``, ``.fun``),
    to 1e-12: far from the search's grid and golden section."""
    from scipy.optimize import minimize_scalar

    return minimize_scalar(f, bounds=(low, high), method="bounded", options={"xatol": 1e-12})


@pytest.mark.parametrize("efficiency", [0.9, 0.6, 0.45])
@pytest.mark.parametrize("distance", [0.03, 1.2])
def test_the_searched_optimum_is_the_minimum_of_its_energy_to_its_precision(
    efficiency: float, distance: float
) -> None:
    """On a lossy axis (the search path): T* at t1 = T/3, and t1*/T at a fixed T, against bounded
    scalar minimisation of the round trip's energy (``report``), which shares none of the
    search's grid or golden section: T* and t1*/T to 2e-6, the energy to 1e-12.  The
    efficiencies put T* right of its nearest grid point (0.9: 5.40 cells from the bracket's
    start), just right (0.6: 5.04) and left of it (0.45: 4.81)."""
    axis, law = replace(AXIS, efficiency=efficiency), get_law("trapezoidal")

    def energy(duration: float, rho: float) -> float:
        move = law.plan(distance, duration, rho * duration, rho * duration)
        return float(report(axis, move).energy_round_trip)

    searched = optimize(axis, law, distance, "T", t1_ratio=1 / 3)
    duration = float(searched.move.duration)
    reference = bounded_minimum(lambda t: energy(t, 1 / 3), 0.5 * duration, 2.0 * duration)
    assert duration == pytest.approx(reference.x, rel=2e-6)
    assert float(searched.energy_round_trip) == pytest.approx(reference.fun, rel=1e-12, abs=0)
    ramps = optimize(axis, law, distance, "t1", duration=1.2 * duration)
    rho = float(ramps.move.t1) / float(ramps.move.duration)
    reference = bounded_minimum(lambda r: energy(1.2 * duration, r), 5e-3, 0.5)
    assert rho == pytest.approx(reference.x, rel=2e-6)
    assert float(ramps.energy_round_trip) == pytest.approx(reference.fun, rel=1e-12, abs=0)


def test_a_lift_without_regeneration_is_searched_above_its_lossless_optimum() -> None:
    """A lifting axis (400 N of gravity) whose lowering gives nothing back (``consumed``): T* is
    5 % above the net optimum T0 the search's bracket is placed around, and the search finds it
    there, against bounded scalar minimisation of the consumed energy, to 2e-6."""
    axis, law, consumed = replace(AXIS, gravity_force=400.0), get_law("trapezoidal"), Policy("consumed")

    def energy(duration: float) -> float:
        move = law.plan(0.25, duration, duration / 3, duration / 3)
        return float(report(axis, move, policy=consumed).energy_round_trip)

    lossless = float(optimize(axis, law, 0.25, "T", t1_ratio=1 / 3).move.duration)
    found = float(optimize(axis, law, 0.25, "T", t1_ratio=1 / 3, policy=consumed).move.duration)
    reference = bounded_minimum(energy, 0.5 * lossless, 2.0 * lossless)
    assert found > 1.04 * lossless
    assert found == pytest.approx(reference.x, rel=2e-6)


@pytest.mark.parametrize("duration", [3.0, 6.0])
def test_a_searched_ramp_in_the_first_cell_of_the_search_grid(duration: float) -> None:
    """The planetary bench made lossy (eta = 0.9; its t1*/T is 0.021 lossless, Table 4), Test t1
    at T = 3 s and 6 s: t1*/T (0.020, 0.010) lies in the search grid's first cell (5e-3 to 0.050),
    the grid's best point its end and its start, where the golden section must still bracket it:
    against bounded scalar minimisation, to 2e-6."""
    axis = replace(load_plant(PLANTS / "servo_bench_planetary.toml").axis(), efficiency=0.9)
    law, distance = get_law("trapezoidal"), 100 * np.pi / 3

    def energy(rho: float) -> float:
        move = law.plan(distance, duration, duration * rho, duration * rho)
        return float(report(axis, move).energy_round_trip)

    found = optimize(axis, law, distance, "t1", duration=duration)
    rho = float(found.move.t1) / duration
    reference = bounded_minimum(energy, 5e-3, 0.5)
    assert 5e-3 < reference.x < 5e-3 + (0.5 - 5e-3) / 11
    assert rho == pytest.approx(reference.x, rel=2e-6)


def test_a_sweep_is_refused_by_its_first_offending_value() -> None:
    law = get_law("trapezoidal")
    with pytest.raises(InputError, match=r"^t1_ratio = 0\.7: "):
        optimize(AXIS, law, 0.25, "T", t1_ratio=np.array([0.3, 0.7, 0.9]))
    # a gravity of 1e-155 N leaves a subnormal c4 (T* overflows); zero friction and gravity, c4 = 0
    sweep = AxisModel(0.01, 0.1, 0.1, 1.0, 0.0, np.array([1.0, 1e-155, 0.0]), 1.0, 1.0, 1.0)
    c4 = float(np.asarray(round_trip(sweep).c4)[1])
    assert 0.0 < c4 < 1e-300
    with pytest.raises(InputError, match=f"^c4 = {c4!r}: "):
        optimize(sweep, law, 0.25, "T", t1_ratio=1 / 3)


@pytest.mark.parametrize(
    ("mode", "timing"),
    [("T", {"t1_ratio": 0.25}), ("t1", {"duration": 2.0}), ("both", {}), ("asymmetric", {})],
)
def test_a_mode_read_at_run_time_is_its_literal(mode: str, timing: dict[str, float]) -> None:
    """A mode word from the command line is a string of its own: the same optimum as the literal,
    on a lifting axis whose torque limit moves it (the constrained branches compare the mode too)."""
    axis, law = _limited(max_torque=4.5, gravity=95.0 * 9.81 * np.sin(0.3)), get_law("trapezoidal")
    literal = optimize(axis, law, 0.25, mode, **timing)  # type: ignore[arg-type]
    assert bool(literal.constraint_active)
    read = optimize(axis, law, 0.25, fresh(mode), **timing)  # type: ignore[arg-type]
    assert (float(read.move.duration), float(read.move.t1), float(read.move.t3)) == (
        float(literal.move.duration), float(literal.move.t1), float(literal.move.t3),
    )  # fmt: skip
    assert float(read.energy_round_trip) == float(literal.energy_round_trip)


def test_asymmetric_timing_on_a_lossy_axis_is_refused_however_it_is_spelt() -> None:
    with pytest.raises(InputError, match="^vary = 'asymmetric': asymmetric timing needs the net policy"):
        optimize(LOSSY, get_law("trapezoidal"), 0.25, fresh("asymmetric"))  # type: ignore[arg-type]


def test_a_torque_limit_moves_a_searched_optimum_to_the_quickest_move_that_keeps_it() -> None:
    """eta = 0.9 puts the optimiser on the piecewise search.  A torque limit at 0.9 of the free
    optimum's peak: the energy rises on either side of T*, so the best feasible T is the shortest
    that keeps the torque (bisection on the peak); the unconstrained optimum stays the free one."""
    law = get_law("trapezoidal")
    free = optimize(LOSSY, law, 0.25, "T", t1_ratio=1 / 3)
    limited = _torque_limited(LOSSY, free.move, 0.9)
    found = optimize(limited, law, 0.25, "T", t1_ratio=1 / 3)
    quickest = quickest_within_torque(limited, 0.25, np.array([1 / 3]))[0]
    assert float(found.move.duration) == pytest.approx(quickest, rel=1e-6)
    assert bool(found.feasible) and bool(found.constraint_active)
    assert float(found.unconstrained.duration) == float(free.move.duration)


def test_a_binding_torque_limit_on_a_lossy_axis_in_mode_both_against_a_grid_of_moves() -> None:
    """eta = 0.9 (the search path), T and t1 = t3 free, the torque limit at 0.9 of the free
    optimum's peak: the best feasible move lies on the limit's boundary at t1/T = 0.388, off the
    free optimum's 1/3, where a search along T then rho stops.  Against 451 ramp fractions, each
    at 41 durations from its shortest feasible T up to 1.5 times it: the optimiser is at least as
    good as the best of them (1e-9), within 1e-6 of it, feasible, the limit active."""
    law = get_law("trapezoidal")
    free = optimize(LOSSY, law, 0.25, "both")
    limited = _torque_limited(LOSSY, free.move, 0.9)
    rho = np.linspace(0.05, 0.5, 451)[:, None]
    ones = np.ones_like(rho)
    shortest = shortest_within_torque(limited, law, 0.25, rho, rho, 0.3 * ones, 10.0 * ones)
    durations = shortest * np.geomspace(1.0, 1.5, 41)[None, :]
    moves = law.plan(0.25, durations, rho * durations, rho * durations)
    grid = float(np.min(report(limited, moves).energy_round_trip))
    found = optimize(limited, law, 0.25, "both")
    assert bool(found.feasible) and bool(found.constraint_active)
    assert grid * (1.0 - 1e-6) <= float(found.energy_round_trip) <= grid * (1.0 + 1e-9)


def test_an_unmet_max_T_on_a_lossy_axis_gives_the_quickest_move_that_keeps_the_limit() -> None:
    """The search path (eta = 0.9) as the closed form (test_machine_models): the torque limit at
    0.9 of the free optimum's peak.  Under a bound below the quickest move at t1 = T/3 that keeps it
    (bisection on the peak), mode T returns that move, reported infeasible with the bound active;
    mode both under a bound below the quickest move over every ramp returns that one (t1/T about
    1/2, no slower than the best of 41 ramps, within 1e-6)."""
    law = get_law("trapezoidal")
    free = optimize(LOSSY, law, 0.25, "T", t1_ratio=1 / 3)
    limited = _torque_limited(LOSSY, free.move, 0.9)
    at_third = quickest_within_torque(limited, 0.25, np.array([1 / 3]))[0]
    for bound in (0.5 * at_third, 0.95 * at_third):
        unmet = optimize(limited, law, 0.25, "T", t1_ratio=1 / 3, max_duration=bound)
        assert float(unmet.move.duration) == pytest.approx(at_third, rel=1e-9, abs=0.0)
        assert (bool(unmet.feasible), bool(unmet.duration_bound_active)) == (False, True)
    quickest, ramp = quickest_within_torque(limited, 0.25, np.linspace(0.3, 0.5, 41))
    unmet = optimize(limited, law, 0.25, "both", max_duration=0.9 * quickest)
    assert quickest * (1.0 - 1e-6) <= float(unmet.move.duration) <= quickest * (1.0 + 1e-9)
    assert float(np.asarray(unmet.move.t1)) / float(unmet.move.duration) == pytest.approx(ramp, abs=1e-3)
    assert (bool(unmet.feasible), bool(unmet.duration_bound_active)) == (False, True)
    assert float(motor_peaks(limited, unmet.move).torque) <= float(limited.max_torque) * (1.0 + 1e-12)


def test_asymmetric_timing_of_a_distance_sweep_is_each_distance_alone() -> None:
    """Lifting under a torque limit (the asymmetric optimum is asymmetric there): one plant, two
    distances; each element equals its own optimisation, and the unconstrained move is the
    symmetric optimum without the limit."""
    axis = _limited(max_torque=4.5, gravity=95.0 * 9.81 * np.sin(0.3))
    law = get_law("trapezoidal")
    distances = np.array([0.2, 0.3])
    swept = optimize(axis, law, distances, "asymmetric")
    for k, distance in enumerate(distances):
        alone = optimize(axis, law, float(distance), "asymmetric")
        for name in ("duration", "t1", "t3"):
            assert float(np.asarray(getattr(swept.move, name))[k]) == pytest.approx(
                float(getattr(alone.move, name)), rel=1e-9
            )
        unlimited = optimize(_limited(gravity=95.0 * 9.81 * np.sin(0.3)), law, float(distance), "both")
        assert float(alone.unconstrained.duration) == pytest.approx(float(unlimited.move.duration), rel=1e-6)


VISCOUS = AxisModel(0.0066, 0.0117, 95.0, 2000.0, 1.0, 0.0, 1.15, 0.726, 3.65)
"""Viscous friction dominant: T* near ``L sqrt(c2 Iv / c4)``, far above the cubic estimate."""


@pytest.mark.parametrize(
    ("axis", "distance"),
    [(AXIS, 1e-5), (AXIS, 1e-2), (AXIS, 50.0), (AXIS, 5e3), (VISCOUS, 0.25), (VISCOUS, 1e-3)],
)
def test_the_optimal_laws_T_at_every_scale_against_bounded_minimisation(
    axis: AxisModel, distance: float
) -> None:
    """``wT*/2`` from 3e-4 to 20 on AXIS (the distance alone moves it), and an axis whose viscous
    friction dominates: the optimal law's T* is the minimum of its closed-form energy, found by
    bounded scalar minimisation around it."""
    from scipy.optimize import minimize_scalar

    coefficients = round_trip(axis)
    law = get_law("optimal", coefficients)
    found = float(optimize(axis, law, distance, "T").move.duration)
    minimum = minimize_scalar(
        lambda t: float(move_energy(coefficients, law.plan(distance, t))),
        bounds=(found / 3.0, 3.0 * found),
        method="bounded",
        options={"xatol": 1e-12 * found},
    )
    assert found == pytest.approx(float(minimum.x), rel=1e-6)


def test_asymmetric_timing_under_a_max_T_below_the_optimum() -> None:
    """T* = 1.376 s on AXIS; under max_T = 1 s the asymmetric optimum sits at the bound, and there,
    without limits, it is the symmetric one ("both" under the same bound)."""
    law = get_law("trapezoidal")
    asymmetric = optimize(AXIS, law, 0.25, "asymmetric", max_duration=1.0)
    symmetric = optimize(AXIS, law, 0.25, "both", max_duration=1.0)
    assert float(asymmetric.move.duration) == pytest.approx(1.0, rel=1e-9)
    assert bool(asymmetric.duration_bound_active) and bool(asymmetric.feasible)
    assert float(asymmetric.move.t1) == pytest.approx(float(asymmetric.move.t3), rel=1e-4)
    assert float(asymmetric.energy_round_trip) == pytest.approx(float(symmetric.energy_round_trip), rel=1e-9)


def best_feasible_durations(axis, law, distance, r1, r3):  # type: ignore[no-untyped-def]
    """For each shape (t1/T, t3/T) the least-energy T that keeps the axis's max_torque: T* of that
    shape (the closed form's quartic, E(T) falling up to it and rising after), or where T* breaks
    the limit the shortest T up to 8 T* that keeps it (``shortest_within_torque``)."""
    coefficients, limit = round_trip(axis), float(axis.max_torque)
    iv, ia = law.shape_integrals(r1, r3)
    viscous = coefficients.c2 * distance**2 * iv
    quartic = 12.0 * coefficients.c4 * coefficients.c1 * distance**2 * ia
    best = np.sqrt((viscous + np.sqrt(viscous**2 + quartic)) / (2.0 * coefficients.c4))
    free = law.plan(distance, best, r1 * best, r3 * best)
    keeps = np.asarray(motor_peaks(axis, free).torque) <= limit
    return np.where(keeps, best, shortest_within_torque(axis, law, distance, r1, r3, best.copy(), 8.0 * best))


def test_asymmetric_timing_under_a_torque_limit_against_a_grid_of_ramps() -> None:
    """Lifting under a torque limit: for every (t1/T, t3/T) on a 0.02 grid the best T is
    ``best_feasible_durations``; the optimiser is at least as good as the best of the grid, and
    within 1e-4 of it (the grid's own spacing costs about 2e-5)."""
    axis = _limited(max_torque=4.5, gravity=95.0 * 9.81 * np.sin(0.3))
    law, distance, coefficients = get_law("trapezoidal"), 0.25, round_trip(axis)
    fractions = np.linspace(0.02, 0.98, 49)
    r1, r3 = (r.ravel() for r in np.meshgrid(fractions, fractions, indexing="ij"))
    r1, r3 = r1[r1 + r3 <= 1.0], r3[r1 + r3 <= 1.0]
    duration = best_feasible_durations(axis, law, distance, r1, r3)
    grid = np.min(move_energy(coefficients, law.plan(distance, duration, r1 * duration, r3 * duration)))
    found = optimize(axis, law, distance, "asymmetric")
    assert bool(found.feasible)
    assert float(found.energy_round_trip) <= float(grid) * (1.0 + 1e-12)
    assert float(found.energy_round_trip) >= float(grid) * (1.0 - 1e-4)


@pytest.mark.parametrize("limit", [2.7, 2.8, 3.0, 3.15, 3.2, 3.25, 3.3])
def test_a_binding_torque_limit_in_mode_both_against_a_fine_grid_of_ramps(limit: float) -> None:
    """T and t1 = t3 free under a torque limit below the free optimum's 3.44 N m peak: for each of
    4901 ramp fractions rho in [0.01, 0.5] the best T is ``best_feasible_durations``; the optimiser
    is at least as good as the best of them (1e-9) and within 1e-6 of it (seven limits, so the best
    ramp, 0.356 to 0.448, falls at different places between the optimiser's 48 scanned ones)."""
    axis = _limited(max_torque=limit)
    law, distance, coefficients = get_law("trapezoidal"), 0.25, round_trip(axis)
    rho = np.linspace(0.01, 0.5, 4901)
    duration = best_feasible_durations(axis, law, distance, rho, rho)
    grid = float(
        np.min(move_energy(coefficients, law.plan(distance, duration, rho * duration, rho * duration)))
    )
    found = optimize(axis, law, distance, "both")
    assert bool(found.feasible) and bool(found.constraint_active)
    assert grid * (1.0 - 1e-6) <= float(found.energy_round_trip) <= grid * (1.0 + 1e-9)


@pytest.mark.parametrize("slack", [1.002, 1.005, 1.01, 1.03])
def test_a_binding_torque_limit_and_a_max_T_in_mode_both_against_a_fine_grid_of_ramps(slack: float) -> None:
    """A 3 N m limit (below the free optimum's 3.44 N m) and max_T a little above the quickest
    move that keeps it, 1.562 s (the bound binds up to 1.019 times it, where the limited optimum
    lies): for each of 4901 ramp fractions the best T within the bound is
    ``best_feasible_durations`` cut at max_T, where that keeps the limit.  The optimiser keeps both,
    is at least as good as the best of them (1e-9) and within 1e-4 of it (the feasible ramps' edge
    is steep: the grid's spacing costs up to 6e-6), at the bound (1e-6) where that binds, and says so."""
    axis = _limited(max_torque=3.0)
    law, distance, coefficients = get_law("trapezoidal"), 0.25, round_trip(axis)
    rho = np.linspace(0.01, 0.5, 4901)
    ones = np.ones_like(rho)
    quickest = shortest_within_torque(axis, law, distance, rho, rho, 0.1 * ones, 10.0 * ones)
    bound = slack * float(np.min(quickest))
    duration = np.minimum(best_feasible_durations(axis, law, distance, rho, rho), bound)
    moves = law.plan(distance, duration, rho * duration, rho * duration)
    keeps = np.asarray(motor_peaks(axis, moves).torque) <= 3.0 * (1.0 + 1e-12)
    grid = float(np.min(np.asarray(move_energy(coefficients, moves))[keeps]))
    found = optimize(axis, law, distance, "both", max_duration=bound)
    assert bool(found.feasible) and float(found.move.duration) <= bound * (1.0 + 1e-12)
    assert bool(found.duration_bound_active) == (slack < 1.019)
    assert float(found.move.duration) >= bound * (1.0 - 1e-6) or slack > 1.019
    assert grid * (1.0 - 1e-4) <= float(found.energy_round_trip) <= grid * (1.0 + 1e-9)


@pytest.mark.parametrize("axis", [AXIS, LOSSY], ids=["closed form", "search"])
def test_a_limit_no_T_can_meet_under_a_max_T_gives_the_free_move_within_it(axis: AxisModel) -> None:
    """A torque limit of 1.9 N m, below the friction's 2.02 N m (no move keeps it, at any T): in mode
    both under max_T = 1 s or 10 s the move is the free one within the bound, reported infeasible."""
    law = get_law("trapezoidal")
    unreachable = replace(axis, max_torque=1.9)
    for bound in (1.0, 10.0):  # 10 s: slow enough that the quickest move's peak is within 2x
        found = optimize(unreachable, law, 0.25, "both", max_duration=bound)
        free = optimize(unreachable, law, 0.25, "both", max_duration=bound, constrained=False)
        assert not bool(found.feasible)
        assert float(found.move.duration) == float(free.move.duration)
        assert float(found.move.t1) == float(free.move.t1)


def test_words_read_at_run_time_take_the_same_search_path() -> None:
    """On the search path (eta = 0.9) under a binding torque limit, ``--vary both`` and ``--vary t1``
    read as strings of their own give the literal's move to the bit; mode t1 keeps its T and is at
    least as good as the best feasible of 2000 ramp fractions at that T."""
    law = get_law("trapezoidal")
    free = optimize(LOSSY, law, 0.25, "t1", duration=1.3)
    limited = _torque_limited(LOSSY, free.move, 0.97)
    for mode, timing in (("both", {}), ("t1", {"duration": 1.3})):
        literal = optimize(limited, law, 0.25, mode, **timing)  # type: ignore[arg-type]
        read = optimize(limited, law, 0.25, fresh(mode), **timing)  # type: ignore[arg-type]
        assert bool(literal.constraint_active) and bool(literal.feasible)
        assert float(read.move.duration) == float(literal.move.duration)
        assert float(read.move.t1) == float(literal.move.t1)
    fixed = optimize(limited, law, 0.25, "t1", duration=1.3)
    assert float(fixed.move.duration) == 1.3
    rho = np.linspace(0.01, 0.5, 2000)
    moves = law.plan(0.25, 1.3, rho * 1.3, rho * 1.3)
    keeps = np.asarray(motor_peaks(limited, moves).torque) <= float(limited.max_torque)
    grid = float(np.min(np.asarray(report(limited, moves).energy_round_trip)[keeps]))
    assert float(fixed.energy_round_trip) <= grid * (1.0 + 1e-9)


@pytest.mark.parametrize(("mode", "timing"), [("T", {"t1_ratio": 1 / 3}), ("both", {})])
def test_words_read_at_run_time_take_the_closed_form(mode: str, timing: dict[str, float]) -> None:
    """``--vary both --regeneration net`` are strings of their own: without limits the optimum is
    the closed form's, to the bit."""
    law = get_law("trapezoidal")
    literal = optimize(AXIS, law, 0.25, mode, **timing)  # type: ignore[arg-type]
    read = optimize(AXIS, law, 0.25, fresh(mode), policy=Policy.parse(fresh("net")), **timing)  # type: ignore[arg-type]
    assert (float(read.move.duration), float(read.move.t1)) == (
        float(literal.move.duration),
        float(literal.move.t1),
    )
    assert float(read.energy_round_trip) == float(literal.energy_round_trip)


def test_max_T_checks_a_given_T_only_where_T_is_fixed() -> None:
    """A T below the bound is accepted, however the mode is spelt; a T above it is refused in mode
    t1 only ("both" varies T and ignores a given one)."""
    law = get_law("trapezoidal")
    below = optimize(AXIS, law, 0.25, fresh("t1"), duration=0.8, max_duration=1.0)  # type: ignore[arg-type]
    assert float(below.move.duration) == 0.8 and not bool(below.duration_bound_active)
    with pytest.raises(InputError, match=r"^T = 2\.0: exceeds max_T = 1 s$"):
        optimize(AXIS, law, 0.25, fresh("t1"), duration=2.0, max_duration=1.0)  # type: ignore[arg-type]
    varied = optimize(AXIS, law, 0.25, "both", duration=2.0, max_duration=1.5)
    assert float(varied.move.duration) == pytest.approx(1.376, rel=1e-3)


def test_the_searched_optimum_in_every_mode_and_unconstrained_on_request() -> None:
    """eta = 0.9 (the piecewise search): "both" and "t1" are searched too (both at least as good as
    T at t1 = T/3); with constrained=False a torque limit the free optimum breaks is ignored, and
    the move is reported infeasible."""
    law = get_law("trapezoidal")
    at_third = optimize(LOSSY, law, 0.25, "T", t1_ratio=1 / 3)
    both = optimize(LOSSY, law, 0.25, "both")
    assert float(both.energy_round_trip) <= float(at_third.energy_round_trip) * (1.0 + 1e-9)
    fixed = optimize(LOSSY, law, 0.25, "t1", duration=float(at_third.move.duration))
    assert float(fixed.energy_round_trip) <= float(at_third.energy_round_trip) * (1.0 + 1e-9)
    limited = _torque_limited(LOSSY, at_third.move, 0.9)
    ignored = optimize(limited, law, 0.25, "T", t1_ratio=1 / 3, constrained=False)
    assert float(ignored.move.duration) == float(at_third.move.duration)
    assert not bool(ignored.feasible) and not bool(ignored.constraint_active)


@pytest.mark.parametrize("efficiency", [1.0, 0.9])
@pytest.mark.parametrize("policy", ["net", "consumed", "bus"])
def test_the_optimum_reports_the_energy_of_its_policy(efficiency: float, policy: str) -> None:
    """Lifting with a 0.3 s dwell at each end: the energy optimize() reports for its move is what
    report() prices that move at under the same policy, holding included, and the consumed and
    bus prices of a lifting round trip exceed its net energy (the descent regenerates)."""
    axis = AxisModel(
        0.0066, 0.0117, 95.0, 0.161, 305.5, 95.0 * 9.81 * np.sin(0.3), 1.15, 0.726, 3.65,
        efficiency=efficiency,
    )  # fmt: skip
    law, chosen = get_law("trapezoidal"), Policy.parse(policy)
    found = optimize(axis, law, 0.25, "T", t1_ratio=1 / 3, dwell=0.3, policy=chosen)
    priced = report(axis, found.move, dwell=0.3, policy=chosen)
    assert float(found.energy_round_trip) == pytest.approx(
        float(priced.energy_round_trip), rel=1e-12, abs=0.0
    )
    assert float(found.energy_one_way) == pytest.approx(float(priced.energy_one_way), rel=1e-12, abs=0.0)
    net = report(axis, found.move, dwell=0.3)
    assert float(priced.energy_dwell) > 0.0
    if policy != "net":
        assert float(found.energy_round_trip) > float(net.energy_round_trip) * (1.0 + 1e-3)


def test_a_speed_limit_at_fixed_T_shortens_the_ramps_and_says_so() -> None:
    """At fixed T a lower peak speed needs shorter ramps (v = L / (T - t1)): a speed limit below
    the free optimum's moves rho down to the boundary, and the constraint is reported active."""
    law = get_law("trapezoidal")
    free = optimize(AXIS, law, 0.25, "t1", duration=1.0)
    speed = float(motor_peaks(AXIS, free.move).speed)
    limited = optimize(_limited(max_speed=0.95 * speed), law, 0.25, "t1", duration=1.0)
    assert float(limited.move.t1) < float(free.move.t1)
    assert float(motor_peaks(AXIS, limited.move).speed) == pytest.approx(0.95 * speed, rel=1e-9)
    assert bool(limited.feasible) and bool(limited.constraint_active)


@pytest.mark.parametrize("efficiency", [1.0, 0.9])
@pytest.mark.parametrize(
    ("mode", "timing"), [("T", {"t1_ratio": 1 / 3}), ("t1", {"duration": 1.4}), ("both", {})]
)
def test_a_torque_limited_sweep_of_plants_is_each_plant_alone(
    efficiency: float, mode: str, timing: dict[str, float]
) -> None:
    """Four load masses, each with its own torque limit: below the free optimum's peak (binding,
    twice), above it (free), and below the friction's 2.02 N m (unreachable).  Each element of the
    sweep is the optimum of its plant alone, and the limit is active exactly where it binds."""
    masses = np.array([60.0, 95.0, 140.0, 200.0])
    sweep = replace(LOSSY, load_inertia=masses, efficiency=efficiency)
    law = get_law("trapezoidal")
    free_peaks = motor_peaks(sweep, optimize(sweep, law, 0.25, mode, **timing).move).torque  # type: ignore[arg-type]
    limits = np.append(np.array([0.97, 1.05, 0.98]) * free_peaks[:3], 1.0)
    many = optimize(replace(sweep, max_torque=limits), law, 0.25, mode, **timing)  # type: ignore[arg-type]
    assert many.constraint_active.tolist() == [True, False, True, False]
    assert many.feasible.tolist() == [True, True, True, False]
    for k, (mass, limit) in enumerate(zip(masses, limits, strict=True)):
        plant = replace(sweep, load_inertia=float(mass), max_torque=float(limit))
        one = optimize(plant, law, 0.25, mode, **timing)  # type: ignore[arg-type]
        move = many.move
        assert np.broadcast_to(move.duration, move.shape)[k] == pytest.approx(
            float(one.move.duration), rel=1e-9, abs=0.0
        )
        assert np.broadcast_to(move.t1, move.shape)[k] == pytest.approx(float(one.move.t1), rel=1e-6, abs=0.0)
        assert many.energy_round_trip[k] == pytest.approx(float(one.energy_round_trip), rel=1e-12, abs=0.0)
        assert (bool(many.feasible[k]), bool(many.constraint_active[k])) == (
            bool(one.feasible),
            bool(one.constraint_active),
        )


def test_asymmetric_timing_under_a_torque_limit_and_a_max_T_only_an_asymmetric_move_meets() -> None:
    """Lifting under 4.5 N m: the quickest symmetric move that keeps the limit takes 1.90 s, an
    asymmetric one (long acceleration, short braking) 1.44 s.  Under max_T = 1.5 s the optimum is at
    the bound, feasible, and within 1e-4 of the best feasible shape of a 0.005 grid there (the
    optimum lies on the limit's boundary, which a grid point may graze: the grid's best here has a
    margin of -4e-6; SLSQP now stops near its start here, with numpy 2.3-2.4 and scipy 1.16-1.17
    alike, for a cause not yet found);
    under max_T = 1.2 s nothing meets it, and the move is the quickest symmetric one (by bisection
    over a grid of ramps, to the grid's 1e-6), reported infeasible, whatever the bound."""
    axis = _limited(max_torque=4.5, gravity=95.0 * 9.81 * np.sin(0.3))
    law, coefficients = get_law("trapezoidal"), round_trip(axis)
    fractions = np.linspace(0.005, 0.995, 199)
    r1, r3 = (r.ravel() for r in np.meshgrid(fractions, fractions, indexing="ij"))
    r1, r3 = r1[r1 + r3 <= 1.0], r3[r1 + r3 <= 1.0]
    moves = law.plan(0.25, 1.5, r1 * 1.5, r3 * 1.5)
    keeps = np.asarray(motor_peaks(axis, moves).torque) <= 4.5
    grid = float(np.min(move_energy(coefficients, moves)[keeps]))
    found = optimize(axis, law, 0.25, "asymmetric", max_duration=1.5)
    assert float(found.move.duration) == pytest.approx(1.5, rel=1e-9, abs=0.0)
    assert bool(found.feasible) and bool(found.duration_bound_active)
    assert float(motor_peaks(axis, found.move).torque) <= 4.5 * (1.0 + 1e-9)
    assert grid * (1.0 - 1e-4) <= float(found.energy_round_trip) <= grid * (1.0 + 1e-4)
    quickest, rho = quickest_within_torque(axis, 0.25, np.linspace(0.05, 0.5, 10))
    assert quickest == pytest.approx(1.8986, rel=1e-4) and rho == 0.5
    for bound in (1.2, 1.0):
        unmet = optimize(axis, law, 0.25, "asymmetric", max_duration=bound)
        assert not bool(unmet.feasible)
        assert float(motor_peaks(axis, unmet.move).torque) <= 4.5 * (1.0 + 1e-9)
        assert quickest * (1.0 - 1e-6) <= float(unmet.move.duration) <= quickest * (1.0 + 1e-12)
        assert float(unmet.move.t1) == float(unmet.move.t3)  # symmetric, nearly triangular
        assert 0.49 <= float(unmet.move.t1) / float(unmet.move.duration) <= 0.5


def test_asymmetric_timing_under_a_torque_limit_and_a_max_T_the_optimum_keeps() -> None:
    """Lifting under 6 N m the asymmetric optimum takes 1.19 s: a max_T of 2 s changes nothing."""
    axis = _limited(max_torque=6.0, gravity=95.0 * 9.81 * np.sin(0.3))
    law = get_law("trapezoidal")
    free = optimize(axis, law, 0.25, "asymmetric")
    bounded = optimize(axis, law, 0.25, "asymmetric", max_duration=2.0)
    assert float(free.move.duration) < 1.2 and bool(free.feasible) and bool(bounded.feasible)
    assert not bool(bounded.duration_bound_active)
    for name in ("duration", "t1", "t3"):
        assert float(getattr(bounded.move, name)) == pytest.approx(
            float(getattr(free.move, name)), rel=1e-12, abs=0.0
        )
