"""The console script as a user runs it: JSON contract, tables, exit status 2 on mistakes."""

from __future__ import annotations

import json
import os
import pty
import select
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from conftest import PLANTS, ROOT, cli, run_command, scenario_copy
from ports import free_port_pair
from servo_energy.cli import _scenario_after_rerun

AXIS = str(PLANTS / "cartesian_axis.toml")
KEYS = {
    "profile",
    "T",
    "t1",
    "t3",
    "distance",
    "energy_one_way",
    "energy_round_trip",
    "peak_torque",
    "peak_speed",
    "feasible",
}


def json_of(*args: str) -> dict:  # type: ignore[type-arg]
    done = cli(*args, "--json")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)  # type: ignore[no-any-return]


def test_energy_json() -> None:
    out = json_of(
        "energy",
        AXIS,
        "--profile",
        "trapezoidal",
        "--distance",
        "0.25",
        "--T",
        "1.0",
        "--t1",
        "0.3",
        "--t3",
        "0.4",
    )
    assert out.keys() >= KEYS
    assert (out["T"], out["t1"], out["t3"]) == (1.0, 0.3, 0.4)
    assert out["energy_round_trip"] == pytest.approx(2 * out["energy_one_way"])
    assert out["feasible"] is True


def test_optimize_modes_json() -> None:
    test_t = json_of(
        "optimize",
        AXIS,
        "--profile",
        "cycloidal",
        "--distance",
        "0.25",
        "--vary",
        "T",
        "--t1-ratio",
        "0.333333333333",
    )
    assert test_t.keys() >= KEYS
    assert round(test_t["T"], 2) == 1.45 and round(test_t["energy_round_trip"], 1) == 140.1
    test_t1 = json_of(
        "optimize", AXIS, "--profile", "trapezoidal", "--distance", "0.25", "--vary", "t1", "--T", "1.0"
    )
    assert round(test_t1["t1"], 3) == 0.333
    both = json_of(
        "optimize", AXIS, "--profile", "trapezoidal", "--distance", "0.25", "--vary", "both", "--asymmetric"
    )
    assert both["mode"] == "asymmetric" and both["t1"] == pytest.approx(both["t3"], rel=1e-3)
    bound = json_of("optimize", AXIS, "--profile", "optimal", "--distance", "0.25", "--vary", "T")
    assert bound["t1"] is None and bound["energy_round_trip"] < test_t["energy_round_trip"]


def test_reproduce_prints_both_tables() -> None:
    done = cli("reproduce")
    assert done.returncode == 0, done.stderr
    assert "137.87" in done.stdout and "servo_bench_planetary" in done.stdout
    out = json_of("reproduce")
    assert len(out["entries"]) == 8


