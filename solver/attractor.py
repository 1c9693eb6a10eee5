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

All three are one worklist algorithm with a counter per vertex: the number of
successors that must still join before the vertex does (1 for a vertex of the
attracting player, its number of successors inside ``M`` for the other one,
and a value no decrement can bring to 0 for a vertex outside ``M`` or already
in the set, so that one array says everything and nothing else is looked up
per edge).  The worklist is processed a whole frontier at a time with numpy:
the predecessors of the frontier are gathered from the reverse CSR built once
per game (:class:`Arena`), each of them loses one from its counter, and those
that reach 0 form the next frontier, so every in-edge is looked at once per
closure.  This is the counter scheme of oink's ``Solver::attractor``,
vectorised per breadth-first layer: numpy (and, on large games, SciPy's
compiled row gather) does the per-edge work, Python only loops over layers.
Frontiers are kept sorted, so that the gathers walk the arrays in order.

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

#: Frontiers of at least this many vertices are gathered by SciPy's row
#: indexing on large games (below, numpy's fixed cost per call is smaller).
_ROW_GATHER_MIN = 256


class Arena:
    """The game graph with forward and reverse CSR arrays, built once.

    ``in_offsets``/``in_sources`` list, for each vertex ``v``, the sources of
    the edges entering ``v`` (in edge-id order, so ascending: a parallel edge
    shows as two equal neighbours).  Vertex and edge indices are 32-bit when
    the game is below 2³¹ vertices and edges (4 bytes per edge per array
    instead of 8; numpy indexes with either); the per-vertex counters of the
    closures are 32-bit below 2³⁰ edges.
    """

    __slots__ = (
        "game",
        "n",
        "m",
        "index",
        "counter",
        "owner",
        "offsets",
        "targets",
        "out_degree",
        "in_offsets",
        "in_sources",
        "is_robot",
        "is_human",
        "_source",
        "_rows",
        "_flag",
        "_simple",
        "_known",
    )

    def __init__(self, game: ParityGame) -> None:
        self.game = game
        self.n = game.n
        self.m = game.m
        index: Any = np.int32 if max(self.n, self.m) < 2**31 - 1 else np.int64
        self.index = index
        self.counter: Any = np.int32 if self.m < 2**30 else np.int64
        self.owner = np.asarray(game.owner, dtype=np.int8)
        self.offsets = np.asarray(game.offsets, dtype=np.int64)
        self.targets = np.asarray(game.targets, dtype=index)
        self.out_degree = np.diff(self.offsets).astype(self.counter)
        self._source: IntArray | None = None
        self._rows: Any = None
        self._flag: BoolArray | None = None
        self._simple: bool | None = None
        self._known: list[tuple[int, BoolArray, BoolArray, BoolArray]] = []
        self.in_offsets, self.in_sources, data = _reverse(self, index)
        self.is_robot = self.owner == ROBOT
        self.is_human = self.owner == HUMAN
        if data is not None:
            from scipy.sparse import csr_matrix

            # The reverse graph as a matrix, for SciPy's row gather (its data
            # array is never read, but row indexing copies it: one byte).
            self._rows = csr_matrix(
                (data, self.in_sources, self.in_offsets), shape=(self.n, self.n), copy=False
            )

    @property
    def source(self) -> IntArray:
        """``source[e]``: the vertex edge ``e`` leaves (computed on first use)."""
        if self._source is None:
            self._source = np.repeat(np.arange(self.n, dtype=self.index), self.out_degree)
        return self._source

    def blocked(self) -> int:
        """The counter value of a vertex that cannot join (no decrement brings it to 0)."""
        return int(np.iinfo(self.counter).max)

    def distinct(self, vertices: IntArray) -> IntArray:
        """The distinct vertices of ``vertices``, sorted ascending.

        A large batch is marked in a scratch array of flags and read back in
        order (O(n), sequential); a small one is sorted (O(k log k)).
        """
        k = vertices.size
        if k <= 1:
            return vertices.copy()
        if k * 16 < self.n:
            ordered = np.sort(vertices)
            keep = np.empty(k, dtype=bool)
            keep[0] = True
            np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
            return ordered[keep]
        flag = self._scratch()
        flag[vertices] = True
        out = np.flatnonzero(flag).astype(self.index, copy=False)
        flag[out] = False
        return out

    def parallel_free(self) -> bool:
        """Whether no two edges have the same source and target (one pass, then cached)."""
        if self._simple is None:
            self._simple = ascending_rows(self.in_offsets, self.in_sources)
        return self._simple

    def remember(self, player: int, target: BoolArray, mask: BoolArray, result: BoolArray) -> None:
        """Keep ``Attr_player(target)`` in ``mask``, found by other means, for :func:`attractor`."""
        self._known = [*self._known[-3:], (player, target & mask, mask.copy(), result.copy())]

    def recall(self, player: int, target: BoolArray, mask: BoolArray) -> BoolArray | None:
        """A remembered ``Attr_player(target)`` in ``mask``, or None (O(n) per entry)."""
        for who, known_target, known_mask, result in self._known:
            if (who == player and np.array_equal(known_mask, mask)
                    and np.array_equal(known_target, target & mask)):
                return result.copy()
        return None

    def player_mask(self, player: int) -> BoolArray:
        """The vertices owned by ``player``."""
        return self.is_robot if player == ROBOT else self.is_human

    def out_degree_in(self, mask: BoolArray) -> IntArray:
        """For each vertex, the number of its out-edges whose target is in ``mask``.

        The cheaper of two ways: subtract the in-edges of the vertices outside
        ``mask`` from the out-degrees (when few edges enter them), or count
        the edges into ``mask`` row by row.
        """
        outside = np.flatnonzero(~mask)
        if outside.size == 0:
            return self.out_degree.copy()
        entering = int((self.in_offsets[outside + 1] - self.in_offsets[outside]).sum())
        if entering * 3 < self.m:
            degree = self.out_degree.copy()
            np.add.at(degree, self.predecessors(outside), self.counter(-1))
            return degree
        return row_sums(self.offsets, mask[self.targets], self.counter)

    def predecessors(self, frontier: IntArray) -> IntArray:
        """Sources of all in-edges of ``frontier`` (with multiplicity)."""
        if self._rows is not None and frontier.size >= _ROW_GATHER_MIN:
            rows: IntArray = self._rows[frontier].indices
            return rows
        return gather(self.in_offsets, self.in_sources, frontier)

    def out_edge_ids(self, vertices: IntArray) -> IntArray:
        """Ids of all out-edges of ``vertices``, grouped by vertex (ascending for sorted input)."""
        k = vertices.size
        if k * 8 > self.n and bool(np.all(vertices[1:] > vertices[:-1])):
            # Many, sorted and distinct: flag them and scan the rows in order
            # (sequential passes over bytes instead of a few 8-byte ones per edge).
            flag = self._scratch()
            flag[vertices] = True
            edges = np.flatnonzero(np.repeat(flag, self.out_degree))
            flag[vertices] = False
            return edges
        return ranges(self.offsets, vertices)

    def _scratch(self) -> BoolArray:
        """A per-vertex flag array, all False between uses."""
        if self._flag is None:
            self._flag = np.zeros(self.n, dtype=bool)
        return self._flag


