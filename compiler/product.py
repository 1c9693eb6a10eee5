"""The product of the state graph with the parity automaton (docs/architecture.md §5).

Prop. 1 of the paper: runs of the domain and runs of the product correspond
bijectively, and a run satisfies φ iff its image is won by the robot.  A
product vertex (g, q) reads "domain state g, automaton in state q *before*
reading L(g)".  Its priority is that of the automaton transition from q on
L(g); its successors are (g', δ(q, L(g))) for every domain edge g → g'.
Since the automaton is deterministic, every domain edge out of g gives
exactly one product edge out of (g, q): edge ids map back to ground actions
one to one.

Only the part reachable from (g0, q0) is built, layer by layer with numpy:
the successors of a whole BFS layer are computed at once, new vertices are
numbered in order of first discovery, so the numbering is deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from hrli.compiler.automaton import ParityAutomaton
from hrli.errors import InternalError
from hrli.solver.game import ROBOT, ParityGame

IntArray = npt.NDArray[np.int64]


class GraphLike(Protocol):
    """What the product needs of a :class:`hrli.compiler.state_graph.StateGraph`."""

    @property
    def owner(self) -> npt.NDArray[np.int8]:
        """The player to move in each state (0 robot, 1 human)."""

    @property
    def offsets(self) -> IntArray:
        """CSR offsets of the out-edges of each state."""

    @property
    def targets(self) -> IntArray:
        """CSR targets: the state each edge leads to."""

    @property
    def propositions(self) -> tuple[str, ...]:
        """The task's proposition names, in label column order."""

    @property
    def labels(self) -> npt.NDArray[np.bool_]:
        """``labels[s, i]``: proposition ``i`` holds in state ``s`` (the label L(s))."""

    @property
    def initial(self) -> int:
        """The initial state."""


@dataclass(frozen=True, eq=False)
class Product:
    """The game plus its back-maps (docs/architecture.md §8).

    ``state[v]`` and ``automaton_state[v]`` give the domain state and the
    automaton state of vertex ``v``; ``domain_edge[e]`` the domain edge a game
    edge comes from (so ``graph.edge_action[domain_edge[e]]`` is its action).
    When ``identity`` holds (a one-state automaton: the product is the state
    graph relabelled) vertex ``v`` is state ``v`` and edge ``e`` domain edge
    ``e``; the back-maps are then built only if asked for.
    """

    game: ParityGame
    _state: IntArray | None
    _automaton_state: IntArray | None
    _domain_edge: IntArray | None
    identity: bool = False
    #: the automaton state of every vertex when ``identity`` holds
    automaton_initial: int = 0

    @property
    def state(self) -> IntArray:
        """``state[v]``: the domain state of vertex ``v``."""
        if self._state is None:
            return np.arange(self.game.n, dtype=np.int64)
        return self._state

    @property
    def automaton_state(self) -> IntArray:
        """``automaton_state[v]``: the automaton state of vertex ``v``."""
        if self._automaton_state is None:
            return np.full(self.game.n, self.automaton_initial, dtype=np.int64)
        return self._automaton_state

    @property
    def domain_edge(self) -> IntArray:
        """``domain_edge[e]``: the domain edge game edge ``e`` comes from."""
        if self._domain_edge is None:
            return np.arange(self.game.m, dtype=np.int64)
        return self._domain_edge


def valuations(graph: GraphLike, automaton: ParityAutomaton) -> IntArray:
    """The label of every domain state projected onto the automaton's propositions.

    Spot orders atoms its own way (``aut.ap()``), so the projection goes by
    name, never by position.
    """
    index = {name: i for i, name in enumerate(graph.propositions)}
    val = np.zeros(len(graph.owner), dtype=np.int64)
    for bit, name in enumerate(automaton.propositions):
        if name not in index:
            raise InternalError(f"automaton proposition {name!r} is not a state-graph label")
        val |= graph.labels[:, index[name]].astype(np.int64) << bit
    return val


