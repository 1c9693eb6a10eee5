"""The task language's parser: ``task.ltl`` text → :class:`Task`.

A task file (``docs/task-language.md``) says which player owns which actions
(``players``), who moves first (``first``), names state formulas
(``define``) and gives each player's LTL objective (``robot:``,
``human:``): the paper's task φ over the propositions AP (Section II-A/B).

* :func:`parse_task_syntax` — text → unchecked :class:`Task` (grammar
  ``grammars/task.lark``, LALR, cached), with the checks that need no domain.
* :func:`parse_task` / :func:`load_task` — parse, then check against a
  :class:`Domain` and :class:`Problem` (:mod:`hrli.compiler.task_check`);
  the result is the frozen model the later stages consume.  Every user
  mistake is a :class:`TaskError` with file, line and column.

The task's other jobs live next to this module, one each:
:mod:`~hrli.compiler.task_check` (checks against the domain),
:mod:`~hrli.compiler.task_query` (propositions and definition expansion),
:mod:`~hrli.compiler.task_eval` (the reference evaluator),
:mod:`~hrli.compiler.ownership` (the partition A = A_r ⊎ A_h) and
:mod:`~hrli.compiler.ltl_text` (the Spot printer).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NoReturn

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken, VisitError
from lark.tree import Meta

from hrli.compiler.model import (
    LTL,
    NOWHERE,
    Definition,
    Domain,
    LBinary,
    LConst,
    LProp,
    LUnary,
    OwnershipRule,
    Players,
    Problem,
    Task,
    TAtom,
    TBinary,
    TConst,
    TCount,
    TEquals,
    TFormula,
    TNot,
    TQuantifier,
)
from hrli.compiler.ownership import PLAYERS
from hrli.compiler.task_check import check
from hrli.compiler.task_query import propositions
from hrli.errors import HrliError, SourcePos, TaskError, line_at

__all__ = [
    "TaskSyntaxError",
    "load_task",
    "parse_task",
    "parse_task_syntax",
    # Re-exported for the driver, which reads a task and its propositions together.
    "propositions",
]


class TaskSyntaxError(TaskError):
    """A task file that does not follow the grammar."""

    kind = "syntax error"


# --------------------------------------------------------------------------
# Parsing


@lru_cache(maxsize=1)
def _lark() -> Lark:
    return Lark.open_from_package(
        "hrli.grammars",
        "task.lark",
        ("",),
        parser="lalr",
        lexer="contextual",
        propagate_positions=True,
        maybe_placeholders=True,
        cache=True,
    )


@dataclass(frozen=True, slots=True)
class _PendingCount:
    """``φ op k`` before it reaches its ``count`` (see the grammar's header).

    LALR(1) cannot tell ``x = y`` from ``φ = 4`` when it sees ``=``, so the
    grammar parses every comparison at the tightest level and the builder
    lifts a trailing ``op k`` through the right spine of the formula until the
    enclosing ``count`` takes it.  Because only the rightmost leaf is lifted,
    the result is exactly the reading in which ``op k`` closes the whole body.
    """

    formula: TFormula
    op: str
    bound: int
    pos: SourcePos


@dataclass(frozen=True, slots=True)
class _Statement:
    kind: str  # players | first | define | goal
    player: str | None
    value: Any
    pos: SourcePos


def _lower(tok: Token) -> str:
    return str(tok).lower()


@v_args(meta=True)
class _Builder(Transformer[Token, list[_Statement]]):
    """Lark tree → model nodes, recording argument positions on the side.

    ``where`` maps ``(id(node), key)`` to the position of a part of a node
    that the frozen model does not position by itself (an atom's *i*-th
    argument, a quantifier's type); the checker uses it to point at the
    exact column of an unknown object or type.
    """

    def __init__(self, file: str, text: str) -> None:
        super().__init__()
        self.file = file
        self.lines = text.splitlines()
        self.where: dict[tuple[int, Any], SourcePos] = {}

    def _p(self, item: Token | Meta) -> SourcePos:
        line = getattr(item, "line", None)
        column = getattr(item, "column", None)
        if line is None or column is None:
            return NOWHERE
        return SourcePos(self.file, int(line), int(column))

    def _fail(self, message: str, pos: SourcePos, hint: str | None = None) -> NoReturn:
        raise TaskError(message, pos, source_line=line_at(self.lines, pos), hint=hint)

    # ---------------------------------------------------------- statements

    def start(self, meta: Meta, items: list[_Statement]) -> list[_Statement]:
        return items

    def player(self, meta: Meta, c: list[Token]) -> tuple[str, SourcePos]:
        return str(c[0]), self._p(c[0])

    def players(self, meta: Meta, c: list[Any]) -> _Statement:
        (name, pos), *entries = c
        return _Statement("players", name, tuple(entries), pos)

    def whole_schema(self, meta: Meta, c: list[Token]) -> OwnershipRule:
        return OwnershipRule(_lower(c[0]), None, False, self._p(c[0]))

    def schema_pattern(self, meta: Meta, c: list[Token | None]) -> OwnershipRule:
        name, *items = c
        assert name is not None
        pattern: list[str] = []
        rest = False
        rule_key: list[SourcePos] = []
        for tok in items:
            if tok is None:  # `move()`: the empty pattern of a 0-ary schema
                continue
            if tok.type == "REST":
                rest = True
            else:
                pattern.append("_" if tok.type == "ANY" else _lower(tok))
                rule_key.append(self._p(tok))
        rule = OwnershipRule(_lower(name), tuple(pattern), rest, self._p(name))
        for i, p in enumerate(rule_key):
            self.where[(id(rule), i)] = p
        return rule

    def first(self, meta: Meta, c: list[Any]) -> _Statement:
        keyword, (name, _) = c
        return _Statement("first", name, None, self._p(keyword))

    def def_params(self, meta: Meta, c: list[Token | None]) -> list[Token]:
        return [t for t in c if t is not None]

    def define(self, meta: Meta, c: list[Any]) -> _Statement:
        keyword, name, params, body = c
        if isinstance(body, _PendingCount):
            self._stray_comparison(body)
        tokens: list[Token] = params or []
        definition = Definition(_lower(name), tuple(_lower(t) for t in tokens), body, self._p(name))
        for i, tok in enumerate(tokens):
            self.where[(id(definition), i)] = self._p(tok)
        return _Statement("define", None, definition, self._p(keyword))

    def goal(self, meta: Meta, c: list[Any]) -> _Statement:
        (name, pos), formula = c
        return _Statement("goal", name, formula, pos)

    # ---------------------------------------------------------- LTL

    def ltl_binary(self, meta: Meta, c: list[Any]) -> LBinary:
        left, op, right = c
        return LBinary(str(op), left, right, self._p(meta))

    def ltl_unary(self, meta: Meta, c: list[Any]) -> LTL:
        op, arg = c
        pos = self._p(op)
        # A run such as `GF` is one token; unfold it right to left so that
        # `GF a` is G(F(a)), each operator positioned at its own letter.
        result: LTL = arg
        for i in range(len(str(op)) - 1, -1, -1):
            result = LUnary(str(op)[i], result, SourcePos(pos.file, pos.line, pos.column + i))
        return result

    def ltl_const(self, meta: Meta, c: list[Token]) -> LConst:
        return LConst(str(c[0]) == "true", self._p(c[0]))

    def ltl_prop(self, meta: Meta, c: list[TAtom]) -> LProp:
        return LProp(c[0], c[0].pos)

    # ---------------------------------------------------------- state formulas

    def atom(self, meta: Meta, c: list[Token | None]) -> TAtom:
        name, *args = c
        assert name is not None
        tokens = [t for t in args if t is not None]
        node = TAtom(_lower(name), tuple(_lower(t) for t in tokens), self._p(name))
        for i, tok in enumerate(tokens):
            self.where[(id(node), i)] = self._p(tok)
        return node

    def s_const(self, meta: Meta, c: list[Token]) -> TConst:
        return TConst(str(c[0]) == "true", self._p(c[0]))

    def s_not(self, meta: Meta, c: list[Any]) -> TFormula | _PendingCount:
        op, arg = c
        if isinstance(arg, _PendingCount):
            return _PendingCount(TNot(arg.formula, self._p(op)), arg.op, arg.bound, arg.pos)
        return TNot(arg, self._p(op))

    def s_binary(self, meta: Meta, c: list[Any]) -> TFormula | _PendingCount:
        left, op, right = c
        if isinstance(left, _PendingCount):
            self._stray_comparison(left)
        if isinstance(right, _PendingCount):
            node = TBinary(str(op), left, right.formula, self._p(meta))
            return _PendingCount(node, right.op, right.bound, right.pos)
        return TBinary(str(op), left, right, self._p(meta))

    def quantifier(self, meta: Meta, c: list[Any]) -> TFormula | _PendingCount:
        kind, *names, type_tok, body = c
        pending = body if isinstance(body, _PendingCount) else None
        inner = pending.formula if pending else body
        node = TQuantifier(
            str(kind), tuple(_lower(n) for n in names), _lower(type_tok), inner, self._p(kind)
        )
        for i, tok in enumerate(names):
            self.where[(id(node), i)] = self._p(tok)
        self.where[(id(node), "type")] = self._p(type_tok)
        if pending:
            return _PendingCount(node, pending.op, pending.bound, pending.pos)
        return node

    def count(self, meta: Meta, c: list[Any]) -> TCount:
        kind, var, type_tok, body = c
        if not isinstance(body, _PendingCount):
            self._fail(
                "a count needs a comparison with a number at its end",
                self._p(kind),
                hint=f"write e.g. `count {_lower(var)} in {_lower(type_tok)}: φ >= 2`",
            )
        node = TCount(
            _lower(var), _lower(type_tok), body.formula, body.op, body.bound, self._p(kind)
        )
        self.where[(id(node), 0)] = self._p(var)
        self.where[(id(node), "type")] = self._p(type_tok)
        return node

    def comparison(self, meta: Meta, c: list[Any]) -> TFormula | _PendingCount:
        left, op, right = c
        op_s = "=" if str(op) == "==" else str(op)
        if right.type == "INT":
            if isinstance(left, _PendingCount):
                self._stray_comparison(left)
            if len(str(right).lstrip("0")) > 18:
                # A count is compared with at most the number of objects.
                self._fail(
                    f"the bound {_clip(str(right))} of a count is too large "
                    "(at most 18 digits)",
                    self._p(right),
                )
            return _PendingCount(left, op_s, int(right), self._p(op))
        # `x = y` / `x != y`: both sides must be plain names (variables or objects).
        if not isinstance(left, TAtom) or left.args:
            self._fail(
                f"`{op}` compares two names (variables or objects), or ends a count",
                self._p(op),
                hint="a count is written `count x in T: φ op k` with a number k",
            )
        if op_s not in ("=", "!="):
            self._fail(
                f"`{op}` cannot compare names; only `=` and `!=` can",
                self._p(op),
            )
        node = TEquals(left.name, _lower(right), op_s == "!=", left.pos)
        self.where[(id(node), "left")] = left.pos
        self.where[(id(node), "right")] = self._p(right)
        return node

    def _stray_comparison(self, pending: _PendingCount) -> NoReturn:
        self._fail(
            f"a comparison `{pending.op} {pending.bound}` may only end a count",
            pending.pos,
            hint="write `count x in T: φ op k`; put a count inside a formula in parentheses",
        )



# ---- syntax errors

_WORDS = {
    "NAME": "a name",
    "INT": "a number",
    "TEMPORAL_UNARY": "`F`, `G` or `X`",
    "TEMPORAL_BINARY": "`U`, `R`, `W` or `M`",
    "$END": "end of file",
}


def _describe_terminal(name: str) -> str:
    if name in _WORDS:
        return _WORDS[name]
    try:
        pattern = _lark().get_terminal(name).pattern
    except KeyError:
        return name.lower()
    if pattern.type == "str":
        return f"`{pattern.value}`"
    return name.lower()


def _expected(names: Iterable[str]) -> str:
    words = sorted({_describe_terminal(n) for n in names})
    if len(words) > 10:
        words = words[:10] + ["…"]
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " or " + words[-1]


_BINDER_BEFORE = re.compile(r"\b(forall|exists|count)\s*$")

_CHAR_HINTS = {
    ";": "comments start with `#` in a task file",
    "?": "task files name variables without a leading `?`",
    "~": "negation is written `!`",
    "[": "Spot's `[]` is written `G` here",
    "^": "exclusive or is written `xor`",
}


def _syntax_error(exc: UnexpectedInput, text: str, file: str) -> TaskSyntaxError:
    lines = text.splitlines()
    line, column = exc.line, exc.column
    hint: str | None = None
    if isinstance(exc, UnexpectedToken) and exc.token.type == "$END":
        line = len(lines) if lines else 1
        column = (len(lines[-1]) if lines else 0) + 1
        message = "unexpected end of file"
        expected = exc.accepts or exc.expected
        hint = f"expected {_expected(expected)}" if expected else None
    elif isinstance(exc, UnexpectedToken):
        tok = exc.token
        shown = str(tok) if tok.type != "NAME" else f"name `{tok}`"
        message = f"unexpected {shown if tok.type == 'NAME' else '`' + shown + '`'}"
        expected = exc.accepts or exc.expected
        before = lines[line - 1][: column - 1] if 1 <= line <= len(lines) else ""
        if _BINDER_BEFORE.search(before) or (
            tok.type in ("FORALL", "EXISTS", "COUNT") and "TEMPORAL_UNARY" in expected
        ):
            hint = (
                "quantifiers and counts are allowed in `define` only: name the state "
                "formula with `define` and use the name in the LTL formula"
            )
        elif tok.type in ("EQ", "EQ2", "NE", "LT", "LE", "GT", "GE") and (
            "TEMPORAL_BINARY" in expected
        ):
            hint = "comparisons are allowed in `define` only"
        elif tok.type == "TEMPORAL_UNARY" or tok.type == "TEMPORAL_BINARY":
            hint = (
                "the upper-case letters F G X U R W M are LTL operators here; "
                "write predicate names in lower case"
            )
        elif expected:
            hint = f"expected {_expected(expected)}"
    else:
        assert isinstance(exc, UnexpectedCharacters)
        char = exc.char
        message = f"unexpected character `{char}`"
        hint = _CHAR_HINTS.get(char)
        if hint is None and exc.allowed:
            hint = f"expected {_expected(exc.allowed)}"
    pos = SourcePos(file, line, column)
    return TaskSyntaxError(message, pos, source_line=line_at(lines, pos), hint=hint)


def _parse_statements(text: str, file: str) -> tuple[list[_Statement], _Builder]:
    builder = _Builder(file, text)
    try:
        tree = _lark().parse(text)
    except UnexpectedInput as exc:
        raise _syntax_error(exc, text, file) from None
    try:
        statements: list[_Statement] = builder.transform(tree)
    except VisitError as exc:
        if isinstance(exc.orig_exc, HrliError):
            raise exc.orig_exc from None
        raise
    return statements, builder


def _assemble(statements: list[_Statement], text: str, file: str) -> Task:
    """Statements → :class:`Task`, with the checks that need no domain."""
    lines = text.splitlines()

    def fail(message: str, pos: SourcePos, hint: str | None = None) -> NoReturn:
        raise TaskError(message, pos, source_line=line_at(lines, pos), hint=hint)

    rules: dict[str, list[OwnershipRule]] = {p: [] for p in PLAYERS}
    seen_players: set[str] = set()
    first: _Statement | None = None
    goals: dict[str, _Statement] = {}
    definitions: list[Definition] = []
    for st in statements:
        if st.kind == "players":
            assert st.player is not None
            rules[st.player].extend(st.value)
            seen_players.add(st.player)
        elif st.kind == "first":
            if first is not None:
                fail(
                    "`first` is given twice",
                    st.pos,
                    hint=f"the first `first` is at line {first.pos.line}",
                )
            first = st
        elif st.kind == "define":
            definitions.append(st.value)
        else:
            assert st.player is not None
            if st.player in goals:
                fail(
                    f"the {st.player}'s LTL formula is given twice",
                    st.pos,
                    hint=f"the first `{st.player}:` is at line {goals[st.player].pos.line}; "
                    "join the two with `&`",
                )
            goals[st.player] = st
    start = SourcePos(file, 1, 1)
    if "robot" not in seen_players:
        fail(
            "the task has no `players robot:` line",
            start,
            hint="list the robot's action schemas, e.g. `players robot: place-blue remove-blue`",
        )
    if "robot" not in goals:
        fail(
            "the task has no `robot:` formula",
            start,
            hint="add the robot's objective, e.g. `robot: G F goal`",
        )
    return Task(
        players=Players(tuple(rules["robot"]), tuple(rules["human"])),
        first=first.player if first is not None and first.player else "human",
        definitions=tuple(definitions),
        robot=goals["robot"].value,
        human=goals["human"].value if "human" in goals else None,
        file=file,
        pos=start,
    )


def parse_task_syntax(text: str, file: str = "<task>") -> Task:
    """Parse a task file without a domain: grammar and structure only.

    Checks what needs no domain (one ``first``, one formula per player, the
    ``players robot:`` line and the ``robot:`` formula).  The result is *not*
    checked against a domain: names are unresolved and MA-PDDL agent entries
    on ``players`` lines are still plain entries.  Use :func:`parse_task`.
    """
    statements, _ = _parse_statements(text, file)
    return _assemble(statements, text, file)


def parse_task(text: str, file: str, domain: Domain, problem: Problem) -> Task:
    """Parse ``text`` and check it against ``domain`` and ``problem``."""
    statements, builder = _parse_statements(text, file)
    task = _assemble(statements, text, file)
    return check(task, text, builder.where, domain, problem)


def load_task(path: str, domain: Domain, problem: Problem) -> Task:
    """Read, parse and check the task file at ``path``."""
    from hrli.textfile import read_source

    return load_task_text(read_source(path, "task file", TaskError), path, domain, problem)


def load_task_text(text: str, file: str, domain: Domain, problem: Problem) -> Task:
    """:func:`parse_task`, with input nested too deeply reported at its deepest point."""
    try:
        return parse_task(text, file, domain, problem)
    except RecursionError:
        from hrli.textfile import nesting_error

        raise nesting_error(text, file, "task", "#", TaskError) from None


def _clip(text: str) -> str:
    return text if len(text) <= 30 else f"{text[:20]}... ({len(text):,} digits)"
