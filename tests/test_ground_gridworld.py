"""The paper's gridworld (Fig. 1-2, Examples 1-5) through the grounder.

Expected numbers are computed by hand in the docstrings (never taken from
our own output); the labels of the named states come from Example 1.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from math import factorial

import numpy as np
import pytest
from conftest import GRID
from paper_fig2 import FIG2, TARGETS

from hrli.compiler import model as m
from hrli.compiler.explore import DeadEndError
from hrli.compiler.ground import build_state_graph, explore_classical, stats_json
from hrli.compiler.pddl import load_pddl, parse_domain, parse_problem
from hrli.compiler.reference import reference_explore
from hrli.compiler.state_graph import StateGraph
from hrli.compiler.task import load_task
from hrli.compiler.task_eval import evaluate

Grid = tuple[m.Domain, m.Problem, m.Task]


@pytest.fixture(scope="module")
def grid() -> Grid:
    domain, problem = load_pddl(str(GRID / "domain.pddl"), str(GRID / "problem.pddl"))
    task = load_task(str(GRID / "task.ltl"), domain, problem)
    return domain, problem, task


@pytest.fixture(scope="module")
def graph(grid: Grid) -> StateGraph:
    return build_state_graph(*grid)


def _configurations() -> tuple[int, int]:
    """States and edges by hand: Σ_{b,r≤3} 9!/(b! r! (9-b-r)!) board configurations.

    Each is reached with exactly one player to move (the human iff b + r is
    even, the human moving first from the empty board).  The mover with k of
    its blocks on the board can remove k and, while k < 3, place on the 9-b-r
    empty cells.
    """
    states = edges = 0
    for b, r in itertools.product(range(4), repeat=2):
        n = factorial(9) // (factorial(b) * factorial(r) * factorial(9 - b - r))
        own = r if (b + r) % 2 == 0 else b
        states += n
        edges += n * (own + (9 - b - r if own < 3 else 0))
    return states, edges


def test_counts(graph: StateGraph) -> None:
    states, edges = _configurations()
    assert (states, edges) == (6799, 32058)
    assert graph.n_states == states
    assert graph.n_edges == edges
    assert len(graph.fluents) == 18
    assert graph.fluents[0] == "(blue c11)" and graph.fluents[-1] == "(red c33)"
    assert graph.dead_ends == 0
    assert graph.ground_actions == 36
    assert int(graph.offsets[-1]) == graph.n_edges
    assert graph.initial == 0 and graph.atoms(0) == ()


def test_owners_alternate(graph: StateGraph) -> None:
    assert int(graph.owner[0]) == 1  # "first human"
    n_cells = np.array([len(graph.atoms(s)) for s in range(graph.n_states)])
    assert (graph.owner == (n_cells % 2 == 0)).all()
    src = np.repeat(np.arange(graph.n_states), np.diff(graph.offsets))
    assert (graph.owner[src] != graph.owner[graph.targets]).all()
    names = np.array(graph.actions)[graph.edge_action]
    human = graph.owner[src] == 1
    assert all("red" in a for a in names[human]) and all("blue" in a for a in names[~human])


def test_edges_sorted_and_applied(graph: StateGraph) -> None:
    for s in (0, 1, 100, 5000):
        edges = list(graph.out_edges(s))
        names = [graph.edge_name(e) for e in edges]
        assert names == sorted(names)
        for e in edges:
            verb, cell = graph.edge_name(e)[1:-1].split()
            colour = verb.split("-")[1]
            atom = f"({colour} {cell})"
            before, after = set(graph.atoms(s)), set(graph.atoms(int(graph.targets[e])))
            assert after == (before | {atom} if verb.startswith("place") else before - {atom})


def _cells(spec: str) -> list[str]:
    return [f"c{p.replace('/', '')}" for p in spec.split(",") if p]


def _expected(name: str) -> dict[str, bool]:
    """Example 1: adj only in r0, t1, t2; diag in r5, t2; major all but h0, r0."""
    return {
        "adj": name in ("r0", "t1", "t2"),
        "diag": name in ("r5", "t2"),
        "major": name not in ("h0", "r0"),
    }


def _label(graph: StateGraph, atoms: set[str]) -> dict[str, bool]:
    found = graph.find(atoms)
    assert len(found) == 1, atoms  # one configuration, one player to move
    return dict(zip(graph.propositions, (bool(v) for v in graph.labels[found[0]]), strict=True))


def test_labels_of_named_states(graph: StateGraph) -> None:
    assert set(graph.propositions) == {"adj", "diag", "major"}
    for name, (red, blue) in FIG2.items():
        atoms = {f"(red {c})" for c in _cells(red)} | {f"(blue {c})" for c in _cells(blue)}
        assert _label(graph, atoms) == _expected(name), name
    for name, cells in TARGETS.items():
        occupied = _cells(cells)
        seen = 0
        # every colouring of the target cells with at most 3 blocks per player
        for colours in itertools.product(("red", "blue"), repeat=len(occupied)):
            if colours.count("red") > 3 or colours.count("blue") > 3:
                continue
            atoms = {f"({c} {cell})" for c, cell in zip(colours, occupied, strict=True)}
            assert _label(graph, atoms) == _expected(name), (name, atoms)
            seen += 1
        assert seen > 0


def test_labels_agree_with_task_evaluate(grid: Grid, graph: StateGraph) -> None:
    from hrli.compiler.task_query import propositions

    domain, problem, task = grid
    objects = m.objects_by_type(domain, problem)
    statics = {f"({a.predicate} {' '.join(t.name for t in a.args)})" for a in problem.init}
    props = propositions(task)
    for s in range(0, graph.n_states, 17):
        true = set(graph.atoms(s)) | statics
        want = [evaluate(atom, true, objects, task) for _, atom in props]
        assert list(graph.labels[s]) == want, graph.describe(s)


def test_classical_and_stats(grid: Grid) -> None:
    domain, problem, _task = grid
    g = explore_classical(domain, problem)
    assert g.n_states == 6799
    # every configuration offers both players' moves: 2 × ... edges by hand
    _states, game_edges = _configurations()
    assert (g.owner == 0).all()
    stats = stats_json(g, g.ground_actions, 0.5)
    assert stats == {
        "states": 6799,
        "edges": g.n_edges,
        "ground_actions": 36,
        "fluents": 18,
        "seconds": 0.5,
    }
    assert g.n_edges > game_edges


SMALL_GRID = """
(define (problem gridworld-2x3) (:domain gridworld)
  (:objects c11 c12 c13 c21 c22 c23 - cell)
  (:init (neighbour c11 c12) (neighbour c12 c11) (neighbour c12 c13) (neighbour c13 c12)
         (neighbour c21 c22) (neighbour c22 c21) (neighbour c22 c23) (neighbour c23 c22)
         (neighbour c11 c21) (neighbour c21 c11) (neighbour c12 c22) (neighbour c22 c12)
         (neighbour c13 c23) (neighbour c23 c13))
  (:goal (and)))
