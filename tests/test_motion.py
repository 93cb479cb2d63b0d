"""The references a motion gives: a machine axis's moves (``AxisMotion``, the AxisSchedule
FMU's) and the paper's round trip (``Cycle``, the TrajectoryPlanner FMU's).

Checked against the moves themselves: inside a move the law from its origin in its direction,
between moves the axis holding where it stopped, the position the integral of the speed and the
speed the integral of the acceleration, the periods repeating and the motion finished after the
last; a round trip as the motion of its two moves; its sampler as the motion; every mistake
refused by name.
"""

from __future__ import annotations

import tomllib
from dataclasses import replace

import numpy as np
import pytest

from conftest import PLANTS
from machine_cases import random_cycle, with_profile
from servo_energy.bus_cycle import PlacedMove, placed_moves
from servo_energy.coefficients import round_trip
from servo_energy.cycle import Cycle, CycleSampler, CycleSettings, plan_cycle
from servo_energy.errors import InputError
from servo_energy.laws import get_law
from servo_energy.machine_motion import AxisMotion
from servo_energy.optimize import optimize
from servo_energy.plant_record import load_plant

CYCLES = 2


def gantry_motions(seed: int) -> list[tuple[list[PlacedMove], AxisMotion]]:
    """Each axis of a random gantry schedule, Y cycloidal and Z optimal: its placed moves and its
    motion over two periods."""
    cycle, schedule = random_cycle(seed, 1e-3)
    cycle = with_profile(with_profile(cycle, "cycloidal", axis=1), "optimal", axis=2)
    placed = placed_moves(cycle, schedule)
    motions = []
    for axis in range(len(cycle.machine.axes)):
        moves = [p for p, m in zip(placed, cycle.moves, strict=True) if m.axis == axis]
        motions.append((moves, AxisMotion.of(moves[::-1], cycle.period, CYCLES)))
    return motions