def _reverse(arena: Arena, index: Any) -> tuple[IntArray, IntArray, Any]:
    """The reverse CSR ``(in_offsets, in_sources)``: sources ascending within each
    target; third, on large games, the int8 data array of SciPy's transpose."""
    if arena.m < SMALL_EDGES:
        # Small games: a stable argsort, without importing SciPy (whose
        # import alone costs more than solving a game this size).
        in_offsets = np.zeros(arena.n + 1, dtype=index)
        np.cumsum(np.bincount(arena.targets, minlength=arena.n), out=in_offsets[1:])
        return in_offsets, arena.source[np.argsort(arena.targets, kind="stable")], None
    # The transpose: SciPy's compressed-column conversion is a counting sort
    # in C, O(n + m) and stable, where an argsort is O(m log m).
    from scipy.sparse import csr_matrix

    forward = csr_matrix(
        (np.ones(arena.m, dtype=np.int8), arena.targets, arena.offsets.astype(index)),
        shape=(arena.n, arena.n),
    )
    reverse = forward.tocsc()
    del forward
    return (
        reverse.indptr.astype(index, copy=False),
        reverse.indices.astype(index, copy=False),
        reverse.data,
    )


def ranges(offsets: IntArray, vertices: IntArray) -> IntArray:
    """Concatenate ``arange(offsets[v], offsets[v+1])`` for ``v`` in ``vertices``."""
    if vertices.size == 0:
        return np.zeros(0, dtype=offsets.dtype)
    starts = offsets[vertices]
    lengths = offsets[vertices + 1] - starts
    block_end = np.cumsum(lengths)
    total = int(block_end[-1])
    if total == 0:
        return np.zeros(0, dtype=offsets.dtype)
    # Position i of the output belongs to block b(i); its value is
    # starts[b] + (i - first_position_of_block_b).
    out = np.repeat(starts - (block_end - lengths), lengths)
    out += np.arange(total, dtype=out.dtype)
    return out


