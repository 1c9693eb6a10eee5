"""The task grammar, rule family by rule family (grammars/task.lark).

LTL precedence is checked against Spot itself: every formula is parsed by
hrli, printed fully parenthesised, and compared with Spot's parse of the
original text (``spot.formula(text) == spot.formula(ours)``).
"""

from __future__ import annotations

import pytest
import spot
from lark import Lark
from lark.exceptions import GrammarError
from lark.parsers.lalr_analysis import LALR_Analyzer
from task_fixtures import letters

from hrli.compiler.ltl_text import to_spot
from hrli.compiler.model import (
    LBinary,
    LConst,
    LProp,
    LUnary,
    OwnershipRule,
    TAtom,
    TBinary,
    TConst,
    TCount,
    TEquals,
    TFormula,
    TNot,
    TQuantifier,
)
from hrli.compiler.task import _lark, parse_task, parse_task_syntax
from hrli.compiler.task_query import propositions

HEADER = "players robot: go\nplayers human: stay\n"


def robot_formula(text: str):  # noqa: ANN201 - test helper
    domain, problem = letters()
    task = parse_task(HEADER + f"robot: {text}\n", "<t>", domain, problem)
    assert task.robot is not None
    return task.robot


def definition(text: str) -> TFormula:
    task = parse_task_syntax(HEADER + f"define d := {text}\nrobot: d\n")
    return task.definitions[0].body


# ---------------------------------------------------------------- the grammar itself


def _strict_lalr(grammar_lark: Lark) -> None:
    LALR_Analyzer(grammar_lark.parser.parser_conf, strict=True).compute_lalr()


def test_grammar_is_conflict_free_lalr() -> None:
    # strict=True turns any shift/reduce conflict into an error (lark resolves
    # them silently otherwise); lark's own strict mode needs `interegular`.
    _strict_lalr(_lark())


def test_conflict_check_can_fail() -> None:
    ambiguous = Lark('start: e\ne: e "+" e | "x"', parser="lalr")
    with pytest.raises(GrammarError):
        _strict_lalr(ambiguous)


# ---------------------------------------------------------------- LTL precedence vs Spot

SPOT_CASES = [
    "G F a & b",
    "a | b & c",
    "a & b | c & d",
    "a -> b -> c",
    "a <-> b -> c",
    "a -> b <-> c",
    "a <-> b <-> c",
    "a xor b | c",
    "a | b xor c",
    "a xor b & c",
    "a & b xor c",
    "a xor b xor c",
    "a xor b -> c",
    "a U b U c",
    "a U b R c",
    "a R b W c M d",
    "a & b U c",
    "a U b & c",
    "!a U b",
    "F a U b",
    "X a U b",
    "a U !b",
    "G a -> F b",
    "! a & b",
    "!F a",
    "F !a U b",
    "X X a",
    "GF a",
    "FG a | GF b",
    "XF a",
    "G (a -> X (b U c))",
    "a U (b -> c) W d",
    "true U a",
    "a & false",
    "G F (a & b) -> G F c | F G d",
    "(a U b) U c",
    "a M b U c R d",
    "!(a <-> b) xor c & d U e",
    "F goal & G first",
]


@pytest.mark.parametrize("text", SPOT_CASES)
def test_ltl_precedence_matches_spot(text: str) -> None:
    ours = to_spot(
        robot_formula(text), rename={n: n for n in "abcdef"} | {"goal": "goal", "first": "first"}
    )
    assert spot.formula(ours) == spot.formula(text), (text, ours)


def test_spot_comparison_discriminates() -> None:
    # The check above can fail: a wrong association is a different formula to Spot.
    assert spot.formula("(a U b) U c") != spot.formula("a U (b U c)")
    assert spot.formula("(a | b) & c") != spot.formula("a | (b & c)")


def test_ltl_tree_shapes() -> None:
    f = robot_formula("G F a & b")
    assert f == LBinary("&", LUnary("G", LUnary("F", LProp(TAtom("a")))), LProp(TAtom("b")))
    f = robot_formula("a U b U c")
    assert f == LBinary("U", LProp(TAtom("a")), LBinary("U", LProp(TAtom("b")), LProp(TAtom("c"))))
    assert robot_formula("true") == LConst(True)


