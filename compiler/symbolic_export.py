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
  automaton bits included), ``priorities`` (``[d, node]`` per priority that
  occurs), and per player ``unsafe`` and ``co_live`` (one node per move: the
  edge set, a BDD over (state, action), given by its cofactors per action)
  and ``live_groups`` (``{"condition": node, "condition_priority": the
  largest priority in the condition, "edges": [node per move]}``);
* ``nodes``: the number of node lines that follow.

Each following line is ``id level low high`` (ids from 2; 0 is false and 1
true; children come before their parents), the row format of BuDDy's
``bdd_save`` with levels instead of variable numbers.  A BDD is evaluated at
an assignment by following ``high`` where the variable at ``level`` is true,
``low`` where it is false, until 0 or 1.
"""

from __future__ import annotations

import json
from typing import Any

from hrli.compiler.symbolic_ground import TURN
from hrli.compiler.symbolic_product import SymbolicProduct
from hrli.solver.bdd import BDD
from hrli.solver.symbolic import SymbolicTemplate, SymbolicTemplatePair

FORMAT = "hrli-symbolic-templates"
VERSION = 1


def symbolic_document(
    product: SymbolicProduct,
    pair: SymbolicTemplatePair,
    *,
    objective: str,
    source: dict[str, Any] | None = None,
) -> str:
    """The whole file as text (header line + node lines)."""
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

    def template(t: SymbolicTemplate) -> dict[str, Any]:
        return {
            "unsafe": [ref(e) for e in t.unsafe],
            "co_live": [ref(e) for e in t.co_live],
            "live_groups": [
                {
                    "condition": ref(g.condition),
                    "condition_priority": max(
                        (d for d, u in game.priority if u & g.condition != b.false), default=-1
                    ),
                    "edges": [ref(e) for e in g.edges],
                }
                for g in t.live_groups
            ],
        }

    header_roots["robot"] = template(pair.robot)
    header_roots["human"] = template(pair.human)
    rows, ids = b.node_table(roots)
    # node_table levels count every manager variable (next copies included);
    # the file's levels index the current-state variables only.
    manager_level = {b.level(v): position[v] for v in variables}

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
        "nodes": len(rows),
    }
    # "format" first, so that a reader can tell the file by its first bytes;
    # the key order is this literal's, the same on every run
    lines = [json.dumps(header, separators=(",", ":"))]
    for i, (level, low, high) in enumerate(rows):
        try:
            lvl = manager_level[level]
        except KeyError:
            raise ValueError("a stored BDD depends on a next-state variable") from None
        lines.append(f"{i + 2} {lvl} {low} {high}")
    return "\n".join(lines) + "\n"
