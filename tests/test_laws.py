"""Every motion law: rest-to-rest, self-consistent kinematics, closed-form integrals."""

from __future__ import annotations

import tomllib

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from conftest import gauss_legendre, log_uniform, phase_mesh
from servo_energy.coefficients import round_trip
from servo_energy.errors import InputError, ProfileError
from servo_energy.laws import PROFILES, OptimalLaw, get_law
from servo_energy.laws.optimal import cost_shape, cost_shape_slope, shape_integrals
from servo_energy.piecewise import NODES
from servo_energy.plant import AxisModel

pytestmark = pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # reference quad noise


def test_each_law_is_found_by_a_name_read_from_a_file() -> None:
    """A profile parsed from TOML is a new string, not the interned literal: every law, the
    optimal one with its plant's ``w = sqrt(c2 / c1)``, is found by its name's value; an unknown
    name, or the optimal law without its plant, is refused by name."""
    axis = AxisModel(0.0066, 0.0117, 95.0, 0.161, 305.5, 0.0, 1.15, 0.726, 3.65)
    coefficients = round_trip(axis)
    for name in PROFILES:
        parsed = tomllib.loads(f'profile = "{name}"')["profile"]
        assert parsed == name and parsed is not name
        law = get_law(parsed, coefficients)
        assert law.name == name
    ratio = get_law(parsed, coefficients).weight_ratio  # the last name: "optimal"
    assert ratio == pytest.approx((coefficients.c2 / coefficients.c1) ** 0.5, rel=1e-15)
    with pytest.raises(InputError, match=r"^profile = 's-curve': unknown; choose one of trapezoidal, "):
        get_law("s-curve")
    with pytest.raises(InputError, match=r"^profile = 'optimal': needs the plant's energy coefficients$"):
        get_law("optimal")


def _law(name: str, w: float = 3.0):
    return OptimalLaw(w) if name == "optimal" else get_law(name)


@st.composite
def planned(draw: st.DrawFn):  # type: ignore[no-untyped-def]
    name = draw(st.sampled_from(PROFILES))
    law = _law(name, draw(st.one_of(st.just(0.0), log_uniform(1e-4, 300.0))))
    distance, duration = draw(log_uniform(1e-3, 10.0)), draw(log_uniform(0.05, 30.0))
    if not law.has_ramp_times:
        return law.plan(distance, duration)
    rho1 = draw(st.floats(0.01, 0.98))
    rho3 = draw(st.floats(0.01, 1.0 - rho1))
    return law.plan(distance, duration, rho1 * duration, rho3 * duration)


@settings(max_examples=150, deadline=None)
@given(planned())
def test_rest_to_rest(move) -> None:  # type: ignore[no-untyped-def]
    ends = move.at_time(np.array([0.0, float(move.duration)]))
    assert ends.q[0] == pytest.approx(0.0, abs=1e-12 * move.distance)
    assert ends.q[1] == pytest.approx(move.distance, rel=1e-12)
    np.testing.assert_allclose(ends.v, 0.0, atol=1e-12 * move.distance / move.duration)


@settings(max_examples=150, deadline=None)
@given(planned())
def test_closed_form_integrals_equal_quadrature(move) -> None:  # type: ignore[no-untyped-def]
    nodes, weights = gauss_legendre(phase_mesh(move))
    kin = move.at_time(nodes)
    int_v2, int_a2 = float(np.sum(weights * kin.v**2)), float(np.sum(weights * kin.a**2))
    assert move.int_v2 == pytest.approx(int_v2, rel=1e-9)
    assert move.int_a2 == pytest.approx(int_a2, rel=1e-9)


@settings(max_examples=80, deadline=None)
@given(planned(), st.floats(0.0, 1.0))
def test_position_is_integral_of_velocity_and_velocity_of_acceleration(move, fraction) -> None:  # type: ignore[no-untyped-def]
    t = fraction * float(move.duration)
    points = [float(b) for b in move.breakpoints()[1:-1] if 0.0 < float(b) < t]
    q = quad(lambda s: float(move.at_time(s).v), 0.0, t, points=points or None, epsrel=1e-12, limit=400)[0]
    v = quad(lambda s: float(move.at_time(s).a), 0.0, t, points=points or None, epsrel=1e-12, limit=400)[0]
    scale_v = float(move.distance / move.duration)
    assert float(move.at_time(t).q) == pytest.approx(q, abs=1e-9 * float(move.distance))
    assert float(move.at_time(t).v) == pytest.approx(v, abs=1e-9 * scale_v)