def cumulative_trapezoid(values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``int_{t_0}^{t_i} values dt`` by the trapezoidal rule, from 0."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (values[1:] + values[:-1]) * np.diff(times))])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_inside_a_move_the_axis_follows_its_law_from_its_origin(seed: int) -> None:
    """Just after its start, at 1/4, 1/2, 3/4 and just before its end, in both periods:
    ``q = q_j + d_j q*_j``, ``v = d_j v*_j``, ``a = d_j a*_j``, the moves given in reverse order."""
    for moves, motion in gantry_motions(seed):
        for placed in moves:
            local = np.array([1e-6, 0.25, 0.5, 0.75, 1.0 - 1e-6]) * float(placed.move.duration)
            kin = placed.move.at_time(local)
            for period in range(CYCLES):
                q, v, a, finished = motion.at_times(period * motion.period + placed.start + local)
                assert q == pytest.approx(placed.origin + placed.direction * kin.q, rel=1e-12, abs=1e-12)
                assert v == pytest.approx(placed.direction * kin.v, rel=1e-12, abs=1e-12)
                assert a == pytest.approx(placed.direction * kin.a, rel=1e-12, abs=1e-12)
                assert not finished.any()


@pytest.mark.parametrize("seed", [0, 1])
def test_between_moves_the_axis_holds_where_it_stopped(seed: int) -> None:
    """Before the first move at 0, after each move at its end ``q_j + d_j |L_j|``, at rest."""
    for moves, motion in gantry_motions(seed):
        ends = [0.0, *(p.end for p in moves)]
        starts = [p.start for p in moves] + [motion.period]
        stops = [0.0, *(p.origin + p.direction * float(p.move.distance) for p in moves)]
        for end, start, stop in zip(ends, starts, stops, strict=True):
            times = np.linspace(end, start, 7)[1:-1]
            q, v, a, _ = motion.at_times(np.concatenate([times, times + motion.period]))
            assert q == pytest.approx(stop, rel=0, abs=1e-12)
            assert not v.any() and not a.any()
        assert stops[-1] == pytest.approx(0.0, abs=1e-12)  # the axis returns to 0


def test_the_position_is_the_integral_of_the_speed_and_the_speed_of_the_acceleration() -> None:
    """On 400 000 samples over both periods: ``q(t) = int v dt`` to 1e-8 of the largest q (v is
    continuous); ``v(t) = int a dt`` to a few samples' worth of the largest a, ``4 h max|a|`` (the
    trapezoid's acceleration jumps, and the rule errs by up to half a step at each)."""
    for _, motion in gantry_motions(3):
        times = np.linspace(0.0, motion.duration, 400_001)[:-1]
        q, v, a, _ = motion.at_times(times)
        assert np.abs(cumulative_trapezoid(v, times) - q).max() <= 1e-8 * np.abs(q).max()
        h = times[1] - times[0]
        assert np.abs(cumulative_trapezoid(a, times) - v).max() <= 4.0 * h * np.abs(a).max()


def test_the_motion_finishes_after_its_periods_at_rest_at_zero() -> None:
    """Every period the same; from ``cycles * period`` on finished with ``q = v = a = 0``; the
    scalar ``at_time`` as the vectorised one."""
    for moves, motion in gantry_motions(4):
        assert motion.duration == CYCLES * motion.period
        inside = moves[0].start + 0.5 * float(moves[0].move.duration)
        q, v, a, finished = motion.at_times(np.array([inside, inside + motion.period]))
        assert (
            q[1] == pytest.approx(q[0], rel=1e-12) and v[1] == pytest.approx(v[0], rel=1e-12) and v[0] != 0.0
        )
        assert not finished.any()
        late = motion.duration + np.array([0.0, inside, 3.0 * motion.period])
        q, v, a, finished = motion.at_times(late)
        assert finished.all() and not q.any() and not v.any() and not a.any()
        just_before = np.nextafter(motion.duration, 0.0)
        assert motion.at_time(just_before)[3] is False
        assert motion.at_time(inside) == tuple(x[0].item() for x in motion.at_times(np.array([inside])))


def there_and_back(move: PlacedMove) -> list[PlacedMove]:
    """``move`` and, as it ends, its return to where it started."""
    back = PlacedMove(
        move.move, -move.direction, move.origin + move.direction * float(move.move.distance), move.end
    )
    return [move, back]


def test_moves_that_overlap_or_overrun_the_period_are_refused_by_name() -> None:
    """A move starting before 0 or before the one it follows ends (Z's third), a period shorter
    than the last move's end (one of 4.8 s, a move and its return under 1 s), fewer than one
    cycle: an InputError naming the field; within 1e-12 of the period, kept."""
    moves, motion = gantry_motions(0)[2]
    assert len(moves) == 4
    tolerance = 1e-12 * motion.period
    with pytest.raises(InputError, match=r"^move1\.start = -1e-09: must be >= 0\.0 s \(the period starts\)$"):
        AxisMotion.of([replace(moves[0], start=-1e-9), *moves[1:]], motion.period, 1)
    early = [*moves[:2], replace(moves[2], start=moves[1].end - 2.0 * tolerance), moves[3]]
    with pytest.raises(InputError, match=r"^move3\.start = .*must be >= .* s \(the move before ends\)$"):
        AxisMotion.of(early, motion.period, 1)
    AxisMotion.of(
        [*moves[:2], replace(moves[2], start=moves[1].end - 0.5 * tolerance), moves[3]], motion.period, 1
    )
    alone = there_and_back(
        replace(moves[0], start=0.0, move=replace(moves[0].move, duration=0.45))
    )  # ends only
    for last in (moves, alone):
        end = last[-1].end
        with pytest.raises(InputError, match=r"^period = .*must be >= .* s: the last move's end"):
            AxisMotion.of(last, end * (1.0 - 2e-12), 1)
        AxisMotion.of(last, end * (1.0 - 0.5e-12), 1)
    assert alone[-1].end < 1.0 < moves[-1].end
    with pytest.raises(InputError, match=r"^cycles = 0: must be >= 1"):
        AxisMotion.of(moves, motion.period, 0)


def test_moves_that_do_not_chain_from_zero_back_to_zero_are_refused_by_name() -> None:
    """A first move away from 0, a move away from where the one before left the axis (Z's second
    and third), a last move that does not bring it back (an axis that would jump at every period):
    an InputError naming the move and its signed distance; within 1e-12 of the longest move,
    kept."""
    moves, motion = gantry_motions(0)[2]
    longest = max(float(m.move.distance) for m in moves)
    for k, offset in ((0, 2e-12), (1, 2e-12), (2, -2e-12)):
        shifted = [*moves[:k], replace(moves[k], origin=moves[k].origin + offset * longest), *moves[k + 1 :]]
        with pytest.raises(
            InputError, match=rf"^move{k + 1}\.origin = .*: must be .* \(where the axis stands\)$"
        ):
            AxisMotion.of(shifted, motion.period, 1)
        kept = [
            *moves[:k],
            replace(moves[k], origin=moves[k].origin + 0.25 * offset * longest),
            *moves[k + 1 :],
        ]
        AxisMotion.of(kept, motion.period, 1)
    last = moves[-1]
    for overshoot, refused in ((2e-12, True), (0.25e-12, False)):
        longer = replace(
            last, move=replace(last.move, distance=float(last.move.distance) + overshoot * longest)
        )
        if refused:
            with pytest.raises(InputError, match=r"^move4\.distance = .*: ends the period at "):
                AxisMotion.of([*moves[:3], longer], motion.period, 1)
        else:
            AxisMotion.of([*moves[:3], longer], motion.period, 1)
    overshooting = [moves[0], replace(moves[1], move=replace(moves[1].move, distance=1.5 * longest))]
    for short in (moves[:3], overshooting, there_and_back(moves[0])[:1]):
        stands = short[-1].origin + short[-1].direction * float(short[-1].move.distance)
        signed = short[-1].direction * float(short[-1].move.distance)
        assert abs(stands) > 1e-3
        with pytest.raises(
            InputError,
            match=rf"^move{len(short)}\.distance = {signed}: ends the period at {stands:.6g}, not 0: "
            "the moves' distances must sum to 0$",
        ):
            AxisMotion.of(short, motion.period, 1)


ROUND_TRIPS = [
    CycleSettings("trapezoidal", 0.25, duration=0.8, t1=0.2, t3=0.3, dwell=0.3, round_trips=2),
    CycleSettings("trapezoidal", 0.25, duration=0.8, t1=0.2, dwell=0.0, round_trips=3),
    CycleSettings("poly345", 0.4, duration=1.1, dwell=0.2, round_trips=2),
    CycleSettings("cycloidal", 0.4, duration=1.1, t1=0.3, dwell=0.2, round_trips=2),
    CycleSettings("optimal", 0.25, timing="T", dwell=0.1, round_trips=2),
]


@pytest.mark.parametrize("settings", ROUND_TRIPS, ids=lambda s: f"{s.profile}-{s.dwell}-{s.round_trips}")
def test_a_round_trip_is_the_motion_of_its_two_moves(settings: CycleSettings) -> None:
    """``Cycle`` equals ``AxisMotion`` of the move from 0 at 0 and its return from L at T + dwell
    over ``2 (T + dwell)``, at 20 000 random times up to beyond its end (1e-12)."""
    cycle = plan_cycle(settings, load_plant(PLANTS / "cartesian_axis.toml").axis())
    move, lead = cycle.move, float(cycle.move.duration) + cycle.dwell
    assert cycle.period == 2.0 * lead and cycle.duration == settings.round_trips * cycle.period
    there_and_back = [PlacedMove(move, 1, 0.0, 0.0), PlacedMove(move, -1, float(move.distance), lead)]
    motion = AxisMotion.of(there_and_back, cycle.period, settings.round_trips)
    times = np.random.default_rng(5).uniform(0.0, 1.2 * cycle.duration, 20_000)
    for got, expected in zip(cycle.at_times(times), motion.at_times(times), strict=True):
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert cycle.at_time(float(times[0])) == tuple(x[0].item() for x in cycle.at_times(times[:1]))


def test_a_given_round_trip_keeps_its_times_and_an_optimised_one_is_the_optimum() -> None:
    """Given: T, t1 and t3 as set (t3 = 0: as t1; none for a law without ramps). Optimised: the
    move ``optimize`` finds for the same mode (t1_ratio for "T", duration for "t1"), in floats."""
    axis = load_plant(PLANTS / "cartesian_axis.toml").axis()
    given = plan_cycle(replace(ROUND_TRIPS[0], timing=tomllib.loads('timing = "given"')["timing"]), axis).move
    assert (given.duration, given.t1, given.t3) == (0.8, 0.2, 0.3)
    assert (plan_cycle(ROUND_TRIPS[1], axis).move.t1, plan_cycle(ROUND_TRIPS[1], axis).move.t3) == (0.2, 0.2)
    assert plan_cycle(ROUND_TRIPS[2], axis).move.t1 is None
    law = get_law("trapezoidal", round_trip(axis))
    for timing, extra in (("T", {"t1_ratio": 0.25}), ("t1", {"duration": 1.3}), ("both", {})):
        parsed = tomllib.loads(f'timing = "{timing}"')["timing"]  # as a file gives it, not the literal
        settings = CycleSettings("trapezoidal", 0.25, duration=1.3, t1_ratio=0.25, timing=parsed, dwell=0.2)
        move = plan_cycle(settings, axis).move
        best = optimize(axis, law, 0.25, timing, constrained=False, dwell=0.2, **extra).move
        for field in ("duration", "t1", "t3"):
            assert type(getattr(move, field)) is float
            assert getattr(move, field) == pytest.approx(float(getattr(best, field)), rel=1e-12)
    polynomial = plan_cycle(CycleSettings("poly345", 0.25, timing="T", dwell=0.2), axis).move
    assert polynomial.t1 is None and polynomial.duration == pytest.approx(
        float(
            optimize(axis, get_law("poly345", round_trip(axis)), 0.25, "T", constrained=False).move.duration
        ),
        rel=1e-12,
    )


def test_an_optimised_round_trip_is_the_papers_unconstrained_optimum_even_past_a_limit() -> None:
    """Timing "t1" at T = 0.52 s on the Cartesian axis: the energy optimum t1* = T/3 (Table 2's
    Test t1) needs more than the motor's 11.4 N m, and the scenario runs it as the paper does;
    the constrained optimum (``optimize``'s default) would lengthen the ramps to about 0.199 s."""
    axis = load_plant(PLANTS / "cartesian_axis.toml").axis()
    move = plan_cycle(CycleSettings("trapezoidal", 0.25, duration=0.52, timing="t1"), axis).move
    assert move.t1 == move.t3 == pytest.approx(0.52 / 3.0, rel=1e-4)
    law = get_law("trapezoidal", round_trip(axis))
    limited = optimize(axis, law, 0.25, "t1", duration=0.52).move
    assert float(limited.t1) > 0.19  # the limit binds: the two differ


def test_a_round_trips_defaults_are_one_trip_of_one_second_with_ramps_of_a_third() -> None:
    """Unset: T = 1 s, no dwell, one round trip, t1 = t3 = t1_ratio T (T/3, the paper's ramps)
    whether given or optimised; a t1 given, t3 as it."""
    axis = load_plant(PLANTS / "cartesian_axis.toml").axis()
    cycle = plan_cycle(CycleSettings("poly345", 0.25), axis)
    assert (cycle.move.duration, cycle.dwell, cycle.round_trips, cycle.period) == (1.0, 0.0, 1, 2.0)
    given = plan_cycle(CycleSettings("trapezoidal", 0.25, duration=1.2), axis).move
    assert (given.duration, given.t1, given.t3) == (1.2, 1.2 / 3.0, 1.2 / 3.0)
    quarter = plan_cycle(CycleSettings("cycloidal", 0.25, duration=1.2, t1_ratio=0.25), axis).move
    assert quarter.t1 == quarter.t3 == 0.3
    assert plan_cycle(CycleSettings("trapezoidal", 0.25, t1=0.2), axis).move.t3 == 0.2
    third = plan_cycle(CycleSettings("trapezoidal", 0.25, timing="T"), axis).move
    assert third.t1 == third.t3 == pytest.approx(third.duration / 3.0, rel=1e-12)


@pytest.mark.parametrize(
    ("field", "value", "reason"),
    [
        ("timing", "fast", "must be one of given, T, t1, both"),
        ("round_trips", 0, "must be >= 1"),
        ("dwell", -0.1, "must be >= 0 s"),
        ("dwell", float("nan"), "must be >= 0 s"),
        ("dwell", float("inf"), "must be >= 0 s"),
    ],
)
def test_a_round_trip_refuses_a_bad_setting_by_name(field: str, value: object, reason: str) -> None:
    """An InputError naming the field, its value and the rule."""
    settings = replace(CycleSettings("trapezoidal", 0.25, duration=0.8, t1=0.2), **{field: value})
    with pytest.raises(InputError) as refused:
        plan_cycle(settings, load_plant(PLANTS / "cartesian_axis.toml").axis())
    assert refused.value.field == field and refused.value.reason.startswith(reason)


class CountedMotion:
    """A motion that counts the blocks asked of it."""

    def __init__(self, motion: Cycle) -> None:
        self.motion, self.blocks = motion, 0

    def at_times(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        self.blocks += 1
        return self.motion.at_times(times)


def test_the_sampler_gives_the_motion_across_its_blocks_and_when_the_grid_changes() -> None:
    """``sample(t, step)`` equals ``at_time(t)`` over three blocks of 1 ms steps, after a jump back
    in time, off the grid, and on a new step (the move's phases off the grids: its acceleration
    jumps there, and the sampler's times are rounded apart from these). A block is evaluated
    only where the grid breaks: 3 for the first 3000 steps, 3 for the jumps, 2 for the last 1999."""
    settings = CycleSettings("trapezoidal", 0.25, duration=0.8137, t1=0.2113, t3=0.2971, dwell=0.3011)
    cycle = plan_cycle(settings, load_plant(PLANTS / "cartesian_axis.toml").axis())
    counted = CountedMotion(cycle)
    sampler = CycleSampler(counted, block=1024)
    times = [n * 1e-3 for n in range(3000)] + [0.5, 0.5004, 0.7] + [0.7 + n * 2.5e-4 for n in range(1, 2000)]
    steps = [1e-3] * 3000 + [1e-3] * 3 + [2.5e-4] * 1999
    for n, (t, step) in enumerate(zip(times, steps, strict=True)):
        assert sampler.sample(t, step) == pytest.approx(cycle.at_time(t), rel=1e-12, abs=1e-12)
        if n == 2999:
            assert counted.blocks == 3
    assert counted.blocks == 8


@pytest.mark.parametrize("period", [0.0, -1.0, float("nan"), float("inf")])
def test_a_period_that_is_not_a_finite_number_above_zero_is_refused_even_without_moves(period: float) -> None:
    """An axis with no moves rests at 0 whatever the period, but a period of 0 s or NaN would
    divide by itself at every sample (``t mod period``); refused by name."""
    with pytest.raises(InputError, match=rf"^period = {period}: must be a finite number > 0 s$"):
        AxisMotion.of([], period, 1)
    assert AxisMotion.of([], 1e-3, 1).duration == 1e-3