def test_human_table() -> None:
    done = cli("energy", AXIS, "--profile", "poly345", "--distance", "0.25", "--T", "1.5")
    assert done.returncode == 0
    assert "energy_round_trip" in done.stdout and " J" in done.stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (
            ["energy", AXIS, "--profile", "trapezoidal", "--distance", "0.25", "--T", "-1", "--t1", "0.3"],
            "argument --T: '-1': must be a finite number > 0",
        ),
        (
            ["energy", AXIS, "--profile", "trapezoidal", "--distance", "0.25", "--T", "1", "--t1", "0.6"],
            "t1 + t3",
        ),
        (
            ["energy", AXIS, "--profile", "trapezoidal", "--distance", "0", "--T", "1", "--t1", "0.3"],
            "argument --distance: '0'",
        ),
        (["energy", AXIS, "--profile", "zigzag", "--distance", "1", "--T", "1"], "zigzag"),
        # the viewer's proxy listens on the web port + 1: 65535 has no next port
        (
            ["run", "cartesian_trapezoidal_test_T", "--rerun", "serve", "65535"],
            "--rerun serve = '65535': the web port must be an integer in 1024..65534 (its proxy takes",
        ),
        (["run", "cartesian_trapezoidal_test_T", "--rerun", "serve", "1023"], "serve = '1023': the web port"),
        (["energy", "plants/none.toml", "--profile", "poly345", "--distance", "1", "--T", "1"], "none.toml"),
        (
            ["energy", AXIS, "--profile", "poly345", "--distance", "1", "--T", "1", "--t1", "0.2"],
            "no ramp time",
        ),
        (["optimize", AXIS, "--profile", "optimal", "--distance", "1", "--vary", "t1", "--T", "1"], "vary T"),
        (
            ["optimize", AXIS, "--profile", "trapezoidal", "--distance", "1", "--vary", "T"],
            "--t1-ratio = None",
        ),
        (["optimize", AXIS, "--profile", "trapezoidal", "--distance", "1", "--vary", "t1"], "--T = None"),
        (["energy", AXIS, "--profile", "trapezoidal", "--distance", "x", "--T", "1"], "'x' is not a number"),
        (
            ["energy", AXIS, "--profile", "trapezoidal", "--distance", "nan", "--T", "1"],
            "'nan': must be a finite",
        ),
        (
            ["energy", AXIS, "--profile", "trapezoidal", "--distance", "1e300", "--T", "1.2", "--t1", "0.3"],
            "--distance = 1e+300",
        ),
        (
            [
                "energy",
                AXIS,
                "--profile",
                "trapezoidal",
                "--distance",
                "0.25",
                "--T",
                "1e-300",
                "--t1",
                "1e-301",
            ],
            "--T = 1e-300",
        ),
    ],
)
def test_mistakes_exit_2_with_one_line(args: list[str], needle: str) -> None:
    done = cli(*args)
    assert done.returncode == 2
    assert done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]
    assert "Traceback" not in done.stderr


def test_examples_copies_every_shipped_file_once_and_never_overwrites(tmp_path: Path) -> None:
    listing = json_of("examples")
    copied = json_of("examples", "--copy", str(tmp_path))
    assert copied == {**listing, "copied_to": str(tmp_path)}
    for folder in ("plants", "scenarios"):
        assert sorted(p.name for p in (tmp_path / folder).iterdir()) == listing[folder]
        for name in listing[folder]:
            assert (tmp_path / folder / name).read_bytes() == (ROOT / folder / name).read_bytes()
    edited = tmp_path / "scenarios" / listing["scenarios"][0]
    edited.write_text("# my edit\n")
    for copy in (tmp_path / folder / name for folder in ("plants", "scenarios") for name in listing[folder]):
        if copy != edited:
            copy.unlink()
    again = cli("examples", "--copy", str(tmp_path))
    assert again.returncode == 2 and f"would overwrite {edited}" in again.stderr
    assert edited.read_text() == "# my edit\n"
    assert [p for p in tmp_path.rglob("*") if p.is_file()] == [edited]  # nothing else copied


def test_a_command_names_the_fmus_it_rebuilt(fmus: Path, tmp_path: Path) -> None:
    """A missing or damaged FMU is rebuilt and named on stderr (not with ``--json``); current
    FMUs are used as they are, silently."""
    folder = tmp_path / "fmus"
    shutil.copytree(fmus, folder)
    export = ("export-ssp", "bench_direct_test_T", "-o", str(tmp_path / "system.ssp"), "--fmus", str(folder))
    (folder / "DcBus.fmu").unlink()
    missing = cli(*export)
    assert missing.returncode == 0, missing.stderr
    assert missing.stderr == f"servo-energy: built DcBus.fmu into {folder} (missing or stale)\n"
    current = cli(*export)
    assert (current.returncode, current.stderr) == (0, "")
    (folder / "belt" / "ServoPlant.fmu").write_bytes(b"not a zip")
    quiet = cli(*export, "--json")
    assert (quiet.returncode, quiet.stderr) == (0, "")
    assert zipfile.is_zipfile(folder / "belt" / "ServoPlant.fmu")


