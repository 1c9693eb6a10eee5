"""Unit tests of grammars/pddl.lark and its transformer, one class per rule family.

Expected models are written out by hand from the PDDL text of each case
(PDDL 3.1 BNF semantics), never taken from the parser's own output.
"""

from __future__ import annotations

import logging

import pytest
from lark import Lark
from lark import logger as lark_logger

from hrli.compiler.model import (
    Action,
    And,
    AndEffect,
    Atom,
    BinaryOp,
    Constant,
    DerivedPredicate,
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
    NumericFact,
    Or,
    Predicate,
    TypeDecl,
    TypedName,
    Variable,
    WhenEffect,
)
from hrli.compiler.pddl import parse_domain, parse_pddl, parse_problem
from hrli.errors import PDDLSemanticError, PDDLSyntaxError, UnsupportedFeatureError


def dom(body: str, name: str = "d") -> str:
    return f"(define (domain {name})\n{body}\n)"


def act(pre: str = "()", eff: str = "()", params: str = "") -> str:
    return dom(
        "(:predicates (p ?x) (q ?x ?y) (r))\n"
        f"(:action a :parameters ({params}) :precondition {pre} :effect {eff})"
    )


def pre_of(pre: str, params: str = "?x ?y") -> object:
    return parse_domain(act(pre=pre, params=params)).actions[0].precondition


def eff_of(eff: str, params: str = "?x ?y") -> object:
    return parse_domain(act(eff=eff, params=params)).actions[0].effect


X, Y = Variable("?x"), Variable("?y")


# ---------------------------------------------------------------- grammar build


def _conflicts(grammar: str, **options: object) -> list[str]:
    """Shift/reduce conflicts Lark resolves silently (it logs them at DEBUG)."""
    records: list[str] = []

    class Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record.getMessage())

    handler = Collect(level=logging.DEBUG)
    old_level = lark_logger.level
    lark_logger.addHandler(handler)
    lark_logger.setLevel(logging.DEBUG)
    try:
        if grammar.endswith(".lark"):
            Lark.open_from_package("hrli.grammars", grammar, ("",), **options)
        else:
            Lark(grammar, **options)
    finally:
        lark_logger.removeHandler(handler)
        lark_logger.setLevel(old_level)
    return [r for r in records if "conflict" in r.lower()]


class TestGrammarBuild:
    def test_conflict_detector_sees_a_known_conflict(self) -> None:
        # The dangling-else grammar has exactly one shift/reduce conflict.
        toy = """
            start: s
            s: "if" s "else" s | "if" s | "x"
            %ignore " "
        """
        assert _conflicts(toy, parser="lalr")

    def test_pddl_grammar_is_lalr_without_conflicts(self) -> None:
        found = _conflicts(
            "pddl.lark", parser="lalr", start=["domain", "problem", "pddl_file"], cache=False
        )
        assert found == []

    def test_grammar_is_built_once_per_process(self) -> None:
        from hrli.compiler.pddl import _parser

        assert _parser() is _parser()
        assert _parser()[0].options.parser == "lalr"

    def test_strict_mode(self) -> None:
        # Lark's strict mode (regex collisions between terminals) needs
        # interegular, which the dev extra installs.
        Lark.open_from_package(
            "hrli.grammars",
            "pddl.lark",
            ("",),
            parser="lalr",
            start=["domain", "problem", "pddl_file"],
            strict=True,
        )


# ---------------------------------------------------------------- domain header and sections


