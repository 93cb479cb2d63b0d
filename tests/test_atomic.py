"""Atomic output (``write_atomically``, ``write_zip``): the file whole or the old one, its mode as
the umask says, no scratch file left behind, its folders made."""

from __future__ import annotations

import os
import stat
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from servo_energy.atomic import write_atomically, write_zip


@pytest.fixture
def umask() -> Iterator[None]:
    """Restore the process's umask after a test that sets its own."""
    saved = os.umask(0o022)
    os.umask(saved)
    yield
    os.umask(saved)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002, 0o000])
def test_the_file_is_written_whole_with_the_mode_the_umask_gives(
    tmp_path: Path, umask: None, mask: int
) -> None:
    """``0666 & ~umask``, as ``open()`` would give (mkstemp's scratch is 0600); the folders made;
    the target returned; nothing else in the folder."""
    os.umask(mask)
    target = tmp_path / "a" / "b" / "result.json"
    assert write_atomically(target, lambda path: path.write_text("{}\n")) == target
    assert target.read_text() == "{}\n"
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask
    assert [p.name for p in target.parent.iterdir()] == ["result.json"]


@pytest.mark.parametrize("error", [OSError("disk full"), KeyboardInterrupt()])
def test_a_write_that_fails_leaves_the_old_file_and_no_scratch(tmp_path: Path, error: BaseException) -> None:
    """An error or an interrupt half-way: the old content stays, the scratch file is removed, the
    error goes on."""
    target = tmp_path / "points.csv"
    target.write_text("old\n")

    def half(path: Path) -> None:
        path.write_text("ne")
        raise error

    with pytest.raises(type(error)):
        write_atomically(target, half)
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["points.csv"]


def test_the_zip_holds_every_entry_sorted_and_compressed(tmp_path: Path, umask: None) -> None:
    """An FMU's archive: the entries by name, deflated, byte for byte; replacing the old one."""
    os.umask(0o027)
    target = tmp_path / "Model.fmu"
    target.write_bytes(b"an older build")
    entries = {"resources/data.txt": b"x" * 4000, "modelDescription.xml": b"<fmiModelDescription/>", "a": b""}
    assert write_zip(target, entries) == target
    with zipfile.ZipFile(target) as archive:
        infos = archive.infolist()
        assert [i.filename for i in infos] == sorted(entries)
        assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in infos)
        assert {i.filename: archive.read(i) for i in infos} == entries
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["Model.fmu"]