@pytest.mark.parametrize(
    ("words", "taken"),
    [
        (["spawn"], None),
        (["spawn", "sweep"], "sweep"),
        (["save", "x.rrd"], None),
        (["save", "x.rrd", "sweep"], "sweep"),
        (["serve"], None),
        (["serve", "9090"], None),
        (["serve", "sweep"], "sweep"),
        (["serve", "9090", "sweep"], "sweep"),
    ],
)
def test_the_scenario_rerun_took_as_its_last_word(words: list[str], taken: str | None) -> None:
    assert _scenario_after_rerun(words) == taken


def test_run_takes_its_scenario_after_rerun_and_refuses_none(fmus: Path, tmp_path: Path) -> None:
    """``run --rerun save X.rrd SCENARIO`` (``--rerun`` takes every word after it) runs the
    scenario; ``run`` with no scenario, or only ``--rerun``'s own words, is refused by name, and
    a mistyped web port with no scenario after it as either."""
    small = scenario_copy(tmp_path, "bench_planetary_test_t1", ("stop = 1.5", "stop = 0.6"))
    rrd = tmp_path / "sweep.rrd"
    done = cli(
        "run", "--round-trips", "1", "--fmus", str(fmus), "--rerun", "save", str(rrd), str(small), "--json"
    )
    assert done.returncode == 0, done.stderr
    assert len(json.loads(done.stdout)["points"]) == 3 and rrd.stat().st_size > 0
    mistyped = cli("run", "--fmus", str(fmus), "--rerun", "serve", "9o90")  # no scenario: a port?
    assert mistyped.returncode == 2
    assert mistyped.stderr == (
        "servo-energy: error: --rerun serve = '9o90': neither a web port (an integer in 1024..65534) nor a "
        "scenario file or the name of a shipped one\n"
    )
    unknown = cli("run", "--fmus", str(fmus), "--rerun", "film", str(small))
    assert unknown.returncode == 2
    assert unknown.stderr == "servo-energy: error: --rerun = 'film': must be spawn, save PATH.rrd or serve\n"
    for words in ([], ["--rerun", "save", str(tmp_path / "none.rrd")]):
        refused = cli("run", "--fmus", str(fmus), *words)
        assert refused.returncode == 2
        assert refused.stderr == (
            "servo-energy: error: scenario = None: required: a scenario file or the name of a shipped one\n"
        )
        assert not (tmp_path / "none.rrd").exists()


def test_design_requires_its_baseline() -> None:
    done = cli("design", AXIS, "--distance", "0.25", "--vary", "load.mass=20:200:10", "--T", "0.3:3:20")
    assert done.returncode == 2 and "the following arguments are required: --baseline" in done.stderr


def on_a_terminal(command: list[str]) -> bytes:
    """What ``command`` writes to standard error when that is a terminal (a pty); it must succeed."""
    leader, follower = pty.openpty()
    with subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=follower) as process:
        os.close(follower)
        drawn = b""
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:  # the terminal closed: the process has ended
                break
            if not chunk:
                break
            drawn += chunk
        assert process.wait(timeout=600) == 0, drawn
    os.close(leader)
    return drawn


FULL_BAR = b"[####################] 3/3 points"


@pytest.mark.parametrize("json_output", [False, True])
def test_a_sweep_draws_its_progress_on_a_terminal_unless_json(
    fmus: Path, tmp_path: Path, json_output: bool
) -> None:
    """Standard error a terminal: the bar ends full, ``3/3 points``; with ``--json`` nothing is
    drawn (the JSON goes to standard output, which a program reads)."""
    small = scenario_copy(tmp_path, "bench_planetary_test_t1", ("stop = 1.5", "stop = 0.6"))
    drawn = on_a_terminal(run_command(small, fmus, *(["--json"] if json_output else [])))
    assert (FULL_BAR in drawn) is not json_output, drawn