def test_at_rest_outside_the_move() -> None:
    move = get_law("cycloidal").plan(2.0, 1.5, 0.3, 0.4)
    kin = move.at_time(np.array([-1.0, 2.0]))
    np.testing.assert_array_equal(kin.q, [0.0, 2.0])
    np.testing.assert_array_equal(kin.v, [0.0, 0.0])
    np.testing.assert_array_equal(kin.a, [0.0, 0.0])


@pytest.mark.parametrize("name", PROFILES)
def test_at_rest_before_and_after_the_move_for_every_law(name: str) -> None:
    """Before 0 the axis rests at 0, after T at L: the trapezoid starts and ends at full
    acceleration, so a law's own kinematics read outside [0, T] would show a != 0."""
    law = _law(name)
    move = law.plan(2.0, 1.5, 0.3, 0.4) if law.has_ramp_times else law.plan(2.0, 1.5)
    kin = move.at_time(np.array([-0.45, -1e-9, 1.5 + 1e-9, 1.95]))
    np.testing.assert_array_equal(kin.q, [0.0, 0.0, 2.0, 2.0])
    np.testing.assert_array_equal(kin.v, 0.0)
    np.testing.assert_array_equal(kin.a, 0.0)


def test_a_trapezoid_at_its_phase_boundaries_takes_the_phase_that_ends_there() -> None:
    """The documented phases ``[0, t1]``, ``(t1, T - t3]``, ``(T - t3, T]``: where the trapezoid's
    acceleration jumps, a sample on the boundary reads the earlier phase (what the planner FMU
    outputs at a communication point that falls on t1).  L = 1.5 m, T = 1, t1 = t3 = 1/4 s:
    v0 = 2 L / (2 T - t1 - t3) = 2 m/s, ramps of 8 m/s^2."""
    move = get_law("trapezoidal").plan(1.5, 1.0, 0.25, 0.25)
    kin = move.at_time(np.array([0.0, 0.25, 0.75, 1.0]))
    np.testing.assert_array_equal(kin.a, [8.0, 8.0, 0.0, -8.0])
    np.testing.assert_array_equal(kin.v, [0.0, 2.0, 2.0, 0.0])
    np.testing.assert_array_equal(kin.q, [0.0, 0.25, 1.25, 1.5])


@pytest.mark.parametrize(
    ("kwargs", "field", "value", "rule"),
    [
        ({"distance": np.array([1.0, 0.0, -2.0])}, "distance", 0.0, "must be a finite number > 0 (m or rad)"),
        (
            {"distance": np.array([1.0, -2.0, 0.0])},
            "distance",
            -2.0,
            "must be a finite number > 0 (m or rad)",
        ),
        ({"distance": np.array(0.0)}, "distance", 0.0, "must be a finite number > 0 (m or rad)"),
        ({"duration": np.array([1.0, np.inf])}, "T", np.inf, "must be a finite number > 0 s"),
        ({"t1": np.array([0.2, -0.1, 0.0])}, "t1", -0.1, "must be a finite number > 0 s"),
        ({"t1": np.array([0.2, 0.6, 0.7])}, "t1 + t3", 1.2, "must not exceed T"),
        ({"t3": np.array([0.3, 0.9, 0.85])}, "t1 + t3", 1.1, "must not exceed T"),
    ],
)
def test_a_sweep_is_refused_naming_its_first_bad_value(kwargs, field, value, rule) -> None:  # type: ignore[no-untyped-def]
    """The vectorised checks: each field's rule, and the first offending value (t3 defaults to t1)."""
    plan = {"distance": 1.0, "duration": 1.0, "t1": 0.2, "t3": None} | kwargs
    with pytest.raises(InputError) as error:
        get_law("trapezoidal").plan(plan["distance"], plan["duration"], plan["t1"], plan["t3"])
    assert (error.value.field, error.value.reason) == (field, rule)
    assert error.value.value == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("vectorised", [False, True])
def test_ramps_may_exceed_T_by_rounding_only(vectorised: bool) -> None:
    """``t1 + t3 <= T`` up to 1e-12 T: at T = 1000 s an excess of 1e-10 s passes, 1e-8 s does not
    (a bound absolute, or divided by T, would get one of them wrong)."""
    wrap = np.atleast_1d if vectorised else float
    law = get_law("trapezoidal")
    move = law.plan(1.0, wrap(1000.0), wrap(500.0), wrap(500.0 + 1e-10))
    assert float(np.max(move.t3)) == 500.0 + 1e-10  # type: ignore[arg-type]
    with pytest.raises(InputError) as error:
        law.plan(1.0, wrap(1000.0), wrap(500.0), wrap(500.0 + 1e-8))
    assert (error.value.field, error.value.reason) == ("t1 + t3", "must not exceed T")
    assert error.value.value == pytest.approx(1000.0 + 1e-8, rel=1e-15)


