"""The per-vertex verifier that ``solver/verifier.py`` replaced, kept as a test oracle.

This is the verifier's previous implementation (plain Python lists, one vertex
at a time; SCCs by an iterative Tarjan or SciPy), stripped of the report
rendering.  ``tests/test_verifier_differential.py`` runs it beside the
vectorised verifier on seeded random games: both must give the same verdict,
message and details for every check.  It reads the same ``VerifierInput``.
"""

# ruff: noqa
# mypy: ignore-errors

from __future__ import annotations

import dataclasses
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from hrli.errors import InternalError, LimitExceeded
from hrli.solver.game import HUMAN, ROBOT
from hrli.solver.verifier import CheckResult, Lasso, VerifyReport, evaluate_lasso, run_checks
from hrli.solver.verify_load import VerifierInput

try:  # SciPy's SCC routine (C) is used for large subgraphs when it is installed.
    from scipy.sparse import csr_matrix as _csr_matrix
    from scipy.sparse.csgraph import connected_components as _connected_components
except ImportError:  # pragma: no cover - exercised only without SciPy
    _connected_components = None

#: Subgraphs with at least this many vertices go to SciPy when it is available.
SCIPY_MIN_VERTICES = 256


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


_OWNER = {ROBOT: "robot", HUMAN: "human"}

DEFAULT_MAX_STEPS = 1_000_000
_MAX_LISTED = 5


# -- the checks ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Group:
    who: str
    index: int
    cond: int
    edges: tuple[int, ...]
    sources: tuple[int, ...]

    def label(self) -> str:
        return f"live group {self.index} of the {self.who} template (condition set {self.cond})"


def _mask(m: int, items: Iterable[int]) -> bytearray:
    out = bytearray(m)
    for e in items:
        out[e] = 1
    return out


