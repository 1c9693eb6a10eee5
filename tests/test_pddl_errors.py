"""A catalogue of malformed PDDL inputs and the error each must produce.

Every case is a small edit of a valid blocks-world pair, written to files in
a temporary directory and loaded with :func:`load_pddl`, exactly as a user's
files would be.  Each case asserts the error class, the line and column (the
column is located in the input text itself, by the snippet that is wrong),
a message fragment and, where one applies, the hint.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import pytest

from hrli.compiler.pddl import load_pddl
from hrli.compiler.pddl_check import PDDLWarning
from hrli.errors import (
    HrliError,
    PDDLSemanticError,
    PDDLSyntaxError,
    SourceError,
    UnsupportedFeatureError,
)

DOMAIN = """\
(define (domain blocks)
  (:requirements :strips :typing :negative-preconditions :equality :action-costs)
  (:types block hand)
  (:constants table - block)
  (:predicates (on ?x - block ?y - block) (clear ?x - block)
               (holding ?h - hand ?x - block) (free ?h - hand))
  (:functions (total-cost) - number)
  (:action stack
    :parameters (?x - block ?y - block ?h - hand)
    :precondition (and (holding ?h ?x) (clear ?y) (not (on ?x ?y)) (not (= ?x ?y)))
    :effect (and (on ?x ?y) (not (holding ?h ?x)) (free ?h)
                 (increase (total-cost) 1))))
"""

PROBLEM = """\
(define (problem b3)
  (:domain blocks)
  (:objects a b c - block h1 - hand)
  (:init (on a b) (clear a) (free h1) (= (total-cost) 0))
  (:goal (and (on b a)))
  (:metric minimize (total-cost)))
