"""Output files that appear whole or not at all, and input files read with a bound.

A neutral module (like :mod:`hrli.errors`): the compiler's export, the CLI
and the runtime's logs and figures all write through :class:`OutputFile`,
and every reader of a user-named file goes through :func:`read_regular`.

What an output path may name, and what happens (docs/cli.md, "Output paths"):

* ``-``: standard output (no atomicity: the bytes stream out as written).
* a regular file, or a path that does not exist yet: the content goes to an
  unnamed temporary file in the target's directory (Linux ``O_TMPFILE``; a
  named ``.hrli-*`` file elsewhere) that is linked and renamed over the
  target only once it is complete, so a reader sees the old file or the whole
  new one and a killed process leaves nothing behind.  A file being replaced
  keeps its permission bits.
* a symbolic link: it is followed and its final target is replaced; the link
  itself stays.
* a character device or a FIFO (``/dev/null``, ``/dev/stdout``, a named
  pipe): written straight through — renaming over it would replace the
  device with a regular file.
* a directory, a block device or a socket: refused with a :class:`HrliError`
  (exit code 2) before anything is written.
"""

from __future__ import annotations

import io
import os
import secrets
import stat
import sys
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from hrli.errors import HrliError

#: Default bound for :func:`read_regular`: far above any file hrli writes for
#: interactive use, low enough that a mistaken path cannot exhaust memory.
DEFAULT_READ_LIMIT = 4 << 30