class _Verifier:
    """State shared by the checks: the graph, W, the template masks and trees."""

    def __init__(self, data: VerifierInput) -> None:
        self.d = data
        n, m = data.n, data.m
        self.n, self.m = n, m
        self.src: list[int] = data.source.tolist()
        self.tgt: list[int] = data.target.tolist()
        self.prio: list[int] = data.priority.tolist()
        self.owner: list[int] = data.owner.tolist()
        self.ids: list[int] = data.ids.tolist()
        self.g = Graph(n, self.src, self.tgt, self.prio)
        self.in_w = _mask(n, data.cooperative.tolist())
        self.w: list[int] = data.cooperative.tolist()
        in_w_arr = np.zeros(n, dtype=bool)
        in_w_arr[data.cooperative] = True
        self.edge_w = bytearray(
            (in_w_arr[data.source] & in_w_arr[data.target]).astype(np.uint8).tobytes()
        )
        self.unsafe = {"robot": _mask(m, data.robot.unsafe), "human": _mask(m, data.human.unsafe)}
        self.co_live = {
            "robot": _mask(m, data.robot.co_live),
            "human": _mask(m, data.human.co_live),
        }
        self.groups: list[_Group] = []
        for who, t in (("robot", data.robot), ("human", data.human)):
            for j, grp in enumerate(t.live_groups):
                sources = tuple(sorted({self.src[e] for e in grp.edges}))
                self.groups.append(_Group(who, j, grp.condition, grp.edges, sources))
        self.conditions: list[list[int]] = [c.tolist() for c in data.conditions]
        self._cond_sets: dict[int, set[int]] = {}
        self.stats: dict[str, float] = {}
        self.full_tree: list[ParityNode] | None = None
        self.region_ok = False
        self.scratch = bytearray(n)
        self.max_steps = DEFAULT_MAX_STEPS
        # Roles (Prop. 2): the objective's owner holds the strategy template,
        # the other player ("env") the assumption template.
        self.sys = data.objective
        self.env = "human" if self.sys == "robot" else "robot"
        self.sys_player = ROBOT if self.sys == "robot" else HUMAN

    def cond_set(self, k: int) -> set[int]:
        s = self._cond_sets.get(k)
        if s is None:
            s = self._cond_sets[k] = set(self.conditions[k])
        return s

    # -- helpers for counterexamples ------------------------------------------------------

    def lasso(
        self,
        prefix_ok: Pred,
        prefix_inside: Pred,
        lead: Sequence[int],
        cycle: Sequence[int],
    ) -> Lasso:
        """Assemble a lasso: a shortest prefix from the initial vertex (over
        ``prefix_ok`` edges between ``prefix_inside`` vertices) to the start of
        ``lead`` (or of ``cycle``), then ``lead``, then ``cycle`` forever.  If
        the initial vertex cannot get there, the play starts at ``lead``."""
        first = self.src[lead[0]] if lead else self.src[cycle[0]]
        prefix: list[int] | None = None
        from_initial = False
        init = self.d.initial
        if prefix_inside(init):
            prefix = self.g.path([init], lambda v: v == first, prefix_inside, prefix_ok)
            from_initial = prefix is not None
        edges = (prefix or []) + list(lead)
        ids = self.ids
        return Lasso(
            prefix=tuple(ids[self.src[e]] for e in edges),
            prefix_edges=tuple(edges),
            cycle=tuple(ids[self.src[e]] for e in cycle),
            cycle_edges=tuple(cycle),
            from_initial=from_initial,
        )

    def closed_walk(
        self,
        x: int,
        inside: Pred,
        ok: Pred,
        vertex_goals: Sequence[set[int]] = (),
        edge_goals: Sequence[set[int]] = (),
    ) -> list[int]:
        """A closed walk from ``x`` inside a strongly connected set that visits
        a vertex of every set in ``vertex_goals`` and takes an edge of every
        set in ``edge_goals`` (each set must meet the component)."""
        g, src, tgt = self.g, self.src, self.tgt
        walk: list[int] = []
        seen_v = {x}
        cur = x
        for goal in vertex_goals:
            if seen_v & goal:
                continue
            p = g.path([cur], goal.__contains__, inside, ok)
            if p is None:
                raise InternalError("a component does not reach one of its own vertices")
            walk += p
            seen_v.update(tgt[e] for e in p)
            cur = tgt[p[-1]] if p else cur
        for goal_e in edge_goals:
            if goal_e.intersection(walk):
                continue
            tails = {src[e] for e in goal_e if ok(e) and inside(src[e]) and inside(tgt[e])}
            p = g.path([cur], tails.__contains__, inside, ok)
            if p is None:
                raise InternalError("a component does not reach one of its own edges")
            walk += p
            cur = tgt[p[-1]] if p else cur
            e = min(e for e in goal_e if src[e] == cur and ok(e) and inside(tgt[e]))
            walk.append(e)
            cur = tgt[e]
        back = g.path([cur], lambda v: v == x, inside, ok, nonempty=not walk)
        if back is None:
            raise InternalError("a component does not return to its own vertex")
        return walk + back

    # -- ownership ------------------------------------------------------------------------------

    def check_ownership(self) -> CheckResult:
        """Each template speaks only of its player's edges (docs/architecture.md §6: every
        constraint is assigned to the owner of its edge).  A robot template
        that constrained human edges could not be followed by the robot, and
        the play-level checks (i)–(iii) would then not imply the strategy-level
        statement of Prop. 2."""
        bad: list[str] = []
        for who, t, player in (("robot", self.d.robot, ROBOT), ("human", self.d.human, HUMAN)):
            lists: list[tuple[str, Sequence[int]]] = [("unsafe", t.unsafe), ("co_live", t.co_live)]
            lists += [(f"live_groups[{j}]", g.edges) for j, g in enumerate(t.live_groups)]
            for key, edges in lists:
                for e in edges:
                    if self.owner[self.src[e]] != player:
                        bad.append(
                            f"templates.{who}.{key}: edge {e} {self.edge_text(e)} leaves a "
                            f"{_OWNER[self.owner[self.src[e]]]} vertex"
                        )
        if not bad:
            return CheckResult("ownership", True)
        return CheckResult(
            "ownership",
            False,
            f"{len(bad)} template entr{'y' if len(bad) == 1 else 'ies'} name another player's edge",
            tuple(bad[:_MAX_LISTED]),
        )

    # -- region ------------------------------------------------------------------------------

    def check_region(self) -> CheckResult:
        """W must be the cooperative region: the vertices from which some play
        is winning, i.e. that reach a cycle whose largest priority is even.
        Those cycles are exactly the even-topped nodes of the parity tree of
        the whole graph; W is their backward closure.  The other checks look
        only at plays inside W, which is sound once W is right: a winning play
        never leaves it (winning is prefix-independent)."""
        g = self.g
        every = _mask(self.m, range(self.m))
        tree = parity_tree(g, range(self.n), every)
        self.full_tree = tree
        good = [v for node in tree if node.top % 2 == 0 for v in node.vertices]
        coop = g.backward_reach(good, lambda e: True)
        missing = [v for v in range(self.n) if coop[v] and not self.in_w[v]]
        extra = [v for v in self.w if not coop[v]]
        self.region_ok = not missing and not extra
        if self.region_ok:
            return CheckResult("region", True)
        ids = self.ids
        details = []
        cex = None
        if missing:
            details.append(
                f"{len(missing)} vertex(es) outside the region have a winning play: "
                + _listing(ids[v] for v in missing)
            )
            cex = self.winning_lasso_from(missing[0], tree, lambda v: True, lambda e: True)
        if extra:
            details.append(
                f"{len(extra)} vertex(es) in the region have no winning play "
                "(every cycle they reach has an odd largest priority): "
                + _listing(ids[v] for v in extra)
            )
        msg = "the stored cooperative region is wrong"
        if cex is not None:
            msg += f"; a winning play from vertex {ids[missing[0]]}, which is outside it:"
        return CheckResult("region", False, msg, tuple(details), counterexample=cex)

    def winning_lasso_from(
        self,
        v: int,
        tree: list[ParityNode],
        inside: Pred,
        ok: Pred,
        lead: Sequence[int] = (),
    ) -> Lasso | None:
        """A winning lasso that starts with ``lead`` (ending at ``v``) or at ``v``:
        a shortest path to the top vertex of an even-topped node, then a
        cycle through it inside the node (largest priority = the node's top)."""
        tops: dict[int, ParityNode] = {}
        for node in tree:
            if node.top % 2 == 0:
                for x in node.vertices:
                    if self.prio[x] == node.top:
                        tops.setdefault(x, node)
        p = self.g.path([v], tops.__contains__, inside, ok)
        if p is None:
            return None
        x = self.tgt[p[-1]] if p else v
        members = set(tops[x].vertices)
        cycle = self.closed_walk(x, members.__contains__, ok)
        lead_all = list(lead) + p
        ids = self.ids
        start = self.src[lead_all[0]] if lead_all else x
        return Lasso(
            prefix=tuple(ids[self.src[e]] for e in lead_all),
            prefix_edges=tuple(lead_all),
            cycle=tuple(ids[self.src[e]] for e in cycle),
            cycle_edges=tuple(cycle),
            from_initial=start == self.d.initial,
        )

    def w_tree(self) -> list[ParityNode]:
        """The parity tree of the game restricted to W (all edges inside W).

        When W is the true cooperative region, every node of the whole
        graph's tree lies inside W or outside it (its vertices reach each
        other), so the restriction is read off that tree instead of being
        recomputed."""
        if self.region_ok and self.full_tree is not None:
            keep: dict[int, int] = {}
            out: list[ParityNode] = []
            for i, node in enumerate(self.full_tree):
                if self.in_w[node.vertices[0]]:
                    keep[i] = len(out)
                    out.append(ParityNode(node.vertices, node.top, keep.get(node.parent, -1)))
            return out
        return parity_tree(self.g, self.w, self.edge_w)

    # -- closure -------------------------------------------------------------------------------

    def check_closure(self) -> CheckResult:
        """An edge from W to a vertex outside W must be unsafe in the template
        of its source's owner: outside W no play is winning, so a robot that
        may take it (Π_r) or a human allowed to take it (Π_h) breaks (ii)."""
        bad = []
        for e in range(self.m):
            u = self.src[e]
            if self.in_w[u] and not self.in_w[self.tgt[e]]:
                who = _OWNER[self.owner[u]]
                if not self.unsafe[who][e]:
                    bad.append(e)
        if not bad:
            return CheckResult("closure", True)
        details = tuple(
            f"edge {e} {self.edge_text(e)} of the {_OWNER[self.owner[self.src[e]]]} is not unsafe"
            for e in bad[:_MAX_LISTED]
        )
        return CheckResult(
            "closure",
            False,
            f"{len(bad)} edge(s) leave the cooperative region without being unsafe",
            details,
        )

    def not_unsafe_fn(self) -> Pred:
        ur, uh, ew = self.unsafe["robot"], self.unsafe["human"], self.edge_w
        return lambda e: bool(ew[e]) and not ur[e] and not uh[e]

    # -- (i) ---------------------------------------------------------------------------------

    def check_winning_complies(self) -> CheckResult:
        """(i) No winning play inside W violates Π_h.

        A winning play violates Π_h in one of three ways, each checked on its
        own (the condition is a disjunction, so its emptiness splits):

        * it takes an unsafe human edge e = (u, v) with u, v in W — possible
          iff such an edge exists, since from v (in W) a winning play exists;
        * it takes a co-live human edge infinitely often — iff the edge lies
          inside an even-topped node of the parity tree of W (the node's
          closed walk through e has an even maximum);
        * it violates a live group (C, H): visits C and a source of H
          infinitely often but no edge of H — iff, for some even-topped node
          K with top q, the graph K minus the edges of H has a non-trivial SCC
          containing a vertex of priority q, a vertex of C and a source of H
          (all three are positive requirements, so the SCC is the best
          candidate).  Only nodes containing both a vertex of C and a source
          of H are examined, and the SCC search starts from the sources only.

        Cost: O(d·(n+m)) for the tree plus O(d·(n+m)) per human live group
        in the worst case.
        """
        tree = self.w_tree()
        self.stats["tree_w_nodes"] = len(tree)
        problems: list[str] = []
        cex: Lasso | None = None
        in_w = self.in_w.__getitem__
        ew = self.edge_w
        w_ok = ew.__getitem__

        env = self.env
        assumption = self.d.human if env == "human" else self.d.robot
        # Unsafe edges of the assumption inside W.
        for e in assumption.unsafe:
            if ew[e]:
                problems.append(f"unsafe {env} edge {e} {self.edge_text(e)} stays in the region")
                if cex is None:
                    cex = self.lasso_through_edge_then_win(e, tree)

        # Co-live edges of the assumption on a winning cycle.
        deepest = _deepest_node(tree, self.n)
        for e in assumption.co_live:
            if not ew[e]:
                continue
            node_i = _common_even_ancestor(tree, deepest, self.src[e], self.tgt[e])
            if node_i is None:
                continue
            problems.append(f"co-live {env} edge {e} {self.edge_text(e)} lies on a winning cycle")
            if cex is None:
                node = tree[node_i]
                members = set(node.vertices)
                x = min(v for v in node.vertices if self.prio[v] == node.top)
                cycle = self.closed_walk(x, members.__contains__, w_ok, edge_goals=[{e}])
                cex = self.lasso(w_ok, in_w, [], cycle)

        # Live groups of the assumption.
        cond_nodes: dict[int, set[int]] = {}
        for grp in self.groups:
            if grp.who != env or not grp.sources:
                continue
            if grp.cond not in cond_nodes:
                cond_nodes[grp.cond] = _nodes_touching(tree, deepest, self.conditions[grp.cond])
            relevant = _nodes_touching(tree, deepest, grp.sources) & cond_nodes[grp.cond]
            for node_i in sorted(relevant):
                node = tree[node_i]
                if node.top % 2:
                    continue
                found = self.group_violation_in(node, grp)
                if found is not None:
                    problems.append(f"{grp.label()} is violated by a winning play")
                    if cex is None:
                        cex = found
                    break

        self.stats["assumption_live_groups"] = sum(1 for g in self.groups if g.who == env)
        if not problems:
            return CheckResult("winning-complies", True)
        return CheckResult(
            "winning-complies",
            False,
            f"{len(problems)} constraint(s) of the {env} template are broken by winning plays"
            + ("; a winning play that does not comply:" if cex is not None else ""),
            tuple(problems[:_MAX_LISTED]),
            counterexample=cex,
        )

    def lasso_through_edge_then_win(self, e: int, tree: list[ParityNode]) -> Lasso | None:
        in_w = self.in_w.__getitem__
        w_ok = self.edge_w.__getitem__
        tail = self.winning_lasso_from(self.tgt[e], tree, in_w, w_ok)
        if tail is None:
            return None
        lasso = self.lasso(w_ok, in_w, [e, *tail.prefix_edges], list(tail.cycle_edges))
        return lasso

    def group_violation_in(self, node: ParityNode, grp: _Group) -> Lasso | None:
        """A winning lasso inside ``node`` violating the live group, if any."""
        mark = self.scratch
        for v in node.vertices:
            mark[v] = 1
        try:
            ew = self.edge_w
            internal = [e for e in grp.edges if ew[e] and mark[self.src[e]] and mark[self.tgt[e]]]
            roots = [s for s in grp.sources if mark[s]]
        finally:
            for v in node.vertices:
                mark[v] = 0
        cond = self.cond_set(grp.cond)
        q = node.top
        saved = [(e, ew[e]) for e in internal]
        for e in internal:
            ew[e] = 0
        try:
            if internal:
                comps = self.g.sccs(node.vertices, ew, roots=roots)
            else:
                comps = [list(node.vertices)]
            srcs = set(grp.sources)
            for comp in comps:
                cs = set(comp)
                if not (cs & srcs) or not (cs & cond):
                    continue
                tops = [v for v in comp if self.prio[v] == q]
                if not tops:
                    continue
                x = min(tops)
                ok = ew.__getitem__
                cycle = self.closed_walk(
                    x, cs.__contains__, ok, vertex_goals=[cond & cs, srcs & cs]
                )
                for e, b in saved:
                    ew[e] = b
                saved = []
                return self.lasso(ew.__getitem__, self.in_w.__getitem__, [], cycle)
        finally:
            for e, b in saved:
                ew[e] = b
        return None

    # -- (ii) --------------------------------------------------------------------------------

    def check_compliant_wins(self) -> CheckResult:
        """(ii) No losing play inside W complies with both templates.

        Compliance with the unsafe sets confines the whole play to the edges
        E' of W that are unsafe in neither template; compliance with co-live
        confines its cycle to E'' = E' minus all co-live edges.  It remains to
        find a strongly connected S ⊆ E'' whose largest priority q is odd and
        that satisfies every live group (C, H) of both templates:
        ``S ∩ C = ∅  or  S ∩ sources(H) = ∅  or  S ∩ H ≠ ∅``.

        S lies in a node with top q of the parity tree of (W, E'') and must
        contain a vertex of priority q.  Inside such a node the classic Streett
        refinement (Lichtenstein–Pnueli; Emerson–Lei) runs on each SCC: if a
        group is violated (C and a source of H present, no H edge inside),
        every fair sub-cycle must drop C or drop the sources of H.  One of the
        two is forced when the component's sources lie inside C, or its C
        vertices among the sources, or when all its priority-q vertices lie in
        C (S must contain one); once a branch has decided that S meets C,
        every group with condition C is a plain Streett pair whose sources are
        removed.  Otherwise the search branches on the condition set (drop C /
        commit to C).  Without branching the search is polynomial,
        O((g + d)·(n + m)) for g groups; the branching is bounded by the
        number of distinct condition sets, and cannot be avoided for arbitrary
        files: a live group {C = {a}, H = {b → sink}} forbids a and b on one
        cycle, and cycles avoiding forbidden pairs are NP-hard to find
        (Gabow, Maheshwari and Osterweil, IEEE TSE 2(3), 1976,
        doi:10.1109/TSE.1976.233814), so (ii) is coNP-hard in general.
        """
        ur, uh = self.unsafe["robot"], self.unsafe["human"]
        cr, ch = self.co_live["robot"], self.co_live["human"]
        ew = self.edge_w
        ok2 = bytearray(
            1 if ew[e] and not (ur[e] or uh[e] or cr[e] or ch[e]) else 0 for e in range(self.m)
        )
        tree = parity_tree(self.g, self.w, ok2)
        self.stats["tree_ii_nodes"] = len(tree)
        refine = _StreettRefinement(self, ok2, self.max_steps)
        found: list[int] | None = None
        for node in tree:
            if node.top % 2 == 1:
                found = refine.search(list(node.vertices), node.top)
                if found is not None:
                    break
        self.stats["refinement_steps"] = refine.steps
        self.stats["refinement_branches"] = refine.branches
        if found is None:
            return CheckResult("compliant-wins", True)
        comp = set(found)
        q = max(self.prio[v] for v in found)
        x = min(v for v in found if self.prio[v] == q)
        cycle = self.fair_cycle(x, comp, ok2)
        cex = self.lasso(self.not_unsafe_fn(), self.in_w.__getitem__, [], cycle)
        return CheckResult(
            "compliant-wins",
            False,
            f"a play complies with both templates but its largest recurring priority is {q} (odd):",
            counterexample=cex,
        )

    def fair_cycle(self, x: int, comp: set[int], ok: bytearray) -> list[int]:
        """A short closed walk through ``x`` inside the fair component ``comp``
        that satisfies every live group: start with a shortest cycle, and
        while the walk meets a group's condition and sources without taking
        one of its edges, add a detour through such an edge (``comp`` has
        one, being fair).  Each group is repaired at most once, so this
        terminates, and the walk stays inside ``comp`` and ``ok``."""
        inside, edge_ok = comp.__contains__, ok.__getitem__
        groups = [
            (set(g.sources), self.cond_set(g.cond), set(g.edges))
            for g in self.groups
            if comp.intersection(g.sources) and comp & self.cond_set(g.cond)
        ]
        walk = self.closed_walk(x, inside, edge_ok)
        while True:
            seen_v = {self.src[e] for e in walk}
            taken = set(walk)
            need = next(
                (h for srcs, c, h in groups if seen_v & srcs and seen_v & c and not taken & h),
                None,
            )
            if need is None:
                return walk
            walk += self.closed_walk(x, inside, edge_ok, edge_goals=[need])

    # -- (iii), (iv) -------------------------------------------------------------------------

    def check_moves(self, name: str, player: int) -> CheckResult:
        """(iii) A vertex of W owned by the objective's owner (the robot, for
        ``hrli compile``'s files) must keep an edge that is neither unsafe nor
        co-live in its template, otherwise a player following it is stuck or
        must break it.  (iv) is the other player's counterpart for unsafe
        edges; it follows from ``region`` and (i) (the assumption's unsafe
        edges then all leave W, and a vertex of W has an edge inside W) but is
        checked directly for a clearer message."""
        who = _OWNER[player]
        strict = player == self.sys_player
        unsafe, co_live = self.unsafe[who], self.co_live[who]
        bad = []
        for v in self.w:
            if self.owner[v] != player:
                continue
            if strict:
                allowed = any(not unsafe[e] and not co_live[e] for e in self.g.out[v])
            else:
                allowed = any(not unsafe[e] for e in self.g.out[v])
            if not allowed:
                bad.append(v)
        if not bad:
            return CheckResult(name, True)
        ids = self.ids
        what = "unsafe or co-live" if strict else "unsafe"
        v0 = bad[0]
        details = tuple(
            f"edge {e} {self.edge_text(e)}: " + ("unsafe" if unsafe[e] else "co-live")
            for e in self.g.out[v0]
        ) or ("it has no out-edge at all",)
        return CheckResult(
            name,
            False,
            f"{len(bad)} {who} vertex(es) of the region have only {what} edges: "
            + _listing(ids[v] for v in bad)
            + f"; the edges of vertex {ids[v0]}:",
            details[:_MAX_LISTED],
            vertex=ids[v0],
        )

    # -- status --------------------------------------------------------------------------------

    def check_status(self) -> CheckResult:
        """``status`` must agree with the regions, and the zero-sum region of
        the objective's owner must lie inside the cooperative one (a play it
        wins alone is a winning play)."""
        d = self.d
        problems = []
        coop_win = bool(self.in_w[d.initial])
        if "cooperative_win" in d.status and d.status["cooperative_win"] is not coop_win:
            problems.append(
                f"status.cooperative_win is {d.status['cooperative_win']} but the initial vertex "
                f"is "
                f"{'' if coop_win else 'not '}in the cooperative region"
            )
        if d.zero_sum is not None:
            rr = d.zero_sum.tolist()
            outside = [v for v in rr if not self.in_w[v]]
            if outside:
                ids = d.ids.tolist()
                problems.append(
                    "the zero-sum region is not inside the cooperative region: "
                    + _listing(ids[v] for v in outside)
                )
            alone = d.initial in set(rr)
            for key in ("wins_alone", "robot_wins_alone"):  # current name, early draft's name
                if key in d.status and d.status[key] is not alone:
                    problems.append(
                        f"status.{key} is {d.status[key]} but the initial vertex is "
                        f"{'' if alone else 'not '}in the zero-sum region"
                    )
        if not problems:
            return CheckResult("status", True)
        return CheckResult("status", False, "inconsistent status", tuple(problems))

    # -- warnings --------------------------------------------------------------------------------

    def warnings(self) -> list[str]:
        """Entries that are legal but inert or suspicious (they change no check)."""
        out = []
        for who, t in (("robot", self.d.robot), ("human", self.d.human)):
            dead = self.unsafe[who]
            colive = self.co_live[who]
            for j, grp in enumerate(t.live_groups):
                if not len(grp.edges):
                    out.append(
                        f"templates.{who}.live_groups[{j}] has no edges (it constrains nothing)"
                    )
                elif all(dead[e] or colive[e] for e in grp.edges):
                    out.append(
                        f"templates.{who}.live_groups[{j}]: every edge is unsafe or co-live in the "
                        "same template, so its sources can only be visited finitely often"
                    )
            outside = [e for e in (*t.unsafe, *t.co_live) if not self.in_w[self.src[e]]]
            if outside:
                out.append(
                    f"templates.{who}: {len(outside)} unsafe/co-live edge(s) leave vertices "
                    "outside the cooperative region (they never matter)"
                )
        return out

    def edge_text(self, e: int) -> str:
        ids = self.ids
        act = self.d.action[e] if self.d.action is not None else None
        arrow = f"{ids[self.src[e]]} -> {ids[self.tgt[e]]}"
        return f"({arrow}{', ' + act if act else ''})"


