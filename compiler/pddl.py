"""PDDL front end: text → the frozen model of :mod:`hrli.compiler.model`.

The grammar is ``grammars/pddl.lark`` (LALR(1), rule names after the PDDL 3.1
BNF of Kovacs, 2011).  The :class:`_Builder` below is handed to Lark as an
*embedded* transformer: every rule's callback runs when the LALR parser
reduces that rule, so no parse tree is ever materialised.  That halves the
parse time on the ~0.5 MB corpus domains compared with building a tree and
transforming it afterwards.

Positions: every model node carries the :class:`SourcePos` of the token that
identifies it — the predicate name of an atom, the keyword of ``(and …)``,
``(not …)`` or ``(forall …)``, the name of an action, object or parameter.
Names are lower-cased (PDDL is case-insensitive; McDermott et al. 1998, §2).

Public API::

    parse_domain(text, file="<domain>") -> Domain
    parse_problem(text, file="<problem>") -> Problem
    load_pddl(*paths) -> (Domain, Problem)      # parse + semantic checks

Syntax errors become :class:`PDDLSyntaxError` (file, line, column, the
offending line and an "expected …" hint); features hrli deliberately leaves
out (durative actions, constraints, preferences, PDDL+ processes/events)
become :class:`UnsupportedFeatureError` naming the feature.
"""

from __future__ import annotations

import re
import threading
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from lark import Lark, Token, Transformer
from lark.exceptions import (
    UnexpectedCharacters,
    UnexpectedEOF,
    UnexpectedInput,
    UnexpectedToken,
    VisitError,
)

from hrli.compiler.model import (
    NOWHERE,
    Action,
    And,
    AndEffect,
    Atom,
    BinaryOp,
    Constant,
    DerivedPredicate,
    Domain,
    Equals,
    Exists,
    Forall,
    ForallEffect,
    FunctionDecl,
    FunctionTerm,
    Imply,
    Literal,
    Not,
    Number,
    NumericComparison,
    NumericEffect,
    NumericExpr,
    NumericFact,
    Or,
    Predicate,
    Problem,
    TypeDecl,
    TypedName,
    Variable,
    WhenEffect,
)
from hrli.compiler.pddl_check import PDDLWarning, check
from hrli.errors import (
    HrliError,
    PDDLSemanticError,
    PDDLSyntaxError,
    SourceError,
    SourcePos,
    UnsupportedFeatureError,
    did_you_mean,
)

__all__ = [
    "KNOWN_REQUIREMENTS",
    "load_pddl",
    "parse_domain",
    "parse_problem",
    "parse_pddl",
]

#: Requirement flags of PDDL 1.2 (McDermott et al. 1998, §15), PDDL 2.1–3.1
#: and MA-PDDL (Kovacs 2012).  Declaring any of them is legal; which ones hrli
#: *supports* is a question of the features used, not of the flags declared.
KNOWN_REQUIREMENTS: frozenset[str] = frozenset(
    {
        ":strips",
        ":typing",
        ":negative-preconditions",
        ":disjunctive-preconditions",
        ":equality",
        ":existential-preconditions",
        ":universal-preconditions",
        ":quantified-preconditions",
        ":conditional-effects",
        ":adl",
        ":derived-predicates",
        ":action-costs",
        ":numeric-fluents",
        ":object-fluents",
        ":fluents",
        ":durative-actions",
        ":duration-inequalities",
        ":continuous-effects",
        ":timed-initial-literals",
        ":preferences",
        ":constraints",
        ":time",
        ":multi-agent",
        ":unfactored-privacy",
        ":factored-privacy",
        # PDDL 1.2 flags still seen in old benchmark files.
        ":domain-axioms",
        ":action-expansions",
        ":foreach-expansions",
        ":dag-expansions",
        ":subgoals-through-axioms",
        ":safety-constraints",
        ":expression-evaluation",
        ":open-world",
        ":true-negation",
        ":ucpop",
    }
)

