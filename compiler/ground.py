"""Grounding: PDDL model (+ task) → the labelled, turn-based :class:`StateGraph`.

The stage reads as its pipeline (docs/architecture.md §8):

1. :func:`hrli.compiler.normalize.normalize` — ADL to normal form;
2. :func:`hrli.compiler.reachability.ground` — relaxed reachability finds the
   ground actions that can ever fire (Helmert, AIJ 2009, Section 5);
3. ownership of every reachable ground action from the task's ``players``
   lines (docs/architecture.md §3);
4. :func:`hrli.compiler.explore.explore` — vectorised BFS with strict
   robot/human alternation, dead ends handled per ``dead_end``;
5. :mod:`hrli.compiler.labels` — the label of every state (paper §II-A).

Run as ``python -m hrli.compiler.ground DOMAIN PROBLEM`` it prints the
``--stats`` JSON of the classical one-player exploration, like Fast
Downward's stage scripts.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from typing import Any

import numpy as np

from hrli.compiler import model as m
from hrli.compiler.explore import Compiled, Progress, derived_of, explore
from hrli.compiler.labels import LabelCompiler, LExpr, label_states
from hrli.compiler.ownership import owner_of
from hrli.compiler.reachability import GroundTask
from hrli.compiler.reachability import ground as ground_task
from hrli.compiler.state_graph import StateGraph
from hrli.compiler.task_query import expand, propositions
from hrli.errors import TaskError
from hrli.solver.game import HUMAN, ROBOT

__all__ = [
    "build_state_graph",
    "explore_classical",
    "ground_task",
    "stats_json",
]


class FirstPlayerStuckWarning(UserWarning):
    """The first player has no applicable action in the initial state (docs/architecture.md §3)."""


def warn_first_stuck(first: str) -> None:
    """Warn that the first player to move is stuck in the initial state."""
    warnings.warn(
        f"the {first} (first to move) has no applicable action in the initial "
        f"state; a domain with its own turn predicate may want 'first "
        f"{'human' if first == 'robot' else 'robot'}'",
        FirstPlayerStuckWarning,
        stacklevel=3,
    )


def _propositions(task: m.Task) -> list[tuple[str, m.TFormula]]:
    """Each proposition of AP with its state formula, definitions expanded."""
    return [(name, expand(atom, task)) for name, atom in propositions(task)]


def _owners(gt: GroundTask, task: m.Task) -> list[int]:
    owners = []
    for a in gt.actions:
        who = owner_of(task, a.schema, a.args)
        if who not in ("robot", "human"):
            raise TaskError(
                f"the ground action {a.name} is owned by neither player",
                task.pos if task.pos.line else None,
                hint=f"give {a.schema} to a player in a 'players' line",
            )
        owners.append(ROBOT if who == "robot" else HUMAN)
    return owners


def _finish(
    gt: GroundTask,
    compiled: Compiled,
    bits: np.ndarray,
    result: Any,
    names: tuple[str, ...],
    expressions: list[LExpr],
    wait_action: int,
    lose_action: int,
) -> StateGraph:
    labels = label_states(compiled, bits, expressions)
    n_fluents = compiled.n_fluents
    words = max(1, (n_fluents + 63) // 64)
    if compiled.two_player:
        tb = compiled.turn_bit
        owner = ((bits[:, tb >> 6] >> np.uint64(tb & 63)) & np.uint64(1)).astype(np.int8)
        fluent_bits = bits[:, :words].copy()
        if tb >> 6 < words:  # the turn bit shares the last fluent word: clear it
            fluent_bits[:, tb >> 6] &= ~np.uint64(1 << (tb & 63))
    else:
        owner = np.zeros(len(bits), dtype=np.int8)
        fluent_bits = bits[:, :words].copy()
    actions = [a.name for a in gt.actions]
    if wait_action >= 0:
        actions.append("(wait)")
    if lose_action >= 0:
        actions.append("(lose)")
    return StateGraph(
        fluents=tuple(gt.atoms.name(a) for a in gt.fluents),
        bits=fluent_bits,
        owner=owner,
        offsets=result.offsets,
        targets=result.targets,
        edge_action=result.edge_action,
        actions=tuple(actions),
        propositions=names,
        labels=labels,
        initial=0,
        dead_ends=result.dead_ends,
        lose=result.lose,
        wait_action=wait_action,
        lose_action=lose_action,
        derived=tuple(gt.atoms.name(a) for a in gt.derived),
        ground_actions=len(gt.actions),
        two_player=compiled.two_player,
        bfs_numbered=True,
        _derived_of=derived_of(compiled) if gt.derived else None,
    )


def _describer(gt: GroundTask, compiled: Compiled) -> Any:
    def describe(row: np.ndarray) -> str:
        true = [
            gt.atoms.name(a)
            for i, a in enumerate(gt.fluents)
            if (int(row[0, i >> 6]) >> (i & 63)) & 1
        ]
        return "the state " + (" ".join(sorted(true)) if true else "with no true atoms")

    return describe


def build_state_graph(
    domain: m.Domain,
    problem: m.Problem,
    task: m.Task,
    *,
    dead_end: str = "wait",
    max_states: int = 5_000_000,
    progress: Progress | bool | None = None,
    propositions: list[tuple[str, m.TFormula]] | None = None,
    grounded: GroundTask | None = None,
    max_ground: int | None = None,
) -> StateGraph:
    """The paper's reactive planning domain D for ``task`` (Section II-A).

    Robot and human alternate strictly, starting with ``task.first``; each
    ground action belongs to the player the task's ``players`` lines give it.
    ``dead_end`` (docs/architecture.md §3) says what happens when the player to move has
    no applicable action: ``"wait"`` adds a ``(wait)`` edge handing the turn
    over, ``"lose"`` makes the state a sink (a ``(lose)`` self-loop, flagged in
    ``lose``) that its player loses, ``"error"`` raises
    :class:`hrli.compiler.explore.DeadEndError`.  ``propositions`` overrides
    the task's (name, state formula) list.
    """
    gt = grounded if grounded is not None else _ground(domain, problem, max_ground, progress)
    owners = _owners(gt, task)
    compiled = Compiled(gt, owners)
    n = len(gt.actions)
    wait_action = n if dead_end == "wait" else -1
    lose_action = n if dead_end == "lose" else -1
    result = explore(
        compiled,
        initial_turn=0 if task.first == "robot" else 1,
        dead_end=dead_end,
        wait_action=wait_action,
        lose_action=lose_action,
        max_states=max_states,
        progress=progress,
        describe=_describer(gt, compiled),
    )
    first_edges = result.edge_action[result.offsets[0] : result.offsets[1]]
    synthetic = {a for a in (wait_action, lose_action) if a >= 0}
    if len(first_edges) == 1 and int(first_edges[0]) in synthetic:
        warn_first_stuck(task.first)
    props = propositions if propositions is not None else _propositions(task)
    labeller = LabelCompiler(compiled, domain, task)
    expressions = [labeller.compile(f) for _, f in props]
    names = tuple(name for name, _ in props)
    return _finish(gt, compiled, result.bits, result, names, expressions, wait_action,
                   lose_action)


def explore_classical(
    domain: m.Domain,
    problem: m.Problem,
    *,
    max_states: int = 5_000_000,
    progress: Progress | bool | None = None,
    grounded: GroundTask | None = None,
    max_ground: int | None = None,
) -> StateGraph:
    """The classical one-player transition system: every action is one agent's.

    No alternation and no labels; a state without applicable actions has no
    out-edges (``dead_ends`` counts them).  This is what ``hrli compile DOMAIN
    PROBLEM --stats`` reports, comparable with any PDDL tool's state count.
    """
    gt = grounded if grounded is not None else _ground(domain, problem, max_ground, progress)
    compiled = Compiled(gt, None)
    result = explore(compiled, max_states=max_states, progress=progress,
                     describe=_describer(gt, compiled))
    return _finish(gt, compiled, result.bits, result, (), [], -1, -1)


def _ground(
    domain: m.Domain, problem: m.Problem, max_ground: int | None, progress: Any
) -> GroundTask:
    """Grounding, with its budget; a progress callable is for exploration only."""
    show = progress if isinstance(progress, bool) else None
    return ground_task(domain, problem, max_ground=max_ground, progress=show)


def stats_json(graph: StateGraph, ground_actions: int, seconds: float) -> dict[str, Any]:
    """The ``--stats`` record: ``{"states", "edges", "ground_actions", "fluents", "seconds"}``."""
    return {
        "states": graph.n_states,
        "edges": graph.n_edges,
        "ground_actions": int(ground_actions),
        "fluents": len(graph.fluents),
        "seconds": round(float(seconds), 6),
    }


def _main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -m hrli.compiler.ground DOMAIN PROBLEM", file=sys.stderr)
        return 2
    from hrli.compiler.pddl import load_pddl

    start = time.perf_counter()
    domain, problem = load_pddl(argv[0], argv[1])
    graph = explore_classical(domain, problem)
    print(json.dumps(stats_json(graph, graph.ground_actions, time.perf_counter() - start)))
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