"""


def test_matches_reference_explorer(grid: Grid) -> None:
    """The naive explorer numbers states the same way: compare edge by edge.

    On a 2×3 board (the naive explorer tries all 6³ cell triples of the
    supply condition in every state, too slow for 3×3 in a unit test).
    """
    domain, _problem, task = grid
    from hrli.compiler.ownership import owner_of
    from hrli.compiler.task_query import propositions

    problem = parse_problem(SMALL_GRID, "small.pddl")
    props = [(n, a) for n, a in propositions(task) if n != "diag"]  # diag names row 3
    graph = build_state_graph(domain, problem, task, propositions=props)
    ref = reference_explore(
        domain,
        problem,
        owner=lambda schema, args: 0 if owner_of(task, schema, args) == "robot" else 1,
        first=1,
        task=task,
        propositions=props,
    )
    assert ref.n_states == graph.n_states and ref.n_edges == graph.n_edges
    for s in range(graph.n_states):
        state, turn = ref.states[s]
        assert graph.atoms(s) == tuple(sorted(f"({p} {' '.join(a)})" for p, a in state))
        assert int(graph.owner[s]) == turn
        got = [(graph.edge_name(e), int(graph.targets[e])) for e in graph.out_edges(s)]
        assert got == ref.edges[s]
        assert tuple(bool(v) for v in graph.labels[s]) == ref.labels[s]


TINY_DOMAIN = """
(define (domain tiny)
  (:requirements :strips :negative-preconditions)
  (:predicates (done) (used))
  (:action step :parameters () :precondition (not (done)) :effect (done))
  (:action undo :parameters () :precondition (and (done) (not (used)))
    :effect (and (not (done)) (used))))
