"""Writing an output file atomically, readable as the umask says.

Every file servo-energy writes (results, tables, SSP packages) is written to a scratch
file beside its target and renamed over it, so a reader never sees half a file and an
interrupted run leaves the old one.  ``tempfile.mkstemp`` creates mode 0600; the file
gets ``0666 & ~umask`` (0644 by default), as ``open()`` would have given it.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

__all__ = ["write_atomically", "write_zip"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomically(target: Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(scratch)`` for a scratch file beside ``target``, then rename it to ``target``."""
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, scratch = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    os.close(handle)
    try:
        write(Path(scratch))
        os.chmod(scratch, 0o666 & ~_umask())
        os.replace(scratch, target)
    except BaseException:
        Path(scratch).unlink(missing_ok=True)
        raise
    return target


def write_zip(target: Path, entries: Mapping[str, bytes]) -> Path:
    """A zip archive (an FMU) of ``entries`` (name -> bytes), sorted by name, written atomically."""

    def write(scratch: Path) -> None:
        with zipfile.ZipFile(scratch, "w", zipfile.ZIP_DEFLATED) as archive:
            for name, data in sorted(entries.items()):
                archive.writestr(name, data)

    return write_atomically(target, write)