class TestDomainSections:
    def test_name_requirements_lowercased_and_deduplicated(self) -> None:
        d = parse_domain("(define (domain Blocks) (:requirements :STRIPS :typing :strips))")
        assert d.name == "blocks"
        assert d.requirements == (":strips", ":typing")

    def test_unknown_requirement_is_an_error_with_suggestion(self) -> None:
        with pytest.raises(PDDLSemanticError) as info:
            parse_domain("(define (domain d)\n  (:requirements :strips :conditional-effect))")
        err = info.value
        assert err.pos is not None
        assert (err.pos.line, err.pos.column) == (2, 26)
        assert err.hint == "did you mean ':conditional-effects'?"

    def test_types_typed_list_and_either(self) -> None:
        d = parse_domain(dom("(:types a b - c  c d - object  e - (either a d)  f)"))
        assert d.types == (
            TypeDecl("a", ("c",)),
            TypeDecl("b", ("c",)),
            TypeDecl("c", ("object",)),
            TypeDecl("d", ("object",)),
            TypeDecl("e", ("a", "d")),
            TypeDecl("f", ("object",)),
        )

    def test_constants(self) -> None:
        d = parse_domain(dom("(:types t) (:constants k1 k2 - t k3)"))
        assert d.constants == (TypedName("k1", ("t",)), TypedName("k2", ("t",)), TypedName("k3"))

    def test_predicates_with_typed_and_untyped_parameters(self) -> None:
        d = parse_domain(
            dom("(:predicates (on ?x ?y - block) (handempty) (at ?o ?l - (either a b)))")
        )
        assert d.predicates == (
            Predicate("on", (TypedName("?x", ("block",)), TypedName("?y", ("block",)))),
            Predicate("handempty", ()),
            Predicate("at", (TypedName("?o", ("a", "b")), TypedName("?l", ("a", "b")))),
        )
        assert [p.arity for p in d.predicates] == [2, 0, 2]

    def test_functions_typed_list(self) -> None:
        d = parse_domain(
            dom("(:functions (total-cost) - number (road-length ?a ?b - loc) (fuel ?t))")
        )
        assert d.functions == (
            FunctionDecl("total-cost", (), "number"),
            FunctionDecl(
                "road-length", (TypedName("?a", ("loc",)), TypedName("?b", ("loc",))), "number"
            ),
            FunctionDecl("fuel", (TypedName("?t"),), "number"),
        )

    def test_sections_in_any_order(self) -> None:
        d = parse_domain(dom("(:predicates (p)) (:types t) (:requirements :typing)"))
        assert d.requirements == (":typing",)
        assert d.types == (TypeDecl("t"),)

    def test_duplicate_section_is_an_error(self) -> None:
        with pytest.raises(PDDLSyntaxError, match=r"duplicate '\(:predicates' section"):
            parse_domain(dom("(:predicates (p))\n(:predicates (q))"))

    def test_comments_and_case_insensitive_keywords(self) -> None:
        text = """; a comment
        (DEFINE (DOMAIN Gripper) ; another
          (:REQUIREMENTS :STRIPS)
          (:PREDICATES (At ?B ?R))   ; trailing
          (:Action Move :Parameters (?B ?R) :Precondition (AND (At ?B ?R))
                        :Effect (AND (NOT (At ?B ?R)))))"""
        d = parse_domain(text)
        a = d.actions[0]
        assert (d.name, a.name) == ("gripper", "move")
        assert a.precondition == And((Atom("at", (Variable("?b"), Variable("?r"))),))
        assert a.effect == AndEffect((Literal(Atom("at", (Variable("?b"), Variable("?r"))), True),))

    def test_keyword_spellings_are_names_where_no_keyword_fits(self) -> None:
        # `and`, `domain`, `either` and `when` are ordinary names in these places.
        d = parse_domain(
            dom("(:types either when) (:constants and domain - when) (:predicates (not-at ?x))")
        )
        assert [t.name for t in d.types] == ["either", "when"]
        assert d.constants == (TypedName("and", ("when",)), TypedName("domain", ("when",)))


# ---------------------------------------------------------------- actions


class TestActions:
    def test_parameters_precondition_effect(self) -> None:
        d = parse_domain(act(pre="(p ?x)", eff="(not (p ?x))", params="?x - t ?y"))
        assert d.actions == (
            Action(
                "a",
                (TypedName("?x", ("t",)), TypedName("?y")),
                Atom("p", (X,)),
                Literal(Atom("p", (X,)), True),
            ),
        )

    def test_empty_and_missing_clauses_mean_true_and_no_effect(self) -> None:
        d = parse_domain(
            dom("(:predicates (p)) (:action a :parameters () :effect (p)) (:action b)")
        )
        a, b = d.actions
        assert a.precondition == And(()) and a.params == ()
        assert b.precondition == And(()) and b.effect == AndEffect(())
        assert pre_of("()") == And(())

    def test_ma_pddl_agent_clause(self) -> None:
        d = parse_domain(
            dom(
                "(:types robot cell) (:predicates (at ?r - robot ?c - cell))\n"
                "(:action move :agent ?r - robot :parameters (?c - cell)\n"
                "  :precondition () :effect (at ?r ?c))"
            )
        )
        a = d.actions[0]
        assert a.agent == TypedName("?r", ("robot",))
        assert a.params == (TypedName("?c", ("cell",)),)
        assert (a.agent.pos.line, a.agent.pos.column) == (3, 22)  # dom() adds a line

    def test_duplicate_clause_is_an_error(self) -> None:
        with pytest.raises(PDDLSyntaxError, match="two ':effect' clauses"):
            parse_domain(dom("(:predicates (p)) (:action a :effect (p) :effect (p))"))

    def test_position_of_action_is_its_name(self) -> None:
        d = parse_domain("(define (domain d)\n  (:action   fly :parameters ()))")
        assert (d.actions[0].pos.line, d.actions[0].pos.column) == (2, 14)


