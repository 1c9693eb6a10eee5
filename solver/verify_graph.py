"""Graph kernels of the independent verifier: CSR arrays, SCCs, the parity tree, paths.

This module deliberately shares no code with the solvers (``attractor``,
``scc``, ``zielonka``, ``templates``): a verifier that reused the solver's SCC
routine would inherit its bugs (docs/architecture.md §8, after oink's ``verifier.cpp``).
Everything is whole-array work: the game is a CSR structure of int32 (or
int64) arrays, a subgraph is a sorted array of member vertices with an edge
mask over edge ids, SCCs come from SciPy's compiled
``connected_components(connection="strong")`` (Pearce's variant of Tarjan's
algorithm), and searches advance a whole BFS frontier per numpy step, so no
Python object is created per vertex or per edge.

Conventions: vertices are positions ``0 … n-1``; edges are the ids of the
templates file (positions in its ``edges`` columns).  A strongly connected
component is called *non-trivial* when it contains at least one edge of the
subgraph (two or more vertices, or a self-loop).  The edge set of a
non-trivial component is the set of edges taken infinitely often by some play
(a closed walk can cover it), which is why every emptiness question of the
verifier reduces to questions about such components (Emerson and Lei 1987,
§3; Lichtenstein and Pnueli 1985).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

__all__ = [
    "Bools",
    "Graph",
    "Ints",
    "ParityTree",
    "count_pairs",
    "distinct",
    "first_occurrences",
    "gather_ranges",
    "parity_tree",
    "scc_labels",
    "spans",
    "tally",
]

Bools = npt.NDArray[np.bool_]
Ints = npt.NDArray[np.signedinteger[Any]]

#: Below this fraction of the vertices, a subgraph's edges are gathered from
#: its members' CSR rows instead of filtering the whole edge array.
_GATHER_FRACTION = 16


def index_dtype(count: int) -> type[np.signedinteger[Any]]:
    """The narrowest signed type that holds every index below ``count`` (and -1)."""
    return np.int32 if count < 2**31 - 1 else np.int64


def distinct(values: Any) -> Ints:
    """The sorted distinct values of an integer array.

    By sorting: ``np.unique`` of numpy 2.3+ takes a hash-table path that is
    60 times slower on a few million integers (13 s for 4 M on the benchmark
    machine, against 0.2 s for a sort)."""
    a = np.sort(np.asarray(values).reshape(-1))
    if len(a) < 2:
        return a
    keep = np.empty(len(a), dtype=bool)
    keep[0] = True
    np.not_equal(a[1:], a[:-1], out=keep[1:])
    return a[keep]


def first_occurrences(values: Ints) -> Ints:
    """Indices of the first occurrence of each distinct value, in index order."""
    if len(values) == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.argsort(values, kind="stable")
    s = values[order]
    start = np.empty(len(s), dtype=bool)
    start[0] = True
    np.not_equal(s[1:], s[:-1], out=start[1:])
    return np.sort(order[start])


def tally(keys: Ints) -> tuple[Ints, Ints]:
    """Sorted distinct keys and how often each occurs."""
    s = np.sort(keys)
    if len(s) == 0:
        return s, np.zeros(0, dtype=np.int64)
    start = np.empty(len(s), dtype=bool)
    start[0] = True
    np.not_equal(s[1:], s[:-1], out=start[1:])
    at = np.flatnonzero(start)
    return s[at], np.diff(np.append(at, len(s)))


def count_pairs(keys: Ints, size: int) -> tuple[Ints, Ints]:
    """:func:`tally` of keys below ``size``: by one ``bincount`` when the key
    space is small (the usual case: few components times few groups), by a
    sort otherwise."""
    if size <= 1 << 22:
        counts = np.bincount(keys, minlength=size)
        present = np.flatnonzero(counts)
        return present, counts[present]
    return tally(keys)


def spans(lo: Ints, hi: Ints) -> Ints:
    """Concatenated ``range(lo[i], hi[i])`` for every i, in order."""
    counts = hi - lo
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    # Each output position minus the start of its block is its rank in the block.
    shift = np.repeat(lo - (np.cumsum(counts) - counts), counts)
    return shift + np.arange(total, dtype=np.int64)


def gather_ranges(offsets: Ints, rows: Ints) -> Ints:
    """Concatenated ``range(offsets[r], offsets[r + 1])`` for the ``rows``, in row order."""
    return spans(offsets[rows], offsets[rows + 1])


def scc_labels(k: int, ls: Ints, lt: Ints, parallel: bool = True) -> tuple[Ints, int]:
    """Non-trivial SCCs of the graph on positions 0 … k-1 with the edges
    ``ls[i] → lt[i]`` (sorted by source): ``(labels, count)``, the label of a
    position being its component's number, ``-1`` if its component is
    trivial (one vertex, no self-loop).  Components are numbered in the order
    of their smallest position, so the result does not depend on SciPy's
    numbering.  ``parallel=False`` promises that no edge is repeated."""
    dt = index_dtype(max(k, len(ls)) + 1)
    if k == 0:
        return np.zeros(0, dtype=dt), 0
    indptr = np.zeros(k + 1, dtype=dt)
    np.cumsum(np.bincount(ls, minlength=k), out=indptr[1:])
    indices = lt.astype(dt, copy=parallel)
    if parallel:
        # SciPy's strong components never return on a CSR matrix with a
        # repeated entry (SciPy 1.17: 0→1 twice, 1→2, 2→0 hangs), so parallel
        # edges are merged first (this sorts each row in place).
        merged = csr_matrix((np.ones(len(indices), dtype=np.int8), indices, indptr), shape=(k, k))
        merged.sum_duplicates()
        indices, indptr = merged.indices, merged.indptr
    # The weights are never read: a zero-stride array keeps SciPy from
    # allocating 8 bytes per edge for them.
    weights = np.broadcast_to(np.float64(1.0), (len(indices),))
    graph = csr_matrix((weights, indices, indptr), shape=(k, k))
    count, lab = connected_components(graph, directed=True, connection="strong")
    keep = np.bincount(lab, minlength=count) >= 2
    keep[lab[ls[ls == lt]]] = True
    # A component's first position is its smallest.
    first = np.full(count, k, dtype=np.int64)
    np.minimum.at(first, lab, np.arange(k, dtype=np.int64))
    kept = np.flatnonzero(keep)
    kept = kept[np.argsort(first[kept], kind="stable")]
    rank = np.full(count, -1, dtype=dt)
    rank[kept] = np.arange(len(kept), dtype=dt)
    return rank[lab], len(kept)


def _has_parallel_edges(n: int, tgt_o: Ints, out_off: Ints) -> bool:
    """Whether two edges have the same source and target (``tgt_o`` in source order)."""
    if len(tgt_o) < 2:
        return False
    dt = index_dtype(max(n, len(tgt_o)) + 1)
    rows = csr_matrix(
        (np.ones(len(tgt_o), dtype=np.int8), tgt_o.astype(dt), out_off.astype(dt)), shape=(n, n)
    )
    rows.sum_duplicates()
    return bool(rows.nnz != len(tgt_o))


class Graph:
    """A game graph as CSR arrays, edge ids preserved.

    ``src``/``tgt`` are indexed by edge id.  The out-CSR lists each vertex's
    edges in id order (``out_edges(v)``); when the file already groups its
    edges by source (every binary file does) the CSR is the edge columns
    themselves and costs nothing.  The in-CSR is built on first use only.
    """

    def __init__(self, n: int, source: Any, target: Any, priority: Any) -> None:
        src = np.asarray(source).reshape(-1)
        m = len(src)
        dt = index_dtype(max(n, m) + 1)
        self.n, self.m = n, m
        self.src: Ints = np.ascontiguousarray(src, dtype=dt)
        self.tgt: Ints = np.ascontiguousarray(np.asarray(target).reshape(-1), dtype=dt)
        self.prio: Ints = np.ascontiguousarray(np.asarray(priority).reshape(-1), dtype=np.int64)
        grouped = m < 2 or bool(np.all(self.src[1:] >= self.src[:-1]))
        # out_order[p] = id of the p-th edge in source order (None: the identity).
        self.out_order: Ints | None = (
            None if grouped else np.argsort(self.src, kind="stable").astype(dt)
        )
        self.out_off = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.src, minlength=n), out=self.out_off[1:])
        self.tgt_o: Ints = self.tgt if self.out_order is None else self.tgt[self.out_order]
        self.src_o: Ints = self.src if self.out_order is None else self.src[self.out_order]
        #: Whether some edge repeats another's source and target (SCC inputs then need merging).
        self.parallel = _has_parallel_edges(n, self.tgt_o, self.out_off)
        self._in_off: Ints | None = None
        self._in_edges: Ints | None = None
        # Scratch, restored after each use: position of a vertex in a member list.
        self._pos = np.full(n, -1, dtype=dt)

    # -- adjacency -------------------------------------------------------------------------

    def edge_ids(self, positions: Ints) -> Ints:
        """Edge ids of positions in the out-CSR."""
        return positions if self.out_order is None else self.out_order[positions]

    def out_edges(self, v: int) -> Ints:
        """Ids of the edges leaving ``v``, in id order."""
        lo, hi = int(self.out_off[v]), int(self.out_off[v + 1])
        if self.out_order is None:
            return np.arange(lo, hi, dtype=np.int64)
        return self.out_order[lo:hi]

    def out_degree(self, edge_ok: Bools | None = None) -> Ints:
        """Per vertex, the number of out-edges (those with ``edge_ok``, if given)."""
        if edge_ok is None:
            return np.diff(self.out_off)
        return np.bincount(self.src[edge_ok], minlength=self.n)

    def _in_csr(self) -> tuple[Ints, Ints]:
        if self._in_off is None or self._in_edges is None:
            # Any order within a target will do (reachability only); the
            # unstable sort is twice as fast as the stable one.
            self._in_edges = np.argsort(self.tgt).astype(self.src.dtype)
            off = np.zeros(self.n + 1, dtype=np.int64)
            np.cumsum(np.bincount(self.tgt, minlength=self.n), out=off[1:])
            self._in_off = off
        return self._in_off, self._in_edges

    # -- strongly connected components ---------------------------------------------------

    def sccs(
        self, members: Ints, edge_ok: Bools | None = None, within: Ints | None = None
    ) -> tuple[Ints, int]:
        """Non-trivial SCCs of a subgraph, as labels aligned with ``members``.

        The subgraph has the vertices ``members`` (sorted, distinct) and the
        edges between them with ``edge_ok`` (all edges if None); with
        ``within`` (labels aligned with ``members``) only the edges whose two
        ends have the same label.  Returns ``(labels, count)``: the label of
        each member is its component's number, ``-1`` if its component is
        trivial (a single vertex without a self-loop); components are
        numbered in the order of their smallest vertex, so the result does
        not depend on SciPy's numbering.
        """
        if len(members) == 0:
            return np.zeros(0, dtype=self.src.dtype), 0
        # Members are sorted, so positions order like vertices.
        ls, lt = self.subgraph_edges(members, edge_ok, within)
        return scc_labels(len(members), ls, lt, self.parallel)

    def subgraph_edges(
        self, members: Ints, edge_ok: Bools | None = None, within: Ints | None = None
    ) -> tuple[Ints, Ints]:
        """Source and target positions in ``members`` of the edges of the
        subgraph of :meth:`sccs`, sorted by source."""
        k, n = len(members), self.n
        pos = self._pos
        if k * _GATHER_FRACTION < n:
            # A small subgraph: read its members' CSR rows only.
            pos[members] = np.arange(k, dtype=pos.dtype)
            try:
                p = gather_ranges(self.out_off, members)
                lt = pos[self.tgt_o[p]]
                inside = lt >= 0
                p, lt = p[inside], lt[inside]
                ls = pos[self.src_o[p]]
            finally:
                pos[members] = -1
            if edge_ok is not None:
                ok = edge_ok[self.edge_ids(p)]
                ls, lt = ls[ok], lt[ok]
            if within is not None:
                ok = within[ls] == within[lt]
                ls, lt = ls[ok], lt[ok]
            return ls, lt
        # A large one: one pass over the edge columns, with a key per vertex
        # (-1 outside the members, else the ``within`` label).
        sel: Bools | None = None
        if k < n or within is not None:
            key = np.full(n, -1, dtype=pos.dtype)
            key[members] = 0 if within is None else within
            ks = key[self.src_o]
            sel = ks >= 0
            sel &= ks == key[self.tgt_o]
            del ks, key
        if edge_ok is not None:
            ok_o = edge_ok if self.out_order is None else edge_ok[self.out_order]
            sel = ok_o.copy() if sel is None else (sel & ok_o)
        s = self.src_o if sel is None else self.src_o[sel]
        t = self.tgt_o if sel is None else self.tgt_o[sel]
        if k == n:  # the members are all vertices: positions are vertices
            return s, t
        pos[members] = np.arange(k, dtype=pos.dtype)
        try:
            return pos[s], pos[t]
        finally:
            pos[members] = -1

    # -- paths -----------------------------------------------------------------------------

    def path(
        self,
        start: Sequence[int],
        is_goal: Bools,
        inside: Bools,
        edge_ok: Bools,
        *,
        nonempty: bool = False,
    ) -> list[int] | None:
        """Edge ids of a shortest path from a start vertex to a goal vertex.

        Breadth-first search over the edges ``e`` with ``edge_ok[e]`` whose
        target is ``inside``.  With ``nonempty`` the path has at least one
        edge even if a start vertex is a goal (used to close cycles).
        Returns ``None`` when no goal is reachable.  The search advances a
        whole level at a time but scans the level's edges in the order of a
        one-vertex-at-a-time queue (vertices in discovery order, each one's
        edges in id order), and a vertex's parent is the first edge that
        reaches it, so the path is the one that queue would find: ties are
        broken by edge id order and the result is deterministic.
        """
        order: list[int] = []
        for s in start:
            if not nonempty and is_goal[s]:
                return []
            if s not in order:
                order.append(s)
        seen = np.zeros(self.n, dtype=bool)
        parent = np.full(self.n, -1, dtype=np.int64)
        frontier = np.asarray(order, dtype=np.int64)
        seen[frontier] = True
        while len(frontier):
            p = gather_ranges(self.out_off, frontier)
            owner = np.repeat(frontier, self.out_off[frontier + 1] - self.out_off[frontier])
            e = self.edge_ids(p)
            w = self.tgt_o[p]
            ok = edge_ok[e] & inside[w]
            e, w, owner = e[ok], w[ok], owner[ok]
            hit = np.flatnonzero(is_goal[w])
            if len(hit):
                i = int(hit[0])
                edges = [int(e[i])]
                x = int(owner[i])
                while parent[x] >= 0:
                    pe = int(parent[x])
                    edges.append(pe)
                    x = int(self.src[pe])
                edges.reverse()
                return edges
            new = ~seen[w]
            w, e = w[new], e[new]
            first = first_occurrences(w)
            frontier = w[first].astype(np.int64)
            parent[frontier] = e[first]
            seen[frontier] = True
        return None

    def backward_reach(self, goal: Bools, edge_ok: Bools | None = None) -> Bools:
        """Vertices with a path (over ``edge_ok`` edges, all if None) to a ``goal`` vertex."""
        reached = goal.copy()
        if reached.all():
            return reached
        in_off, in_edges = self._in_csr()
        frontier = np.flatnonzero(goal)
        while len(frontier):
            e = in_edges[gather_ranges(in_off, frontier)]
            if edge_ok is not None:
                e = e[edge_ok[e]]
            u = self.src[e]
            u = distinct(u[~reached[u]])
            reached[u] = True
            frontier = u
        return reached


@dataclass(frozen=True, eq=False)
class ParityTree:
    """The laminar family of SCCs used by every cycle question of the verifier.

    Roots are the non-trivial SCCs of a subgraph; the children of a node K
    with top priority q are the non-trivial SCCs of K minus its vertices of
    priority q.  Nodes are numbered breadth first: by depth, then by the
    number of their parent, then by their smallest vertex.

    ``top[i]``, ``parent[i]`` (-1 for a root) and ``depth[i]`` describe node
    ``i``; ``levels[d]`` is ``(vertices, nodes)``: the vertices lying in a
    node of depth ``d`` (sorted) and that node for each; ``deepest[v]`` is
    the deepest node containing ``v`` (-1 if none).
    """

    top: Ints
    parent: Ints
    depth: Ints
    levels: tuple[tuple[Ints, Ints], ...]
    deepest: Ints

    def __len__(self) -> int:
        return len(self.top)

    def vertices(self, i: int) -> Ints:
        """The vertices of node ``i``, sorted."""
        verts, nodes = self.levels[int(self.depth[i])]
        return verts[nodes == i]

    def members(self, i: int, n: int) -> Bools:
        """Node ``i`` as a vertex mask."""
        mask = np.zeros(n, dtype=bool)
        mask[self.vertices(i)] = True
        return mask

    def nearest(self, keep: Bools) -> Ints:
        """Per node, its nearest ancestor-or-self ``j`` with ``keep[j]`` (-1 if none).
        Parents are numbered before their children, so one pass suffices."""
        out = np.where(keep, np.arange(len(self.top)), -1)
        for d in range(1, len(self.levels)):
            at = np.flatnonzero(self.depth == d)
            open_ = at[out[at] < 0]
            out[open_] = out[self.parent[open_]]
        return out

    def touching(self, vertices: Ints) -> Bools:
        """Per node, whether it contains one of ``vertices``."""
        hit = np.zeros(len(self.top), dtype=bool)
        cur = distinct(self.deepest[vertices])
        cur = cur[cur >= 0]
        while len(cur):
            cur = cur[~hit[cur]]
            hit[cur] = True
            cur = distinct(self.parent[cur])
            cur = cur[cur >= 0]
        return hit

    def restricted(self, keep: Bools) -> ParityTree:
        """The tree of a subset of the vertices that every node lies inside
        or outside of (``keep`` over vertices); node numbers are kept."""
        levels = []
        for verts, nodes in self.levels:
            inside = keep[verts]
            levels.append((verts[inside], nodes[inside]))
        deepest = np.where(keep, self.deepest, -1)
        return ParityTree(self.top, self.parent, self.depth, tuple(levels), deepest)

    def count_inside(self, keep: Bools) -> int:
        """How many nodes lie inside ``keep``."""
        return int(sum(len(distinct(nodes[keep[verts]])) for verts, nodes in self.levels))


def parity_tree(g: Graph, members: Ints, edge_ok: Bools | None) -> ParityTree:
    """The parity tree of the subgraph (``members``, ``edge_ok``).

    Every strongly connected edge set S whose largest priority is exactly q
    lies in exactly one node with top q (S lies in some root; while the
    node's top exceeds q, S avoids the top vertices and so lies in a child).
    Hence "is there a cycle with maximum priority q and property P" is
    answered by looking inside the nodes with top q only, which is the
    classical SCC-based parity emptiness check (e.g. King, Kupferman and
    Vardi 2001, doi:10.1007/3-540-44802-0_3).  The tree is built one depth at
    a time: one SCC pass splits every node of a depth at once (edges between
    different nodes are dropped), so the cost is O(h·(n+m)) for a tree of
    height h ≤ d, the number of priorities.
    """
    prio = g.prio
    tops: list[Ints] = []
    parents: list[Ints] = []
    depths: list[Ints] = []
    levels: list[tuple[Ints, Ints]] = []
    deepest = np.full(g.n, -1, dtype=g.src.dtype)
    members = np.asarray(members, dtype=np.int64)
    labels, count = g.sccs(members, edge_ok)
    parent_of = np.full(count, -1, dtype=np.int64)
    base = 0
    depth = 0
    while count:
        inside = labels >= 0
        verts, lab = members[inside], labels[inside].astype(np.int64)
        top = np.full(count, -1, dtype=np.int64)
        np.maximum.at(top, lab, prio[verts])
        nodes = lab + base
        levels.append((verts, nodes))
        deepest[verts] = nodes
        tops.append(top)
        parents.append(parent_of)
        depths.append(np.full(count, depth, dtype=np.int64))
        rest = prio[verts] != top[lab]
        members, within = verts[rest], lab[rest]
        labels, new_count = g.sccs(members, edge_ok, within)
        # Breadth-first numbering: children by their parent's number, then
        # by smallest vertex (the order sccs already gives).
        first = np.full(new_count, len(members), dtype=np.int64)
        np.minimum.at(first, labels[labels >= 0], np.flatnonzero(labels >= 0))
        child_parent = within[first] if new_count else np.zeros(0, dtype=np.int64)
        order = np.argsort(child_parent, kind="stable")
        rank = np.empty(new_count, dtype=np.int64)
        rank[order] = np.arange(new_count)
        if new_count:
            labels = np.where(labels >= 0, rank[np.maximum(labels, 0)], -1)
        parent_of = child_parent[order] + base
        base += count
        count = new_count
        depth += 1
    def cat(parts: list[Ints]) -> Ints:
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)

    return ParityTree(cat(tops), cat(parents), cat(depths), tuple(levels), deepest)
