"""The Overcooked-AI domain model (``domains/overcooked/``; paper Section V).

Oracles, none of them hrli's own output:

* unified-planning (UP) reads the PDDL, grounds it and simulates it
  (``SequentialSimulator``); the state counts come from a BFS written here
  over UP's ground actions, itself checked step by step against UP's
  simulator on random walks;
* the expected counts are derived by hand in :func:`expected_counts` from the
  layout and two invariants of the kitchen (see the README of the domain);
  the turn-based count of cramped_room, 79,380, is also the count that
  docs/architecture.md §9 reports for the authors' model with one shared counter;
* the layout is checked against Overcooked-AI's ``cramped_room.layout`` grid,
  copied below.

hrli's own grounder is compared with these numbers when it is importable.
"""

from __future__ import annotations

import itertools
import random
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from conftest import OVERCOOKED

up = pytest.importorskip("unified_planning")
from unified_planning.io import PDDLReader  # noqa: E402
from unified_planning.shortcuts import (  # noqa: E402
    CompilationKind,
    Compiler,
    SequentialSimulator,
    get_environment,
)

get_environment().credits_stream = None

DIR = OVERCOOKED
DOMAIN = DIR / "domain.pddl"
FULL = DIR / "problem.pddl"
SMALL = DIR / "problem-small.pddl"
TASKS = ("identical", "incompatible", "compatible")

SCHEMAS = {
    "move", "wait", "pick-onion", "take-dish", "put-onion", "add-onion",
    "start-cooking", "plate-soup", "put-down", "pick-up", "deliver",
}

#: Overcooked-AI's ``cramped_room.layout`` (HumanCompatibleAI/overcooked_ai,
#: ``src/overcooked_ai_py/data/layouts``): X counter, P pot, O onions,
#: D dishes, S serving, 1/2 the players' start cells, blank floor.
CRAMPED_ROOM = ("XXPXX", "O  2O", "X1  X", "XDXSX")
#: The small test kitchen of problem-small.pddl, drawn the same way.
SMALL_KITCHEN = ("XPOX", "X 2X", "D1 S", "XXXX")

#: Layout character -> PDDL type of the station object on that cell.
STATION_TYPE = {"P": "pot", "O": "onion-dispenser", "D": "dish-dispenser",
                "S": "serving", "X": "counter"}

#: Static predicates: they never change, so they are left out of states.
STATIC = {"adjacent", "next-to", "succ", "first-num", "soup-size"}


# --------------------------------------------------------------------------
# Independent expectations


def expected_counts(floor_cells: int, counter: bool) -> dict[str, int]:
    """Reachable-state counts of the model, derived by hand.

    A state is the agents' cells (ordered pairs of distinct floor cells), what
    each holds (nothing, onion, dish, soup of 1/2/3: six values), the pot
    (empty, 1-3 onions waiting, ready soup of 1-3: seven values), the counter
    (empty or one of five items, when there is one) and the delivery record.

    Two combinations can never be reached, because an item is never thrown
    away and hands are needed to move one:

    * without a counter: both agents hold soups and the pot is not empty (the
      second soup emptied the pot, and nobody had a free hand since);
    * with a counter: both agents hold soups, the counter holds an item and the
      pot is not empty (one free hand short of the same argument).

    A *delivered* state is one just after a delivery: the deliverer stands on
    the one cell next to the serving station with empty hands, ``delivered(k)``
    holds for its soup's k, and the rest was a reachable combination in which
    the deliverer held a soup.  In the turn-based graph every other state is
    reached with either player to move (``wait`` hands the turn over), and a
    delivered state only with the other player to move.

    A trap (no delivery can ever follow) is a state in which both agents hold
    onions or dishes that they cannot get rid of, and the counter (if any) is
    full: an onion fits only into a pot with fewer than three onions that has
    not been started, a dish only onto a ready pot.  That leaves ten
    (hand, hand, pot) patterns: onion/onion with the pot full or ready (4),
    dish/dish with the pot not ready (4), onion/dish and dish/onion with a
    full pot (1 each).
    """
    positions = floor_cells * (floor_cells - 1)
    hands, pot, soups = 6, 7, 3
    counter_values = 6 if counter else 1
    counter_full = 5 if counter else 1  # counter values that block a free hand
    unreachable = soups * soups * counter_full * (pot - 1)
    non_delivered = positions * (hands * hands * counter_values * pot - unreachable)
    # the deliverer's partner: hand, counter and pot as in a reachable state
    # in which the deliverer still held a soup
    partner = hands * counter_values * pot - soups * counter_full * (pot - 1)
    delivered = 2 * soups * (floor_cells - 1) * partner
    traps = positions * 10 * (5 if counter else 1)
    return {
        "classical": non_delivered + delivered,
        "turn_based": 2 * non_delivered + delivered,
        "delivered_states": delivered,
        "traps": traps,
    }