# ---------------------------------------------------------------- goal descriptions


class TestGoalDescriptions:
    def test_connectives(self) -> None:
        assert pre_of("(and (p ?x) (or (r) (not (q ?x ?y))))") == And(
            (Atom("p", (X,)), Or((Atom("r"), Not(Atom("q", (X, Y))))))
        )
        assert pre_of("(imply (p ?x) (r))") == Imply(Atom("p", (X,)), Atom("r"))

    def test_quantifiers(self) -> None:
        f = pre_of("(forall (?z - t) (exists (?w) (q ?z ?w)))", params="")
        assert f == Forall(
            (TypedName("?z", ("t",)),),
            Exists((TypedName("?w"),), Atom("q", (Variable("?z"), Variable("?w")))),
        )

    def test_equality_with_constants_and_variables(self) -> None:
        assert pre_of("(not (= ?x c1))") == Not(Equals(X, Constant("c1")))

    def test_numeric_comparison(self) -> None:
        f = pre_of("(and (>= (fuel ?x) 2.5) (= (+ (f) 1) (g)) (< 1 (f)))")
        assert f == And(
            (
                NumericComparison(">=", FunctionTerm("fuel", (X,)), Number(2.5)),
                NumericComparison(
                    "=", BinaryOp("+", FunctionTerm("f"), Number(1.0)), FunctionTerm("g")
                ),
                NumericComparison("<", Number(1.0), FunctionTerm("f")),
            )
        )

    def test_atom_positions_are_the_predicate_name(self) -> None:
        d = parse_domain(
            "(define (domain d)\n(:action a :parameters (?x)\n :precondition (and\n   (p ?x))))"
        )
        pre = d.actions[0].precondition
        assert isinstance(pre, And)
        atom = pre.args[0]
        assert isinstance(atom, Atom)
        assert (atom.pos.line, atom.pos.column) == (4, 5)
        assert (atom.args[0].pos.line, atom.args[0].pos.column) == (4, 7)

    def test_preferences_are_rejected(self) -> None:
        with pytest.raises(UnsupportedFeatureError, match="preferences") as info:
            pre_of("(preference p1 (p ?x))")
        assert info.value.pos is not None and info.value.pos.line == 3


# ---------------------------------------------------------------- effects


class TestEffects:
    def test_add_delete_forall_when(self) -> None:
        e = eff_of("(and (p ?x) (not (r)) (forall (?z) (when (p ?z) (not (q ?z ?x)))))")
        assert e == AndEffect(
            (
                Literal(Atom("p", (X,))),
                Literal(Atom("r"), True),
                ForallEffect(
                    (TypedName("?z"),),
                    WhenEffect(
                        Atom("p", (Variable("?z"),)),
                        Literal(Atom("q", (Variable("?z"), X)), True),
                    ),
                ),
            )
        )

    def test_numeric_effects(self) -> None:
        e = eff_of("(and (increase (total-cost) 3) (decrease (fuel ?x) (* 2 (dist ?x ?y))))")
        assert e == AndEffect(
            (
                NumericEffect("increase", FunctionTerm("total-cost"), Number(3.0)),
                NumericEffect(
                    "decrease",
                    FunctionTerm("fuel", (X,)),
                    BinaryOp("*", Number(2.0), FunctionTerm("dist", (X, Y))),
                ),
            )
        )

    def test_nary_plus_folds_left_and_unary_minus(self) -> None:
        e = eff_of("(assign (f) (+ 1 2 3))")
        assert e == NumericEffect(
            "assign",
            FunctionTerm("f"),
            BinaryOp("+", BinaryOp("+", Number(1.0), Number(2.0)), Number(3.0)),
        )
        e = eff_of("(scale-up (f) (- (g)))")
        assert e == NumericEffect(
            "scale-up", FunctionTerm("f"), BinaryOp("-", Number(0.0), FunctionTerm("g"))
        )

    def test_empty_effect(self) -> None:
        assert eff_of("()") == AndEffect(())
        assert eff_of("(and)") == AndEffect(())


