"""The gridworld on one row of ``cells`` cells: slow to ground on purpose.

The task's ``adj`` expands over ``cells²`` pairs.  The domain's supply rule
``not (exists (?x ?y ?z - cell) …)`` is a counting quantifier ("fewer than
three blue cells"), which grounds over the ``cells`` objects; in the variant
of :func:`mixed_supply_domain` it is not, and expands over ``cells³``
assignments, so 109 cells exceed the default grounding budget.
"""

from __future__ import annotations

from pathlib import Path

GRID_DOMAIN = Path(__file__).resolve().parents[1] / "domains" / "gridworld" / "domain.pddl"

ROW_TASK = """players robot: place-blue remove-blue
players human: place-red remove-red
first human
define occupied(c) := blue(c) | red(c)
define adj := forall a, b in cell: neighbour(a, b) -> !(occupied(a) & occupied(b))
robot: G F adj
"""


def row_gridworld(directory: Path, cells: int) -> tuple[str, str]:
    """Write the row's problem and task files into ``directory``; their paths."""
    names = " ".join(f"c{i}" for i in range(cells))
    problem = directory / "row.pddl"
    problem.write_text(
        f"(define (problem row) (:domain gridworld) (:objects {names} - cell)"
        " (:init (neighbour c0 c1)) (:goal (and)))\n"
    )
    task = directory / "row.ltl"
    task.write_text(ROW_TASK)
    return str(problem), str(task)


def mixed_supply_domain(directory: Path) -> str:
    """The gridworld domain with place-blue's supply rule over two predicates.

    ``(blue ?x) (blue ?y) (red ?z)`` instead of three blue cells: the
    quantifier counts nothing, so the grounder expands it over every
    assignment (what the grounding budget bounds).
    """
    text = GRID_DOMAIN.read_text()
    rule = "(and (blue ?x) (blue ?y) (blue ?z)"
    assert text.count(rule) == 1
    path = directory / "mixed-supply.pddl"
    path.write_text(text.replace(rule, "(and (blue ?x) (blue ?y) (red ?z)"))
    return str(path)
