"""The reference evaluator and definition expansion on the paper's gridworld.

Expected values come from the paper (Example 1 and Fig. 2, file
``figures/grid.tex`` inside the paper source): "adj holds only in states r0,
t1, t2; diag holds in r5, t2; major holds in every state except h0 and r0".
A node ``\\humannode{name}{red cells}{blue cells}`` (``\\robnode`` alike) lists
row/column pairs; ``\\targetnode{name}{cells}`` marks occupied cells without a
colour.
"""

from __future__ import annotations

import functools

import pytest
from conftest import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st
from paper_fig2 import FIG2, TARGETS
from task_fixtures import CELLS, gridworld, neighbours

from hrli.compiler.model import TAtom, objects_by_type
from hrli.compiler.pddl import load_pddl
from hrli.compiler.task import load_task, parse_task
from hrli.compiler.task_eval import evaluate
from hrli.compiler.task_query import expand, propositions

TASK = ROOT / "domains" / "gridworld" / "task.ltl"


def cells(pairs: str) -> frozenset[str]:
    """``"1/2,2/3"`` (the figure's row/column pairs) → ``{"c12", "c23"}``."""
    return frozenset(f"c{p.replace('/', '')}" for p in pairs.split(",") if p)


# Example 1 of the paper.
ADJ = {"r0", "t1", "t2"}
DIAG = {"r5", "t2"}
NOT_MAJOR = {"h0", "r0"}


def state(red: frozenset[str], blue: frozenset[str]) -> frozenset[str]:
    facts = {f"(red {c})" for c in red} | {f"(blue {c})" for c in blue}
    facts |= {f"(neighbour {a} {b})" for a, b in neighbours()}
    return frozenset(facts)


def fig2_states() -> dict[str, list[frozenset[str]]]:
    """Every Fig. 2 state; a target node in three colourings (all red, all blue, mixed)."""
    out = {name: [state(cells(r), cells(b))] for name, (r, b) in FIG2.items()}
    for name, occupied in TARGETS.items():
        occ = sorted(cells(occupied))
        out[name] = [
            state(frozenset(occ), frozenset()),
            state(frozenset(), frozenset(occ)),
            state(frozenset(occ[::2]), frozenset(occ[1::2])),
        ]
    return out


@pytest.fixture(scope="module")
def task():  # noqa: ANN201
    domain, problem = gridworld()
    return load_task(str(TASK), domain, problem)


@pytest.fixture(scope="module")
def objects() -> dict[str, tuple[str, ...]]:
    domain, problem = gridworld()
    return objects_by_type(domain, problem)


def test_task_file_is_the_design_example(task) -> None:  # noqa: ANN001
    assert [n for n, _ in propositions(task)] == ["adj", "major", "diag"]
    assert task.first == "human"
    assert [d.name for d in task.definitions] == ["occupied", "adj", "diag", "major"]


@pytest.mark.parametrize("name", sorted(FIG2) + sorted(TARGETS))
def test_fig2_labels(name: str, task, objects) -> None:  # noqa: ANN001
    for facts in fig2_states()[name]:
        label = {prop for prop, atom in propositions(task) if evaluate(atom, facts, objects, task)}
        expected = {"adj"} if name in ADJ else set()
        expected |= {"diag"} if name in DIAG else set()
        expected |= set() if name in NOT_MAJOR else {"major"}
        assert label == expected, name


def test_expanded_formulas_agree_on_fig2(task, objects) -> None:  # noqa: ANN001
    for states in fig2_states().values():
        for facts in states:
            for _, atom in propositions(task):
                assert evaluate(expand(atom, task), facts, objects, task) == evaluate(
                    atom, facts, objects, task
                )


def test_expansion_leaves_only_predicates(task) -> None:  # noqa: ANN001
    def atoms(f):  # noqa: ANN001, ANN202
        if isinstance(f, TAtom):
            yield f
        for child in ("arg", "left", "right", "body"):
            if hasattr(f, child):
                yield from atoms(getattr(f, child))

    for _, atom in propositions(task):
        assert {a.name for a in atoms(expand(atom, task))} <= {"blue", "red", "neighbour"}