# Sections that the grammar recognises only to reject them with a clear error.
_UNSUPPORTED_SECTIONS = {
    ":durative-action": "durative actions (PDDL 2.1 temporal planning)",
    ":constraints": "state-trajectory constraints (PDDL 3.0)",
    ":process": "processes (PDDL+)",
    ":event": "events (PDDL+)",
}


# --------------------------------------------------------------------------
# Intermediate values that exist only while a rule's parent is being built.


@dataclass(frozen=True, slots=True)
class _TypeSpec:
    """``- t`` or ``- (either t1 t2)`` inside a typed list."""

    names: tuple[str, ...]
    positions: tuple[SourcePos, ...]
    pos: SourcePos


@dataclass(frozen=True, slots=True)
class _Section:
    """A top-level section such as ``(:types …)``; ``kind`` is its keyword."""

    kind: str
    value: Any
    pos: SourcePos


def _lower(tok: Token) -> str:
    return str(tok).lower()


class _Builder(Transformer[Token, Any]):
    """Rule callbacks of ``pddl.lark``, run by the LALR parser on each reduction.

    One method per rule or alias; each receives the rule's non-filtered
    children (anonymous punctuation and section keywords are already gone).
    ``file`` and ``text`` are set by :func:`_parse` before every parse.
    """

    __visit_tokens__ = False  # no terminal callbacks: tokens stay plain Tokens

    def __init__(self) -> None:
        super().__init__(visit_tokens=False)
        self.file = "<pddl>"
        self.text = ""

    # -- helpers -----------------------------------------------------------

    def _p(self, tok: Token) -> SourcePos:
        return SourcePos(self.file, tok.line or 0, tok.column or 0)

    def _line(self, line: int) -> str | None:
        return _source_line(self.text, line)

    def _error(
        self, cls: type[SourceError], msg: str, pos: SourcePos, hint: str | None = None
    ) -> SourceError:
        return cls(msg, pos, source_line=self._line(pos.line), hint=hint)

    def _typed(self, items: Sequence[Token | _TypeSpec]) -> tuple[TypedName, ...]:
        """Group a flat ``n1 n2 - t n3`` list (PDDL 3.1 ``<typed list (x)>``)."""
        out: list[TypedName] = []
        pending: list[Token] = []
        for item in items:
            if isinstance(item, _TypeSpec):
                if not pending:
                    raise self._error(
                        PDDLSyntaxError,
                        "a type ('- type') must follow at least one name",
                        item.pos,
                    )
                for tok in pending:
                    out.append(TypedName(_lower(tok), item.names, self._p(tok), item.positions))
                pending = []
            else:
                pending.append(item)
        for tok in pending:
            out.append(TypedName(_lower(tok), ("object",), self._p(tok)))
        return tuple(out)

    # -- typed lists -------------------------------------------------------

    def typed_list_name(self, c: list[Any]) -> tuple[TypedName, ...]:
        return self._typed(c)

    def typed_list_variable(self, c: list[Any]) -> tuple[TypedName, ...]:
        return self._typed(c)

    def type_primitive(self, c: list[Token]) -> _TypeSpec:
        p = self._p(c[0])
        return _TypeSpec((_lower(c[0]),), (p,), p)

    def type_either(self, c: list[Token]) -> _TypeSpec:
        if len(c) == 1:
            raise self._error(PDDLSyntaxError, "'(either)' needs at least one type", self._p(c[0]))
        names = tuple(dict.fromkeys(_lower(t) for t in c[1:]))
        return _TypeSpec(names, tuple(self._p(t) for t in c[1:]), self._p(c[0]))

    # -- domain sections ---------------------------------------------------

    def require_def(self, c: list[Token]) -> _Section:
        keys: list[str] = []
        for tok in c[1:]:
            key = _lower(tok)
            if key not in KNOWN_REQUIREMENTS:
                raise self._error(
                    PDDLSemanticError,
                    f"unknown requirement '{tok}'",
                    self._p(tok),
                    hint=did_you_mean(key, KNOWN_REQUIREMENTS),
                )
            if key not in keys:
                keys.append(key)
        return _Section("requirements", tuple(keys), self._p(c[0]))

    def types_def(self, c: list[Any]) -> _Section:
        decls = tuple(TypeDecl(t.name, t.types, t.pos) for t in c[1])
        return _Section("types", decls, self._p(c[0]))

    def constants_def(self, c: list[Any]) -> _Section:
        return _Section("constants", c[1], self._p(c[0]))

    def predicates_def(self, c: list[Any]) -> _Section:
        return _Section("predicates", tuple(c[1:]), self._p(c[0]))

    def atomic_formula_skeleton(self, c: list[Any]) -> Predicate:
        return Predicate(_lower(c[0]), c[1], self._p(c[0]))

    def functions_def(self, c: list[Any]) -> _Section:
        return _Section("functions", c[1], self._p(c[0]))

    def atomic_function_skeleton(self, c: list[Any]) -> Predicate:
        return Predicate(_lower(c[0]), c[1], self._p(c[0]))

    def function_type(self, c: list[Token]) -> _TypeSpec:
        p = self._p(c[0])
        return _TypeSpec((_lower(c[0]),), (p,), p)

    def function_typed_list(self, c: list[Any]) -> tuple[FunctionDecl, ...]:
        # Like a typed list: skeletons followed by an optional `- number`.
        out: list[FunctionDecl] = []
        pending: list[Predicate] = []
        for item in c:
            if isinstance(item, _TypeSpec):
                if not pending:
                    raise self._error(
                        PDDLSyntaxError, "a function type must follow a function", item.pos
                    )
                out.extend(FunctionDecl(f.name, f.params, item.names[0], f.pos) for f in pending)
                pending = []
            else:
                pending.append(item)
        out.extend(FunctionDecl(f.name, f.params, "number", f.pos) for f in pending)
        return tuple(out)

    def _add_section(self, sections: dict[str, _Section], item: _Section) -> None:
        """Record a ``(:kind …)`` section of a domain or problem; a second one is an error."""
        if item.kind in sections:
            raise self._error(
                PDDLSyntaxError,
                f"duplicate '(:{item.kind}' section",
                item.pos,
                hint=f"the first one is at line {sections[item.kind].pos.line}",
            )
        sections[item.kind] = item

    def action_def(self, c: list[Any]) -> Action:
        name = c[1]
        clauses: dict[str, _Section] = {}
        for clause in c[2:]:
            if clause.kind in clauses:
                raise self._error(
                    PDDLSyntaxError,
                    f"action '{_lower(name)}' has two ':{clause.kind}' clauses",
                    clause.pos,
                )
            clauses[clause.kind] = clause
        params = clauses["parameters"].value if "parameters" in clauses else ()
        pre = clauses["precondition"].value if "precondition" in clauses else And(())
        eff = clauses["effect"].value if "effect" in clauses else AndEffect(())
        agent = clauses["agent"].value if "agent" in clauses else None
        return Action(_lower(name), params, pre, eff, agent, self._p(name))

    def parameters(self, c: list[Any]) -> _Section:
        return _Section("parameters", c[0], NOWHERE if not c[0] else c[0][0].pos)

    def agent_def(self, c: list[Any]) -> _Section:
        var = c[0]
        spec: _TypeSpec | None = c[1] if len(c) > 1 else None
        p = self._p(var)
        if spec is None:
            agent = TypedName(_lower(var), ("object",), p)
        else:
            agent = TypedName(_lower(var), spec.names, p, spec.positions)
        return _Section("agent", agent, p)

    def precondition(self, c: list[Any]) -> _Section:
        return _Section("precondition", c[0], c[0].pos)

    def effect_def(self, c: list[Any]) -> _Section:
        return _Section("effect", c[0], c[0].pos)

    def derived_def(self, c: list[Any]) -> DerivedPredicate:
        return DerivedPredicate(c[1], c[2], self._p(c[0]))

    def unsupported_def(self, c: list[Any]) -> None:
        tok = c[0]
        feature = _UNSUPPORTED_SECTIONS[_lower(tok)]
        raise self._error(
            UnsupportedFeatureError,
            f"'({tok}' : {feature} are not supported by hrli",
            self._p(tok),
            hint="hrli supports the classical fragment: STRIPS, typing, ADL, "
            "derived predicates and action-cost bookkeeping (docs/pddl.md)",
        )

    def private_block(self, c: list[Any]) -> None:
        raise self._error(
            UnsupportedFeatureError,
            "MA-PDDL private declarations '(:private …)' are not supported by hrli",
            self._p(c[0]),
            hint="declare the names publicly; ownership comes from the task file's "
            "players lines or an action's :agent clause",
        )

    def domain(self, c: list[Any]) -> Domain:
        name = c[0]
        sections: dict[str, _Section] = {}
        actions: list[Action] = []
        derived: list[DerivedPredicate] = []
        for item in c[1:]:
            if isinstance(item, Action):
                actions.append(item)
            elif isinstance(item, DerivedPredicate):
                derived.append(item)
            else:
                self._add_section(sections, item)

        def get(kind: str) -> Any:
            return sections[kind].value if kind in sections else ()

        return Domain(
            name=_lower(name),
            requirements=get("requirements"),
            types=get("types"),
            constants=get("constants"),
            predicates=get("predicates"),
            functions=get("functions"),
            actions=tuple(actions),
            derived=tuple(derived),
            pos=self._p(name),
        )

    # -- goal descriptions -------------------------------------------------

    def constant(self, c: list[Token]) -> Constant:
        return Constant(_lower(c[0]), self._p(c[0]))

    def variable(self, c: list[Token]) -> Variable:
        return Variable(_lower(c[0]), self._p(c[0]))

    def atomic_formula(self, c: list[Any]) -> Atom:
        return Atom(_lower(c[0]), tuple(c[1:]), self._p(c[0]))

    def gd_empty(self, c: list[Any]) -> And:
        return And(())

    def gd_and(self, c: list[Any]) -> And:
        return And(tuple(c[1:]), self._p(c[0]))

    def gd_or(self, c: list[Any]) -> Or:
        return Or(tuple(c[1:]), self._p(c[0]))

    def gd_not(self, c: list[Any]) -> Not:
        return Not(c[1], self._p(c[0]))

    def gd_imply(self, c: list[Any]) -> Imply:
        return Imply(c[1], c[2], self._p(c[0]))

    def gd_exists(self, c: list[Any]) -> Exists:
        return Exists(c[1], c[2], self._p(c[0]))

    def gd_forall(self, c: list[Any]) -> Forall:
        return Forall(c[1], c[2], self._p(c[0]))

    def gd_equals(self, c: list[Any]) -> Equals:
        return Equals(c[1], c[2], self._p(c[0]))

    def gd_preference(self, c: list[Any]) -> None:
        raise self._error(
            UnsupportedFeatureError,
            "preferences (PDDL 3.0) are not supported by hrli",
            self._p(c[0]),
        )

    def f_comp(self, c: list[Any]) -> NumericComparison:
        return NumericComparison(str(c[0]), c[1], c[2], self._p(c[0]))

    def f_number(self, c: list[Token]) -> Number:
        return Number(float(c[0]), self._p(c[0]))

    def f_head(self, c: list[Any]) -> FunctionTerm:
        return FunctionTerm(_lower(c[0]), tuple(c[1:]), self._p(c[0]))

    def f_nary(self, c: list[Any]) -> NumericExpr:
        # PDDL 3.1 allows (+ a b c …) and (* a b c …); fold to the left.
        op, pos = str(c[0]), self._p(c[0])
        expr: NumericExpr = c[1]
        for arg in c[2:]:
            expr = BinaryOp(op, expr, arg, pos)
        return expr

    def f_binary(self, c: list[Any]) -> BinaryOp:
        return BinaryOp(str(c[0]), c[1], c[2], self._p(c[0]))

    def f_negate(self, c: list[Any]) -> BinaryOp:
        # The model has no unary minus: (- e) is 0 - e.
        pos = self._p(c[0])
        return BinaryOp("-", Number(0.0, pos), c[1], pos)

    # -- effects -----------------------------------------------------------

    def eff_empty(self, c: list[Any]) -> AndEffect:
        return AndEffect(())

    def eff_and(self, c: list[Any]) -> AndEffect:
        return AndEffect(tuple(c[1:]), self._p(c[0]))

    def eff_forall(self, c: list[Any]) -> ForallEffect:
        return ForallEffect(c[1], c[2], self._p(c[0]))

    def eff_when(self, c: list[Any]) -> WhenEffect:
        return WhenEffect(c[1], c[2], self._p(c[0]))

    def eff_add(self, c: list[Atom]) -> Literal:
        return Literal(c[0], False, c[0].pos)

    def eff_del(self, c: list[Any]) -> Literal:
        return Literal(c[1], True, self._p(c[0]))

    def eff_numeric(self, c: list[Any]) -> NumericEffect:
        return NumericEffect(_lower(c[0]), c[1], c[2], self._p(c[0]))

    # -- problem -----------------------------------------------------------

    def problem_domain(self, c: list[Token]) -> _Section:
        return _Section("domain", (_lower(c[1]), self._p(c[1])), self._p(c[0]))

    def object_declaration(self, c: list[Any]) -> _Section:
        return _Section("objects", c[1], self._p(c[0]))

    def init_atom(self, c: list[Token]) -> Atom:
        p = self._p
        return Atom(_lower(c[0]), tuple([Constant(_lower(t), p(t)) for t in c[1:]]), p(c[0]))

    def init_not(self, c: list[Any]) -> None:
        # Closed-world assumption: a negative initial literal says nothing new.
        return None

    def init_numeric(self, c: list[Any]) -> NumericFact:
        atom: Atom = c[1]
        term = FunctionTerm(atom.predicate, atom.args, atom.pos)
        return NumericFact(term, float(c[2]), self._p(c[0]))

    def init(self, c: list[Any]) -> _Section:
        atoms: dict[Atom, None] = {}
        numeric: list[NumericFact] = []
        for el in c[1:]:
            if isinstance(el, Atom):
                # The initial state is a set: a repeated fact is kept once.
                atoms.setdefault(el, None)
            elif el is not None:
                numeric.append(el)
        return _Section("init", (tuple(atoms), tuple(numeric)), self._p(c[0]))

    def goal(self, c: list[Any]) -> _Section:
        return _Section("goal", c[1], self._p(c[0]))

    def metric_spec(self, c: list[Any]) -> _Section:
        return _Section("metric", (_lower(c[1]), c[2]), self._p(c[0]))

    def metric_name(self, c: list[Token]) -> FunctionTerm:
        # `total-time` written without parentheses.
        return FunctionTerm(_lower(c[0]), (), self._p(c[0]))

    def problem(self, c: list[Any]) -> Problem:
        name = c[0]
        sections: dict[str, _Section] = {}
        for item in c[1:]:
            self._add_section(sections, item)
        if "domain" not in sections:
            raise self._error(
                PDDLSyntaxError,
                f"problem '{_lower(name)}' has no '(:domain name)' section",
                self._p(name),
            )
        domain_name, domain_pos = sections["domain"].value
        init, numeric = sections["init"].value if "init" in sections else ((), ())
        return Problem(
            name=_lower(name),
            domain_name=domain_name,
            requirements=sections["requirements"].value if "requirements" in sections else (),
            objects=sections["objects"].value if "objects" in sections else (),
            init=init,
            numeric_init=numeric,
            goal=sections["goal"].value if "goal" in sections else And(()),
            metric=sections["metric"].value if "metric" in sections else None,
            pos=self._p(name),
            domain_pos=domain_pos,
        )

    def pddl_file(self, c: list[Any]) -> list[Domain | Problem]:
        return list(c)


