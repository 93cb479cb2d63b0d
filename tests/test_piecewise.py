"""The piecewise round trip against first principles: lossy transmission, unbalance, every policy.

The reference here is written from the issue's loss law alone -- it does not call the library's
``torque_along`` -- and integrated by a different rule (20-point Gauss-Legendre on a fine, graded
mesh) between the kinks of ``max(p, 0)``, which a scan locates and bisection refines.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import PLANTS, axes, gauss_legendre, moves, phase_mesh
from servo_energy.coefficients import move_coefficients, round_trip
from servo_energy.energy import motor_peaks, move_energy, report, rms_torque
from servo_energy.laws import PROFILES, get_law
from servo_energy.piecewise import move_profile, piece_bounds
from servo_energy.plant import AxisModel
from servo_energy.plant_record import load_plant
from servo_energy.regeneration import DEFAULT_BUS, BusModel, CycleEnergy, Policy, cycle_energy


def first_principles(axis: AxisModel, move, direction: int):  # type: ignore[no-untyped-def]
    """``(F, tau, p)`` at times ``t``, from the contract: F = M a + f_v v + F_c + d G(q), tau = j a / Kr
    + Kr F / eta (F v >= 0) or Kr F eta (F v < 0), i = tau / Kt, e = R i + Ke v / Kr."""

    def at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kin = move.at_time(t)
        position = kin.q if direction > 0 else float(move.distance) - kin.q
        gravity = axis.gravity_force + axis.unbalance_torque * np.cos(position + axis.unbalance_angle)
        force = axis.load_inertia * kin.a + axis.viscous * kin.v + axis.resisting_force + direction * gravity
        # inside a rest-to-rest move v > 0, so F v >= 0 is F >= 0 (a law's rounding of v near its
        # ends, where the exact v is 0 and F v = 0 for either branch, must not pick the branch)
        factor = np.where(force >= 0.0, 1.0 / axis.efficiency, axis.efficiency)
        torque = axis.motor_inertia * kin.a / axis.ratio + axis.ratio * force * factor
        current = torque / axis.torque_constant
        voltage = axis.resistance * current + axis.back_emf_constant * kin.v / axis.ratio
        return force, torque, voltage * current

    return at


def reference(axis: AxisModel, move, direction: int) -> tuple[float, float, float]:  # type: ignore[no-untyped-def]
    """``(consumed, regenerated, int tau^2)``: 20-point Gauss-Legendre on 400 equal intervals per phase,
    graded towards the phase edges, split at every sign change of F and p (bisected to rounding)."""
    at = first_principles(axis, move, direction)
    t = phase_mesh(move)
    inside = 1e-13 * float(move.duration)
    a, b = t[:-1] + inside, t[1:] - inside
    roots = [t]
    for k in (0, 2):  # sign changes of F (the transmission switches) and of p
        fa, fb = at(a)[k] > 0.0, at(b)[k] > 0.0
        lo, hi = a[fa != fb], b[fa != fb]
        low_side = at(lo)[k] > 0.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            same = (at(mid)[k] > 0.0) == low_side
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        roots.append(0.5 * (lo + hi))
    t = np.unique(np.concatenate(roots))
    nodes, weights = gauss_legendre(t)  # the nodes lie inside each interval: each sees its own phase
    _, torque, power = at(nodes.ravel())
    power, torque = power.reshape(nodes.shape), torque.reshape(nodes.shape)
    consumed = float(np.sum(weights * np.maximum(power, 0.0)))
    regenerated = float(np.sum(weights * np.maximum(-power, 0.0)))
    return consumed, regenerated, float(np.sum(weights * torque**2))


@st.composite
def lossy_axes(draw: st.DrawFn) -> AxisModel:
    """A random axis with a lossy transmission, and on a gear sometimes an unbalanced load."""
    axis = draw(axes())
    gear = axis.gravity_force == 0.0 and draw(st.booleans())
    unbalance = draw(st.floats(0.0, 2.0)) * (axis.resisting_force + 1.0) if gear else 0.0
    return replace(
        axis,
        efficiency=draw(st.sampled_from([1.0, 0.95, 0.8, 0.6])),
        unbalance_torque=unbalance,
        unbalance_angle=draw(st.floats(-3.0, 3.0)) if unbalance else 0.0,
    )


@settings(max_examples=150)
@given(data=st.data())
def test_piecewise_move_matches_first_principles(data: st.DataObject) -> None:
    axis = data.draw(lossy_axes())
    move = data.draw(moves(axis))
    direction = data.draw(st.sampled_from([1, -1]))
    profile = move_profile(axis, move, direction)
    consumed, regenerated, torque_squared = reference(axis, move, direction)
    scale = consumed + regenerated
    # exact pieces and Gauss-Legendre: rounding apart, the reference quadrature's own error
    assert float(profile.consumed) == pytest.approx(consumed, rel=1e-9, abs=1e-9 * scale)
    assert float(profile.regenerated) == pytest.approx(regenerated, rel=1e-9, abs=1e-9 * scale)
    assert float(profile.torque_squared) == pytest.approx(torque_squared, rel=1e-9)


@settings(max_examples=30)
@given(data=st.data())
def test_a_lossless_axis_reproduces_the_papers_closed_form(data: st.DataObject) -> None:
    axis = data.draw(axes())
    move = data.draw(moves(axis))
    for direction in (1, -1):
        profile = move_profile(axis, move, direction)
        closed = float(move_energy(move_coefficients(axis, direction), move))
        net = float(np.sum(profile.energies))
        assert net == pytest.approx(
            closed, rel=1e-10, abs=1e-10 * float(profile.consumed + profile.regenerated)
        )
    dwell = data.draw(st.floats(0.05, 2.0))
    rms = float(rms_torque(axis, move, dwell))
    assert float(cycle_energy(axis, move, dwell).rms_torque) == pytest.approx(rms, rel=1e-9)


@pytest.mark.parametrize("name", PROFILES)
def test_rms_torque_of_a_lifting_axis_with_friction_from_first_principles(name: str) -> None:
    """``rms = sqrt((int tau_fwd^2 + int tau_ret^2 + 2 dwell (Kr G)^2) / (2 (T + dwell)))``, the
    integrals by quadrature of the load dynamics: gravity, Coulomb and viscous friction together,
    where the forward and return moves differ (a random draw seldom has all three)."""
    axis = AxisModel(0.01, 1e-3, 20.0, 5.0, 50.0, 98.1, 0.5, 0.5, 1.0)
    law = get_law(name, round_trip(axis))
    move = law.plan(0.4, 1.1, 0.3, 0.2) if law.has_ramp_times else law.plan(0.4, 1.1)
    dwell = 0.3
    squared = sum(reference(axis, move, d)[2] for d in (1, -1)) + 2 * dwell * (0.01 * 98.1) ** 2
    expected = np.sqrt(squared / (2 * (1.1 + dwell)))
    assert float(rms_torque(axis, move, dwell)) == pytest.approx(expected, rel=1e-9)
    moves_only = sum(reference(axis, move, d)[2] for d in (1, -1)) / (2 * 1.1)  # no dwell by default
    assert float(rms_torque(axis, move)) == pytest.approx(np.sqrt(moves_only), rel=1e-9)
    assert float(cycle_energy(axis, move, dwell).rms_torque) == pytest.approx(expected, rel=1e-9)


def test_a_lossless_axis_prices_every_policy_but_net_from_its_pieces() -> None:
    """Only ``net`` is the paper's closed form: on a frictionless lifting axis, whose return move
    gives back most of ``m g L``, the report's round trip under each policy is the cycle's pieces
    priced under it, and ``consumed`` exceeds ``net`` by the regenerated energy."""
    axis = AxisModel(0.01, 1e-3, 20.0, 0.0, 0.0, 98.1, 0.5, 0.5, 1.0)
    move = get_law("cycloidal").plan(0.4, 0.8, 0.2)
    cycle = cycle_energy(axis, move, 0.0)
    assert float(cycle.regenerated) > 0.5 * 98.1 * 0.4  # J: most of the lift comes back
    for text in ("net", "consumed", "efficiency:0.4", "bus"):
        policy = Policy.parse(text)
        found = report(axis, move, policy=policy)
        assert float(found.energy_round_trip) == pytest.approx(
            float(cycle.priced(policy, DEFAULT_BUS)), rel=1e-9
        )
    consumed, net = (
        float(report(axis, move, policy=Policy.parse(p)).energy_round_trip) for p in ("consumed", "net")
    )
    assert consumed - net == pytest.approx(float(cycle.regenerated), rel=1e-9)


def test_holding_current_is_in_the_cycle() -> None:
    axis = load_plant(PLANTS / "ballscrew_z.toml").axis()
    move = get_law("trapezoidal").plan(0.2, 1.0, 1.0 / 3.0)
    still, dwelling = cycle_energy(axis, move, 0.0), cycle_energy(axis, move, 0.5)
    held = axis.ratio * axis.gravity_force / axis.efficiency  # Kr G / eta, N m
    expected = 2 * 0.5 * axis.resistance * (held / axis.torque_constant) ** 2
    assert float(dwelling.net - still.net) == pytest.approx(expected, rel=1e-12)
    assert float(dwelling.consumed - still.consumed) == pytest.approx(expected, rel=1e-12)


def test_policies_bracket_each_other() -> None:
    axis = load_plant(PLANTS / "ballscrew_z.toml").axis()
    move = get_law("cycloidal").plan(0.2, 0.8, 0.2)
    cycle = cycle_energy(axis, move, 0.3)
    ideal = BusModel(inverter_efficiency=1.0, storable_energy=40.0)
    grid, _ = cycle.bus(ideal)
    assert float(cycle.consumed) > float(grid) > float(cycle.net)
    # an empty capacitor burns every regenerated joule; an endless one recovers them all
    assert float(cycle.bus(replace(ideal, storable_energy=0.0))[0]) == pytest.approx(float(cycle.consumed))
    assert float(cycle.bus(replace(ideal, storable_energy=1e9))[0]) == pytest.approx(float(cycle.net))
    lossy = BusModel(inverter_efficiency=0.97, storable_energy=40.0)
    assert float(cycle.consumed) / 0.97 > float(cycle.bus(lossy)[0]) > float(cycle.net)
    priced = {
        name: float(cycle.priced(Policy.parse(name), ideal)) for name in ("efficiency:1", "efficiency:0")
    }
    assert priced["efficiency:1"] == pytest.approx(float(cycle.net), rel=1e-13)
    assert priced["efficiency:0"] == pytest.approx(float(cycle.consumed), rel=1e-13)


@pytest.mark.parametrize("name", ["trapezoidal", "cycloidal"])
def test_bus_closed_form_against_a_fine_simulation_of_the_same_powers(name: str) -> None:
    """The capacitor as an ODE, dS = -p_dc dt clipped at 0 and full, stepped finely through the
    same electrical power: the closed form's grid and chopper energies over 3 round trips (the
    pieces must come in time order: the capacitor fills and empties inside the moves)."""
    axis = load_plant(PLANTS / "ballscrew_z.toml").axis()
    move = get_law(name).plan(0.2, 0.7, 0.7 / 3)
    dwell, trips, bus = 0.25, 3, BusModel(inverter_efficiency=0.95, storable_energy=30.0)
    cycle = cycle_energy(axis, move, dwell)
    grid, chopper = cycle.bus(bus, trips)
    from servo_energy.piecewise import holding_torque, torque_along

    steps = 200_000
    t = (np.arange(steps) + 0.5) * (0.7 / steps)
    forward = torque_along(axis, move, 1, t).power
    backward = torque_along(axis, move, -1, t).power
    hold = [
        axis.resistance * (float(holding_torque(axis, q)) / axis.torque_constant) ** 2 for q in (0.2, 0.0)
    ]
    dt = 0.7 / steps
    stored = drawn = burnt = 0.0
    for _ in range(trips):
        for powers, rest in ((forward, hold[0]), (backward, hold[1])):
            for energy in np.append(powers * dt, rest * dwell):
                if energy >= 0.0:
                    used = min(stored, energy / 0.95)
                    stored -= used
                    drawn += energy / 0.95 - used
                else:
                    kept = min(30.0 - stored, -energy * 0.95)
                    stored += kept
                    burnt += -energy * 0.95 - kept
    assert float(grid) == pytest.approx(drawn / trips, rel=1e-6)
    assert float(chopper) == pytest.approx(burnt / trips, rel=1e-5)


def test_a_lossy_transmission_costs_both_ways() -> None:
    axis = load_plant(PLANTS / "cartesian_axis.toml").axis()
    duration, ramp = 1.37, 1.37 / 3
    move = get_law("trapezoidal").plan(0.25, duration, ramp)
    lossy_axis = replace(axis, efficiency=0.9)
    lossless, lossy = report(axis, move), report(lossy_axis, move)
    assert float(lossy.energy_round_trip) > float(lossless.energy_round_trip)
    # the peak: the end of the ramp, the load's need taken 1/eta, the rotor's own inertia not
    speed = 0.25 / (duration - ramp)
    acceleration = speed / ramp
    need = axis.load_inertia * acceleration + axis.viscous * speed + axis.resisting_force
    peak = axis.motor_inertia * acceleration / axis.ratio + axis.ratio * need / 0.9
    assert float(lossy.peaks.torque) == pytest.approx(peak, rel=1e-12)


def planned(axis: AxisModel, name: str, distance: float, duration: float):  # type: ignore[no-untyped-def]
    """``name``'s move over ``distance`` in ``duration`` s, its ramps (if it has them) a third of it."""
    law = get_law(name, round_trip(axis))
    ramp = duration / 3.0 if law.has_ramp_times else None
    return law.plan(distance, duration, ramp, ramp)