def layout_facts(grid: tuple[str, ...], stations: dict[tuple[int, int], str]) -> dict[str, Any]:
    """Static facts and start cells a layout implies (x = column, y = row).

    ``stations`` names the station objects modelled, by cell.  Floor cells are
    named ``cXY``; two floor cells are adjacent when they share a side; a
    station is next to each floor cell that shares a side with it.
    """
    floor = {(x, y) for y, row in enumerate(grid) for x, ch in enumerate(row) if ch in " 12"}
    name = {c: f"c{c[0]}{c[1]}" for c in floor}
    sides = ((1, 0), (-1, 0), (0, 1), (0, -1))
    adjacent = {
        (name[c], name[(c[0] + dx, c[1] + dy)])
        for c in floor for dx, dy in sides if (c[0] + dx, c[1] + dy) in floor
    }
    next_to = {
        (name[(x + dx, y + dy)], obj)
        for (x, y), obj in stations.items() for dx, dy in sides if (x + dx, y + dy) in floor
    }
    types = {obj: STATION_TYPE[grid[y][x]] for (x, y), obj in stations.items()}
    starts = {
        "robot": next(name[c] for c in floor if grid[c[1]][c[0]] == "1"),
        "human": next(name[c] for c in floor if grid[c[1]][c[0]] == "2"),
    }
    return {"cells": set(name.values()), "adjacent": adjacent, "next_to": next_to,
            "types": types, "starts": starts}


# --------------------------------------------------------------------------
# UP helpers


@cache
def load(problem: Path) -> Any:
    return PDDLReader().parse_problem(str(DOMAIN), str(problem))


@dataclass(frozen=True)
class GroundAction:
    name: str  # as UP prints the lifted instance: "move(robot, c12, c11)"
    agent: str
    pre: frozenset[str]
    add: frozenset[str]
    delete: frozenset[str]


@cache
def ground(problem: Path) -> tuple[GroundAction, ...]:
    """UP's grounding, turned into STRIPS sets (forall effects expanded here)."""
    p = load(problem)
    with Compiler(problem_kind=p.kind, compilation_kind=CompilationKind.GROUNDING) as g:
        result = g.compile(p, CompilationKind.GROUNDING)
    gp = result.problem
    em = gp.environment.expression_manager
    out = []
    for a in gp.actions:
        pre: set[str] = set()
        for c in a.preconditions:
            for x in c.args if c.is_and() else [c]:
                assert x.is_fluent_exp(), f"{a.name}: unexpected precondition {x}"
                pre.add(str(x))
        add: set[str] = set()
        delete: set[str] = set()
        for e in a.effects:
            assert not e.is_conditional()
            variables = list(e.forall)
            for combo in itertools.product(*[list(gp.objects(v.type)) for v in variables]):
                fluent = e.fluent.substitute(
                    {v: em.ObjectExp(o) for v, o in zip(variables, combo, strict=True)}
                )
                (add if e.value.is_true() else delete).add(str(fluent))
        lifted = result.map_back_action_instance(up.plans.ActionInstance(a))
        out.append(GroundAction(str(lifted), str(lifted.actual_parameters[0]),
                                frozenset(pre), frozenset(add), frozenset(delete)))
    return tuple(sorted(out, key=lambda a: a.name))


def initial_atoms(problem: Path) -> frozenset[str]:
    p = load(problem)
    return frozenset(str(f) for f, v in p.initial_values.items() if v.is_true())


def successors(
    actions: Iterable[GroundAction], state: frozenset[str]
) -> list[tuple[GroundAction, frozenset[str]]]:
    """STRIPS semantics: deletes first, then adds (PDDL's add-after-delete)."""
    return [(a, (state - a.delete) | a.add) for a in actions if a.pre <= state]


@dataclass
class Exploration:
    states: set[Any]
    edges: list[tuple[Any, GroundAction, Any]]


