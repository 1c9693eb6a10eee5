"""Strongly connected components of a subgraph, in O(n + m).

:func:`strongly_connected_components` runs SciPy's compiled routine; the
reference implementation :func:`_tarjan` is Tarjan's algorithm (R. E.
Tarjan, *Depth-first search and linear graph algorithms*, SIAM J. Comput.
1(2), 1972, doi:10.1137/0201010) with an explicit call stack instead of
recursion, so that paths of a million vertices do not hit Python's
recursion limit.  It is the same bookkeeping as networkx's
``strongly_connected_components`` (index, low-link, an explicit DFS stack of
(vertex, next edge position)) but over CSR int lists.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrli.solver.attractor import SMALL_EDGES, ascending_rows, gather, ranges, row_sums, unique
from hrli.solver.game import BoolArray, IntArray

# Below this many vertices the plain Tarjan loop is used directly.
_HYBRID_MIN = 4096


def _reach(offsets: IntArray, values: IntArray, start: int, inside: BoolArray) -> BoolArray:
    """Vertices of ``inside`` reachable from ``start`` along the CSR ``offsets/values``."""
    seen = np.zeros(len(inside), dtype=bool)
    seen[start] = True
    frontier = np.array([start], dtype=np.int64)
    while frontier.size:
        nxt = gather(offsets, values, frontier)
        nxt = nxt[inside[nxt] & ~seen[nxt]]
        nxt = unique(nxt)
        seen[nxt] = True
        frontier = nxt
    return seen


def _trim(
    offsets: IntArray,
    targets: IntArray,
    in_offsets: IntArray,
    in_sources: IntArray,
    inside: BoolArray,
) -> BoolArray:
    """Remove, repeatedly, vertices without a successor or without a predecessor
    inside; none of them lies on a cycle.  O(n + m) with degree counters."""
    n = len(inside)
    inside = inside.copy()
    src = np.repeat(np.arange(n, dtype=np.int64), np.diff(offsets))
    kept = inside[src] & inside[targets]
    outdeg = np.bincount(src[kept], minlength=n)
    indeg = np.bincount(targets[kept], minlength=n)
    frontier = np.flatnonzero(inside & ((outdeg == 0) | (indeg == 0)))
    inside[frontier] = False
    while frontier.size:
        succ = gather(offsets, targets, frontier)
        succ = succ[inside[succ]]
        pred = gather(in_offsets, in_sources, frontier)
        pred = pred[inside[pred]]
        np.subtract.at(indeg, succ, 1)
        np.subtract.at(outdeg, pred, 1)
        cand = unique(np.concatenate((succ, pred)))
        cand = cand[(indeg[cand] == 0) | (outdeg[cand] == 0)]
        inside[cand] = False
        frontier = cand
    return inside


def strongly_connected_components(
    offsets: IntArray,
    targets: IntArray,
    mask: BoolArray | None = None,
    in_offsets: IntArray | None = None,
    in_sources: IntArray | None = None,
    simple: bool = False,
) -> tuple[IntArray, int]:
    """Label the SCCs of the subgraph induced by ``mask``.

    Returns ``(component, count)``: ``component[v]`` is the SCC number of
    ``v`` (``0 … count-1``) or ``-1`` outside the mask.  ``simple`` says the
    caller knows there are no parallel edges (:meth:`Arena.parallel_free`).

    The subgraph (edges with both ends in the mask) is handed to SciPy's
    compiled SCC routine (``scipy.sparse.csgraph.connected_components`` with
    ``connection="strong"``, Pearce's iterative version of Tarjan's
    algorithm, D. J. Pearce, *A space-efficient algorithm for finding
    strongly connected components*, IPL 116(1), 2016), O(n + m) in C; the
    pure-Python :func:`_tarjan` below is kept as the reference the tests
    compare it with.  Given the reverse CSR ``in_offsets``/``in_sources``
    (sources ascending within each row, as :class:`~hrli.solver.attractor.Arena`
    builds it), the routine runs on the reverse graph, which has the same
    SCCs and whose parallel edges are neighbours.  Below ``SMALL_EDGES``
    edges, where importing SciPy would cost more than the whole computation,
    :func:`_hybrid` runs instead.
    """
    n = len(offsets) - 1
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0
    if len(targets) < SMALL_EDGES:
        # No SciPy import for a small game: trimming, a forward-backward
        # split and Tarjan's loop (below) are faster than the import itself.
        return _hybrid(offsets, targets, mask, in_offsets, in_sources)
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    index: Any = np.int32 if n < 2**31 - 1 and len(targets) < 2**31 - 1 else np.int64
    if in_offsets is not None and in_sources is not None:
        indptr, indices = _subgraph(in_offsets, in_sources, mask, index)
    else:
        indptr, indices = _subgraph(offsets, targets, mask, index)
    if not simple:
        indptr, indices = _simple(indptr, indices, index)
    # The routine reads the structure only; a broadcast 1.0 stands for the
    # weights, so no array of 8 bytes per edge is allocated.
    weights = np.broadcast_to(np.float64(1.0), indices.shape)
    graph = csr_matrix((weights, indices, indptr), shape=(n, n), copy=False)
    count, labels = connected_components(graph, directed=True, connection="strong")
    del graph, indices, indptr
    if mask is None:
        return labels, int(count)
    # Renumber densely over the vertices inside the mask only.
    inside = np.asarray(mask, dtype=bool)
    used = np.zeros(count, dtype=bool)
    used[labels[inside]] = True
    renumber = (np.cumsum(used) - 1).astype(labels.dtype, copy=False)
    component = renumber[labels]
    component[~inside] = -1
    return component, int(used.sum())


def _subgraph(
    indptr: IntArray, indices: IntArray, mask: BoolArray | None, index: Any
) -> tuple[IntArray, IntArray]:
    """A CSR with the SCCs of the subgraph induced by ``mask``, on ``index`` ints.

    Only the rows of the vertices outside ``mask`` are emptied: such a
    vertex is then a sink, on no cycle, so the edges into it join no two
    SCCs and need not be looked at.
    """
    if mask is None or bool(mask.all()):
        return np.asarray(indptr, dtype=index), np.asarray(indices, dtype=index)
    inside = np.asarray(mask, dtype=bool)
    degree = np.diff(indptr)
    kept = np.asarray(indices[np.repeat(inside, degree)], dtype=index)
    out = np.zeros(len(indptr), dtype=index)
    np.cumsum(np.where(inside, degree, 0), out=out[1:])
    return out, kept


def _simple(indptr: IntArray, indices: IntArray, index: Any) -> tuple[IntArray, IntArray]:
    """The same graph without parallel edges.

    SciPy's SCC routine mislabels graphs with parallel edges (measured with
    SciPy 1.17: labels beyond the component count, or no termination; its
    stack is a linked list, and pushing the vertex already at its head makes
    the list a cycle).  Rows sorted ascending (the reverse CSR's) show a
    parallel edge as two equal neighbours: one vectorised pass finds them.
    Unsorted rows are sorted first (SciPy's ``sort_indices``, in C).
    """
    if ascending_rows(indptr, indices):
        return indptr, indices
    m = len(indices)
    if not ascending_rows(indptr, indices, strict=False):
        from scipy.sparse import csr_matrix

        size = len(indptr) - 1
        rows = csr_matrix(
            (np.zeros(m, dtype=np.int8), indices.copy(), indptr.copy()), shape=(size, size)
        )
        rows.sort_indices()
        indptr, indices = rows.indptr.astype(index, copy=False), rows.indices
        del rows
    # Keep the first of each run of equal neighbours within a row.
    keep = np.ones(m, dtype=bool)
    np.not_equal(indices[1:], indices[:-1], out=keep[1:])
    starts = indptr[:-1]
    keep[starts[starts < m]] = True
    out = np.zeros(len(indptr), dtype=index)
    np.cumsum(row_sums(indptr, keep, index), out=out[1:])
    return out, np.asarray(indices[keep], dtype=index)


def _hybrid(
    offsets: IntArray,
    targets: IntArray,
    mask: BoolArray | None = None,
    in_offsets: IntArray | None = None,
    in_sources: IntArray | None = None,
) -> tuple[IntArray, int]:
    """:func:`strongly_connected_components` for mid-sized graphs, in numpy and Python.

    Given the reverse CSR (``in_offsets``, ``in_sources``) of a large graph,
    the Tarjan loop is preceded by vectorised steps that shrink its input
    (the idea of the forward-backward algorithm, Fleischer, Hendrickson and
    Pinar, IPDPS 2000, with trimming as in McLendon et al., JPDC 2005):
    vertices without a predecessor or successor are trivial SCCs; the SCC of
    a pivot is the intersection of its forward and backward reachable sets.
    At most a few such rounds are run, each O(n + m), and only while they
    remove a large share of the vertices; Tarjan labels the rest.  On the
    700k-vertex random benchmark game (one giant SCC) it took 2.7 s against
    24 s for Tarjan alone (wall time, same loaded machine).
    """
    n = len(offsets) - 1
    inside = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if in_offsets is None or in_sources is None or int(inside.sum()) < _HYBRID_MIN:
        return _tarjan(offsets, targets, inside)
    component = np.full(n, -1, dtype=np.int64)
    count = 0
    core = inside
    for _ in range(4):
        before = int(core.sum())
        core = _trim(offsets, targets, in_offsets, in_sources, core)
        trivial = np.flatnonzero(inside & ~core & (component < 0))
        component[trivial] = count + np.arange(trivial.size)
        count += trivial.size
        size = int(core.sum())
        if size < _HYBRID_MIN:
            break
        # Pivot: the core vertex with the most out-edges, likely in a big SCC.
        degree = np.where(core, np.diff(offsets), -1)
        pivot = int(np.argmax(degree))
        scc = _reach(offsets, targets, pivot, core) & _reach(in_offsets, in_sources, pivot, core)
        component[scc] = count
        count += 1
        core = core & ~scc
        if int(scc.sum()) * 8 < before:
            break
    rest, rest_count = _tarjan(offsets, targets, core)
    inner = rest >= 0
    component[inner] = rest[inner] + count
    return component, count + rest_count


def _tarjan(
    offsets: IntArray, targets: IntArray, mask: BoolArray | None = None
) -> tuple[IntArray, int]:
    """Label the SCCs of the subgraph induced by ``mask``.

    Returns ``(component, count)``: ``component[v]`` is the SCC number of
    ``v`` (``0 … count-1``, in the order Tarjan completes them, i.e. a
    reverse topological order of the condensation) or ``-1`` outside the mask.
    """
    n = len(offsets) - 1
    inside = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    # Python lists: element access on them is several times faster than on
    # numpy arrays inside a scalar loop.
    off = offsets.tolist()
    # Edges leaving the mask are replaced by -1 so the loop skips them cheaply.
    tgt_arr = np.where(inside[targets], targets, -1) if mask is not None else targets
    tgt = tgt_arr.tolist()
    ins = inside.tolist()
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    comp = [-1] * n
    stack: list[int] = []
    counter = 0
    ncomp = 0
    for root in range(n):
        if not ins[root] or index[root] != -1:
            continue
        # DFS stack of (vertex, position of the next out-edge to explore).
        call_v = [root]
        call_e = [off[root]]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        while call_v:
            v = call_v[-1]
            e = call_e[-1]
            end = off[v + 1]
            descended = False
            while e < end:
                w = tgt[e]
                e += 1
                if w < 0:
                    continue
                if index[w] == -1:
                    call_e[-1] = e
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    call_v.append(w)
                    call_e.append(off[w])
                    descended = True
                    break
                if on_stack[w] and index[w] < low[v]:
                    low[v] = index[w]
            if descended:
                continue
            call_v.pop()
            call_e.pop()
            if low[v] == index[v]:
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp[w] = ncomp
                    if w == v:
                        break
                ncomp += 1
            if call_v:
                u = call_v[-1]
                if low[v] < low[u]:
                    low[u] = low[v]
    return np.asarray(comp, dtype=np.int64), ncomp


def nontrivial(
    offsets: IntArray, targets: IntArray, component: IntArray, ncomp: int
) -> BoolArray:
    """Vertices whose SCC contains a cycle (two or more vertices, or a self-loop)."""
    inside = component >= 0
    labels = component[inside]
    sizes = np.bincount(labels, minlength=ncomp)
    big = np.zeros(len(component), dtype=bool)
    big[inside] = sizes[labels] > 1
    del labels
    # A vertex alone in its SCC is on a cycle iff it has a self-loop: only
    # the out-edges of those vertices are looked at.
    alone = np.flatnonzero(inside & ~big)
    if alone.size:
        edges = ranges(offsets, alone)
        owner = np.repeat(alone, offsets[alone + 1] - offsets[alone])
        big[owner[targets[edges] == owner]] = True
    return big
