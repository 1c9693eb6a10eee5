"""Parity games with BDDs: the symbolic game type and its solver.

The same definitions as the explicit solver, on sets given as BDDs:

* a **vertex** is an assignment to the game's current-state variables
  (``SymbolicGame.variables``); ``vertices`` is the BDD of the vertices,
  ``robot`` of those owned by player 0 (ROBOT, max-even parity, Section III-A
  of the paper; the conventions of :mod:`hrli.solver.game`);
* an **edge** is a pair (vertex, action): each :class:`SymbolicMove` is one
  action, enabled where its ``guard`` holds, with a deterministic successor
  (the changed variables' next values are functions of the current ones).
  An edge set is a BDD over (state, action); it is stored as its cofactors
  by action, one BDD over the state variables per move (:data:`EdgeSet`), so
  the per-action transition relations stay partitioned;
* the transition relation of a move is ``guard ∧ ⋀_{i∈changed} x'_i ⇔ f_i(x)``
  over the current variables and the next copies of the changed ones only
  (a partitioned relation: unchanged variables need no frame constraint).

The fixpoints are those of :mod:`hrli.solver.attractor`,
:mod:`hrli.solver.cooperative`, :mod:`hrli.solver.zielonka` and
:mod:`hrli.solver.templates`, and cite the same definitions:

* attractor ``Attr_p(T)`` in a subgame ``M`` (Zielonka 1998, Def. 2.2;
  McNaughton 1993), the cooperative attractor and the force closure;
* the cooperative Büchi region (Emerson–Lei nested fixpoint
  ``νZ. μY. M ∧ ((T ∧ EX Z) ∨ EX Y)``, which equals the explicit SCC
  computation: a path visiting ``T`` infinitely often);
* Zielonka's algorithm (TCS 200, 1998) for the zero-sum region;
* the template pair of Prop. 2 by CoSMo's single-objective construction
  (Anand, Nayak, Schmuck, CAV 2023 and TACAS 2023): unsafe, co-live and
  conditional live-group edges, with the same layer order as the explicit
  :func:`hrli.solver.templates.template_constraints`, so the edge sets are
  equal as sets of (vertex, action) pairs.

Universal vertices follow the explicit closures exactly: a vertex joins when
all its successors *inside the subgame* are in the set and it has at least
one (successors outside the subgame are ignored, dead ends never join).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

from hrli.solver.bdd import BDD, BddManager
from hrli.solver.game import HUMAN, ROBOT

EdgeSet = tuple[BDD, ...]  # one BDD over the state variables per move


@dataclass(frozen=True, eq=False)
class SymbolicMove:
    """One action of the game: ``guard`` (where it is enabled) and its effect.

    ``update`` maps each changed variable to its next value as a BDD over
    the current variables; every other variable keeps its value.
    """

    action: str
    guard: BDD
    update: tuple[tuple[str, BDD], ...]


@dataclass
class _Preimage:
    """How one move's predecessor sets are computed (see :meth:`SymbolicGame.into`).

    ``constants`` is the cube of the changed variables whose next value is a
    constant wherever the move is enabled (a cofactor suffices for them);
    the other changed variables go through the relation ``rel`` over the
    current variables and their next copies ``pairs``.
    """

    guard: BDD
    constants: BDD
    constant_vars: BDD
    rel: BDD | None
    next_cube: BDD
    pairs: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class _Relation:
    """The transition relation for :meth:`SymbolicGame.pre`: the moves'
    relations with frame conditions (``x' ⇔ x`` for the unchanged variables),
    over the current variables and all next copies, joined into clusters of
    consecutive moves of at most about :data:`CLUSTER_NODES` nodes, each
    restricted to sources in the game's vertices (measured 3× faster
    pre-images on the gridworld than the unrestricted relation, whose
    results range over unreachable assignments too)."""

    identity: BDD  # ⋀ x ⇔ x' over the game's variables
    current: BDD  # cube of the current-state variables
    next: BDD  # cube of their next copies
    clusters: tuple[BDD, ...]


#: A cluster of the transition relation is closed once it has this many nodes.
CLUSTER_NODES = 50_000


@dataclass(frozen=True, eq=False)
class SymbolicGame:
    """A max-even parity game over BDDs (see the module docstring).

    ``next_of`` names the next-state copy of every variable (the manager's
    order interleaves them: ``x, x', y, y', …``).  ``priority`` lists
    ``(d, vertices of priority d)`` for the priorities that occur, ascending,
    with disjoint sets covering ``vertices``.  ``initial`` is the initial
    vertex as a full assignment.  ``shared`` is an update every move makes
    besides its own (the automaton-state bits of a product), kept apart so
    that its relation is applied once per step rather than once per move.
    """

    bdd: BddManager
    variables: tuple[str, ...]
    next_of: dict[str, str]
    vertices: BDD
    robot: BDD
    priority: tuple[tuple[int, BDD], ...]
    moves: tuple[SymbolicMove, ...]
    initial: dict[str, bool]
    shared: tuple[tuple[str, BDD], ...] = ()
    _pre: list[_Preimage] = field(default_factory=list, repr=False)
    _post: list[tuple[BDD, BDD, tuple[tuple[str, str], ...]]] = field(
        default_factory=list, repr=False
    )

    def __post_init__(self) -> None:
        b = self.bdd
        # A shared variable with a constant next value (a one-state automaton's
        # bits) is a cofactor in every move; only the others need a relation.
        fixed = [(v, f) for v, f in self.shared if f in (b.true, b.false)]
        moving = [(v, f) for v, f in self.shared if f not in (b.true, b.false)]
        shared_rel = b.conj(b.iff(b.var(self.next_of[v]), f) for v, f in moving)
        object.__setattr__(self, "_shared_rel", shared_rel)
        object.__setattr__(self, "_shared_cube", b.cube(self.next_of[v] for v, _ in moving))
        object.__setattr__(self, "_shared_pairs", tuple((v, self.next_of[v]) for v, _ in moving))
        for mv in self.moves:
            constants = constant_vars = b.true
            general: list[tuple[str, BDD]] = []
            for v, f in (*mv.update, *fixed):
                on = mv.guard & f
                if on == mv.guard:
                    constants = constants & b.var(v)
                    constant_vars = constant_vars & b.var(v)
                elif on == b.false:
                    constants = constants & -b.var(v)
                    constant_vars = constant_vars & b.var(v)
                else:
                    general.append((v, f))
            rel = None
            if general:
                rel = mv.guard & b.conj(b.iff(b.var(self.next_of[v]), f) for v, f in general)
            self._pre.append(
                _Preimage(
                    mv.guard,
                    constants,
                    constant_vars,
                    rel,
                    b.cube(self.next_of[v] for v, _ in general),
                    tuple((v, self.next_of[v]) for v, _ in general),
                )
            )
            update = (*mv.update, *self.shared)
            full = mv.guard & b.conj(b.iff(b.var(self.next_of[v]), f) for v, f in update)
            self._post.append(
                (full, b.cube(v for v, _ in update),
                 tuple((self.next_of[v], v) for v, _ in update))
            )

    @property
    def actions(self) -> tuple[str, ...]:
        """The action name of every move, in move order."""
        return tuple(mv.action for mv in self.moves)

    @property
    def state_cube(self) -> BDD:
        """The cube of all current-state variables."""
        return self.bdd.cube(self.variables)

    def count(self, u: BDD) -> int:
        """The number of vertices in the set ``u``."""
        return self.bdd.count(u, self.state_cube)

    def count_edges(self, edges: EdgeSet) -> int:
        """Number of edges in ``edges`` (one BDD per move)."""
        cube = self.state_cube
        return sum(self.bdd.count(e, cube) for e in edges)

    def owned_by(self, player: int) -> BDD:
        """The vertices owned by ``player``."""
        return self.robot if player == ROBOT else self.vertices & -self.robot

    # --- one step ----------------------------------------------------------
    def edges(self) -> EdgeSet:
        """All edges: the vertices where each move is enabled."""
        return tuple(self.vertices & mv.guard for mv in self.moves)

    def _successor_in(self, shifted: BDD, pre: _Preimage) -> BDD:
        """Where the move of ``pre`` leads into the target (``shifted``: the
        target with the shared bits on their next copies; see :meth:`edges_into`)."""
        b = self.bdd
        y = b.cofactor(shifted, pre.constants, pre.constant_vars)
        if pre.rel is not None:
            y = b.and_exist(pre.rel, b.rename(y, pre.pairs), pre.next_cube)
        if self._shared_pairs:  # type: ignore[attr-defined]
            y = b.and_exist(y, self._shared_rel, self._shared_cube)  # type: ignore[attr-defined]
        return y

    def post(self, source: BDD) -> BDD:
        """The successors of ``source``: ``∃x_M. source ∧ T``, renamed back."""
        b = self.bdd
        out = b.false
        for rel, cur_cube, back in self._post:
            out = out | b.rename(b.and_exist(source, rel, cur_cube), back)
        return out

    def sources(self, edges: EdgeSet) -> BDD:
        """The vertices with an edge in ``edges``."""
        return self.vertices & self.bdd.disj(edges)

    def edges_into(self, target: BDD, sources: BDD) -> EdgeSet:
        """The edges from ``sources`` whose successor is in ``target``, by move,
        skipping the moves not enabled anywhere in ``sources`` (a layer of the
        template construction is small next to the moves' guards).

        For a move enabled on ``guard`` whose changed variables take constant
        values ``c`` there, the successor test is the cofactor ``target|c``;
        other changed variables ``G`` go through ``∃x'_G. T_G ∧ target[x_G :=
        x'_G]``; the shared update (automaton bits) through its relation, with
        ``target`` shifted to the next copies of those bits once per call.
        """
        b = self.bdd
        shared_pairs = self._shared_pairs  # type: ignore[attr-defined]
        shifted = b.rename(target, shared_pairs) if shared_pairs else target
        out = []
        for pre in self._pre:
            if b.intersects(sources, pre.guard):
                # sources first: measured 15 % faster at 7×7 than the guard
                # first (the guards have the counting structure)
                out.append((sources & self._successor_in(shifted, pre)) & pre.guard)
            else:
                out.append(b.false)
        return tuple(out)

    # --- the vertex-level step ------------------------------------------------
    @cached_property
    def _relation(self) -> _Relation:
        """The moves' transition relations, joined into clusters (built on first use)."""
        b = self.bdd
        pairs = [(v, self.next_of[v]) for v in self.variables]
        identity = b.identity(pairs)
        clusters: list[BDD] = []
        cluster = b.false
        for mv in self.moves:
            update = (*mv.update, *self.shared)
            frame = b.exist(identity, b.cube(self.next_of[v] for v, _ in update))
            rel = mv.guard & b.conj(
                [b.iff(b.var(self.next_of[v]), f) for v, f in update] + [frame]
            )
            cluster = cluster | rel
            if b.node_count(cluster) > CLUSTER_NODES:
                clusters.append(cluster & self.vertices)
                cluster = b.false
        if cluster != b.false or not clusters:
            clusters.append(cluster & self.vertices)
        return _Relation(
            identity,
            b.cube(self.variables),
            b.cube(self.next_of[v] for v in self.variables),
            tuple(clusters),
        )

    def pre(self, target: BDD) -> BDD:
        """The vertices with a successor in ``target``, as the relational
        product ``∃x'. T(x, x') ∧ target(x')`` of each cluster.

        ``target`` is moved onto the next-state copies once, by a relational
        product with the identity relation (:meth:`BddManager.shift`).
        """
        b = self.bdd
        rel = self._relation
        shifted = b.shift(target, rel.identity, rel.current)
        return b.disj(b.and_exist(c, shifted, rel.next) for c in rel.clusters)

    # --- closures ----------------------------------------------------------
    def ex(self, target: BDD, mask: BDD) -> BDD:
        """Vertices of ``mask`` with a successor in ``target ∧ mask``."""
        return mask & self.pre(target & mask)

    def close(self, region: BDD, mask: BDD, alive: BDD) -> BDD:
        """The least superset of ``region`` (⊆ ``mask``) closed under: a vertex
        of ``mask`` joins if all its successors inside ``mask`` are in the set
        and it has one.  ``alive`` is ``mask ∧ pre(mask)``, the vertices with
        a successor inside ``mask``.

        One pre-image a step, of the vertices still outside: the new ones
        are ``alive ∧ ¬region ∧ ¬pre(mask ∧ ¬region)`` (a vertex with a
        successor and none outside the set has one in it).
        """
        b = self.bdd
        while True:
            outside = mask & -region
            joined = alive & outside & -self.pre(outside)
            if joined == b.false:
                return region
            region = region | joined

    def _grow_pre(self, pre_old: BDD, layer: BDD, region: BDD) -> BDD:
        """``pre(region)`` given ``pre_old = pre(region \\ layer)``: from the
        layer's pre-image, or afresh when the region's BDD is the smaller
        (a layer of few vertices can have a larger BDD than the whole region;
        a pre-image costs about the size of its argument's BDD)."""
        b = self.bdd
        if b.node_count(region) < b.node_count(layer):
            return self.pre(region)
        return pre_old | self.pre(layer)

    def force_closure(self, target: BDD, mask: BDD) -> BDD:
        """Vertices of ``mask`` from which every path inside ``mask`` reaches ``target``."""
        return self.close(target & mask, mask, mask & self.pre(mask))

    def _reach(self, start: BDD, mask: BDD) -> BDD:
        """``μY. start ∨ EX_mask(Y)``, expanding only the newest layer each step
        (``EX`` distributes over union)."""
        b = self.bdd
        region = frontier = start
        while frontier != b.false:
            # Any set between the frontier and the region has the same new
            # layer; take the smaller BDD (measured 2× fewer CPU seconds on
            # the 7×7 gridworld's cooperative Büchi region).
            step = region if b.node_count(region) < b.node_count(frontier) else frontier
            frontier = self.ex(step, mask) & -region
            region = region | frontier
        return region

    def attractor(self, target: BDD, player: int, mask: BDD) -> BDD:
        """``Attr_player(target)`` inside ``mask`` (Zielonka 1998, Def. 2.2).

        The candidates of a step are the vertices outside with a successor
        in the region; ``pre(region)`` is kept up to date by the pre-image
        of each new layer (:meth:`_grow_pre`).  A candidate of the opponent
        joins unless it is in ``pre(mask ∧ ¬region)``, which is computed
        only in steps that have such candidates.
        """
        b = self.bdd
        mine = self.owned_by(player)
        region = target & mask
        pre_region = self.pre(region)
        while True:
            candidates = mask & -region & pre_region
            if candidates == b.false:
                return region
            universal = candidates & -mine
            joined = candidates
            if universal != b.false:
                joined = candidates & -(universal & self.pre(mask & -region))
            if joined == b.false:
                return region
            region = region | joined
            pre_region = self._grow_pre(pre_region, joined, region)

    def cooperative_safety(self, safe: BDD, mask: BDD) -> BDD:
        """Vertices of ``mask`` from which some infinite path stays in ``safe``."""
        return mask & -self.force_closure(mask & -safe, mask)

    def cooperative_buchi(self, mask: BDD, target: BDD) -> BDD:
        """Vertices of ``mask`` with a path inside ``mask`` visiting ``target``
        infinitely often (the set the explicit SCC computation gives)."""
        b = self.bdd
        good = target & mask
        if good == b.false:
            return b.false
        z = mask
        while True:
            y = self._reach(good & self.ex(z, mask), mask)
            if y == z:
                return z
            z = y


# --- Zielonka ----------------------------------------------------------------
def zielonka(game: SymbolicGame) -> tuple[BDD, BDD]:
    """The winning regions (robot, human) by Zielonka's recursive algorithm
    (TCS 200, 1998), on vertex sets given as BDDs."""
    return _zielonka(game, game.vertices, list(game.priority))


def _max_priority(game: SymbolicGame, mask: BDD, prio: Sequence[tuple[int, BDD]]) -> int:
    for d, s in reversed(prio):
        if s & mask != game.bdd.false:
            return d
    raise ValueError("empty subgame")


def _zielonka(
    game: SymbolicGame, mask: BDD, prio: Sequence[tuple[int, BDD]]
) -> tuple[BDD, BDD]:
    b = game.bdd
    if mask == b.false:
        return b.false, b.false
    d = _max_priority(game, mask, prio)
    p = d % 2  # even d is the robot's (player 0), odd the human's
    top = mask & game_priority(prio, d, b)
    attr = game.attractor(top, p, mask)
    win = list(_zielonka(game, mask & -attr, prio))
    if win[1 - p] == b.false:
        out = [b.false, b.false]
        out[p] = mask
        return out[0], out[1]
    back = game.attractor(win[1 - p], 1 - p, mask)
    sub = list(_zielonka(game, mask & -back, prio))
    sub[1 - p] = sub[1 - p] | back
    return sub[0], sub[1]


def game_priority(prio: Sequence[tuple[int, BDD]], d: int, b: BddManager) -> BDD:
    """The vertices of priority ``d``, given the (priority, vertex set) pairs ``prio``."""
    for p, s in prio:
        if p == d:
            return s
    return b.false


# --- the template construction ------------------------------------------------
@dataclass(frozen=True, eq=False)
class SymbolicLiveGroup:
    """A conditional live group: if ``condition`` is visited infinitely often,
    then so is some edge of ``edges`` whenever its sources are."""

    condition: BDD
    edges: EdgeSet


@dataclass(frozen=True, eq=False)
class SymbolicTemplate:
    """Unsafe, co-live and conditional live-group edges of one player."""

    unsafe: EdgeSet
    co_live: EdgeSet
    live_groups: tuple[SymbolicLiveGroup, ...]


@dataclass(frozen=True, eq=False)
class SymbolicTemplatePair:
    """The result of template synthesis (Prop. 2), as BDDs: the cooperative
    region, the robot's zero-sum region, and the templates Π_r and Π_h."""

    cooperative: BDD
    robot_wins: BDD
    robot: SymbolicTemplate
    human: SymbolicTemplate


class _Layers:
    """The explicit :class:`hrli.solver.attractor.ForceLayers` on BDDs: a
    force closure inside ``mask`` grown by chosen layers of vertices.  Like
    the explicit one it is incremental: each closure starts from the
    region so far, and ``pre(region)`` (for the pending vertices) is
    extended by the pre-image of what a layer and its closure added."""

    def __init__(self, game: SymbolicGame, mask: BDD, seed: BDD) -> None:
        self.game = game
        self.mask = mask
        self.alive = mask & game.pre(mask)  # once for every layer's closure
        b = game.bdd
        self.region = self.pre_region = self._pending = b.false
        self.add(seed & mask)

    def add(self, vertices: BDD) -> None:
        g = self.game
        old = self.region
        self.region = g.close(old | vertices, self.mask, self.alive)
        self.pre_region = g._grow_pre(self.pre_region, self.region & -old, self.region)
        self._pending = self.mask & -self.region & self.pre_region

    def pending(self, player: int | None) -> BDD:
        """Vertices of ``mask`` outside the region with an edge into it (of ``player``)."""
        if player is None:
            return self._pending
        return self._pending & self.game.owned_by(player)

    def edges_into_region(self, vertices: BDD) -> EdgeSet:
        return self.game.edges_into(self.region, vertices)

    def edges_not_into_region(self, vertices: BDD) -> EdgeSet:
        return self.game.edges_into(self.mask & -self.region, vertices)


def _union(a: EdgeSet, b: EdgeSet) -> EdgeSet:
    return tuple(x | y for x, y in zip(a, b, strict=True))


def template_constraints(
    game: SymbolicGame,
) -> tuple[BDD, EdgeSet, list[tuple[BDD, EdgeSet, int]]]:
    """The recursion of :func:`hrli.solver.templates.template_constraints` on BDDs.

    Returns the cooperative region, the co-live edges (both players) and the
    live groups as (condition, edges, owner), in the order found.
    """
    b = game.bdd
    none: EdgeSet = tuple(b.false for _ in game.moves)
    co_live = none
    groups: list[tuple[BDD, EdgeSet, int]] = []
    prio: dict[int, BDD] = dict(game.priority)
    mask = game.vertices
    levels: list[tuple[bool, BDD]] = []

    def live_groups_reach(layers: _Layers, condition: BDD) -> None:
        while True:
            while True:
                robot_layer = layers.pending(ROBOT)
                if robot_layer == b.false:
                    break
                groups.append((condition, layers.edges_into_region(robot_layer), ROBOT))
                layers.add(robot_layer)
            human_layer = layers.pending(HUMAN)
            if human_layer == b.false:
                return
            groups.append((condition, layers.edges_into_region(human_layer), HUMAN))
            layers.add(human_layer)

    while mask != b.false:
        d = max(p for p, s in prio.items() if s & mask != b.false)
        top = mask & prio[d]
        if d % 2 == 1:
            levels.append((True, mask))
            mask = mask & -game.force_closure(top, mask)
            continue
        buchi = game.cooperative_buchi(mask, top)
        if buchi != b.false:
            for c in range(1, d, 2):
                condition = buchi & prio.get(c, b.false)
                if condition == b.false:
                    continue
                progress = b.disj(buchi & s for p, s in prio.items() if p > c and p % 2 == 0)
                live_groups_reach(_Layers(game, buchi, progress), condition)
        levels.append((False, buchi))
        rest = mask & -buchi
        if d == 0:
            break
        moved = rest & prio[d]
        prio[d] = prio[d] & -moved
        prio[0] = prio.get(0, b.false) | moved
        mask = rest
    region = b.false
    for odd, level_mask in reversed(levels):
        if not odd:
            region = region | level_mask
            continue
        stay = game.cooperative_safety(region, level_mask)
        leaving = game.edges_into(level_mask & -stay, stay)
        co_live = _union(co_live, leaving)
        layers = _Layers(game, level_mask, stay)
        while True:
            layer = layers.pending(None)
            if layer == b.false:
                break
            co_live = _union(co_live, layers.edges_not_into_region(layer))
            layers.add(layer)
        region = layers.region
    return region, co_live, groups


def synthesize(game: SymbolicGame) -> SymbolicTemplatePair:
    """The template pair of Prop. 2 for ``game`` on BDDs (the symbolic
    counterpart of :func:`hrli.solver.templates.synthesize`)."""
    b = game.bdd
    dead = game.vertices & -game.sources(game.edges())
    if dead != b.false:
        from hrli.errors import GameFormatError

        raise GameFormatError(
            f"{game.count(dead)} vertices have no successor",
            hint="make the game total (dead_end='wait' or 'lose')",
        )
    cooperative, co_live, groups = template_constraints(game)
    unsafe = game.edges_into(game.vertices & -cooperative, cooperative)
    robot_wins, _ = zielonka(game)

    def template(player: int) -> SymbolicTemplate:
        mine = game.owned_by(player)
        seen: set[tuple[int, ...]] = set()
        kept: list[SymbolicLiveGroup] = []
        for condition, edges, owner in groups:
            if owner != player or all(e == b.false for e in edges):
                continue
            key = (condition.id(), *(e.id() for e in edges))
            if key in seen:
                continue
            seen.add(key)
            kept.append(SymbolicLiveGroup(condition, edges))
        return SymbolicTemplate(
            unsafe=tuple(mine & e for e in unsafe),
            co_live=tuple(mine & e for e in co_live),
            live_groups=tuple(kept),
        )

    return SymbolicTemplatePair(cooperative, robot_wins, template(ROBOT), template(HUMAN))

