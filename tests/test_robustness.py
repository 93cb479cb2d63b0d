"""Never a traceback for a user's mistake, never a silently wrong number, never a hang.

A property test feeds mutated CLI arguments, plant records and scenarios to the
command line: each run ends with exit 0 and finite JSON, or exit 2 and one line on
stderr, within its time box.  Fault tests kill and interrupt a sweep, damage its
point files and point outputs at places that cannot be written.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import PLANTS, ROOT, run_command, scenario_copy
from servo_energy.cli import main

AXIS_TEXT = (PLANTS / "cartesian_axis.toml").read_text()
NUMBERS = st.one_of(
    st.sampled_from(
        ["0", "-1", "nan", "inf", "-inf", "1e300", "1e-300", "1e-320", "x", "", "0.3", "1", "2.5"]
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


def run_main(argv: list[str]) -> tuple[int, str, str]:
    """The CLI in this process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(argv)
        except SystemExit as exit_:  # argparse
            status = int(exit_.code or 0)
    return status, out.getvalue(), err.getvalue()


def assert_clean(status: int, stdout: str, stderr: str) -> None:
    """Exit 0 with finite JSON, or exit 2 with one line and no traceback."""
    assert "Traceback" not in stderr and "Warning" not in stderr, stderr
    if status == 0:
        json.loads(stdout, parse_constant=lambda name: pytest.fail(f"{name} in the output"))
    else:
        assert status == 2, (status, stderr)
        assert stdout == "" and len(stderr.strip().splitlines()) == 1, stderr


@settings(max_examples=200, deadline=10_000, suppress_health_check=[HealthCheck.too_slow])
@given(
    command=st.sampled_from(["energy", "optimize"]),
    profile=st.sampled_from(["trapezoidal", "cycloidal", "poly345", "poly4567", "optimal", "zigzag"]),
    distance=NUMBERS,
    duration=NUMBERS,
    t1=st.one_of(st.none(), NUMBERS),
    vary=st.sampled_from(["T", "t1", "both"]),
)
def test_mutated_arguments_end_cleanly(command, profile, distance, duration, t1, vary) -> None:  # type: ignore[no-untyped-def]
    argv = [
        command,
        str(PLANTS / "cartesian_axis.toml"),
        "--profile",
        profile,
        f"--distance={distance}",
        "--json",
    ]
    if command == "energy":
        argv += [f"--T={duration}"] + ([f"--t1={t1}"] if t1 is not None else [])
    else:
        argv += ["--vary", vary] + (
            [f"--T={duration}"] if vary == "t1" else [f"--t1-ratio={t1 or 0.3}"] if vary == "T" else []
        )
    started = time.monotonic()
    assert_clean(*run_main(argv))
    assert time.monotonic() - started < 10.0


@settings(max_examples=150, deadline=10_000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_plant_records_end_cleanly(tmp_path: Path, data: st.DataObject) -> None:
    values = list(re.finditer(r"= ([-0-9.e]+)", AXIS_TEXT))
    chosen = data.draw(st.sampled_from(values))
    replacement = data.draw(st.one_of(NUMBERS, st.sampled_from(['"belt"', "true", "[1]", "1e999"])))
    text = AXIS_TEXT[: chosen.start(1)] + replacement + AXIS_TEXT[chosen.end(1) :]
    record = tmp_path / "plant.toml"
    record.write_text(text)
    argv = [
        "energy",
        str(record),
        "--profile",
        "trapezoidal",
        "--distance",
        "0.25",
        "--T",
        "1.2",
        "--t1",
        "0.3",
    ]
    assert_clean(*run_main([*argv, "--json"]))


def test_a_non_utf8_record_is_one_line(tmp_path: Path) -> None:
    record = tmp_path / "plant.toml"
    record.write_bytes(AXIS_TEXT.encode("latin-1", errors="replace").replace(b"Udine", b"Ud\xefne"))
    status, stdout, stderr = run_main(
        ["energy", str(record), "--profile", "poly345", "--distance", "1", "--T", "1"]
    )
    assert status == 2 and "is not UTF-8 text" in stderr
    assert_clean(status, stdout, stderr)


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("round_trips = 10", "round_trips = 1000000000000"),
        ("dwell = 0.2", "dwell = 1e300"),
        ("step = 0.001", "step = 1e-300"),
        ("step = 0.001", "step = 5.0"),
        ("start = 0.7", "start = 1e300"),
        ("[cosim]", '[parameters]\n"drive.substep" = 1e-300\n[cosim]'),
        ("[cosim]", '[parameters]\n"dc_bus.capacitance" = 0.0\n[cosim]'),
        ("distance = 0.25", "distance = 1e300"),
    ],
)
def test_mutated_scenarios_end_in_one_line(tmp_path: Path, fmus: Path, old: str, new: str) -> None:
    scenario = scenario_copy(tmp_path, "cartesian_trapezoidal_test_T", (old, new))
    started = time.monotonic()
    done = subprocess.run(run_command(scenario, fmus, "--json"), capture_output=True, text=True, timeout=120)
    assert time.monotonic() - started < 60.0
    assert_clean(done.returncode, done.stdout, done.stderr)
    assert done.returncode == 2


@pytest.mark.parametrize("where", ["file", "folder"])
def test_unwritable_outputs_are_one_line(tmp_path: Path, fmus: Path, where: str) -> None:
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder")
    target = blocker / "out.ssp" if where == "file" else tmp_path
    status, stdout, stderr = run_main(
        ["export-ssp", "cartesian_trapezoidal_test_T", "-o", str(target), "--fmus", str(fmus), "--json"]
    )
    assert status == 2, stderr
    assert_clean(status, stdout, stderr)
    design = [
        "design",
        str(PLANTS / "cartesian_axis.toml"),
        "--distance",
        "0.25",
        "--T",
        "0.5:2:4",
        "--baseline",
        "trapezoidal:1.0",
        "-o",
        str(blocker / "d.csv"),
        "--json",
    ]
    status, stdout, stderr = run_main(design)
    assert status == 2 and str(blocker) in stderr  # the path that cannot be a folder
    assert_clean(status, stdout, stderr)


