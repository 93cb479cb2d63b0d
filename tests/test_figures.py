"""The figures draw what their labels say, in process: the sweep's closed form is the record's net
energy per round trip (dwells holding the load included) at every swept value and its optimum a
minimum of it; each marker is the point, optimum or paper value it names.  The offset figure is the
bus closed form of the schedule each offset makes, the offsets worked out by hand on the gantry."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib import image
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from conftest import ROOT
from made_up import made_up_points, screened_gantry
from servo_energy.bus_cycle import bus_cycle
from servo_energy.coefficients import round_trip
from servo_energy.figures import draw_sweep, plot_sweep, save_figure
from servo_energy.laws import get_law
from servo_energy.machine_cycle import Schedule
from servo_energy.optimize import optimize
from servo_energy.scenario import Scenario, SweepPoint, load_scenario
from servo_energy.schedule import ScheduleResult
from servo_energy.schedule_figure import OFFSET_POINTS, draw_offset, offset_curve, plot_offset
from servo_energy.sweep import PointResult, SweepResult, closed_form

SCENARIOS = ROOT / "scenarios"
#: 7 x 4.4 in at 130 dpi, RGBA: the README's figures' size
FIGURE_PIXELS = (572, 910, 4)
#: T swept, t1 swept; lossless, lifting (holding in every dwell), unbalanced and lossy
SWEEPS = ("cartesian_trapezoidal_test_T", "ballscrew_z_test_T", "index_table_test_T", "bench_direct_test_t1")


@pytest.fixture(autouse=True)
def no_figure_left_open() -> Iterator[None]:
    """Each test starts with no figure open, whatever the last one left."""
    plt.close("all")
    yield
    plt.close("all")


def drawn(ax: Axes) -> dict[str, Line2D]:
    """Every line and marker of ``ax`` by its legend label."""
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert len(lines) == len(ax.get_lines())  # no two share a label
    return lines


def xy(line: Line2D) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def at(scenario: Scenario, x: float) -> SweepPoint:
    """The sweep point of ``scenario`` at the swept value ``x`` (T or t1), s."""
    if scenario.vary == "t1":
        assert scenario.duration is not None
        return SweepPoint(0, "t1", scenario.duration, x, x)
    ramp = None if scenario.t1_ratio is None else scenario.t1_ratio * x
    return SweepPoint(0, "T", x, ramp, ramp)


def net(scenario: Scenario, x: float) -> float:
    """The record's closed form (``sweep.closed_form``): net J per round trip, dwells included."""
    return float(closed_form(scenario, at(scenario, x))["net"])


def closed_form_optimum(lines: dict[str, Line2D], scenario: Scenario) -> tuple[float, float]:
    """The star's ``(T or t1 s, J)``, its label naming it, and both sides of it costing more."""
    (star,) = (line for label, line in lines.items() if label.startswith("closed-form optimum"))
    (best_x,), (best_y,) = xy(star)
    assert star.get_label() == f"closed-form optimum {scenario.vary} = {best_x:.3g} s"
    for side in (1 - 1e-3, 1 + 1e-3):  # a minimum
        assert net(scenario, best_x * side) > net(scenario, best_x)
    return float(best_x), float(best_y)


def swept(points: list[PointResult]) -> np.ndarray:
    return np.array([p.point.duration if p.point.varied == "T" else p.point.t1 for p in points])


@dataclasses.dataclass
class SweepFigure:
    scenario: Scenario
    points: list[PointResult]
    ax: Axes
    lines: dict[str, Line2D]


@pytest.fixture(params=SWEEPS)
def sweep_figure(request: pytest.FixtureRequest) -> Iterator[SweepFigure]:
    """The figure of a shipped scenario's made-up sweep, its co-simulated optimum at point 2."""
    scenario = load_scenario(SCENARIOS / f"{request.param}.toml")
    points = made_up_points(scenario, cheapest_cosim=2)
    figure, ax = draw_sweep(SweepResult(scenario, points))
    yield SweepFigure(scenario, points, ax, drawn(ax))
    plt.close(figure)


