"""The reference semantics of state formulas, clear rather than fast.

:func:`evaluate` decides a task's state formula in one state by walking the
formula; it binds definition parameters in an environment instead of
substituting them, so it shares no code with
:func:`hrli.compiler.task_query.expand` and the grounder's compiled labels,
and tests use it as their oracle.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Set

from hrli.compiler.model import (
    Task,
    TAtom,
    TBinary,
    TConst,
    TCount,
    TEquals,
    TFormula,
    TNot,
    TQuantifier,
    ground_atom,
)

__all__ = ["evaluate"]


def _compare(value: int, op: str, bound: int) -> bool:
    if op == "<":
        return value < bound
    if op == "<=":
        return value <= bound
    if op in ("=", "=="):
        return value == bound
    if op == "!=":
        return value != bound
    if op == ">=":
        return value >= bound
    if op == ">":
        return value > bound
    raise ValueError(f"unknown comparison {op!r}")


def evaluate(
    formula: TFormula,
    true_atoms: Set[str],
    objects: Mapping[str, tuple[str, ...]],
    task: Task,
    env: Mapping[str, str] | None = None,
) -> bool:
    """Reference semantics of a state formula in one state (clear, not fast).

    ``true_atoms`` are the ground atoms true in the state in PDDL syntax
    (``"(blue c11)"``), derived predicates included (the caller computes
    them); ``objects`` maps each type to its objects (as
    :func:`hrli.compiler.model.objects_by_type` does).  Defined names are
    evaluated by binding their parameters in an environment, not by
    substitution, so this shares no code with :func:`expand` and can serve
    as its oracle.
    """
    bound: Mapping[str, str] = env or {}

    def value(name: str) -> str:
        return bound.get(name, name)

    if isinstance(formula, TConst):
        return formula.value
    if isinstance(formula, TAtom):
        args = tuple(value(a) for a in formula.args)
        d = task.definition(formula.name)
        if d is not None:
            return evaluate(
                d.body, true_atoms, objects, task, dict(zip(d.params, args, strict=True))
            )
        return ground_atom(formula.name, args) in true_atoms
    if isinstance(formula, TEquals):
        return (value(formula.left) == value(formula.right)) != formula.negated
    if isinstance(formula, TNot):
        return not evaluate(formula.arg, true_atoms, objects, task, bound)
    if isinstance(formula, TBinary):
        left = evaluate(formula.left, true_atoms, objects, task, bound)
        right = evaluate(formula.right, true_atoms, objects, task, bound)
        if formula.op == "&":
            return left and right
        if formula.op == "|":
            return left or right
        if formula.op == "->":
            return (not left) or right
        if formula.op == "<->":
            return left == right
        if formula.op == "xor":
            return left != right
        raise ValueError(f"unknown connective {formula.op!r}")
    if isinstance(formula, TQuantifier):
        domain = objects.get(formula.type, ())
        results = (
            evaluate(
                formula.body,
                true_atoms,
                objects,
                task,
                {**bound, **dict(zip(formula.variables, combo, strict=True))},
            )
            for combo in itertools.product(domain, repeat=len(formula.variables))
        )
        return all(results) if formula.kind == "forall" else any(results)
    if isinstance(formula, TCount):
        n = sum(
            evaluate(formula.body, true_atoms, objects, task, {**bound, formula.variable: obj})
            for obj in objects.get(formula.type, ())
        )
        return _compare(n, formula.op, formula.bound)
    raise TypeError(f"not a state formula: {formula!r}")