def viscous_screw(gravity: float) -> AxisModel:
    """The ball screw with strong viscous (500 N s/m) and little Coulomb friction (10 N), 80 %
    efficient, under ``gravity`` N: its load force changes sign inside a phase."""
    return replace(
        load_plant(PLANTS / "ballscrew_z.toml").axis(),
        viscous=500.0,
        resisting_force=10.0,
        gravity_force=gravity,
        efficiency=0.8,
    )


@pytest.mark.parametrize("gravity", [0.0, 60.0])
@pytest.mark.parametrize("name", ["trapezoidal", "cycloidal", "poly345"])
def test_a_load_force_that_changes_sign_inside_a_phase_switches_the_loss_there(
    name: str, gravity: float
) -> None:
    """Strong viscous friction and little Coulomb friction on a lossy screw: the load force ``F = M a +
    f_v v + F_c + d G`` changes sign inside the deceleration (and, helped by gravity on the return,
    inside the acceleration), so a phase holds pieces of both transmission branches.  The energies
    and ``int tau^2`` match first principles (:func:`reference`) both ways."""
    axis = viscous_screw(gravity)
    move = planned(axis, name, 0.2, 0.6)
    edges = np.asarray(move.breakpoints(), dtype=float)
    for direction in (1, -1):
        t = np.linspace(0.001, 0.599, 599)
        force = first_principles(axis, move, direction)(t)[0]
        crossings = t[1:][np.sign(force[1:]) != np.sign(force[:-1])]
        assert (np.abs(crossings[:, None] - edges[None, 1:-1]) > 0.01).all()  # inside a phase
        assert crossings.size > 0
        assert_as_first_principles(axis, move, direction)