def sweep(tmp_path: Path, fmus: Path, out: Path, *extra: str) -> subprocess.Popen[str]:
    scenario = scenario_copy(tmp_path, "cartesian_trapezoidal_test_T")
    return subprocess.Popen(
        [*run_command(scenario, fmus, "--out", str(out), "--json"), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for_points(out: Path, count: int, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while len(list((out / "points").glob("*.json"))) < count:
        assert time.monotonic() < deadline, "the sweep wrote no points"
        time.sleep(0.05)


def test_sigkill_mid_sweep_then_resume_gives_the_full_result(tmp_path: Path, fmus: Path) -> None:
    reference = tmp_path / "reference"
    full = sweep(tmp_path, fmus, reference)
    full.communicate(timeout=300)
    assert full.returncode == 0
    out = tmp_path / "killed"
    killed = sweep(tmp_path, fmus, out)
    wait_for_points(out, 3)
    killed.send_signal(signal.SIGKILL)
    killed.wait(timeout=30)
    # damage two of the finished points: an empty record, a truncated trace
    records = sorted((out / "points").glob("*.json"))
    records[0].write_text("")
    trace = sorted((out / "traces").glob("*.npz"))[1]
    trace.write_bytes(trace.read_bytes()[:100])
    resumed = sweep(tmp_path, fmus, out, "--resume")
    stdout, stderr = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, stderr
    assert "damaged" in stderr and "recomputing" in stderr and "Traceback" not in stderr
    ours = json.loads(stdout)["points"]
    theirs = json.loads((reference / "result.json").read_text())["points"]
    assert ours == theirs  # the same numbers, point by point
    assert all(math.isfinite(p["energy_cosim"]) for p in ours)


def test_sigint_mid_sweep_exits_130_with_one_line(tmp_path: Path, fmus: Path) -> None:
    out = tmp_path / "interrupted"
    running = sweep(tmp_path, fmus, out)
    wait_for_points(out, 1)
    running.send_signal(signal.SIGINT)
    stdout, stderr = running.communicate(timeout=60)
    assert running.returncode == 130, stderr[-3000:]
    assert stderr.strip().splitlines()[-1].startswith("servo-energy: interrupted")
    assert "Traceback" not in stderr and stdout == ""
    assert not (out / "result.json").exists()  # no half-written result: the finished points stay
    assert list((out / "points").glob("*.json"))


def test_an_unreachable_scheduler_is_one_line_within_seconds(tmp_path: Path, fmus: Path) -> None:
    """A refused port, and one that accepts and says nothing (distributed would wait on its
    handshake for ever): one line, exit 2, within CONNECT_TIMEOUT (10 s) and the start-up."""
    scenario = scenario_copy(tmp_path, "cartesian_trapezoidal_test_T")
    with socket.create_server(("127.0.0.1", 0)) as silent:
        for address, reason in (
            ("tcp://127.0.0.1:9", "no Dask scheduler answered (Timed out trying to connect"),
            (f"tcp://127.0.0.1:{silent.getsockname()[1]}", "no Dask scheduler answered within 10.0 s\n"),
        ):
            started = time.monotonic()
            done = subprocess.run(
                run_command(scenario, fmus, "--scheduler", address, "--json"),
                capture_output=True,
                text=True,
                timeout=120,
            )
            assert time.monotonic() - started < 30.0
            assert done.returncode == 2 and f"--scheduler = '{address}': {reason}" in done.stderr
            assert_clean(done.returncode, done.stdout, done.stderr)


def test_no_arguments_print_the_usage() -> None:
    done = subprocess.run([sys.executable, "-m", "servo_energy"], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2 and "usage: servo-energy" in done.stderr and "reproduce" in done.stderr


def test_spawn_without_a_display_fails_at_once_with_a_hint(tmp_path: Path, fmus: Path) -> None:
    scenario = scenario_copy(tmp_path, "cartesian_trapezoidal_test_T")
    environment = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    started = time.monotonic()
    done = subprocess.run(
        run_command(scenario, fmus, "--rerun", "spawn"),
        capture_output=True,
        text=True,
        timeout=120,
        env=environment,
    )
    assert time.monotonic() - started < 30.0
    assert done.returncode == 2 and "use --rerun save PATH.rrd or --rerun serve" in done.stderr
    assert_clean(done.returncode, done.stdout, done.stderr)


@settings(max_examples=40, deadline=30_000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_scenarios_end_cleanly(tmp_path: Path, fmus: Path, data: st.DataObject) -> None:
    """Any numeric value of a scenario mutated: export-ssp (load, check, write) ends cleanly."""
    text = (ROOT / "scenarios" / "cartesian_trapezoidal_test_T.toml").read_text()
    values = list(re.finditer(r"= ([-0-9.e]+)", text))
    chosen = data.draw(st.sampled_from(values))
    replacement = data.draw(st.one_of(NUMBERS, st.sampled_from(['"x"', "true", "[1]", "1e999"])))
    mutated = text[: chosen.start(1)] + replacement + text[chosen.end(1) :]
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(mutated.replace("../plants/", f"{PLANTS}/"))
    target = tmp_path / "out.ssp"
    assert_clean(*run_main(["export-ssp", str(scenario), "-o", str(target), "--fmus", str(fmus), "--json"]))