"""


@dataclass(frozen=True)
class Case:
    """Replace ``old`` by ``new`` in the domain (or problem); expect an error at ``snippet``."""

    id: str
    old: str
    new: str
    error: type[HrliError]
    line: int
    snippet: str  # the error's column is where this text starts on ``line``
    message: str
    hint: str | None = None
    in_problem: bool = False
    occurrence: int = 1  # which occurrence of ``snippet`` on the line


CASES = [
    # ------------------------------------------------------------ syntax
    Case(
        "missing-paren-at-eof",
        "(increase (total-cost) 1))))",
        "(increase (total-cost) 1)))",
        PDDLSyntaxError,
        12,
        "",
        "unexpected end of file in domain 'blocks'",
        hint="a ')' is probably missing",
    ),
    Case(
        "misspelled-clause",
        ":effect (and",
        ":effekt (and",
        PDDLSyntaxError,
        11,
        ":effekt",
        "unexpected ':effekt' in action 'stack'",
        hint="did you mean ':effect'?",
    ),
    Case(
        "parameters-without-parens",
        ":parameters (?x - block ?y - block ?h - hand)",
        ":parameters ?x - block",
        PDDLSyntaxError,
        9,
        "?x",
        "unexpected '?x'",
        hint="expected '('",
    ),
    Case(
        "bad-character",
        "(clear ?y)",
        "(clear [?y])",
        PDDLSyntaxError,
        10,
        "[",
        "unexpected character '['",
    ),
    Case(
        "type-without-names",
        "(:objects a b c - block h1 - hand)",
        "(:objects - block)",
        PDDLSyntaxError,
        3,
        "block",
        "a type ('- type') must follow at least one name",
        in_problem=True,
    ),
    Case(
        "duplicate-init",
        "(:goal",
        "(:init (clear b))\n  (:goal",
        PDDLSyntaxError,
        5,
        ":init",
        "duplicate '(:init' section",
        hint="the first one is at line 4",
        in_problem=True,
    ),
    Case(
        "missing-predicate-name",
        "(clear ?y)",
        "(?y)",
        PDDLSyntaxError,
        10,
        "?y)",
        "unexpected '?y'",
    ),
    Case(
        "durative-action",
        "  (:action stack",
        "  (:durative-action stack",
        UnsupportedFeatureError,
        8,
        ":durative-action",
        "durative actions",
    ),
    Case(
        "unknown-requirement",
        ":action-costs)",
        ":action-costs :typng)",
        PDDLSemanticError,
        2,
        ":typng",
        "unknown requirement ':typng'",
        hint="did you mean ':typing'?",
    ),
    # ------------------------------------------------------------ undeclared names
    Case(
        "undeclared-type",
        "?h - hand)\n    :precondition",
        "?h - hnd)\n    :precondition",
        PDDLSemanticError,
        9,
        "hnd",
        "undeclared type 'hnd'",
        hint="did you mean 'hand'?",
    ),
    Case(
        "undeclared-predicate",
        "(clear ?y) (not",
        "(clr ?y) (not",
        PDDLSemanticError,
        10,
        "clr",
        "undeclared predicate 'clr'",
        hint="did you mean 'clear'?",
    ),
    Case(
        "free-variable",
        "(on ?x ?y) (not (holding",
        "(on ?x ?yy) (not (holding",
        PDDLSemanticError,
        11,
        "?yy",
        "free variable '?yy'",
        hint="did you mean '?y'?",
    ),
    Case(
        "undeclared-constant",
        "(clear ?y) (not",
        "(clear tabel) (not",
        PDDLSemanticError,
        10,
        "tabel",
        "undeclared constant 'tabel'",
        hint="did you mean 'table'?",
    ),
    Case(
        "undeclared-object-in-init",
        "(clear a)",
        "(clear d)",
        PDDLSemanticError,
        4,
        "d)",
        "undeclared constant or object 'd'",
        in_problem=True,
    ),
    Case(
        "undeclared-function",
        "(increase (total-cost) 1)",
        "(increase (total-costs) 1)",
        PDDLSemanticError,
        12,
        "total-costs",
        "undeclared function 'total-costs'",
        hint="did you mean 'total-cost'?",
    ),
    Case(
        "undeclared-predicate-in-goal",
        "(on b a)))",
        "(above b a)))",
        PDDLSemanticError,
        5,
        "above",
        "undeclared predicate 'above'",
        in_problem=True,
    ),
    # ------------------------------------------------------------ arity and types
    Case(
        "wrong-arity",
        "(holding ?h ?x) (clear",
        "(holding ?x) (clear",
        PDDLSemanticError,
        10,
        "holding",
        "predicate 'holding' takes 2 argument(s), 1 given",
        hint="declared as (holding ?h ?x)",
    ),
    Case(
        "wrong-arity-in-init",
        "(on a b)",
        "(on a b c)",
        PDDLSemanticError,
        4,
        "on",
        "predicate 'on' takes 2 argument(s), 3 given",
        in_problem=True,
    ),
    Case(
        "type-mismatch-in-init",
        "(free h1)",
        "(free a)",
        PDDLSemanticError,
        4,
        "a)",
        "'a' has type 'block', but argument '?h' of 'free' needs 'hand'",
        in_problem=True,
        occurrence=2,
    ),
    # ------------------------------------------------------------ duplicates
    Case(
        "duplicate-predicate",
        "(free ?h - hand))",
        "(free ?h - hand) (clear ?z))",
        PDDLSemanticError,
        6,
        "clear",
        "duplicate predicate 'clear'",
    ),
    Case(
        "duplicate-type",
        "(:types block hand)",
        "(:types block hand block)",
        PDDLSemanticError,
        3,
        "block)",
        "duplicate type 'block'",
        hint="the first declaration is at line 3",
    ),
    Case(
        "duplicate-action",
        "  (:action stack",
        "  (:action stack :parameters ())\n  (:action stack",
        PDDLSemanticError,
        9,
        "stack",
        "duplicate action 'stack'",
        hint="the first one is at line 8",
    ),
    Case(
        "duplicate-parameter",
        "?y - block ?h - hand)",
        "?x - block ?h - hand)",
        PDDLSemanticError,
        9,
        "?x - block ?h",
        "duplicate parameter of action 'stack' '?x'",
        occurrence=1,
    ),
    Case(
        "duplicate-object-other-type",
        "h1 - hand)",
        "h1 - hand a - hand)",
        PDDLSemanticError,
        3,
        "a - hand",
        "duplicate object 'a' with a different type",
        in_problem=True,
    ),
    Case(
        "duplicate-object",
        "h1 - hand)",
        "h1 - hand b - block)",
        PDDLSemanticError,
        3,
        "b - block)",
        "duplicate object 'b'",
        hint="the first declaration is at line 3",
        in_problem=True,
    ),
    Case(
        "object-repeats-constant",
        "h1 - hand)",
        "h1 - hand table - block)",
        PDDLSemanticError,
        3,
        "table",
        "object 'table' is already a constant of the domain",
        in_problem=True,
    ),
    # ------------------------------------------------------------ problem/domain mismatch
    Case(
        "domain-name-mismatch",
        "(:domain blocks)",
        "(:domain blockz)",
        PDDLSemanticError,
        2,
        "blockz",
        "problem 'b3' is for domain 'blockz', but the domain is 'blocks'",
        hint="write (:domain blocks)",
        in_problem=True,
    ),
    # ------------------------------------------------------------ other semantic errors
    Case(
        "type-cycle",
        "(:types block hand)",
        "(:types block - hand hand - block)",
        PDDLSemanticError,
        3,
        "block -",
        "type 'block' is its own supertype",
    ),
    Case(
        "object-fluent",
        "(:functions (total-cost) - number)",
        "(:functions (total-cost) - block)",
        PDDLSemanticError,
        7,
        "total-cost",
        "object fluents are not supported",
    ),
]


def _apply(case: Case) -> tuple[str, str]:
    domain, problem = DOMAIN, PROBLEM
    if case.in_problem:
        assert case.old in problem, case.id
        problem = problem.replace(case.old, case.new, 1)
    else:
        assert case.old in domain, case.id
        domain = domain.replace(case.old, case.new, 1)
    return domain, problem


def _column(text: str, line: int, snippet: str, occurrence: int) -> int:
    source = text.splitlines()[line - 1]
    if not snippet:  # end of file: one past the last character
        return len(source) + 1
    col = -1
    for _ in range(occurrence):
        col = source.index(snippet, col + 1)
    return col + 1


def _write(tmp_path: Path, domain: str, problem: str) -> tuple[str, str]:
    d, p = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    d.write_text(domain)
    p.write_text(problem)
    return str(d), str(p)


def test_the_unmodified_pair_loads_cleanly(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        domain, problem = load_pddl(*_write(tmp_path, DOMAIN, PROBLEM))
    assert (domain.name, problem.name, len(problem.init)) == ("blocks", "b3", 3)


def test_catalogue_is_large_enough() -> None:
    assert len(CASES) >= 20
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_malformed_input(case: Case, tmp_path: Path) -> None:
    domain, problem = _apply(case)
    d_path, p_path = _write(tmp_path, domain, problem)
    with pytest.raises(HrliError) as info:
        load_pddl(d_path, p_path)
    err = info.value
    assert type(err) is case.error, str(err)
    assert isinstance(err, SourceError)
    assert err.pos is not None
    text = problem if case.in_problem else domain
    assert err.pos.file == (p_path if case.in_problem else d_path)
    expected = (case.line, _column(text, case.line, case.snippet, case.occurrence))
    assert (err.pos.line, err.pos.column) == expected, str(err)
    assert case.message in err.message, str(err)
    if case.hint is not None:
        assert err.hint is not None and case.hint in err.hint, str(err)
    # The rendered message shows the offending line with a caret under the column.
    rendered = str(err).splitlines()
    assert rendered[0].startswith(f"{err.pos.file}:{expected[0]}:{expected[1]}: ")
    assert rendered[1].strip() == text.splitlines()[case.line - 1].strip()
    assert rendered[2].index("^") - 2 == expected[1] - 1


# ---------------------------------------------------------------- warnings (lenient flags)

# Every undeclared requirement is inferred with a warning (as Fast Downward does), and
# is an error under strict=True.
LENIENT = [
    (
        "when-without-conditional-effects",
        "(free ?h)\n",
        "(when (clear ?x) (free ?h))\n",
        11,
        "when",
        "'when' needs the requirement ':conditional-effects'",
    ),
    (
        "forall-effect-without-conditional-effects",
        "(free ?h)\n",
        "(forall (?b - block) (not (clear ?b)))\n",
        11,
        "forall",
        "'forall' in an effect needs the requirement ':conditional-effects'",
    ),
    (
        "numeric-comparison-without-fluents",
        "(clear ?y) (not",
        "(> (total-cost) 2) (not",
        10,
        ">",
        "a numeric comparison in a precondition needs the requirement ':numeric-fluents'",
    ),
    (
        "numeric-effect-without-fluents",
        "(increase (total-cost) 1)",
        "(assign (total-cost) 1)",
        12,
        "assign",
        "the numeric effect 'assign' needs the requirement ':numeric-fluents'",
    ),
    (
        "types-without-typing",
        " :typing",
        "",
        3,
        "block hand",
        "'(:types' needs the requirement ':typing'",
    ),
    (
        "not-without-negative-preconditions",
        " :negative-preconditions",
        "",
        10,
        "not (on",
        "'not' in a precondition needs the requirement ':negative-preconditions'",
    ),
    (
        "action-costs-without-flag",
        " :action-costs",
        "",
        7,
        "total-cost",
        "the function 'total-cost' needs the requirement ':action-costs'",
    ),
    (
        "equality-without-flag",
        " :equality",
        "",
        10,
        "=",
        "'=' in a precondition needs the requirement ':equality'",
    ),
]


@pytest.mark.parametrize(
    ("_id", "old", "new", "line", "snippet", "message"), LENIENT, ids=[c[0] for c in LENIENT]
)
def test_lenient_requirement_is_a_warning_and_strict_makes_it_an_error(
    _id: str, old: str, new: str, line: int, snippet: str, message: str, tmp_path: Path
) -> None:
    domain = DOMAIN.replace(old, new, 1)
    paths = _write(tmp_path, domain, PROBLEM)
    with pytest.warns(PDDLWarning) as record:
        load_pddl(*paths)
    column = _column(domain, line, snippet, 1)
    found = [w.message for w in record if isinstance(w.message, PDDLWarning)]
    assert any(
        message in w.message and (w.pos.line, w.pos.column) == (line, column) for w in found
    ), [str(w) for w in found]
    collected: list[PDDLWarning] = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing may leak to `warnings` with a callback
        load_pddl(*paths, on_warning=collected.append)
    assert [str(w) for w in collected] == [str(w) for w in found]
    with pytest.raises(PDDLSemanticError) as info:
        load_pddl(*paths, strict=True)
    assert message in info.value.message


# ---------------------------------------------------------------- file-level errors


def test_missing_file_names_the_file(tmp_path: Path) -> None:
    d, _ = _write(tmp_path, DOMAIN, PROBLEM)
    missing = str(tmp_path / "nope.pddl")
    with pytest.raises(HrliError, match="nope.pddl"):
        load_pddl(d, missing)


def test_two_domains_and_no_problem(tmp_path: Path) -> None:
    d, _ = _write(tmp_path, DOMAIN, PROBLEM)
    other = tmp_path / "other.pddl"
    other.write_text(DOMAIN)
    with pytest.raises(HrliError, match=r"found 2 domain\(s\) and 0 problem\(s\)"):
        load_pddl(d, str(other))


def test_files_in_either_order_and_one_combined_file(tmp_path: Path) -> None:
    d, p = _write(tmp_path, DOMAIN, PROBLEM)
    assert load_pddl(p, d) == load_pddl(d, p)
    both = tmp_path / "both.pddl"
    both.write_text(PROBLEM + "\n" + DOMAIN)
    assert load_pddl(str(both)) == load_pddl(d, p)


def test_empty_file(tmp_path: Path) -> None:
    d, _ = _write(tmp_path, DOMAIN, PROBLEM)
    empty = tmp_path / "empty.pddl"
    empty.write_text("\n\n")
    with pytest.raises(PDDLSyntaxError, match="the file is empty") as info:
        load_pddl(d, str(empty))
    assert info.value.pos is not None
    assert (info.value.pos.file, info.value.pos.line, info.value.pos.column) == (str(empty), 1, 1)


def test_undeclared_supertype_is_a_warning_with_suggestion(tmp_path: Path) -> None:
    domain = DOMAIN.replace("(:types block hand)", "(:types crane - hnd block hand)")
    paths = _write(tmp_path, domain, PROBLEM)
    collected: list[PDDLWarning] = []
    load_pddl(*paths, on_warning=collected.append)
    assert [(w.pos.line, w.pos.column, w.hint) for w in collected] == [
        (3, _column(domain, 3, "crane", 1), "did you mean 'hand'?")
    ]
    assert "type 'hnd' (the supertype of 'crane') is not declared" in collected[0].message