def _umask() -> int:
    """The process umask, read without changing it where the kernel tells it (Linux ≥ 4.7).

    ``os.umask`` can only be read by setting it, which races with threads
    creating files (the play server writes logs from worker threads).
    """
    try:
        with open("/proc/self/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _classify(path: str) -> tuple[str, str, int | None]:
    """``(kind, real_path, mode)`` of an output path; ``kind`` is ``stream``, ``file`` or ``new``.

    Raises :class:`HrliError` for a target that cannot be an output.
    """
    try:
        st = os.stat(path)  # follows symlinks: what matters is what they point to
    except FileNotFoundError:
        # A new file, or a dangling link: create the file the link names.
        return "new", os.path.realpath(path), None
    except OSError as exc:
        raise HrliError(f"cannot write {path}: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise HrliError(f"cannot write {path}: it is a directory (name a file inside it)")
    if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
        return "stream", path, None
    if stat.S_ISREG(st.st_mode):
        return "file", os.path.realpath(path), stat.S_IMODE(st.st_mode)
    what = "a block device" if stat.S_ISBLK(st.st_mode) else "a socket or other special file"
    raise HrliError(f"cannot write {path}: it is {what}")


def output_kind(path: str | os.PathLike[str]) -> str:
    """What an output path names: ``stdout`` (``-``), ``stream`` (a device or FIFO),
    ``file`` (an existing regular file, through links) or ``new``.

    Raises :class:`HrliError` for a path that cannot be an output (a directory).
    """
    p = os.fspath(path)
    return "stdout" if p == "-" else _classify(p)[0]


class OutputFile:
    """A file being written; it replaces its target only on :meth:`commit`.

    Use it as a context manager: a normal exit commits, an exception aborts
    (the target is left as it was).  ``binary`` selects a bytes handle;
    otherwise text is written as UTF-8 with ``\\n`` line ends.
    """

    def __init__(self, path: str | os.PathLike[str], *, binary: bool = False) -> None:
        self.path = os.fspath(path)
        self._tmp_named: str | None = None  # a named temporary (no O_TMPFILE)
        self._unnamed = False  # an O_TMPFILE descriptor, linked on commit
        self._real = self.path
        self._closed = False
        self._fd = -1
        self.handle: IO[Any]
        if self.path == "-":
            self._kind = "stdout"
            self.handle = sys.stdout.buffer if binary else sys.stdout
            return
        self._kind, self._real, keep_mode = _classify(self.path)
        try:
            if self._kind == "stream":
                self._fd = os.open(self._real, os.O_WRONLY | os.O_CLOEXEC)
            else:
                self._fd = self._open_temporary(keep_mode)
        except OSError as exc:
            raise HrliError(f"cannot write {self.path}: {exc.strerror}") from None
        # closefd=False: the descriptor outlives the handle, for linkat on commit.
        raw = os.fdopen(self._fd, "wb", closefd=False)
        self.handle = raw if binary else io.TextIOWrapper(raw, encoding="utf-8", newline="")

    def _open_temporary(self, keep_mode: int | None) -> int:
        directory = os.path.dirname(self._real) or "."
        Path(directory).mkdir(parents=True, exist_ok=True)
        mode = keep_mode if keep_mode is not None else 0o666 & ~_umask()
        flag = getattr(os, "O_TMPFILE", 0)
        if flag and os.path.isdir("/proc/self/fd"):
            try:
                fd = os.open(directory, flag | os.O_RDWR | os.O_CLOEXEC, 0o600)
            except OSError:
                pass  # this file system has no unnamed files: fall back to a named one
            else:
                os.fchmod(fd, mode)
                self._unnamed = True
                return fd
        for _ in range(100):
            name = os.path.join(directory, f".hrli-{secrets.token_hex(6)}.tmp")
            try:
                fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
            except FileExistsError:
                continue
            os.fchmod(fd, mode)
            self._tmp_named = name
            return fd
        raise HrliError(f"cannot write {self.path}: no free temporary name in {directory}")

    # ---------------------------------------------------------------- writing
    def write(self, data: Any) -> int:
        """Write text (or bytes, for a binary file); returns what the handle returns."""
        return int(self.handle.write(data))

    def commit(self) -> None:
        """Make the content the target's; the file is closed afterwards."""
        if self._closed:
            return
        self._closed = True
        if self._kind == "stdout":
            self.handle.flush()
            return
        try:
            self.handle.close()  # flushes the text layer and the buffer; keeps the descriptor
            if self._kind == "file" or self._kind == "new":
                if self._unnamed:
                    # linkat cannot replace an existing file and rename can (atomically),
                    # so the finished file gets a name first, for a moment.
                    self._tmp_named = self._link_unnamed()
                assert self._tmp_named is not None
                os.replace(self._tmp_named, self._real)
                self._tmp_named = None
        except OSError as exc:
            self._discard()
            raise HrliError(f"cannot write {self.path}: {exc.strerror}") from None
        finally:
            os.close(self._fd)

    def _link_unnamed(self) -> str:
        directory = os.path.dirname(self._real) or "."
        for _ in range(100):
            name = os.path.join(directory, f".hrli-{secrets.token_hex(6)}.tmp")
            try:
                _link_descriptor(self._fd, name)
            except FileExistsError:
                continue
            except OSError:
                # No linkat here: copy the finished bytes into a named file instead.
                self._tmp_named = name
                _copy_descriptor(self._fd, name)
            return name
        raise FileExistsError(17, "no free temporary name")

    def abort(self) -> None:
        """Drop what was written; the target stays as it was."""
        if self._closed:
            return
        self._closed = True
        if self._kind == "stdout":
            return
        try:
            self.handle.close()
        except OSError:
            pass  # nothing written is kept, so a failed flush does not matter
        finally:
            self._discard()
            os.close(self._fd)

    def _discard(self) -> None:
        if self._tmp_named is not None:
            try:
                os.unlink(self._tmp_named)
            except OSError:
                pass
            self._tmp_named = None

    def __enter__(self) -> OutputFile:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.abort()


def _link_descriptor(fd: int, name: str) -> None:
    """``linkat(AT_FDCWD, "/proc/self/fd/N", AT_FDCWD, name, AT_SYMLINK_FOLLOW)``.

    :func:`os.link` cannot do this: on Linux it calls ``link(2)``, which links
    the ``/proc`` magic link itself and fails with ``EXDEV``; ``linkat`` with
    ``AT_SYMLINK_FOLLOW`` links the unnamed file the descriptor refers to.
    """
    import ctypes
    import ctypes.util

    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    at_fdcwd, at_symlink_follow = -100, 0x400
    rc = libc.linkat(
        at_fdcwd, f"/proc/self/fd/{fd}".encode(), at_fdcwd, os.fsencode(name), at_symlink_follow
    )
    if rc != 0:
        err = ctypes.get_errno()
        raise OSError(err, os.strerror(err), name)


def _copy_descriptor(fd: int, name: str) -> None:
    os.lseek(fd, 0, os.SEEK_SET)
    mode = stat.S_IMODE(os.fstat(fd).st_mode)
    out = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, mode)
    try:
        while chunk := os.read(fd, 1 << 24):
            view = memoryview(chunk)
            while view:
                view = view[os.write(out, view) :]
    finally:
        os.close(out)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` (``-``: stdout); readers see the old file or the whole new one."""
    with OutputFile(path) as out:
        out.write(text)


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """The bytes version of :func:`write_text_atomic`."""
    with OutputFile(path, binary=True) as out:
        out.write(data)


def read_regular(
    path: str | os.PathLike[str], *, limit: int = DEFAULT_READ_LIMIT, what: str = "file"
) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, or a clear :class:`HrliError`.

    A path named inside another file (a log's templates file, say) could name
    ``/dev/zero`` or a FIFO, which would be read forever: only regular files
    are read, and the size is checked before reading and bounded while reading.
    """
    p = os.fspath(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_CLOEXEC | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise HrliError(f"cannot read {what} {p}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise HrliError(f"cannot read {what} {p}: not a regular file")
        if st.st_size > limit:
            raise HrliError(
                f"cannot read {what} {p}: {st.st_size:,} bytes, more than the limit of {limit:,}"
            )
        chunks: list[bytes] = []
        total = 0
        while True:
            chunk = os.read(fd, min(1 << 24, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise HrliError(f"cannot read {what} {p}: it grew beyond the limit of {limit:,}")
        return b"".join(chunks)
    except OSError as exc:
        raise HrliError(f"cannot read {what} {p}: {exc.strerror}") from None
    finally:
        os.close(fd)


# ---------------------------------------------------------------- array files
#: The first 8 bytes of an array file (docs/format.md, "Binary encoding").
ARRAY_MAGIC = b"HRLIARR\n"
_ALIGN = 64


def write_array_file(
    path: str | os.PathLike[str],
    header: dict[str, Any],
    arrays: list[tuple[str, Any, str]],
) -> None:
    """Write a JSON header and typed arrays as one memory-mappable file, atomically.

    ``arrays`` lists ``(name, values, dtype)``; each is written in ``dtype``
    (a little-endian numpy type string such as ``"<u4"``), converted in
    chunks so no full-size copy is made, at an offset that is a multiple of
    64 bytes.  The header gets an ``arrays`` table ``{name: {"dtype",
    "shape", "offset"}}``.  Layout: the magic, the header's length as a
    little-endian ``uint64``, the UTF-8 JSON header padded with spaces, the
    arrays.
    """
    import json

    import numpy as np

    table: dict[str, dict[str, Any]] = {}
    specs = []
    for name, values, dtype in arrays:
        arr = np.asarray(values)
        dt = np.dtype(dtype)
        specs.append((name, arr, dt))
        table[name] = {"dtype": dt.str, "shape": list(arr.shape), "offset": 0}
    # Offsets depend on the header's length, which depends on the offsets'
    # digits: fix the header length first with generous placeholders.
    for entry in table.values():
        entry["offset"] = 10**15
    doc = dict(header, arrays=table)
    size = len(json.dumps(doc, sort_keys=True, ensure_ascii=False).encode("utf-8"))
    start = -(-(16 + size) // _ALIGN) * _ALIGN
    position = start
    for name, arr, dt in specs:
        table[name]["offset"] = position
        position = -(-(position + arr.size * dt.itemsize) // _ALIGN) * _ALIGN
    text = json.dumps(doc, sort_keys=True, ensure_ascii=False).encode("utf-8")
    text += b" " * (start - 16 - len(text))
    with OutputFile(path, binary=True) as out:
        out.write(ARRAY_MAGIC + len(text).to_bytes(8, "little") + text)
        written = start
        for name, arr, dt in specs:
            pad = table[name]["offset"] - written
            out.write(b"\0" * pad)
            flat = arr.reshape(-1)
            step = max(1, (1 << 24) // max(1, dt.itemsize))
            for lo in range(0, flat.size, step):
                out.write(np.ascontiguousarray(flat[lo : lo + step], dtype=dt).tobytes())
            written = table[name]["offset"] + flat.size * dt.itemsize


def is_array_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` starts with :data:`ARRAY_MAGIC` (a regular file that can be read).

    Only a regular file is opened: opening a FIFO would block until a writer
    comes, and a device is never a templates file (the reader then refuses it).
    """
    try:
        if not stat.S_ISREG(os.stat(os.fspath(path)).st_mode):
            return False
        with open(os.fspath(path), "rb") as handle:
            return handle.read(len(ARRAY_MAGIC)) == ARRAY_MAGIC
    except OSError:
        return False


def read_array_file(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(header, arrays)`` of a file written by :func:`write_array_file`.

    The arrays are read-only views of one memory map: nothing is read from
    disk until it is used.  A damaged file (bad magic, a header that is not
    JSON, an array beyond the end) raises :class:`HrliError`.
    """
    import json

    import numpy as np

    p = os.fspath(path)
    try:
        if not stat.S_ISREG(os.stat(p).st_mode):
            raise HrliError(f"cannot read {p}: not a regular file")
        raw = np.memmap(p, dtype=np.uint8, mode="r")
    except (OSError, ValueError) as exc:
        raise HrliError(f"cannot read {p}: {getattr(exc, 'strerror', None) or exc}") from None
    if raw.size < 16 or bytes(raw[:8]) != ARRAY_MAGIC:
        raise HrliError(f"{p}: not an hrli array file (bad magic bytes)")
    length = int.from_bytes(bytes(raw[8:16]), "little")
    if 16 + length > raw.size:
        raise HrliError(f"{p}: truncated header ({length:,} bytes announced)")
    try:
        header = json.loads(bytes(raw[16 : 16 + length]).decode("utf-8"))
        table = header["arrays"]
        arrays: dict[str, Any] = {}
        for name, entry in table.items():
            dt = np.dtype(entry["dtype"])
            shape = tuple(int(x) for x in entry["shape"])
            count = int(np.prod(shape, dtype=np.int64)) if shape else 1
            lo = int(entry["offset"])
            hi = lo + count * dt.itemsize
            if lo < 16 + length or hi > raw.size or lo % dt.alignment:
                raise HrliError(f"{p}: array {name!r} lies outside the file (truncated?)")
            arrays[name] = raw[lo:hi].view(dt).reshape(shape)
    except HrliError:
        raise
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise HrliError(f"{p}: damaged array-file header: {exc}") from None
    return header, arrays


# ---------------------------------------------------------------- symbolic node tables
def _fail(name: str, line: int, what: str) -> HrliError:
    from hrli.errors import TemplateFileError

    return TemplateFileError(f"{name}:{line}: {what}")


def parse_node_table(name: str, body: bytes, n: int,
                     n_vars: int) -> tuple[Any, Any, Any]:
    """The node table of a symbolic templates file (docs/symbolic.md, "The file"): ``n`` lines
    ``id level low high`` after the header line, checked line by line.

    Shared by the runtime's reader and the symbolic verifier, which may import nothing of
    each other (a neutral module, like this one, is the place).

    Returns ``level``, ``low`` and ``high`` as int64 arrays indexed by node id (entries 0 and 1
    are the constants, at level ``n_vars``).  Every line is checked, but by array operations
    over the whole table, not by a loop in Python: the characters (digits, one space between
    numbers, a newline after each line), then the numbers (ids in sequence, levels in range,
    children earlier and deeper).  The first offending line is named in the error, counted
    from 1 with the header as line 1.
    """
    import numpy as np

    raw = np.frombuffer(body, dtype=np.uint8)
    newlines = np.flatnonzero(raw == 10)
    if len(raw) and raw[-1] != 10:  # a last line without its newline
        newlines = np.append(newlines, len(raw))
    if len(newlines) < n:
        raise _fail(name, 1,
                    f"'nodes' says {n}, the file has {len(newlines)} lines after the header")
    end = int(newlines[n - 1]) if n else 0
    table = raw[:end + 1] if n else raw[:0]
    if n and table[-1] != 10:
        table = np.append(table, np.uint8(10))
    line_end = newlines[:n]  # where each node line ends, in ``table``

    def line_at(position: int) -> int:  # the file line of a character of the table
        return int(np.searchsorted(line_end, position)) + 2

    shape = "expected 'id level low high' (four non-negative integers)"
    is_digit = (table >= 48) & (table <= 57)
    separator = (table == 32) | (table == 10)
    bad = ~(is_digit | separator)
    if bad.any():
        raise _fail(name, line_at(int(np.argmax(bad))), shape)
    del bad
    # The separators must be "space space space newline", line after line, each right after
    # a digit (no empty line, no leading, doubled or trailing space).  No per-character line
    # numbers: they would cost 8 bytes a character, a gigabyte for a 100 MB table.
    sep_at = np.flatnonzero(separator)
    del separator
    pattern = np.tile(np.array([32, 32, 32, 10], dtype=np.uint8), n)
    common = min(len(sep_at), len(pattern))
    wrong = table[sep_at[:common]] != pattern[:common]
    follows = np.ones(common, dtype=bool)
    at = sep_at[:common]
    follows[at > 0] = is_digit[at[at > 0] - 1]
    follows[at == 0] = False
    wrong |= ~follows
    if wrong.any():
        raise _fail(name, line_at(int(sep_at[int(np.argmax(wrong))])), shape)
    if len(sep_at) != len(pattern):
        raise _fail(name, line_at(int(sep_at[common])) if len(sep_at) > common else n + 1,
                    shape)
    del is_digit, wrong, follows, pattern
    # numbers of at most 18 digits fit an int64
    lengths = np.diff(np.concatenate(([-1], sep_at))) - 1
    if len(lengths) and lengths.max() > 18:
        raise _fail(name, line_at(int(sep_at[int(np.argmax(lengths > 18))])),
                    "a number too large for a node table")
    rest = raw[end + 1 if n else 0:]
    if np.any((rest != 10) & (rest != 32) & (rest != 13)):
        raise _fail(name, n + 2, f"text after the {n} node lines the header announces")
    values = np.fromstring(table.tobytes(), dtype=np.int64, sep=" ") if n else \
        np.zeros(0, np.int64)
    if len(values) != 4 * n:
        raise _fail(name, 2, shape)  # not reached after the checks above; never a short table
    rows = values.reshape(n, 4)
    ids = np.arange(2, n + 2, dtype=np.int64)
    lvl, lo, hi = rows[:, 1], rows[:, 2], rows[:, 3]

    def first(mask: Any, what: Any) -> None:
        if mask.any():
            i = int(np.argmax(mask))
            raise _fail(name, i + 2, what(i))

    first(rows[:, 0] != ids, lambda i: f"node id {rows[i, 0]}, expected {i + 2}")
    first(lvl >= n_vars, lambda i: f"level {lvl[i]} beyond the {n_vars} variables")
    level = np.concatenate(([n_vars, n_vars], lvl))
    for child in (lo, hi):
        early = child < ids
        deeper = np.zeros(n, dtype=bool)
        deeper[early] = level[child[early]] > lvl[early]
        first(~(early & deeper),
              lambda i, c=child: f"child {c[i]} must be an earlier node of a deeper level")
    return level, np.concatenate(([0, 1], lo)), np.concatenate(([0, 1], hi))
