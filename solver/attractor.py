"""Attractors and closures over CSR arrays, each in O(n + m).

Three closures of a target set ``T`` inside a subgame (a vertex mask ``M``)
are needed by the solvers (McNaughton 1993; Zielonka 1998, Sect. 2):

* :func:`attractor` ``Attr_p(T)``: the vertices from which player ``p`` can
  force a visit to ``T``.  A vertex of ``p`` joins when *one* successor is in
  the set, a vertex of the opponent when *all* its successors in ``M`` are.
* :func:`cooperative_attractor`: both players cooperate, i.e. plain backward
  reachability (CoSMo's ``solve_reachability_game(T, {V0, V1})``).
* :func:`force_closure`: nobody cooperates: the vertices from which *every*
  path reaches ``T`` (CoSMo's ``solve_reachability_game(T, {})``, the
  "forced reach" of the template construction).

All three are one worklist algorithm with an out-degree counter per vertex
(the number of successors inside ``M`` not yet in the set).  The worklist is
processed a whole frontier at a time with numpy: the predecessors of the
frontier are gathered from a reverse CSR built once per game (:class:`Arena`),
so every in-edge is looked at once per closure.  This is the same counter
scheme as oink's ``Solver::attractor`` but vectorised per breadth-first
layer: numpy does the per-edge work, Python only loops over the layers.

Dead ends inside ``M`` (no successor in ``M``) never join a universal vertex's
closure: "all successors in the set" is not taken to hold vacuously.  The
games we build are total and every subgame the solvers form is a trap of one
kind or another, so dead ends do not arise there.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrli.solver.game import HUMAN, ROBOT, BoolArray, IntArray, ParityGame

#: Below this many edges the graph kernels stay in numpy (and Python for
#: SCCs): importing SciPy costs 0.2-1 s, more than solving such a game.
SMALL_EDGES = 1 << 20


class Arena:
    """The game graph with forward and reverse CSR arrays, built once.

    ``in_offsets``/``in_sources`` list, for each vertex ``v``, the sources of
    the edges entering ``v`` (in edge-id order).  Vertex and edge indices are
    32-bit when the game is below 2³¹ vertices and edges (4 bytes per edge per
    array instead of 8; numpy indexes with either).
    """

    __slots__ = (
        "game",
        "n",
        "m",
        "owner",
        "offsets",
        "targets",
        "source",
        "in_offsets",
        "in_sources",
        "is_robot",
        "is_human",
        "_stamp",
    )

    def __init__(self, game: ParityGame) -> None:
        self.game = game
        self.n = game.n
        self.m = game.m
        index: Any = np.int32 if max(self.n, self.m) < 2**31 - 1 else np.int64
        self.owner = np.asarray(game.owner, dtype=np.int8)
        self.offsets = np.asarray(game.offsets, dtype=np.int64)
        self.targets = np.asarray(game.targets, dtype=index)
        self.source = np.repeat(np.arange(self.n, dtype=index), np.diff(self.offsets))
        self.in_offsets, self.in_sources = _reverse(self, index)
        self.is_robot = self.owner == ROBOT
        self.is_human = self.owner == HUMAN
        self._stamp = np.zeros(self.n, dtype=np.int64)

    def distinct(self, vertices: IntArray) -> IntArray:
        """The distinct vertices of ``vertices``, one occurrence each, in input order.

        O(k) with a scratch array instead of an O(k log k) sort: write each
        position into ``stamp[v]``; exactly one position per vertex reads its
        own index back, whichever write numpy let win.
        """
        k = vertices.size
        if k <= 1:
            return vertices.copy()
        positions = np.arange(k, dtype=np.int64)
        self._stamp[vertices] = positions
        return vertices[self._stamp[vertices] == positions]

    def player_mask(self, player: int) -> BoolArray:
        """The vertices owned by ``player``."""
        return self.is_robot if player == ROBOT else self.is_human

    def out_degree_in(self, mask: BoolArray) -> IntArray:
        """For each vertex, the number of its out-edges whose target is in ``mask``."""
        inside = mask[self.targets]
        return np.bincount(self.source[inside], minlength=self.n).astype(np.int64)

    def predecessors(self, frontier: IntArray) -> IntArray:
        """Sources of all in-edges of ``frontier`` (with multiplicity)."""
        return gather(self.in_offsets, self.in_sources, frontier)

    def out_edge_ids(self, vertices: IntArray) -> IntArray:
        """Ids of all out-edges of ``vertices``, grouped by vertex, ascending."""
        return ranges(self.offsets, vertices)


def _reverse(arena: Arena, index: Any) -> tuple[IntArray, IntArray]:
    """The reverse CSR ``(in_offsets, in_sources)``: sources ascending within each target."""
    if arena.m < SMALL_EDGES:
        # Small games: a stable argsort, without importing SciPy (whose
        # import alone costs more than solving a game this size).
        in_offsets = np.zeros(arena.n + 1, dtype=np.int64)
        np.cumsum(np.bincount(arena.targets, minlength=arena.n), out=in_offsets[1:])
        return in_offsets, arena.source[np.argsort(arena.targets, kind="stable")]
    # The transpose: SciPy's compressed-column conversion is a counting sort
    # in C, O(n + m) and stable, where an argsort is O(m log m).
    from scipy.sparse import csr_matrix

    forward = csr_matrix(
        (np.ones(arena.m, dtype=np.int8), arena.targets, arena.offsets.astype(index)),
        shape=(arena.n, arena.n),
    )
    reverse = forward.tocsc()
    del forward
    return reverse.indptr.astype(np.int64), reverse.indices.astype(index, copy=False)


def ranges(offsets: IntArray, vertices: IntArray) -> IntArray:
    """Concatenate ``arange(offsets[v], offsets[v+1])`` for ``v`` in ``vertices``."""
    if vertices.size == 0:
        return np.zeros(0, dtype=np.int64)
    starts = offsets[vertices]
    lengths = offsets[vertices + 1] - starts
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    # Position i of the output belongs to block b(i); its value is
    # starts[b] + (i - first_position_of_block_b).
    block_end = np.cumsum(lengths)
    shift = np.repeat(starts - (block_end - lengths), lengths)
    return shift + np.arange(total, dtype=np.int64)


def unique(values: IntArray) -> IntArray:
    """Sorted distinct values (sort-based: on small arrays numpy's hash-based
    ``np.unique`` costs a fixed ~10 ms per call here, measured)."""
    if values.size <= 1:
        return values.copy()
    ordered = np.sort(values)
    keep = np.empty(ordered.size, dtype=bool)
    keep[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    return ordered[keep]


def gather(offsets: IntArray, values: IntArray, vertices: IntArray) -> IntArray:
    """``values`` over the CSR ranges of ``vertices``."""
    return values[ranges(offsets, vertices)]


def _closure(
    arena: Arena,
    target: BoolArray,
    mask: BoolArray | None,
    existential: BoolArray | None,
    all_existential: bool = False,
) -> BoolArray:
    """Least set ``X ⊇ T ∩ M`` closed under: ``v ∈ M`` joins if ``existential[v]``
    and some successor is in ``X``, or if all its successors in ``M`` are in ``X``.
    """
    if mask is None:
        mask = np.ones(arena.n, dtype=bool)
    attr = target & mask
    frontier = np.flatnonzero(attr)
    count: IntArray | None = None
    if not all_existential:
        count = arena.out_degree_in(mask)
    while frontier.size:
        preds = arena.predecessors(frontier)
        if preds.size == 0:
            break
        preds = preds[mask[preds] & ~attr[preds]]
        if preds.size == 0:
            break
        if all_existential:
            new = arena.distinct(preds)
        else:
            assert count is not None
            if existential is not None:
                ex = existential[preds]
                joined_ex = preds[ex]
                universal = preds[~ex]
            else:
                joined_ex = np.zeros(0, dtype=np.int64)
                universal = preds
            # Universal vertices lose one pending successor per in-edge seen.
            np.subtract.at(count, universal, 1)
            joined_univ = universal[count[universal] == 0]
            new = arena.distinct(np.concatenate((joined_ex, joined_univ)))
        attr[new] = True
        frontier = new
    return attr


def attractor(
    arena: Arena, target: BoolArray, player: int, mask: BoolArray | None = None
) -> BoolArray:
    """``Attr_player(target)`` inside the subgame ``mask`` (Zielonka 1998, Def. 2.2)."""
    return _closure(arena, target, mask, arena.player_mask(player))


def cooperative_attractor(
    arena: Arena, target: BoolArray, mask: BoolArray | None = None
) -> BoolArray:
    """Backward reachability of ``target`` inside ``mask`` (both players cooperate)."""
    return _closure(arena, target, mask, None, all_existential=True)


def force_closure(arena: Arena, target: BoolArray, mask: BoolArray | None = None) -> BoolArray:
    """Vertices of ``mask`` from which every path inside ``mask`` reaches ``target``."""
    return _closure(arena, target, mask, None)


def cooperative_safety(arena: Arena, safe: BoolArray, mask: BoolArray | None = None) -> BoolArray:
    """Vertices of ``mask`` from which some infinite path stays in ``safe``.

    The complement of the force closure of ``mask \\ safe`` (CoSMo's
    ``solve_coop_safety_game``), computed as the greatest subset of ``safe``
    in which every vertex keeps a successor.
    """
    if mask is None:
        mask = np.ones(arena.n, dtype=bool)
    return mask & ~force_closure(arena, mask & ~safe, mask)


class ForceLayers:
    """An incrementally growing force closure that records its frontier.

    The template construction grows a region ``R`` in *layers*: close ``R``
    under "every successor is in ``R``", then add a chosen set of vertices
    that have *some* edge into ``R`` and repeat (CoSMo's
    ``find_live_groups_reach`` and ``find_colive_edges_cobuchi`` recompute
    the closure from scratch each time; here the counters persist, so the
    whole sequence of layers costs O(n + m)).

    ``pending(player)`` returns the vertices outside ``R`` (of ``player``, or
    of both players for ``None``) that have at least one edge into ``R``.
    """

    def __init__(self, arena: Arena, mask: BoolArray, seed: BoolArray) -> None:
        self.arena = arena
        self.mask = mask
        self.region = np.zeros(arena.n, dtype=bool)
        self.count = arena.out_degree_in(mask)
        self._touched: list[IntArray] = []
        self.add(np.flatnonzero(seed & mask))

    def add(self, vertices: IntArray) -> None:
        """Add ``vertices`` to ``R`` and close ``R`` again."""
        arena, mask, region, count = self.arena, self.mask, self.region, self.count
        frontier = vertices[~region[vertices]]
        region[frontier] = True
        while frontier.size:
            preds = arena.predecessors(frontier)
            preds = preds[mask[preds] & ~region[preds]]
            if preds.size == 0:
                break
            self._touched.append(preds)
            np.subtract.at(count, preds, 1)
            new = arena.distinct(preds[count[preds] == 0])
            region[new] = True
            frontier = new

    def pending(self, player: int | None) -> IntArray:
        """Sorted vertices outside ``R`` with an edge into ``R``, owned by ``player``."""
        if not self._touched:
            return np.zeros(0, dtype=np.int64)
        touched = unique(np.concatenate(self._touched))
        touched = touched[~self.region[touched]]
        if player is None:
            self._touched = []
            return touched
        mine = self.arena.player_mask(player)[touched]
        # Keep the other player's candidates for a later layer.
        self._touched = [touched[~mine]]
        return touched[mine]

    def edges_into_region(self, vertices: IntArray) -> IntArray:
        """Out-edges of ``vertices`` that end in ``R`` (and in the subgame)."""
        edges = self.arena.out_edge_ids(vertices)
        return edges[self.region[self.arena.targets[edges]]]

    def edges_not_into_region(self, vertices: IntArray) -> IntArray:
        """Out-edges of ``vertices`` inside the subgame that do not end in ``R``."""
        edges = self.arena.out_edge_ids(vertices)
        tgt = self.arena.targets[edges]
        return edges[self.mask[tgt] & ~self.region[tgt]]