def test_the_sweep_figure_draws_the_records_closed_form_and_its_optimum(sweep_figure: SweepFigure) -> None:
    scenario, points, lines = sweep_figure.scenario, sweep_figure.points, sweep_figure.lines
    x, y = xy(lines["closed form"])
    values = swept(points)
    assert x.size == 400 and (x[0], x[-1]) == (values.min(), values.max()) and np.all(np.diff(x) > 0)
    for k in (*range(0, 400, 57), 399):
        assert y[k] == pytest.approx(net(scenario, x[k]), rel=1e-9, abs=0), x[k]
    best_x, best_y = closed_form_optimum(lines, scenario)
    assert best_y == pytest.approx(net(scenario, best_x), rel=1e-9, abs=0)
    if x[0] <= best_x <= x[-1]:
        assert best_y <= y.min() * (1 + 1e-12)


def test_the_sweep_figure_marks_each_point_and_the_grid_optimum(sweep_figure: SweepFigure) -> None:
    scenario, points, ax, lines = (
        sweep_figure.scenario,
        sweep_figure.points,
        sweep_figure.ax,
        sweep_figure.lines,
    )
    values = swept(points)
    for label, field in (
        ("co-simulated (net)", "energy_cosim"),
        ("co-simulated, Eq. (11) consumed", "energy_consumed"),
    ):
        x, y = xy(lines[label])
        assert (x == values).all() and (y == [getattr(p, field) for p in points]).all(), label
    grid_best = lines[f"co-simulated optimum {scenario.vary} = {values[2]:.3g} s"]
    assert xy(grid_best) == ([values[2]], [points[2].energy_cosim])
    unit = "T / s" if scenario.vary == "T" else f"t1 = t3 / s  (T = {scenario.duration:g} s)"
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == (
        unit,
        "energy per round trip / J",
        scenario.name,
    )


@pytest.mark.parametrize(
    ("name", "limit"),
    [
        ("cartesian_trapezoidal_test_T", {"max_speed": 35.0}),  # rad/s; 41.3 at T = 1.37 s
        ("bench_direct_test_t1", {"max_torque": 20.0}),  # N m; 28.0 at t1 = 0.117 s
    ],
)
def test_the_optima_drawn_are_the_unconstrained_one_and_the_first_least_point(
    name: str, limit: dict[str, float]
) -> None:
    """A motor limit that the closed-form optimum breaks does not move its star (the planner's
    optimum is unconstrained, as the paper's); of two points equally least, the first is the
    co-simulated optimum, as in the sweep's record."""
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    motor = dataclasses.replace(scenario.plant.motor, **limit)
    limited = dataclasses.replace(scenario, plant=dataclasses.replace(scenario.plant, motor=motor))
    points = made_up_points(limited, cheapest_cosim=3)
    points[6] = dataclasses.replace(points[6], energy_cosim=points[3].energy_cosim)
    result = SweepResult(limited, points)
    _, ax = draw_sweep(result)
    lines = drawn(ax)
    best_x, _ = closed_form_optimum(lines, limited)
    axis = limited.plant.axis()
    law = get_law(limited.profile, round_trip(axis))
    if limited.vary == "T":
        feasible = optimize(axis, law, limited.distance, "T", t1_ratio=limited.t1_ratio, dwell=limited.dwell)
        assert feasible.move.duration > 1.05 * best_x  # the limit binds there
    else:
        feasible = optimize(axis, law, limited.distance, "t1", duration=limited.duration, dwell=limited.dwell)
        assert feasible.move.t1 > 1.05 * best_x
    grid_best = lines[f"co-simulated optimum {limited.vary} = {swept(points)[3]:.3g} s"]
    assert xy(grid_best) == ([swept(points)[3]], [points[3].energy_cosim])
    assert result.record()["optimum"]["cosim"]["index"] == 3


@pytest.mark.parametrize(("apart", "shown"), [(0.0, False), (0.9, False), (1.0, False), (1.1, True)])
def test_the_consumed_energy_is_drawn_where_it_differs_from_the_net_by_over_a_thousandth(
    apart: float, shown: bool
) -> None:
    """Beyond 0.1 % of the largest net energy (1 J of 1000 J, exactly), as where a move
    regenerates; else it would hide the net markers."""
    scenario = load_scenario(SCENARIOS / "cartesian_trapezoidal_test_T.toml")
    points = [
        dataclasses.replace(p, energy_cosim=1000.0, energy_consumed=1000.0) for p in made_up_points(scenario)
    ]
    points[4] = dataclasses.replace(points[4], energy_consumed=1000.0 + apart)
    figure, ax = draw_sweep(SweepResult(scenario, points))
    assert ("co-simulated, Eq. (11) consumed" in drawn(ax)) is shown
    plt.close(figure)


