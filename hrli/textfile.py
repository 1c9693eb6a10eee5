"""Reading the text files a user names: PDDL and task files.

A neutral module (like :mod:`hrli.errors`): every input text file goes
through :func:`read_source`, so that every reader treats encodings alike and
names the right file and position when something is wrong:

* only regular files, of at most :data:`MAX_SOURCE_BYTES` (``/dev/zero`` or a
  FIFO is refused, not read forever);
* UTF-8, with or without a byte-order mark (the mark is dropped);
* a UTF-16 or UTF-32 file (recognised by its byte-order mark), an empty file
  (nothing but white space), and a binary file (a NUL byte) are refused with
  a sentence that says so, at a position;
* other bytes that are not UTF-8 are reported as ``file:line:column``.
"""

from __future__ import annotations

import codecs
import re

from hrli.errors import HrliError, SourceError, SourcePos, byte_position, utf8_message
from hrli.fileio import read_regular

#: Largest PDDL or task file read (generated problems can be large).
MAX_SOURCE_BYTES = 256 << 20

_WIDE_BOMS = (
    (codecs.BOM_UTF32_LE, "UTF-32"),
    (codecs.BOM_UTF32_BE, "UTF-32"),
    (codecs.BOM_UTF16_LE, "UTF-16"),
    (codecs.BOM_UTF16_BE, "UTF-16"),
)


def decode_source(
    data: bytes, path: str, what: str, error: type[SourceError] = SourceError
) -> str:
    """The text of ``data`` read from ``path`` (see the module docstring)."""
    for bom, name in _WIDE_BOMS:
        if data.startswith(bom):
            raise error(
                f"the {what} is {name} text; hrli reads UTF-8",
                SourcePos(path, 1, 1),
                source_line="",
                hint=f"convert it, e.g. iconv -f {name} -t UTF-8",
            )
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8) :]
    if not data.strip():
        raise error("the file is empty", SourcePos(path, 1, 1), source_line="")
    nul = data.find(b"\0")
    if nul >= 0:
        pos, line = byte_position(path, data, nul)
        raise error(f"the {what} is a binary file (a NUL byte)", pos, source_line=line)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        pos, line = byte_position(path, data, exc.start)
        raise error(utf8_message(data, exc), pos, source_line=line) from None


def read_source(path: str, what: str, error: type[SourceError] = SourceError) -> str:
    """Read and decode the ``what`` (e.g. "task file") at ``path``."""
    try:
        data = read_regular(path, limit=MAX_SOURCE_BYTES, what=what)
    except HrliError as exc:  # as the reader's own kind of error
        raise error(str(exc)) from None
    return decode_source(data, path, what, error)


def deepest_nesting(text: str, comment: str) -> tuple[SourcePos, int]:
    """Where the parentheses of ``text`` nest deepest, and how deep.

    ``comment`` starts a comment that runs to the end of the line (``;`` in
    PDDL, ``#`` in task files).  Used to place the error for input nested
    beyond what the front ends can recurse through.
    """
    depth = best = 0
    best_at = 0
    pattern = re.compile(r"[()]|" + re.escape(comment) + r"[^\n]*")
    for m in pattern.finditer(text):
        token = m.group()
        if token == "(":
            depth += 1
            if depth > best:
                best, best_at = depth, m.start()
        elif token == ")":
            depth = max(depth - 1, 0)
    line = text.count("\n", 0, best_at) + 1
    column = best_at - (text.rfind("\n", 0, best_at) + 1) + 1
    return SourcePos("", line, column), best


def nesting_error(
    text: str, path: str, what: str, comment: str, error: type[SourceError]
) -> SourceError:
    """The error for a ``what`` nested too deeply to be read (a :class:`RecursionError`)."""
    pos, depth = deepest_nesting(text, comment)
    where = SourcePos(path, pos.line, pos.column)
    lines = text.splitlines()
    line = lines[pos.line - 1] if 0 < pos.line <= len(lines) else ""
    return error(
        f"the {what} is nested too deeply for hrli (parentheses {depth:,} deep here, or a "
        "long chain of operators)",
        where,
        source_line=line,
        hint="hrli reads a few thousand levels of nesting; name parts with definitions",
    )
