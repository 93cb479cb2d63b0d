"""Closed-form energy against the numerical integral of e(t) i(t), from first principles.

The reference does not use b1..b6: it computes the motor torque from the load
dynamics, the current from Kt, the voltage from R and Ke, and integrates
e(t) i(t) over the forward move and the mirrored return move by a fixed-order
Gauss-Legendre rule on a mesh graded towards every phase edge.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import PLANTS, axes, gauss_legendre, moves, phase_mesh
from servo_energy.coefficients import current_voltage, move_coefficients, round_trip
from servo_energy.energy import Peaks, motor_peaks, move_energy, report, rms_torque
from servo_energy.laws import PROFILES, get_law
from servo_energy.plant import AxisModel
from servo_energy.plant_record import load_plant


def electrical_power(axis: AxisModel, move, t: np.ndarray, direction: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``e i`` (W) at times t of the forward (+1) or return (-1) move, from the physics."""
    kin = move.at_time(t)
    v, a = direction * kin.v, direction * kin.a  # return: q(t) = L - q_fwd(t)
    # inside a rest-to-rest move v has the sign of the direction: Coulomb friction opposes it there,
    # and a law's rounding of v near its ends (where the exact v is 0) must not switch it off
    force = (
        axis.equivalent_inertia * a + axis.viscous * v + axis.resisting_force * direction + axis.gravity_force
    )
    current = axis.ratio * force / axis.torque_constant
    voltage = axis.resistance * current + axis.back_emf_constant * v / axis.ratio
    return voltage * current