# --------------------------------------------------------------------------
# The parser (built once per process; Lark caches the LALR tables on disk).


_START = ("domain", "problem", "pddl_file")
_LOCK = threading.Lock()


@lru_cache(maxsize=1)
def _parser() -> tuple[Lark, _Builder]:
    builder = _Builder()
    lark = Lark.open_from_package(
        "hrli.grammars",
        "pddl.lark",
        ("",),
        parser="lalr",
        lexer="contextual",
        start=list(_START),
        # Positions come from the tokens each callback receives: with an embedded
        # transformer no Tree is built, so propagate_positions would only add a
        # wrapper per reduction (13% of the parse time on the largest corpus file).
        propagate_positions=False,
        maybe_placeholders=False,
        transformer=builder,
        cache=True,
    )
    return lark, builder


def _source_line(text: str, line: int) -> str | None:
    if line < 1:
        return None
    lines = text.splitlines()
    return lines[line - 1] if line <= len(lines) else None


#: Longest name (or number) a PDDL file may use.  The templates file of
#: format version 1 repeats names on every edge (the action and its
#: arguments) and in every state (its atoms), so its size is a name's length
#: times the size of the game: a 100 KB object name made a 1.3 GB file of a
#: small game.  No planning benchmark comes near this limit (IPC names are
#: under 50 characters).
MAX_NAME_LENGTH = 256
_LONG_TOKEN = re.compile(r"[^\s();]{" + str(MAX_NAME_LENGTH + 1) + ",}")