def test_a_sweep_of_tiny_positive_values_is_accepted() -> None:
    move = get_law("cycloidal").plan(np.array([1e-300, 1.0]), np.array([1e-3, 1.0]), np.array([1e-300, 0.5]))
    assert move.shape == (2,)


def test_published_closed_forms() -> None:
    """Eq. (7) and the corrected Eq. (8) for t1 != t3, and the polynomial constants."""
    distance, duration, t1, t3 = 0.25, 1.2, 0.3, 0.45
    span = 2 * duration - t1 - t3
    trap = get_law("trapezoidal").plan(distance, duration, t1, t3)
    assert trap.int_v2 == pytest.approx(4 * distance**2 * (duration - 2 / 3 * (t1 + t3)) / span**2)
    assert trap.int_a2 == pytest.approx(4 * distance**2 * (t1 + t3) / (span**2 * t1 * t3))
    cyc = get_law("cycloidal").plan(distance, duration, t1, t3)
    assert cyc.int_a2 == pytest.approx(distance**2 * (np.pi**2 / (2 * t1) + np.pi**2 / (2 * t3)) / span**2)
    assert cyc.int_v2 * span**2 / distance**2 == pytest.approx(4 * (duration - t1 - t3) + 1.5 * (t1 + t3))
    assert get_law("poly345").kv == pytest.approx(10 / 7)  # type: ignore[attr-defined]
    assert get_law("poly345").ka == pytest.approx(120 / 7)  # type: ignore[attr-defined]


@pytest.mark.parametrize("name", ["trapezoidal", "cycloidal"])
@pytest.mark.parametrize("rho", [0.02, 0.2, 1.0 / 3.0, 0.45])
def test_symmetric_shape_slopes_are_the_derivatives_of_the_shape_integrals(name: str, rho: float) -> None:
    """``(dIv/drho, dIa/drho)`` along ``rho1 = rho3 = rho`` against a central difference of
    ``shape_integrals(rho, rho)`` (step 1e-6 rho: truncation ~1e-12, rounding ~1e-10 relative)."""
    law = get_law(name)
    step = 1e-6 * rho
    above, below = law.shape_integrals(rho + step, rho + step), law.shape_integrals(rho - step, rho - step)
    numeric = [(hi - lo) / (2.0 * step) for hi, lo in zip(above, below, strict=True)]
    assert law.symmetric_shape_slopes(rho) == pytest.approx(numeric, rel=1e-7, abs=1e-6)  # dIa = 0 at 1/3


@given(st.one_of(st.just(0.0), log_uniform(1e-6, 1e3)))
def test_optimal_cost_identity(x: float) -> None:
    """``4 x^2 Iv + Ia = 4 Phi`` ties the two integrals to the minimum cost."""
    iv, ia = shape_integrals(x)
    assert 4 * x * x * iv + ia == pytest.approx(4 * cost_shape(x), rel=1e-11)


_HALF_ARGUMENTS = [1e-6, 1e-3, 0.05, 0.5, 1.0 - 1e-9, 1.0, 1.0 + 1e-9, 1.7, 10.0, 60.0, 300.0]
"""x = w T / 2 on both sides of the series/tanh switch at 1, from the near-cubic to sharp boundary layers."""


_MP = mpmath.MPContext()
_MP.dps = 40  # a context of its own: mpmath's global precision stays as it is


def _optimal_reference(x: float):  # type: ignore[no-untyped-def]
    """The optimal law at 40 digits from its definition alone (L = T = 1, ``sigma = 2 t - 1``):
    ``v = (cosh x - cosh(x sigma)) / D``, ``a = -2 x sinh(x sigma) / D``, ``D = cosh x - sinh(x)/x``,
    and ``q(sigma) = 1/2 int_-1^sigma v``; the quadratures cut at the boundary layers' 1, 4, 16 / x."""
    big = _MP.mpf(x)
    d = _MP.cosh(big) - _MP.sinh(big) / big

    def v(s):  # type: ignore[no-untyped-def]
        return (_MP.cosh(big) - _MP.cosh(big * s)) / d

    def a(s):  # type: ignore[no-untyped-def]
        return -2 * big * _MP.sinh(big * s) / d

    layers = [side * (1 - _MP.mpf(k) / big) for k in (1, 4, 16) for side in (-1, 1) if k < big]

    def integral(f, end=1.0):  # type: ignore[no-untyped-def]
        cuts = sorted({_MP.mpf(-1), _MP.mpf(end), *(c for c in layers if c < end)})
        return _MP.quad(f, cuts) / 2

    return v, a, integral


