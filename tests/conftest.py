"""Shared strategies and helpers: random plants, laws and timings."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings
from hypothesis import strategies as st

from servo_energy.coefficients import round_trip
from servo_energy.energy import motor_peaks
from servo_energy.laws import PROFILES, get_law
from servo_energy.plant import AxisModel

# CI runs one fixed, reproducible set of examples; local runs explore new ones each time.  Neither
# has a deadline: on a shared machine a slow example is load, not a bug.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

ROOT = Path(__file__).resolve().parents[1]
PLANTS = ROOT / "plants"


def fresh(text: str) -> str:
    """``text`` as a string object of its own, as a word read from a file or the command line is
    (not the interned literal of the same value): code must compare it by value."""
    built = "".join(list(text))
    assert built == text and built is not text
    return built


def shortest_within_torque(  # type: ignore[no-untyped-def]
    axis: AxisModel, law, distance: float, r1: np.ndarray, r3: np.ndarray, fast: np.ndarray, slow: np.ndarray
) -> np.ndarray:
    """For each shape ``(t1/T, t3/T)`` the shortest T in ``[fast, slow]``, s, whose motor peak
    torque keeps within the axis's ``max_torque``: 60 geometric bisections (the peak falls as T
    grows), ending on the side that keeps (``slow`` itself where nothing in the bracket does)."""
    limit = float(axis.max_torque)
    for _ in range(60):
        middle = np.sqrt(slow * fast)
        move = law.plan(distance, middle, r1 * middle, r3 * middle)
        keeps = np.asarray(motor_peaks(axis, move).torque) <= limit
        slow, fast = np.where(keeps, middle, slow), np.where(keeps, fast, middle)
    return np.asarray(slow)


def quickest_within_torque(axis: AxisModel, distance: float, ramps: np.ndarray) -> tuple[float, float]:
    """``(T, rho)``: the shortest symmetric trapezoid over ``distance`` whose peak torque keeps
    within the axis's ``max_torque`` (``shortest_within_torque`` between 0.1 s and 10 s), at the
    best of the ramp fractions ``rho = t1/T`` given (the first, where several tie)."""
    ramps = np.asarray(ramps, dtype=float)
    ends = np.ones_like(ramps)
    durations = shortest_within_torque(
        axis, get_law("trapezoidal"), distance, ramps, ramps, 0.1 * ends, 10.0 * ends
    )
    best = int(np.argmin(durations))
    return float(durations[best]), float(ramps[best])


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Floats spread evenly in log scale over [lo, hi]."""
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0**e))


def maybe_zero(strategy: st.SearchStrategy[float]) -> st.SearchStrategy[float]:
    return st.one_of(st.just(0.0), strategy)


@st.composite
def axes(draw: st.DrawFn) -> AxisModel:
    """A random plausible axis: belt or gear, with friction, brake and gravity."""
    belt = draw(st.booleans())
    ratio = draw(log_uniform(1e-3, 0.1) if belt else log_uniform(0.01, 1.0))
    torque_constant = draw(log_uniform(0.05, 5.0))
    load = draw(maybe_zero(log_uniform(0.1, 500.0) if belt else log_uniform(1e-5, 1.0)))
    return AxisModel(
        ratio=ratio,
        motor_inertia=draw(log_uniform(1e-5, 0.1)),
        load_inertia=load,
        viscous=draw(maybe_zero(log_uniform(1e-3, 500.0))),
        resisting_force=draw(maybe_zero(log_uniform(1e-2, 1000.0))),
        gravity_force=draw(st.floats(-1.0, 1.0)) * load * 9.81 if belt else 0.0,
        torque_constant=torque_constant,
        back_emf_constant=torque_constant * draw(st.floats(0.5, 1.5)),
        resistance=draw(log_uniform(0.05, 20.0)),
    )