def row_sums(offsets: IntArray, flags: BoolArray, dtype: Any) -> IntArray:
    """For each row of the CSR ``offsets``, the number of its entries set in ``flags``."""
    n = len(offsets) - 1
    out = np.zeros(n, dtype=dtype)
    rows = np.flatnonzero(offsets[1:] > offsets[:-1])
    if rows.size:
        # Over the non-empty rows only, each segment of reduceat is one row
        # (the empty rows between two of them add nothing to it).
        out[rows] = np.add.reduceat(flags, offsets[rows], dtype=dtype)
    return out


def ascending_rows(indptr: IntArray, indices: IntArray, strict: bool = True) -> bool:
    """Whether every row of the CSR is ascending (strictly: no value twice in a row)."""
    m = len(indices)
    if m < 2:
        return True
    compare = np.less_equal if strict else np.less
    # wrong[i]: entries i and i+1 are out of order, which is allowed only
    # when i+1 begins a row.
    wrong = compare(indices[1:], indices[:-1])
    starts = np.asarray(indptr[1:-1])
    wrong[starts[(starts > 0) & (starts < m)] - 1] = False
    return not bool(wrong.any())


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


def _counters(arena: Arena, mask: BoolArray, existential: BoolArray | None) -> IntArray:
    """The closure's counters: 1 for an existential vertex of ``mask``, its number
    of successors in ``mask`` for a universal one, blocked outside ``mask``."""
    degree = arena.out_degree_in(mask)
    if existential is not None:
        degree[existential] = 1
    degree[~mask] = arena.blocked()
    return degree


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
    frontier = np.flatnonzero(attr).astype(arena.index, copy=False)
    if frontier.size == 0 or not (mask > attr).any():
        # Nothing to start from, or nothing left that could join.
        return attr
    if all_existential:
        # Everybody joins on one successor: plain backward reachability,
        # with a flag per vertex instead of a counter.
        free = mask & ~attr
        while frontier.size:
            preds = arena.predecessors(frontier)
            preds = preds[free[preds]]
            if preds.size == 0:
                break
            frontier = arena.distinct(preds)
            free[frontier] = False
        attr = mask & ~free
        return attr
    need = _counters(arena, mask, existential)
    blocked = need.dtype.type(arena.blocked())
    minus_one = need.dtype.type(-1)
    need[frontier] = blocked
    while frontier.size:
        preds = arena.predecessors(frontier)
        # One decrement per edge into the frontier (numpy's unbuffered
        # ``add.at`` with the counter's own dtype: its fast path).
        np.add.at(need, preds, minus_one)
        preds = preds[need[preds] <= 0]
        if preds.size == 0:
            break
        frontier = arena.distinct(preds)
        need[frontier] = blocked
        attr[frontier] = True
    return attr


