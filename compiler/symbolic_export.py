"""The symbolic templates file: a JSON header line, then one shared BDD node table.

Format ``hrli-symbolic-templates``, version 1 (docs/symbolic.md, "The
file").  Line 1 is a JSON object:

* ``format``, ``version``, ``objective``; ``propositions`` (the task's, in
  order) and ``actions`` (the moves, in order);
* ``variables``: the current-state variables from the top of the BDD order
  to the bottom (the turn bit ``(turn)``, the fluents, the automaton bits
  ``(q0) …``); a node's ``level`` indexes this list;
* ``turn_variable``, ``fluents``, ``automaton_bits``; ``initial``: the
  variables true in the initial vertex;
* ``automaton``: ``propositions``, ``initial``, ``states`` and
  ``transitions`` as ``[q, valuation, q2, priority]`` rows;
* ``roots``: every BDD the runtime needs, as node ids — ``vertices``,
  ``cooperative``, ``zero_sum``, ``labels`` (one per proposition), per move
  ``guard`` and ``update`` (``{variable: node}``: its next value, the
  automaton bits included), and optionally ``guard_parts``, nodes whose
  conjunction is the guard (its literals first; :func:`guard_parts`),
  ``priorities`` (``[d, node]`` per priority that occurs), and per player
  ``unsafe`` and ``co_live`` (one node per move: the edge set, a BDD over
  (state, action), given by its cofactors per action), ``unsafe_sources``
  and ``co_live_sources`` (the vertices with such an edge) and
  ``live_groups`` (``{"condition": node, "condition_priority": the largest
  priority in the condition, "edges": [node per move], "sources": node}``);
* ``nodes``: the number of node lines that follow.

Each following line is ``id level low high`` (ids from 2; 0 is false and 1
true; children come before their parents), the row format of BuDDy's
``bdd_save`` with levels instead of variable numbers.  A BDD is evaluated at
an assignment by following ``high`` where the variable at ``level`` is true,
``low`` where it is false, until 0 or 1.  Nodes are numbered from the bottom
level up, and inside a level by (low, high): the numbering is canonical, so
the same templates give the same file (:meth:`BddManager.node_arrays`).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from hrli.compiler.symbolic_ground import TURN
from hrli.compiler.symbolic_product import SymbolicProduct
from hrli.solver.bdd import BDD, BddManager
from hrli.solver.symbolic import SymbolicTemplate, SymbolicTemplatePair

FORMAT = "hrli-symbolic-templates"
VERSION = 1


def symbolic_bytes(
    product: SymbolicProduct,
    pair: SymbolicTemplatePair,
    *,
    objective: str,
    source: dict[str, Any] | None = None,
) -> bytes:
    """The whole file as bytes (header line + node lines), built in one join: a large file
    (426 MB at 10×10) is held about twice, not once per copy that a text would make."""
    game = product.game
    b = game.bdd
    sd = product.domain
    variables = list(game.variables)
    position = {v: i for i, v in enumerate(variables)}
    roots: list[BDD] = []

    def ref(u: BDD) -> int:
        roots.append(u)
        return len(roots) - 1  # replaced by the node id below

    header_roots: dict[str, Any] = {
        "vertices": ref(game.vertices),
        "cooperative": ref(pair.cooperative),
        "zero_sum": ref(pair.robot_wins),
        "labels": [ref(u) for u in sd.labels],
        "priorities": [[d, ref(u)] for d, u in game.priority],
        "moves": [
            {
                "guard": ref(mv.guard),
                "update": {v: ref(f) for v, f in (*mv.update, *game.shared)},
            }
            for mv in game.moves
        ],
    }
    parts = guard_parts(b, [mv.guard for mv in game.moves], [mv.action for mv in game.moves])
    if parts is not None:
        for move, conj in zip(header_roots["moves"], parts, strict=True):
            move["guard_parts"] = [ref(u) for u in conj]

    def sources(per_move: tuple[BDD, ...]) -> int:
        # the vertices with an edge in the set: the runtime's filter before the per-edge walks
        return ref(game.vertices & b.disj(e & mv.guard
                                          for e, mv in zip(per_move, game.moves, strict=True)))

    def template(t: SymbolicTemplate) -> dict[str, Any]:
        return {
            "unsafe": [ref(e) for e in t.unsafe],
            "unsafe_sources": sources(t.unsafe),
            "co_live": [ref(e) for e in t.co_live],
            "co_live_sources": sources(t.co_live),
            "live_groups": [
                {
                    "condition": ref(g.condition),
                    "condition_priority": max(
                        (d for d, u in game.priority if u & g.condition != b.false), default=-1
                    ),
                    "edges": [ref(e) for e in g.edges],
                    "sources": sources(g.edges),
                }
                for g in t.live_groups
            ],
        }

    header_roots["robot"] = template(pair.robot)
    header_roots["human"] = template(pair.human)
    level, low, high, ids = b.node_arrays(roots)
    # node_arrays levels count every manager variable (next copies included);
    # the file's levels index the current-state variables only.
    file_level = np.full(len(b.names), -1, dtype=np.int64)
    for v in variables:
        file_level[b.level(v)] = position[v]
    if len(level) and (level.max() >= len(file_level) or (file_level[level] < 0).any()):
        raise ValueError("a stored BDD depends on a next-state variable")
    level = file_level[level]

    def resolve(x: Any, key: str = "") -> Any:
        if key == "condition_priority":
            return x
        if isinstance(x, int):
            return ids[x]
        if isinstance(x, list):
            if key == "priorities":
                return [[d, ids[r]] for d, r in x]
            return [resolve(y) for y in x]
        return {k: resolve(v, k) for k, v in x.items()}

    aut = product.automaton
    transitions = [
        [q, v, int(aut.delta[q, v]), int(aut.priority[q, v])]
        for q in range(aut.n_states)
        for v in range(aut.delta.shape[1])
    ]
    header = {
        "format": FORMAT,
        "version": VERSION,
        "objective": objective,
        "source": source or {},
        "propositions": list(sd.propositions),
        "actions": [mv.action for mv in game.moves],
        "variables": variables,
        "turn_variable": TURN,
        "fluents": list(sd.fluents),
        "automaton_bits": list(product.q_bits),
        "initial": sorted(v for v, on in game.initial.items() if on),
        "automaton": {
            "propositions": list(aut.propositions),
            "initial": int(aut.initial),
            "states": int(aut.n_states),
            "transitions": transitions,
        },
        "roots": resolve(header_roots),
        "nodes": len(level),
    }
    # "format" first, so that a reader can tell the file by its first bytes;
    # the key order is this literal's, the same on every run
    head = json.dumps(header, separators=(",", ":"))  # ASCII: json escapes the rest
    numbers = np.arange(2, len(level) + 2, dtype=np.int64)
    rows = np.stack([numbers, level, low, high], axis=1)
    del numbers, level, low, high
    return b"".join([head.encode("ascii"), b"\n", *_node_line_chunks(rows)])


def guard_parts(b: BddManager, guards: list[BDD],
                actions: list[str]) -> list[list[BDD]] | None:
    """Each guard as a conjunction ``[literals, shared]``, or ``None`` when nothing is shared.

    A guard is the precondition of a ground action and the turn bit.  Most of
    a precondition is often the same for every action of one schema (the
    gridworld's "fewer than three blocks of my colour"), but its BDD is not:
    ``¬red(c) ∧ fewer-than-3(red)`` tests ``c`` among the other cells, so each
    guard has its own copy of the count, and evaluating all guards at a vertex
    walks every copy.  Here each guard ``g`` is split into the cube ``L`` of
    the literals it implies and a rest ``R`` with ``g = L ∧ R``; the candidate
    rest of a schema is the conjunction of its actions' cofactors ``g|L``, and
    it is kept for each action where ``L ∧ R = g`` holds (a BDD equality),
    else the action keeps its own cofactor.  The runtime evaluates each
    distinct rest once per vertex.
    """
    bd = b.b
    cubes: list[BDD] = []
    rests: list[BDD] = []
    for g in guards:
        cube = variables = b.true
        support = bd.bdd_support(g)
        while support != b.true and support != b.false:
            x = bd.bdd_ithvar(int(bd.bdd_var(support)))
            if g & -x == b.false:
                cube, variables = cube & x, variables & x
            elif g & x == b.false:
                cube, variables = cube & -x, variables & x
            support = bd.bdd_high(support)
        cubes.append(cube)
        rests.append(b.cofactor(g, cube, variables))
    schema = [a.split()[0] if a.split() else a for a in actions]
    candidate: dict[str, BDD] = {}
    for name, rest in zip(schema, rests, strict=True):
        candidate[name] = candidate.get(name, b.true) & rest
    out: list[list[BDD]] = []
    shared = 0
    for g, cube, rest, name in zip(guards, cubes, rests, schema, strict=True):
        common = candidate[name]
        if cube & common == g and common != rest:
            shared += 1
            rest = common
        out.append([cube] if rest == b.true else [cube, rest])
    return out if shared else None


def node_lines(rows: np.ndarray, chunk: int = 1 << 18) -> bytes:
    """``rows`` (non-negative integers, one row per line) as text: the numbers of a row
    separated by one space, each row ended by a newline.

    Vectorised: per chunk of rows, every number is cut into its decimal digits
    (a rows × columns × digits array), leading zeros are masked out and the kept
    characters are the text.  Formatting row by row in Python costs about a
    microsecond a line, which is seconds for the millions of nodes of a large game.
    """
    return b"".join(_node_line_chunks(rows, chunk))


def _node_line_chunks(rows: np.ndarray, chunk: int = 1 << 18) -> list[bytes]:
    """The text of :func:`node_lines`, one bytes object per chunk of rows."""
    if rows.size == 0:
        return []
    if rows.min() < 0:
        raise ValueError("node lines hold non-negative numbers only")
    width = len(str(int(rows.max())))
    power = 10 ** np.arange(width - 1, -1, -1, dtype=np.int64)
    k = rows.shape[1]
    out = []
    for start in range(0, len(rows), chunk):
        part = rows[start:start + chunk]
        digits = (part[:, :, None] // power) % 10
        keep = part[:, :, None] >= power
        keep[:, :, -1] = True  # the number 0 is one digit
        text = np.empty((len(part), k, width + 1), dtype=np.uint8)
        text[:, :, :width] = digits + ord("0")
        text[:, :, width] = ord(" ")
        text[:, -1, width] = ord("\n")
        mask = np.empty(text.shape, dtype=bool)
        mask[:, :, :width] = keep
        mask[:, :, width] = True
        out.append(text[mask].tobytes())
    return out