def bfs(problem: Path, turn_based: bool) -> Exploration:
    """Reachable states over UP's ground actions; turn-based means strict
    alternation, human first, each action owned by its first argument."""
    actions = ground(problem)
    start: Any = (initial_atoms(problem), "human") if turn_based else initial_atoms(problem)
    seen = {start}
    queue = deque([start])
    edges = []
    while queue:
        node = queue.popleft()
        atoms, turn = node if turn_based else (node, None)
        mine = [a for a in actions if turn is None or a.agent == turn]
        for a, nxt_atoms in successors(mine, atoms):
            nxt: Any = nxt_atoms
            if turn_based:
                nxt = (nxt_atoms, "robot" if turn == "human" else "human")
            edges.append((node, a, nxt))
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return Exploration(seen, edges)


@cache
def classical(problem: Path) -> Exploration:
    return bfs(problem, turn_based=False)


def delivered_facts(atoms: Iterable[str]) -> set[str]:
    return {a for a in atoms if a.startswith("delivered(")}


def can_deliver(ex: Exploration) -> set[Any]:
    """States from which some delivery edge is reachable (backward search)."""
    back: dict[Any, list[Any]] = {}
    frontier = []
    for s, a, t in ex.edges:
        back.setdefault(t, []).append(s)
        if a.name.startswith("deliver("):
            frontier.append(s)
    seen = set(frontier)
    while frontier:
        x = frontier.pop()
        for y in back.get(x, ()):
            if y not in seen:
                seen.add(y)
                frontier.append(y)
    return seen


# --------------------------------------------------------------------------
# Parsing and layout


@pytest.mark.parametrize("problem", [FULL, SMALL], ids=["cramped_room", "small"])
def test_unified_planning_reads_the_files(problem: Path) -> None:
    p = load(problem)
    assert {a.name for a in p.actions} == SCHEMAS
    for a in p.actions:  # every schema is shared through its first parameter
        assert a.parameters[0].type.name == "agent"
    assert {str(o) for o in p.objects(p.user_type("agent"))} == {"robot", "human"}
    assert {str(o) for o in p.objects(p.user_type("num"))} == {"o1", "o2", "o3"}
    assert p.kind.has_forall_effects()


@pytest.mark.parametrize(
    ("problem", "grid", "stations"),
    [
        (FULL, CRAMPED_ROOM, {(2, 0): "pot20", (0, 1): "onion01", (4, 1): "onion41",
                              (1, 3): "dish13", (3, 3): "serve33", (2, 3): "counter23"}),
        (SMALL, SMALL_KITCHEN, {(1, 0): "pot10", (2, 0): "onion20", (0, 2): "dish02",
                                (3, 2): "serve32"}),
    ],
    ids=["cramped_room", "small"],
)
def test_layout(problem: Path, grid: tuple[str, ...], stations: dict[tuple[int, int], str]) -> None:
    if problem == FULL:
        assert (len(grid[0]), len(grid)) == (5, 4)
    want = layout_facts(grid, stations)
    p = load(problem)
    init = initial_atoms(problem)
    assert {str(o) for o in p.objects(p.user_type("cell"))} == want["cells"]
    def pairs(predicate: str) -> set[tuple[str, ...]]:
        head = predicate + "("
        return {tuple(a[len(head):-1].split(", ")) for a in init if a.startswith(head)}

    adjacent, next_to = pairs("adjacent"), pairs("next-to")
    assert adjacent == want["adjacent"]
    assert next_to == want["next_to"]
    for obj, typ in want["types"].items():
        assert p.object(obj).type.name == typ
    station_objects = {str(o) for o in p.objects(p.user_type("station"))}
    assert station_objects == set(want["types"])  # no station beyond the drawn ones
    assert f"at(robot, {want['starts']['robot']})" in init
    assert f"at(human, {want['starts']['human']})" in init


# --------------------------------------------------------------------------
# Scripted play with UP's simulator


def _step(text: str) -> tuple[str, tuple[str, ...]]:
    name, rest = text.split(" ", 1) if " " in text else (text, "")
    return name, tuple(rest.split())