@st.composite
def moves(draw: st.DrawFn, axis: AxisModel):  # type: ignore[no-untyped-def]
    """A random move of a random law on ``axis``: distance, T and (for ramp laws) t1, t3."""
    law = get_law(draw(st.sampled_from(PROFILES)), round_trip(axis))
    distance = draw(log_uniform(1e-3, 10.0))
    duration = draw(log_uniform(0.05, 30.0))
    if not law.has_ramp_times:
        return law.plan(distance, duration)
    rho1 = draw(st.floats(0.01, 0.98))
    rho3 = draw(st.floats(0.01, 1.0 - rho1))
    return law.plan(distance, duration, rho1 * duration, rho3 * duration)


def phase_mesh(move) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Cut points for a fixed-order quadrature of ``move``: 400 equal intervals per phase, graded
    geometrically towards each phase edge down to 1e-14 of the phase (the optimal law's boundary
    layers of width 1/w, however thin, fall on intervals a fraction of their distance to the edge)."""
    edges = [float(b) for b in move.breakpoints()]
    cuts = []
    for lo, hi in zip(edges, edges[1:], strict=False):
        graded = (hi - lo) * 0.4 * 0.85 ** np.arange(0, 190)
        cuts.append(np.concatenate([np.linspace(lo, hi, 401), lo + graded, hi - graded]))
    return np.unique(np.concatenate(cuts))


def gauss_legendre(cuts: np.ndarray, order: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights, each of shape (intervals, order), of the ``order``-point Gauss-Legendre
    rule on every interval between ``cuts``: ``int f dt = sum(weights * f(nodes))``. The nodes lie
    inside the intervals, so a function smooth between cuts is integrated to rounding."""
    x, w = np.polynomial.legendre.leggauss(order)
    a, b = cuts[:-1, None], cuts[1:, None]
    half = 0.5 * (b - a)
    return 0.5 * (a + b) + half * x, half * w


@pytest.fixture(scope="session")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The FMUs, built once per test session by the project's own build."""
    from servo_energy.fmi.build import build_fmus

    folder = tmp_path_factory.mktemp("fmus")
    build_fmus(folder)
    return folder


def periodic_capacitor(
    energies: np.ndarray, capacity: float, most: int = 100_000
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The capacitor's periodic cycle found the long way: cycle after cycle from empty until one
    ends exactly where it began (J per piece, > 0 drawn from the capacitor, < 0 returned to it):
    ``(grid, chopper, level before)`` per piece, J."""
    stored = 0.0
    for _ in range(most):
        start, grid, chopper, before = stored, [], [], []
        for energy in energies:
            before.append(stored)
            level = stored - energy
            grid.append(max(-level, 0.0))
            chopper.append(max(level - capacity, 0.0))
            stored = min(max(level, 0.0), capacity)
        if stored == start:
            return np.array(grid), np.array(chopper), np.array(before)
    raise AssertionError(f"no periodic cycle within {most} cycles")


def random_capacitor_cycles(seed: int, count: int, pieces: int) -> tuple[np.ndarray, np.ndarray]:
    """``count`` cycles of ``pieces`` signed energies each (J; a row each), of either overall sign,
    and a capacity for each (J), from 0.01 to 30 times a piece's typical energy."""
    rng = np.random.default_rng(seed)
    energies = rng.normal(size=(count, pieces)) * rng.exponential(size=(count, pieces))
    return energies, 10.0 ** rng.uniform(-2.0, 1.5, size=count)


def scenario_copy(tmp_path: Path, name: str, *replacements: tuple[str, str]) -> Path:
    """A shipped scenario copied to ``tmp_path``, its plant path made absolute, text replaced."""
    text = (ROOT / "scenarios" / f"{name}.toml").read_text().replace("../plants/", f"{PLANTS}/")
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    """``servo-energy ARGS`` as a user runs it, from the repository's root: its exit status, stdout
    and stderr (a run that hangs fails after 600 s)."""
    return subprocess.run(
        [sys.executable, "-m", "servo_energy", *args], capture_output=True, text=True, cwd=ROOT, timeout=600
    )


def run_command(scenario: Path, fmus: Path, *extra: str) -> list[str]:
    """``servo-energy run`` of ``scenario``, one round trip per point, with the session's FMUs."""
    return [
        sys.executable,
        "-m",
        "servo_energy",
        "run",
        str(scenario),
        "--round-trips",
        "1",
        "--fmus",
        str(fmus),
        *extra,
    ]
