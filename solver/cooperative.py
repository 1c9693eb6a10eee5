"""The cooperative winning region: both players work for the robot's objective.

A vertex is cooperatively winning iff some play from it satisfies the
max-even parity condition.  Such a play ends in a cycle whose largest
priority is even; so the region is the backward reachability set of the
*good* cycles: for some even ``d``, a non-trivial SCC of the subgraph of
vertices with priority ≤ ``d`` that contains a vertex of priority ``d``
(the emptiness check of a parity automaton by SCC decomposition, e.g.
Emerson and Lei, *Modalities for model checking*, Sci. Comput. Program. 8,
1987, doi:10.1016/0167-6423(87)90036-0).  One SCC pass per even priority:
O(k (n + m)) for k priorities.

The template construction (:mod:`hrli.solver.templates`) computes the same
region by CoSMo's recursion; the two are compared in the tests.
"""

from __future__ import annotations

import numpy as np

from hrli.solver.attractor import SMALL_EDGES, Arena, cooperative_attractor
from hrli.solver.game import BoolArray, IntArray, ParityGame
from hrli.solver.scc import nontrivial, strongly_connected_components


def components(arena: Arena, mask: BoolArray) -> tuple[IntArray, int]:
    """The SCCs of the subgraph induced by ``mask`` (see :func:`strongly_connected_components`)."""
    return strongly_connected_components(
        arena.offsets, arena.targets, mask, arena.in_offsets, arena.in_sources,
        simple=arena.m >= SMALL_EDGES and arena.parallel_free(),
    )


def on_cycle(arena: Arena, mask: BoolArray) -> BoolArray:
    """Vertices of ``mask`` that lie on a cycle of the subgraph induced by ``mask``."""
    comp, ncomp = components(arena, mask)
    return nontrivial(arena.offsets, arena.targets, comp, ncomp)


def cooperative_buchi(arena: Arena, mask: BoolArray, target: BoolArray) -> BoolArray:
    """Vertices of ``mask`` with a path (inside ``mask``) that visits ``target`` infinitely often.

    Such a path eventually stays in one SCC, which then is non-trivial and
    holds a target vertex; conversely a target vertex on a cycle can be
    revisited forever.  (CoSMo's ``solve_coop_buchi_game``, which solves a
    one-player Büchi game with Zielonka's algorithm instead.)
    """
    good = target & mask
    if not good.any():
        return np.zeros(arena.n, dtype=bool)
    # First the cheap case (one backward search, no SCCs): if every target
    # reaches a target again by a path of one edge or more, a play can go
    # from target to target for ever, so the region is everything that
    # reaches a target (the first step of the Emerson-Lei fixpoint is then
    # its last).  On the gridworlds this is the whole game.
    preds = arena.predecessors(np.flatnonzero(good).astype(arena.index, copy=False))
    again = np.zeros(arena.n, dtype=bool)
    again[preds[mask[preds]]] = True
    del preds
    reach = cooperative_attractor(arena, again, mask)
    if not (good > reach).any():
        return reach
    del reach, again
    comp, ncomp = components(arena, mask)
    good &= nontrivial(arena.offsets, arena.targets, comp, ncomp)
    # Every vertex of an SCC that holds a good vertex reaches it: the whole
    # SCC seeds the attractor (often it is all of ``mask``, and then no
    # edge is looked at again).
    has_good = np.zeros(ncomp + 1, dtype=bool)
    has_good[comp[good]] = True
    del good
    return cooperative_attractor(arena, has_good[comp], mask)


def cooperative_region(
    game: ParityGame, arena: Arena | None = None, priority: IntArray | None = None
) -> BoolArray:
    """The cooperative winning region of the max-even parity game ``game``."""
    arena = arena or Arena(game)
    pr = np.asarray(game.priority if priority is None else priority, dtype=np.int64)
    good = np.zeros(arena.n, dtype=bool)
    if arena.n == 0:
        return good
    for d in sorted({int(p) for p in np.unique(pr) if p % 2 == 0}):
        below = pr <= d
        comp, ncomp = components(arena, below)
        cyclic = nontrivial(arena.offsets, arena.targets, comp, ncomp)
        top = below & (pr == d) & cyclic
        if not top.any():
            continue
        has_top = np.zeros(ncomp, dtype=bool)
        has_top[comp[top]] = True
        good |= cyclic & (comp >= 0) & has_top[np.maximum(comp, 0)]
    return cooperative_attractor(arena, good)
