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
from hrli.compiler.ground_formula import FALSE, LIT, TRUE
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


class _Program:
    """The compiled propositions as one hash-consed DAG of vectorised operations.

    Lowering folds the constants (static atoms, equalities, quantifier
    bindings that make a part true or false), flattens nested junctions and
    interns equal operations, so the 625 bindings of ``forall a, b in cell``
    on a 5×5 grid leave one operation per neighbouring pair and the
    definitions they share are one operation each.  An operation is
    ``("node", n)`` (formula-DAG node ``n``, evaluated by
    :class:`~hrli.compiler.explore.BatchEval`), ``("const", v)``,
    ``("not", a)``, ``("and"|"or"|"xor"|"iff", parts)`` or
    ``("count", op, bound, parts)``; operands are earlier operations.
    """

    def __init__(self, expressions: list[LExpr]) -> None:
        self.ops: list[tuple[Any, ...]] = []
        self._index: dict[tuple[Any, ...], int] = {}
        self._lowered: dict[int, int] = {}
        self._keep: list[LExpr] = []  # the lowered expressions, alive so their ids stay unique
        roots = [self._lower(e) for e in expressions]
        # Only what the propositions read is evaluated: lowering makes the
        # parts of a junction before folding it (a binding's `a -> b` whose
        # `a` turns out false), and the inner ∧ of `a ∧ b ∧ c` before the
        # flat one.  Keep the live operations, renumbered in order.
        live = [False] * len(self.ops)
        for r in roots:
            live[r] = True
        for i in range(len(self.ops) - 1, -1, -1):
            if live[i]:
                for child in _operands(self.ops[i]):
                    live[child] = True
        renumber: dict[int, int] = {}
        kept: list[tuple[Any, ...]] = []
        for i, op in enumerate(self.ops):
            if live[i]:
                renumber[i] = len(kept)
                kept.append(_renumbered(op, renumber))
        self.ops = kept
        self.roots = [renumber[r] for r in roots]
        # the last operation reading each value: it can be dropped after that one
        self.last_use = list(range(len(self.ops)))
        for i, op in enumerate(self.ops):
            for child in _operands(op):
                self.last_use[child] = i
        for r in self.roots:
            self.last_use[r] = len(self.ops)

    def _op(self, op: tuple[Any, ...]) -> int:
        found = self._index.get(op)
        if found is None:
            found = len(self.ops)
            self.ops.append(op)
            self._index[op] = found
        return found

    def _const(self, i: int) -> bool | None:
        op = self.ops[i]
        return bool(op[1]) if op[0] == "const" else None

    def _lower(self, expr: LExpr) -> int:
        found = self._lowered.get(id(expr))
        if found is None:
            found = self._lower_new(expr)
            self._lowered[id(expr)] = found
            self._keep.append(expr)
        return found

    def _lower_new(self, expr: LExpr) -> int:
        if isinstance(expr, _Node):
            if expr.node in (TRUE, FALSE):
                return self._op(("const", expr.node == TRUE))
            return self._op(("node", expr.node))
        if isinstance(expr, _Not):
            arg = self._lower(expr.arg)
            value = self._const(arg)
            if value is not None:
                return self._op(("const", not value))
            if self.ops[arg][0] == "not":
                return int(self.ops[arg][1])
            return self._op(("not", arg))
        parts = [self._lower(p) for p in expr.parts]
        if isinstance(expr, _Count):
            # a constant part adds 0 or 1 to every state's count
            offset = sum(1 for p in parts if self._const(p) is True)
            rest = tuple(p for p in parts if self._const(p) is None)
            if not rest:
                return self._op(("const", bool(_COMPARE[expr.op](offset, expr.bound))))
            return self._op(("count", expr.op, expr.bound - offset, rest))
        if expr.op in ("and", "or"):
            unit = expr.op == "and"
            children: set[int] = set()
            for p in parts:
                value = self._const(p)
                if value is None:
                    op = self.ops[p]
                    children.update(op[1] if op[0] == expr.op else (p,))
                elif value != unit:
                    return self._op(("const", not unit))  # false absorbs ∧, true absorbs ∨
            if not children:
                return self._op(("const", unit))
            if len(children) == 1:
                return next(iter(children))
            return self._op((expr.op, tuple(sorted(children))))
        if not parts:  # ⊕ or ↔ of nothing: false, as the left fold from false gives
            return self._op(("const", False))
        return self._op((expr.op, tuple(parts)))

    def run(self, compiled: Compiled, x: npt.NDArray[np.uint64], out: BoolArray) -> None:
        """Evaluate on the state rows ``x``; column ``k`` of ``out`` gets proposition ``k``.

        Values are bit-packed, 64 states to a word (:class:`_Packed`), so an
        operation costs a 64th of one on Boolean columns; counts are added in
        bit-sliced binary.
        """
        packed = _Packed(compiled, x)
        values: dict[int, Words] = {}
        columns: dict[int, list[int]] = {}
        for k, r in enumerate(self.roots):
            columns.setdefault(r, []).append(k)
        for i, op in enumerate(self.ops):
            values[i] = packed.apply(op, values)
            for k in columns.get(i, ()):
                out[:, k] = packed.unpack(values[i])
            for child in set(_operands(op)):  # an operand may occur twice (x ⊕ x)
                if self.last_use[child] == i:
                    del values[child]


Words = npt.NDArray[np.uint64]