def assert_as_first_principles(axis: AxisModel, move, direction: int, rel: float = 1e-10) -> None:  # type: ignore[no-untyped-def]
    """The move's consumed and regenerated energies and ``int tau^2`` are the reference's
    (:func:`reference`) to ``rel``, and its peak the reference maximum (:func:`scanned_maximum`)."""
    profile = move_profile(axis, move, direction)
    consumed, regenerated, torque_squared = reference(axis, move, direction)
    assert float(profile.consumed) == pytest.approx(consumed, rel=rel)
    assert float(profile.regenerated) == pytest.approx(regenerated, rel=rel, abs=1e-12 * consumed)
    assert float(profile.torque_squared) == pytest.approx(torque_squared, rel=rel)
    assert float(profile.peak_torque) == pytest.approx(scanned_maximum(axis, move, direction)[1], rel=1e-12)


@pytest.mark.parametrize("name", ["trapezoidal", "cycloidal", "poly345"])
def test_a_small_gear_whose_load_torques_stay_below_one_newton_metre(name: str) -> None:
    """A lossy gear whose load torque stays within +-1 N m (the transmission's branch is chosen by
    the sign of ``F``, whatever its size), under a constant 0.4 N m of gravity: the return's
    cruise is overhauled (-0.1 N m) and its acceleration changes sign.  As first principles,
    both ways."""
    axis = replace(
        load_plant(PLANTS / "index_table.toml").axis(),
        load_inertia=0.05,
        viscous=0.2,
        resisting_force=0.05,
        gravity_force=0.4,
        unbalance_torque=0.0,
        efficiency=0.8,
    )
    move = planned(axis, name, 1.0, 1.2)
    t = np.linspace(1e-6, 1.2 - 1e-6, 1201)
    for direction in (1, -1):
        force = first_principles(axis, move, direction)(t)[0]
        assert np.max(np.abs(force)) < 1.0 and np.any(force > 0.0)
        assert np.any(force < 0.0) == (direction < 0)
        assert_as_first_principles(axis, move, direction)


