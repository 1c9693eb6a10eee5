"""Queries on a checked task: its propositions and their state formulas.

Every distinct atom that occurs as a leaf of an LTL formula is one
proposition of AP (Section II-A of the paper); its value in a domain state
is the state formula behind it, definitions expanded (:func:`expand`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping

from hrli.compiler.model import (
    LTL,
    LBinary,
    LProp,
    LUnary,
    Task,
    TAtom,
    TBinary,
    TCount,
    TEquals,
    TFormula,
    TNot,
    TQuantifier,
)

__all__ = ["expand", "proposition_name", "propositions"]


def proposition_name(atom: TAtom) -> str:
    """Canonical proposition name: ``adj``, ``blue(c11)``, ``neighbour(c11,c12)``."""
    return f"{atom.name}({','.join(atom.args)})" if atom.args else atom.name


def propositions(task: Task) -> tuple[tuple[str, TAtom], ...]:
    """The task's propositions AP: distinct LTL leaves, robot formula first.

    Each entry is ``(canonical name, atom)`` in order of first occurrence
    (left to right in the robot's formula, then the human's).  These are the
    propositions of the labelling function L of Section II-A; the automaton
    stage renames them to fresh Spot names.
    """
    seen: dict[str, TAtom] = {}

    def walk(f: LTL) -> None:
        if isinstance(f, LProp):
            assert isinstance(f.formula, TAtom)
            seen.setdefault(proposition_name(f.formula), f.formula)
        elif isinstance(f, LUnary):
            walk(f.arg)
        elif isinstance(f, LBinary):
            walk(f.left)
            walk(f.right)

    for formula in (task.robot, task.human):
        if formula is not None:
            walk(formula)
    return tuple(seen.items())


def _substitute(f: TFormula, mapping: Mapping[str, str], fresh: Callable[[str], str]) -> TFormula:
    """Replace free names by ``mapping``, renaming binders that would capture."""
    if not mapping:
        return f
    if isinstance(f, TAtom):
        return TAtom(f.name, tuple(mapping.get(a, a) for a in f.args), f.pos)
    if isinstance(f, TEquals):
        return TEquals(mapping.get(f.left, f.left), mapping.get(f.right, f.right), f.negated, f.pos)
    if isinstance(f, TNot):
        return TNot(_substitute(f.arg, mapping, fresh), f.pos)
    if isinstance(f, TBinary):
        return TBinary(
            f.op, _substitute(f.left, mapping, fresh), _substitute(f.right, mapping, fresh), f.pos
        )
    if isinstance(f, (TQuantifier, TCount)):
        variables = f.variables if isinstance(f, TQuantifier) else (f.variable,)
        inner = {k: v for k, v in mapping.items() if k not in variables}
        image = set(inner.values())
        renamed: list[str] = []
        for v in variables:
            if v in image:  # the substituted name would be captured by this binder
                new = fresh(v)
                inner[v] = new
                renamed.append(new)
            else:
                renamed.append(v)
        body = _substitute(f.body, inner, fresh)
        if isinstance(f, TQuantifier):
            return TQuantifier(f.kind, tuple(renamed), f.type, body, f.pos)
        return TCount(renamed[0], f.type, body, f.op, f.bound, f.pos)
    return f


def expand(atom: TAtom | TFormula, task: Task) -> TFormula:
    """The state formula behind a proposition, definitions expanded.

    A use ``d(a1, …, an)`` of ``define d(x1, …, xn) := φ`` becomes φ with
    each ``xi`` replaced by ``ai`` (capture-avoiding: a bound variable that
    would capture an argument is renamed ``v'1``, a name no user can write),
    recursively; predicates and derived predicates stay atoms.  Quantifiers
    and counts are kept: the grounder evaluates them over the objects of
    their type.  Positions point into the definitions.  Subformulas of the
    result are shared between the uses of one definition (a DAG).
    """
    counter = itertools.count(1)
    definitions = {d.name: d for d in task.definitions}
    # One expansion per (definition, arguments), shared by every use: the
    # result is a DAG, so a chain d_i := d_{i-1} & d_{i-1} stays linear in
    # size instead of doubling at each step (formulas are immutable).
    expanded: dict[tuple[str, tuple[str, ...]], TFormula] = {}

    def fresh(v: str) -> str:
        return f"{v}'{next(counter)}"

    def go(f: TFormula) -> TFormula:
        if isinstance(f, TAtom):
            d = definitions.get(f.name)
            if d is None:
                return f
            key = (f.name, f.args)
            if key not in expanded:
                mapping = dict(zip(d.params, f.args, strict=True))
                expanded[key] = go(_substitute(d.body, mapping, fresh))
            return expanded[key]
        if isinstance(f, TNot):
            return TNot(go(f.arg), f.pos)
        if isinstance(f, TBinary):
            return TBinary(f.op, go(f.left), go(f.right), f.pos)
        if isinstance(f, TQuantifier):
            return TQuantifier(f.kind, f.variables, f.type, go(f.body), f.pos)
        if isinstance(f, TCount):
            return TCount(f.variable, f.type, go(f.body), f.op, f.bound, f.pos)
        return f

    return go(atom)
