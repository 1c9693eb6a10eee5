"""The symbolic backend's object order follows the problem's structure, not its names.

A 10×10 gridworld whose cells are called ``c11 … c19 c1_10 … c10_10`` sorts
by name into neither row- nor column-major order; by name the ``adj``
proposition's BDD had 2.7 million nodes and took 93 s to build.  The order
of :func:`object_ranks` is breadth-first over the ``neighbour`` facts, so
neighbouring cells are close whatever they are called: on an N×N grid from
a corner, each breadth-first layer is an anti-diagonal (at most N cells),
and neighbours lie in the same or adjacent layers, so their ranks differ by
less than 2N.
"""

from __future__ import annotations

import random

import pytest
from conftest import GRID

from hrli.compiler.pddl import load_pddl, parse_problem
from hrli.compiler.reachability import ground
from hrli.compiler.symbolic_ground import object_ranks, variable_order


def _grid_problem(n: int, names: dict[tuple[int, int], str]) -> str:
    facts = []
    for r in range(n):
        for c in range(n):
            for dr, dc in ((0, 1), (1, 0)):
                if r + dr < n and c + dc < n:
                    a, b = names[r, c], names[r + dr, c + dc]
                    facts.append(f"(neighbour {a} {b}) (neighbour {b} {a})")
    return (f"(define (problem g) (:domain gridworld) (:objects {' '.join(names.values())} "
            f"- cell) (:init {' '.join(facts)}) (:goal (and)))")


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_neighbours_are_close_in_the_order_whatever_their_names(seed: int) -> None:
    n = 7
    labels = [f"x{i}" for i in range(n * n)]
    random.Random(seed).shuffle(labels)
    names = {(r, c): labels[r * n + c] for r in range(n) for c in range(n)}
    domain, _ = load_pddl(str(GRID / "domain.pddl"), str(GRID / "problem.pddl"))
    problem = parse_problem(_grid_problem(n, names), "grid.pddl")
    gt = ground(domain, problem, progress=False)
    rank = object_ranks(gt)
    bandwidth = max(abs(rank[names[r, c]] - rank[names[r + dr, c + dc]])
                    for r in range(n) for c in range(n) for dr, dc in ((0, 1), (1, 0))
                    if r + dr < n and c + dc < n)
    assert bandwidth < 2 * n
    # The atoms of one cell stay adjacent (object-major).
    order = [gt.atoms.atoms[a] for a in variable_order(gt, "object")]
    assert all(order[i][1] == order[i + 1][1] for i in range(0, len(order), 2))
