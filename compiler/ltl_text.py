"""The one printer of task LTL formulas in Spot's syntax.

The automaton stage hands Spot the robot's formula with every proposition
renamed to a fresh name (``p0``, ``p1``, …), so that no user name can clash
with Spot's operators (``docs/architecture.md``); tests print the same
formula with quoted canonical names to compare it with Spot's own parse of
the source text.  Both go through :func:`to_spot`.
"""

from __future__ import annotations

from collections.abc import Mapping

from hrli.compiler.model import LTL, LBinary, LConst, LProp, LUnary, TAtom
from hrli.compiler.task_query import proposition_name
from hrli.errors import InternalError

__all__ = ["to_spot"]


def to_spot(formula: LTL, rename: Mapping[str, str] | None = None) -> str:
    """Print an LTL formula in Spot's syntax, fully parenthesised.

    A leaf is printed as ``rename[canonical name]`` when ``rename`` is given,
    otherwise as its canonical name in double quotes (Spot's quoted
    propositions).  Constants are Spot's ``1`` and ``0``.
    """
    if isinstance(formula, LConst):
        return "1" if formula.value else "0"
    if isinstance(formula, LProp):
        if not isinstance(formula.formula, TAtom):
            raise InternalError(f"LTL leaf is not an atom: {formula.formula!r}")
        name = proposition_name(formula.formula)
        return rename[name] if rename is not None else f'"{name}"'
    if isinstance(formula, LUnary):
        return f"{formula.op}({to_spot(formula.arg, rename)})"
    if isinstance(formula, LBinary):
        return f"({to_spot(formula.left, rename)}) {formula.op} ({to_spot(formula.right, rename)})"
    raise InternalError(f"unknown LTL node {formula!r}")