# ---------------------------------------------------------------- derived predicates, unsupported


class TestDerivedAndUnsupported:
    def test_derived(self) -> None:
        d = parse_domain(dom("(:predicates (p ?x)) (:derived (q ?x - t) (not (p ?x)))"))
        assert d.derived == (
            DerivedPredicate(
                Predicate("q", (TypedName("?x", ("t",)),)), Not(Atom("p", (Variable("?x"),)))
            ),
        )

    @pytest.mark.parametrize(
        "section",
        ["(:predicates (p) (:private ?a - agent (q ?a)))", "(:constants c (:private a1 d))"],
    )
    def test_ma_pddl_private_blocks_are_rejected(self, section: str) -> None:
        with pytest.raises(UnsupportedFeatureError, match=r"\(:private") as info:
            parse_domain("(define (domain d)\n  " + section + ")")
        pos = info.value.pos
        assert pos is not None and pos.line == 2
        assert pos.column == 3 + section.index(":private")

    @pytest.mark.parametrize(
        ("section", "feature"),
        [
            (
                "(:durative-action a :parameters () :duration (= ?duration 1)"
                " :condition (at start (p)) :effect (at end (p)))",
                "durative actions",
            ),
            ("(:constraints (always (p)))", "constraints"),
            (
                "(:process fill :parameters () :precondition () :effect (increase (v) (* 2 1)))",
                "processes",
            ),
            ("(:event e :parameters () :precondition () :effect ())", "events"),
        ],
    )
    def test_unsupported_sections_name_the_feature(self, section: str, feature: str) -> None:
        with pytest.raises(UnsupportedFeatureError, match=feature) as info:
            parse_domain("(define (domain d)\n  (:predicates (p))\n  " + section + ")")
        pos = info.value.pos
        assert pos is not None and (pos.line, pos.column) == (3, 4)


# ---------------------------------------------------------------- problems and files


PROBLEM = """(define (problem P1) (:domain D)
  (:objects a b - block c)
  (:init (on a b) (clear a) (on a b) (not (clear b)) (= (total-cost) 0) (= (w a) 2.5))
  (:goal (and (on b a)))
  (:metric minimize (total-cost)))"""


class TestProblem:
    def test_problem_sections(self) -> None:
        p = parse_problem(PROBLEM)
        a, b = Constant("a"), Constant("b")
        assert (p.name, p.domain_name) == ("p1", "d")
        assert p.objects == (TypedName("a", ("block",)), TypedName("b", ("block",)), TypedName("c"))
        # A repeated fact is kept once; a negative literal adds nothing (closed world).
        assert p.init == (Atom("on", (a, b)), Atom("clear", (a,)))
        assert p.numeric_init == (
            NumericFact(FunctionTerm("total-cost"), 0.0),
            NumericFact(FunctionTerm("w", (a,)), 2.5),
        )
        assert p.goal == And((Atom("on", (b, a)),))
        assert p.metric == ("minimize", FunctionTerm("total-cost"))
        assert (p.domain_pos.line, p.domain_pos.column) == (1, 31)

    def test_metric_total_time_without_parentheses(self) -> None:
        p = parse_problem(
            "(define (problem p) (:domain d) (:init) (:goal (and)) (:metric maximize total-time))"
        )
        assert p.metric == ("maximize", FunctionTerm("total-time"))

    def test_missing_domain_reference(self) -> None:
        with pytest.raises(PDDLSyntaxError, match=r"no '\(:domain name\)'"):
            parse_problem("(define (problem p) (:init) (:goal (and)))")

    def test_constraints_in_problem_are_rejected(self) -> None:
        with pytest.raises(UnsupportedFeatureError, match="constraints"):
            parse_problem(
                "(define (problem p) (:domain d) (:init) (:goal (and)) (:constraints (p)))"
            )

    @pytest.mark.parametrize("order", ["domain-first", "problem-first"])
    def test_one_file_with_both_forms(self, order: str) -> None:
        d_text = dom("(:predicates (p))")
        p_text = "(define (problem q) (:domain d) (:init (p)) (:goal (p)))"
        text = d_text + "\n" + p_text if order == "domain-first" else p_text + "\n" + d_text
        items = parse_pddl(text)
        kinds = sorted(type(i).__name__ for i in items)
        assert kinds == ["Domain", "Problem"]
