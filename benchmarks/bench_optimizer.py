"""Closed-form optimiser vs the obvious numerical approach; vectorised throughput.

Run:  python benchmarks/bench_optimizer.py

1. The four Table 2 problems (Test T and Test t1, trapezoidal and cycloidal),
   solved (a) by servo_energy.optimize (closed form + analytic roots) and
   (b) by scipy.optimize.minimize_scalar over an energy computed with
   scipy.integrate.quad of e(t) i(t).  Both run here, side by side, and must
   agree on the optimum.
2. Optimisations per second for 10^5 random plants in one vectorised call.

Prints a markdown table for docs/performance.md.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from servo_energy.coefficients import current_voltage, round_trip
from servo_energy.energy import move_energy
from servo_energy.laws import get_law
from servo_energy.optimize import optimal_duration, optimal_ramp_fraction, optimize
from servo_energy.plant import AxisModel
from servo_energy.plant_record import load_plant

ROOT = Path(__file__).resolve().parents[1]
AXIS = load_plant(ROOT / "plants" / "cartesian_axis.toml").axis()
L = 0.25
PROBLEMS = [("trapezoidal", "T"), ("trapezoidal", "t1"), ("cycloidal", "T"), ("cycloidal", "t1")]


def numerical_energy(law, duration: float, ramp: float) -> float:  # type: ignore[no-untyped-def]
    """Round-trip energy by quadrature of e(t) i(t) (horizontal axis: 2 x one way)."""
    b = current_voltage(AXIS, 1)
    move = law.plan(L, duration, ramp, ramp)

    def power(t: float) -> float:
        kin = move.at_time(t)
        v, a = float(kin.v), float(kin.a)
        return (b.b4 + b.b5 * v + b.b6 * a) * (b.b1 + b.b2 * v + b.b3 * a)

    points = [ramp, duration - ramp]
    return 2.0 * quad(power, 0.0, duration, points=points, epsrel=1e-10, limit=200)[0]


def numerical_optimum(profile: str, test: str) -> float:
    law = get_law(profile)
    if test == "T":
        found = minimize_scalar(
            lambda T: numerical_energy(law, T, T / 3),
            bounds=(0.3, 5.0),
            method="bounded",
            options={"xatol": 1e-6},
        )
    else:
        found = minimize_scalar(
            lambda t: numerical_energy(law, 1.0, t),
            bounds=(0.01, 0.5),
            method="bounded",
            options={"xatol": 1e-6},
        )
    return float(found.x)


def closed_form_optimum(profile: str, test: str) -> float:
    """The optimiser proper: the optimum and its round-trip energy, from the closed form."""
    law = get_law(profile)
    coefficients = round_trip(AXIS)
    if test == "T":
        duration = float(optimal_duration(coefficients, law, L, 1 / 3))
        move = law.plan(L, duration, duration / 3, duration / 3)
    else:
        rho = float(optimal_ramp_fraction(coefficients, law, L, 1.0))  # type: ignore[arg-type]
        move = law.plan(L, 1.0, rho, rho)
    move_energy(coefficients, move)
    return float(move.duration) if test == "T" else float(move.t1)  # type: ignore[arg-type]


def full_report(profile: str, test: str) -> float:
    """``optimize()`` as the CLI calls it: optimum, energies, 2049-sample peak and limit check."""
    law = get_law(profile)
    if test == "T":
        return float(optimize(AXIS, law, L, "T", t1_ratio=1 / 3).move.duration)
    return float(optimize(AXIS, law, L, "t1", duration=1.0).move.t1)  # type: ignore[arg-type]


def timed(function, repeats: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """(result, best seconds per call over ``repeats`` calls)."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return result, best


def random_plants(n: int, seed: int = 0) -> AxisModel:
    rng = np.random.default_rng(seed)
    return AxisModel(
        ratio=rng.uniform(0.002, 0.02, n),
        motor_inertia=10 ** rng.uniform(-4, -1, n),
        load_inertia=rng.uniform(1.0, 300.0, n),
        viscous=10 ** rng.uniform(-2, 2, n),
        resisting_force=rng.uniform(10.0, 800.0, n),
        gravity_force=0.0,
        torque_constant=rng.uniform(0.3, 3.0, n),
        back_emf_constant=rng.uniform(0.3, 3.0, n),
        resistance=10 ** rng.uniform(-1, 1, n),
    )


