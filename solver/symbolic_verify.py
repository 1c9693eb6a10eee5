"""``hrli verify`` on a symbolic templates file (docs/symbolic.md, "Verification").

Like the explicit verifier (docs/verifier.md), this shares no code with the
solvers.  It reads the file (the node table through
:func:`hrli.fileio.parse_node_table`, shared with the runtime's reader),
builds the file's BDDs back in BuDDy, and checks the guarantees of Prop. 2
by symbolic fixpoints of its own:

* ``ownership``: Π_r's edges leave robot vertices, Π_h's human vertices;
* ``region``: the cooperative region W is exactly the set of vertices with a
  winning play.  It is recomputed priority by priority, not by the template
  recursion: for every even d, the Büchi set
  ``νZ. μY. S_d ∧ ((P_d ∧ EX Z) ∨ EX Y)`` inside ``S_d`` = {priority ≤ d}
  (a cycle whose largest priority is d), and then backward reachability;
* ``closure``: every edge from W to outside W is unsafe for its source's owner;
* ``winning-complies`` (i): no winning play inside W violates Π_h, by one
  generalised Büchi emptiness check per violation kind and even priority;
* ``compliant-wins`` (ii): no play inside W that complies with Π_r and Π_h
  loses, by SCC refinement on symbolic sets (docs/verifier.md, "Symbolic
  files");
* ``robot-moves`` / ``human-moves``: (iii) and (iv) of docs/verifier.md;
* ``status``: the zero-sum region lies inside W.

**One pre-image per step, not one per move.**  Edge sets are BDDs over
(action, state): ⌈log₂ m⌉ action variables at the top of the order, then
every state variable followed by its next copy.  The transition relation
``T(a, x, x') = ⋁_k [a = k] ∧ guard_k(x) ∧ ⋀_i x'_i ↔ f_{k,i}(x)`` (with
``f_{k,i} = x_i`` for the variables move k leaves alone) is built once, in
clusters of a few moves (:data:`CLUSTER_MOVES`); it gives the edges into a
set, ``∃x'. T ∧ Y(x')``.  The vertex-level steps (pre-images and successor
sets, every fixpoint's step) do not need to know which move an edge is, so
they use the *step relation* ``∃a. T ∧ V(x)`` (V the vertices): the action
bits quantified away once, the moves' relations merged, up to
:data:`STEP_NODES` nodes a part.  Spot's BuDDy binding cannot build the
``bddPair`` a renaming needs, so ``Y(x)`` becomes ``Y(x')`` by the
relational product ``∃x. Y(x) ∧ ⋀_i (x_i ↔ x'_i)`` with the identity
relation (one ``bdd_appex``, linear in the size of ``Y`` for the interleaved
order), and the pre-image is one more ``bdd_appex`` per part of the step
relation: ``Pre(Y) = ∃x'. S ∧ Y(x')``.  Successor sets go the other way with
the same identity relation.

For a game of at most ``max_vertices`` vertices the game is also enumerated
from the file and the explicit verifier checks it
(:func:`hrli.solver.verifier.verify`, every check of docs/verifier.md); the
report shows both, so that the two verifiers can be compared.
"""

from __future__ import annotations

import json
import sys
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np

from hrli.errors import HrliError, TemplateFileError
from hrli.fileio import parse_node_table, read_regular
from hrli.solver.bdd import BDD, BddManager

FORMAT = "hrli-symbolic-templates"
DEFAULT_MAX_VERTICES = 200_000
#: Moves per cluster of the transition relation, and the largest cluster BDD (nodes).  One
#: relation for all moves was twice as slow per pre-image as clusters of 4 to 16 moves on the
#: 5×5 gridworld (101 moves; 0.19 s against 0.09–0.10 s a step on its largest sets), one
#: relation per move about as fast as 8 but with 8 times the calls.
CLUSTER_MOVES = 8
CLUSTER_NODES = 50_000
#: The largest part of a step relation (nodes).  Without the action bits the moves' relations
#: share their nodes: on the 6×6 gridworld (145 moves) the whole step relation restricted to
#: the vertices has 9,374 nodes, and a pre-image of the verifier's largest sets took 0.07–0.1 s
#: with it against 0.8–1.4 s with the 19 clusters of (action, state) edges.
STEP_NODES = 200_000