#: Human first, strict alternation: the robot cooks and serves a 3-onion soup,
#: then hands a dish over the counter and the human serves a 2-onion soup.
SCRIPT = [
    ("human", "wait human"), ("robot", "move robot c12 c11"),
    ("human", "wait human"), ("robot", "pick-onion robot c11 onion01"),
    ("human", "wait human"), ("robot", "move robot c11 c21"),
    ("human", "wait human"), ("robot", "put-onion robot c21 pot20 o1"),
    ("human", "wait human"), ("robot", "move robot c21 c11"),
    ("human", "wait human"), ("robot", "pick-onion robot c11 onion01"),
    ("human", "wait human"), ("robot", "move robot c11 c21"),
    ("human", "wait human"), ("robot", "add-onion robot c21 pot20 o1 o2"),
    ("human", "wait human"), ("robot", "move robot c21 c11"),
    ("human", "wait human"), ("robot", "pick-onion robot c11 onion01"),
    ("human", "wait human"), ("robot", "move robot c11 c21"),
    ("human", "wait human"), ("robot", "add-onion robot c21 pot20 o2 o3"),
    ("human", "wait human"), ("robot", "start-cooking robot c21 pot20 o3"),
    ("human", "wait human"), ("robot", "move robot c21 c22"),
    ("human", "wait human"), ("robot", "move robot c22 c12"),
    ("human", "wait human"), ("robot", "take-dish robot c12 dish13"),
    ("human", "wait human"), ("robot", "move robot c12 c22"),
    ("human", "wait human"), ("robot", "move robot c22 c21"),
    ("human", "wait human"), ("robot", "plate-soup robot c21 pot20 o3 soup3"),
    ("human", "wait human"), ("robot", "move robot c21 c22"),
    ("human", "wait human"), ("robot", "move robot c22 c32"),
    ("human", "wait human"), ("robot", "deliver robot c32 serve33 soup3 o3"),
    # the human cooks two onions while the robot fetches a dish for the counter
    ("human", "pick-onion human c31 onion41"), ("robot", "move robot c32 c22"),
    ("human", "move human c31 c21"), ("robot", "move robot c22 c12"),
    ("human", "put-onion human c21 pot20 o1"), ("robot", "take-dish robot c12 dish13"),
    ("human", "move human c21 c31"), ("robot", "move robot c12 c22"),
    ("human", "pick-onion human c31 onion41"), ("robot", "put-down robot c22 counter23 dish"),
    ("human", "move human c31 c21"), ("robot", "move robot c22 c12"),
    ("human", "add-onion human c21 pot20 o1 o2"), ("robot", "wait robot"),
    ("human", "start-cooking human c21 pot20 o2"), ("robot", "wait robot"),
    ("human", "move human c21 c22"), ("robot", "wait robot"),
    ("human", "pick-up human c22 counter23 dish"), ("robot", "wait robot"),
    ("human", "move human c22 c21"), ("robot", "wait robot"),
    ("human", "plate-soup human c21 pot20 o2 soup2"), ("robot", "wait robot"),
    ("human", "move human c21 c31"), ("robot", "wait robot"),
    ("human", "move human c31 c32"), ("robot", "wait robot"),
    ("human", "deliver human c32 serve33 soup2 o2"), ("robot", "wait robot"),
]


def test_scripted_play_serves_a_3_and_a_2_onion_soup() -> None:
    p = load(FULL)
    fluents = [
        f(*combo)
        for f in p.fluents if f.name not in STATIC
        for combo in itertools.product(*[list(p.objects(x.type)) for x in f.signature])
    ]
    observed: list[set[str]] = []
    with SequentialSimulator(p) as sim:
        state = sim.get_initial_state()
        turn = "human"
        for who, text in SCRIPT:
            assert who == turn, "the script alternates, human first"
            name, args = _step(text)
            assert args[0] == who  # the acting agent is the first argument
            params = tuple(p.object(a) for a in args)
            assert sim.is_applicable(state, p.action(name), params), text
            state = sim.apply(state, p.action(name), params)
            observed.append({str(f) for f in fluents if state.get_value(f).is_true()})
            turn = "robot" if turn == "human" else "human"
    deliveries = {i: _step(t)[1][-1] for i, (_, t) in enumerate(SCRIPT) if t.startswith("deliver")}
    assert len(deliveries) == 2
    for i, atoms in enumerate(observed):
        want = {f"delivered({deliveries[i]})"} if i in deliveries else set()
        assert delivered_facts(atoms) == want, SCRIPT[i]
    final = observed[-1]
    assert {"hand-empty(robot)", "hand-empty(human)", "pot-empty(pot20)",
            "counter-empty(counter23)"} <= final
    assert not any(a.startswith("holding(") for a in final)


_FILL_POT = [
    "move robot c12 c11", "pick-onion robot c11 onion01", "move robot c11 c21",
    "put-onion robot c21 pot20 o1", "move robot c21 c11", "pick-onion robot c11 onion01",
    "move robot c11 c21", "add-onion robot c21 pot20 o1 o2", "move robot c21 c11",
    "pick-onion robot c11 onion01", "move robot c11 c21", "add-onion robot c21 pot20 o2 o3",
]