def test_the_papers_optima_are_marked_where_they_lie_and_at_the_edge_where_outside() -> None:
    """Table 2's trapezoidal Test T: 1.37 s, 137.9 J (red) and the experiment's 1.4 s, 139 J
    (orange), within the sweep's 0.7 to 2.0 s; a T without an energy, or outside the sweep, is a
    dotted line, the latter at the edge it passes."""
    scenario = load_scenario(SCENARIOS / "cartesian_trapezoidal_test_T.toml")
    points = made_up_points(scenario)
    figure, ax = draw_sweep(SweepResult(scenario, points))
    lines = drawn(ax)
    for label, data, marker, colour in (
        ("paper: T = 1.37 s, 137.9 J", ([1.37], [137.9]), "v", "tab:red"),
        ("paper, experimental: T = 1.4 s, 139 J", ([1.4], [139.0]), "^", "tab:orange"),
    ):
        line = lines[label]
        assert xy(line) == data and line.get_marker() == marker and line.get_color() == colour
    plt.close(figure)
    for paper, expected in (
        ({"optimum": 1.2}, {"paper: T = 1.2 s": 1.2}),
        ({"optimum": 0.7}, {"paper: T = 0.7 s": 0.7}),  # on the sweep's edges: inside
        ({"experimental_optimum": 2.0}, {"paper, experimental: T = 2 s": 2.0}),
        ({"optimum": 2.5, "energy": 130.0}, {"paper: T = 2.5 s (outside)": 2.0}),
        (
            {"experimental_optimum": 0.5, "experimental_energy": 150.0},
            {"paper, experimental: T = 0.5 s (outside)": 0.7},
        ),
        ({"experimental_optimum": 1.9}, {"paper, experimental: T = 1.9 s": 1.9}),
    ):
        figure, ax = draw_sweep(SweepResult(dataclasses.replace(scenario, paper=paper), points))
        marked = {k: v for k, v in drawn(ax).items() if k.startswith("paper")}
        assert {k: list(xy(v)[0]) for k, v in marked.items()} == {k: [v, v] for k, v in expected.items()}
        assert all(line.get_linestyle() == ":" and line.get_color() == "tab:red" for line in marked.values())
        plt.close(figure)
    for x in (0.7, 2.0):
        figure, ax = draw_sweep(
            SweepResult(dataclasses.replace(scenario, paper={"optimum": x, "energy": 1.0}), points)
        )
        assert xy(drawn(ax)[f"paper: T = {x:g} s, 1 J"]) == ([x], [1.0])
        plt.close(figure)
    figure, ax = draw_sweep(SweepResult(dataclasses.replace(scenario, paper={}), points))
    assert not [k for k in drawn(ax) if k.startswith("paper")]
    plt.close(figure)


def test_a_written_figure_is_a_png_with_every_label_in_its_legend(tmp_path: Path) -> None:
    scenario = load_scenario(SCENARIOS / "cartesian_trapezoidal_test_T.toml")
    result = SweepResult(scenario, made_up_points(scenario))
    figure, ax = draw_sweep(result)
    labels = list(drawn(ax))
    target = save_figure(figure, ax, tmp_path / "new" / "folder" / "sweep.png", legend_size=7.5)
    assert target == tmp_path / "new" / "folder" / "sweep.png"
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    legend = ax.get_legend()
    assert [text.get_text() for text in legend.get_texts()] == labels
    assert all(text.get_fontsize() == 7.5 for text in legend.get_texts())
    assert not plt.get_fignums()  # closed once written
    again = tmp_path / "again.png"
    assert plot_sweep(result, again) == again
    assert image.imread(str(again)).shape == FIGURE_PIXELS
    assert not plt.get_fignums()


@pytest.fixture(scope="module")
def gantry() -> ScheduleResult:
    return screened_gantry()


def earliest_starts() -> np.ndarray:
    """The gantry's moves each as early as it may at the programmed durations, by hand: x and y
    out at 0; z down 0.3 s before the later of them ends (0.8 s); up 0.2 s after (lead -0.2); x
    and y back 0.1 s before z is up; z down 0.3 s before x back ends; up 0.2 s after that."""
    return np.array([0.0, 0.0, 0.5, 1.3, 1.8, 1.8, 2.3, 3.1])