@dataclass
class SymbolicFile:
    """The file's BDDs rebuilt in a manager, plus its node table for evaluation."""

    path: str
    header: dict[str, Any]
    bdd: BddManager
    variables: list[str]
    action_bits: list[str]
    nodes: dict[int, BDD]  # node id -> BDD, for the ids the header names
    level: Any
    low: Any
    high: Any

    def root(self, node: int) -> BDD:
        """The BDD of stored node ``node``."""
        return self.nodes[node]

    def holds(self, node: int, x: tuple[bool, ...]) -> bool:
        """Whether the BDD at ``node`` is true under the valuation ``x``."""
        while node > 1:
            node = self.high[node] if x[self.level[node]] else self.low[node]
        return node == 1


def _root_nodes(roots: Any, key: str = "") -> Iterator[int]:
    if key == "condition_priority":
        return
    if key == "priorities":
        for _, node in roots:
            yield node
    elif isinstance(roots, dict):
        for k, v in roots.items():
            yield from _root_nodes(v, k)
    elif isinstance(roots, list):
        for v in roots:
            yield from _root_nodes(v)
    else:
        yield roots


def read(path: str) -> SymbolicFile:
    """Parse the file and rebuild its nodes bottom-up (``ite(var, high, low)``)."""
    data = read_regular(path, what="templates file")
    newline = data.find(b"\n")
    first = data if newline < 0 else data[:newline]
    try:
        header = json.loads(first.decode("utf-8", "replace"))
    except json.JSONDecodeError as exc:
        raise TemplateFileError(f"{path}:1: the header is not JSON: {exc.msg}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise TemplateFileError(f"{path}:1: not a {FORMAT} file")
    try:
        variables = [str(v) for v in header["variables"]]
        n = int(header["nodes"])
        moves = header["roots"]["moves"]
        wanted = sorted(set(_root_nodes(header["roots"])))
    except (KeyError, TypeError, ValueError) as exc:
        raise TemplateFileError(f"{path}:1: malformed header ({exc})") from None
    level, low, high = parse_node_table(path, data[len(first) + 1:], n, len(variables))
    if wanted and (not all(isinstance(r, int) for r in wanted) or wanted[0] < 0
                   or wanted[-1] >= n + 2):
        raise TemplateFileError(f"{path}:1: a root is no node id of the file")
    # action variables on top, then every variable followed by its next copy
    width = max(1, (len(moves) - 1).bit_length())
    action_bits = [f"@action{j}" for j in range(width)]
    names = list(action_bits)
    for v in variables:
        names += [v, v + "'"]
    b = BddManager(names)
    ite = b.b.bdd_ite
    var = [b.var(v) for v in variables]
    built: list[BDD] = [b.false, b.true]
    for lvl, lo, hi in zip(level[2:].tolist(), low[2:].tolist(), high[2:].tolist(), strict=True):
        built.append(ite(var[lvl], built[hi], built[lo]))
    nodes = {r: built[r] for r in wanted}
    del built
    # memoryviews: indexing gives Python ints, as fast as lists (the enumeration walks them)
    return SymbolicFile(path, header, b, variables, action_bits, nodes, memoryview(level),
                        memoryview(low), memoryview(high))


@dataclass
class SymbolicCheck:
    """The outcome of one check: passed, failed, or not checked (``None``), with a message."""

    name: str
    passed: bool | None  # None: not checked
    message: str = ""


@dataclass
class SymbolicReport:
    """The verdict on a symbolic templates file: the symbolic checks, and the explicit
    verifier's report when the game was small enough to enumerate.
    """

    path: str
    vertices: int
    checks: list[SymbolicCheck] = field(default_factory=list)
    explicit: Any = None  # the explicit verifier's report, when the game was enumerated
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether no check failed (checks not run do not count) and the explicit report, if
        any, is ok.
        """
        return all(c.passed is not False for c in self.checks) and (
            self.explicit is None or self.explicit.ok)

    def check(self, name: str) -> SymbolicCheck:
        """The symbolic check called ``name``."""
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def render(self) -> str:
        """The report as ``hrli verify`` prints it."""
        lines = [f"verifying {self.path} (symbolic): {self.vertices} vertices"]
        for c in self.checks:
            mark = "ok  " if c.passed else ("FAIL" if c.passed is False else "n/a ")
            lines.append(f"{mark}  {c.name}" + (f": {c.message}" if c.message else ""))
        if self.explicit is not None:
            lines.append("the enumerated game, by the explicit verifier:")
            lines.extend("  " + ln for ln in self.explicit.render().splitlines())
        failed = sum(1 for c in self.checks if c.passed is False)
        if self.explicit is not None and not self.explicit.ok:
            failed += len(self.explicit.failures)
        lines.append("all checks passed" if failed == 0 else f"{failed} check(s) failed")
        return "\n".join(lines)


class _Game:
    """The file's game with a clustered transition relation (see the module docstring)."""

    def __init__(self, f: SymbolicFile) -> None:
        b = self.b = f.bdd
        h = f.header
        roots = h["roots"]
        self.f = f
        self.vertices: BDD = f.root(roots["vertices"])
        self.x_cube = b.cube(f.variables)
        self.x_next_cube = b.cube(v + "'" for v in f.variables)
        self.a_cube = b.cube(f.action_bits)
        self.ax_cube = self.a_cube & self.x_cube
        # the identity relation ⋀ x_i ↔ x'_i, built from the bottom (a chain of 3 nodes per
        # variable in the interleaved order)
        ident = b.true
        for v in reversed(f.variables):
            ident = ident & b.iff(b.var(v), b.var(v + "'"))
        self.ident = ident
        self.code = [self._code(k) for k in range(len(roots["moves"]))]
        self.guards: list[BDD] = []
        for k, m in enumerate(roots["moves"]):
            guard = f.root(m["guard"])
            parts = m.get("guard_parts")
            if parts is not None and b.conj(f.root(p) for p in parts) != guard:
                raise TemplateFileError(
                    f"{f.path}:1: roots.moves[{k}]: the guard parts do not conjoin to the guard")
            self.guards.append(guard)
        # all edges, as a BDD over (action, state)
        self.enabled = self.vertices & b.disj(c & g for c, g in zip(self.code, self.guards,
                                                                    strict=True))
        self.clusters: list[BDD] = []
        current = b.false
        in_current = 0
        for k, m in enumerate(roots["moves"]):
            changed = dict(m["update"])
            rel = self.code[k] & self.guards[k]
            for v in reversed(f.variables):  # bottom-up keeps the conjunction a chain
                nxt = b.var(v + "'")
                value = f.root(changed[v]) if v in changed else b.var(v)
                rel = rel & b.iff(nxt, value)
            grown = current | rel
            if in_current and (in_current == CLUSTER_MOVES or
                               b.node_count(grown) > CLUSTER_NODES):
                self.clusters.append(current)
                grown, in_current = rel, 0
            current = grown
            in_current += 1
        self.clusters.append(current)
        self.step = self.restrict(self.vertices)
        turn = b.var(h["turn_variable"])
        robot_turn = turn if h["objective"] == "human" else -turn
        self.robot = self.vertices & robot_turn
        self.human = self.vertices & -robot_turn
        self.steps = 0  # relational products, for the report's statistics

    def _code(self, k: int) -> BDD:
        b = self.b
        return b.minterm({a: bool((k >> j) & 1) for j, a in enumerate(self.f.action_bits)})

    def edge_set(self, per_move: list[int]) -> BDD:
        """A stored edge set (one node per move) as one BDD over (action, state), on edges."""
        b, f = self.b, self.f
        out = b.false
        for k, node in enumerate(per_move):
            u = f.root(node)
            if u != b.false:
                out = out | (self.code[k] & u)
        return out & self.enabled

    # --- steps --------------------------------------------------------------
    def primed(self, y: BDD) -> BDD:
        """``Y(x')``: the renaming by one relational product with the identity relation."""
        return self.b.and_exist(y, self.ident, self.x_cube)

    def unprimed(self, y: BDD) -> BDD:
        """``Y(x)`` from ``Y(x')``."""
        return self.b.and_exist(y, self.ident, self.x_next_cube)

    def pre_edges(self, y: BDD) -> BDD:
        """The edges (over action and state) whose successor is in ``y``."""
        self.steps += 1
        yp = self.primed(y)
        return self.b.disj(self.b.and_exist(t, yp, self.x_next_cube) for t in self.clusters)

    def restrict(self, edges: BDD) -> list[BDD]:
        """The step relation of ``edges`` (a BDD over action and state, or a vertex set for
        all the edges from it): ``∃a. T ∧ edges`` over (x, x'), in parts of at most about
        :data:`STEP_NODES` nodes."""
        b = self.b
        parts: list[BDD] = []
        current = b.false
        for t in self.clusters:
            part = b.and_exist(t, edges, self.a_cube)
            if part == b.false:
                continue
            grown = current | part
            if current != b.false and b.node_count(grown) > STEP_NODES:
                parts.append(current)
                grown = part
            current = grown
        if current != b.false or not parts:
            parts.append(current)
        return parts

    def pre(self, y: BDD, rel: list[BDD] | None = None) -> BDD:
        """The vertices with an edge (of the step relation ``rel``, default all) into ``y``."""
        self.steps += 1
        yp = self.primed(y)
        b = self.b
        return b.disj(b.and_exist(t, yp, self.x_next_cube)
                      for t in (self.step if rel is None else rel)) & self.vertices

    def post(self, y: BDD, rel: list[BDD] | None = None) -> BDD:
        """The successors of ``y`` by the edges of the step relation ``rel`` (default all)."""
        self.steps += 1
        b = self.b
        image = b.disj(b.and_exist(t, y, self.x_cube)
                       for t in (self.step if rel is None else rel))
        return self.unprimed(image)

    def ex(self, target: BDD, inside: BDD, rel: list[BDD] | None = None) -> BDD:
        """The vertices of ``inside`` with an edge into ``target ∧ inside``."""
        return inside & self.pre(target & inside, rel)

    def reach_back(self, start: BDD, inside: BDD, rel: list[BDD] | None = None) -> BDD:
        """``μY. start ∨ EX_inside(Y)``, one pre-image a step: of the newest layer, or of the
        whole set when its BDD is the smaller (a pre-image costs about the size of its
        argument's BDD, and a layer of few vertices can have the larger one; the new vertices
        are the same, as every vertex with a successor in an older layer has joined)."""
        b = self.b
        region = frontier = start & inside
        while frontier != b.false:
            smaller = region if b.node_count(region) < b.node_count(frontier) else frontier
            frontier = self.ex(smaller, inside, rel) & -region
            region = region | frontier
        return region

    def reach_forward(self, start: BDD, inside: BDD, rel: list[BDD] | None = None) -> BDD:
        """The vertices of ``inside`` reachable from ``start`` inside it."""
        region = frontier = start & inside
        while frontier != self.b.false:
            frontier = self.post(frontier, rel) & inside & -region
            region = region | frontier
        return region

    def sources(self, edges: BDD) -> BDD:
        """The vertices with an edge in ``edges``."""
        return self.b.exist(edges, self.a_cube)

    def count(self, u: BDD) -> int:
        """The number of vertices of ``u``."""
        return self.b.count(u, self.x_cube)

    def count_edges(self, e: BDD) -> int:
        """The number of edges of ``e``."""
        return self.b.count(e, self.ax_cube)

    def describe(self, u: BDD) -> str:
        """One vertex of ``u``, by its true variables."""
        x = self.b.pick(u, self.f.variables)
        if x is None:
            return "none"
        return "{" + " ".join(v for v in self.f.variables if x[v]) + "}"


def _region(g: _Game, priorities: list[tuple[int, BDD]]) -> tuple[BDD, dict[int, BDD]]:
    """The vertices with a winning play, and per even d the Büchi set: the vertices of
    {priority ≤ d} with a path inside it that visits a d-vertex infinitely often."""
    b = g.b
    good = b.false
    buchi: dict[int, BDD] = {}
    for d, p_d in priorities:
        if d % 2:
            continue
        s = b.disj(u for e, u in priorities if e <= d)
        z = s
        while True:
            y = g.reach_back(s & p_d & g.ex(z, s), s)
            if y == z:
                break
            z = y
        buchi[d] = z
        good = good | z
    return g.reach_back(good, g.vertices), buchi


def fair_states(g: _Game, inside: BDD, rel: list[BDD], vertex_sets: list[BDD],
                edge_sets: list[list[BDD]]) -> BDD:
    """The generalised Büchi fixpoint (Emerson and Lei 1987): the largest ``Z ⊆ inside``
    whose every vertex reaches, inside ``Z`` by edges of ``rel``, a vertex of each
    ``vertex_sets[i]`` with a successor in ``Z`` and an edge of each ``edge_sets[j]`` into
    ``Z`` (edge sets and ``rel`` as step relations, :meth:`_Game.restrict`).

    Nonempty iff some cycle of ``rel`` inside ``inside`` visits every vertex set and takes
    an edge of every edge set: a bottom SCC of the final ``Z`` is such a cycle (every
    vertex of ``Z`` has a successor in ``Z``, and what a bottom SCC reaches lies in it),
    and a strongly connected set with these properties is never removed.
    """
    b = g.b
    z = inside
    while z != b.false:
        # Each set cuts ``z`` down as soon as it is checked (rather than all against the same
        # ``z``): a vertex of the fixpoint reaches every set inside it, so it is never cut, and
        # a round that cuts nothing proves ``z`` is the fixpoint.
        start = z
        alive = z & g.pre(z, rel) if vertex_sets else z
        for target in vertex_sets:
            z = g.reach_back(alive & target, z, rel)
            alive = alive & z
        for edges in edge_sets:
            z = g.reach_back(z & g.pre(z, edges), z, rel)
        if z == start:
            return z
    return z


@dataclass(frozen=True, eq=False)
class _Group:
    """A live group for check (ii): condition ``c``, sources ``s`` of its edges, and the step
    relation ``h`` of its edges that a compliant cycle may take."""

    c: BDD
    s: BDD
    h: list[BDD]


class _Refinement:
    """Check (ii): a cycle inside ``inside`` of the edges ``rel`` (allowed by both templates,
    co-live edges excluded) through a vertex of ``top``, that satisfies every live group —
    SCC refinement on symbolic sets (docs/verifier.md, "Symbolic files").

    For a set X with no edge of group (C, H) inside, every sub-cycle meeting C and a source
    of H violates the group, so a fair cycle in X avoids C or avoids the sources.  *Forced*
    removals (inherited by every subset of X, so they cascade without recomputing SCCs): drop
    the sources if they lie in C, if the search committed to meeting C, or if every
    ``top``-vertex of X lies in C (the cycle must contain one); drop C if it lies in the
    sources.  Otherwise the search branches on C: the cycle avoids C, or it meets C (commit).
    SCCs are found one bottom SCC at a time (forward set from a vertex, then backward set
    inside it; a vertex outside the backward set starts a smaller forward set), so vertices
    on no cycle are dropped in bulk by the trimming, never one SCC pass each.
    """

    def __init__(self, g: _Game, rel: list[BDD], top: BDD, groups: list[_Group]) -> None:
        self.g, self.b, self.rel, self.top, self.groups = g, g.b, rel, top, groups
        self.branches = 0
        self.sccs = 0

    def trim(self, x: BDD) -> BDD:
        """The largest subset of ``x`` whose every vertex has a successor in it (a vertex
        without one lies on no cycle of ``x``)."""
        g = self.g
        while True:
            y = x & g.pre(x, self.rel)
            if y == x:
                return x
            x = y

    def violated(self, x: BDD) -> list[int]:
        """The groups whose condition and sources meet ``x`` and with no edge inside ``x``."""
        b = self.b
        xp = self.g.primed(x)
        return [i for i, grp in enumerate(self.groups)
                if x & grp.c != b.false and x & grp.s != b.false
                and not any(b.intersects(part & x, xp) for part in grp.h)]

    def cascade(self, x: BDD, committed: tuple[BDD, ...]) -> BDD:
        """``x`` after every forced removal (see the class docstring), then trimmed; again
        until neither changes it.  The removals come first: they are set operations and one
        edge pre-image, while a trim is a fixpoint of pre-images over the whole set."""
        b = self.b
        while True:
            while True:
                if x & self.top == b.false or any(x & c == b.false for c in committed):
                    return b.false
                removed = b.false
                for i in self.violated(x):
                    grp = self.groups[i]
                    if grp.c in committed or x & grp.s & -grp.c == b.false or \
                            x & self.top & -grp.c == b.false:
                        removed = removed | grp.s
                    elif x & grp.c & -grp.s == b.false:
                        removed = removed | grp.c
                if x & removed == b.false:
                    break
                x = x & -removed
            trimmed = self.trim(x)
            if trimmed == x:
                return x
            x = trimmed

    def bottom_sccs(self, x: BDD) -> Iterator[BDD]:
        """The non-trivial SCCs of ``x`` (by the edges ``rel``), one bottom SCC at a time."""
        g, b = self.g, self.b
        rest = x
        while True:
            while True:  # keep the vertices with a successor: bottom SCCs are then cycles
                kept = rest & g.pre(rest, self.rel)
                if kept == rest:
                    break
                rest = kept
            if rest == b.false:
                return
            v = self._one(rest)
            while True:
                forward = g.reach_forward(v, rest, self.rel)
                outside = forward & -g.reach_back(v, forward, self.rel)
                if outside == b.false:
                    break
                v = self._one(outside)
            self.sccs += 1
            yield forward
            rest = rest & -forward

    def _one(self, u: BDD) -> BDD:
        x = self.b.pick(u, self.g.f.variables)
        assert x is not None
        return self.b.minterm(x)

    def search(self, inside: BDD) -> BDD | None:
        """A strongly connected set of ``inside`` whose cycle through all of it is a
        counterexample, or ``None``."""
        b = self.b
        stack: list[tuple[BDD, tuple[BDD, ...]]] = [(inside, ())]
        while stack:
            x, committed = stack.pop()
            x = self.cascade(x, committed)
            if x == b.false:
                continue
            for k in self.bottom_sccs(x):
                if k & self.top == b.false or any(k & c == b.false for c in committed):
                    continue
                bad = self.violated(k)
                if not bad:
                    return k
                if k != x:
                    stack.append((k, committed))
                    continue
                # x is strongly connected and no removal is forced: branch on a condition
                self.branches += 1
                grp = self.groups[bad[0]]
                stack.append((k & -grp.c, committed))
                stack.append((k & -grp.s, (*committed, grp.c)))
        return None


def _get(doc: dict[str, Any], key: str) -> Any:
    """``doc[key]`` for a key such as ``live_groups[2].sources``; ``None`` where absent."""
    if key.startswith("live_groups["):
        index, rest = key[len("live_groups["):].split("].", 1)
        return doc["live_groups"][int(index)].get(rest)
    return doc.get(key)


def symbolic_checks(f: SymbolicFile, stats: dict[str, Any] | None = None) -> list[SymbolicCheck]:
    """The checks of Prop. 2 on a symbolic file, by symbolic fixpoints of its own (no solver
    code).  ``stats`` receives counts of the work done.
    """
    b = f.bdd
    g = _Game(f)
    roots = f.header["roots"]
    w = f.root(roots["cooperative"])
    zero_sum = f.root(roots["zero_sum"])
    priorities = [(int(d), f.root(n)) for d, n in roots["priorities"]]
    tpl = {p: roots[p] for p in ("robot", "human")}
    # the objective's owner is player 0 of the game: its template is the file's "robot"
    own = {"robot": g.robot, "human": g.human}
    unsafe = {p: g.edge_set(tpl[p]["unsafe"]) for p in tpl}
    co_live = {p: g.edge_set(tpl[p]["co_live"]) for p in tpl}
    groups = {p: [(f.root(grp["condition"]), g.edge_set(grp["edges"]))
                  for grp in tpl[p]["live_groups"]] for p in tpl}
    # the runtime's filters must be exactly the sources of their sets
    group_sources: dict[str, list[BDD]] = {}
    for p in tpl:
        named = [("unsafe_sources", unsafe[p]), ("co_live_sources", co_live[p])]
        named += [(f"live_groups[{i}].sources", h) for i, (_, h) in enumerate(groups[p])]
        group_sources[p] = []
        for key, edges in named:
            node = _get(tpl[p], key)
            sources = g.sources(edges)
            if key.startswith("live_groups["):
                group_sources[p].append(sources)
            if node is not None and f.root(node) & g.vertices != sources:
                raise TemplateFileError(f"{f.path}:1: roots.{p}.{key}: not the sources of "
                                        "the edge set it stands for")
    checks = []

    def check(name: str, bad: int, message: str) -> None:
        checks.append(SymbolicCheck(name, bad == 0, "" if bad == 0 else message))

    stray = {}
    for p in tpl:
        entries = unsafe[p] | co_live[p] | b.disj(h for _, h in groups[p])
        stray[p] = g.count_edges(entries & -own[p])
    check("ownership", sum(stray.values()), f"edges of the other player's vertices: {stray}")
    region, buchi = _region(g, priorities)
    diff = region ^ w
    check("region", 0 if diff == b.false else 1,
          f"{g.count(diff)} vertices differ from the recomputed region, e.g. "
          f"{g.describe(diff)}")
    into_w = g.pre_edges(w)
    leaving = g.enabled & w & -into_w
    leaks = sum(g.count_edges(leaving & own[p] & -unsafe[p]) for p in tpl)
    check("closure", leaks, f"{leaks} edges leave the region without being unsafe")
    inside_w = g.enabled & w & into_w  # the edges with both ends in W
    checks.append(_winning_complies(g, w, inside_w, buchi, unsafe["human"], co_live["human"],
                                    groups["human"], group_sources["human"]))
    # Every set check (ii) looks at lies inside W, so an edge with both ends in such a set is
    # inside W: the relations need only leave out the edges unsafe or co-live in a template.
    excluded = unsafe["robot"] | unsafe["human"] | co_live["robot"] | co_live["human"]

    def allowed(edges: BDD) -> list[BDD]:
        return g.restrict(edges if excluded == b.false else edges & -excluded)

    rel = g.step if excluded == b.false else allowed(g.enabled)
    compliant_groups = [_Group(c, s, allowed(h))
                        for p in tpl for (c, h), s in zip(groups[p], group_sources[p],
                                                          strict=True)]
    checks.append(_compliant_wins(g, w, rel, priorities, compliant_groups, stats))
    for name, player, with_co_live in (("robot-moves", "robot", True),
                                       ("human-moves", "human", False)):
        ok_edges = g.enabled & -unsafe[player]
        if with_co_live:
            ok_edges = ok_edges & -co_live[player]
        stuck = w & own[player] & -g.sources(ok_edges)
        check(name, 0 if stuck == b.false else 1,
              f"{g.count(stuck)} vertices of the region without such a move, e.g. "
              f"{g.describe(stuck)}")
    outside = zero_sum & -w
    check("status", 0 if outside == b.false else 1,
          f"{g.count(outside)} zero-sum vertices outside the region")
    if stats is not None:
        stats["relational_products"] = g.steps
        stats["clusters"] = len(g.clusters)
        stats["transition_nodes"] = sum(b.node_count(t) for t in g.clusters)
        stats["step_nodes"] = sum(b.node_count(t) for t in g.step)
    return checks


def _winning_complies(g: _Game, w: BDD, inside_w: BDD, buchi: dict[int, BDD],
                      unsafe: BDD, co_live: BDD, groups: list[tuple[BDD, BDD]],
                      group_sources: list[BDD]) -> SymbolicCheck:
    """(i): no winning play inside W violates Π_h (docs/verifier.md, "Symbolic files").

    A violation is an unsafe edge of Π_h inside W (from its target some play wins), or, for
    an even d, a cycle inside W ∩ {priority ≤ d} through a d-vertex that takes a co-live edge
    of Π_h, or that meets the condition and a source of a live group of Π_h without taking
    one of its edges: each a generalised Büchi emptiness check (:func:`fair_states`), inside
    the Büchi set of d (``buchi``; every such cycle lies in it).  ``group_sources`` gives the
    sources of each group's edges.
    """
    b = g.b
    name = "winning-complies"
    bad = unsafe & inside_w
    if bad != b.false:
        return SymbolicCheck(name, False, f"{g.count_edges(bad)} unsafe edges of the human "
                             f"template lie inside the region, e.g. from {g.describe(bad)}")
    roots = g.f.header["roots"]
    top = {int(d): g.f.root(n) for d, n in roots["priorities"]}
    even = [(d, top[d]) for d in sorted(buchi)]

    def below(d: int) -> BDD:
        return w & buchi[d]

    # The fixpoints below stay inside W (``below(d)``), so an edge with both ends in their sets
    # is inside W: the relations need not be cut down to W first.
    rel = g.step
    if co_live & inside_w != b.false:
        colive_rel = g.restrict(co_live)
        for d, p_d in even:
            fair = fair_states(g, below(d), rel, [p_d], [colive_rel])
            if fair != b.false:
                return SymbolicCheck(name, False, f"a winning cycle (largest priority {d}) "
                                     f"takes a co-live edge of the human template, through "
                                     f"{g.describe(fair)}")
    for i, ((cond, edges), src) in enumerate(zip(groups, group_sources, strict=True)):
        if cond & w == b.false or src & w == b.false:
            continue
        avoid = g.restrict(g.enabled & -edges)
        for d, p_d in even:
            fair = fair_states(g, below(d), avoid, [p_d, cond, src], [])
            if fair != b.false:
                return SymbolicCheck(name, False, f"a winning cycle (largest priority {d}) "
                                     f"violates live group {i} of the human template, "
                                     f"through {g.describe(fair)}")
    return SymbolicCheck(name, True)


def _compliant_wins(g: _Game, w: BDD, rel: list[BDD], priorities: list[tuple[int, BDD]],
                    groups: list[_Group], stats: dict[str, Any] | None) -> SymbolicCheck:
    """(ii): no play inside W that complies with both templates loses: for every odd q, no
    cycle inside W ∩ {priority ≤ q} through a q-vertex, of edges unsafe and co-live in
    neither template, satisfies every live group (:class:`_Refinement`)."""
    b = g.b
    branches = sccs = 0
    try:
        for q, p_q in priorities:
            if q % 2 == 0:
                continue
            inside = w & b.disj(u for e, u in priorities if e <= q)
            if inside & p_q == b.false:
                continue
            search = _Refinement(g, rel, inside & p_q, groups)
            found = search.search(inside)
            branches += search.branches
            sccs += search.sccs
            if found is not None:
                return SymbolicCheck(
                    "compliant-wins", False,
                    f"a play complies with both templates but its largest recurring priority "
                    f"is {q} (odd): it cycles through all {g.count(found)} vertices of a "
                    f"strongly connected set, e.g. {g.describe(found & p_q)}")
        return SymbolicCheck("compliant-wins", True)
    finally:
        if stats is not None:
            stats["refinement_branches"] = branches
            stats["refinement_sccs"] = sccs


def enumerate_game(f: SymbolicFile) -> Any:
    """The file's game as the explicit verifier's input (BFS from the initial vertex)."""
    from hrli.solver.verify_load import LiveGroupSpec, TemplateSpec, VerifierInput

    h = f.header
    roots = h["roots"]
    moves = roots["moves"]
    pos = {v: i for i, v in enumerate(f.variables)}
    init = set(h["initial"])
    start = tuple(v in init for v in f.variables)
    index = {start: 0}
    order = [start]
    queue = deque([start])
    src: list[int] = []
    tgt: list[int] = []
    mv: list[int] = []
    while queue:
        x = queue.popleft()
        v = index[x]
        for k, m in enumerate(moves):
            if not f.holds(m["guard"], x):
                continue
            y = list(x)
            for var, node in m["update"].items():
                y[pos[var]] = f.holds(node, x)
            t = tuple(y)
            if t not in index:
                index[t] = len(order)
                order.append(t)
                queue.append(t)
            src.append(v)
            tgt.append(index[t])
            mv.append(k)
    turn = pos[h["turn_variable"]]
    human_moves = h["objective"] != "human"
    owner = np.array([int(x[turn] == human_moves) for x in order], dtype=np.int8)
    prio = np.full(len(order), -1, dtype=np.int64)
    for d, node in roots["priorities"]:
        for i, x in enumerate(order):
            if prio[i] < 0 and f.holds(node, x):
                prio[i] = d
    conditions: list[np.ndarray] = []

    def spec(t: dict[str, Any]) -> TemplateSpec:
        def edge_ids(nodes: list[int]) -> np.ndarray:
            return np.array(
                [e for e in range(len(src)) if f.holds(nodes[mv[e]], order[src[e]])],
                dtype=np.int64,
            )

        groups = []
        for grp in t["live_groups"]:
            conditions.append(np.array([i for i, x in enumerate(order)
                                        if f.holds(grp["condition"], x)], dtype=np.int64))
            groups.append(LiveGroupSpec(len(conditions) - 1, edge_ids(grp["edges"])))
        return TemplateSpec(edge_ids(t["unsafe"]), edge_ids(t["co_live"]), tuple(groups))

    robot, human = spec(roots["robot"]), spec(roots["human"])

    def members(node: int) -> np.ndarray:
        return np.array([i for i, x in enumerate(order) if f.holds(node, x)], dtype=np.int64)

    return VerifierInput(
        path=f.path,
        ids=np.arange(len(order), dtype=np.int64),
        owner=owner,
        priority=prio,
        source=np.array(src, dtype=np.int64),
        target=np.array(tgt, dtype=np.int64),
        initial=0,
        cooperative=members(roots["cooperative"]),
        robot=robot,
        human=human,
        conditions=tuple(conditions),
        zero_sum=members(roots["zero_sum"]),
        objective=h["objective"],
        action=tuple(h["actions"][k] for k in mv),
    )


def verify_symbolic(path: str, max_vertices: int = DEFAULT_MAX_VERTICES) -> SymbolicReport:
    """Verify the symbolic file at ``path``: every check by symbolic fixpoints, and the explicit
    verifier on the enumerated game when it has at most ``max_vertices`` vertices.
    """
    f = read(path)
    n = f.bdd.count(f.root(f.header["roots"]["vertices"]), f.bdd.cube(f.variables))
    stats: dict[str, Any] = {}
    report = SymbolicReport(path, n, symbolic_checks(f, stats), stats=stats)
    if n <= max_vertices:
        from hrli.solver.verifier import verify

        report.explicit = verify(enumerate_game(f))
    return report


def main_verify_symbolic(path: str, out: TextIO | None = None,
                         err: TextIO | None = None) -> int:
    """``hrli verify`` on a symbolic file: print the report; exit 0 if it is ok, 1 if a check fails,
    2 on a bad file.
    """
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    try:
        report = verify_symbolic(path)
    except HrliError as exc:
        print(str(exc), file=err)
        return 2
    print(report.render(), file=out)
    return 0 if report.ok else 1