@pytest.mark.parametrize(
    ("setup", "blocked"),
    [
        # two agents never share a cell
        (["move human c31 c21", "move robot c12 c22"], ["move robot c22 c21"]),
        # an empty pot cannot be started, plating needs a ready pot
        ([], ["start-cooking robot c21 pot20 o1"]),
        (["take-dish robot c12 dish13", "move robot c12 c11", "move robot c11 c21"],
         ["plate-soup robot c21 pot20 o1 soup1"]),
        # a pot takes three onions at most; starting it needs empty hands
        ([*_FILL_POT, "move robot c21 c11", "pick-onion robot c11 onion01", "move robot c11 c21"],
         ["add-onion robot c21 pot20 o3 o1", "add-onion robot c21 pot20 o3 o3",
          "put-onion robot c21 pot20 o1", "start-cooking robot c21 pot20 o3"]),
        # a started pot takes no more onions
        ([*_FILL_POT[:8], "start-cooking robot c21 pot20 o2", "move robot c21 c11",
          "pick-onion robot c11 onion01", "move robot c11 c21"],
         ["add-onion robot c21 pot20 o2 o3", "put-onion robot c21 pot20 o1"]),
        # the counter holds one item; full hands pick nothing up
        (["take-dish robot c12 dish13", "move robot c12 c22", "put-down robot c22 counter23 dish",
          "move robot c22 c12", "take-dish robot c12 dish13", "move robot c12 c22"],
         ["put-down robot c22 counter23 dish", "pick-up robot c22 counter23 dish"]),
        # stations work only from a neighbouring floor cell
        (["take-dish robot c12 dish13", "move robot c12 c22", "put-down robot c22 counter23 dish",
          "take-dish robot c22 dish13"], []),
    ],
    ids=["one-agent-per-cell", "start-empty-pot", "plate-unready-pot", "pot-capacity",
         "started-pot", "counter-full", "dish-out-of-reach"],
)
def test_rules_that_block_actions(setup: list[str], blocked: list[str]) -> None:
    p = load(FULL)
    with SequentialSimulator(p) as sim:
        state = sim.get_initial_state()
        *done, last_setup = setup or [""]
        for text in done:
            name, args = _step(text)
            state = sim.apply(state, p.action(name), tuple(p.object(a) for a in args))
        if not blocked:  # the last setup step itself must be blocked
            blocked = [last_setup]
        elif last_setup:
            name, args = _step(last_setup)
            state = sim.apply(state, p.action(name), tuple(p.object(a) for a in args))
        for text in blocked:
            name, args = _step(text)
            params = tuple(p.object(a) for a in args)
            assert not sim.is_applicable(state, p.action(name), params), text


def test_pot_capacity_and_start_rules() -> None:
    actions = ground(FULL)
    names = {a.name for a in actions}
    # onion counts chain o1 -> o2 -> o3; nothing goes beyond three
    assert {n for n in names if n.startswith("add-onion(")} == {
        f"add-onion({a}, c21, pot20, {k}, {k2})"
        for a in ("robot", "human") for k, k2 in (("o1", "o2"), ("o2", "o3"))
    }
    start = next(a for a in actions if a.name == "start-cooking(human, c21, pot20, o2)")
    assert {"hand-empty(human)", "pot-onions(pot20, o2)", "at(human, c21)"} <= start.pre
    assert start.add == {"pot-ready(pot20, o2)"}


# --------------------------------------------------------------------------
# The BFS helper agrees with UP's simulator


@pytest.mark.parametrize("problem", [SMALL, FULL], ids=["small", "cramped_room"])
def test_ground_semantics_match_the_simulator(problem: Path) -> None:
    p = load(problem)
    actions = ground(problem)
    fluents = [
        f(*combo)
        for f in p.fluents if f.name not in STATIC
        for combo in itertools.product(*[list(p.objects(x.type)) for x in f.signature])
    ]
    static = {a for a in initial_atoms(problem) if a.split("(")[0] in STATIC}
    rng = random.Random(5)
    mine = initial_atoms(problem)
    with SequentialSimulator(p) as sim:
        state = sim.get_initial_state()
        for _ in range(60):
            sim_applicable = sorted(
                f"{a.name}({', '.join(str(x) for x in params)})"
                for a, params in sim.get_applicable_actions(state)
            )
            options = successors(actions, mine)
            assert sorted(a.name for a, _ in options) == sim_applicable
            action, mine = rng.choice(options)
            name, args = action.name[:-1].split("(")
            state = sim.apply(state, p.action(name), tuple(p.object(x) for x in args.split(", ")))
            sim_atoms = {str(f) for f in fluents if state.get_value(f).is_true()}
            assert mine == frozenset(sim_atoms) | static