@pytest.mark.parametrize("x", _HALF_ARGUMENTS)
def test_optimal_shape_functions_against_40_digit_quadrature(x: float) -> None:
    """``Iv = int v^2``, ``Ia = int a^2`` (L = T = 1) by quadrature of the definition;
    ``Phi = (4 x^2 Iv + Ia) / 4`` and ``Psi^2 = 3 Phi - x Phi'`` (from ``d/dT (4 Phi(wT/2) / T^3) =
    -4 Psi^2 / T^4``), Phi's closed form differentiated at 40 digits.  The series branch (x <= 1) is
    the one rounding cannot reach, so every value must be exact to a few ulp."""
    v, a, integral = _optimal_reference(x)
    iv, ia = integral(lambda s: v(s) ** 2), integral(lambda s: a(s) ** 2)
    phi = (4 * _MP.mpf(x) ** 2 * iv + ia) / 4

    def closed_phi(y):  # type: ignore[no-untyped-def]
        return y**2 / (1 - _MP.tanh(y) / y)

    assert float(closed_phi(_MP.mpf(x))) == pytest.approx(float(phi), rel=1e-15, abs=0)
    psi = _MP.sqrt(3 * phi - x * _MP.diff(closed_phi, _MP.mpf(x)))
    assert [float(c) for c in shape_integrals(x)] == pytest.approx([float(iv), float(ia)], rel=2e-15, abs=0)
    assert float(cost_shape(x)) == pytest.approx(float(phi), rel=2e-15, abs=0)
    assert float(cost_shape_slope(x)) == pytest.approx(float(psi), rel=2e-15, abs=0)


@pytest.mark.parametrize("x", _HALF_ARGUMENTS)
def test_optimal_kinematics_against_40_digits(x: float) -> None:
    """q, v, a of ``OptimalLaw(2 x).plan(1, 1)`` at both ends, inside the boundary layers and
    inside the move, to a few ulp of their scales (L, the peak speed, the peak acceleration)."""
    v, a, integral = _optimal_reference(x)
    sigma = [-1.0, -0.999, -0.9, -0.5, 0.0, 0.3, 0.97, 0.9999, 1.0]
    kin = OptimalLaw(2.0 * x).plan(1.0, 1.0).at_time((np.array(sigma) + 1.0) / 2.0)
    peak_speed, peak_acceleration = float(v(0)), float(abs(a(1)))
    np.testing.assert_allclose(kin.v, [float(v(s)) for s in sigma], rtol=0, atol=2e-15 * peak_speed)
    np.testing.assert_allclose(kin.a, [float(a(s)) for s in sigma], rtol=0, atol=2e-15 * peak_acceleration)
    np.testing.assert_allclose(kin.q, [float(integral(v, s)) for s in sigma], rtol=0, atol=2e-15)


def _jerk_residual(move, inertia: float, viscous: float, t: float) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """``J j + b a`` at ``t`` (j by a central difference of a, step 1e-6 T) and its scale."""
    step = 1e-6 * float(move.duration)
    a_lo, a_mid, a_hi = (float(move.at_time(t + d).a) for d in (-step, 0.0, step))
    jerk = (a_hi - a_lo) / (2.0 * step)
    return inertia * jerk + viscous * a_mid, inertia * abs(jerk) + viscous * abs(a_mid)


