"""The template pair (Π_r, Π_h) by CoSMo's single-objective construction.

This is the construction of the assumption/strategy templates of Anand,
Nayak and Schmuck (*Synthesizing permissive winning strategy templates for
parity games*, CAV 2023, doi:10.1007/978-3-031-37706-8_22; *Computing
adequately permissive assumptions for synthesis*, TACAS 2023,
doi:10.1007/978-3-031-30820-8_15) as implemented, for one parity objective,
by CoSMo (Nayak, Raha, Schmuck et al., *Contract-based distributed logical
controller synthesis*, HSCC 2024, doi:10.1145/3641513.3650123;
``Game::find_assump_parity``).  It is a recursion over the highest priority
``d`` of the (sub)game, cooperative in nature: every constraint found is put
on the player who owns the edge, human edges into Π_h (the assumption on the
human), robot edges into Π_r (the robot's strategy template):

* ``d`` odd: ``F`` = the force closure of the ``d``-vertices (every path
  from ``F`` sees ``d`` again).  Solve ``G \\ F`` recursively, giving ``W'``.
  A winning play must eventually stay in ``W'``: make co-live every edge
  leaving the part of ``W'`` where a play can stay, then grow the region
  towards it layer by layer (force closure, then every vertex with an edge
  into the region); in each layer the edges that do *not* make progress are
  co-live.  The grown region is the cooperative winning region of ``G``.
* ``d`` even: ``B`` = the vertices with a path visiting ``d`` infinitely
  often.  For every odd ``c < d`` with vertices in ``B``: if ``c`` is seen
  infinitely often, some even priority above ``c`` must be too; the
  progress layers towards those vertices (robot layers exhausted before
  each human layer) each give one live group, conditioned on the vertices of
  priority ``c``.  Then solve ``G \\ B`` with ``d`` recoloured to 0 (no play
  there sees ``d`` infinitely often).
* Unsafe: every edge leaving the cooperative winning region.

Where this implementation departs from CoSMo (see ``docs/solver.md``):

* every closure is incremental (CoSMo recomputes each layer's closure from
  scratch over ``std::set``s, which is quadratic), and the recursion is a loop
  (it is a chain: the odd case needs its sub-result, the even case does not);
* the cooperative Büchi region is computed from SCCs, not by Zielonka;
* edges are edge ids, so parallel edges stay distinct (CoSMo keys edges by
  vertex pairs); both copies of a parallel edge always get the same status;
* CoSMo merges the condition sets of two conditions whose lists of live
  groups are identical; we keep one condition per (level, priority) and
  share identical condition sets by index.  Both mean the same constraint,
  since ``(C1, H) ∧ (C2, H)`` ⟺ ``(C1 ∪ C2, H)`` for the live-group semantics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrli.errors import GameFormatError
from hrli.solver.attractor import (
    Arena,
    ForceLayers,
    cooperative_safety,
    force_closure,
    unique,
)
from hrli.solver.cooperative import cooperative_buchi
from hrli.solver.game import (
    HUMAN,
    ROBOT,
    BoolArray,
    Ids,
    IntArray,
    LiveGroup,
    ParityGame,
    Template,
    TemplatePair,
    priority_ranks,
)
from hrli.solver.zielonka import zielonka


@dataclass
class _Collected:
    """Constraints found so far, before they are split by owner and sorted."""

    co_live: BoolArray
    # (condition vertices, group edges, owner)
    live_groups: list[tuple[IntArray, IntArray, int]]


def _live_groups_reach(
    layers: ForceLayers, condition: IntArray, out: _Collected
) -> None:
    """Progress layers towards the seed of ``layers`` (CoSMo ``find_live_groups_reach``).

    Robot layers first, each one the robot edges from outside into the
    region, the region force-closed after each; when the robot can add
    nothing, one human layer; repeat until neither can.
    """
    while True:
        while True:
            robot_layer = layers.pending(ROBOT)
            if robot_layer.size == 0:
                break
            out.live_groups.append((condition, layers.edges_into_region(robot_layer), ROBOT))
            layers.add(robot_layer)
        # Before the first human layer, R is the robot's attractor of the
        # seed, which Zielonka's algorithm may ask for again.
        layers.note_attractor(ROBOT)
        human_layer = layers.pending(HUMAN)
        if human_layer.size == 0:
            return
        out.live_groups.append((condition, layers.edges_into_region(human_layer), HUMAN))
        layers.add(human_layer)


def _even_level(
    arena: Arena, pr: IntArray, d: int, region: BoolArray, out: _Collected
) -> None:
    """Conditional live groups inside ``region`` (= ``B``) for top priority ``d`` (even)."""
    for c in range(1, d, 2):
        condition = region & (pr == c)
        if not condition.any():
            continue
        progress = region & (pr > c) & (pr % 2 == 0)
        layers = ForceLayers(arena, region, progress)
        _live_groups_reach(layers, np.flatnonzero(condition), out)


def _odd_unwind(arena: Arena, mask: BoolArray, inner: BoolArray, out: _Collected) -> BoolArray:
    """Co-live edges towards ``inner`` (CoSMo ``find_colive_edges_cobuchi``); returns the region."""
    stay = cooperative_safety(arena, inner, mask)
    stay_vertices = np.flatnonzero(stay)
    leaving = arena.out_edge_ids(stay_vertices)
    tgt = arena.targets[leaving]
    out.co_live[leaving[mask[tgt] & ~stay[tgt]]] = True
    layers = ForceLayers(arena, mask, stay)
    while True:
        layer = layers.pending(None)
        if layer.size == 0:
            return layers.region
        out.co_live[layers.edges_not_into_region(layer)] = True
        layers.add(layer)


def template_constraints(
    game: ParityGame, arena: Arena | None = None
) -> tuple[BoolArray, _Collected]:
    """Run the construction; returns the cooperative region and the raw constraints."""
    arena = arena or Arena(game)
    n = arena.n
    pr = _small_copy(game.priority)
    out = _Collected(np.zeros(arena.m, dtype=bool), [])
    mask = np.ones(n, dtype=bool)
    # The recursion is a chain; an odd level needs its sub-result, an even
    # level contributes its B to the union.  Record the levels, then unwind.
    levels: list[tuple[bool, BoolArray]] = []
    while mask.any():
        d = int(pr[mask].max())
        top = mask & (pr == d)
        if d % 2 == 1:
            levels.append((True, mask))
            mask = mask & ~force_closure(arena, top, mask)
            continue
        buchi = cooperative_buchi(arena, mask, top)
        if buchi.any():
            _even_level(arena, pr, d, buchi, out)
        levels.append((False, buchi))
        rest = mask & ~buchi
        if d == 0:
            # Every vertex of a total subgame with only priority 0 is in B.
            break
        pr[rest & (pr == d)] = 0
        mask = rest
    region = np.zeros(n, dtype=bool)
    for odd, level_mask in reversed(levels):
        if odd:
            region = _odd_unwind(arena, level_mask, region, out)
        else:
            region |= level_mask
    return region, out


def _small_copy(priority: IntArray) -> IntArray:
    """A writable copy of the priorities, on 32-bit ints when they fit (ranks do)."""
    pr = np.asarray(priority)
    if pr.size and int(pr.min()) >= -(2**31) and int(pr.max()) < 2**31:
        return np.array(pr, dtype=np.int32)
    return np.array(pr, dtype=np.int64)


def _sorted_ids(values: IntArray) -> Ids:
    """Sorted distinct ids on the narrowest of int32/int64 (sorted input is kept as it is)."""
    if values.size > 1 and not bool(np.all(values[1:] > values[:-1])):
        values = unique(values)
    if values.size and values.dtype != np.int32 and int(values[-1]) < 2**31:
        values = values.astype(np.int32)
    return Ids(values)


def _distinct_sorted(items: list[tuple[int, Ids]]) -> list[tuple[int, Ids]]:
    """``sorted(set(items))`` without hashing (an id run's hash makes Python ints)."""
    items = sorted(items)
    return [x for i, x in enumerate(items) if i == 0 or x != items[i - 1]]


def build_templates(
    game: ParityGame, arena: Arena, cooperative: BoolArray, found: _Collected
) -> tuple[Template, Template, tuple[Ids, ...]]:
    """Split the constraints by owner, add the unsafe edges, sort everything."""
    # Per-edge flags by repeating per-vertex ones along the rows (sequential)
    # rather than gathering through an array of sources.
    robot_edge = np.repeat(arena.is_robot, arena.out_degree)
    unsafe = np.zeros(arena.m, dtype=bool)
    if not cooperative.all():
        unsafe = np.repeat(cooperative, arena.out_degree)
        unsafe &= ~cooperative[arena.targets]
    # Distinct condition sets, each converted once; equal sets (from
    # different levels) share one index.
    by_array: dict[int, Ids] = {}
    for condition, _, _ in found.live_groups:
        if id(condition) not in by_array:
            by_array[id(condition)] = _sorted_ids(condition)
    conditions = tuple(ids for _, ids in _distinct_sorted([(0, c) for c in by_array.values()]))
    cond_index = {
        key: next(i for i, c in enumerate(conditions) if c == ids)
        for key, ids in by_array.items()
    }
    groups: dict[int, list[tuple[int, Ids]]] = {ROBOT: [], HUMAN: []}
    for condition, edges, owner in found.live_groups:
        if edges.size:
            groups[owner].append((cond_index[id(condition)], _sorted_ids(edges)))

    def template(owner: int) -> Template:
        mine = robot_edge if owner == ROBOT else ~robot_edge
        # flatnonzero is sorted and distinct already.
        return Template(
            unsafe=_sorted_ids(np.flatnonzero(unsafe & mine)),
            co_live=_sorted_ids(np.flatnonzero(found.co_live & mine)),
            live_groups=tuple(
                LiveGroup(ci, edges) for ci, edges in _distinct_sorted(groups[owner])
            ),
        )

    return template(ROBOT), template(HUMAN), conditions


def check_total(game: ParityGame) -> None:
    """Template synthesis and Zielonka need every vertex to have a successor."""
    dead = np.flatnonzero(np.diff(game.offsets) == 0)
    if dead.size:
        names = ", ".join(str(game.vertex_id(int(v))) for v in dead[:5])
        raise GameFormatError(
            f"{dead.size} vertices have no successor (first: {names})",
            hint="make the game total, e.g. read a pgsolver file with --dead-end lose "
            "(dead_end='loop-lose')",
        )


def synthesize(game: ParityGame) -> TemplatePair:
    """The template pair of Prop. 2 for ``game``: cooperative region, robot's
    zero-sum region (Zielonka) and the templates Π_r (robot) and Π_h (human)."""
    check_total(game)
    # Only the order and parity of priorities matter; on ranks the cost no
    # longer grows with the priority values of the input.
    ranked = ParityGame(
        game.owner, priority_ranks(game.priority), game.offsets, game.targets, game.initial
    )
    arena = Arena(ranked)
    cooperative, found = template_constraints(ranked, arena)
    # Zielonka first: its arrays are gone before the templates become
    # Python tuples (the largest objects of the stage).
    robot_wins, _ = zielonka(ranked, arena)
    robot, human, conditions = build_templates(ranked, arena, cooperative, found)
    del arena, found
    return TemplatePair(
        cooperative=cooperative,
        robot_wins=robot_wins,
        robot=robot,
        human=human,
        conditions=conditions,
    )