@pytest.mark.parametrize("name", ["trapezoidal", "poly345", "optimal"])
def test_a_long_unbalanced_move_is_cut_finely_enough(name: str) -> None:
    """30 rad (nearly five turns) of an unbalanced table: each phase is cut into intervals of at
    most ``UNBALANCE_STEP`` of rotation, and its ``U cos(q + phi)`` terms integrate as first
    principles (cut into only four intervals a phase, 8-point Gauss-Legendre is 1e-5 off)."""
    axis = load_plant(PLANTS / "index_table.toml").axis()
    move = planned(axis, name, 30.0, 6.0)
    for direction in (1, -1):
        assert_as_first_principles(axis, move, direction, rel=1e-9)


def assert_voltage_reverses_late(axis: AxisModel, move) -> None:  # type: ignore[no-untyped-def]
    """Both ways: ``e`` changes sign exactly twice, both after the peak braking (the most negative
    ``a``) and before ``i``'s last return to friction's sign; the move is as first principles."""
    duration = float(move.duration)
    t = np.linspace(0.0, duration, 20_001)[1:-1]
    braking = t[np.argmin(move.at_time(t).a)]
    for direction in (1, -1):
        _, torque, power = first_principles(axis, move, direction)(t)
        current = torque / axis.torque_constant
        reversals, returns = (t[np.flatnonzero(np.diff(np.sign(x)) != 0)] for x in (power / current, current))
        assert len(reversals) == 2 and braking < reversals[0] and reversals[1] < returns[-1]
        assert_as_first_principles(axis, move, direction)


