"""A sweep's output folder (``PointStore``): points written as they finish come back as they were,
a point of another scenario or a damaged file is recomputed (named, never half-read), a fresh
run forgets the old points, the finished sweep's result and table are its records; the resume
digest sees every setting that decides a point, and only those."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from servo_energy.cosim import Trace
from servo_energy.scenario import Scenario, load_scenario
from servo_energy.store import PointStore, scenario_digest
from servo_energy.sweep import PointResult, SweepResult

NUMBERS = [f.name for f in fields(PointResult) if f.name not in ("point", "trace")]


def scenario(name: str = "cartesian_trapezoidal_test_T") -> Scenario:
    return load_scenario(ROOT / "scenarios" / f"{name}.toml")


def results(of: Scenario, seed: int) -> list[PointResult]:
    """A result per point: distinct energies (J) and traces of its own length, as a sweep's."""
    rng = np.random.default_rng(seed)
    out = []
    for point in of.points():
        samples = 50 + point.index
        trace = Trace(
            time=np.arange(samples) * 1e-3,
            signals={
                name: rng.normal(size=samples) for name in ("plant.q", "meter.motor_energy", "z_plant.q")
            },
        )
        numbers = {name: float(rng.uniform(1.0, 200.0)) for name in NUMBERS}
        out.append(PointResult(point=point, trace=trace, **numbers))
    return out


def assert_same(got: PointResult, wanted: PointResult) -> None:
    assert got.point == wanted.point and got.record() == wanted.record()
    assert np.array_equal(got.trace.time, wanted.trace.time)
    assert got.trace.signals.keys() == wanted.trace.signals.keys()
    assert all(np.array_equal(got.trace[k], wanted.trace[k]) for k in wanted.trace.signals)


def test_saved_points_come_back_as_they_were(tmp_path: Path) -> None:
    """Points 0, 3 and the last saved: ``completed`` gives exactly those, numbers and traces
    equal, each record carrying its label and the scenario's digest, named by index and label."""
    sweep = scenario()
    saved = results(sweep, 0)
    chosen = (0, 3, len(saved) - 1)
    store = PointStore(tmp_path / "out", sweep)
    store.open(resume=False)
    for k in chosen:
        store.save(saved[k])
    found = PointStore(tmp_path / "out", sweep).completed()
    assert sorted(found) == list(chosen)
    for k in chosen:
        assert_same(found[k], saved[k])
    record = json.loads((tmp_path / "out" / "points" / "003_T=1.json").read_text())
    assert record["digest"] == scenario_digest(sweep) and record["label"] == "T=1"
    assert sorted(p.name for p in (tmp_path / "out" / "traces").iterdir()) == [
        "000_T=0.7.npz",
        "003_T=1.npz",
        "013_T=2.npz",
    ]


def damage_record(path: Path, edit: str) -> None:
    """Rewrite a point's record: cut it short, or one energy missing, null, a word, not finite."""
    if edit == "cut":
        path.write_text(path.read_text()[:40])
        return
    record = json.loads(path.read_text())
    if edit == "missing":
        del record["energy_grid"]
    else:
        record["energy_cosim"] = {"null": None, "word": "much", "nan": math.nan, "inf": math.inf}[edit]
    path.write_text(json.dumps(record))


@pytest.mark.parametrize(
    ("edit", "error"),
    [
        ("cut", "JSONDecodeError"),
        ("missing", "KeyError"),
        ("null", "TypeError"),
        ("word", "ValueError"),
        ("nan", "ValueError"),
        ("inf", "ValueError"),
        ("trace cut", "BadZipFile"),
        ("trace empty", "EOFError"),
        ("trace garbage", "ValueError"),
    ],
)
def test_a_damaged_point_is_named_and_recomputed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], edit: str, error: str
) -> None:
    """One line on stderr naming the record and the error; the other points still come back."""
    sweep = scenario()
    store = PointStore(tmp_path, sweep)
    store.open(resume=False)
    saved = results(sweep, 1)[:3]
    for result in saved:
        store.save(result)
    name = "001_T=0.8"
    trace = tmp_path / "traces" / f"{name}.npz"
    if edit == "trace cut":
        trace.write_bytes(trace.read_bytes()[:-30])
    elif edit == "trace empty":
        trace.write_bytes(b"")
    elif edit == "trace garbage":
        trace.write_bytes(b"not a zip file at all")
    else:
        damage_record(tmp_path / "points" / f"{name}.json", edit)
    capsys.readouterr()
    found = store.completed()
    assert sorted(found) == [0, 2]
    assert_same(found[0], saved[0])
    assert_same(found[2], saved[2])
    assert capsys.readouterr().err == f"servo-energy: {name}.json: damaged ({error}); recomputing it\n"


