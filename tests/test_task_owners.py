"""Ownership of ground actions (docs/architecture.md §3): schemas, patterns, MA-PDDL agents."""

from __future__ import annotations

import pytest
from conftest import OVERCOOKED, ROOT
from task_fixtures import gridworld, ma_pddl, shared_schema

from hrli.compiler.model import TRUE, Action, AndEffect, OwnershipRule, TypedName
from hrli.compiler.ownership import ground_parameters, owner_of
from hrli.compiler.pddl import load_pddl
from hrli.compiler.task import parse_task, parse_task_syntax
from hrli.errors import TaskError


def test_whole_schemas() -> None:
    domain, problem = gridworld()
    task = parse_task((ROOT / "domains/gridworld/task.ltl").read_text(), "<t>", domain, problem)
    assert owner_of(task, "place-blue", ("c11",)) == "robot"
    assert owner_of(task, "remove-blue", ("c33",)) == "robot"
    assert owner_of(task, "place-red", ("c11",)) == "human"
    assert owner_of(task, "remove-red", ("c22",)) == "human"
    assert owner_of(task, "no-such-action", ("c22",)) is None


SHARED = (
    "players robot: move(robot, ...) wait(robot)\n"
    "players human: move(human, _, _) wait(human)\n"
    "robot: G F at(robot, k2)\n"
)


def test_patterns() -> None:
    domain, problem = shared_schema()
    task = parse_task(SHARED, "<t>", domain, problem)
    assert owner_of(task, "move", ("robot", "k1", "k2")) == "robot"
    assert owner_of(task, "move", ("human", "k2", "k1")) == "human"
    assert owner_of(task, "wait", ("robot",)) == "robot"
    assert owner_of(task, "wait", ("human",)) == "human"
    # the arity must fit a pattern without `...`
    assert owner_of(task, "move", ("human", "k2")) is None
    assert owner_of(task, "move", ("robot", "k1", "k1")) == "robot"


def test_gap_between_patterns_is_left_to_the_grounder() -> None:
    domain, problem = shared_schema()
    problem = type(problem)(
        problem.name, problem.domain_name, objects=problem.objects + (TypedName("dog", ("agent",)),)
    )
    task = parse_task(SHARED, "<t>", domain, problem)  # no schema-level error
    assert owner_of(task, "move", ("dog", "k1", "k2")) is None
    assert owner_of(task, "wait", ("dog",)) is None


def test_ground_conflict_raises_with_both_positions() -> None:
    # An unchecked task can hold overlapping rules; owner_of reports them.
    task = parse_task_syntax(
        "players robot: move(robot, ...)\nplayers human: move(_, k1, ...)\nrobot: a\n", "<t>"
    )
    assert owner_of(task, "move", ("robot", "k2", "k1")) == "robot"
    with pytest.raises(TaskError) as info:
        owner_of(task, "move", ("robot", "k1", "k2"))
    err = info.value
    assert "(move robot k1 k2) is owned by both players" in err.message
    assert err.pos is not None and (err.pos.line, err.pos.column) == (1, 16)
    assert err.hint is not None and "<t>:2:16" in err.hint


def test_ma_pddl_agents() -> None:
    domain, problem = ma_pddl()
    step = domain.action("step")
    assert step is not None
    assert [p.name for p in ground_parameters(step)] == ["?a", "?to"]
    task = parse_task(
        "players robot: r1 ring\nplayers human: h1\nrobot: G F at(r1, k1)\n", "<t>", domain, problem
    )
    assert owner_of(task, "step", ("r1", "k1")) == "robot"
    assert owner_of(task, "step", ("h1", "k2")) == "human"
    # the agent object called `human` belongs to the human without being listed
    assert owner_of(task, "step", ("human", "k2")) == "human"
    assert owner_of(task, "ring", ()) == "robot"
    # agent entries become patterns at the agent's position
    assert OwnershipRule("step", ("r1",), True) in task.players.robot


def test_agent_that_is_also_a_parameter() -> None:
    domain, problem = ma_pddl()
    act = Action(
        "push",
        (TypedName("?to", ("cell",)), TypedName("?a", ("agent",))),
        TRUE,
        AndEffect(()),
        agent=TypedName("?a", ("agent",)),
    )
    domain = type(domain)(
        domain.name,
        domain.requirements,
        domain.types,
        (),
        domain.predicates,
        (),
        domain.actions + (act,),
    )
    assert [p.name for p in ground_parameters(act)] == ["?to", "?a"]
    task = parse_task(
        "players robot: r1 ring\nplayers human: h1\nrobot: G F at(r1, k1)\n", "<t>", domain, problem
    )
    assert owner_of(task, "push", ("k1", "r1")) == "robot"
    assert owner_of(task, "push", ("k1", "h1")) == "human"


def test_agent_entry_needs_an_agent_domain() -> None:
    domain, problem = shared_schema()
    with pytest.raises(TaskError, match="unknown action schema `robot2`"):
        parse_task(
            "players robot: robot2 move wait\nrobot: G F at(robot, k1)\n", "<t>", domain, problem
        )


def test_overcooked_patterns() -> None:
    folder = OVERCOOKED
    domain, problem = load_pddl(
        str(folder / "domain.pddl"), str(folder / "problem-small.pddl")
    )
    schemas = sorted(a.name for a in domain.actions)
    text = (
        "players robot: " + " ".join(f"{s}(robot, ...)" for s in schemas) + "\n"
        "players human: " + " ".join(f"{s}(human, ...)" for s in schemas) + "\n"
        "robot: G F hand-empty(robot)\n"
    )
    task = parse_task(text, "<t>", domain, problem)
    assert owner_of(task, "wait", ("robot",)) == "robot"
    assert owner_of(task, "wait", ("human",)) == "human"
    # a whole schema on the other side overlaps every pattern
    with pytest.raises(TaskError, match="owned by both players"):
        parse_task(text.replace("players human: ", "players human: move "), "<t>", domain, problem)


def test_docs_overcooked_example() -> None:
    folder = OVERCOOKED
    doc = (ROOT / "docs" / "task-language.md").read_text()
    section = doc[doc.index("## 8. More examples") :]
    example = section.split("```")[1]
    domain, problem = load_pddl(
        str(folder / "domain.pddl"), str(folder / "problem-small.pddl")
    )
    task = parse_task(example, "<doc>", domain, problem)
    assert task.first == "robot"
    assert owner_of(task, "deliver", ("human", "c11", "serve32", "soup1", "n1")) == "human"
