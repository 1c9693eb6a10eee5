"""Explicit results as BDDs, so that both backends compare by BDD identity.

Every explicit product vertex v = (g, q) becomes the minterm of its domain
state's fluent bits, its turn bit (the domain state's owner) and the binary
code of q; an explicit edge e becomes (its source's minterm, the move of its
ground action).  A set of vertices or edges is then the disjunction of its
minterms, and BDDs are canonical: two sets are equal iff their BDDs are.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrli.compiler.symbolic_ground import TURN
from hrli.compiler.symbolic_product import SymbolicProduct
from hrli.solver.bdd import BDD
from hrli.solver.game import HUMAN, ROBOT, ParityGame, TemplatePair
from hrli.solver.symbolic import EdgeSet, SymbolicTemplatePair


class Encoder:
    def __init__(self, graph: Any, product: Any, game: ParityGame, sp: SymbolicProduct) -> None:
        self.sp = sp
        b = sp.game.bdd
        self.b = b
        bits = np.asarray(graph.bits, dtype=np.uint64)
        n_f = len(graph.fluents)
        fluent_vars = [b.var(f) for f in graph.fluents]
        state_minterm = []
        for g in range(graph.n_states):
            u = b.var(TURN) if int(graph.owner[g]) else -b.var(TURN)
            for i in range(n_f):
                on = (int(bits[g, i >> 6]) >> (i & 63)) & 1
                u = u & (fluent_vars[i] if on else -fluent_vars[i])
            state_minterm.append(u)
        codes = [sp.code(q) for q in range(sp.automaton.n_states)]
        self.vertex = [
            state_minterm[int(product.state[v])] & codes[int(product.automaton_state[v])]
            for v in range(game.n)
        ]
        move_of = {name: k for k, name in enumerate(sp.game.actions)}
        actions = np.asarray(graph.edge_action)[np.asarray(product.domain_edge)]
        self.edge_move = [move_of[graph.actions[int(a)]] for a in actions]
        self.source = np.asarray(game.source)

    def vertices(self, members: Any) -> BDD:
        idx = np.flatnonzero(np.asarray(members)) if np.asarray(members).dtype == bool \
            else np.asarray(members, dtype=np.int64)
        return self.b.disj(self.vertex[int(v)] for v in idx)

    def edges(self, ids: Any) -> EdgeSet:
        out = [self.b.false for _ in self.sp.game.moves]
        for e in ids:
            k = self.edge_move[int(e)]
            out[k] = out[k] | self.vertex[int(self.source[int(e)])]
        return tuple(out)


def canonical_groups(groups: list[tuple[BDD, EdgeSet]]) -> dict[tuple[int, ...], BDD]:
    """{group edges (BDD ids): union of the conditions it appears with}.

    ``(C1, H) ∧ (C2, H)`` ⟺ ``(C1 ∪ C2, H)`` for live groups.  The caller keeps
    the edge BDDs alive, so their ids stay theirs.
    """
    merged: dict[tuple[int, ...], BDD] = {}
    for condition, edges in groups:
        key = tuple(e.id() for e in edges)
        merged[key] = merged[key] | condition if key in merged else condition
    return merged


def assert_equal(enc: Encoder, pair: TemplatePair, sym: SymbolicTemplatePair,
                 game: ParityGame) -> None:
    """Regions and all template edge sets agree edge for edge."""
    g = enc.sp.game
    assert enc.vertices(np.ones(game.n, dtype=bool)) == g.vertices
    assert enc.vertices(game.owner == ROBOT) == g.robot
    for d, s in g.priority:
        assert enc.vertices(game.priority == d) == s, f"priority {d}"
    assert sum(g.count(s) for _, s in g.priority) == game.n
    assert enc.vertices(pair.cooperative) == sym.cooperative
    assert enc.vertices(pair.robot_wins) == sym.robot_wins
    for player, ex, sy in ((ROBOT, pair.robot, sym.robot), (HUMAN, pair.human, sym.human)):
        assert enc.edges(ex.unsafe) == sy.unsafe, f"unsafe of player {player}"
        assert enc.edges(ex.co_live) == sy.co_live, f"co-live of player {player}"
        explicit_groups = [
            (enc.vertices(list(pair.conditions[lg.condition])), enc.edges(lg.edges))
            for lg in ex.live_groups
        ]
        symbolic_groups = [(lg.condition, lg.edges) for lg in sy.live_groups]
        want, got = canonical_groups(explicit_groups), canonical_groups(symbolic_groups)
        assert sorted(want) == sorted(got), f"live groups of player {player}"
        assert all(want[k] == got[k] for k in want), f"live-group conditions of {player}"
