"""Graph primitives of the independent verifier: SCCs, the parity tree, paths.

This module deliberately shares no code with the solvers (``attractor``,
``scc``, ``zielonka``, ``templates``): a verifier that reused the solver's SCC
routine would inherit its bugs (docs/architecture.md §8, after oink's ``verifier.cpp``).
The traversals work on plain Python lists, which are faster to index one
element at a time than numpy arrays, and are iterative, so a 70k-vertex game
needs no recursion limit; SCCs of large subgraphs go to SciPy's C routine when
SciPy is installed (same results, checked against Tarjan and networkx in the
tests).

Conventions: vertices are positions ``0 … n-1``; edges are the ids of the
templates file (positions in its ``edges`` columns).  A *subgraph* is given by
a list of member vertices and an ``edge_ok`` bytearray over edge ids; an edge
belongs to the subgraph iff ``edge_ok[e]`` and both its ends are members.

A strongly connected component is called *non-trivial* when it contains at
least one edge of the subgraph (two or more vertices, or a self-loop).  The
edge set of a non-trivial component is the set of edges taken infinitely
often by some play (a closed walk can cover it), which is why every emptiness
question of the verifier reduces to questions about such components
(Emerson and Lei 1987, §3; Lichtenstein and Pnueli 1985).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

try:  # SciPy's SCC routine (C) is used for large subgraphs when it is installed.
    from scipy.sparse import csr_matrix as _csr_matrix
    from scipy.sparse.csgraph import connected_components as _connected_components
except ImportError:  # pragma: no cover - exercised only without SciPy
    _connected_components = None

#: Subgraphs with at least this many vertices go to SciPy when it is available.
SCIPY_MIN_VERTICES = 256

__all__ = ["Graph", "ParityNode", "Pred", "parity_tree"]

#: A membership test or edge filter; any truthy result counts (bytearray.__getitem__ works).
Pred = Callable[[int], object]


class Graph:
    """An edge-id-preserving adjacency structure with reusable scratch space.

    ``out[v]`` lists the ids of the edges leaving ``v`` in id order.  The
    scratch lists (``_index``, ``_low``, ``_member``) are allocated once and
    restored after every call, so that the thousands of small SCC calls of a
    refinement do not each pay O(n) for fresh arrays.
    """

    def __init__(
        self, n: int, source: Sequence[int], target: Sequence[int], priority: Sequence[int]
    ) -> None:
        self.n = n
        self.m = len(source)
        self.src: list[int] = list(source)
        self.tgt: list[int] = list(target)
        self.prio: list[int] = list(priority)
        self._src_np = np.asarray(self.src, dtype=np.int64).reshape(-1)
        self._tgt_np = np.asarray(self.tgt, dtype=np.int64).reshape(-1)
        # Edge ids grouped by source (resp. target), id order kept within a group.
        by_src = np.argsort(self._src_np, kind="stable")
        by_tgt = np.argsort(self._tgt_np, kind="stable")
        self._off_np = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(self._src_np, minlength=n), out=self._off_np[1:])
        in_off = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(self._tgt_np, minlength=n), out=in_off[1:])
        self._out_np = by_src
        o, io = self._off_np.tolist(), in_off.tolist()
        bs, bt = by_src.tolist(), by_tgt.tolist()
        self.out: list[list[int]] = [bs[o[v] : o[v + 1]] for v in range(n)]
        self.inc: list[list[int]] = [bt[io[v] : io[v + 1]] for v in range(n)]
        self._index = [0] * n
        self._low = [0] * n
        self._member = bytearray(n)
        self._pos = np.full(n, -1, dtype=np.int64)
        self.use_scipy = _connected_components is not None

    # -- strongly connected components ---------------------------------------------------

    def sccs(
        self,
        members: Iterable[int],
        edge_ok: bytearray,
        roots: Iterable[int] | None = None,
    ) -> list[list[int]]:
        """Non-trivial SCCs of the subgraph induced by ``members`` and ``edge_ok``.

        With ``roots``, only the components that contain a root are returned.
        Each component is sorted and components are ordered by their smallest
        vertex, so the result does not depend on the algorithm used: Tarjan's
        (below) or, for large subgraphs when SciPy is installed, SciPy's
        ``connected_components(connection="strong")`` (Pearce's variant of
        Tarjan's algorithm, in C).  Both are cross-checked in the tests.
        """
        mlist = list(members)
        if self.use_scipy and len(mlist) >= SCIPY_MIN_VERTICES:
            comps = self._sccs_scipy(mlist, edge_ok)
        else:
            comps = self._sccs_tarjan(mlist, edge_ok, roots)
        if roots is not None:
            wanted = set(roots)
            comps = [c for c in comps if not wanted.isdisjoint(c)]
        for c in comps:
            c.sort()
        comps.sort(key=lambda c: c[0])
        return comps

    def _sccs_scipy(self, mlist: list[int], edge_ok: bytearray) -> list[list[int]]:
        assert _connected_components is not None
        mem = np.asarray(mlist, dtype=np.int64)
        k = len(mem)
        pos = self._pos
        pos[mem] = np.arange(k)
        try:
            starts = self._off_np[mem]
            counts = self._off_np[mem + 1] - starts
            total = int(counts.sum())
            before = np.cumsum(counts) - counts
            edges = self._out_np[np.repeat(starts - before, counts) + np.arange(total)]
            ok = np.frombuffer(edge_ok, dtype=np.uint8)
            edges = edges[ok[edges] != 0]
            t = pos[self._tgt_np[edges]]
            inside = t >= 0
            t = t[inside]
            s = pos[self._src_np[edges[inside]]]
        finally:
            pos[mem] = -1
        graph = _csr_matrix((np.ones(len(s), dtype=np.int32), (s, t)), shape=(k, k))
        ncomp, labels = _connected_components(graph, directed=True, connection="strong")
        keep = np.bincount(labels, minlength=ncomp) >= 2
        keep[labels[s[s == t]]] = True
        chosen = keep[labels]
        verts, labs = mem[chosen], labels[chosen]
        order = np.lexsort((verts, labs))
        verts, labs = verts[order], labs[order]
        cuts = np.flatnonzero(np.diff(labs)) + 1
        return [part.tolist() for part in np.split(verts, cuts)] if len(verts) else []

    def _sccs_tarjan(
        self, mlist: list[int], edge_ok: bytearray, roots: Iterable[int] | None
    ) -> list[list[int]]:
        """Tarjan's algorithm (Tarjan 1972, doi:10.1137/0201010) with an
        explicit stack of (vertex, next out-edge position) frames; with
        ``roots`` only the part reachable from them is explored."""
        member = self._member
        for v in mlist:
            member[v] = 1
        index, low = self._index, self._low
        out, tgt = self.out, self.tgt
        visited: list[int] = []
        stack: list[int] = []
        found: list[list[int]] = []
        counter = 1
        # index[v]: 0 = unvisited, > 0 = DFS number while v is on the Tarjan
        # stack, -1 once v's component is closed (so it no longer lowers links).
        for r in mlist if roots is None else roots:
            if not member[r] or index[r] != 0:
                continue
            index[r] = low[r] = counter
            counter += 1
            visited.append(r)
            stack.append(r)
            frames: list[tuple[int, int]] = [(r, 0)]
            while frames:
                v, i = frames[-1]
                edges = out[v]
                descended = False
                while i < len(edges):
                    e = edges[i]
                    i += 1
                    if not edge_ok[e]:
                        continue
                    w = tgt[e]
                    if not member[w]:
                        continue
                    iw = index[w]
                    if iw == 0:
                        frames[-1] = (v, i)
                        index[w] = low[w] = counter
                        counter += 1
                        visited.append(w)
                        stack.append(w)
                        frames.append((w, 0))
                        descended = True
                        break
                    if iw > 0 and iw < low[v]:
                        low[v] = iw
                if descended:
                    continue
                frames.pop()
                if low[v] == index[v]:
                    comp: list[int] = []
                    while True:
                        w = stack.pop()
                        index[w] = -1
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1 or self._has_loop(v, edge_ok):
                        found.append(comp)
                if frames:
                    u = frames[-1][0]
                    if low[v] < low[u]:
                        low[u] = low[v]
        for v in visited:
            index[v] = 0
        for v in mlist:
            member[v] = 0
        return found

    def _has_loop(self, v: int, edge_ok: bytearray) -> bool:
        tgt = self.tgt
        return any(edge_ok[e] and tgt[e] == v for e in self.out[v])

    # -- paths -----------------------------------------------------------------------------

    def path(
        self,
        start: Iterable[int],
        is_goal: Pred,
        inside: Pred,
        edge_ok: Pred,
        *,
        nonempty: bool = False,
    ) -> list[int] | None:
        """Edge ids of a shortest path from a start vertex to a goal vertex.

        Breadth-first search over the edges ``e`` with ``edge_ok(e)`` whose
        target satisfies ``inside``.  With ``nonempty`` the path has at least
        one edge even if a start vertex is a goal (used to close cycles).
        Returns ``None`` when no goal is reachable.  Ties are broken by edge
        id order, so the result is deterministic.
        """
        parent: dict[int, int] = {}
        queue: deque[int] = deque()
        seen: set[int] = set()
        for s in start:
            if not nonempty and is_goal(s):
                return []
            if s not in seen:
                seen.add(s)
                queue.append(s)
        starts = set(seen)
        out, tgt = self.out, self.tgt
        while queue:
            v = queue.popleft()
            for e in out[v]:
                if not edge_ok(e):
                    continue
                w = tgt[e]
                if not inside(w):
                    continue
                if is_goal(w):
                    edges = [e]
                    x = v
                    while x not in starts:
                        pe = parent[x]
                        edges.append(pe)
                        x = self.src[pe]
                    edges.reverse()
                    return edges
                if w not in seen:
                    seen.add(w)
                    parent[w] = e
                    queue.append(w)
        return None

    def backward_reach(self, goal: Iterable[int], edge_ok: Pred) -> bytearray:
        """Vertices with a path (over ``edge_ok`` edges) to a ``goal`` vertex."""
        reached = bytearray(self.n)
        queue: deque[int] = deque()
        for v in goal:
            if not reached[v]:
                reached[v] = 1
                queue.append(v)
        inc, src = self.inc, self.src
        while queue:
            w = queue.popleft()
            for e in inc[w]:
                u = src[e]
                if not reached[u] and edge_ok(e):
                    reached[u] = 1
                    queue.append(u)
        return reached


@dataclass(frozen=True)
class ParityNode:
    """A node of the parity tree: a non-trivial SCC and its top priority.

    ``vertices`` is strongly connected in its subgraph; ``top`` is the largest
    priority among them; ``parent`` is the index of the enclosing node (-1 for
    a root).
    """

    vertices: tuple[int, ...]
    top: int
    parent: int


def parity_tree(g: Graph, members: Iterable[int], edge_ok: bytearray) -> list[ParityNode]:
    """The laminar family of SCCs used by every cycle question of the verifier.

    Roots are the non-trivial SCCs of the subgraph; the children of a node K
    with top priority q are the non-trivial SCCs of K minus its vertices of
    priority q.  Every strongly connected edge set S whose largest priority is
    exactly q lies in exactly one node with top q (S lies in some root; while
    the node's top exceeds q, S avoids the top vertices and so lies in a
    child).  Hence "is there a cycle with maximum priority q and property P"
    is answered by looking inside the nodes with top q only, which is the
    classical SCC-based parity emptiness check (e.g. King, Kupferman and
    Vardi 2001, doi:10.1007/3-540-44802-0_3) and costs O(d·(n+m)) for d
    priorities.  Nodes are listed parents before children.
    """
    prio = g.prio
    nodes: list[ParityNode] = []
    work: deque[tuple[list[int], int]] = deque((c, -1) for c in g.sccs(members, edge_ok))
    while work:
        comp, parent = work.popleft()
        top = max(prio[v] for v in comp)
        me = len(nodes)
        nodes.append(ParityNode(tuple(comp), top, parent))
        rest = [v for v in comp if prio[v] != top]
        if rest:
            work.extend((c, me) for c in g.sccs(rest, edge_ok))
    return nodes