def test_unary_run_positions() -> None:
    f = robot_formula("GF a")
    assert isinstance(f, LUnary) and isinstance(f.arg, LUnary)
    assert (f.pos.line, f.pos.column, f.arg.pos.column) == (3, 8, 9)


# ---------------------------------------------------------------- lexing of names and keywords


def test_lower_case_operator_letters_are_names() -> None:
    # `f` and `goal`/`first` are predicates of the letters domain.
    f = robot_formula("F f & G goal U first")
    assert f == LBinary(
        "&",
        LUnary("F", LProp(TAtom("f"))),
        LBinary("U", LUnary("G", LProp(TAtom("goal"))), LProp(TAtom("first"))),
    )


def test_operator_letters_are_names_outside_ltl() -> None:
    # In a definition body there are no temporal operators: `F` is the name f.
    body = definition("F & X")
    assert body == TBinary("&", TAtom("f"), TAtom("x"))


def test_names_are_case_insensitive() -> None:
    body = definition("P(O1) | Goal")
    assert body == TBinary("|", TAtom("p", ("o1",)), TAtom("goal"))


def test_glued_operator_run_is_one_name() -> None:
    # Spot would read GFa as G F a; here it is the single name `gfa`.
    task = parse_task_syntax(HEADER + "robot: GFa\n")
    assert task.robot == LProp(TAtom("gfa"))


def test_hyphen_names_and_arrow() -> None:
    body = definition("place-blue->x")
    assert body == TBinary("->", TAtom("place-blue"), TAtom("x"))


# ---------------------------------------------------------------- statements


def test_players_entries() -> None:
    task = parse_task_syntax(
        "players robot: place-blue move(robot, ...) wait(_, robot) noop()\n"
        "players human: move(human, _, k2)\n"
        "players robot: extra\n"
        "robot: a\n"
    )
    assert task.players.robot == (
        OwnershipRule("place-blue"),
        OwnershipRule("move", ("robot",), True),
        OwnershipRule("wait", ("_", "robot"), False),
        OwnershipRule("noop", (), False),
        OwnershipRule("extra"),
    )
    assert task.players.human == (OwnershipRule("move", ("human", "_", "k2"), False),)
    assert task.players.robot[1].pos.column == 27


def test_rest_only_pattern() -> None:
    task = parse_task_syntax("players robot: move(...)\nrobot: a\n")
    assert task.players.robot == (OwnershipRule("move", (), True),)


def test_first_defaults_to_human() -> None:
    assert parse_task_syntax("players robot: go\nrobot: a\n").first == "human"
    assert parse_task_syntax("first robot\nplayers robot: go\nrobot: a\n").first == "robot"


def test_statements_span_lines_and_comments() -> None:
    task = parse_task_syntax(
        "# the robot's part\n"
        "players robot: go   # all of it\n"
        "define big(x) :=\n"
        "    p(x) &\n"
        "    q(x)\n"
        "robot: G F\n"
        "   a  # done\n"
        "human: F b\n"
    )
    assert task.definitions[0].params == ("x",)
    assert task.definitions[0].body == TBinary("&", TAtom("p", ("x",)), TAtom("q", ("x",)))
    assert task.robot == LUnary("G", LUnary("F", LProp(TAtom("a"))))
    assert task.human == LUnary("F", LProp(TAtom("b")))
    assert task.definitions[0].pos.line == 3


def test_definition_forms() -> None:
    task = parse_task_syntax(
        "players robot: go\ndefine a0 := true\ndefine a1() := false\ndefine a2(x, y) := r(x, y)\n"
        "robot: a0\n"
    )
    assert [(d.name, d.params) for d in task.definitions] == [
        ("a0", ()),
        ("a1", ()),
        ("a2", ("x", "y")),
    ]
    assert task.definitions[0].body == TConst(True)


# ---------------------------------------------------------------- state formulas


STATE_CASES = [
    "a | b & c",
    "a -> b <-> c",
    "a xor b | c",
    "a & b xor c",
    "!a & b",
    "!(a | b) -> c xor d",
    "a <-> b -> c | d & !e",
]