"""
TINY_PROBLEM = "(define (problem p) (:domain tiny) (:init) (:goal (and)))"


def _tiny() -> tuple[m.Domain, m.Problem, m.Task]:
    domain = parse_domain(TINY_DOMAIN, "tiny.pddl")
    problem = parse_problem(TINY_PROBLEM, "p.pddl")
    task = m.Task(
        players=m.Players(robot=(m.OwnershipRule("step"),), human=(m.OwnershipRule("undo"),)),
        first="human",
    )
    return domain, problem, task


def test_dead_end_wait() -> None:
    """By hand: (∅,H) waits; step, undo, step; then both players are stuck.

    States (∅,H) (∅,R) ({done},H) ({used},R) ({done,used},H) ({done,used},R):
    6 states, 6 edges, dead ends in states 0, 4 and 5.
    """
    from hrli.compiler.ground import FirstPlayerStuckWarning

    with pytest.warns(FirstPlayerStuckWarning, match="the human .first to move"):
        g = build_state_graph(*_tiny(), dead_end="wait", propositions=[])
    assert (g.n_states, g.n_edges, g.dead_ends) == (6, 6, 3)
    assert [g.edge_name(e) for e in range(g.n_edges)] == [
        "(wait)",
        "(step)",
        "(undo)",
        "(step)",
        "(wait)",
        "(wait)",
    ]
    assert g.targets.tolist() == [1, 2, 3, 4, 5, 4]
    assert g.owner.tolist() == [1, 0, 1, 0, 1, 0]
    assert g.lose is None and g.actions[g.wait_action] == "(wait)"
    assert g.atoms(4) == ("(done)", "(used)")


def test_dead_end_lose() -> None:
    """The human is stuck at once: one sink state with its (lose) self-loop."""
    with pytest.warns(UserWarning):
        g = build_state_graph(*_tiny(), dead_end="lose", propositions=[])
    assert (g.n_states, g.n_edges, g.dead_ends) == (1, 1, 1)
    assert g.targets.tolist() == [0]
    assert g.lose is not None and g.lose.tolist() == [True]
    assert g.actions[g.lose_action] == "(lose)"
    assert int(g.owner[0]) == 1


def test_dead_end_error() -> None:
    with pytest.raises(DeadEndError, match="human has no applicable action"):
        build_state_graph(*_tiny(), dead_end="error", propositions=[])


def test_state_limit(grid: Grid) -> None:
    from hrli.errors import LimitExceeded

    with pytest.raises(LimitExceeded, match="state limit"):
        build_state_graph(*grid, max_states=1000)


_DUMP = """
import hashlib, sys
from hrli.compiler.pddl import load_pddl
from hrli.compiler.task import load_task
from hrli.compiler.ground import build_state_graph
d, p = load_pddl(sys.argv[1], sys.argv[2])
g = build_state_graph(d, p, load_task(sys.argv[3], d, p))
h = hashlib.sha256()
for a in (g.bits, g.owner, g.offsets, g.targets, g.edge_action, g.labels):
    h.update(a.tobytes())
h.update(repr((g.fluents, g.actions, g.propositions)).encode())
print(h.hexdigest())
"""


def test_deterministic_across_hash_seeds() -> None:
    digests = set()
    for seed in ("0", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        out = subprocess.run(
            [
                sys.executable,
                "-c",
                _DUMP,
                str(GRID / "domain.pddl"),
                str(GRID / "problem.pddl"),
                str(GRID / "task.ltl"),
            ],
            capture_output=True,
            text=True,
            env=env,
            check=True,
            timeout=120,
        )
        digests.add(out.stdout.strip())
    assert len(digests) == 1


COUNTERS = """
(define (domain counters)
  (:requirements :strips :typing)
  (:types counter value)
  (:predicates (at ?c - counter ?v - value) (next ?v ?w - value))
  (:action inc :parameters (?c - counter ?v ?w - value)
    :precondition (and (at ?c ?v) (next ?v ?w))
    :effect (and (not (at ?c ?v)) (at ?c ?w))))
"""


def test_progress_then_ctrl_c() -> None:
    """A long search reports progress after a second; Ctrl-C there stops it cleanly.

    8 counters of 10 values: 10^8 states, far more than a second's work.
    """
    from hrli.compiler.explore import ExplorationInterrupted
    from hrli.errors import LimitExceeded

    values = " ".join(f"v{j}" for j in range(10))
    problem = parse_problem(
        "(define (problem c) (:domain counters) (:objects "
        + " ".join(f"k{i}" for i in range(8))
        + f" - counter {values} - value) (:init "
        + " ".join(f"(at k{i} v0)" for i in range(8))
        + " "
        + " ".join(f"(next v{j} v{j + 1})" for j in range(9))
        + ") (:goal (and)))",
        "c.pddl",
    )
    seen: list[tuple[int, int, float]] = []

    def progress(states: int, edges: int, seconds: float) -> None:
        seen.append((states, edges, seconds))
        raise KeyboardInterrupt  # what Ctrl-C does in the middle of the search

    with pytest.raises(ExplorationInterrupted, match="interrupted: .* states found") as info:
        explore_classical(parse_domain(COUNTERS, "c.pddl"), problem, progress=progress)
    assert isinstance(info.value, LimitExceeded)
    assert len(seen) == 1 and seen[0][2] >= 1.0 and seen[0][0] > 1000
