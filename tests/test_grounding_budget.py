"""Grounding has a budget of its own: ``--max-states`` starts too late to bound it.

Reproducer: the gridworld's ``not (exists (?x ?y ?z - cell) …)`` supply rule on
a row of 109 cells grounded over 109³ assignments before a single state was
explored; with ``--max-states 1000`` it took 52 s and 1 GB.  That rule is now
a counting quantifier, grounded over the 109 cells; a quantifier that must be
expanded (the rule over two predicates) stops at once, naming the action and
the quantifier.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from row_grid import mixed_supply_domain, row_gridworld

from hrli.cli import main
from hrli.compiler.ground_formula import GroundingBudget, GroundingLimit, describe_quantifier
from hrli.compiler.normalize import NEq, NLit, NOr, NQuant
from hrli.compiler.pddl import MAX_NAME_LENGTH, load_pddl
from hrli.errors import PDDLSyntaxError

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "domains" / "gridworld"

def test_a_quantifier_beyond_the_budget_stops_grounding_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    problem, task = row_gridworld(tmp_path, 109)
    out = tmp_path / "out.json"
    argv = ["compile", mixed_supply_domain(tmp_path), problem, task, "--max-states", "1000",
            "-o", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "grounding stopped: action 'place-blue' has a quantifier over (?x ?y ?z - cell)" in err
    assert "109 × 109 × 109 = 1,295,029 assignments" in err and "--max-ground" in err
    assert not out.exists()


def test_a_counting_quantifier_is_charged_its_objects(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The bundled supply rule on the 109-cell row: 109 objects, not 109³.
    problem, task = row_gridworld(tmp_path, 109)
    argv = ["compile", str(GRID / "domain.pddl"), problem, task, "--max-states", "1000",
            "--max-ground", "1000", "-o", str(tmp_path / "out.json")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "grounding stopped" not in err and "state limit reached" in err


def test_a_counting_quantifier_beyond_the_limit_is_named() -> None:
    x, y = ("?x#1", ("cell",)), ("?y#2", ("cell",))
    q = NQuant(True, (x, y), NOr((NLit("blue", ("?x#1",), True),
                                  NLit("blue", ("?y#2",), True), NEq("?x#1", "?y#2"))))
    budget = GroundingBudget(limit=100)
    budget.count(q, ("c",) * 100)  # allowed
    with pytest.raises(GroundingLimit, match=r"counting quantifier over \(\?x \?y - cell\), "
                       "which visits 101 objects, more than the limit of 100"):
        budget.count(q, ("c",) * 101)


def test_max_ground_sets_the_budget(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    files = [mixed_supply_domain(tmp_path), str(GRID / "problem.pddl"), str(GRID / "task.ltl")]
    # 9 cells: the mixed supply rule expands over 9³ = 729 assignments.
    assert main(["compile", *files, "--max-ground", "700", "-o", str(tmp_path / "a.json")]) == 2
    assert "9 × 9 × 9 = 729 assignments, more than the limit of 700" in capsys.readouterr().err
    assert main(["compile", *files, "--max-ground", "729", "-o", str(tmp_path / "b.json")]) == 0
    with pytest.raises(SystemExit):
        main(["compile", *files, "--max-ground", "0"])


def test_the_total_budget_counts_every_assignment() -> None:
    budget = GroundingBudget(limit=10)  # total 200, checked every 4,096 assignments
    with pytest.raises(GroundingLimit, match="4,096 quantifier and parameter assignments"):
        for _ in range(5000):
            budget.spend()


def test_unbound_parameters_are_bounded_too() -> None:
    budget = GroundingBudget(limit=100)
    budget.enumerate("action 'move'", [("a",) * 10, ("b",) * 10])  # 100: allowed
    with pytest.raises(GroundingLimit, match="action 'move' has 1,000 assignments"):
        budget.enumerate("action 'move'", [("a",) * 10] * 3)


def test_quantifiers_are_described_as_written() -> None:
    q = NQuant(False, (("?x#1", ("cell",)), ("?y#2", ("cell",)), ("?r", ("robot", "arm"))),
               NLit("p", ("?x#1",)))
    assert describe_quantifier(q) == "(?x ?y - cell ?r - (either robot arm))"


def test_a_name_beyond_the_limit_is_refused_at_its_position(tmp_path: Path) -> None:
    # A 100 KB object name made a 1.3 GB templates file (names repeat per edge).
    name = "c" + "x" * MAX_NAME_LENGTH
    problem = tmp_path / "p.pddl"
    problem.write_text(
        f"(define (problem p) (:domain gridworld)\n  (:objects c11 {name} - cell)\n"
        "  (:init) (:goal (and)))\n"
    )
    with pytest.raises(PDDLSyntaxError) as info:
        load_pddl(str(GRID / "domain.pddl"), str(problem))
    err = info.value
    assert err.pos is not None and (err.pos.line, err.pos.column) == (2, 17)
    assert f"a name of {MAX_NAME_LENGTH + 1} characters; hrli's limit is 256" in err.message
    assert len(str(err)) < 600