@pytest.mark.parametrize(
    ("plant", "name", "distance", "duration"),
    [
        ("cartesian_axis", "poly345", 0.1, 0.5),
        ("cartesian_axis", "poly4567", 0.1, 0.5),
        ("index_table", "poly345", 3.0, 1.0),
        ("cartesian_axis", "poly345", 0.1, 0.538),  # e dips below zero by 0.06 V, 0.018 T long
    ],
)
def test_a_voltage_that_reverses_only_late_in_the_deceleration(
    plant: str, name: str, distance: float, duration: float
) -> None:
    """Shipped plants, within their torque limits, whose back-EMF dominates ``e = R i + Ke v / Kr``.
    The motor brakes (``i < 0``) from about 0.55 T and regenerates; only past the peak braking
    does ``e`` turn negative (the winding's loss exceeds the power returned: ``p = e i > 0`` while
    braking), and positive again before ``i`` returns to friction's sign.  Both roots of ``e`` lie
    after every stationary point of ``F`` and ``i``; only that of ``e`` (``J' j + (b' + Ke Kt / (R
    Kr^2)) a = 0``) separates them, and without it, or with it a little off where the dip is
    narrow, a piece holds both signs of ``p``."""
    axis = load_plant(PLANTS / f"{plant}.toml").axis()
    move = get_law(name, round_trip(axis)).plan(distance, duration)
    for direction in (1, -1):
        assert float(move_profile(axis, move, direction).peak_torque) < float(axis.max_torque)
    assert_voltage_reverses_late(axis, move)