def test_a_resumed_sweep_counts_its_kept_points_on_the_bar(fmus: Path, tmp_path: Path) -> None:
    """Every point finished before: the resumed run keeps all 3 and its bar is full at once."""
    small = scenario_copy(tmp_path, "bench_planetary_test_t1", ("stop = 1.5", "stop = 0.6"))
    out = str(tmp_path / "out")
    first = subprocess.run(run_command(small, fmus, "--out", out, "--json"), capture_output=True, timeout=600)
    assert first.returncode == 0, first.stderr
    drawn = on_a_terminal(run_command(small, fmus, "--out", out, "--resume"))
    assert f"kept 3 finished points from {out}".encode() in drawn and FULL_BAR in drawn, drawn


def test_a_dwell_may_be_zero_but_not_negative() -> None:
    move = ("energy", AXIS, "--profile", "trapezoidal", "--distance", "0.25", "--T", "1.0", "--t1", "0.3")
    assert json_of(*move, "--dwell", "0") == json_of(*move)  # the default: no dwell
    assert json_of(*move, "--dwell", "0.5")["dwell"] == 0.5
    refused = cli(*move, "--dwell", "-0.1")
    assert refused.returncode == 2 and "--dwell: '-0.1': must be a finite number >= 0" in refused.stderr


def test_round_trips_go_up_to_10000() -> None:
    """The bound ``docs/scenarios.md`` gives: 10 000 passes (the missing scenario is what is
    refused), 10 001 is refused naming the bound."""
    most = cli("run", "missing.toml", "--round-trips", "10000")
    assert most.returncode == 2 and "cannot be read" in most.stderr and "--round-trips" not in most.stderr
    more = cli("run", "missing.toml", "--round-trips", "10001")
    assert (
        more.returncode == 2
        and "argument --round-trips: '10001': must be a whole number from 1 to 10000" in more.stderr
    )


@pytest.mark.parametrize("words", [["examples"], ["examples", "--json"]])
def test_a_reader_that_stops_early_ends_the_command_quietly(words: list[str]) -> None:
    """``servo-energy examples | head``, the reader gone before anything is written: exit status
    0 and nothing on standard error (no traceback, no "Exception ignored")."""
    command = [sys.executable, "-m", "servo_energy", *words]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT) as process:
        assert process.stdout is not None and process.stderr is not None
        process.stdout.close()
        error = process.stderr.read()
        assert (process.wait(timeout=120), error) == (0, b"")


def read_until(fd: int, needle: bytes, seconds: float) -> bytes:
    """What arrives on the file descriptor ``fd`` until ``needle`` has (or ``seconds`` pass)."""
    seen, deadline = b"", time.monotonic() + seconds
    while needle not in seen and time.monotonic() < deadline:
        if select.select([fd], [], [], 0.5)[0]:
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            seen += chunk
    return seen


@pytest.mark.parametrize("json_output", [False, True])
@pytest.mark.parametrize("machine", [False, True])
def test_a_served_run_says_it_is_still_serving_unless_json(
    fmus: Path, tmp_path: Path, machine: bool, json_output: bool
) -> None:
    """``run --rerun serve`` of a sweep or a machine cycle: once the run is done the viewer goes on
    serving, which standard error says, except under ``--json`` (the record on standard output,
    then silence); Ctrl-C, however soon after, stops it with exit status 0."""
    if machine:
        command = [sys.executable, "-m", "servo_energy", "run", "gantry_pick_place", "--fmus", str(fmus)]
    else:
        small = scenario_copy(tmp_path, "bench_planetary_test_t1", ("stop = 1.5", "stop = 0.6"))
        command = run_command(small, fmus)
    command += ["--rerun", "serve", str(free_port_pair()), *(["--json"] if json_output else [])]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as server:
        assert server.stdout is not None and server.stderr is not None
        if json_output:  # the record is printed after the run, then the viewer is served
            printed = read_until(server.stdout.fileno(), b"\n}\n", 300)
            assert json.loads(printed)["runs" if machine else "points"]
            said = read_until(server.stderr.fileno(), b"still serving", 2.0)
        else:
            said = read_until(server.stderr.fileno(), b"still serving", 300)
        server.send_signal(signal.SIGINT)
        assert server.wait(timeout=120) == 0
    assert (b"still serving the Rerun web viewer" in said) is not json_output, said
