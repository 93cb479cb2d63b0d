"""A terminal progress bar for sweeps: points done, elapsed, ETA; silent when not a terminal."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """``[#####.....] 5/14 points  12 s elapsed, ETA 22 s`` on one rewritten line of ``stream``.

    Parameters
    ----------
    total : int          points in the sweep
    enabled : bool       draw at all (the CLI passes: a terminal, and not ``--json``)
    stream : TextIO      where to draw (standard error)
    """

    def __init__(self, total: int, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.total, self.done = total, 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.start = time.monotonic()

    def advance(self, label: str = "") -> None:
        """One more point finished."""
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        filled = round(20 * self.done / self.total)
        bar = "#" * filled + "." * (20 - filled)
        line = f"\r[{bar}] {self.done}/{self.total} points  {elapsed:.0f} s elapsed, ETA {eta:.0f} s  {label}"
        self.stream.write(line.ljust(90))
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()