def test_a_weak_motors_voltage_reverses_late_too() -> None:
    """The direct bench with ten times its winding's resistance: the back-EMF term of ``e``'s
    stationary point, ``Ke Kt / R`` = 1.16 N m s/rad, is of the order of a strong viscous
    friction's, so both terms place it.  1 rad in 71 ms of poly345: ``e`` reverses twice, late,
    0.05 T apart."""
    base = load_plant(PLANTS / "servo_bench_direct.toml").axis()
    axis = replace(base, resistance=10.0 * base.resistance)
    assert_voltage_reverses_late(axis, get_law("poly345", round_trip(axis)).plan(1.0, 0.071))


def test_the_pieces_end_where_their_signs_change() -> None:
    """On every piece ``F``, ``tau`` and ``p`` keep one sign up to 1e-10 of the move's duration
    from its ends: each root is found to that (the Illinois steps; bisection alone would leave
    2^-16 of a cut interval), and each of the three does change sign in the move."""
    axis = viscous_screw(60.0)
    inset = 1e-10 * 0.6
    for name in ("poly345", "poly4567", "optimal"):
        move = get_law(name, round_trip(axis)).plan(0.2, 0.6)
        for direction in (1, -1):
            starts, ends = piece_bounds(axis, move, direction)
            wide = ends - starts > 4.0 * inset
            at = first_principles(axis, move, direction)
            first, middle, last = (
                np.sign(np.stack(at(t[wide]))) for t in (starts + inset, 0.5 * (starts + ends), ends - inset)
            )
            assert (first == middle).all() and (last == middle).all()
            assert (np.ptp(middle, axis=1) == 2.0).all()  # F, tau and p each take both signs


def test_peaks_of_a_lossy_axis_are_exact() -> None:
    """With a constant gravity the pieces' ends hold every extremum of tau: a dense scan agrees."""
    axis = replace(load_plant(PLANTS / "ballscrew_z.toml").axis(), max_speed=None, rated_torque=None)
    for name in ("trapezoidal", "cycloidal", "poly345", "optimal"):
        law = get_law(name, round_trip(axis))
        move = law.plan(0.2, 0.6, 0.2) if law.has_ramp_times else law.plan(0.2, 0.6)
        peaks = motor_peaks(axis, move)
        t = np.linspace(0.0, 0.6, 200_001)
        scanned = max(np.max(np.abs(first_values(axis, move, d, t))) for d in (1, -1))
        assert float(peaks.torque) >= scanned * (1 - 1e-12)
        assert float(peaks.torque) == pytest.approx(scanned, rel=1e-3)


