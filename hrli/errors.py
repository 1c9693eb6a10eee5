"""The error hierarchy shared by every stage.

Three kinds of failure are kept apart (docs/architecture.md §8):

* :class:`HrliError` and its subclasses are *user* errors: bad input files,
  impossible options.  The CLI prints them without a traceback and exits 2.
* :class:`InternalError` is a bug in hrli.  It is never caught by the CLI's
  user-error handler, so it surfaces with its traceback.
* Outcomes ("the robot cannot win alone", "no cooperative strategy") are
  not exceptions at all: they are status values in the results.

This module is neutral: it imports nothing from hrli, so every stage may
import it.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class SourcePos:
    """A position in an input file; ``line`` and ``column`` count from 1."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


def byte_position(path: str, data: bytes, offset: int) -> tuple[SourcePos, str]:
    """Line and column (counted in characters) of byte ``offset`` of ``data``,
    and the text of that line, for errors found in undecoded bytes."""
    line_start = data.rfind(b"\n", 0, offset) + 1
    line_end = data.find(b"\n", offset)
    column = len(data[line_start:offset].decode("utf-8", errors="replace")) + 1
    shown = data[line_start : line_end if line_end >= 0 else len(data)]
    pos = SourcePos(path, data.count(b"\n", 0, offset) + 1, column)
    return pos, shown.decode("utf-8", errors="replace")


def utf8_message(data: bytes, exc: UnicodeDecodeError) -> str:
    """What is wrong with bytes that are not UTF-8, for an error message."""
    return f"not UTF-8 text: byte 0x{data[exc.start]:02x} ({exc.reason})"


#: How deep JSON input may nest before hrli stops reading it (templates
#: files and logs nest a handful of levels).
MAX_JSON_DEPTH = 200

_JSON_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def json_too_deep(text: str) -> tuple[int, int] | None:
    """``(line, column)`` where ``text`` nests beyond :data:`MAX_JSON_DEPTH`, if it does.

    Python's JSON parser recurses once per level, so a document of 100,000
    nested brackets would exhaust the stack; readers call this first (it is
    linear and allocates nothing per level).
    """
    if text.count("[") + text.count("{") <= MAX_JSON_DEPTH:
        return None
    depth = 0
    for m in _JSON_TOKENS.finditer(text):
        token = m.group()
        if token in "[{":
            depth += 1
            if depth > MAX_JSON_DEPTH:
                at = m.start()
                return text.count("\n", 0, at) + 1, at - (text.rfind("\n", 0, at) + 1) + 1
        elif token in "]}":
            depth -= 1
    return None


def parse_json(text: str, path: str, error: type[HrliError] | None = None) -> object:
    """``json.loads`` with user errors that name ``path``, line and column:
    invalid JSON, and JSON nested deeper than :data:`MAX_JSON_DEPTH`."""
    import json

    cls = error or HrliError
    deep = json_too_deep(text)
    if deep is not None:
        raise cls(
            f"{path}:{deep[0]}:{deep[1]}: JSON nested more than {MAX_JSON_DEPTH} levels deep"
        )
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise cls(f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from None
    except ValueError as exc:  # an integer of more than 4,300 digits
        raise cls(f"{path}: not valid JSON for hrli: {exc}") from None


class HrliError(Exception):
    """Base class of every user-facing error (exit code 2)."""

    exit_code = 2


class InternalError(Exception):
    """An invariant of hrli itself was broken: a bug, not a user mistake."""


def suggest(name: str, candidates: Iterable[str]) -> str | None:
    """Return the candidate closest to ``name`` if one is close enough."""
    matches = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.6)
    return matches[0] if matches else None


def did_you_mean(name: str, candidates: Iterable[str], *, quote: str = "'") -> str | None:
    """The hint "did you mean 'x'?" for the closest candidate, ``None`` if none is close.

    PDDL messages quote names with ``'``, task-file messages with a backtick;
    ``quote`` keeps each family's style.
    """
    near = suggest(name, candidates)
    return f"did you mean {quote}{near}{quote}?" if near else None


def line_at(lines: Sequence[str], pos: SourcePos) -> str | None:
    """The text of line ``pos.line`` (counting from 1) of ``lines``, if it exists."""
    return lines[pos.line - 1] if 1 <= pos.line <= len(lines) else None


class SourceError(HrliError):
    """An error at a position of an input file.

    The message names the file, line and column, shows the offending line
    with a caret under the column, and adds a hint (e.g. the nearest known
    name) when one is given.
    """

    kind = "error"

    def __init__(
        self,
        message: str,
        pos: SourcePos | None = None,
        *,
        source_line: str | None = None,
        hint: str | None = None,
    ) -> None:
        self.message = message
        self.pos = pos
        self.source_line = source_line
        self.hint = hint
        if pos is not None and source_line is None:
            self.source_line = _read_line(pos.file, pos.line)
        super().__init__(self.render())

    def render(self) -> str:
        """The message: ``file:line:column: kind: message``, the source line with a caret, the hint.
        """
        where = f"{self.pos}: " if self.pos is not None else ""
        out = [f"{where}{self.kind}: {_shorten_words(self.message)}"]
        if self.pos is not None and self.source_line is not None:
            text, caret = _excerpt(self.source_line.rstrip("\n").expandtabs(1), self.pos.column)
            out.append(f"  {text}")
            out.append("  " + " " * caret + "^")
        if self.hint:
            out.append(f"  hint: {_shorten_words(self.hint)}")
        return "\n".join(out)


#: Longest source line an error message quotes whole; longer lines (a
#: generated file, a 100 KB name) are cut to a window around the column.
_EXCERPT = 120


def _excerpt(text: str, column: int) -> tuple[str, int]:
    """The part of ``text`` to show and the caret's offset in it."""
    caret = max(column - 1, 0)
    if len(text) <= _EXCERPT:
        return text, caret
    start = max(0, min(caret - _EXCERPT // 2, len(text) - _EXCERPT))
    window = text[start : start + _EXCERPT]
    prefix = "..." if start else ""
    suffix = "..." if start + _EXCERPT < len(text) else ""
    return prefix + window + suffix, caret - start + len(prefix)


_LONG_WORD = re.compile(r"\S{121,}")


def _shorten_words(text: str) -> str:
    """A message quoting a 100 KB name shows its start and its length only."""
    return _LONG_WORD.sub(lambda m: f"{m.group()[:60]}...({len(m.group()):,} characters)", text)


def _read_line(path: str, line: int) -> str | None:
    try:
        with open(path, encoding="utf-8", errors="replace") as handle:
            for number, text in enumerate(handle, start=1):
                if number == line:
                    return text
    except OSError:
        return None
    return None


class PDDLSyntaxError(SourceError):
    """A PDDL file that does not follow the grammar."""
    kind = "syntax error"


class PDDLSemanticError(SourceError):
    """A PDDL file that parses but is wrong: an unknown name, a wrong arity or type, a missing
    requirement.
    """
    kind = "error"


class UnsupportedFeatureError(SourceError):
    """A valid PDDL feature that hrli deliberately does not support."""

    kind = "unsupported"


class TaskError(SourceError):
    """An error in a task file (``task.ltl``)."""

    kind = "error"


class GameFormatError(SourceError):
    """An error in a pgsolver or HOA game file."""

    kind = "error"


class LimitExceeded(HrliError):
    """A resource limit set by the user (states, time) was reached."""


class TemplateFileError(HrliError):
    """A templates JSON file that does not follow the schema."""
