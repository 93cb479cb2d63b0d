"""Ctrl-C and SIGTERM, raised where they cannot hurt: never inside an FMU's call.

Raised inside a pythonfmu FMU's Python code, KeyboardInterrupt becomes fmi2Fatal.  So the
CLI installs :func:`handler`; while a co-simulation steps its FMUs (:func:`deferred`) a
signal is only noted, and the master raises it between steps (:func:`raise_pending`).
Elsewhere it is raised at once.  Numpy- and fmpy-free: the CLI installs it for every command.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

__all__ = ["deferred", "handler", "raise_pending"]


class _State:
    deferring = False  # inside a co-simulation
    pending = False  # a signal came while deferring


def handler(signum: int, frame: object) -> None:
    """The SIGINT/SIGTERM handler: KeyboardInterrupt now, or at the next :func:`raise_pending`."""
    if _State.deferring:
        _State.pending = True
    else:
        raise KeyboardInterrupt


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Within the block, a signal waits for :func:`raise_pending` (the master's next step)."""
    _State.deferring = True
    try:
        yield
    finally:
        _State.deferring = False


def raise_pending() -> None:
    """Raise KeyboardInterrupt if a signal came while deferred."""
    if _State.pending:
        _State.pending = False
        raise KeyboardInterrupt
