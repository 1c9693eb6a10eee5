"""model → PDDL text → model is the identity (positions excluded from equality).

Two sources of models: hypothesis-generated domains and problems covering
every node type of :mod:`hrli.compiler.model` that the PDDL parser builds,
and every file of the IPC corpus.
"""

from __future__ import annotations

import math

import corpus
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrli.compiler.model import (
    Action,
    And,
    AndEffect,
    Atom,
    BinaryOp,
    Constant,
    DerivedPredicate,
    Domain,
    Effect,
    Equals,
    Exists,
    Forall,
    ForallEffect,
    Formula,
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
    Term,
    TypeDecl,
    TypedName,
    Variable,
    WhenEffect,
)
from hrli.compiler.pddl import KNOWN_REQUIREMENTS, parse_domain, parse_problem
from hrli.compiler.pddl_writer import write_domain, write_problem

# Words that open a formula or an effect: as a predicate or function name they
# would be read as the keyword (PDDL reserves them, too).
RESERVED = {
    "and",
    "or",
    "not",
    "imply",
    "exists",
    "forall",
    "when",
    "preference",
    "either",
    "increase",
    "decrease",
    "assign",
    "scale-up",
    "scale-down",
    "object",
    "number",
}

names = st.from_regex(r"[a-z][a-z0-9_-]{0,5}", fullmatch=True).filter(lambda s: s not in RESERVED)
variables = names.map(lambda s: "?" + s)
types = st.one_of(
    st.just(("object",)),
    st.tuples(names),
    st.lists(names, min_size=2, max_size=3, unique=True).map(tuple),
)
terms: st.SearchStrategy[Term] = st.one_of(names.map(Constant), variables.map(Variable))


def typed(
    base: st.SearchStrategy[str], max_size: int = 4
) -> st.SearchStrategy[tuple[TypedName, ...]]:
    return st.lists(st.builds(TypedName, base, types), max_size=max_size).map(tuple)


atoms = st.builds(Atom, names, st.lists(terms, max_size=3).map(tuple))
numbers = st.floats(allow_nan=False, allow_infinity=False, width=64).map(Number)
fterms = st.builds(FunctionTerm, names, st.lists(terms, max_size=2).map(tuple))
nexprs: st.SearchStrategy[NumericExpr] = st.recursive(
    st.one_of(numbers, fterms),
    lambda inner: st.builds(BinaryOp, st.sampled_from("+-*/"), inner, inner),
    max_leaves=4,
)


def _formulas(inner: st.SearchStrategy[Formula]) -> st.SearchStrategy[Formula]:
    seq = st.lists(inner, max_size=3).map(tuple)
    return st.one_of(
        st.builds(And, seq),
        st.builds(Or, seq),
        st.builds(Not, inner),
        st.builds(Imply, inner, inner),
        st.builds(Exists, typed(variables, 2), inner),
        st.builds(Forall, typed(variables, 2), inner),
    )


formulas: st.SearchStrategy[Formula] = st.recursive(
    st.one_of(
        atoms,
        st.builds(Equals, terms, terms),
        st.builds(NumericComparison, st.sampled_from(["<", "<=", ">", ">=", "="]), nexprs, nexprs),
    ),
    _formulas,
    max_leaves=8,
)

literals = st.builds(Literal, atoms, st.booleans())
numeric_effects = st.builds(
    NumericEffect,
    st.sampled_from(["increase", "decrease", "assign", "scale-up", "scale-down"]),
    fterms,
    nexprs,
)
effects: st.SearchStrategy[Effect] = st.recursive(
    st.one_of(literals, numeric_effects),
    lambda inner: st.one_of(
        st.builds(AndEffect, st.lists(inner, max_size=3).map(tuple)),
        st.builds(ForallEffect, typed(variables, 2), inner),
        st.builds(WhenEffect, formulas, inner),
    ),
    max_leaves=6,
)

actions = st.builds(
    Action,
    names,
    typed(variables),
    formulas,
    effects,
    st.one_of(st.none(), st.builds(TypedName, variables, types)),
)
predicates = st.builds(Predicate, names, typed(variables, 3))
requirements = st.lists(st.sampled_from(sorted(KNOWN_REQUIREMENTS)), max_size=4, unique=True).map(
    tuple
)
domains = st.builds(
    Domain,
    name=names,
    requirements=requirements,
    types=st.lists(st.builds(TypeDecl, names, types), max_size=4).map(tuple),
    constants=typed(names),
    predicates=st.lists(predicates, max_size=4).map(tuple),
    functions=st.lists(
        st.builds(FunctionDecl, names, typed(variables, 2), st.sampled_from(["number", "t"])),
        max_size=3,
    ).map(tuple),
    actions=st.lists(actions, max_size=3).map(tuple),
    derived=st.lists(st.builds(DerivedPredicate, predicates, formulas), max_size=2).map(tuple),
)

ground_atoms = st.builds(Atom, names, st.lists(names.map(Constant), max_size=3).map(tuple))
problems = st.builds(
    Problem,
    name=names,
    domain_name=names,
    requirements=requirements,
    objects=typed(names, 6),
    # :init is a set: the parser keeps a repeated fact once.
    init=st.lists(ground_atoms, max_size=6, unique=True).map(tuple),
    numeric_init=st.lists(
        st.builds(
            NumericFact,
            st.builds(FunctionTerm, names, st.lists(names.map(Constant), max_size=2).map(tuple)),
            st.floats(allow_nan=False, allow_infinity=False),
        ),
        max_size=3,
    ).map(tuple),
    goal=formulas,
    metric=st.one_of(st.none(), st.tuples(st.sampled_from(["minimize", "maximize"]), nexprs)),
)

# Generated domains are large trees; 60 of them already reach every node type
# many times over, and keep the file within its time budget.
SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@settings(SETTINGS, max_examples=60)
@given(domains)
def test_domain_roundtrip(domain: Domain) -> None:
    text = write_domain(domain)
    assert parse_domain(text) == domain, text


@SETTINGS
@given(problems)
def test_problem_roundtrip(problem: Problem) -> None:
    text = write_problem(problem)
    assert parse_problem(text) == problem, text


def test_roundtrip_detects_a_difference() -> None:
    # The property can fail: a writer that dropped a negation would be caught.
    d = Domain("d", actions=(Action("a", (), Not(Atom("p")), Literal(Atom("p"), True)),))
    broken = write_domain(d).replace("(not (p))", "(p)")
    assert parse_domain(broken) != d


def test_numbers_survive_exactly() -> None:
    for value in (0.1, -2.5, 1e-20, 1e16, 123456789.125, math.pi):
        p = Problem("p", "d", numeric_init=(NumericFact(FunctionTerm("f"), value),))
        assert parse_problem(write_problem(p)).numeric_init[0].value == value


# ---------------------------------------------------------------- the corpus

CORPUS = corpus.PDDL


def _files() -> list[tuple[str, str]]:
    """Every file of the pairs this run checks (tests/corpus.py: a subset, or all)."""
    entries = corpus.pairs()
    files = {(e["domain"], "domain") for e in entries} | {
        (e["problem"], "problem") for e in entries
    }
    return sorted(files)


FILES = _files()


@pytest.mark.parametrize(("path", "kind"), FILES, ids=[f for f, _ in FILES])
def test_corpus_file_roundtrip(path: str, kind: str) -> None:
    text = (CORPUS / path).read_text()
    if kind == "domain":
        domain = parse_domain(text, path)
        assert parse_domain(write_domain(domain)) == domain
    else:
        problem = parse_problem(text, path)
        assert parse_problem(write_problem(problem)) == problem