def _check_token_lengths(text: str, file: str) -> None:
    for m in _LONG_TOKEN.finditer(text):
        line_start = text.rfind("\n", 0, m.start()) + 1
        if ";" in text[line_start : m.start()]:
            continue  # inside a comment
        line = text.count("\n", 0, m.start()) + 1
        raise PDDLSyntaxError(
            f"a name of {len(m.group()):,} characters; hrli's limit is {MAX_NAME_LENGTH}",
            SourcePos(file, line, m.start() - line_start + 1),
            source_line=_source_line(text, line),
            hint="names are repeated on every edge and state of the templates file; "
            "use a shorter name",
        )


def _parse(text: str, file: str, start: str) -> Any:
    _check_token_lengths(text, file)
    lark, builder = _parser()
    with _LOCK:  # the embedded transformer carries the file name of this parse
        builder.file, builder.text = file, text
        try:
            return lark.parse(text, start=start)
        except UnexpectedInput as exc:
            raise _syntax_error(exc, text, file, lark) from None
        except VisitError as exc:  # pragma: no cover - only for tree transformers
            if isinstance(exc.orig_exc, HrliError):
                raise exc.orig_exc from None
            raise
        finally:
            builder.text = ""


def parse_domain(text: str, file: str = "<domain>") -> Domain:
    """Parse the text of one ``(define (domain …) …)`` form."""
    result: Domain = _parse(text, file, "domain")
    return result