def attractor(
    arena: Arena, target: BoolArray, player: int, mask: BoolArray | None = None
) -> BoolArray:
    """``Attr_player(target)`` inside the subgame ``mask`` (Zielonka 1998, Def. 2.2)."""
    if mask is None:
        mask = np.ones(arena.n, dtype=bool)
    known = arena.recall(player, target, mask)
    if known is not None:
        return known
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
    Each such vertex is recorded once, when its counter first drops without
    reaching 0 (a flag says it is recorded); the ones ``pending`` hands out
    lose their flag, so that, if the caller does not add them, a later layer
    records them again.
    """

    def __init__(self, arena: Arena, mask: BoolArray, seed: BoolArray) -> None:
        self.arena = arena
        self.mask = mask
        self.seed = seed & mask
        self.region = np.zeros(arena.n, dtype=bool)
        self.need = _counters(arena, mask, None)
        self._recorded = np.zeros(arena.n, dtype=bool)
        self._candidates: list[IntArray] = []
        # The players whose layers were handed out, and whether the last
        # ``pending`` came back empty (see ``note_attractor``).
        self._layers_of: set[int | None] = set()
        self._last_empty: list[int | None] = []
        self.add(np.flatnonzero(self.seed).astype(arena.index, copy=False))

    def note_attractor(self, player: int) -> None:
        """Tell the arena ``R = Attr_player(seed)`` in the subgame, if that holds now.

        It holds when every layer handed out so far was ``player``'s and the
        last ``pending(player)`` found none: alternately force-closing and
        adding every vertex of ``player`` with an edge into ``R`` is the
        attractor's own fixpoint, layer by layer.  A later :func:`attractor`
        call for the same sets then costs O(n) instead of O(n + m).
        """
        if self._layers_of <= {player} and self._last_empty == [player]:
            self.arena.remember(player, self.seed, self.mask, self.region)

    def add(self, vertices: IntArray) -> None:
        """Add ``vertices`` to ``R`` and close ``R`` again."""
        arena, region, need, recorded = self.arena, self.region, self.need, self._recorded
        blocked = need.dtype.type(arena.blocked())
        # Any value above every in-degree and below every blocked counter.
        half = blocked // 2
        minus_one = need.dtype.type(-1)
        frontier = vertices[~region[vertices]]
        region[frontier] = True
        need[frontier] = blocked
        while frontier.size:
            preds = arena.predecessors(frontier)
            np.add.at(need, preds, minus_one)
            left = need[preds]
            # In the subgame, outside R, still short of successors in R.
            waiting = preds[(left > 0) & (left < half)]
            waiting = waiting[~recorded[waiting]]
            if waiting.size:
                waiting = arena.distinct(waiting)
                recorded[waiting] = True
                self._candidates.append(waiting)
            preds = preds[left <= 0]
            if preds.size == 0:
                break
            frontier = arena.distinct(preds)
            need[frontier] = blocked
            region[frontier] = True

    def pending(self, player: int | None) -> IntArray:
        """Sorted vertices outside ``R`` with an edge into ``R``, owned by ``player``."""
        out = self._pending(player)
        # A list, not a value: ROBOT is 0, which would equal False.
        self._last_empty = [] if out.size else [player]
        if out.size:
            self._layers_of.add(player)
        return out

    def _pending(self, player: int | None) -> IntArray:
        if not self._candidates:
            return np.zeros(0, dtype=self.arena.index)
        touched = np.sort(np.concatenate(self._candidates))
        touched = touched[~self.region[touched]]
        if player is None:
            self._candidates = []
            self._recorded[touched] = False
            return touched
        mine = self.arena.player_mask(player)[touched]
        # Keep the other player's candidates for a later layer.
        self._candidates = [touched[~mine]]
        out = touched[mine]
        self._recorded[out] = False
        return out

    def edges_into_region(self, vertices: IntArray) -> IntArray:
        """Out-edges of ``vertices`` that end in ``R`` (and in the subgame)."""
        edges = self.arena.out_edge_ids(vertices)
        return edges[self.region[self.arena.targets[edges]]]

    def edges_not_into_region(self, vertices: IntArray) -> IntArray:
        """Out-edges of ``vertices`` inside the subgame that do not end in ``R``."""
        edges = self.arena.out_edge_ids(vertices)
        tgt = self.arena.targets[edges]
        return edges[self.mask[tgt] & ~self.region[tgt]]