class _StreettRefinement:
    """The search of check (ii): SCC refinement for live groups and one parity level.

    ``search(K, q)`` returns the vertices of a non-trivial SCC S ⊆ K (over the
    edges ``ok``) that contains a vertex of priority q and satisfies every
    live group, or None.  Every vertex removal is justified in
    :meth:`_Verifier.check_compliant_wins`; a task is (component, committed
    condition sets).
    """

    def __init__(self, v: _Verifier, ok: bytearray, max_steps: int) -> None:
        self.v = v
        self.ok = ok
        self.max_steps = max_steps
        self.steps = 0
        self.branches = 0
        # Sparse incidence maps (most vertices and edges are in no group).
        self.src_groups: dict[int, list[int]] = {}
        self.edge_groups: dict[int, list[int]] = {}
        self.cond_of: dict[int, list[int]] = {}
        used = sorted({g.cond for g in v.groups})
        for j, g in enumerate(v.groups):
            for s in g.sources:
                self.src_groups.setdefault(s, []).append(j)
            for e in g.edges:
                self.edge_groups.setdefault(e, []).append(j)
        for k in used:
            for x in v.conditions[k]:
                self.cond_of.setdefault(x, []).append(k)
        # Flags and degree counters in flat lists: the cascade touches every
        # removed vertex's edges, so constant factors matter (70k vertices).
        self.edge_flag = bytearray(v.m)
        for e in self.edge_groups:
            self.edge_flag[e] = 1
        self.vertex_flag = bytearray(v.n)
        for x in (*self.src_groups, *self.cond_of):
            self.vertex_flag[x] = 1
        self.out_deg = [0] * v.n
        self.in_deg = [0] * v.n
        self.group_cond = [g.cond for g in v.groups]

    def search(self, members: list[int], q: int) -> list[int] | None:
        tasks: list[tuple[list[int], frozenset[int]]] = [(members, frozenset())]
        while tasks:
            comp, committed = tasks.pop()
            self.steps += 1
            if self.steps > self.max_steps:
                raise LimitExceeded(
                    f"check (ii) gave up after {self.max_steps} refinement steps: the live "
                    f"groups need branching over {len({g.cond for g in self.v.groups})} "
                    "condition sets (docs/verifier.md, Complexity)"
                )
            found = self._process(comp, q, committed, tasks)
            if found is not None:
                return found
        return None

    def _process(
        self,
        comp: list[int],
        q: int,
        committed: frozenset[int],
        tasks: list[tuple[list[int], frozenset[int]]],
    ) -> list[int] | None:
        """Refine one strongly connected ``comp``; push its sub-tasks.

        Forced removals cascade on the vertex set X (initially ``comp``)
        before any SCC is recomputed: every rule stays valid for subsets of X
        (no H edge inside X means none inside any sub-cycle; the inclusions
        the rules test are inherited), so removing the sources of one layer
        of live groups may at once violate the next layer, and a whole
        "onion" of layers is peeled in O(|comp| + edges) instead of one SCC
        pass per layer.  Counters per group (sources in X, H edges inside X)
        and per condition set (vertices in X, priority-q vertices in X) are
        updated as vertices leave X.
        """
        v = self.v
        prio, out, inc, src, tgt, ok = v.prio, v.g.out, v.g.inc, v.src, v.tgt, self.ok
        group_cond, edge_groups = self.group_cond, self.edge_groups
        src_groups, cond_of = self.src_groups, self.cond_of
        mark = v.scratch
        for x in comp:
            mark[x] = 1
        try:
            src_count: dict[int, int] = {}
            cond_count: dict[int, int] = {}
            # The members of comp per group (sources) and per condition set:
            # groups and condition sets can be far larger than comp.
            src_in: dict[int, list[int]] = {}
            cond_in: dict[int, list[int]] = {}
            q_cond: dict[int, int] = {}
            h_count: dict[int, int] = {}
            out_deg, in_deg = self.out_deg, self.in_deg
            eflag, vflag = self.edge_flag, self.vertex_flag
            q_count = 0
            for x in comp:
                out_deg[x] = in_deg[x] = 0
            for x in comp:
                for e in out[x]:
                    if ok[e]:
                        w = tgt[e]
                        if mark[w]:
                            out_deg[x] += 1
                            in_deg[w] += 1
            for x in comp:
                for j in src_groups.get(x, ()):
                    src_count[j] = src_count.get(j, 0) + 1
                    src_in.setdefault(j, []).append(x)
                is_q = prio[x] == q
                q_count += is_q
                for k in cond_of.get(x, ()):
                    cond_count[k] = cond_count.get(k, 0) + 1
                    cond_in.setdefault(k, []).append(x)
                    if is_q:
                        q_cond[k] = q_cond.get(k, 0) + 1
                for e in out[x]:
                    if e in edge_groups and ok[e] and mark[tgt[e]]:
                        for j in edge_groups[e]:
                            h_count[j] = h_count.get(j, 0) + 1
            commit = set(committed)

            def violated(j: int) -> bool:
                return (
                    src_count.get(j, 0) > 0
                    and cond_count.get(group_cond[j], 0) > 0
                    and not h_count.get(j, 0)
                )

            def forced(j: int) -> list[int] | None:
                k = group_cond[j]
                sources = [s for s in src_in[j] if mark[s]]
                cset = v.cond_set(k)
                if k in commit or all(s in cset for s in sources):
                    return sources
                if cond_count[k] <= len(sources):
                    members = [c for c in cond_in[k] if mark[c]]
                    if set(members) <= set(sources):
                        return members
                if q_cond.get(k, 0) == q_count:
                    commit.add(k)
                    return sources
                return None

            pending = sorted((j for j in src_count if not h_count.get(j, 0)), reverse=True)

            # Vertices left without an in- or out-edge inside X lie on no cycle of X.
            trim = [x for x in comp if not out_deg[x] or not in_deg[x]]

            def remove(x: int) -> None:
                nonlocal q_count
                for e in out[x]:
                    if ok[e]:
                        w = tgt[e]
                        if not mark[w]:
                            continue
                        if eflag[e]:
                            for j in edge_groups[e]:
                                h_count[j] -= 1
                                if h_count[j] == 0:
                                    pending.append(j)
                        if w != x:
                            in_deg[w] -= 1
                            if not in_deg[w]:
                                trim.append(w)
                for e in inc[x]:
                    u = src[e]
                    if u != x and ok[e] and mark[u]:
                        if eflag[e]:
                            for j in edge_groups[e]:
                                h_count[j] -= 1
                                if h_count[j] == 0:
                                    pending.append(j)
                        out_deg[u] -= 1
                        if not out_deg[u]:
                            trim.append(u)
                is_q = prio[x] == q
                q_count -= is_q
                mark[x] = 0
                if not vflag[x]:
                    return
                for j in src_groups.get(x, ()):
                    src_count[j] -= 1
                for k in cond_of.get(x, ()):
                    cond_count[k] -= 1
                    if is_q:
                        q_cond[k] -= 1

            removed_any = False
            stuck: set[int] = set()
            while q_count:
                changed = False
                while (pending or trim) and q_count:
                    if trim:
                        x = trim.pop()
                        if mark[x]:
                            remove(x)
                            changed = removed_any = True
                        continue
                    j = pending.pop()
                    if not violated(j):
                        continue
                    drop = forced(j)
                    if drop is None:
                        stuck.add(j)
                        continue
                    stuck.discard(j)
                    for x in drop:
                        if mark[x]:
                            remove(x)
                    changed = removed_any = True
                if not changed or not stuck:
                    break
                pending.extend(sorted(stuck, reverse=True))
                stuck.clear()
            if not q_count:
                return None  # S must contain a vertex of priority q
            g = v.g
            if removed_any:
                rest = [x for x in comp if mark[x]]
                frozen = frozenset(commit)
                tasks.extend((c, frozen) for c in reversed(g.sccs(rest, ok)))
                return None
            still = sorted(j for j in stuck if violated(j))
            if not still:
                return comp  # strongly connected, a q-vertex, every live group satisfied
            # No forced move: S either avoids C_k (branch A) or meets it (branch B).
            self.branches += 1
            k0 = group_cond[still[0]]
            drop_a = {c for c in cond_in[k0] if mark[c]}
            drop_b = {s for j in still if group_cond[j] == k0 for s in src_in[j] if mark[s]}
            rest_a = [x for x in comp if x not in drop_a]
            rest_b = [x for x in comp if x not in drop_b]
            frozen_a = frozenset(commit)
            frozen_b = frozenset(commit | {k0})
        finally:
            for x in comp:
                mark[x] = 0
        tasks.extend((c, frozen_a) for c in reversed(g.sccs(rest_a, ok)))
        tasks.extend((c, frozen_b) for c in reversed(g.sccs(rest_b, ok)))
        return None