def test_a_point_of_another_scenario_or_half_saved_is_left_silently(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Records of another scenario (the dwell changed), with another digest either side of ours
    or none, a record without its traces, traces without their record (killed between the two
    writes): not taken, nothing said, the points after them still taken."""
    sweep = scenario()
    saved = results(sweep, 2)[:7]
    store = PointStore(tmp_path, sweep)
    assert not tmp_path.joinpath("points").exists()
    store.open(resume=False)
    assert (tmp_path / "points").is_dir() and (tmp_path / "traces").is_dir()
    for result in saved:
        store.save(result)
    other = replace(sweep, dwell=0.3)
    assert PointStore(tmp_path, other).completed() == {}
    for index, digest in ((1, "0" * 16), (2, "f" * 16), (3, None)):
        path = next((tmp_path / "points").glob(f"{index:03d}_*.json"))
        record = json.loads(path.read_text())
        record["digest"] = digest
        path.write_text(json.dumps(record if digest else {k: v for k, v in record.items() if k != "digest"}))
    (tmp_path / "traces" / "004_T=1.1.npz").unlink()
    (tmp_path / "points" / "005_T=1.2.json").unlink()
    found = store.completed()
    assert sorted(found) == [0, 6]
    assert capsys.readouterr().err == ""


def test_a_fresh_run_forgets_the_old_points_and_a_resumed_one_keeps_them(tmp_path: Path) -> None:
    """``open(resume=False)`` removes points, traces, result.json and points.csv, and nothing
    else in the folder; ``open(resume=True)`` removes nothing."""
    sweep = scenario()
    saved = results(sweep, 3)
    store = PointStore(tmp_path, sweep)
    store.open(resume=False)
    for result in saved:
        store.save(result)
    store.finish(SweepResult(sweep, saved))
    (tmp_path / "notes.txt").write_text("mine")
    store.open(resume=True)
    assert len(store.completed()) == len(saved)
    assert (tmp_path / "result.json").is_file() and (tmp_path / "points.csv").is_file()
    store.open(resume=False)
    assert store.completed() == {}
    assert not any((tmp_path / "points").iterdir()) and not any((tmp_path / "traces").iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "points", "traces"]


def test_the_finished_sweep_is_its_record_and_its_table(tmp_path: Path) -> None:
    """result.json is ``SweepResult.record()``; points.csv has one row per point, the record's
    columns in its order, every number as written (a law without ramps: t1, t3 empty)."""
    for name in ("trapezoidal", "poly345"):
        sweep = replace(scenario(), profile=name)
        saved = results(sweep, 4)
        store = PointStore(tmp_path / name, sweep)
        store.open(resume=False)
        sweep_result = SweepResult(sweep, saved)
        store.finish(sweep_result)
        record = sweep_result.record()
        assert json.loads((tmp_path / name / "result.json").read_text()) == record
        with (tmp_path / name / "points.csv").open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        assert len(rows) == len(saved) and list(rows[0]) == list(record["points"][0])
        for row, point in zip(rows, record["points"], strict=True):
            assert row == {k: "" if v is None else str(v) for k, v in point.items()}
        assert (rows[0]["t1"] == "") == (name == "poly345")


def test_the_digest_sees_every_setting_that_decides_a_point_and_only_those() -> None:
    """Each of plant, law, distance, sweep, round trips, dwell, T, t1/T, step and drive
    parameters changes it; the name, description, paths, the paper's numbers and the order the
    parameters are listed in do not."""
    sweep, t1 = scenario(), scenario("cartesian_trapezoidal_test_t1")
    digest = scenario_digest(sweep)
    load = sweep.plant.load
    heavier = replace(sweep.plant, load=replace(load, mass_or_inertia=load.mass_or_inertia + 1.0))
    for changed in (
        replace(sweep, plant=heavier),
        replace(sweep, profile="cycloidal"),
        replace(sweep, distance=0.2),
        replace(sweep, vary="t1"),
        replace(sweep, values=sweep.values[:-1]),
        replace(sweep, round_trips=3),
        replace(sweep, dwell=0.3),
        replace(sweep, t1_ratio=0.25),
        replace(sweep, step=2e-3),
        replace(sweep, parameters={"drive.speed_bandwidth": 400.0}),
    ):
        assert scenario_digest(changed) != digest, changed
    assert scenario_digest(replace(t1, duration=t1.duration + 0.1)) != scenario_digest(t1)
    unchanged = replace(
        sweep,
        name="another",
        description="another",
        path=Path("elsewhere.toml"),
        plant_path=Path("elsewhere/plant.toml"),
        paper={"optimum": 1.0},
    )
    assert scenario_digest(unchanged) == digest and len(digest) == 16
    tuned = replace(sweep, parameters={"drive.speed_bandwidth": 400.0, "drive.current_bandwidth": 4000.0})
    reordered = replace(tuned, parameters=dict(reversed(list(tuned.parameters.items()))))
    assert scenario_digest(reordered) == scenario_digest(tuned)  # as two files listing them apart
