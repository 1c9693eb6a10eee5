"""The gridworld on one row of ``cells`` cells: slow to ground on purpose.

The domain's supply rule ``not (exists (?x ?y ?z - cell) …)`` expands over
``cells³`` assignments and the task's ``adj`` over ``cells²`` pairs, so a few
dozen cells ground for seconds (to signal hrli mid-grounding) and 109 cells
exceed the default grounding budget.
"""

from __future__ import annotations

from pathlib import Path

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