def _deepest_node(tree: list[ParityNode], n: int) -> list[int]:
    """For each vertex, the deepest tree node containing it (-1 if none);
    parents precede children, so the last node seen is the deepest."""
    deepest = [-1] * n
    for i, node in enumerate(tree):
        for v in node.vertices:
            deepest[v] = i
    return deepest


def _ancestors(tree: list[ParityNode], i: int) -> Iterable[int]:
    while i >= 0:
        yield i
        i = tree[i].parent


def _common_even_ancestor(tree: list[ParityNode], deepest: list[int], u: int, w: int) -> int | None:
    """The innermost even-topped node containing both ``u`` and ``w``."""
    if deepest[u] < 0 or deepest[w] < 0:
        return None
    up = set(_ancestors(tree, deepest[u]))
    for i in _ancestors(tree, deepest[w]):
        if i in up and tree[i].top % 2 == 0:
            return i
    return None


def _nodes_touching(
    tree: list[ParityNode], deepest: list[int], vertices: Iterable[int]
) -> set[int]:
    """Indices of the tree nodes that contain at least one of ``vertices``."""
    seen: set[int] = set()
    for v in vertices:
        i = deepest[v]
        while i >= 0 and i not in seen:
            seen.add(i)
            i = tree[i].parent
    return seen


def _listing(items: Iterable[int]) -> str:
    items = list(items)
    shown = ", ".join(str(x) for x in items[:_MAX_LISTED])
    return shown + (f", … ({len(items)} in all)" if len(items) > _MAX_LISTED else "")


def _position(d: VerifierInput, vid: int) -> int:
    hits = np.flatnonzero(d.ids == vid)
    return int(hits[0])


# -- entry points ------------------------------------------------------------------------------


def verify(data: VerifierInput, *, max_steps: int = DEFAULT_MAX_STEPS) -> VerifyReport:
    """Every check, run and confirmed by the same driver as the verifier's."""
    t0 = time.perf_counter()
    v = _Verifier(data)
    v.max_steps = max_steps
    v.stats["seconds_setup"] = time.perf_counter() - t0
    return run_checks(v, data, t0)