def parse_problem(text: str, file: str = "<problem>") -> Problem:
    """Parse the text of one ``(define (problem …) …)`` form."""
    result: Problem = _parse(text, file, "problem")
    return result


def parse_pddl(text: str, file: str = "<pddl>") -> list[Domain | Problem]:
    """Parse a file holding any sequence of domain and problem definitions."""
    result: list[Domain | Problem] = _parse(text, file, "pddl_file")
    return result


def _read(path: str) -> str:
    from hrli.textfile import read_source

    return read_source(path, "PDDL file", PDDLSyntaxError)


def load_pddl(
    *paths: str,
    strict: bool = False,
    on_warning: Callable[[PDDLWarning], None] | None = None,
) -> tuple[Domain, Problem]:
    """Read, parse and check a PDDL domain and problem.

    Accepts one file holding both ``define`` forms, or a domain file and a
    problem file in either order (each file's content decides what it is).
    See :func:`load_pddl_texts`; an unreadable file is an
    :class:`HrliError` naming the file.
    """
    if not 1 <= len(paths) <= 2:
        raise HrliError(
            f"expected a domain and a problem file (one or two paths), got {len(paths)}"
        )
    return load_pddl_texts(
        [(path, _read(path)) for path in dict.fromkeys(paths)],
        strict=strict,
        on_warning=on_warning,
    )


