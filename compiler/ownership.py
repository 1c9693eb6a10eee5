"""Ownership of ground actions: the partition A = A_r ⊎ A_h (Section II-A).

A task's ``players`` lines give action schemas, argument patterns or MA-PDDL
agents to a player (``docs/task-language.md``); the checker turns them into
:class:`OwnershipRule` values.  This module matches ground actions against
those rules: :func:`owner_of` for one ground action, :func:`rules_overlap`
for the schema-level check that no type-correct ground action is owned by
both players.
"""

from __future__ import annotations

from hrli.compiler.model import Action, OwnershipRule, Task, TypedName, ground_atom
from hrli.errors import SourcePos, TaskError

__all__ = [
    "PLAYERS",
    "agent_index",
    "common_instance",
    "ground_parameters",
    "owner_of",
    "rules_overlap",
]

#: The two players, robot first: the order of ``players`` rules and of reports.
PLAYERS = ("robot", "human")


def ground_parameters(action: Action) -> tuple[TypedName, ...]:
    """The argument positions of a ground action of ``action``.

    MA-PDDL's ``:agent ?a - t`` clause (Kovacs 2012) names the acting agent
    outside ``:parameters``.  hrli's convention (docs/task-language.md): the
    agent is the *first* argument of every ground action of such a schema,
    followed by the ``:parameters`` in order — unless ``?a`` is also listed in
    ``:parameters``, in which case it is not repeated.  Ownership patterns and
    :func:`owner_of` count argument positions in this tuple.
    """
    if action.agent is None or any(p.name == action.agent.name for p in action.params):
        return action.params
    return (action.agent, *action.params)


def agent_index(action: Action) -> int | None:
    """Position of the ``:agent`` argument in :func:`ground_parameters`, if any."""
    if action.agent is None:
        return None
    for i, p in enumerate(ground_parameters(action)):
        if p.name == action.agent.name:
            return i
    return None  # pragma: no cover - ground_parameters always holds the agent



def _matches(rule: OwnershipRule, action_name: str, args: tuple[str, ...]) -> bool:
    if rule.schema != action_name:
        return False
    if rule.pattern is None:
        return True
    n = len(rule.pattern)
    if len(args) < n or (len(args) > n and not rule.rest):
        return False
    return all(p == "_" or p == a for p, a in zip(rule.pattern, args[:n], strict=True))


def owner_of(task: Task, action_name: str, args: tuple[str, ...]) -> str | None:
    """The player owning ground action ``action_name(args)``, ``None`` if nobody.

    ``args`` are the ground arguments in :func:`ground_parameters` order.
    A ground action matched by rules of both players raises
    :class:`TaskError` at the robot's rule (docs/architecture.md §3: owned by both is an
    error); owned by neither returns ``None`` for the caller to report.
    """
    found: dict[str, OwnershipRule] = {}
    for player in PLAYERS:
        for rule in getattr(task.players, player):
            if _matches(rule, action_name, args):
                found.setdefault(player, rule)
                break
    if len(found) == 2:
        shown = ground_atom(action_name, args)
        raise TaskError(
            f"ground action {shown} is owned by both players",
            found["robot"].pos,
            hint=f"the human's entry at {found['human'].pos} also matches it",
        )
    return next(iter(found), None)


def _order(pos: SourcePos) -> tuple[int, int]:
    return (pos.line, pos.column)


def _entry(rule: OwnershipRule, i: int) -> str:
    if rule.pattern is None or i >= len(rule.pattern):
        return "_"
    return rule.pattern[i]


def rules_overlap(a: OwnershipRule, b: OwnershipRule, arity: int) -> bool:
    """Whether some ground action with ``arity`` arguments matches both rules (positions past a
    ``...`` are ``_``).
    """
    return all(_entry(a, i) == "_" or _entry(b, i) in ("_", _entry(a, i)) for i in range(arity))


def common_instance(a: OwnershipRule, b: OwnershipRule, arity: int) -> tuple[str, ...]:
    """The most specific pattern matched by both rules (their entries merged, ``_`` where both are
    ``_``).
    """
    return tuple(_entry(a, i) if _entry(a, i) != "_" else _entry(b, i) for i in range(arity))
