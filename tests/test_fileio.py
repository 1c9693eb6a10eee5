"""Output paths: atomic replacement of regular files only; devices, FIFOs and links honoured.

Regression tests for a hostile run in which ``-o /dev/null`` (as root) replaced
the system's ``/dev/null`` with a regular file, a symlinked output was replaced
by a file, ``-o DIR`` gave a traceback and SIGKILL left ``.hrli-*`` temporaries.
The device tests use a private character device made with ``mknod`` (a copy
of ``/dev/null``), never the system's own.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from conftest import GRID_FILES

from hrli.cli import main
from hrli.errors import HrliError
from hrli.fileio import OutputFile, read_regular, write_bytes_atomic, write_text_atomic


def _temporaries(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith(".hrli-"))


def _private_null(tmp_path: Path) -> Path:
    dev = tmp_path / "null"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except (PermissionError, AttributeError) as exc:
        pytest.skip(f"cannot make a character device here ({exc}); needs CAP_MKNOD")
    return dev


def test_new_file_gets_umask_permissions(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    old = os.umask(0o027)
    try:
        write_text_atomic(target, "{}\n")
    finally:
        os.umask(old)
    assert target.read_text() == "{}\n"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert _temporaries(tmp_path) == []


def test_replacing_keeps_the_mode_and_is_a_new_inode(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("old")
    target.chmod(0o600)
    inode = target.stat().st_ino
    write_text_atomic(target, "new")
    assert target.read_text() == "new"
    assert stat.S_IMODE(target.stat().st_mode) == 0o600
    # Replaced by rename (readers holding the old file keep reading the old bytes).
    assert target.stat().st_ino != inode


def test_symlink_is_followed_and_kept(tmp_path: Path) -> None:
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    write_text_atomic(link, "new")
    assert link.is_symlink(), "the link must stay a link"
    assert os.readlink(link) == str(real)
    assert real.read_text() == "new"


def test_symlink_chain_and_dangling_link(tmp_path: Path) -> None:
    sub = tmp_path / "sub"
    sub.mkdir()
    final = sub / "final.json"
    a, b = tmp_path / "a", tmp_path / "b"
    b.symlink_to(final)  # dangling: final does not exist yet
    a.symlink_to(b)
    write_text_atomic(a, "x")
    assert a.is_symlink() and b.is_symlink()
    assert final.read_text() == "x"
    assert _temporaries(sub) == [] and _temporaries(tmp_path) == []


def test_character_device_is_written_through(tmp_path: Path) -> None:
    dev = _private_null(tmp_path)
    write_text_atomic(dev, "discarded")
    st = dev.stat()
    assert stat.S_ISCHR(st.st_mode), "the device must not be replaced by a regular file"
    assert st.st_rdev == os.makedev(1, 3)
    assert _temporaries(tmp_path) == []


def test_symlink_to_a_device(tmp_path: Path) -> None:
    dev = _private_null(tmp_path)
    link = tmp_path / "out"
    link.symlink_to(dev)
    write_bytes_atomic(link, b"discarded")
    assert link.is_symlink() and stat.S_ISCHR(dev.stat().st_mode)


def test_fifo_is_written_through(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []

    def reader() -> None:
        with open(fifo, "rb") as handle:
            got.append(handle.read())

    thread = threading.Thread(target=reader)
    thread.start()
    write_text_atomic(fifo, "through the pipe\n")
    thread.join(timeout=10)
    assert got == [b"through the pipe\n"]
    assert stat.S_ISFIFO(fifo.stat().st_mode)


def test_directory_is_refused_before_writing(tmp_path: Path) -> None:
    with pytest.raises(HrliError, match="is a directory"):
        OutputFile(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_dash_is_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    write_text_atomic("-", "to stdout\n")
    assert capsys.readouterr().out == "to stdout\n"


def test_an_exception_leaves_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with OutputFile(target) as out:
            out.write("half of the new")
            raise RuntimeError("midway")
    assert target.read_text() == "old"
    assert _temporaries(tmp_path) == []


def test_sigkill_midway_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("old")
    code = (
        "import os, signal, sys\n"
        "from hrli.fileio import OutputFile\n"
        "out = OutputFile(sys.argv[1])\n"
        "out.write('x' * 5_000_000)\n"
        "out.handle.flush()\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(target)], check=False)
    assert proc.returncode == -signal.SIGKILL
    assert target.read_text() == "old"
    assert _temporaries(tmp_path) == [], "an unnamed temporary file leaves nothing behind"


def test_read_regular_refuses_devices_fifos_and_large_files(tmp_path: Path) -> None:
    with pytest.raises(HrliError, match="not a regular file"):
        read_regular("/dev/zero")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(HrliError, match="not a regular file"):
        read_regular(fifo)
    big = tmp_path / "big"
    big.write_bytes(b"0" * 1000)
    with pytest.raises(HrliError, match="more than the limit"):
        read_regular(big, limit=999)
    assert read_regular(big, limit=1000) == b"0" * 1000
    with pytest.raises(HrliError, match="cannot read"):
        read_regular(tmp_path / "missing")


# ---------------------------------------------------------------- through the CLI
def test_compile_onto_a_device_a_link_and_a_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dev = _private_null(tmp_path)
    assert main(["compile", *GRID_FILES, "-o", str(dev), "-q"]) == 0
    assert stat.S_ISCHR(dev.stat().st_mode)

    real = tmp_path / "real.json"
    link = tmp_path / "link.json"
    link.symlink_to(real)
    assert main(["compile", *GRID_FILES, "-o", str(link), "-q", "--no-timings"]) == 0
    assert link.is_symlink() and real.read_text().startswith("{")

    capsys.readouterr()
    assert main(["compile", *GRID_FILES, "-o", str(tmp_path), "-q"]) == 2
    err = capsys.readouterr().err
    assert "is a directory" in err and "Traceback" not in err
    assert _temporaries(tmp_path) == []


def test_solve_output_onto_a_fifo(tmp_path: Path) -> None:
    game = tmp_path / "g.pg"
    game.write_text("parity 1;\n0 2 0 1;\n1 1 1 0;\n")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    thread = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    thread.start()
    assert main(["solve", str(game), "-o", str(fifo)]) in (0, 1)
    thread.join(timeout=10)
    assert got and got[0].startswith(b"{") and stat.S_ISFIFO(fifo.stat().st_mode)
