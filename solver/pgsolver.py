"""Reading and writing parity games in pgsolver format.

The format (Friedmann and Lange, *The PGSolver collection of parity game
solvers*, 2009; the same as oink's) is a sequence of ``;``-terminated
statements::

    parity <max id>;                       (optional header)
    start <id>;                            (optional)
    <id> <priority> <owner> <succ>,<succ>,... ["name"];

Conventions (as CoSMo reads it, and as :mod:`hrli.solver.game`): max-even,
owner 0 is the robot (player 0, even), owner 1 the human.

Decisions, written once here:

* Vertex ids may be any distinct non-negative integers, in any order; they
  are kept in ``ParityGame.ids`` and the internal vertices are numbered in
  ascending id order.  Edges of a vertex keep the order of its successor list
  (a repeated successor is a parallel edge).
* The initial vertex is the ``start`` vertex if the file has a ``start``
  statement, else the vertex with id 0 (CoSMo's convention), else the vertex
  with the smallest id.
* Successors are separated by commas; whitespace around commas is allowed
  (``1, 0`` is the list 1, 0).  Successors separated by whitespace alone are
  an error, never silently truncated: ``1 0`` cannot be told apart from a
  malformed line.
* ``#`` starts a comment that runs to the end of the line (pgsolver itself
  has none; it never appears in valid pgsolver text, so this is safe).
* A vertex without successors (a dead end) is an error by default.  With
  ``dead_end="loop-lose"`` it gets a self-loop and, if needed, its priority is
  changed to one of the parity that loses for its owner (the nearest lower
  one, or 1 for a robot vertex of priority 0), so that being stuck there loses
  for the owner, as in the finite-play convention.
* The ``parity`` header's number is the largest id by pgsolver's convention;
  it is checked to be a number and otherwise ignored.
* Vertex ids and priorities are stored as 64-bit integers and written back
  unchanged, so a number of 2^63 or more is refused with its position,
  never clamped (an even priority clamped to 2^63 − 1 would turn odd).
  Only the order and parity of priorities matter, so any game can be
  renumbered below that bound; the solver itself works on ranks
  (:func:`hrli.solver.game.priority_ranks`), so large values cost nothing.
* A file that starts with ``HOA:`` is a HOA automaton, not a pgsolver game,
  and is refused as such (Spot would read either format; hrli never guesses
  after the user named one).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from hrli.errors import GameFormatError, SourcePos, byte_position, utf8_message
from hrli.solver.game import ParityGame

DeadEnd = Literal["error", "loop-lose"]

#: Ids and priorities must fit the int64 arrays they are stored in.
MAX_NUMBER = (1 << 63) - 1
#: Numbers with more digits than this may not fit int64: the fast reader
#: leaves them to the exact one, which checks and reports them.
_SAFE_DIGITS = 18

_TOKEN = re.compile(
    r"""(?P<ws>[ \t\r\f\v]+)
      | (?P<nl>\n)
      | (?P<comment>\#[^\n]*)
      | (?P<int>-?[0-9]+)
      | (?P<str>"(?:[^"\\\n]|\\.)*")
      | (?P<word>[A-Za-z_][A-Za-z_0-9]*)
      | (?P<punct>[,;])
      | (?P<bad>.)""",
    re.VERBOSE,
)


@dataclass(frozen=True)
class _Tok:
    kind: str
    text: str
    line: int
    col: int


class _Reader:
    def __init__(self, text: str, filename: str) -> None:
        self.text = text
        self.filename = filename
        self.lines = text.splitlines()
        self.toks: list[_Tok] = []
        line, line_start = 1, 0
        for match in _TOKEN.finditer(text):
            kind = match.lastgroup or "bad"
            col = match.start() - line_start + 1
            if kind == "nl":
                line += 1
                line_start = match.end()
                continue
            if kind in ("ws", "comment"):
                continue
            if kind == "bad":
                bad = _Tok(kind, "", line, col)
                raise self.error(f"unexpected character {match.group()!r}", bad)
            self.toks.append(_Tok(kind, match.group(), line, col))
        self.i = 0
        self.end = _Tok("eof", "", line, 1)

    def error(self, message: str, tok: _Tok, hint: str | None = None) -> GameFormatError:
        source_line = self.lines[tok.line - 1] if 0 < tok.line <= len(self.lines) else ""
        return GameFormatError(
            message,
            SourcePos(self.filename, tok.line, tok.col),
            source_line=source_line,
            hint=hint,
        )

    def peek(self) -> _Tok:
        return self.toks[self.i] if self.i < len(self.toks) else self.end

    def next(self) -> _Tok:
        tok = self.peek()
        self.i += 1
        return tok

    def expect_int(self, what: str) -> tuple[int, _Tok]:
        tok = self.next()
        if tok.kind != "int":
            found = "end of file" if tok.kind == "eof" else _shorten(repr(tok.text))
            raise self.error(f"expected {what}, found {found}", tok)
        digits = tok.text.lstrip("-").lstrip("0")
        if len(digits) > _SAFE_DIGITS + 1:
            # Beyond any id or priority (and beyond what int() converts
            # quickly): a stand-in that is too large; messages quote the token.
            return (MAX_NUMBER + 1) * (-1 if tok.text.startswith("-") else 1), tok
        return int(tok.text), tok

    def expect_bounded(self, what: str) -> tuple[int, _Tok]:
        """An id or priority: it must fit the int64 arrays it is stored in."""
        value, tok = self.expect_int(what)
        if value > MAX_NUMBER:
            raise self.error(
                f"{what} is larger than hrli's limit of 2^63 - 1 = {MAX_NUMBER} "
                f"({len(tok.text):,} digits)",
                tok,
                hint="only the order and parity of priorities matter: renumber them "
                "(0, 1, 2, ... keeping parity)",
            )
        return value, tok

    def expect_semicolon(self, after: str) -> None:
        tok = self.next()
        if tok.text != ";":
            found = "end of file" if tok.kind == "eof" else repr(tok.text)
            hint = None
            if tok.kind == "int" and after == "successor list":
                hint = "successors are separated by commas: write 1,0 (or 1, 0), not 1 0"
            raise self.error(f"expected ';' after the {after}, found {_shorten(found)}", tok, hint)


def _shorten(text: str, limit: int = 60) -> str:
    """A token quoted in a message: a 100,000-digit number is cut, not printed."""
    return (
        text
        if len(text) <= limit
        else f"{text[: limit - 5]}...{text[-3:]} ({len(text):,} characters)"
    )


@dataclass
class _Vertex:
    vid: int
    priority: int
    owner: int
    succ: list[tuple[int, _Tok]]
    name: str
    tok: _Tok


_ALLOWED = np.zeros(256, dtype=bool)
_ALLOWED[np.frombuffer(b"0123456789 ,;\n\r\t", dtype=np.uint8)] = True
_HEADER = re.compile(rb"\A\s*parity[ \t]+[0-9]+[ \t]*;")


_WHITE = np.zeros(256, dtype=bool)
_WHITE[np.frombuffer(b" \n\r\t", dtype=np.uint8)] = True


def _parse_canonical(data: bytes) -> ParityGame | None:
    """The layout every tool writes, read with elementwise numpy only (no search).

    ``id priority owner s1,s2,...;`` with one space between the first three
    fields, commas (and nothing else) between successors, ``;`` and then only
    whitespace between statements.  The byte right after each number then
    tells what comes next (`` `` a field, ``,`` a successor, ``;`` a new
    statement), so the statement structure follows from one comparison per
    number.  Anything else returns ``None`` for :func:`_parse_fast`, which
    allows any whitespace; when the ids are ``0 … n-1`` in order (as written
    by :func:`write_pgsolver`) the CSR arrays come straight out of the file,
    without sorting.
    """
    header = _HEADER.match(data)
    body = data[header.end() :] if header else data
    b = np.frombuffer(body, dtype=np.uint8)
    # One counting pass checks the alphabet and counts the separators.
    histogram = np.bincount(b, minlength=256)
    if b.size == 0 or histogram[~_ALLOWED].any():
        return None
    digits = (b >= 48) & (b <= 57)
    edge = np.diff(digits.view(np.int8), prepend=np.int8(0), append=np.int8(0))
    del digits
    bounds = np.flatnonzero(edge)
    del edge
    starts, ends = bounds[0::2], bounds[1::2]  # digit runs alternate start/end
    del bounds
    if starts.size < 4 or int((ends - starts).max()) > _SAFE_DIGITS:
        return None
    if b[: starts[0]].size and not _WHITE[b[: starts[0]]].all():
        return None  # a separator before the first number
    tail = b[ends[-1] :]
    if tail.size == 0 or tail[0] != 59 or not _WHITE[tail[1:]].all():
        return None  # not ';' and whitespace after the last number
    after = b[ends[:-1]]  # the byte right after each number but the last
    semi = after == 59
    gap = starts[1:] - ends[:-1]
    if not (semi | (gap == 1)).all():
        return None  # a space or comma gap with more in it
    # Between statements only ';' and whitespace: every ';' and ',' of the
    # body must be one of the bytes right after a number.
    if int(histogram[59]) != int(np.count_nonzero(semi)) + 1 or int(histogram[44]) != int(
        np.count_nonzero(after == 44)
    ):
        return None
    del gap
    new_stmt = np.empty(starts.size, dtype=bool)
    new_stmt[0] = True
    new_stmt[1:] = semi
    first = np.flatnonzero(new_stmt)
    count = np.diff(np.append(first, starts.size))
    if (count < 4).any():
        return None
    field = np.arange(starts.size, dtype=np.int64) - np.repeat(first, count)
    # A space after fields 0-2, a comma between successors.
    inner = ~semi
    if ((after[inner] == 32) != (field[:-1][inner] <= 2)).any():
        return None
    del after, semi, inner, starts, ends
    values = np.fromstring(  # noqa: NPY201 - text mode (sep=" ") is not deprecated
        body.translate(_SEPARATORS).decode("ascii"), dtype=np.int64, sep=" "
    )
    if values.size != field.size:
        return None
    id_arr = values[first]
    n = id_arr.size
    if not np.array_equal(id_arr, np.arange(n, dtype=np.int64)):
        return None  # ids in another order: _parse_fast sorts them
    priority = values[first + 1]
    owner = values[first + 2]
    if ((owner != 0) & (owner != 1)).any():
        return None
    targets = values[field >= 3]
    del values, field
    if targets.size and (int(targets.min()) < 0 or int(targets.max()) >= n):
        return None  # an undefined successor: the exact reader names it
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(count - 3, out=offsets[1:])
    return ParityGame(owner.astype(np.int8), priority, offsets, targets, 0, id_arr)


def _parse_fast(data: bytes) -> ParityGame | None:
    """The common case, vectorised over the bytes of the file.

    Accepted: an optional ``parity N;`` header, then statements
    ``id priority owner s1,s2,...;`` with any whitespace (commas between
    successors, none elsewhere), every successor defined, no duplicate id,
    no dead end, no names, comments or ``start``.  Returns ``None`` for
    anything else, which the exact tokenizing parser then reads (and reports
    with a position).  Memory is a few bytes per input byte: no Python object
    per number.
    """
    header = _HEADER.match(data)
    body = data[header.end() :] if header else data
    b = np.frombuffer(body, dtype=np.uint8)
    if b.size == 0 or not _ALLOWED[b].all():
        return None
    digit = np.zeros(b.size + 2, dtype=np.int8)
    digit[1:-1] = (b >= 48) & (b <= 57)
    edge = np.diff(digit)
    del digit
    starts = np.flatnonzero(edge == 1)
    ends = np.flatnonzero(edge == -1)  # one past the last digit
    del edge
    if starts.size < 4 or int((ends - starts).max()) > _SAFE_DIGITS:
        return None
    # Separators counted by binary search in their (sorted) positions: the
    # number of commas before byte x is searchsorted(comma_at, x).  Arrays
    # are narrowed and dropped early: this function sets the peak memory of
    # reading a large game.
    comma_at = np.flatnonzero(b == 44)
    semi_at = np.flatnonzero(b == 59)
    first_start, last_end = int(starts[0]), int(ends[-1])
    if np.searchsorted(semi_at, first_start) or np.searchsorted(comma_at, first_start):
        return None  # a separator before the first number
    if semi_at.size - np.searchsorted(semi_at, last_end) != 1 or (
        comma_at.size != np.searchsorted(comma_at, last_end)
    ):
        return None  # not exactly one ';' (and no ',') after the last number
    semi_gap = np.searchsorted(semi_at, starts[1:])
    semi_gap -= np.searchsorted(semi_at, ends[:-1])
    del semi_at
    if (semi_gap > 1).any():
        return None
    new_stmt = np.ones(starts.size, dtype=bool)
    new_stmt[1:] = semi_gap == 1
    del semi_gap
    comma_gap = np.searchsorted(comma_at, starts[1:])
    comma_gap -= np.searchsorted(comma_at, ends[:-1])
    del comma_at, ends
    # Field number of each number in its statement (4 = a later successor).
    first = np.flatnonzero(new_stmt)
    stmt = np.cumsum(new_stmt, dtype=np.int32) - 1
    field = np.arange(starts.size, dtype=np.int32)
    field -= first[stmt].astype(np.int32)
    del stmt
    np.minimum(field, 4, out=field)
    # Nothing between statements but ';'; fields 1-3 follow with no comma;
    # successors 2, 3, ... after exactly one.
    expected = (field[1:] >= 4).astype(np.int64)
    expected[new_stmt[1:]] = 0
    if (comma_gap != expected).any():
        return None
    del comma_gap, expected
    count = np.diff(np.append(first, starts.size))
    if (count < 4).any():
        return None
    values = np.fromstring(  # noqa: NPY201 - text mode (sep=" ") is not deprecated
        body.translate(_SEPARATORS).decode("ascii"), dtype=np.int64, sep=" "
    )
    if values.size != starts.size:
        return None
    id_arr = values[first]
    pri_arr = values[first + 1]
    own_arr = values[first + 2]
    tgt_ids = values[field >= 3]
    del field, values
    degree = count - 3
    if ((own_arr != 0) & (own_arr != 1)).any():
        return None
    order = np.argsort(id_arr, kind="stable")
    sorted_ids = id_arr[order]
    if (sorted_ids[1:] == sorted_ids[:-1]).any():
        return None
    position = np.searchsorted(sorted_ids, tgt_ids)
    position[position >= len(sorted_ids)] = 0
    if (sorted_ids[position] != tgt_ids).any():
        return None
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    sources = np.repeat(rank, degree)
    initial = 0  # ids are non-negative, so id 0 (if present) is the smallest
    return ParityGame.from_edges(
        own_arr[order].astype(np.int8),
        pri_arr[order],
        sources,
        position,
        initial=initial,
        ids=sorted_ids,
    )


_SEPARATORS = bytes.maketrans(b",;\n\r\t", b"     ")


def parse_pgsolver(
    text: str, filename: str = "<string>", dead_end: DeadEnd = "error"
) -> ParityGame:
    """Parse pgsolver text into a :class:`ParityGame` (see the module docstring)."""
    if dead_end not in ("error", "loop-lose"):
        raise ValueError(f"dead_end must be 'error' or 'loop-lose', not {dead_end!r}")
    try:
        data = text.encode("ascii")
    except UnicodeEncodeError:
        data = b""
    fast = (_parse_canonical(data) or _parse_fast(data)) if data else None
    if fast is not None:
        return fast
    head = text.lstrip()
    if head.startswith("HOA:"):
        skipped = text[: len(text) - len(head)]
        raise GameFormatError(
            "this is a HOA automaton, not a pgsolver game",
            SourcePos(filename, skipped.count("\n") + 1, len(skipped) - skipped.rfind("\n")),
            source_line=head.split("\n", 1)[0],
            hint="read it with --format hoa (or --format auto)",
        )
    r = _Reader(text, filename)
    vertices: list[_Vertex] = []
    seen: dict[int, _Tok] = {}
    start: tuple[int, _Tok] | None = None
    first = True
    while r.peek().kind != "eof":
        tok = r.peek()
        if tok.kind == "word" and tok.text == "parity":
            if not first:
                raise r.error("the 'parity' header must come first", tok)
            r.next()
            r.expect_int("the largest vertex id after 'parity'")
            r.expect_semicolon("'parity' header")
            first = False
            continue
        first = False
        if tok.kind == "word" and tok.text == "start":
            r.next()
            if start is not None:
                raise r.error("a second 'start' statement", tok)
            start = r.expect_int("a vertex id after 'start'")
            r.expect_semicolon("'start' statement")
            continue
        if tok.kind == "word":
            raise r.error(
                f"unknown statement {_shorten(repr(tok.text))}", tok, "expected a vertex line"
            )
        vid, vtok = r.expect_bounded("a vertex id")
        if vid < 0:
            raise r.error("vertex ids must be non-negative", vtok)
        if vid in seen:
            prev = seen[vid]
            raise r.error(
                f"vertex {_shorten(str(vid))} is defined twice (first at line {prev.line})", vtok
            )
        seen[vid] = vtok
        priority, ptok = r.expect_bounded(f"the priority of vertex {vid}")
        if priority < 0:
            raise r.error("priorities must be non-negative", ptok)
        owner, otok = r.expect_int(f"the owner (0 or 1) of vertex {vid}")
        if owner not in (0, 1):
            raise r.error(
                f"owner must be 0 (robot, even) or 1 (human, odd), not {_shorten(otok.text)}", otok
            )
        succ: list[tuple[int, _Tok]] = []
        if r.peek().kind == "int":
            succ.append(r.expect_int("a successor"))
            while r.peek().text == ",":
                r.next()
                succ.append(r.expect_int("a successor after ','"))
        name = ""
        if r.peek().kind == "str":
            raw = r.next().text[1:-1]
            name = re.sub(r"\\(.)", r"\1", raw)
        r.expect_semicolon("successor list" if succ else "owner")
        vertices.append(_Vertex(vid, priority, owner, succ, name, vtok))

    if not vertices:
        raise r.error("the file defines no vertex", r.end)
    vertices.sort(key=lambda v: v.vid)
    index = {v.vid: i for i, v in enumerate(vertices)}
    owner_arr = np.array([v.owner for v in vertices], dtype=np.int8)
    prio_arr = np.array([v.priority for v in vertices], dtype=np.int64)
    sources: list[int] = []
    targets: list[int] = []
    for i, v in enumerate(vertices):
        if not v.succ:
            if dead_end == "error":
                raise r.error(
                    f"vertex {v.vid} has no successor (a dead end)",
                    v.tok,
                    hint="give it a successor, or let dead ends lose for their owner "
                    "(hrli solve --dead-end lose; read_pgsolver(..., dead_end='loop-lose'))",
                )
            sources.append(i)
            targets.append(i)
            # Robot (even) loses with an odd priority, human with an even one.
            losing_parity = 1 if v.owner == 0 else 0
            if v.priority % 2 != losing_parity:
                prio_arr[i] = v.priority - 1 if v.priority > 0 else 1
            continue
        for sid, stok in v.succ:
            if sid not in index:
                raise r.error(
                    f"successor {_shorten(stok.text)} of vertex {v.vid} is not defined", stok
                )
            sources.append(i)
            targets.append(index[sid])
    if start is not None:
        sid, stok = start
        if sid not in index:
            raise r.error(f"start vertex {_shorten(stok.text)} is not defined", stok)
        initial = index[sid]
    else:
        initial = index.get(0, 0)
    names = tuple(v.name for v in vertices) if any(v.name for v in vertices) else None
    return ParityGame.from_edges(
        owner_arr,
        prio_arr,
        np.array(sources, dtype=np.int64),
        np.array(targets, dtype=np.int64),
        initial=initial,
        ids=np.array([v.vid for v in vertices], dtype=np.int64),
        names=names,
    )


#: Largest pgsolver file read (the fast reader needs a few bytes per byte).
MAX_PGSOLVER_BYTES = 4 << 30


def read_pgsolver(path: str | Path, dead_end: DeadEnd = "error") -> ParityGame:
    """Read a pgsolver file (see :func:`parse_pgsolver`): a regular file of at
    most :data:`MAX_PGSOLVER_BYTES`, in UTF-8 (non-UTF-8 bytes are reported
    with their line and column)."""
    from hrli.fileio import read_regular

    p = Path(path)
    data = read_regular(p, limit=MAX_PGSOLVER_BYTES, what="game file")
    if dead_end in ("error", "loop-lose"):
        fast = _parse_canonical(data) or _parse_fast(data)
        if fast is not None:
            return fast
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        pos, line = byte_position(str(p), data, exc.start)
        raise GameFormatError(utf8_message(data, exc), pos, source_line=line) from None
    return parse_pgsolver(text, str(p), dead_end)


def write_pgsolver(game: ParityGame, *, start: bool | None = None) -> str:
    """The game in pgsolver format, with the vertex ids of ``game.ids``.

    A ``start`` line is written when the initial vertex is not the one the
    reader would pick by default (``start=None``), always (``True``) or never
    (``False``; CoSMo does not understand ``start``).  No blank lines: CoSMo
    stops reading at the first one.
    """
    n = game.n
    ids = game.ids if game.ids is not None else np.arange(n, dtype=np.int64)
    id_list = [int(x) for x in ids]
    out = [f"parity {max(id_list) if id_list else 0};"]
    if start is None:
        default = id_list.index(0) if 0 in id_list else (int(np.argmin(ids)) if n else 0)
        start = n > 0 and game.initial != default
    if start:
        out.append(f"start {id_list[game.initial]};")
    offsets = game.offsets.tolist()
    targets = game.targets.tolist()
    owner = game.owner.tolist()
    prio = game.priority.tolist()
    for v in sorted(range(n), key=id_list.__getitem__):
        succ = ",".join(str(id_list[t]) for t in targets[offsets[v] : offsets[v + 1]])
        line = f"{id_list[v]} {prio[v]} {owner[v]} {succ}"
        if game.names is not None and game.names[v]:
            escaped = game.names[v].replace("\\", "\\\\").replace('"', '\\"')
            line += f' "{escaped}"'
        out.append(line + ";")
    return "\n".join(out) + "\n"