# Independent oracles for random states: the definitions' meaning in plain Python.
def adj_oracle(occupied: frozenset[str]) -> bool:
    return not any(a in occupied and b in occupied for a, b in neighbours())


def diag_oracle(occupied: frozenset[str]) -> bool:
    return {"c11", "c22", "c33"} <= occupied or {"c13", "c22", "c31"} <= occupied


@settings(max_examples=150, deadline=None)
@given(st.sets(st.sampled_from(CELLS)), st.sets(st.sampled_from(CELLS)))
def test_random_states_against_oracles(red: set[str], blue: set[str]) -> None:
    task, objects = parsed(None)
    facts = state(frozenset(red), frozenset(blue))
    occupied = frozenset(red | blue)
    values = {n: evaluate(a, facts, objects, task) for n, a in propositions(task)}
    assert values == {
        "adj": adj_oracle(occupied),
        "diag": diag_oracle(occupied),
        "major": len(occupied) >= 4,
    }
    for _, atom in propositions(task):
        assert evaluate(expand(atom, task), facts, objects, task) == values[atom.name]


CAPTURE = """
players robot: place-blue remove-blue
players human: place-red remove-red
# b2's bound `y` would capture the argument `y` of the caller without renaming
define b2(p, q) := exists y in cell: red(y) & neighbour(y, p) & blue(q)
define outer(x) := exists y in cell: neighbour(x, y) & b2(x, y)
define n := count c in cell: outer(c) >= 2
define e(x) := forall y in cell: (x = y) | !blue(y) | x != c11
robot: G F (outer(c22) | n | e(c11))
"""


@functools.cache
def parsed(text: str | None):  # noqa: ANN201
    domain, problem = gridworld()
    if text is None:
        return load_task(str(TASK), domain, problem), objects_by_type(domain, problem)
    return parse_task(text, "<t>", domain, problem), objects_by_type(domain, problem)


@settings(max_examples=60, deadline=None)
@given(st.sets(st.sampled_from(CELLS)), st.sets(st.sampled_from(CELLS)))
def test_capture_avoiding_expansion(red: set[str], blue: set[str]) -> None:
    task, objects = parsed(CAPTURE)
    facts = state(frozenset(red), frozenset(blue))
    near = {a: {b for x, b in neighbours() if x == a} for a in CELLS}

    def outer(x: str) -> bool:  # oracle: a neighbour y of x is blue and has a red neighbour of x
        return any(y in blue and any(z in red and x in near[z] for z in CELLS) for y in near[x])

    expected = {
        "outer(c22)": outer("c22"),
        "n": sum(outer(c) for c in CELLS) >= 2,
        "e(c11)": all(y == "c11" or y not in blue for y in CELLS),
    }
    for name, atom in propositions(task):
        assert evaluate(atom, facts, objects, task) == expected[name], name
        assert evaluate(expand(atom, task), facts, objects, task) == expected[name], name


def test_hand_built_gridworld_matches_the_parser() -> None:
    domain, problem = load_pddl(
        str(ROOT / "domains/gridworld/domain.pddl"), str(ROOT / "domains/gridworld/problem.pddl")
    )
    hand_domain, hand_problem = gridworld()
    assert domain.predicates == hand_domain.predicates
    assert [a.name for a in domain.actions] == [a.name for a in hand_domain.actions]
    assert [a.params for a in domain.actions] == [a.params for a in hand_domain.actions]
    assert set(problem.objects) == set(hand_problem.objects)
    assert set(problem.init) == set(hand_problem.init)
    # and the task checks out against the real domain too
    task = load_task(str(TASK), domain, problem)
    assert [n for n, _ in propositions(task)] == ["adj", "major", "diag"]