class _Packed:
    """Operations on bit-packed state columns: bit ``r % 64`` of word ``r // 64`` is row ``r``."""

    def __init__(self, compiled: Compiled, x: npt.NDArray[np.uint64]) -> None:
        self.c = compiled
        self.x = x
        self.n = len(x)
        self.w = (self.n + 63) // 64
        self._ev: BatchEval | None = None
        self._bits: dict[int, Words] = {}

    def bit(self, b: int) -> Words:
        """State bit ``b`` as a packed column (cached)."""
        found = self._bits.get(b)
        if found is None:
            column = (self.x[:, b >> 6] >> np.uint64(b & 63)).astype(np.uint8) & np.uint8(1)
            found = self._bits[b] = self.pack(column)
        return found

    def pack(self, column: npt.NDArray[Any]) -> Words:
        """A Boolean (or 0/1) column, packed."""
        out = np.zeros(8 * self.w, dtype=np.uint8)
        raw = np.packbits(column, bitorder="little")
        out[: len(raw)] = raw
        return out.view(np.uint64)

    def unpack(self, words: Words) -> BoolArray:
        """A packed column as Booleans (the padding bits dropped)."""
        return np.unpackbits(words.view(np.uint8), count=self.n, bitorder="little").view(bool)

    def const(self, value: bool) -> Words:
        """A constant column."""
        return np.full(self.w, ~np.uint64(0) if value else np.uint64(0), dtype=np.uint64)

    def leaf(self, node: int) -> Words:
        """Formula-DAG node ``node``: a fluent literal read off the bits, else evaluated."""
        f = self.c.formulas
        if f.kind[node] == LIT:
            atom, neg = f.data[node]
            b = self.c.bit_of.get(atom)
            if b is not None:
                column = self.bit(b)
                return ~column if neg else column.copy()
        if self._ev is None:
            self._ev = BatchEval(self.c, self.x)
        return self.pack(self._ev.value(node))

    def apply(self, op: tuple[Any, ...], values: dict[int, Words]) -> Words:
        """One operation of a :class:`_Program` (never modifying an operand in place)."""
        kind = op[0]
        if kind == "node":
            return self.leaf(op[1])
        if kind == "const":
            return self.const(bool(op[1]))
        if kind == "not":
            return ~values[op[1]]
        if kind == "count":
            return self.compare([values[p] for p in op[3]], op[1], op[2])
        parts = op[1]
        if len(parts) == 1:
            return values[parts[0]].copy()
        ufunc = {"and": np.bitwise_and, "or": np.bitwise_or, "xor": np.bitwise_xor,
                 "iff": np.bitwise_xor}[kind]
        out = ufunc(values[parts[0]], values[parts[1]])
        if kind == "iff":  # a ↔ b = ¬(a ⊕ b), folded from the left
            np.invert(out, out=out)
        for p in parts[2:]:
            ufunc(out, values[p], out=out)
            if kind == "iff":
                np.invert(out, out=out)
        return out

    def compare(self, parts: list[Words], op: str, bound: int) -> Words:
        """``#true(parts) op bound`` per row: a bit-sliced ripple-carry count, then a comparison
        with the constant from the most significant bit down."""
        planes: list[Words] = []  # planes[k]: bit k of each row's count
        for p in parts:
            carry = p
            for k in range(len(planes)):
                planes[k], carry = planes[k] ^ carry, planes[k] & carry
            planes.append(carry)  # a new top plane (mostly zero until the count reaches it)
            while len(planes) > 1 and len(planes) > len(parts).bit_length():
                planes.pop()
        top = len(planes)
        if bound < 0:
            greater, equal = self.const(True), self.const(False)
        elif bound >= 1 << top:
            greater, equal = self.const(False), self.const(False)
        else:
            greater, equal = self.const(False), self.const(True)
            for k in range(top - 1, -1, -1):
                if (bound >> k) & 1:
                    equal = equal & planes[k]
                else:
                    greater = greater | (equal & planes[k])
                    equal = equal & ~planes[k]
        if op == ">":
            return greater
        if op in ("=", "=="):
            return equal
        if op == ">=":
            return greater | equal
        if op == "<":
            return ~(greater | equal)
        if op == "<=":
            return ~greater
        return ~equal  # "!="


def _renumbered(op: tuple[Any, ...], renumber: dict[int, int]) -> tuple[Any, ...]:
    """``op`` with its operands renumbered."""
    kind = op[0]
    if kind in ("node", "const"):
        return op
    if kind == "not":
        return (kind, renumber[op[1]])
    if kind == "count":
        return (kind, op[1], op[2], tuple(renumber[p] for p in op[3]))
    return (kind, tuple(renumber[p] for p in op[1]))


def _operands(op: tuple[Any, ...]) -> tuple[int, ...]:
    kind = op[0]
    if kind in ("node", "const"):
        return ()
    if kind == "not":
        return (op[1],)
    if kind == "count":
        return tuple(op[3])
    return tuple(op[1])


def label_states(
    compiled: Compiled,
    bits: npt.NDArray[np.uint64],
    expressions: list[LExpr],
    batch: int = 1 << 16,
) -> BoolArray:
    """``labels[s, k]``: proposition ``k`` in state ``s`` (rows of ``bits``).

    The propositions are lowered to one :class:`_Program` and evaluated on
    batches of ``batch`` states, each value dropped after its last use.
    """
    n = len(bits)
    labels = np.zeros((n, len(expressions)), dtype=bool)
    if not expressions:
        return labels
    program = _Program(expressions)
    for lo in range(0, n, batch):
        program.run(compiled, bits[lo : lo + batch], labels[lo : lo + batch])
    return labels
