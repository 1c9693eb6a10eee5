"""The labelling function L: S → 2^AP, vectorised over all states.

Each task proposition is a state formula of the task language (docs/architecture.md §4:
connectives, ``forall``/``exists`` over the objects of a type, ``count``,
equality, uses of ``define``d names, domain predicates including derived
ones).  It is compiled once into a small expression whose leaves are nodes
of the grounder's formula DAG (:mod:`hrli.compiler.ground_formula`): static
atoms become constants, fluent atoms bit tests, derived atoms the stratified
fixpoint's values.  Quantifiers are expanded over the object set;
``count x in T: φ op k`` stays a sum of Boolean columns compared with ``k``,
so it is never blown up into a threshold formula.  The expression is then
evaluated on batches of state rows with numpy, the paper's L (Section II-A).
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hrli.compiler import model as m
from hrli.compiler.explore import BatchEval, Compiled
from hrli.compiler.ground_formula import FALSE, TRUE
from hrli.errors import TaskError

BoolArray = npt.NDArray[np.bool_]

_COMPARE: dict[str, Callable[[Any, Any], Any]] = {
    "<": operator.lt,
    "<=": operator.le,
    "=": operator.eq,
    "==": operator.eq,
    "!=": operator.ne,
    ">=": operator.ge,
    ">": operator.gt,
}


@dataclass(frozen=True, slots=True)
class _Node:
    node: int  # a node of the formula DAG


@dataclass(frozen=True, slots=True)
class _Junction:
    op: str  # "and" | "or" | "xor" | "iff"
    parts: tuple[LExpr, ...]


@dataclass(frozen=True, slots=True)
class _Not:
    arg: LExpr


@dataclass(frozen=True, slots=True)
class _Count:
    parts: tuple[LExpr, ...]
    op: str
    bound: int


LExpr = _Node | _Junction | _Not | _Count


class LabelCompiler:
    """Compiles task state formulas against a grounded task."""

    def __init__(self, compiled: Compiled, domain: m.Domain, task: m.Task | None) -> None:
        self.c = compiled
        self.task = task
        gt = compiled.task
        self.objects: Mapping[str, tuple[str, ...]] = gt.objects
        self.static = gt.normalized.static
        self.derived_preds = gt.normalized.derived
        self.predicates = {p.name: p for p in domain.predicates}
        self.static_true = gt.static_true
        # A definition used many times (or by a chain of definitions) is
        # compiled once per argument tuple and shared: without this, each use
        # re-expands its body, and ``d_i := d_{i-1} & d_{i-1}`` doubles at
        # every step.  The expression is then a DAG; :func:`evaluate` visits
        # each shared node once.
        self.definitions = {d.name: d for d in (task.definitions if task is not None else ())}
        self.expanded: dict[tuple[str, tuple[str, ...]], LExpr] = {}
        self.memo: dict[tuple[int, tuple[tuple[str, str], ...]], tuple[m.TFormula, LExpr]] = {}

    def compile(self, f: m.TFormula, env: Mapping[str, str] | None = None,
                depth: int = 0) -> LExpr:
        """Compile the state formula ``f`` (under the variable binding ``env``) into a label
        expression over state bits.
        """
        env = env or {}
        # Expanded definitions are shared subformulas (a DAG): compile each
        # (subformula, variable binding) once.
        memo_key = (id(f), tuple(sorted(env.items())))
        cached = self.memo.get(memo_key)
        if cached is not None:
            return cached[1]
        result = self._compile(f, env, depth)
        self.memo[memo_key] = (f, result)  # f kept alive: its id stays unique
        return result

    def _compile(self, f: m.TFormula, env: Mapping[str, str], depth: int) -> LExpr:
        if depth > 200:
            raise TaskError("definitions nest too deeply (a definition uses itself?)",
                            _pos(f))
        table = self.c.formulas
        if isinstance(f, m.TConst):
            return _Node(TRUE if f.value else FALSE)
        if isinstance(f, m.TEquals):
            left = env.get(f.left, f.left)
            right = env.get(f.right, f.right)
            return _Node(TRUE if (left == right) != f.negated else FALSE)
        if isinstance(f, m.TNot):
            return _Not(self.compile(f.arg, env, depth))
        if isinstance(f, m.TBinary):
            a = self.compile(f.left, env, depth)
            b = self.compile(f.right, env, depth)
            if f.op == "&":
                return _Junction("and", (a, b))
            if f.op == "|":
                return _Junction("or", (a, b))
            if f.op == "->":
                return _Junction("or", (_Not(a), b))
            if f.op == "<->":
                return _Junction("iff", (a, b))
            if f.op == "xor":
                return _Junction("xor", (a, b))
            raise TaskError(f"unknown connective {f.op!r}", _pos(f))
        if isinstance(f, m.TQuantifier):
            parts = [self.compile(f.body, inner, depth)
                     for inner in self._bindings(f.variables, f.type, env, f)]
            return _Junction("and" if f.kind == "forall" else "or", tuple(parts))
        if isinstance(f, m.TCount):
            if f.op not in _COMPARE:
                raise TaskError(f"unknown comparison {f.op!r}", _pos(f))
            parts = [self.compile(f.body, inner, depth)
                     for inner in self._bindings((f.variable,), f.type, env, f)]
            return _Count(tuple(parts), f.op, f.bound)
        if isinstance(f, m.TAtom):
            args = tuple(env.get(a, a) for a in f.args)
            definition = self.definitions.get(f.name)
            if definition is not None:
                if len(definition.params) != len(args):
                    raise TaskError(
                        f"{f.name} takes {len(definition.params)} argument(s), "
                        f"got {len(args)}", _pos(f))
                key = (f.name, args)
                if key not in self.expanded:
                    inner = dict(zip(definition.params, args, strict=True))
                    self.expanded[key] = self.compile(definition.body, inner, depth + 1)
                return self.expanded[key]
            if f.name not in self.predicates:
                raise TaskError(f"unknown proposition or predicate {f.name!r}", _pos(f))
            if f.name in self.static:
                return _Node(TRUE if (f.name, args) in self.static_true else FALSE)
            atom = self.c.task.atoms.ids.get((f.name, args))
            if atom is None or (atom not in self.c.bit_of and atom not in self.c.derived_col):
                return _Node(FALSE)  # never reachable: false in every state
            return _Node(table.lit(atom))
        raise TypeError(f"not a state formula: {f!r}")

    def _bindings(self, variables: tuple[str, ...], type_name: str,
                  env: Mapping[str, str], f: m.TFormula) -> list[dict[str, str]]:
        if type_name not in self.objects:
            raise TaskError(f"unknown type {type_name!r}", _pos(f))
        out = [dict(env)]
        for v in variables:
            out = [{**b, v: o} for b in out for o in self.objects[type_name]]
        return out


def _pos(f: m.TFormula) -> m.SourcePos | None:
    return f.pos if f.pos.line else None


def evaluate(
    expr: LExpr, ev: BatchEval, memo: dict[int, BoolArray] | None = None
) -> BoolArray:
    """The value of a compiled proposition on every row of ``ev``'s batch.

    ``memo`` (by node identity) keeps the value of every node already
    evaluated on this batch, so a shared definition costs once.  Values in it
    are never modified in place.
    """
    if memo is None:
        memo = {}
    key = id(expr)
    if key in memo:
        return memo[key]
    if isinstance(expr, _Node):
        value = ev.value(expr.node)
    elif isinstance(expr, _Not):
        value = ~evaluate(expr.arg, ev, memo)
    elif isinstance(expr, _Count):
        total = np.zeros(ev.n, dtype=np.int64)
        for p in expr.parts:
            total += evaluate(p, ev, memo)
        value = np.asarray(_COMPARE[expr.op](total, expr.bound), dtype=bool)
    else:
        value = _junction(expr, [evaluate(p, ev, memo) for p in expr.parts], ev.n)
    memo[key] = value
    return value


def _junction(expr: _Junction, values: list[BoolArray], n: int) -> BoolArray:
    if not values:
        return np.full(n, expr.op == "and", dtype=bool)
    out = values[0].copy()
    for v in values[1:]:
        if expr.op == "and":
            out &= v
        elif expr.op == "or":
            out |= v
        elif expr.op == "xor":
            out ^= v
        else:  # iff
            out = out == v
    return out


def label_states(
    compiled: Compiled,
    bits: npt.NDArray[np.uint64],
    expressions: list[LExpr],
    batch: int = 65536,
) -> BoolArray:
    """``labels[s, k]``: proposition ``k`` in state ``s`` (rows of ``bits``)."""
    n = len(bits)
    labels = np.zeros((n, len(expressions)), dtype=bool)
    for lo in range(0, n, batch):
        ev = BatchEval(compiled, bits[lo : lo + batch])
        memo: dict[int, BoolArray] = {}  # shared definitions, once per batch
        for k, expr in enumerate(expressions):
            labels[lo : lo + batch, k] = evaluate(expr, ev, memo)
    return labels