def integrated_energy(axis: AxisModel, move, direction: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """``(int e i dt, int |e i| dt)`` (J): 20-point Gauss-Legendre on the graded phase mesh, where
    ``e i`` is smooth between cuts (the gross integral's kinks only widen its tolerance scale)."""
    nodes, weights = gauss_legendre(phase_mesh(move))
    power = electrical_power(axis, move, nodes, direction)
    return float(np.sum(weights * power)), float(np.sum(weights * np.abs(power)))


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_closed_form_equals_integral_of_power(data: st.DataObject) -> None:
    axis = data.draw(axes())
    move = data.draw(moves(axis))
    forward, forward_gross = integrated_energy(axis, move, 1)
    back, back_gross = integrated_energy(axis, move, -1)
    found = report(axis, move)
    # The error is measured against the gross energy int |e i| dt: where motoring and
    # generating cancel (e.g. an overhauling return move) the net can be ~0 while the
    # quadrature's own error scales with the gross.
    scale = forward_gross + back_gross
    assert float(found.energy_one_way) == pytest.approx(forward, rel=1e-9, abs=1e-9 * scale)
    assert float(found.energy_return) == pytest.approx(back, rel=1e-9, abs=1e-9 * scale)
    assert float(found.energy_round_trip) == pytest.approx(forward + back, rel=1e-9, abs=1e-9 * scale)
    assert float(move_energy(round_trip(axis), move)) == pytest.approx(
        forward + back, rel=1e-9, abs=1e-9 * scale
    )


@settings(max_examples=100, deadline=None)
@given(st.data())
def test_no_law_beats_the_optimal_law(data: st.DataObject) -> None:
    axis = data.draw(axes())
    coefficients = round_trip(axis)
    optimal = get_law("optimal", coefficients)
    move = data.draw(moves(axis))
    bound = move_energy(coefficients, optimal.plan(move.distance, move.duration))
    assert float(move_energy(coefficients, move)) >= float(bound) * (1.0 - 1e-12) - 1e-12 * abs(float(bound))


def test_optimal_law_is_a_strict_improvement_on_each_paper_law() -> None:
    axis = AxisModel(0.0066, 0.0117, 95.0, 0.161, 305.5, 0.0, 1.15, 0.726, 3.65)
    coefficients = move_coefficients(axis)
    bound = move_energy(coefficients, get_law("optimal", coefficients).plan(0.25, 1.2))
    for name in PROFILES[:-1]:
        law = get_law(name)
        move = law.plan(0.25, 1.2, 0.4) if law.has_ramp_times else law.plan(0.25, 1.2)
        assert move_energy(coefficients, move) > bound + 0.1  # J


def test_current_and_voltage_coefficients_by_hand_forward_by_default() -> None:
    """Eq. 3 on a lifted belt axis: b1 = (F_c + d m g) Kr / Kt, b2 = f_v Kr / Kt, b3 = J_eq Kr / Kt,
    b4 = R b1, b5 = R b2 + Ke / Kr, b6 = R b3; without a direction, the forward move (d = +1)."""
    kr, jm, mass, fv, fc, weight, kt, ke, r = 0.01, 1e-3, 20.0, 5.0, 50.0, 196.2, 0.5, 0.6, 2.0
    axis = AxisModel(kr, jm, mass, fv, fc, weight, kt, ke, r)
    inertia = jm / kr**2 + mass  # J_eq, kg
    for direction, found in ((1, current_voltage(axis)), (-1, current_voltage(axis, -1))):
        b1 = (fc + direction * weight) * kr / kt
        b2, b3 = fv * kr / kt, inertia * kr / kt
        expected = (b1, b2, b3, r * b1, r * b2 + ke / kr, r * b3)
        assert (found.b1, found.b2, found.b3, found.b4, found.b5, found.b6) == pytest.approx(
            expected, rel=1e-14
        )
    assert move_coefficients(axis) == current_voltage(axis, 1).energy()
    assert move_coefficients(axis) != move_coefficients(axis, -1)


def test_gravity_makes_the_two_moves_differ_and_the_sum_is_independent_of_it() -> None:
    """Lifting costs m g L more than the flat move, lowering returns it: the sum only sees Joule."""
    flat = AxisModel(0.01, 1e-3, 20.0, 5.0, 50.0, 0.0, 0.5, 0.5, 1.0)
    lifted = AxisModel(0.01, 1e-3, 20.0, 5.0, 50.0, 20.0 * 9.81, 0.5, 0.5, 1.0)
    move = get_law("trapezoidal").plan(0.5, 1.0, 0.3)
    e_flat, e_up = report(flat, move), report(lifted, move)
    assert e_up.energy_one_way > e_flat.energy_one_way + 0.9 * 20.0 * 9.81 * 0.5
    assert e_up.energy_return < e_flat.energy_return
    # Joule loss grows with (F_c + m g)^2 + (F_c - m g)^2: the round trip costs more, by c4 T
    extra = 2 * 1.0 * (0.01 * 20.0 * 9.81 / 0.5) ** 2 * 1.0
    assert e_up.energy_round_trip - e_flat.energy_round_trip == pytest.approx(extra, rel=1e-9)


def test_peaks_of_a_trapezoid_are_at_its_phase_boundaries() -> None:
    axis = AxisModel(0.01, 1e-3, 20.0, 5.0, 50.0, 0.0, 0.5, 0.5, 1.0)
    move = get_law("trapezoidal").plan(0.5, 1.0, 0.25, 0.25)
    v0 = 2 * 0.5 / (2 - 0.5)
    peaks = motor_peaks(axis, move)
    assert float(peaks.speed) == pytest.approx(v0 / 0.01, rel=1e-12)
    expected = 0.01 * (axis.equivalent_inertia * v0 / 0.25 + 5.0 * v0 + 50.0)
    assert float(peaks.torque) == pytest.approx(expected, rel=1e-9)


def test_a_peak_is_infeasible_by_its_relative_excess_over_each_limit() -> None:
    """``margins = max(speed / max_speed, torque / max_torque, rms / rated_torque) - 1``, by hand:
    each limit alone, all three, an RMS not asked for, and feasible up to a 1e-12 excess."""
    bare = AxisModel(0.01, 1e-3, 20.0, 5.0, 50.0, 0.0, 0.5, 0.5, 1.0)
    peaks = Peaks(torque=np.array([3.0, 1.0]), speed=np.array([150.0, 50.0]), rms=np.array([0.5, 2.5]))
    assert peaks.margins(bare).tolist() == [-np.inf, -np.inf] and peaks.feasible(bare).tolist() == [
        True,
        True,
    ]
    for limit, expected in (
        ({"max_speed": 100.0}, [0.5, -0.5]),
        ({"max_torque": 2.0}, [0.5, -0.5]),
        ({"rated_torque": 2.0}, [-0.75, 0.25]),
        ({"max_speed": 300.0, "max_torque": 4.0, "rated_torque": 2.0}, [-0.25, 0.25]),
    ):
        limited = replace(bare, **limit)
        np.testing.assert_allclose(peaks.margins(limited), expected, rtol=1e-15)
        assert peaks.feasible(limited).tolist() == [e <= 0.0 for e in expected]
    unasked = Peaks(peaks.torque, peaks.speed)  # no RMS: a rated torque does not apply
    assert unasked.margins(replace(bare, rated_torque=2.0)).tolist() == [-np.inf, -np.inf]
    at_limit = replace(bare, max_speed=100.0)
    for excess, feasible in ((0.0, True), (5e-13, True), (2e-12, False), (1e-9, False)):
        edge = Peaks(np.zeros(1), np.array([100.0 * (1.0 + excess)]))
        assert edge.feasible(at_limit).tolist() == [feasible], excess


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("gravity", [98.1, -98.1])
def test_holding_the_load_between_moves_never_raises_the_peak(profile: str, gravity: float) -> None:
    """The dwells hold ``Kr |G|``: brute force over both moves and the dwells agrees with the
    closed-form peak, which never needs the dwells (each move starts from rest against G)."""
    axis = AxisModel(0.01, 1e-3, 20.0, 5.0, 2.0, gravity, 0.5, 0.5, 1.0)
    law = get_law(profile, round_trip(axis))
    move = law.plan(0.4, 2.0, 0.8, 0.8) if law.has_ramp_times else law.plan(0.4, 2.0)
    torque, _ = dense_peaks(axis, move)
    held = max(torque, 0.01 * abs(gravity))
    assert float(motor_peaks(axis, move, dwell=0.5).torque) == pytest.approx(held, rel=1e-6)


def test_a_rated_torque_on_a_lossless_axis_bounds_the_rms_torque() -> None:
    """``rms`` is given where a ``rated_torque`` asks for it (and only there): the cycle's RMS
    torque in closed form, feasible up to the rating, not past it."""
    axis = AxisModel(0.01, 1e-3, 20.0, 5.0, 50.0, 98.1, 0.5, 0.5, 1.0)
    move = get_law("cycloidal").plan(0.4, 1.1, 0.3)
    assert motor_peaks(axis, move, 0.3).rms is None
    rated = replace(axis, rated_torque=1.0)  # no dwell by default: the moves' RMS alone
    assert float(motor_peaks(rated, move).rms) == pytest.approx(float(rms_torque(axis, move, 0.0)), rel=1e-15)
    rms = float(rms_torque(axis, move, 0.3))
    for rating, feasible in ((rms * (1 + 1e-9), True), (rms * (1 - 1e-9), False)):
        peaks = motor_peaks(replace(axis, rated_torque=rating), move, 0.3)
        assert float(peaks.rms) == pytest.approx(rms, rel=1e-15)
        assert bool(peaks.feasible(replace(axis, rated_torque=rating))) is feasible


def test_vectorised_energy_equals_the_scalar_one() -> None:
    rng = np.random.default_rng(1)
    viscous = rng.uniform(0.0, 10.0, 50)
    axis = AxisModel(0.01, 1e-3, 20.0, viscous, 50.0, 0.0, 0.5, 0.5, 1.0)
    move = get_law("cycloidal").plan(0.5, 1.0, 0.2, 0.3)
    energies = move_energy(round_trip(axis), move)
    for k in (0, 17, 49):
        one = AxisModel(0.01, 1e-3, 20.0, float(viscous[k]), 50.0, 0.0, 0.5, 0.5, 1.0)
        assert energies[k] == pytest.approx(float(move_energy(round_trip(one), move)), rel=1e-14)


def dense_peaks(axis: AxisModel, move) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """The peaks by brute force: 20001 samples in each phase, its ends from both sides."""
    edges = [float(b) for b in move.breakpoints()]
    phases = [np.linspace(a, b, 20001) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    times = np.concatenate([*phases, np.array(edges) * (1 - 1e-12)])
    kin = move.at_time(times)
    dynamic = axis.equivalent_inertia * kin.a + axis.viscous * kin.v
    torque = max(np.max(np.abs(dynamic + axis.constant_force(d))) for d in (1, -1)) * axis.ratio
    return float(torque), float(np.max(np.abs(kin.v)) / axis.ratio)


@settings(max_examples=150)
@given(data=st.data())
def test_peaks_in_closed_form_equal_brute_force_for_every_law(data: st.DataObject) -> None:
    """Critical times of every law, viscous or not, against dense sampling (never above, within 1e-7)."""
    axis = data.draw(axes())
    axis = replace(axis, viscous=data.draw(st.sampled_from([0.0, axis.viscous, 50.0 * axis.viscous + 1.0])))
    move = data.draw(moves(axis))
    peaks = motor_peaks(axis, move)
    torque, speed = dense_peaks(axis, move)
    assert float(peaks.speed) == pytest.approx(speed, rel=1e-7)
    assert float(peaks.torque) >= torque * (1.0 - 1e-9)  # sampling can only miss a peak
    assert float(peaks.torque) == pytest.approx(torque, rel=1e-6)


@pytest.mark.parametrize("profile", PROFILES)
def test_peaks_of_a_sweep_equal_each_move_alone(profile: str) -> None:
    """Vectorised over 3000 plants (two chunks' worth with a small chunk), the same numbers."""
    import servo_energy.energy as energy_module

    rng = np.random.default_rng(7)
    count = 3000
    axis = replace(load_plant(PLANTS / "cartesian_axis.toml").axis(), viscous=rng.uniform(0.0, 200.0, count))
    law = get_law(profile, round_trip(axis))
    durations = rng.uniform(0.5, 3.0, count)
    move = (
        law.plan(0.25, durations, durations / 3, durations / 3)
        if law.has_ramp_times
        else law.plan(0.25, durations)
    )
    chunk = energy_module.PEAK_CHUNK
    energy_module.PEAK_CHUNK = 1024
    try:
        swept = motor_peaks(axis, move)
    finally:
        energy_module.PEAK_CHUNK = chunk
    for k in (0, 1500, 2999):
        one = replace(axis, viscous=float(axis.viscous[k]))
        single_law = get_law(profile, round_trip(one))
        single = (
            single_law.plan(0.25, float(durations[k]), float(durations[k]) / 3)
            if single_law.has_ramp_times
            else single_law.plan(0.25, float(durations[k]))
        )
        alone = motor_peaks(one, single)
        assert float(swept.torque[k]) == pytest.approx(float(alone.torque), rel=1e-12)
        assert float(swept.speed[k]) == pytest.approx(float(alone.speed), rel=1e-12)