def test_the_offset_curve_is_the_bus_of_each_schedule_it_makes(gantry: ScheduleResult) -> None:
    """``y_back`` slides from 0.1 s before ``z_place_up`` ends (1.9 s) to its latest start, 3.1 s:
    ``z_pick_down``'s latest (the period 4.8 s less 0.6 s, less 0.6 s and the 0.2 s lag of
    ``z_pick_up``) less 0.6 s plus its 0.3 s lead.  What follows moves with it: ``z_pick_down``
    starts 0.3 s before y is back (not before 2.3 s), ``z_pick_up`` 0.2 s after it ends.  Each
    energy is the grid energy of that schedule; ``z_pick_up``, which nothing follows, slides from
    0.2 s after ``z_pick_down`` ends to 4.2 s; ``z_place_down`` from 0.3 s before x is out (0.8 s)
    to 1.6 s (``z_place_up``'s latest, 2.4 s: ``x_back``'s 2.9 s less 0.6 s plus its 0.1 s lead,
    less 0.6 s and the 0.2 s lag), its offset from the later of the two it follows, however many
    points are drawn."""
    cycle = gantry.cycle
    durations = gantry.programmed.schedule.durations
    offsets, energies = offset_curve(gantry, 5)
    assert offsets.shape == energies.shape == (OFFSET_POINTS,)
    assert offsets == pytest.approx(np.linspace(-0.1, 3.1 - 1.9, OFFSET_POINTS), rel=0, abs=1e-12)
    for k in range(0, OFFSET_POINTS, 10):
        starts = earliest_starts()
        starts[5] = 1.9 + offsets[k]
        starts[6] = max(2.3, starts[5] + 0.6 - 0.3)
        starts[7] = starts[6] + 0.6 + 0.2
        expected = bus_cycle(cycle, Schedule(starts, durations)).grid
        assert energies[k] == pytest.approx(expected, rel=1e-12, abs=0), offsets[k]
    assert np.ptp(energies) > 1.0  # the bus sees where y brakes
    last, _ = offset_curve(gantry, 7, points=12)
    assert last == pytest.approx(np.linspace(0.2, 4.2 - 2.9, 12), rel=0, abs=1e-12)
    for points in (2, 7):
        placed, _ = offset_curve(gantry, 2, points=points)
        assert placed == pytest.approx(np.linspace(-0.3, 1.6 - 0.8, points), rel=0, abs=1e-12)
    first, _ = offset_curve(gantry, 0, points=5)  # x_out follows nothing: its offset is its start
    assert first[0] == 0.0 and np.all(np.diff(first) > 0) and np.ptp(np.diff(first)) < 1e-12


def test_the_offset_figure_draws_the_curve_and_marks_what_it_names(
    gantry: ScheduleResult, tmp_path: Path
) -> None:
    offsets = np.linspace(0.2, 1.3, 5)
    energies = np.array([30.0, 20.0, 10.0, 15.0, 25.0])
    figure, ax = draw_offset(gantry, 7, (offsets, energies))
    lines = drawn(ax)
    x, y = xy(lines["bus closed form, the programmed durations"])
    assert (x == offsets).all() and (y == energies).all()
    assert xy(lines["best offset 0.750 s"]) == (0.75, 10.0)
    assert xy(lines["every move as early as it may"]) == (0.2, 30.0)
    found = lines["the schedule found (all free)"]
    assert list(xy(found)[1]) == [gantry.scheduled.bus.grid] * 2 and found.get_linestyle() == "--"
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == (
        "start of z_pick_up after the end of z_pick_down, s",
        "grid energy per cycle, J",
        "Cartesian gantry, pick and place: grid energy against z_pick_up's offset",
    )
    plt.close(figure)
    figure, ax = draw_offset(gantry, 2, (offsets, energies))
    assert ax.get_xlabel() == "start of z_place_down after the end of x_out and y_out, s"
    plt.close(figure)
    figure, ax = draw_offset(gantry, 0, (offsets, energies))
    assert ax.get_xlabel() == "start of x_out, s"
    plt.close(figure)
    target = tmp_path / "offset.png"
    assert plot_offset(gantry, 7, target, (offsets, energies)) == target
    assert image.imread(str(target)).shape == FIGURE_PIXELS and not plt.get_fignums()
