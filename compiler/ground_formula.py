"""Ground formulas as a hash-consed DAG over interned ground atoms.

Instantiating a normal-form condition (:mod:`hrli.compiler.normalize`) under a
binding of its free variables expands its quantifiers over the finite object
sets of their types, decides static atoms and equalities on the spot, and
yields a node of this table.  Nodes are interned: the same subformula,
wherever it arises (the "no three blue cells" part of all nine
``place-blue`` actions, say), is one node, so the explorer evaluates it once
per batch of states.

Node ids 0 and 1 are *true* and *false*; every other node is a literal
``(atom, negated)``, a conjunction or a disjunction of a sorted tuple of
child ids.  Constructors simplify as they go (flattening, units,
absorption of the constants, complementary literals), so a condition whose
value is fixed by the static facts is a constant node.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Mapping

from hrli.compiler.model import ground_atom
from hrli.compiler.normalize import NF, NAnd, NEq, NLit, NOr, free_variables

TRUE = 0
FALSE = 1

LIT = "lit"
AND = "and"
OR = "or"
CONST = "const"


class AtomTable:
    """Interns ground atoms ``(predicate, args)`` to consecutive ids."""

    def __init__(self) -> None:
        self.ids: dict[tuple[str, tuple[str, ...]], int] = {}
        self.atoms: list[tuple[str, tuple[str, ...]]] = []

    def intern(self, predicate: str, args: tuple[str, ...]) -> int:
        key = (predicate, args)
        found = self.ids.get(key)
        if found is None:
            found = len(self.atoms)
            self.ids[key] = found
            self.atoms.append(key)
        return found

    def name(self, atom: int) -> str:
        """PDDL syntax, e.g. ``(blue c11)``."""
        predicate, args = self.atoms[atom]
        return ground_atom(predicate, args)


class FormulaTable:
    """The DAG of ground formulas (see the module docstring)."""

    def __init__(self) -> None:
        self.kind: list[str] = [CONST, CONST]
        self.data: list[tuple[int, ...]] = [(), ()]
        self.index: dict[tuple[str, tuple[int, ...]], int] = {}

    def _node(self, kind: str, data: tuple[int, ...]) -> int:
        key = (kind, data)
        found = self.index.get(key)
        if found is None:
            found = len(self.kind)
            self.kind.append(kind)
            self.data.append(data)
            self.index[key] = found
        return found

    def lit(self, atom: int, negated: bool = False) -> int:
        return self._node(LIT, (atom, int(negated)))

    def conj(self, parts: Iterable[int]) -> int:
        return self._junction(AND, parts)

    def disj(self, parts: Iterable[int]) -> int:
        return self._junction(OR, parts)

    def _junction(self, kind: str, parts: Iterable[int]) -> int:
        unit, zero = (TRUE, FALSE) if kind == AND else (FALSE, TRUE)
        children: set[int] = set()
        for p in parts:
            if p == zero:
                return zero
            if p == unit:
                continue
            if self.kind[p] == kind:
                children.update(self.data[p])
            else:
                children.add(p)
        if not children:
            return unit
        literals = {self.data[c] for c in children if self.kind[c] == LIT}
        if any((a, 1 - neg) in literals for a, neg in literals):
            return zero  # p ∧ ¬p is false, p ∨ ¬p is true
        if len(children) == 1:
            return next(iter(children))
        return self._node(kind, tuple(sorted(children)))

    def negate(self, node: int) -> int:
        """The NNF negation of ``node`` (De Morgan down to the literals)."""
        kind = self.kind[node]
        if node == TRUE:
            return FALSE
        if node == FALSE:
            return TRUE
        if kind == LIT:
            atom, neg = self.data[node]
            return self.lit(atom, not neg)
        parts = [self.negate(c) for c in self.data[node]]
        return self.disj(parts) if kind == AND else self.conj(parts)

    def restrict(self, node: int, value: Callable[[int], bool | None], memo: dict[int, int]) -> int:
        """Replace every atom whose ``value`` is known by that constant."""
        found = memo.get(node)
        if found is not None:
            return found
        kind = self.kind[node]
        if kind == CONST:
            out = node
        elif kind == LIT:
            atom, neg = self.data[node]
            v = value(atom)
            out = node if v is None else (TRUE if v != bool(neg) else FALSE)
        else:
            parts = [self.restrict(c, value, memo) for c in self.data[node]]
            out = self.conj(parts) if kind == AND else self.disj(parts)
        memo[node] = out
        return out

    def top_literals(self, node: int) -> tuple[list[int], list[int], list[int]]:
        """Split a condition into positive atoms, negative atoms and the rest.

        A conjunction gives its literal children and its other children
        (disjunctions) as the rest; a single literal gives itself.
        """
        kind = self.kind[node]
        parts = self.data[node] if kind == AND else (node,)
        pos: list[int] = []
        neg: list[int] = []
        rest: list[int] = []
        for p in parts:
            if p == TRUE:
                continue
            if self.kind[p] == LIT:
                atom, negated = self.data[p]
                (neg if negated else pos).append(atom)
            else:
                rest.append(p)
        return pos, neg, rest

    def atoms_of(self, node: int) -> set[int]:
        """Every atom occurring in ``node``."""
        out: set[int] = set()
        stack = [node]
        seen: set[int] = set()
        while stack:
            n = stack.pop()
            if n in seen:
                continue
            seen.add(n)
            if self.kind[n] == LIT:
                out.add(self.data[n][0])
            elif self.kind[n] in (AND, OR):
                stack.extend(self.data[n])
        return out

    def evaluate(self, node: int, true: Callable[[int], bool]) -> bool:
        """The truth value of ``node`` given the truth of each atom (slow, exact)."""
        kind = self.kind[node]
        if kind == CONST:
            return node == TRUE
        if kind == LIT:
            atom, neg = self.data[node]
            return true(atom) != bool(neg)
        if kind == AND:
            return all(self.evaluate(c, true) for c in self.data[node])
        return any(self.evaluate(c, true) for c in self.data[node])


class Instantiator:
    """Grounds normal-form conditions under variable bindings.

    ``static_true`` holds the atoms of static predicates that are true (the
    ``:init`` ones); a static atom is replaced by its constant.  Atoms of
    other predicates become literal nodes.  Results are memoised on the
    condition and the binding of its free variables, so a subformula without
    free variables is expanded once for the whole task.
    """

    def __init__(
        self,
        atoms: AtomTable,
        formulas: FormulaTable,
        objects: Mapping[str, tuple[str, ...]],
        static: frozenset[str],
        static_true: frozenset[tuple[str, tuple[str, ...]]],
    ) -> None:
        self.atoms = atoms
        self.formulas = formulas
        self.objects = objects
        self.static = static
        self.static_true = static_true
        self._free: dict[int, tuple[str, ...]] = {}
        self._memo: dict[tuple[int, tuple[str, ...]], int] = {}
        self._keep: list[NF] = []  # keeps memo keys' objects alive (ids stay valid)

    def domain_of(self, types: tuple[str, ...]) -> tuple[str, ...]:
        """The objects of any of ``types`` (``either``), sorted."""
        if len(types) == 1:
            return self.objects.get(types[0], ())
        merged: set[str] = set()
        for t in types:
            merged.update(self.objects.get(t, ()))
        return tuple(sorted(merged))

    def ground(self, f: NF, env: Mapping[str, str]) -> int:
        free = self._free.get(id(f))
        if free is None:
            free = tuple(sorted(free_variables(f)))
            self._free[id(f)] = free
            self._keep.append(f)
        key = (id(f), tuple(env[v] for v in free))
        found = self._memo.get(key)
        if found is None:
            found = self._ground(f, env)
            self._memo[key] = found
        return found

    def _ground(self, f: NF, env: Mapping[str, str]) -> int:
        table = self.formulas
        if isinstance(f, NLit):
            args = tuple(env.get(a, a) if a.startswith("?") else a for a in f.args)
            if f.predicate in self.static:
                holds = (f.predicate, args) in self.static_true
                return TRUE if holds != f.negated else FALSE
            return table.lit(self.atoms.intern(f.predicate, args), f.negated)
        if isinstance(f, NEq):
            left = env.get(f.left, f.left) if f.left.startswith("?") else f.left
            right = env.get(f.right, f.right) if f.right.startswith("?") else f.right
            return TRUE if (left == right) != f.negated else FALSE
        if isinstance(f, NAnd):
            parts = []
            for p in f.parts:
                g = self.ground(p, env)
                if g == FALSE:
                    return FALSE
                parts.append(g)
            return table.conj(parts)
        if isinstance(f, NOr):
            parts = []
            for p in f.parts:
                g = self.ground(p, env)
                if g == TRUE:
                    return TRUE
                parts.append(g)
            return table.disj(parts)
        # A quantifier: the conjunction (∀) or disjunction (∃) of the body
        # over every assignment of its variables to objects of their types.
        names = [v for v, _ in f.variables]
        domains = [self.domain_of(types) for _, types in f.variables]
        inner = dict(env)
        stop = FALSE if f.universal else TRUE
        parts = []
        for values in itertools.product(*domains):
            inner.update(zip(names, values, strict=True))
            g = self.ground(f.body, inner)
            if g == stop:
                return stop
            parts.append(g)
        return table.conj(parts) if f.universal else table.disj(parts)