@pytest.mark.filterwarnings("error")  # no RuntimeWarning reaches a user
@pytest.mark.parametrize(
    ("weight", "inertia", "viscous"),
    [
        (0.0, 0.1, 1.0),
        (0.02, 1.0, 3.0),
        (2.0, 0.1, 1.0),
        (3.0, 0.1, 1.0),
        (20.0, 0.01, 1.0),
        (600.0, 1e-4, 1.0),
    ],
)
def test_the_optimal_laws_critical_time_is_where_j_a_plus_b_v_is_stationary(
    weight: float, inertia: float, viscous: float
) -> None:
    """``J j + b a = 0`` at the one critical time, inside the move (here ``|z| = J w / b < 1``),
    for x = w T / 2 from the cubic through both branches (T = 0.8 s: x = 0.8 and 1.2) to sharp
    layers."""
    move = OptimalLaw(weight).plan(1.0, 0.8)
    (t,) = move.law.critical_times(move, inertia, viscous)
    assert 0.0 < float(t) < 0.4  # J a + b v peaks before T/2: a > 0 there
    residual, scale = _jerk_residual(move, inertia, viscous, float(t))
    assert abs(residual) < 1e-6 * scale


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(
    ("weight", "inertia", "viscous"),
    [
        (0.0, 1.0, 1.0),
        (0.0, 2.0, 1.0),
        (2.0, 1.0, 1.0),
        (20.0, 0.1, 1.0),
        (2.0, 0.5, 1.0),
        (2.0, 0.1, 0.0),
        (2.0, 0.0, 0.0),
    ],
)
def test_the_optimal_law_without_a_stationary_point_gives_half_time(
    weight: float, inertia: float, viscous: float
) -> None:
    """No root inside (``|z| >= 1``, ``z = -1`` exactly among them, ``|sigma| >= 1``, or ``b = 0``):
    the candidate is ``T / 2``."""
    move = OptimalLaw(weight).plan(1.0, 2.0)
    assert [float(t) for t in move.law.critical_times(move, inertia, viscous)] == [1.0]


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(("inertia", "viscous"), [(0.1, 1.0), (0.01, 5.0), (0.1, 0.0)])
def test_the_cycloids_critical_times_are_where_j_a_plus_b_v_is_stationary(
    inertia: float, viscous: float
) -> None:
    """One per ramp: ``J j + b a = 0`` inside the acceleration, then inside the deceleration."""
    move = get_law("cycloidal").plan(1.0, 1.0, 0.3, 0.2)
    up, down = (float(t) for t in move.law.critical_times(move, inertia, viscous))
    assert 0.15 <= up < 0.3 and 0.9 <= down < 1.0  # j = -b a / J: after each ramp's peak |a|
    for t in (up, down):
        residual, scale = _jerk_residual(move, inertia, viscous, t)
        assert abs(residual) <= 1e-6 * scale  # b = 0: at the peak |a|, where j = 0


@pytest.mark.parametrize("x", [0.5, 3.0, 30.0, 300.0, 3000.0])
def test_the_optimal_laws_quadrature_cuts_make_gauss_legendre_exact(x: float) -> None:
    """``int v^2`` and ``int a^2`` by the piecewise module's Gauss-Legendre rule on the intervals
    between the law's ``quadrature_cuts`` equal the closed forms to rounding, however thin the
    boundary layers (width T / (2 x))."""
    move = OptimalLaw(2.0 * x).plan(1.0, 1.0)
    edges = np.unique([0.0, 1.0, *(float(c) for c in move.law.quadrature_cuts(move))])
    nodes, weights = gauss_legendre(edges, order=NODES)
    kin = move.at_time(nodes)
    quadrature = [float(np.sum(weights * f**2)) for f in (kin.v, kin.a)]
    assert quadrature == pytest.approx([float(c) for c in shape_integrals(x)], rel=1e-13, abs=0)


def test_optimal_law_limits() -> None:
    """w -> 0 is the cubic q = L (3 s^2 - 2 s^3); the branches meet at x = 1."""
    cubic = OptimalLaw(0.0).plan(1.0, 1.0)
    s = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(cubic.at_time(s).q, 3 * s**2 - 2 * s**3, atol=1e-15)
    assert (cubic.int_v2, cubic.int_a2) == pytest.approx((1.2, 12.0))
    below, above = (OptimalLaw(2.0 * x).plan(1.0, 1.0) for x in (1.0 - 1e-12, 1.0 + 1e-12))
    np.testing.assert_allclose(below.at_time(s).v, above.at_time(s).v, rtol=1e-10)
    np.testing.assert_allclose(below.at_time(s).q, above.at_time(s).q, rtol=1e-10, atol=1e-15)


def test_ramp_times_refused_by_fixed_shape_laws() -> None:
    with pytest.raises(ProfileError, match="poly345.*no ramp time"):
        get_law("poly345").plan(1.0, 1.0, 0.2)
    with pytest.raises(ProfileError, match="needs an acceleration time"):
        get_law("trapezoidal").plan(1.0, 1.0)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((0.0, 1.0, 0.2), "distance"),
        ((1.0, -1.0, 0.2), "T"),
        ((1.0, 1.0, 0.6), "t1 + t3"),
        ((1.0, float("nan"), 0.2), "T"),
        ((1.0, 1.0, 0.0), "t1"),
    ],
)
def test_bad_timing_is_refused_naming_the_field(args, field) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError) as error:
        get_law("trapezoidal").plan(*args)
    assert error.value.field == field