def load_pddl_texts(
    texts: Iterable[tuple[str, str]],
    *,
    strict: bool = False,
    on_warning: Callable[[PDDLWarning], None] | None = None,
) -> tuple[Domain, Problem]:
    """Parse and check a domain and a problem given as ``(name, text)`` pairs.

    One text may hold both ``define`` forms; ``name`` is what messages call
    the text (a path, or ``<domain>``).  Runs
    :func:`hrli.compiler.pddl_check.check` on the pair, which raises
    :class:`PDDLSemanticError` on the first error.  Sloppiness of the kind
    found in IPC files (docs/pddl.md) is reported as :class:`PDDLWarning`:
    to ``on_warning`` if given (a CLI prints ``str(warning)``), else through
    :mod:`warnings`; ``strict=True`` makes it an error.  Input nested too
    deeply to parse is a syntax error at its deepest point.
    """
    sources = dict(texts)
    try:
        return _load(sources, strict, on_warning)
    except RecursionError:
        from hrli.textfile import nesting_error

        # The deepest text is the one that was too deep to recurse through.
        path = max(sources, key=lambda p: _depth(sources[p]))
        raise nesting_error(sources[path], path, "PDDL", ";", PDDLSyntaxError) from None


def _depth(text: str) -> int:
    from hrli.textfile import deepest_nesting

    return deepest_nesting(text, ";")[1]