def build_product(
    graph: GraphLike,
    automaton: ParityAutomaton,
    lose: npt.NDArray[np.bool_] | None = None,
) -> Product:
    """Build the reachable product game.

    ``lose`` marks domain states where the player to move is stuck and loses
    (``--dead-end=lose``): such a state is a sink whose self-loop gets the
    priority that is bad for its owner (1 for the robot, 0 for the human), so
    the automaton no longer matters there.
    """
    n_states = len(graph.owner)
    n_q = automaton.n_states
    val = valuations(graph, automaton)
    if n_q == 1 and int(graph.initial) == 0 and getattr(graph, "bfs_numbered", False):
        return _relabel(graph, automaton, val, lose)
    offsets = np.asarray(graph.offsets, dtype=np.int64)
    targets = np.asarray(graph.targets, dtype=np.int64)
    degree = np.diff(offsets)

    # Dense key → vertex map when it fits comfortably, else a sorted-key search.
    key_space = n_states * n_q
    vertex_of = np.full(key_space, -1, dtype=np.int64)

    g0, q0 = int(graph.initial), int(automaton.initial)
    vertex_of[g0 * n_q + q0] = 0
    v_state = [np.array([g0], dtype=np.int64)]
    v_aut = [np.array([q0], dtype=np.int64)]
    edge_target: list[IntArray] = []
    edge_domain: list[IntArray] = []
    priorities: list[IntArray] = []
    count = 1
    frontier_g = v_state[0]
    frontier_q = v_aut[0]
    while len(frontier_g):
        vals = val[frontier_g]
        priorities.append(automaton.priority[frontier_q, vals])
        next_q = automaton.delta[frontier_q, vals]
        deg = degree[frontier_g]
        # All out-edges of the layer, in vertex order then CSR order.
        starts = offsets[frontier_g]
        rep = np.repeat(np.arange(len(frontier_g)), deg)
        within = np.arange(int(deg.sum())) - np.repeat(np.cumsum(deg) - deg, deg)
        dom_edges = starts[rep] + within
        succ_g = targets[dom_edges]
        succ_q = next_q[rep]
        keys = succ_g * n_q + succ_q
        found = vertex_of[keys]
        new_mask = found < 0
        if new_mask.any():
            new_keys = keys[new_mask]
            uniq, first = np.unique(new_keys, return_index=True)
            order = np.argsort(first, kind="stable")
            fresh = uniq[order]
            vertex_of[fresh] = np.arange(count, count + len(fresh), dtype=np.int64)
            count += len(fresh)
            frontier_g = fresh // n_q
            frontier_q = fresh % n_q
            v_state.append(frontier_g)
            v_aut.append(frontier_q)
        else:
            frontier_g = np.empty(0, dtype=np.int64)
            frontier_q = np.empty(0, dtype=np.int64)
        edge_target.append(vertex_of[keys])
        edge_domain.append(dom_edges)

    state = np.concatenate(v_state)
    aut_state = np.concatenate(v_aut)
    priority = np.concatenate(priorities)
    tgt = np.concatenate(edge_target) if edge_target else np.empty(0, dtype=np.int64)
    dom = np.concatenate(edge_domain) if edge_domain else np.empty(0, dtype=np.int64)
    owner = np.asarray(graph.owner, dtype=np.int8)[state]
    if lose is not None:
        stuck = np.asarray(lose, dtype=bool)[state]
        priority = np.where(stuck, np.where(owner == ROBOT, 1, 0), priority)
    vdeg = degree[state]
    v_offsets = np.zeros(len(state) + 1, dtype=np.int64)
    np.cumsum(vdeg, out=v_offsets[1:])
    if v_offsets[-1] != len(tgt):
        raise InternalError("product edge count mismatch")
    game = ParityGame(owner, priority.astype(np.int64), v_offsets, tgt, 0)
    return Product(game, state, aut_state, dom)


def _relabel(
    graph: GraphLike,
    automaton: ParityAutomaton,
    val: IntArray,
    lose: npt.NDArray[np.bool_] | None,
) -> Product:
    """The product with a one-state automaton: the state graph itself, relabelled.

    Every vertex is (g, q0) and every edge keeps q0, so the reachable product
    is the whole state graph with the same numbering — when the graph is
    numbered by its breadth-first search from state 0 (``bfs_numbered``), as
    the product's own numbering would be.  Owners, offsets and targets are
    shared, not copied; only the priorities are new.
    """
    q0 = int(automaton.initial)
    priority = automaton.priority[q0, val].astype(np.int64)
    owner = np.asarray(graph.owner, dtype=np.int8)
    if lose is not None:
        stuck = np.asarray(lose, dtype=bool)
        priority = np.where(stuck, np.where(owner == ROBOT, 1, 0), priority)
    game = ParityGame(owner, priority, graph.offsets, graph.targets, 0)
    return Product(game, None, None, None, identity=True, automaton_initial=q0)
