"""The product of docs/architecture.md §5 against a naive reference built by a plain BFS."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrli.compiler.automaton import ParityAutomaton
from hrli.compiler.product import build_product, valuations


@dataclass
class Graph:
    owner: np.ndarray
    offsets: np.ndarray
    targets: np.ndarray
    propositions: tuple[str, ...]
    labels: np.ndarray
    initial: int = 0


def graph_from(succ: list[list[int]], labels: list[list[bool]], props: tuple[str, ...]) -> Graph:
    offsets = np.zeros(len(succ) + 1, dtype=np.int64)
    np.cumsum([len(s) for s in succ], out=offsets[1:])
    targets = np.array([t for s in succ for t in s], dtype=np.int64)
    owner = np.array([i % 2 for i in range(len(succ))], dtype=np.int8)
    return Graph(
        owner, offsets, targets, props, np.array(labels, dtype=bool).reshape(len(succ), -1)
    )


def automaton(
    delta: list[list[int]], priority: list[list[int]], props: tuple[str, ...]
) -> ParityAutomaton:
    return ParityAutomaton(props, 0, np.array(delta), np.array(priority), (), "test")


def reference(graph: Graph, aut: ParityAutomaton) -> tuple[dict, list, list]:
    """Vertices (g, q) in BFS order, priorities, and edges as ((g,q),(g',q'))."""

    def val(g: int) -> int:
        return sum(
            1 << i
            for i, p in enumerate(aut.propositions)
            if graph.labels[g, graph.propositions.index(p)]
        )

    start = (graph.initial, aut.initial)
    ids = {start: 0}
    order = [start]
    queue = deque([start])
    edges = []
    prio = []
    while queue:
        g, q = queue.popleft()
        v = val(g)
        prio.append(int(aut.priority[q, v]))
        q2 = int(aut.delta[q, v])
        for e in range(graph.offsets[g], graph.offsets[g + 1]):
            nxt = (int(graph.targets[e]), q2)
            if nxt not in ids:
                ids[nxt] = len(order)
                order.append(nxt)
                queue.append(nxt)
            edges.append(((g, q), nxt))
    return ids, prio, edges


def test_hand_computed_example() -> None:
    # Two states: 0 (a false) ↔ 1 (a true); automaton for G F a: q0 only,
    # priority 2 on a, 1 on !a.
    g = graph_from([[1], [0, 1]], [[False], [True]], ("a",))
    aut = automaton([[0, 0]], [[1, 2]], ("a",))
    prod = build_product(g, aut)
    assert prod.game.n == 2
    assert prod.game.priority.tolist() == [1, 2]
    assert prod.game.targets.tolist() == [1, 0, 1]
    assert prod.domain_edge.tolist() == [0, 1, 2]
    assert prod.state.tolist() == [0, 1]


def test_projection_goes_by_name_not_position() -> None:
    g = graph_from([[0]], [[True, False]], ("x", "y"))
    aut = automaton([[0, 0]], [[0, 0]], ("y", "x"))
    # y is bit 0 (false), x is bit 1 (true) → valuation 2.
    assert valuations(g, aut).tolist() == [2]


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_matches_reference(data: st.DataObject) -> None:
    n = data.draw(st.integers(1, 8))
    k = data.draw(st.integers(1, 2))
    nq = data.draw(st.integers(1, 3))
    succ = [data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=3)) for _ in range(n)]
    labels = [data.draw(st.lists(st.booleans(), min_size=k, max_size=k)) for _ in range(n)]
    props = tuple(f"p{i}" for i in range(k))
    delta = [
        data.draw(st.lists(st.integers(0, nq - 1), min_size=1 << k, max_size=1 << k))
        for _ in range(nq)
    ]
    pri = [
        data.draw(st.lists(st.integers(0, 4), min_size=1 << k, max_size=1 << k)) for _ in range(nq)
    ]
    g = graph_from(succ, labels, props)
    aut = automaton(delta, pri, props)
    prod = build_product(g, aut)
    ids, prio, edges = reference(g, aut)
    # Same vertex set and numbering (both BFS in discovery order).
    got = [(int(s), int(q)) for s, q in zip(prod.state, prod.automaton_state, strict=True)]
    assert sorted(got) == sorted(ids)
    by_pair = {p: i for i, p in enumerate(got)}
    assert [prio[ids[p]] for p in got] == prod.game.priority.tolist()
    got_edges = sorted(
        (got[int(u)], got[int(v)]) for u, v in zip(prod.game.source, prod.game.targets, strict=True)
    )
    assert got_edges == sorted(edges)
    assert set(by_pair) == set(ids)


def test_lose_marks_override_priorities() -> None:
    g = graph_from([[0], [1]], [[False], [False]], ("a",))
    g.initial = 0
    aut = automaton([[0, 0]], [[2, 2]], ("a",))
    prod = build_product(g, aut, lose=np.array([True, False]))
    # State 0 is a robot state (owner 0) that is stuck: it must lose (odd).
    assert prod.game.priority.tolist() == [1]


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__])


def test_one_state_automaton_relabels_the_bfs_graph() -> None:
    """The relabelling shortcut builds the same game as the general layered product."""
    import dataclasses
    from pathlib import Path

    from hrli.driver import compile_files

    grid = Path(__file__).resolve().parents[1] / "domains" / "gridworld"
    res = compile_files(str(grid / "domain.pddl"), str(grid / "problem.pddl"),
                        str(grid / "task.ltl"), progress=False)
    assert res.automaton.n_states == 1 and res.product.identity
    general = build_product(dataclasses.replace(res.graph, bfs_numbered=False), res.automaton)
    assert not general.identity
    for key in ("owner", "priority", "offsets", "targets"):
        assert np.array_equal(getattr(general.game, key), getattr(res.game, key)), key
    assert np.array_equal(general.state, res.product.state)
    assert np.array_equal(general.automaton_state, res.product.automaton_state)
    assert np.array_equal(general.domain_edge, res.product.domain_edge)