def main() -> None:
    print(
        "| Table 2 problem | closed form / us | with peak check / us | quad + minimize_scalar / ms "
        "| speed-up (closed form, with check) | optimum (closed, numerical) |"
    )
    print("|---|---|---|---|---|---|")
    ratios, checked = [], []
    for profile, test in PROBLEMS:
        closed, t_closed = timed(lambda p=profile, t=test: closed_form_optimum(p, t), 200)
        _, t_full = timed(lambda p=profile, t=test: full_report(p, t), 50)
        numeric, t_numeric = timed(lambda p=profile, t=test: numerical_optimum(p, t), 3)
        assert abs(closed - numeric) < 1e-4, (profile, test, closed, numeric)
        ratios.append(t_numeric / t_closed)
        checked.append(t_numeric / t_full)
        print(
            f"| {profile} Test {test} | {1e6 * t_closed:.1f} | {1e6 * t_full:.0f} | {1e3 * t_numeric:.1f} "
            f"| {ratios[-1]:.0f}x, {checked[-1]:.0f}x | {closed:.6f}, {numeric:.6f} |"
        )
    mean = np.exp(np.mean(np.log(ratios)))
    print(
        f"\nGeometric-mean speed-up: {mean:.0f}x (closed form), "
        f"{np.exp(np.mean(np.log(checked))):.0f}x (with the peak/limit check)\n"
    )

    n = 100_000
    plants = random_plants(n)
    print(f"| vectorised, {n} random plants | seconds | optimisations/s |")
    print("|---|---|---|")
    cases = [
        ("trapezoidal Test T (closed form)", "trapezoidal", "T", {"t1_ratio": 1 / 3}),
        ("cycloidal Test t1 (bisection)", "cycloidal", "t1", {"duration": 1.0}),
        ("trapezoidal both (nested bisection)", "trapezoidal", "both", {}),
        ("optimal law Test T (bisection)", "optimal", "T", {}),
    ]
    for label, profile, mode, extra in cases:
        law = get_law(profile, round_trip(plants))
        _, seconds = timed(lambda law=law, mode=mode, extra=extra: optimize(plants, law, L, mode, **extra), 3)
        print(f"| {label} | {seconds:.3f} | {n / seconds:,.0f} |")

    # the same calls with the Cartesian record's limits (314 rad/s, 11.4 N m): exact peaks, no sampling
    cartesian = load_plant(ROOT / "plants" / "cartesian_axis.toml").axis()
    rng = np.random.default_rng(1)
    limited = dataclasses.replace(
        cartesian, load_inertia=rng.uniform(20.0, 200.0, n), viscous=rng.uniform(0.0, 100.0, n)
    )
    print(f"\n| with the motor's limits, {n} Cartesian loads | seconds | optimisations/s | feasible |")
    print("|---|---|---|---|")
    cases += [("4-5-6-7 Test T (closed form)", "poly4567", "T", {})]
    for label, profile, mode, extra in cases:
        law = get_law(profile, round_trip(limited))
        best, seconds = timed(
            lambda law=law, mode=mode, extra=extra: optimize(limited, law, L, mode, **extra), 3
        )
        print(f"| {label} | {seconds:.3f} | {n / seconds:,.0f} | {np.mean(best.feasible):.0%} |")
    binding_limit()


def binding_limit(n: int = 8) -> None:
    """A torque limit below the free optimum's peak (3.3 N m on the paper's axis, 60-95 kg loads),
    lossless (the closed form) and behind a 90 % transmission (the search): mode T finds T for the
    whole sweep at once, t1 and both solve each plant alone."""
    paper = AxisModel(0.0066, 0.0117, 95.0, 0.161, 305.5, 0.0, 1.15, 0.726, 3.65, None, 3.3)
    law = get_law("trapezoidal")
    header = f"a binding 3.3 N m torque limit, {n} loads"
    print(f"\n| {header} | path | seconds | optimisations/s | limit active |")
    print("|---|---|---|---|---|")
    for efficiency, path in ((1.0, "closed form"), (0.9, "search")):
        plants = dataclasses.replace(paper, load_inertia=np.linspace(60.0, 95.0, n), efficiency=efficiency)
        for mode, extra in (("T", {"t1_ratio": 1 / 3}), ("t1", {"duration": 1.4}), ("both", {})):
            best, seconds = timed(lambda m=mode, x=extra, p=plants: optimize(p, law, L, m, **x), 1)
            active = np.mean(best.constraint_active)
            print(f"| trapezoidal {mode} | {path} | {seconds:.2f} | {n / seconds:,.1f} | {active:.0%} |")


if __name__ == "__main__":
    main()
