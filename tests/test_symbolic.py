"""The symbolic backend against the explicit one, edge for edge.

Regions (cooperative, zero-sum), priorities and every template edge set
(unsafe, co-live, conditional live groups per player) must be equal as sets
of (vertex, action) pairs.  The explicit engine is the independent side: it
shares with the symbolic one only the PDDL front end and relaxed
reachability, never the state space or the solver.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrli.compiler import model as m
from hrli.compiler.automaton import ParityAutomaton, translate
from hrli.compiler.ground import build_state_graph
from hrli.compiler.pddl import load_pddl
from hrli.compiler.product import build_product
from hrli.compiler.symbolic_ground import build_symbolic_domain, count_compare
from hrli.compiler.symbolic_product import build_symbolic_product
from hrli.compiler.task import parse_task, propositions
from hrli.solver import symbolic
from hrli.solver.bdd import BddManager
from hrli.solver.templates import synthesize
from tests.symbolic_compare import Encoder, assert_equal
from tests.test_ground_hypothesis import tasks

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "domains" / "gridworld"
KITCHEN = ROOT / "domains" / "overcooked"


def both(domain: m.Domain, problem: m.Problem, task: m.Task, automaton: ParityAutomaton,
         dead_end: str = "wait", props: list | None = None, order: str = "object") -> None:
    graph = build_state_graph(domain, problem, task, dead_end=dead_end, propositions=props)
    product = build_product(graph, automaton, graph.lose)
    pair = synthesize(product.game)
    sd = build_symbolic_domain(domain, problem, task, dead_end=dead_end, propositions=props,
                               order=order)
    sp = build_symbolic_product(sd, automaton)
    sym = symbolic.synthesize(sp.game)
    enc = Encoder(graph, product, product.game, sp)
    assert_equal(enc, pair, sym, product.game)


def _task_case(domain_path: Path, problem_path: Path, task_text: str,
               dead_end: str = "wait") -> None:
    domain, problem = load_pddl(str(domain_path), str(problem_path))
    task = parse_task(task_text, "task.ltl", domain, problem)
    names = tuple(name for name, _ in propositions(task))
    assert task.robot is not None
    automaton = translate(task.robot, names)
    both(domain, problem, task, automaton, dead_end)


GRID_HEAD = (GRID / "task.ltl").read_text().split("\nrobot:")[0] + "\n"


@pytest.mark.parametrize("formula", [
    "G F (adj & major)",  # the paper's task: one automaton state
    "F G adj | G F diag",  # several states, odd and even priorities
    "(G F major -> G F diag) & G !(diag & !adj)",
    "adj U (diag & X major)",
])
def test_gridworld_3x3(formula: str) -> None:
    _task_case(GRID / "domain.pddl", GRID / "problem.pddl", GRID_HEAD + f"robot: {formula}\n")


def test_overcooked_small_kitchen() -> None:
    _task_case(KITCHEN / "domain.pddl", KITCHEN / "problem-small.pddl",
               (KITCHEN / "task-compatible.ltl").read_text())


def test_count_thresholds() -> None:
    """The counting construction against brute force over all assignments."""
    b = BddManager([f"x{i}" for i in range(5)])
    xs = [b.var(f"x{i}") for i in range(5)]
    parts = [xs[0] | xs[1], xs[2], xs[3] & xs[4], -xs[1], xs[4]]
    for op in ("<", "<=", "=", "!=", ">=", ">"):
        for bound in range(-1, 7):
            u = count_compare(b, parts, op, bound)
            for bits in range(32):
                env = {f"x{i}": bool((bits >> i) & 1) for i in range(5)}
                point = b.minterm(env)
                n = sum(1 for p in parts if point & p != b.false)
                want = {"<": n < bound, "<=": n <= bound, "=": n == bound,
                        "!=": n != bound, ">=": n >= bound, ">": n > bound}[op]
                assert (point & u != b.false) == want, (op, bound, bits)


@st.composite
def automata(draw: st.DrawFn) -> ParityAutomaton:
    n = draw(st.integers(1, 3))
    delta = [[draw(st.integers(0, n - 1)) for _ in range(2)] for _ in range(n)]
    prio = [[draw(st.integers(0, 4)) for _ in range(2)] for _ in range(n)]
    return ParityAutomaton(("phi",), 0, np.array(delta), np.array(prio), (), "random")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tasks(), automata(), st.sampled_from(["wait", "lose"]), st.sampled_from(["robot", "human"]),
       st.sampled_from(["object", "name"]))
def test_random_pddl(case: tuple, automaton: ParityAutomaton, dead_end: str, first: str,
                     order: str) -> None:
    domain, problem, label = case
    schemas = [a.name for a in domain.actions]
    robot = tuple(m.OwnershipRule(n) for n in schemas[::2])
    human = tuple(m.OwnershipRule(n) for n in schemas[1::2])
    task = m.Task(players=m.Players(robot, human), first=first)
    both(domain, problem, task, automaton, dead_end, [("phi", label)], order)


def _grid_files() -> list[str]:
    return [str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), str(GRID / "task.ltl")]


def test_cli_backend_symbolic(capsys: pytest.CaptureFixture[str]) -> None:
    """The CLI's symbolic statistics equal the explicit ones (6,799 states by hand,
    docs/grounding.md), and a templates file is refused with exit code 2."""
    import json

    from hrli.cli import main

    assert main(["compile", *_grid_files(), "--backend", "symbolic", "--stats", "-q"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert (stats["states"], stats["vertices"], stats["edges"]) == (6799, 6799, 32058)
    assert stats["cooperative_vertices"] == 6799 and stats["zero_sum_vertices"] == 0
    assert main(["compile", *_grid_files(), "--backend", "symbolic", "-o", "x.json"]) == 2
    assert "writes no templates" in capsys.readouterr().err


def test_auto_backend_picks_by_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    import hrli
    from hrli import symbolic_result

    assert type(hrli.compile(*_grid_files(), backend="auto")).__name__ == "CompileResult"
    # 6,799 states need ~14 MB explicitly: with 1 MB available, auto goes symbolic
    monkeypatch.setattr(symbolic_result, "available_memory", lambda: 1 << 20)
    result = hrli.compile(*_grid_files(), backend="auto")
    assert result.backend == "symbolic" and result.stats["states"] == 6799
