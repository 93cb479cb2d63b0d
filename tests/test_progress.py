"""The sweep's progress bar: one rewritten line per point, its counts and times exact, silent when off."""

from __future__ import annotations

import io
import time
from pathlib import Path

import pytest

from servo_energy.progress import Progress


class Clock:
    """A monotonic clock that reads what the test set: seconds since an arbitrary origin."""

    def __init__(self, now: float) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


def test_each_point_rewrites_one_line_with_its_counts_elapsed_time_and_eta(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    clock = Clock(4.0)  # a small origin: elapsed = now - start, not now % start
    monkeypatch.setattr(time, "monotonic", clock)
    stream = io.StringIO()
    bar = Progress(4, stream=stream)
    clock.now = 7.0  # 3 s for the first point: 3 left, 9 s to go
    bar.advance("T = 1.2 s")
    assert stream.getvalue() == "\r[#####...............] 1/4 points  3 s elapsed, ETA 9 s  T = 1.2 s".ljust(
        90
    )
    clock.now = 9.0  # 5 s for two: 2.5 s each, 5 s to go
    bar.advance()
    assert stream.getvalue()[90:] == "\r[##########..........] 2/4 points  5 s elapsed, ETA 5 s  ".ljust(90)
    clock.now = 14.0  # 10 s for three: 1 left, 3.3 s to go
    bar.advance()
    assert stream.getvalue()[
        2 * 90 :
    ] == "\r[###############.....] 3/4 points  10 s elapsed, ETA 3 s  ".ljust(90)
    clock.now = 16.0
    bar.advance("last")
    last = "\r[####################] 4/4 points  12 s elapsed, ETA 0 s  last".ljust(90) + "\n"
    assert stream.getvalue()[3 * 90 :] == last
    assert bar.done == bar.total == 4


def test_a_long_sweep_ends_its_line_once_after_its_last_point() -> None:
    stream = io.StringIO()
    bar = Progress(300, stream=stream)  # counts past the integers CPython caches
    for _ in range(299):
        bar.advance()
    assert "\n" not in stream.getvalue()
    bar.advance()
    assert stream.getvalue().count("\n") == 1 and stream.getvalue().endswith("\n")


def test_the_bar_rounds_to_the_nearest_of_twenty_cells() -> None:
    stream = io.StringIO()
    bar = Progress(8, stream=stream)
    bar.advance()  # 20/8 = 2.5 cells: rounds to 2 (half to even)
    bar.advance()  # 5 cells
    bar.advance()  # 7.5 cells: rounds to 8
    lines = stream.getvalue().split("\r")[1:]
    assert [line[1:21] for line in lines] == ["##" + "." * 18, "#" * 5 + "." * 15, "#" * 8 + "." * 12]


def test_a_long_label_is_written_whole() -> None:
    stream = io.StringIO()
    label = "x" * 120
    Progress(2, stream=stream).advance(label)
    assert stream.getvalue().endswith(label)


def test_off_it_counts_and_writes_nothing() -> None:
    stream = io.StringIO()
    bar = Progress(2, enabled=False, stream=stream)
    bar.advance()
    bar.advance()
    assert (bar.done, stream.getvalue()) == (2, "")


def test_by_default_it_draws_on_standard_error(capsys: pytest.CaptureFixture[str]) -> None:
    Progress(1).advance("done")
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith("\r[####################] 1/1 points") and err.rstrip().endswith("done")


def test_each_line_is_flushed_so_a_buffered_terminal_shows_it_at_once(tmp_path: Path) -> None:
    path = tmp_path / "stderr"
    with path.open("w", buffering=1 << 16) as stream:
        Progress(3, stream=stream).advance("first")
        assert path.read_text().rstrip().endswith("first")