def _load(
    texts: dict[str, str],
    strict: bool,
    on_warning: Callable[[PDDLWarning], None] | None,
) -> tuple[Domain, Problem]:
    domains: list[tuple[Domain, str]] = []
    problems: list[tuple[Problem, str]] = []
    for path, text in texts.items():
        for item in parse_pddl(text, path):
            if isinstance(item, Domain):
                domains.append((item, path))
            else:
                problems.append((item, path))
    where = " and ".join(f"'{p}'" for p in texts)
    if len(domains) != 1 or len(problems) != 1:
        raise HrliError(
            f"{where} must hold exactly one domain and one problem "
            f"(found {len(domains)} domain(s) and {len(problems)} problem(s))"
        )
    domain, problem = domains[0][0], problems[0][0]
    for warning in check(domain, problem, sources=texts, strict=strict):
        if on_warning is not None:
            on_warning(warning)
        else:
            warnings.warn(warning, stacklevel=2)
    return domain, problem


# --------------------------------------------------------------------------
# Syntax errors


# How an expected terminal is spelled in a hint.
_TERMINAL_WORDS = {
    "NAME": "a name",
    "VARIABLE": "a variable (?x)",
    "NUMBER": "a number",
    "REQUIRE_KEY": "a requirement (:strips, :typing, …)",
    "$END": "end of file",
}

# Constructs that name the innermost open context of an error ("in action 'move'").
_CONTEXT = re.compile(
    r"\(\s*(?:define\s*\(\s*(domain|problem)|(:action|:derived|:predicates|:types|:constants|"
    r":objects|:init|:goal|:functions|:requirements|:metric))\b\s*([^\s()]*)",
    re.IGNORECASE,
)
_PARENS = re.compile(r"[()]|;[^\n]*")


def _describe(name: str, lark: Lark) -> str:
    if name in _TERMINAL_WORDS:
        return _TERMINAL_WORDS[name]
    try:
        pattern = lark.get_terminal(name).pattern
    except KeyError:
        return name
    if pattern.type == "str":
        return f"'{pattern.value}'"
    return name.lower()