@pytest.mark.parametrize("text", STATE_CASES)
def test_state_precedence_matches_spot_boolean(text: str) -> None:
    def show(f: TFormula) -> str:
        if isinstance(f, TAtom):
            return f.name
        if isinstance(f, TNot):
            return f"!({show(f.arg)})"
        assert isinstance(f, TBinary)
        return f"({show(f.left)}) {f.op} ({show(f.right)})"

    assert spot.formula(show(definition(text))) == spot.formula(text)


def test_binders_extend_right() -> None:
    body = definition("forall a, b in t: r(a, b) -> !(p(a) & p(b))")
    assert body == TQuantifier(
        "forall",
        ("a", "b"),
        "t",
        TBinary(
            "->", TAtom("r", ("a", "b")), TNot(TBinary("&", TAtom("p", ("a",)), TAtom("p", ("b",))))
        ),
    )
    body = definition("a -> exists x in t: p(x) | q(x)")
    assert body == TBinary(
        "->",
        TAtom("a"),
        TQuantifier("exists", ("x",), "t", TBinary("|", TAtom("p", ("x",)), TAtom("q", ("x",)))),
    )
    body = definition("!exists x in t: p(x) & q(x)")
    assert body == TNot(
        TQuantifier("exists", ("x",), "t", TBinary("&", TAtom("p", ("x",)), TAtom("q", ("x",))))
    )
    body = definition("(exists x in t: p(x)) & a")
    assert body == TBinary("&", TQuantifier("exists", ("x",), "t", TAtom("p", ("x",))), TAtom("a"))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("count c in t: p(c) >= 4", TCount("c", "t", TAtom("p", ("c",)), ">=", 4)),
        # the comparison closes the whole body, not just the last atom
        (
            "count c in t: p(c) | q(c) = 2",
            TCount("c", "t", TBinary("|", TAtom("p", ("c",)), TAtom("q", ("c",))), "=", 2),
        ),
        ("count c in t: !p(c) == 0", TCount("c", "t", TNot(TAtom("p", ("c",))), "=", 0)),
        ("count c in t: a != 1", TCount("c", "t", TAtom("a"), "!=", 1)),
        (
            "count c in t: exists y in t: r(c, y) < 3",
            TCount("c", "t", TQuantifier("exists", ("y",), "t", TAtom("r", ("c", "y"))), "<", 3),
        ),
        (
            "count c in t: (p(c) | a) > 1",
            TCount("c", "t", TBinary("|", TAtom("p", ("c",)), TAtom("a")), ">", 1),
        ),
        (
            "count c in t: c = o1 <= 1",
            TCount("c", "t", TEquals("c", "o1"), "<=", 1),
        ),
        (
            "a & (count c in t: p(c) >= 1)",
            TBinary("&", TAtom("a"), TCount("c", "t", TAtom("p", ("c",)), ">=", 1)),
        ),
    ],
)
def test_count(text: str, expected: TFormula) -> None:
    assert definition(text) == expected


def test_equality() -> None:
    body = definition("forall x, y in t: x = y | x != y & x == o1")
    assert body == TQuantifier(
        "forall",
        ("x", "y"),
        "t",
        TBinary(
            "|",
            TEquals("x", "y"),
            TBinary("&", TEquals("x", "y", negated=True), TEquals("x", "o1")),
        ),
    )
    assert definition("!x = y") == TNot(TEquals("x", "y"))


# ---------------------------------------------------------------- propositions


def test_propositions_order_and_names() -> None:
    domain, problem = letters()
    task = parse_task(
        HEADER
        + "define both(x) := p(x) & q(x)\n"
        + "robot: G F (b & p(o2)) U both(o1) | b\n"
        + "human: F (r(o1, o2) & a & p(o2))\n",
        "<t>",
        domain,
        problem,
    )
    names = [n for n, _ in propositions(task)]
    assert names == ["b", "p(o2)", "both(o1)", "r(o1,o2)", "a"]
    assert dict(propositions(task))["r(o1,o2)"] == TAtom("r", ("o1", "o2"))
