"""``hrli verify``: an independent check of a templates file against Prop. 2.

The file stores a max-even parity game (owner 0 = robot, Section III-A of the
paper), its cooperative region W and the template pair (Π_r, Π_h)
(Section III-B; ``docs/format.md``).  This module re-derives nothing from the
solver and shares no code with it (docs/architecture.md §8): it reads the file with its
own loader (:mod:`hrli.solver.verify_load`), decomposes the graph with its own
SCC routine (:mod:`hrli.solver.verify_graph`) and answers each guarantee of
Prop. 2 as an emptiness question over strongly connected edge sets.

Background.  Every condition involved (parity, co-live, live groups) depends
only on the sets of vertices and edges seen infinitely often, i.e. it is an
Emerson-Lei (Muller) condition.  On a finite graph a play with infinity set S
exists iff S is the edge set of a strongly connected subgraph, and then a
lasso realises it (Emerson and Lei, *Modalities for model checking: branching
time logic strikes back*, Sci. Comput. Program. 8(3), 1987,
doi:10.1016/0167-6423(87)90036-0).  Positive requirements ("some vertex of X
is visited infinitely often") are monotone, so the maximal candidate, an SCC,
is the best; negative ones ("no edge of H infinitely often", "priorities > q
finitely often") are handled by deleting edges or vertices and re-splitting
into SCCs.  This is the SCC-refinement scheme of Lichtenstein and Pnueli
(*Checking that finite state concurrent programs satisfy their linear
specification*, POPL 1985, doi:10.1145/318593.318622) for Streett conditions,
also used by Spot's Emerson-Lei emptiness check (Baier, Blahoudek,
Duret-Lutz, Klein, Müller and Strejček, *Generic emptiness check for fun and
profit*, ATVA 2019, doi:10.1007/978-3-030-31784-3_26).  ``docs/verifier.md``
explains the checks, their complexity and how to read a counterexample.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np

from hrli.errors import HrliError, InternalError, LimitExceeded
from hrli.solver.game import HUMAN, ROBOT
from hrli.solver.verify_graph import (
    Bools,
    Graph,
    Ints,
    ParityTree,
    count_pairs,
    distinct,
    first_occurrences,
    parity_tree,
    scc_labels,
    spans,
)
from hrli.solver.verify_load import VerifierInput, load_templates

__all__ = [
    "CHECK_NAMES",
    "CheckResult",
    "check_titles",
    "Lasso",
    "VerifyReport",
    "evaluate_lasso",
    "load_templates",
    "main_verify",
    "run_checks",
    "verify",
]

_OWNER = {ROBOT: "robot", HUMAN: "human"}

CHECK_NAMES = (
    "ownership",
    "region",
    "closure",
    "winning-complies",
    "compliant-wins",
    "robot-moves",
    "human-moves",
    "status",
)


def check_titles(objective: str = "robot") -> dict[str, str]:
    """One-line titles of the checks.  The owner of the objective (the robot
    unless the file's ``objective`` is ``human``) holds the strategy template,
    the other player the assumption template: (i) is about the assumption,
    (iii) about the owner's vertices, (iv) about the other player's."""
    owner = objective
    other = "human" if owner == "robot" else "robot"
    strict = f"neither unsafe nor co-live (the {owner} holds the objective)"
    moves = {
        owner: f"(iii) every {owner} vertex keeps an edge that is {strict}",
        other: f"(iv) every {other} vertex keeps an edge that is not unsafe",
    }
    return {
        "ownership": "each template constrains only its own player's edges",
        "region": "the cooperative region is exactly the set of vertices with a winning play",
        "closure": "every edge leaving the cooperative region is unsafe for its owner",
        "winning-complies": f"(i) every winning play complies with the {other} template",
        "compliant-wins": "(ii) every play complying with both templates is winning",
        "robot-moves": moves["robot"],
        "human-moves": moves["human"],
        "status": "the status flags agree with the regions",
    }


#: Refinement steps of check (ii) before giving up (only reachable by branching).
DEFAULT_MAX_STEPS = 1_000_000
_MAX_LISTED = 5


# -- results ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Lasso:
    """A play ``prefix · cycle^ω`` in the file's terms (vertex ids, edge ids).

    ``prefix[i]`` is the source of edge ``prefix_edges[i]``, whose target is
    ``prefix[i+1]`` (or ``cycle[0]`` for the last one); ``cycle[i]`` is the
    source of ``cycle_edges[i]``, whose target is ``cycle[(i+1) % len]``.
    ``from_initial`` says whether the play starts at the initial vertex (it
    starts at ``start`` otherwise: the cycle is not reachable from the
    initial vertex in the graph the check considers).
    """

    prefix: tuple[int, ...]
    prefix_edges: tuple[int, ...]
    cycle: tuple[int, ...]
    cycle_edges: tuple[int, ...]
    from_initial: bool

    @property
    def start(self) -> int:
        """The first vertex of the lasso."""
        return self.prefix[0] if self.prefix else self.cycle[0]


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one named check.

    On failure ``message`` says what is wrong, ``details`` lists the
    offending items (at most a few), ``counterexample`` is a lasso when the
    failure is about plays, and ``vertex`` a vertex id when it is local.
    """

    name: str
    passed: bool
    message: str = ""
    details: tuple[str, ...] = ()
    counterexample: Lasso | None = None
    vertex: int | None = None
    title: str = ""


@dataclass(frozen=True, eq=False)
class VerifyReport:
    """All check results for one file; ``ok`` iff every check passed."""

    data: VerifierInput = field(repr=False)
    checks: tuple[CheckResult, ...]
    warnings: tuple[str, ...] = ()
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def failures(self) -> list[CheckResult]:
        """The checks that failed."""
        return [c for c in self.checks if not c.passed]

    def check(self, name: str) -> CheckResult:
        """The result of the check called ``name`` (one of :data:`CHECK_NAMES`)."""
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def render(self) -> str:
        """A human-readable report: one line per check, counterexamples spelled out."""
        d = self.data
        lines = [
            f"verifying {d.path}: {d.n} vertices, {d.m} edges, "
            f"{len(d.cooperative)} in the cooperative region, objective of the {d.objective}"
        ]
        for c in self.checks:
            lines.append(f"{'ok  ' if c.passed else 'FAIL'}  {c.name}: {c.title}")
            if c.passed:
                continue
            if c.message:
                lines.append(f"      {c.message}")
            lines.extend(f"      - {x}" for x in c.details)
            if c.vertex is not None:
                lines.append(f"      at {_vertex_label(d, _position(d, c.vertex))}")
            if c.counterexample is not None:
                lines.extend("      " + x for x in render_lasso(d, c.counterexample))
        lines.extend(f"warning: {w}" for w in self.warnings)
        failed = len(self.failures)
        lines.append("all checks passed" if failed == 0 else f"{failed} check(s) failed")
        return "\n".join(lines)


# -- lasso evaluation (used for the explanation and as a self-check) -----------------------------


@dataclass(frozen=True)
class LassoFacts:
    """What a lasso does with respect to the game and both templates."""

    max_priority: int
    winning: bool
    unsafe: dict[str, tuple[int, ...]]
    co_live: dict[str, tuple[int, ...]]
    violated_groups: dict[str, tuple[int, ...]]

    def complies(self, who: str) -> bool:
        """Whether the lasso's play complies with ``who``'s template (no unsafe or co-live edge, no
        violated live group).
        """
        return not (self.unsafe[who] or self.co_live[who] or self.violated_groups[who])


def _positions_of(data: VerifierInput, vids: Sequence[int]) -> list[int]:
    """Positions of vertex ids (the ids are distinct; often they are the positions)."""
    ids = np.asarray(data.ids)
    want = np.asarray(vids, dtype=np.int64)
    order = np.argsort(ids, kind="stable")
    at = np.searchsorted(ids[order], want)
    at = np.minimum(at, max(len(ids) - 1, 0))
    if len(want) and (len(ids) == 0 or bool(np.any(ids[order[at]] != want))):
        raise InternalError("a lasso names a vertex id that is not in the file")
    return [int(x) for x in order[at]]


def evaluate_lasso(data: VerifierInput, lasso: Lasso) -> LassoFacts:
    """Evaluate a lasso directly against the definitions of ``docs/format.md``.

    This is deliberately naive (set operations over the lasso's own vertices
    and edges, no graph algorithm), so it can confirm every counterexample the
    search produces.  Raises :class:`InternalError` if the lasso is not a path
    of the game.
    """
    verts = list(lasso.prefix) + list(lasso.cycle)
    edges = list(lasso.prefix_edges) + list(lasso.cycle_edges)
    if not lasso.cycle or len(lasso.cycle) != len(lasso.cycle_edges):
        raise InternalError("lasso with an empty or ill-formed cycle")
    if len(lasso.prefix) != len(lasso.prefix_edges):
        raise InternalError("lasso with an ill-formed prefix")
    pos = dict(zip(verts, _positions_of(data, verts), strict=True))
    src, tgt = data.source, data.target
    nxt = verts[1:] + [lasso.cycle[0]]
    for v, e, w in zip(verts, edges, nxt, strict=True):
        if not 0 <= e < data.m or int(src[e]) != pos[v] or int(tgt[e]) != pos[w]:
            raise InternalError(f"lasso edge {e} does not go from vertex {v} to vertex {w}")
    inf_v = np.array(sorted({pos[v] for v in lasso.cycle}), dtype=np.int64)
    inf_e = np.array(sorted(set(lasso.cycle_edges)), dtype=np.int64)
    every_e = np.array(sorted(set(edges)), dtype=np.int64)
    top = int(np.asarray(data.priority)[inf_v].max())
    unsafe, co_live, groups = {}, {}, {}

    def common(a: Any, b: Any) -> tuple[int, ...]:
        return tuple(int(x) for x in np.intersect1d(distinct(a), distinct(b), assume_unique=True))

    for who, t in (("robot", data.robot), ("human", data.human)):
        unsafe[who] = common(every_e, t.unsafe)
        co_live[who] = common(inf_e, t.co_live)
        bad = []
        for j, grp in enumerate(t.live_groups):
            cond = data.conditions[grp.condition]
            sources = np.asarray(src)[grp.edges]
            if (
                np.isin(inf_v, cond).any()
                and np.isin(inf_v, sources).any()
                and not np.isin(inf_e, grp.edges).any()
            ):
                bad.append(j)
        groups[who] = tuple(bad)
    return LassoFacts(top, top % 2 == 0, unsafe, co_live, groups)


# -- the checks ------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Group:
    who: str
    index: int
    cond: int
    edges: Ints
    sources: Ints

    def label(self) -> str:
        return f"live group {self.index} of the {self.who} template (condition set {self.cond})"


def _mask(size: int, items: Any) -> Bools:
    out = np.zeros(size, dtype=bool)
    out[np.asarray(items, dtype=np.int64)] = True
    return out


class _Problems:
    """A count of problems and the first few messages (a file may have millions)."""

    def __init__(self) -> None:
        self.count = 0
        self.shown: list[str] = []

    def add(self, items: Any, text: Callable[[int], str]) -> None:
        items = np.asarray(items).reshape(-1)
        self.count += len(items)
        room = _MAX_LISTED - len(self.shown)
        self.shown.extend(text(int(x)) for x in items[: max(room, 0)])


class _Verifier:
    """State shared by the checks: the graph as arrays, W, the template masks and trees."""

    def __init__(self, data: VerifierInput) -> None:
        self.d = data
        n, m = data.n, data.m
        self.n, self.m = n, m
        self.g = Graph(n, data.source, data.target, data.priority)
        self.src, self.tgt, self.prio = self.g.src, self.g.tgt, self.g.prio
        self.owner = np.asarray(data.owner, dtype=np.int8)
        self.ids = np.asarray(data.ids, dtype=np.int64)
        self.w = np.asarray(data.cooperative, dtype=np.int64)
        self.in_w = _mask(n, self.w)
        self.edge_w = self.in_w[self.src] & self.in_w[self.tgt]
        self.unsafe = {"robot": _mask(m, data.robot.unsafe), "human": _mask(m, data.human.unsafe)}
        self.co_live = {
            "robot": _mask(m, data.robot.co_live),
            "human": _mask(m, data.human.co_live),
        }
        self.groups: list[_Group] = []
        for who, t in (("robot", data.robot), ("human", data.human)):
            for j, grp in enumerate(t.live_groups):
                edges = np.asarray(grp.edges, dtype=np.int64)
                sources = distinct(self.src[edges]).astype(np.int64)
                self.groups.append(_Group(who, j, grp.condition, edges, sources))
        self.conditions: list[Ints] = [np.asarray(c, dtype=np.int64) for c in data.conditions]
        self.stats: dict[str, float] = {}
        self.full_tree: ParityTree | None = None
        self.tree_w: tuple[ParityTree, int] | None = None
        self.region_ok = False
        self.max_steps = DEFAULT_MAX_STEPS
        # Roles (Prop. 2): the objective's owner holds the strategy template,
        # the other player ("env") the assumption template.
        self.sys = data.objective
        self.env = "human" if self.sys == "robot" else "robot"
        self.sys_player = ROBOT if self.sys == "robot" else HUMAN
        self.everything = np.ones(n, dtype=bool)
        self.every_edge = np.ones(m, dtype=bool)

    def vmask(self, items: Any) -> Bools:
        return _mask(self.n, items)

    # -- helpers for counterexamples ------------------------------------------------------

    def lasso(
        self,
        prefix_ok: Bools,
        prefix_inside: Bools,
        lead: Sequence[int],
        cycle: Sequence[int],
    ) -> Lasso:
        """Assemble a lasso: a shortest prefix from the initial vertex (over
        ``prefix_ok`` edges between ``prefix_inside`` vertices) to the start of
        ``lead`` (or of ``cycle``), then ``lead``, then ``cycle`` forever.  If
        the initial vertex cannot get there, the play starts at ``lead``."""
        src = self.src
        first = int(src[lead[0]]) if lead else int(src[cycle[0]])
        prefix: list[int] | None = None
        from_initial = False
        init = self.d.initial
        if prefix_inside[init]:
            prefix = self.g.path([init], self.vmask([first]), prefix_inside, prefix_ok)
            from_initial = prefix is not None
        edges = (prefix or []) + list(lead)
        ids = self.ids
        return Lasso(
            prefix=tuple(int(ids[src[e]]) for e in edges),
            prefix_edges=tuple(int(e) for e in edges),
            cycle=tuple(int(ids[src[e]]) for e in cycle),
            cycle_edges=tuple(int(e) for e in cycle),
            from_initial=from_initial,
        )

    def closed_walk(
        self,
        x: int,
        inside: Bools,
        ok: Bools,
        vertex_goals: Sequence[Bools] = (),
        edge_goals: Sequence[Ints] = (),
    ) -> list[int]:
        """A closed walk from ``x`` inside a strongly connected set that visits
        a vertex of every set in ``vertex_goals`` (masks) and takes an edge of
        every set in ``edge_goals`` (edge ids; each set must meet the
        component)."""
        g, src, tgt = self.g, self.src, self.tgt
        walk: list[int] = []
        seen_v = [x]
        cur = x
        for goal in vertex_goals:
            if goal[np.asarray(seen_v)].any():
                continue
            p = g.path([cur], goal, inside, ok)
            if p is None:
                raise InternalError("a component does not reach one of its own vertices")
            walk += p
            seen_v.extend(int(tgt[e]) for e in p)
            cur = int(tgt[p[-1]]) if p else cur
        for goal_e in edge_goals:
            goal_e = np.asarray(goal_e, dtype=np.int64)
            if walk and np.isin(np.asarray(walk), goal_e).any():
                continue
            usable = goal_e[ok[goal_e] & inside[src[goal_e]] & inside[tgt[goal_e]]]
            p = g.path([cur], self.vmask(src[usable]), inside, ok)
            if p is None:
                raise InternalError("a component does not reach one of its own edges")
            walk += p
            cur = int(tgt[p[-1]]) if p else cur
            here = goal_e[(src[goal_e] == cur) & ok[goal_e] & inside[tgt[goal_e]]]
            e = int(here.min())
            walk.append(e)
            cur = int(tgt[e])
        back = g.path([cur], self.vmask([x]), inside, ok, nonempty=not walk)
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
        bad = _Problems()
        for who, t, player in (("robot", self.d.robot, ROBOT), ("human", self.d.human, HUMAN)):
            lists: list[tuple[str, Any]] = [("unsafe", t.unsafe), ("co_live", t.co_live)]
            lists += [(f"live_groups[{j}]", g.edges) for j, g in enumerate(t.live_groups)]
            for key, edges in lists:
                edges = np.asarray(edges, dtype=np.int64)
                wrong = edges[self.owner[self.src[edges]] != player]
                where = f"templates.{who}.{key}"

                def text(e: int, where: str = where) -> str:
                    return (
                        f"{where}: edge {e} {self.edge_text(e)} leaves a "
                        f"{_OWNER[int(self.owner[self.src[e]])]} vertex"
                    )

                bad.add(wrong, text)
        if not bad.count:
            return CheckResult("ownership", True)
        return CheckResult(
            "ownership",
            False,
            f"{bad.count} template entr{'y' if bad.count == 1 else 'ies'} name another player's "
            "edge",
            tuple(bad.shown),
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
        tree = parity_tree(g, np.arange(self.n), None)
        self.full_tree = tree
        good = np.zeros(self.n, dtype=bool)
        even = tree.top % 2 == 0
        for verts, nodes in tree.levels:
            good[verts[even[nodes]]] = True
        coop = g.backward_reach(good)
        missing = np.flatnonzero(coop & ~self.in_w)
        extra = np.flatnonzero(self.in_w & ~coop)
        self.region_ok = not len(missing) and not len(extra)
        if self.region_ok:
            return CheckResult("region", True)
        ids = self.ids
        details = []
        cex = None
        if len(missing):
            details.append(
                f"{len(missing)} vertex(es) outside the region have a winning play: "
                + _listing(ids[missing])
            )
            cex = self.winning_lasso_from(
                int(missing[0]), tree, self.everything, self.every_edge
            )
        if len(extra):
            details.append(
                f"{len(extra)} vertex(es) in the region have no winning play "
                "(every cycle they reach has an odd largest priority): " + _listing(ids[extra])
            )
        msg = "the stored cooperative region is wrong"
        if cex is not None:
            msg += f"; a winning play from vertex {ids[missing[0]]}, which is outside it:"
        return CheckResult("region", False, msg, tuple(details), counterexample=cex)

    def even_tops(self, tree: ParityTree) -> Bools:
        """The vertices of top priority of the even-topped nodes (each vertex is
        a top vertex of at most one node: the deepest one containing it)."""
        node = tree.deepest
        has = node >= 0
        if not len(tree):
            return has
        top = np.where(has, tree.top[np.maximum(node, 0)], -1)
        return has & (top == self.prio) & (top % 2 == 0)

    def winning_lasso_from(
        self,
        v: int,
        tree: ParityTree,
        inside: Bools,
        ok: Bools,
        lead: Sequence[int] = (),
    ) -> Lasso | None:
        """A winning lasso that starts with ``lead`` (ending at ``v``) or at ``v``:
        a shortest path to the top vertex of an even-topped node, then a
        cycle through it inside the node (largest priority = the node's top)."""
        p = self.g.path([v], self.even_tops(tree), inside, ok)
        if p is None:
            return None
        x = int(self.tgt[p[-1]]) if p else v
        members = tree.members(int(tree.deepest[x]), self.n)
        cycle = self.closed_walk(x, members, ok)
        lead_all = list(lead) + p
        ids = self.ids
        start = int(self.src[lead_all[0]]) if lead_all else x
        return Lasso(
            prefix=tuple(int(ids[self.src[e]]) for e in lead_all),
            prefix_edges=tuple(int(e) for e in lead_all),
            cycle=tuple(int(ids[self.src[e]]) for e in cycle),
            cycle_edges=tuple(int(e) for e in cycle),
            from_initial=start == self.d.initial,
        )

    def w_tree(self) -> tuple[ParityTree, int]:
        """The parity tree of the game restricted to W (all edges inside W), and its size.

        When W is the true cooperative region, every node of the whole
        graph's tree lies inside W or outside it (its vertices reach each
        other), so the restriction is read off that tree instead of being
        recomputed (node numbers are those of the whole tree; the order is
        the same)."""
        if self.region_ok and self.full_tree is not None:
            return self.full_tree.restricted(self.in_w), self.full_tree.count_inside(self.in_w)
        tree = parity_tree(self.g, self.w, self.edge_w)
        return tree, len(tree)

    # -- closure -------------------------------------------------------------------------------

    def check_closure(self) -> CheckResult:
        """An edge from W to a vertex outside W must be unsafe in the template
        of its source's owner: outside W no play is winning, so a robot that
        may take it (Π_r) or a human allowed to take it (Π_h) breaks (ii)."""
        leaving = self.in_w[self.src] & ~self.in_w[self.tgt]
        robot_edge = self.owner[self.src] == ROBOT
        unsafe_own = np.where(robot_edge, self.unsafe["robot"], self.unsafe["human"])
        bad = np.flatnonzero(leaving & ~unsafe_own)
        if not len(bad):
            return CheckResult("closure", True)
        details = tuple(
            f"edge {e} {self.edge_text(int(e))} of the "
            f"{_OWNER[int(self.owner[self.src[e]])]} is not unsafe"
            for e in bad[:_MAX_LISTED]
        )
        return CheckResult(
            "closure",
            False,
            f"{len(bad)} edge(s) leave the cooperative region without being unsafe",
            details,
        )

    def not_unsafe(self) -> Bools:
        return self.edge_w & ~self.unsafe["robot"] & ~self.unsafe["human"]

    # -- (i) ---------------------------------------------------------------------------------

    def check_winning_complies(self) -> CheckResult:
        """(i) No winning play inside W violates Π_h.

        A winning play violates Π_h in one of three ways, each checked on its
        own (the condition is a disjunction, so its emptiness splits):

        * it takes an unsafe human edge e = (u, v) with u, v in W — possible
          iff such an edge exists, since from v (in W) a winning play exists;
        * it takes a co-live human edge infinitely often — iff the edge lies
          inside an even-topped node of the parity tree of W (the node's
          closed walk through e has an even maximum): the innermost node
          containing both ends is found for all co-live edges at once, by
          climbing the tree from both ends in lockstep;
        * it violates a live group (C, H): visits C and a source of H
          infinitely often but no edge of H — iff, for some even-topped node
          K with top q, the graph K minus the edges of H has a non-trivial SCC
          containing a vertex of priority q, a vertex of C and a source of H
          (all three are positive requirements, so the SCC is the best
          candidate).  Only nodes containing both a vertex of C and a source
          of H are examined; all such nodes of one depth of the tree are
          disjoint and split by one SCC pass.

        Cost: O(h·(n+m)) for the tree of height h plus O(h·(n+m)) per human
        live group in the worst case.
        """
        tree, size = self.w_tree()
        self.tree_w = (tree, size)
        self.stats["tree_w_nodes"] = size
        problems = _Problems()
        cex: Lasso | None = None
        in_w = self.in_w
        ew = self.edge_w

        env = self.env
        assumption = self.d.human if env == "human" else self.d.robot
        # Unsafe edges of the assumption inside W.
        unsafe = np.asarray(assumption.unsafe, dtype=np.int64)
        unsafe = unsafe[ew[unsafe]]
        problems.add(
            unsafe, lambda e: f"unsafe {env} edge {e} {self.edge_text(e)} stays in the region"
        )
        if len(unsafe):
            # From the edge's target, a winning lasso needs a path to an even top.
            reach = self.g.backward_reach(self.even_tops(tree) & in_w, ew) & in_w
            can = unsafe[reach[self.tgt[unsafe]]]
            if len(can):
                cex = self.lasso_through_edge_then_win(int(can[0]), tree)

        # Co-live edges of the assumption on a winning cycle.
        co_live = np.asarray(assumption.co_live, dtype=np.int64)
        co_live = co_live[ew[co_live]]
        node = self.common_even_node(tree, self.src[co_live], self.tgt[co_live])
        hits = np.flatnonzero(node >= 0)
        problems.add(
            co_live[hits],
            lambda e: f"co-live {env} edge {e} {self.edge_text(e)} lies on a winning cycle",
        )
        if len(hits) and cex is None:
            e, i = int(co_live[hits[0]]), int(node[hits[0]])
            verts = tree.vertices(i)
            x = int(verts[self.prio[verts] == tree.top[i]].min())
            members = tree.members(i, self.n)
            cycle = self.closed_walk(x, members, ew, edge_goals=[np.array([e])])
            cex = self.lasso(ew, in_w, [], cycle)

        # Live groups of the assumption.
        even = tree.top % 2 == 0
        cond_nodes: dict[int, Bools] = {}
        for grp in self.groups:
            if grp.who != env or not len(grp.sources):
                continue
            if grp.cond not in cond_nodes:
                cond_nodes[grp.cond] = tree.touching(self.conditions[grp.cond])
            relevant = tree.touching(grp.sources) & cond_nodes[grp.cond] & even
            if not relevant.any():
                continue
            found = self.group_violation(tree, relevant, grp)
            if found is not None:
                problems.count += 1
                if len(problems.shown) < _MAX_LISTED:
                    problems.shown.append(f"{grp.label()} is violated by a winning play")
                if cex is None:
                    cex = found

        self.stats["assumption_live_groups"] = sum(1 for g in self.groups if g.who == env)
        if not problems.count:
            return CheckResult("winning-complies", True)
        return CheckResult(
            "winning-complies",
            False,
            f"{problems.count} constraint(s) of the {env} template are broken by winning plays"
            + ("; a winning play that does not comply:" if cex is not None else ""),
            tuple(problems.shown),
            counterexample=cex,
        )

    def common_even_node(self, tree: ParityTree, u: Ints, w: Ints) -> Ints:
        """Per pair (u[i], w[i]), the innermost even-topped node containing both (-1 if none)."""
        a = tree.deepest[u].astype(np.int64)
        b = tree.deepest[w].astype(np.int64)
        depth = np.append(tree.depth, -1)  # index -1: "above the roots"
        parent = np.append(tree.parent, -1)
        live = np.flatnonzero((a >= 0) & (b >= 0) & (a != b))
        a[(a < 0) | (b < 0)] = -1
        while len(live):
            x, y = a[live], b[live]
            dx, dy = depth[x], depth[y]
            up_x, up_y = dx >= dy, dy >= dx
            x = np.where(up_x, parent[x], x)
            y = np.where(up_y, parent[y], y)
            a[live], b[live] = x, y
            still = (x != y) & (x >= 0) & (y >= 0)
            a[live[(x != y) & ~still]] = -1
            live = live[still]
        near = np.append(tree.nearest(tree.top % 2 == 0), -1)
        return near[a]

    def lasso_through_edge_then_win(self, e: int, tree: ParityTree) -> Lasso | None:
        in_w, ew = self.in_w, self.edge_w
        tail = self.winning_lasso_from(int(self.tgt[e]), tree, in_w, ew)
        if tail is None:
            return None
        return self.lasso(ew, in_w, [e, *tail.prefix_edges], list(tail.cycle_edges))

    def group_violation(self, tree: ParityTree, relevant: Bools, grp: _Group) -> Lasso | None:
        """A winning lasso inside a ``relevant`` node violating the live group, if
        any: from the first such node in tree order, its first SCC (by
        smallest vertex) of the node minus H that has a source, a vertex of
        the condition and a vertex of the node's top priority."""
        ok = self.edge_w.copy()
        ok[grp.edges] = False
        is_src = self.vmask(grp.sources)
        is_cond = self.vmask(self.conditions[grp.cond])
        for verts, nodes in tree.levels:
            pick = relevant[nodes]
            if not pick.any():
                continue
            members, within = verts[pick], nodes[pick]
            labels, count = self.g.sccs(members, ok, within)
            if not count:
                continue
            inside = labels >= 0
            lab, mv, node_of = labels[inside], members[inside], within[inside]
            has_src = np.bincount(lab[is_src[mv]], minlength=count) > 0
            has_cond = np.bincount(lab[is_cond[mv]], minlength=count) > 0
            has_top = np.bincount(lab[self.prio[mv] == tree.top[node_of]], minlength=count) > 0
            good = np.flatnonzero(has_src & has_cond & has_top)
            if not len(good):
                continue
            comp_node = np.zeros(count, dtype=np.int64)
            comp_node[lab] = node_of
            # First node in tree order, then first component by smallest vertex.
            c = int(good[np.lexsort((good, comp_node[good]))[0]])
            comp = mv[lab == c]
            q = int(tree.top[comp_node[c]])
            x = int(comp[self.prio[comp] == q].min())
            cs = self.vmask(comp)
            cycle = self.closed_walk(x, cs, ok, vertex_goals=[is_cond & cs, is_src & cs])
            return self.lasso(self.edge_w, self.in_w, [], cycle)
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
        commit to C).  Every component of a round is refined at once (see
        :class:`_StreettRefinement`).  Without branching the search is
        polynomial, O((g + h)·(n + m)) for g groups and a tree of height h;
        the branching is bounded by the number of distinct condition sets,
        and cannot be avoided for arbitrary files: a live group
        {C = {a}, H = {b → sink}} forbids a and b on one cycle, and cycles
        avoiding forbidden pairs are NP-hard to find (Gabow, Maheshwari and
        Osterweil, IEEE TSE 2(3), 1976, doi:10.1109/TSE.1976.233814), so (ii)
        is coNP-hard in general.
        """
        ok2 = self.not_unsafe()
        for who in ("robot", "human"):
            ok2 &= ~self.co_live[who]
        if self.tree_w is not None and not (self.edge_w & ~ok2).any():
            # No edge of W is unsafe or co-live: (W, E'') is (W, edges inside W).
            tree, size = self.tree_w
        else:
            tree = parity_tree(self.g, self.w, ok2)
            size = len(tree)
        self.stats["tree_ii_nodes"] = size
        refine = _StreettRefinement(self, ok2, self.max_steps)
        found: Ints | None = None
        odd = tree.top % 2 == 1
        for verts, nodes in tree.levels:
            pick = odd[nodes]
            if not pick.any():
                continue
            found = refine.search(verts[pick], nodes[pick], tree.top)
            if found is not None:
                break
        self.stats["refinement_steps"] = refine.steps
        self.stats["refinement_branches"] = refine.branches
        self.stats["refinement_rounds"] = refine.rounds
        if found is None:
            return CheckResult("compliant-wins", True)
        q = int(self.prio[found].max())
        x = int(found[self.prio[found] == q].min())
        cycle = self.fair_cycle(x, found, ok2)
        cex = self.lasso(self.not_unsafe(), self.in_w, [], cycle)
        return CheckResult(
            "compliant-wins",
            False,
            f"a play complies with both templates but its largest recurring priority is {q} (odd):",
            counterexample=cex,
        )

    def fair_cycle(self, x: int, comp: Ints, ok: Bools) -> list[int]:
        """A short closed walk through ``x`` inside the fair component ``comp``
        that satisfies every live group: start with a shortest cycle, and
        while the walk meets a group's condition and sources without taking
        one of its edges, add a detour through such an edge (``comp`` has
        one, being fair).  Each group is repaired at most once, so this
        terminates, and the walk stays inside ``comp`` and ``ok``."""
        inside = self.vmask(comp)
        groups = [
            g
            for g in self.groups
            if inside[g.sources].any() and inside[self.conditions[g.cond]].any()
        ]
        walk = self.closed_walk(x, inside, ok)
        while True:
            seen_v = self.src[np.asarray(walk)]
            taken = np.asarray(walk, dtype=np.int64)
            need = next(
                (
                    g.edges
                    for g in groups
                    if np.isin(seen_v, g.sources).any()
                    and np.isin(seen_v, self.conditions[g.cond]).any()
                    and not np.isin(taken, g.edges).any()
                ),
                None,
            )
            if need is None:
                return walk
            walk += self.closed_walk(x, inside, ok, edge_goals=[need])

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
        allowed = ~unsafe & ~co_live if strict else ~unsafe
        has = self.g.out_degree(allowed) > 0
        bad = np.flatnonzero(self.in_w & (self.owner == player) & ~has)
        if not len(bad):
            return CheckResult(name, True)
        ids = self.ids
        what = "unsafe or co-live" if strict else "unsafe"
        v0 = int(bad[0])
        details = tuple(
            f"edge {e} {self.edge_text(int(e))}: " + ("unsafe" if unsafe[e] else "co-live")
            for e in self.g.out_edges(v0)
        ) or ("it has no out-edge at all",)
        return CheckResult(
            name,
            False,
            f"{len(bad)} {who} vertex(es) of the region have only {what} edges: "
            + _listing(ids[bad])
            + f"; the edges of vertex {ids[v0]}:",
            details[:_MAX_LISTED],
            vertex=int(ids[v0]),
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
            rr = np.asarray(d.zero_sum, dtype=np.int64)
            outside = rr[~self.in_w[rr]]
            if len(outside):
                problems.append(
                    "the zero-sum region is not inside the cooperative region: "
                    + _listing(self.ids[outside])
                )
            alone = bool(np.any(rr == d.initial))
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
                edges = np.asarray(grp.edges, dtype=np.int64)
                if not len(edges):
                    out.append(
                        f"templates.{who}.live_groups[{j}] has no edges (it constrains nothing)"
                    )
                elif bool(np.all(dead[edges] | colive[edges])):
                    out.append(
                        f"templates.{who}.live_groups[{j}]: every edge is unsafe or co-live in the "
                        "same template, so its sources can only be visited finitely often"
                    )
            outside = sum(
                int(np.count_nonzero(~self.in_w[self.src[np.asarray(es, dtype=np.int64)]]))
                for es in (t.unsafe, t.co_live)
            )
            if outside:
                out.append(
                    f"templates.{who}: {outside} unsafe/co-live edge(s) leave vertices "
                    "outside the cooperative region (they never matter)"
                )
        return out

    def edge_text(self, e: int) -> str:
        ids = self.ids
        act = self.d.action[e] if self.d.action is not None else None
        arrow = f"{ids[self.src[e]]} -> {ids[self.tgt[e]]}"
        return f"({arrow}{', ' + act if act else ''})"



def _lookup(table: tuple[Ints, Ints], keys: Ints) -> Ints:
    """The counts of ``keys`` in a tally (0 for absent keys)."""
    u, c = table
    if not len(u):
        return np.zeros(len(keys), dtype=np.int64)
    at = np.minimum(np.searchsorted(u, keys), len(u) - 1)
    return np.where(u[at] == keys, c[at], 0)


def _member(sorted_keys: Ints, keys: Ints) -> Bools:
    if not len(sorted_keys):
        return np.zeros(len(keys), dtype=bool)
    at = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return sorted_keys[at] == keys


@dataclass
class _Family:
    """Disjoint components refined together (one depth of the tree, or one branch).

    ``members`` (sorted vertices) are fixed for the family's life; ``comp``
    (aligned) is each member's component, -1 once removed.  ``q``,
    ``origin`` (the tree node it came from) and the committed condition sets
    (keys ``component · K + condition``) are per component.  The edges and
    incidences are in member positions, restricted to the family once.
    """

    members: Ints
    comp: Ints
    q: Ints
    origin: Ints
    commits: Ints
    ls: Ints
    lt: Ints
    src_v: Ints
    src_g: Ints
    src_c: Bools
    cond_v: Ints
    cond_k: Ints
    h_s: Ints
    h_t: Ints
    h_g: Ints


class _StreettRefinement:
    """The search of check (ii): SCC refinement for live groups and one parity level.

    ``search(vertices, nodes, tops)`` looks, in every odd-topped node of one
    depth of the tree at once, for a non-trivial SCC S (over the edges
    ``ok``) that contains a vertex of the node's top priority and satisfies
    every live group, and returns the first one in node order, or None.

    Each round handles every open component of a family with whole-array
    operations: per (component, group) and (component, condition set) counts
    by one sort of the incidence keys, the forced rules of
    :meth:`_Verifier.check_compliant_wins` applied to every violated pair at
    once (each rule's removal is justified on the component alone, so their
    union is too), then one SCC pass over what remains.  A component where no
    rule removes anything is final: fair (every group satisfied), empty of
    q-vertices (dropped) or undecided, in which case it branches into two
    families, as in the one-component-at-a-time search.
    """

    def __init__(self, v: _Verifier, ok: Bools, max_steps: int) -> None:
        self.v = v
        self.ok = ok
        self.max_steps = max_steps
        self.steps = 0
        self.branches = 0
        self.rounds = 0
        groups = v.groups
        self.G = max(len(groups), 1)
        used = sorted({g.cond for g in groups})
        self.K = max(len(used), 1)
        index = {k: i for i, k in enumerate(used)}
        self.group_k = np.array([index[g.cond] for g in groups], dtype=np.int64)
        self.k_name = np.array(used, dtype=np.int64)
        scratch = np.zeros(v.n, dtype=bool)
        src_v, src_g, src_c = [], [], []
        for j, g in enumerate(groups):
            cond = v.conditions[g.cond]
            scratch[cond] = True
            src_v.append(g.sources)
            src_g.append(np.full(len(g.sources), j, dtype=np.int32))
            src_c.append(scratch[g.sources])
            scratch[cond] = False
        def cat(parts: list[Any], dt: Any) -> Any:
            return np.concatenate(parts).astype(dt) if parts else np.zeros(0, dtype=dt)

        # 4-byte incidence arrays: vertex and edge ids fit the graph's index type.
        dt = v.src.dtype
        self.src_v = cat(src_v, dt)
        self.src_g = cat(src_g, np.int32)
        self.src_c = cat(src_c, bool)
        self.cond_v = cat([v.conditions[k] for k in used], dt)
        self.cond_k = cat([np.full(len(v.conditions[k]), i, dtype=np.int32)
                           for i, k in enumerate(used)], np.int32)
        h_e = cat([g.edges for g in groups], dt)
        h_g = cat([np.full(len(g.edges), j, dtype=np.int32) for j, g in enumerate(groups)],
                  np.int32)
        keep = ok[h_e]  # an edge outside ``ok`` is never inside a component
        self.h_e, self.h_g = h_e[keep], h_g[keep]
        self._pos = np.full(v.n, -1, dtype=dt)

    def _family(self, members: Ints, comp: Ints, q: Ints, origin: Ints, commits: Ints) -> _Family:
        v = self.v
        ls, lt = v.g.subgraph_edges(members, self.ok, comp)
        pos = self._pos
        pos[members] = np.arange(len(members), dtype=pos.dtype)
        try:
            sl = pos[self.src_v]
            si = sl >= 0
            cl = pos[self.cond_v]
            ci = cl >= 0
            hs, ht = pos[v.src[self.h_e]], pos[v.tgt[self.h_e]]
            hi = (hs >= 0) & (ht >= 0)
        finally:
            pos[members] = -1
        return _Family(members, comp, q, origin, commits, ls, lt,
                       sl[si], self.src_g[si], self.src_c[si], cl[ci], self.cond_k[ci],
                       hs[hi], ht[hi], self.h_g[hi])

    def search(self, vertices: Ints, nodes: Ints, tops: Ints) -> Ints | None:
        """The first fair component (vertices) of the odd nodes given by
        ``vertices``/``nodes`` (one depth of the tree), or None."""
        order = distinct(nodes)
        comp = np.searchsorted(order, nodes).astype(self._pos.dtype)
        start = self._family(
            vertices, comp, tops[order], order, np.zeros(0, dtype=np.int64)
        )
        work = [start]
        best: tuple[int, Ints] | None = None
        while work:
            fam = work.pop()
            found = self._refine(fam, work, best[0] if best else None)
            if found is not None and (best is None or found[0] < best[0]):
                best = found
        return None if best is None else best[1]

    def _refine(
        self, f: _Family, work: list[_Family], bound: int | None
    ) -> tuple[int, Ints] | None:
        """Refine a family to the end; push branch families on ``work``.
        Returns the fair component of the smallest origin (below ``bound``)."""
        v, G, K = self.v, self.G, self.K
        prio = v.prio[f.members]
        best: tuple[int, Ints] | None = None
        while True:
            ncomp = len(f.q)
            if bound is not None or best is not None:
                limit = min(x for x in (bound, best[0] if best else None) if x is not None)
                # A component can only matter if it comes from an earlier node.
                drop = f.origin >= limit
                if drop.any():
                    f.comp[(f.comp >= 0) & drop[np.maximum(f.comp, 0)]] = -1
            self.steps += ncomp
            self.rounds += 1
            # Without branching every round shrinks every open component, so the
            # search ends by itself; the budget only bounds the branching.
            if self.steps > self.max_steps and self.branches:
                raise LimitExceeded(
                    f"check (ii) gave up after {self.max_steps} refinement steps: the live "
                    f"groups need branching over {len({g.cond for g in v.groups})} "
                    "condition sets (docs/verifier.md, Complexity)"
                )
            comp = f.comp
            alive = comp >= 0
            if not alive.any():
                return best
            cq = np.where(alive, f.q[np.maximum(comp, 0)], -1)
            is_q = alive & (prio == cq)
            q_count = np.bincount(comp[is_q], minlength=ncomp)
            # Per (component, group): sources present, sources in the condition, H edges inside.
            sc = comp[f.src_v]
            si = sc >= 0
            s_key = sc[si].astype(np.int64) * G + f.src_g[si]
            size_g, size_k = ncomp * G, ncomp * K
            src_tab = count_pairs(s_key, size_g)
            srcc_tab = count_pairs(s_key[f.src_c[si]], size_g)
            hc = comp[f.h_s]
            hi = (hc >= 0) & (hc == comp[f.h_t])
            h_tab = count_pairs(hc[hi].astype(np.int64) * G + f.h_g[hi], size_g)
            cc = comp[f.cond_v]
            ci = cc >= 0
            c_key = cc[ci].astype(np.int64) * K + f.cond_k[ci]
            cond_tab = count_pairs(c_key, size_k)
            qcond_tab = count_pairs(c_key[is_q[f.cond_v[ci]]], size_k)
            pairs, n_src = src_tab
            pc, pj = pairs // G, pairs % G
            pk = pc * K + self.group_k[pj]
            n_cond = _lookup(cond_tab, pk)
            violated = (n_cond > 0) & (_lookup(h_tab, pairs) == 0) & (q_count[pc] > 0)
            n_srcc = _lookup(srcc_tab, pairs)
            rule_a = violated & (_member(f.commits, pk) | (n_srcc == n_src))
            rule_b = violated & ~rule_a & (n_srcc == n_cond)
            rule_c = violated & ~rule_a & ~rule_b & (_lookup(qcond_tab, pk) == q_count[pc])
            stuck = violated & ~(rule_a | rule_b | rule_c)
            drop_src = np.sort(pairs[rule_a | rule_c])
            drop_cond = distinct(pk[rule_b])
            remove = np.zeros(len(comp), dtype=bool)
            if len(drop_src):
                hit = np.flatnonzero(si)[_member(drop_src, s_key)]
                remove[f.src_v[hit]] = True
            if len(drop_cond):
                hit = np.flatnonzero(ci)[_member(drop_cond, c_key)]
                remove[f.cond_v[hit]] = True
            changed = np.zeros(ncomp, dtype=bool)
            changed[comp[remove & alive]] = True
            empty = q_count == 0
            bad = np.zeros(ncomp, dtype=bool)
            bad[pc[violated]] = True
            fair = ~changed & ~empty & ~bad
            undecided = np.zeros(ncomp, dtype=bool)
            undecided[pc[stuck]] = True
            undecided &= ~changed & ~empty
            if fair.any():
                c = int(np.flatnonzero(fair)[np.argmin(f.origin[fair])])
                if best is None or int(f.origin[c]) < best[0]:
                    best = (int(f.origin[c]), f.members[comp == c])
            new_commits = distinct(pk[rule_c])
            if undecided.any():
                self._branch(f, undecided, pc[stuck], pj[stuck], work)
            # Continue with the components that lost vertices.
            keep = alive & changed[np.maximum(comp, 0)] & ~remove
            if not keep.any():
                return best
            commits = distinct(np.concatenate([f.commits, new_commits]))
            self._split(f, keep, commits)

    def _split(self, f: _Family, keep: Bools, commits: Ints) -> None:
        """Re-split the kept members into SCCs; components inherit q, origin, commits."""
        K = self.K
        comp = np.where(keep, f.comp, -1)
        at = comp[f.ls]
        edge = at >= 0
        edge &= at == comp[f.lt]
        del at
        f.ls, f.lt = f.ls[edge], f.lt[edge]
        labels, count = scc_labels(len(comp), f.ls, f.lt, self.v.g.parallel)
        parent = np.zeros(count, dtype=np.int64)
        has = labels >= 0
        parent[labels[has]] = comp[has]
        if len(commits):
            pc, pk = commits // K, commits % K
            order = np.argsort(parent, kind="stable")
            lo = np.searchsorted(parent[order], pc, side="left")
            hi = np.searchsorted(parent[order], pc, side="right")
            kids = order[spans(lo, hi)]
            f.commits = distinct(kids * K + np.repeat(pk, hi - lo))
        else:
            f.commits = commits
        f.q, f.origin = f.q[parent], f.origin[parent]
        f.comp = labels

    def _branch(
        self, f: _Family, undecided: Bools, sc: Ints, sj: Ints, work: list[_Family]
    ) -> None:
        """Branch every undecided component on the condition set of its first
        violated group: (A) the cycle avoids C (remove C), (B) it meets C
        (commit to C; remove the sources of its violated groups with that
        condition).  Each branch is a new family."""
        K = self.K
        cs = np.flatnonzero(undecided)
        self.branches += len(cs)
        sel = undecided[sc]
        sc, sj = sc[sel], sj[sel]
        order = np.lexsort((sj, sc))
        sc, sj = sc[order], sj[order]
        first = first_occurrences(sc)
        k0 = np.zeros(len(f.q), dtype=np.int64)
        k0[sc[first]] = self.group_k[sj[first]]
        comp = f.comp
        member = (comp >= 0) & undecided[np.maximum(comp, 0)]
        # (A): drop the members of C_k0.
        drop_a = np.zeros(len(comp), dtype=bool)
        cc = comp[f.cond_v]
        hit = (cc >= 0) & undecided[np.maximum(cc, 0)] & (f.cond_k == k0[np.maximum(cc, 0)])
        drop_a[f.cond_v[hit]] = True
        # (B): drop the sources of the violated groups with condition k0.
        same = self.group_k[sj] == k0[sc]
        b_keys = distinct(sc[same] * self.G + sj[same])
        s_key = comp[f.src_v].astype(np.int64) * self.G + f.src_g
        ok_src = (comp[f.src_v] >= 0) & _member(b_keys, s_key)
        drop_b = np.zeros(len(comp), dtype=bool)
        drop_b[f.src_v[ok_src]] = True
        keys = f.commits[undecided[f.commits // K]]
        for drop, extra in ((drop_a, np.zeros(0, dtype=np.int64)), (drop_b, cs * K + k0[cs])):
            keep = member & ~drop
            idx = np.flatnonzero(member)
            sub = self._family(
                f.members[idx], comp[idx], f.q, f.origin, distinct(np.concatenate([keys, extra]))
            )
            sub_keep = keep[idx]
            self._split(sub, sub_keep, sub.commits)
            if len(sub.q):
                work.append(sub)



def _listing(items: Any) -> str:
    items = np.asarray(items).reshape(-1)
    shown = ", ".join(str(int(x)) for x in items[:_MAX_LISTED])
    return shown + (f", … ({len(items)} in all)" if len(items) > _MAX_LISTED else "")


def _position(d: VerifierInput, vid: int) -> int:
    hits = np.flatnonzero(d.ids == vid)
    return int(hits[0])


def _vertex_label(d: VerifierInput, v: int) -> str:
    owner = _OWNER[int(d.owner[v])]
    parts = [f"vertex {int(d.ids[v])}", owner, f"priority {int(d.priority[v])}"]
    if d.names is not None and d.names[v]:
        parts.append(str(d.names[v]))
    if d.state is not None and d.state[v] is not None:
        s = d.state[v]
        text = f"state {s}"
        if d.state_atoms is not None and s is not None:
            text += " {" + " ".join(d.state_atoms[s]) + "}"
        parts.append(text)
    if d.automaton_state is not None and d.automaton_state[v] is not None:
        parts.append(f"q{d.automaton_state[v]}")
    return "  ".join(parts)


def render_lasso(d: VerifierInput, lasso: Lasso) -> list[str]:
    """The lasso as a sequence of states and actions, prefix then cycle."""
    every = list(lasso.prefix) + list(lasso.cycle)
    pos = dict(zip(every, _positions_of(d, every), strict=True))

    def edge_line(e: int) -> str:
        act = d.action[e] if d.action is not None else None
        return f"    --[edge {e}{': ' + act if act else ''}]-->"

    facts = evaluate_lasso(d, lasso)
    out = []
    where = "the initial vertex" if lasso.from_initial else f"vertex {lasso.start}"
    out.append(
        f"counterexample from {where}: the largest priority on the cycle is {facts.max_priority} "
        f"({'winning' if facts.winning else 'losing'})"
    )
    if not lasso.from_initial:
        out.append(
            "(the cycle is not reachable from the initial vertex in the graph this check uses)"
        )
    if lasso.prefix:
        out.append("prefix:")
        for v, e in zip(lasso.prefix, lasso.prefix_edges, strict=True):
            out.append("  " + _vertex_label(d, pos[v]))
            out.append(edge_line(e))
    out.append("cycle (repeated forever):")
    for v, e in zip(lasso.cycle, lasso.cycle_edges, strict=True):
        out.append("  " + _vertex_label(d, pos[v]))
        out.append(edge_line(e))
    out.append(f"  back to vertex {lasso.cycle[0]}")
    for who in ("robot", "human"):
        bits = []
        if facts.unsafe[who]:
            bits.append("takes unsafe edge(s) " + ", ".join(map(str, facts.unsafe[who])))
        if facts.co_live[who]:
            bits.append("repeats co-live edge(s) " + ", ".join(map(str, facts.co_live[who])))
        if facts.violated_groups[who]:
            bits.append("violates live group(s) " + ", ".join(map(str, facts.violated_groups[who])))
        out.append(f"against the {who} template: " + ("; ".join(bits) if bits else "complies"))
    return out


# -- entry points ------------------------------------------------------------------------------


def verify(data: VerifierInput, *, max_steps: int = DEFAULT_MAX_STEPS) -> VerifyReport:
    """Run every check of ``docs/verifier.md`` on a loaded templates file.

    Every counterexample is re-evaluated with :func:`evaluate_lasso` before it
    is reported; a lasso that does not show what its check claims is a bug of
    the verifier and raises :class:`InternalError`.  Check (ii) is coNP-hard
    for arbitrary files; if its refinement needs more than ``max_steps``
    steps, :class:`hrli.errors.LimitExceeded` is raised.
    """
    t0 = time.perf_counter()
    v = _Verifier(data)
    v.max_steps = max_steps
    v.stats["seconds_setup"] = time.perf_counter() - t0
    return run_checks(v, data, t0)


def run_checks(v: Any, data: VerifierInput, t0: float) -> VerifyReport:
    """Run the checks of a checker ``v`` (``check_ownership`` … ``check_status``,
    ``warnings``, ``stats``) in the order of :data:`CHECK_NAMES` and confirm
    every counterexample; ``t0`` is when the work started."""
    runs: list[tuple[str, Callable[[], CheckResult]]] = [
        ("ownership", v.check_ownership),
        ("region", v.check_region),
        ("closure", v.check_closure),
        ("winning-complies", v.check_winning_complies),
        ("compliant-wins", v.check_compliant_wins),
        ("robot-moves", lambda: v.check_moves("robot-moves", ROBOT)),
        ("human-moves", lambda: v.check_moves("human-moves", HUMAN)),
        ("status", v.check_status),
    ]
    titles = check_titles(data.objective)
    checks = []
    for name, fn in runs:
        t1 = time.perf_counter()
        result = fn()
        checks.append(dataclasses.replace(result, title=titles[name]))
        v.stats[f"seconds_{name}"] = time.perf_counter() - t1
    for c in checks:
        if c.counterexample is not None:
            _confirm(data, c)
    v.stats["seconds"] = time.perf_counter() - t0
    return VerifyReport(data, tuple(checks), tuple(v.warnings()), dict(v.stats))


def _confirm(data: VerifierInput, c: CheckResult) -> None:
    assert c.counterexample is not None
    facts = evaluate_lasso(data, c.counterexample)
    fine = {
        "region": facts.winning,
        "winning-complies": facts.winning
        and not facts.complies("human" if data.objective == "robot" else "robot"),
        "compliant-wins": not facts.winning and facts.complies("robot") and facts.complies("human"),
    }.get(c.name, True)
    if not fine:
        raise InternalError(f"the counterexample of check {c.name!r} does not show the failure")


def main_verify(path: str, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """``hrli verify FILE``: 0 if every check passes, 1 if one fails (the
    report with its counterexamples goes to ``out``), 2 for an unreadable or
    malformed file (one message on ``err``, no traceback)."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    try:
        data = load_templates(path)
        report = verify(data)
    except HrliError as exc:
        print(str(exc), file=err)
        return 2
    print(report.render(), file=out)
    return 0 if report.ok else 1