# --------------------------------------------------------------------------
# Reachable states


def test_small_variant_state_counts() -> None:
    want = expected_counts(floor_cells=4, counter=False)
    assert want["classical"] == 2808  # the arithmetic of expected_counts, done by hand
    ex = classical(SMALL)
    assert len(ex.states) == want["classical"]
    assert sum(1 for s in ex.states if delivered_facts(s)) == want["delivered_states"]
    assert len(bfs(SMALL, turn_based=True).states) == want["turn_based"] == 5184


def test_cramped_room_state_counts() -> None:
    want = expected_counts(floor_cells=6, counter=True)
    # docs/architecture.md §9: the authors' cramped_room model with one shared counter
    assert want["turn_based"] == 79_380
    ex = classical(FULL)
    assert len(ex.states) == want["classical"] == 42_120


@pytest.mark.parametrize("problem", [SMALL, FULL], ids=["small", "cramped_room"])
def test_delivered_holds_exactly_after_a_delivery(problem: Path) -> None:
    ex = classical(problem)
    for _, action, target in ex.edges:
        if action.name.startswith("deliver("):
            k = action.name[:-1].split(", ")[-1]
            assert delivered_facts(target) == {f"delivered({k})"}
        else:
            assert not delivered_facts(target), action.name


@pytest.mark.parametrize(
    ("problem", "cells", "counter"), [(SMALL, 4, False), (FULL, 6, True)],
    ids=["small", "cramped_room"],
)
def test_every_soup_is_deliverable_by_both_and_only_traps_are_stuck(
    problem: Path, cells: int, counter: bool
) -> None:
    ex = classical(problem)
    served = {(a.agent, a.name[:-1].split(", ")[-1]) for _, a, _ in ex.edges
              if a.name.startswith("deliver(")}
    assert served == {(who, k) for who in ("robot", "human") for k in ("o1", "o2", "o3")}
    # wait is always applicable: no state lacks a successor
    sources = {s for s, _, _ in ex.edges}
    assert sources == ex.states
    live = can_deliver(ex)
    assert len(ex.states) - len(live) == expected_counts(cells, counter)["traps"]
    assert initial_atoms(problem) in live


# --------------------------------------------------------------------------
# hrli's own front end and grounder


def _hrli() -> Any:
    from hrli.compiler import ground as g
    from hrli.compiler import pddl, task

    return g, pddl, task


@pytest.mark.parametrize(
    ("problem", "cells", "counter"), [(SMALL, 4, False), (FULL, 6, True)],
    ids=["small", "cramped_room"],
)
def test_hrli_grounder_counts(problem: Path, cells: int, counter: bool) -> None:
    g, pddl, task = _hrli()
    want = expected_counts(cells, counter)
    domain, prob = pddl.load_pddl(str(DOMAIN), str(problem))
    graph = g.explore_classical(domain, prob)
    assert graph.n_states == want["classical"]
    assert graph.dead_ends == 0
    ground_actions = len(ground(problem))
    assert graph.ground_actions == ground_actions
    propositions = {"identical": {"delivered(o3)"},
                    "incompatible": {"delivered(o3)", "delivered(o2)"},
                    "compatible": {"delivered(o1)", "delivered(o2)", "delivered(o3)"}}
    for name in TASKS:
        t = task.load_task(str(DIR / f"task-{name}.ltl"), domain, prob)
        sg = g.build_state_graph(domain, prob, t)
        assert sg.n_states == want["turn_based"]
        assert set(sg.propositions) == propositions[name]
        assert sg.dead_ends == 0
        # each delivered(k) label: exactly the delivered states of that k
        for p_index, prop in enumerate(sg.propositions):
            assert int(sg.labels[:, p_index].sum()) == want["delivered_states"] // 3, prop


def test_hrli_turn_based_graph_matches_up() -> None:
    g, pddl, task = _hrli()
    domain, prob = pddl.load_pddl(str(DOMAIN), str(SMALL))
    t = task.load_task(str(DIR / "task-compatible.ltl"), domain, prob)
    sg = g.build_state_graph(domain, prob, t)
    ex = bfs(SMALL, turn_based=True)
    assert sg.n_states == len(ex.states)
    assert sg.n_edges == len(ex.edges)
