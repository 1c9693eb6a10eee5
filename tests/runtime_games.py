"""Hand-made templates files for the runtime tests (docs/format.md, version 1).

Each game is written out by hand: a small domain graph, an automaton and
templates chosen by reading the graph (not computed by hrli's solver), then
turned into the JSON document by the product rule of the format page,
(g, q) -> (g', δ(q, L(g))), so the files are consistent by construction.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

State = tuple[Sequence[str], str, int]  # atoms, owner, label
DomainEdge = tuple[int, int, str]  # g, g', action


def product_doc(
    *,
    propositions: Sequence[str],
    states: Sequence[State],
    edges: Sequence[DomainEdge],
    automaton: dict[str, Any],
    objective: str = "robot",
    initial_state: int = 0,
) -> dict[str, Any]:
    """The product of a domain graph and an automaton, with empty templates."""
    aut_props = automaton["propositions"]
    delta: dict[tuple[int, int], tuple[int, int]] = {}
    for tr in automaton["transitions"]:
        for val in tr["valuations"]:
            delta[(tr["source"], val)] = (tr["target"], tr["priority"])

    def valuation(g: int) -> int:
        lab = states[g][2]
        return sum(1 << i for i, p in enumerate(aut_props) if lab >> propositions.index(p) & 1)

    vid: dict[tuple[int, int], int] = {}
    order: list[tuple[int, int]] = []
    start = (initial_state, automaton["initial"])
    vid[start] = 0
    order.append(start)
    esrc: list[int] = []
    etgt: list[int] = []
    eact: list[str] = []
    by_source: dict[int, list[tuple[int, str]]] = {}
    for (a, b, action) in edges:
        by_source.setdefault(a, []).append((b, action))
    i = 0
    while i < len(order):
        g, q = order[i]
        q2, _ = delta[(q, valuation(g))]
        for (b, action) in by_source.get(g, ()):
            key = (b, q2)
            if key not in vid:
                vid[key] = len(order)
                order.append(key)
            esrc.append(i)
            etgt.append(vid[key])
            eact.append(action)
        i += 1
    n = len(order)
    return {
        "format": "hrli-templates",
        "version": 1,
        "source": {"kind": "pddl", "domain": "hand", "problem": "hand", "task": "hand"},
        "objective": objective,
        "propositions": list(propositions),
        "states": {
            "atoms": [sorted(s[0]) for s in states],
            "owner": [s[1] for s in states],
            "label": [s[2] for s in states],
        },
        "automaton": {"acceptance": "parity max even", **automaton},
        "vertices": {
            "id": list(range(n)),
            "owner": [0 if states[g][1] == "robot" else 1 for g, _ in order],
            "priority": [delta[(q, valuation(g))][1] for g, q in order],
            "state": [g for g, _ in order],
            "automaton_state": [q for _, q in order],
            "name": [None] * n,
        },
        "edges": {"source": esrc, "target": etgt, "action": eact},
        "initial_vertex": 0,
        "winning_regions": {"cooperative": list(range(n)), "zero_sum": []},
        "condition_sets": [list(range(n))],
        "templates": {
            "robot": {"unsafe": [], "co_live": [], "live_groups": []},
            "human": {"unsafe": [], "co_live": [], "live_groups": []},
        },
        "status": {"cooperative_win": True, "robot_wins_alone": False},
        "stats": {},
    }


def edge(doc: dict[str, Any], state: int, action: str, automaton_state: int = 0) -> int:
    """The edge id of ``action`` at the vertex of (state, automaton_state)."""
    vx = doc["vertices"]
    v = next(i for i in range(len(vx["id"]))
             if vx["state"][i] == state and vx["automaton_state"][i] == automaton_state)
    ed = doc["edges"]
    hits = [e for e in range(len(ed["source"]))
            if ed["source"][e] == v and ed["action"][e] == action]
    assert len(hits) == 1, (state, action, hits)
    return hits[0]


def vertex(doc: dict[str, Any], state: int, automaton_state: int = 0) -> int:
    vx = doc["vertices"]
    return next(i for i in range(len(vx["id"]))
                if vx["state"][i] == state and vx["automaton_state"][i] == automaton_state)


BUCHI_GOAL = {  # G F goal: priority 2 on goal, 1 otherwise (colored, parity max even)
    "propositions": ["goal"],
    "states": 1,
    "initial": 0,
    "transitions": [
        {"source": 0, "target": 0, "priority": 1, "label": "!p0", "valuations": [0]},
        {"source": 0, "target": 0, "priority": 2, "label": "p0", "valuations": [1]},
    ],
}

GOOD = "(place-red c13)"
BAD = "(remove-red c22)"
IDLE = "(wait human)"
HARM = "(smash c11)"


def fork_doc(condition: str = "all") -> dict[str, Any]:
    """The fork game.

    State 0 (human): place-red c13 -> 1 (goal), remove-red c22 -> 2,
    wait human -> 2, smash c11 -> 3 (a trap).  State 1 (robot): two moves back
    to 0 (ra, rb).  State 2 (robot): rc, rd, re back to 0 and rf into the
    trap.  States 3/4: the trap, a robot/human loop without the goal.

    Read off the graph: the robot wins G F goal cooperatively from {0, 1, 2}
    (the human must eventually place-red c13); so Π_h has smash c11 unsafe,
    wait human co-live (a choice that never helps) and the live group
    {place-red c13}; Π_r has rf unsafe and re co-live.  ``condition`` "all"
    conditions the live group on the cooperative region, "after-bad" on
    vertex 2 only (to test conditional activity).
    """
    doc = product_doc(
        propositions=["goal"],
        states=[([], "human", 0), (["(red c13)"], "robot", 1), (["(blue c22)"], "robot", 0),
                (["(broken c11)"], "robot", 0), (["(broken c11)"], "human", 0)],
        edges=[(0, 1, GOOD), (0, 2, BAD), (0, 2, IDLE), (0, 3, HARM),
               (1, 0, "(ra)"), (1, 0, "(rb)"),
               (2, 0, "(rc)"), (2, 0, "(rd)"), (2, 0, "(re)"), (2, 3, "(rf)"),
               (3, 4, "(stay robot)"), (4, 3, "(stay human)")],
        automaton=BUCHI_GOAL,
    )
    coop = sorted(vertex(doc, g) for g in (0, 1, 2))
    doc["winning_regions"] = {"cooperative": coop, "zero_sum": []}
    cond = coop if condition == "all" else [vertex(doc, 2)]
    doc["condition_sets"] = [cond]
    doc["templates"] = {
        "robot": {"unsafe": [edge(doc, 2, "(rf)")], "co_live": [edge(doc, 2, "(re)")],
                  "live_groups": []},
        "human": {"unsafe": [edge(doc, 0, HARM)], "co_live": [edge(doc, 0, IDLE)],
                  "live_groups": [{"condition": 0, "edges": [edge(doc, 0, GOOD)]}]},
    }
    return doc


def fork_human_doc(compliant: bool = True) -> dict[str, Any]:
    """The human's own file for the fork game (``objective: human``).

    Its task (hand-written): G F goal as well; its template lets it take only
    place-red c13 when ``compliant`` (everything else co-live/unsafe), or
    anything but smash c11 otherwise.
    """
    doc = fork_doc()
    doc["objective"] = "human"
    co_live = [edge(doc, 0, BAD), edge(doc, 0, IDLE)] if compliant else []
    doc["templates"] = {
        "human": {"unsafe": [edge(doc, 0, HARM)], "co_live": sorted(co_live), "live_groups": []},
        "robot": {"unsafe": [], "co_live": [], "live_groups": []},
    }
    return doc


def kitchen_docs() -> tuple[dict[str, Any], dict[str, Any]]:
    """A two-recipe kitchen: the human serves a soup of 3 or of 2 onions.

    State 0 (human): deliver o3 -> 1 ``(delivered o3)``, deliver o2 -> 2
    ``(delivered o2)``; states 1, 2 (robot): wait -> 0.  Robot task G F r3
    (soup of 3), human task G F h2 (soup of 2).  Π_h (robot's file): live
    group {deliver o3}; the human's own template has no constraint.
    """
    props = ["r3", "h2"]
    states: list[State] = [([], "human", 0), (["(delivered o3)"], "robot", 1),
                           (["(delivered o2)"], "robot", 2)]
    edges = [(0, 1, "(deliver human o3)"), (0, 2, "(deliver human o2)"),
             (1, 0, "(wait robot)"), (2, 0, "(wait robot)")]

    def aut(p: str) -> dict[str, Any]:
        return {"propositions": [p], "states": 1, "initial": 0, "transitions": [
            {"source": 0, "target": 0, "priority": 1, "label": "!p0", "valuations": [0]},
            {"source": 0, "target": 0, "priority": 2, "label": "p0", "valuations": [1]}]}

    robot = product_doc(propositions=props, states=states, edges=edges, automaton=aut("r3"))
    robot["templates"]["human"]["live_groups"] = [
        {"condition": 0, "edges": [edge(robot, 0, "(deliver human o3)")]}]
    human = product_doc(propositions=props, states=states, edges=edges, automaton=aut("h2"),
                        objective="human")
    return robot, human


def write(doc: dict[str, Any], path: Path) -> str:
    path.write_text(json.dumps(doc, sort_keys=True), encoding="utf-8")
    return str(path)


def detour_doc() -> dict[str, Any]:
    """Two ways to the goal, and a stall, for the live-group violation rules.

    State 0 (human): ``(serve)`` -> 1, the goal directly; ``(detour)`` -> 2, a
    robot state from which the robot's ``(finish)`` reaches the goal 1 as well;
    ``(stall)`` -> 3, a robot state whose only move ``(back)`` returns to 0
    without the goal.  State 1 (robot): ``(reset)`` -> 0.  Task G F goal
    (priority 2 at the goal, 1 elsewhere).

    Π_h, read off the graph as the construction would give it: one live group
    {serve}, conditioned on the priority-1 vertices (0, 2 and 3).  The detour
    reaches the goal by another path; the stall never does.
    """
    doc = product_doc(
        propositions=["goal"],
        states=[([], "human", 0), (["(served)"], "robot", 1), (["(detoured)"], "robot", 0),
                (["(stalled)"], "robot", 0)],
        edges=[(0, 1, "(serve)"), (0, 2, "(detour)"), (0, 3, "(stall)"),
               (1, 0, "(reset)"), (2, 1, "(finish)"), (3, 0, "(back)")],
        automaton=BUCHI_GOAL,
    )
    doc["condition_sets"] = [sorted(vertex(doc, g) for g in (0, 2, 3))]
    doc["templates"]["human"]["live_groups"] = [
        {"condition": 0, "edges": [edge(doc, 0, "(serve)")]}]
    return doc