def scanned_maximum(axis: AxisModel, move, direction: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """``(largest sample, reference maximum)`` of the first-principles ``|tau|``: a 200 001-point
    scan with the phase edges (either side), refined by bounded scalar maximisation around it."""
    from scipy.optimize import minimize_scalar

    duration = float(move.duration)
    edges = np.asarray(move.breakpoints(), dtype=float)
    inset = 1e-14 * duration
    t = np.sort(np.concatenate([np.linspace(0.0, duration, 200_001), edges - inset, edges + inset]))
    t = np.clip(t, inset, duration - inset)  # the law may jump at its ends, as at its phase edges
    torque = first_principles(axis, move, direction)
    scanned = np.abs(torque(t)[1])
    k = int(np.argmax(scanned))
    refined = minimize_scalar(
        lambda x: -abs(float(torque(np.array([x]))[1][0])),
        bounds=(t[max(k - 1, 0)], t[min(k + 1, t.size - 1)]),
        method="bounded",
        options={"xatol": 1e-13},
    )
    return float(scanned[k]), max(float(scanned[k]), -float(refined.fun))


@pytest.mark.parametrize(
    ("efficiency", "angle", "heavier", "distance", "duration"),
    [(1.0, 0.0, 1.0, 1.0, 1.2), (0.85, 0.0, 1.0, 1.0, 1.2)]
    + [(0.92, angle, 3.0, 1.5, 1.0) for angle in (0.7, 1.6, 2.5, -2.8)],
)
def test_peaks_of_an_unbalanced_axis_are_its_maxima(
    efficiency: float, angle: float, heavier: float, distance: float, duration: float
) -> None:
    """With an unbalance a maximum of ``|tau|`` can lie inside a piece, between the quadrature's
    samples (on the index table with its unbalance tripled, at four angles, the largest sample is
    up to 4e-4 short): the peak is the reference maximum (:func:`scanned_maximum`) to 1e-13 (three
    steps of the parabolic refinement leave up to 4e-13), never below a sample, and the same inside
    a sweep of distances and durations as alone."""
    base = load_plant(PLANTS / "index_table.toml").axis()
    axis = replace(
        base, efficiency=efficiency, unbalance_angle=angle, unbalance_torque=heavier * base.unbalance_torque
    )
    for name in ("trapezoidal", "cycloidal", "poly345", "poly4567", "optimal"):
        law = get_law(name, round_trip(axis))
        ramp = duration / 3.0 if law.has_ramp_times else None
        move = law.plan(distance, duration, ramp, ramp)
        for direction in (1, -1):
            sample, reference = scanned_maximum(axis, move, direction)
            peak = float(move_profile(axis, move, direction).peak_torque)
            assert peak >= sample * (1.0 - 1e-15)
            assert peak == pytest.approx(reference, rel=1e-13, abs=0.0)
        durations, distances = np.array([[0.8], [1.2]]), np.array([0.5, 1.0, 3.0])
        ramps = durations / 3.0 if law.has_ramp_times else None
        swept = move_profile(axis, law.plan(distances, durations, ramps, ramps), 1).peak_torque
        for (i, j), duration in np.ndenumerate(np.broadcast_to(durations, (2, 3))):
            ramp = duration / 3.0 if law.has_ramp_times else None
            alone = move_profile(axis, law.plan(float(distances[j]), duration, ramp, ramp), 1).peak_torque
            # the sweep cuts each move as its longest (more pieces): the refinements agree to 1e-12
            assert float(swept[i, j]) == pytest.approx(float(alone), rel=1e-12, abs=0.0)


def first_values(axis: AxisModel, move, direction: int, t: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    inside = np.clip(t, 1e-12, float(move.duration) - 1e-12)
    return first_principles(axis, move, direction)(inside)[1]


def test_the_bus_reaches_its_periodic_state_over_several_round_trips() -> None:
    """A round trip that regenerates more than it draws fills the capacitor over several trips:
    +5 J drawn, 15 J regenerated, 40 J of capacity, an ideal inverter."""
    cycle = CycleEnergy(
        pieces=np.array([5.0, -15.0]), forward_pieces=1, period=1.0, torque_squared=0.0, peak_torque=0.0
    )
    bus = BusModel(inverter_efficiency=1.0, storable_energy=40.0)
    # trips 1..5 from empty: stored 15, 25, 35, 40 (5 J burnt), 40 (10 J burnt): the steady trip
    # draws nothing from the grid and burns 10 J
    assert [float(x) for x in cycle.bus(bus)] == pytest.approx([0.0, 10.0], abs=1e-12)
    assert [float(x) for x in cycle.bus(bus, 2)] == pytest.approx([2.5, 0.0], abs=1e-12)
    assert [float(x) for x in cycle.bus(bus, 5)] == pytest.approx([1.0, 3.0], abs=1e-12)
    assert float(cycle.priced(Policy.parse("bus"), bus)) == pytest.approx(0.0, abs=1e-12)
    assert float(cycle.priced(Policy.parse("consumed"), bus)) == 5.0
    assert float(cycle.priced(Policy.parse("efficiency:0.4"), bus)) == pytest.approx(5.0 - 0.4 * 15.0)


def test_holding_an_unbalanced_load_where_it_rests() -> None:
    """The dwells hold the table at q = L and at q = 0: R (Kr U cos(q + phi) / eta / Kt)^2 each,
    and they enter the RMS torque over 2 (T + dwell)."""
    axis = load_plant(PLANTS / "index_table.toml").axis()
    move = get_law("cycloidal").plan(1.0, 1.2, 0.4)
    dwell = 0.5
    still, held = cycle_energy(axis, move, 0.0), cycle_energy(axis, move, dwell)
    torques = [
        axis.ratio * axis.unbalance_torque * np.cos(q + axis.unbalance_angle) / axis.efficiency
        for q in (1.0, 0.0)
    ]
    energies = [axis.resistance * (t / axis.torque_constant) ** 2 * dwell for t in torques]
    assert float(held.net - still.net) == pytest.approx(sum(energies), rel=1e-12)
    squared = float(still.torque_squared) + sum(t**2 for t in torques) * dwell
    assert float(held.rms_torque) == pytest.approx(np.sqrt(squared / (2 * (1.2 + dwell))), rel=1e-12)
    found = report(axis, move, dwell=dwell, policy=Policy.parse("consumed"))
    assert float(found.energy_dwell) == pytest.approx(sum(energies), rel=1e-12)
    assert float(found.energy_round_trip) == pytest.approx(float(held.consumed), rel=1e-12)


@pytest.mark.parametrize("name", ["trapezoidal", "cycloidal", "poly345", "optimal"])
def test_a_sweep_equals_its_plants_one_by_one(name: str) -> None:
    """Vectorised over plants (masses, efficiencies, gravity) and move times, each element is
    what the same plant and move give alone."""
    base = load_plant(PLANTS / "ballscrew_z.toml").axis()
    masses, efficiency = np.array([10.0, 50.0, 80.0]), np.array([1.0, 0.9, 0.7])
    sweep = replace(base, load_inertia=masses, gravity_force=masses * 9.80665, efficiency=efficiency)
    durations = np.array([0.6, 1.0, 1.7])
    law = get_law(name, round_trip(sweep))
    ramps = durations / 3 if law.has_ramp_times else None
    together = cycle_energy(sweep, law.plan(0.2, durations, ramps, ramps), 0.3)
    for k in range(3):
        alone_axis = replace(
            sweep, load_inertia=masses[k], gravity_force=masses[k] * 9.80665, efficiency=efficiency[k]
        )
        alone_law = get_law(name, round_trip(alone_axis))
        ramp = None if ramps is None else float(ramps[k])
        alone = cycle_energy(alone_axis, alone_law.plan(0.2, float(durations[k]), ramp, ramp), 0.3)
        for field in ("net", "consumed", "regenerated", "rms_torque"):
            assert float(getattr(together, field)[k]) == pytest.approx(
                float(getattr(alone, field)), rel=1e-12
            )
        assert float(together.peak_torque[k]) == pytest.approx(float(alone.peak_torque), rel=1e-12)


@pytest.mark.parametrize("name", ["poly345", "optimal", "cycloidal"])
def test_a_sweep_of_plants_under_one_move_is_each_plant_alone(name: str) -> None:
    """Plants swept (masses, efficiencies, an unbalance) under one scalar move: the sweep's shape
    is the plants', and each element is what its plant gives alone, both ways."""
    base = load_plant(PLANTS / "index_table.toml").axis()
    masses, efficiency = np.array([2.0, 8.0, 20.0]), np.array([1.0, 0.9, 0.7])
    sweep = replace(base, load_inertia=masses, efficiency=efficiency)
    move = planned(base, name, 1.0, 1.2)
    for direction in (1, -1):
        together = move_profile(sweep, move, direction)
        assert together.consumed.shape == together.peak_torque.shape == (3,)
        for k in range(3):
            alone = move_profile(
                replace(base, load_inertia=masses[k], efficiency=efficiency[k]), move, direction
            )
            for field in ("consumed", "regenerated", "torque_squared", "peak_torque"):
                assert float(getattr(together, field)[k]) == pytest.approx(
                    float(getattr(alone, field)), rel=1e-12, abs=0.0
                )


def test_a_cycloid_round_trip_splits_into_its_moves_and_dwells() -> None:
    axis = load_plant(PLANTS / "ballscrew_z.toml").axis()
    move = get_law("cycloidal").plan(0.2, 0.9, 0.3)
    cycle = cycle_energy(axis, move, 0.4)
    assert float(cycle.regenerated) == pytest.approx(float(cycle.consumed - cycle.net), rel=1e-12)
    consumed = Policy.parse("consumed")
    found = report(axis, move, dwell=0.4, policy=consumed)
    alone = [move_profile(axis, move, d).consumed for d in (1, -1)]
    assert float(found.energy_one_way) == pytest.approx(float(alone[0]), rel=1e-12)
    assert float(found.energy_return) == pytest.approx(float(alone[1]), rel=1e-12)
    assert found.policy.label == "consumed" and Policy.parse("efficiency:0.25").label == "efficiency:0.25"
    assert found.energies["regenerated"] == pytest.approx(float(cycle.regenerated), rel=1e-12)