def _expected_hint(expected: Iterable[str], lark: Lark, got: str | None = None) -> str | None:
    """``expected ':effect' or ')'``, plus the keyword nearest to ``got``."""
    words = sorted({_describe(n, lark) for n in expected})
    if not words:
        return None
    keywords = [w.strip("'") for w in words if w.startswith("'")]
    near = did_you_mean(got.lower(), keywords) if got else None
    if len(words) > 8:
        words = words[:8] + ["…"]
    text = (
        f"expected {words[0]}"
        if len(words) == 1
        else ("expected " + ", ".join(words[:-1]) + " or " + words[-1])
    )
    return text + (f"; {near}" if near else "")


def _breadcrumb(text: str, offset: int) -> str:
    """`` in action 'stack'``: the innermost context still open at ``offset``."""
    offset = max(0, min(offset, len(text)))
    starts = {m.start(): m for m in _CONTEXT.finditer(text, 0, offset)}
    if not starts:
        return ""
    open_parens: list[int] = []
    for m in _PARENS.finditer(text, 0, offset):
        if m.group() == "(":
            open_parens.append(m.start())
        elif m.group() == ")" and open_parens:
            open_parens.pop()
    for start in reversed(open_parens):
        found = starts.get(start)
        if found is None:
            continue
        kind = (found.group(1) or found.group(2)).lower()
        name = found.group(3).lower()
        if kind == ":action":
            return f" in action '{name}'"
        if kind == ":derived":
            return " in a derived predicate"
        if kind in ("domain", "problem"):
            return f" in {kind} '{name}'" if name else f" in the {kind}"
        return f" in ({kind}"
    return ""


def _end_position(text: str) -> tuple[int, int]:
    """Just after the last non-blank character: where the missing text belongs."""
    body = text.rstrip()
    line = body.count("\n") + 1
    column = len(body) - (body.rfind("\n") + 1) + 1
    return line, column


def _syntax_error(exc: UnexpectedInput, text: str, file: str, lark: Lark) -> PDDLSyntaxError:
    line, column = exc.line, exc.column
    offset = exc.pos_in_stream if exc.pos_in_stream is not None else len(text)
    at_end = isinstance(exc, UnexpectedToken) and exc.token.type == "$END"
    hint: str | None
    if at_end or isinstance(exc, UnexpectedEOF):
        line, column = _end_position(text)
        offset = len(text)
        expected = set(getattr(exc, "expected", None) or getattr(exc, "accepts", None) or ())
        if not text.strip():
            msg, hint = "the file is empty (no PDDL definition)", "expected '(define …)'"
        else:
            msg = "unexpected end of file" + _breadcrumb(text, offset)
            hint = _expected_hint(expected, lark)
            if "RPAR" in expected:
                missing = "a ')' is probably missing"
                hint = missing if expected == {"RPAR"} else f"{hint} ({missing})"
    elif isinstance(exc, UnexpectedToken):
        tok = exc.token
        shown = str(tok) if len(str(tok)) <= 30 else str(tok)[:27] + "..."
        msg = f"unexpected '{shown}'" + _breadcrumb(text, offset)
        hint = _expected_hint(exc.accepts or exc.expected, lark, str(tok))
    elif isinstance(exc, UnexpectedCharacters):
        char = text[offset] if 0 <= offset < len(text) else "?"
        msg = f"unexpected character '{char}'" + _breadcrumb(text, offset)
        hint = _expected_hint(exc.allowed, lark)
    else:  # pragma: no cover - Lark has no other UnexpectedInput subclasses
        msg, hint = str(exc), None
    if line is None or line < 1:
        line, column = _end_position(text)
    pos = SourcePos(file, line, column)
    return PDDLSyntaxError(msg, pos, source_line=_source_line(text, line), hint=hint)
