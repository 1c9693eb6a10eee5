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
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence

from hrli.compiler.model import ground_atom
from hrli.compiler.normalize import NF, NAnd, NEq, NLit, NOr, NQuant, free_variables
from hrli.errors import LimitExceeded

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
        """The id of ground atom ``(predicate args…)``, allocating the next id on first sight."""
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
        """The node of the literal ``atom`` (negated when ``negated``)."""
        return self._node(LIT, (atom, int(negated)))

    def conj(self, parts: Iterable[int]) -> int:
        """The hash-consed conjunction of ``parts`` (simplified: ``false`` absorbs, ``true`` drops
        out).
        """
        return self._junction(AND, parts)

    def disj(self, parts: Iterable[int]) -> int:
        """The hash-consed disjunction of ``parts`` (simplified: ``true`` absorbs, ``false`` drops
        out).
        """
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

    def at_least(self, parts: Sequence[int], k: int) -> int:
        """"At least ``k`` of ``parts`` hold", in O(n·k²) nodes of depth O(log n).

        Divide and conquer over the halves L, R of ``parts``: at least j hold
        in L ∪ R iff for some a, at least a hold in L and j − a in R.  A
        balanced split keeps the DAG shallow (its evaluators recurse), and
        "at least 1" of a segment is the plain disjunction of its parts, "all
        of it" their conjunction.  Over literals of distinct atoms it has the
        same literal children as the expanded disjunction over k-subsets
        (those of the parts when one more part decides it, none otherwise),
        so the constructors simplify both alike; :meth:`fewer_fail` is the
        NNF dual.
        """
        return self._threshold(tuple(parts), k, OR)

    def fewer_fail(self, parts: Sequence[int], k: int) -> int:
        """"Fewer than ``k`` of ``parts`` fail": the NNF dual of :meth:`at_least` (the
        negation of "at least k of the negated parts hold", with ∧ and ∨
        exchanged and the constants swapped).
        """
        return self._threshold(tuple(parts), k, AND)

    def _threshold(self, parts: tuple[int, ...], k: int, outer: str) -> int:
        # outer = OR: at_least; outer = AND: its dual.  ``yes`` is the value
        # of "at least 0", ``no`` that of "at least more than there are".
        yes, no = (TRUE, FALSE) if outer == OR else (FALSE, TRUE)
        join_outer = self.disj if outer == OR else self.conj
        join_inner = self.conj if outer == OR else self.disj
        memo: dict[tuple[int, int, int], int] = {}

        def count(lo: int, hi: int, j: int) -> int:
            if j <= 0:
                return yes
            if j > hi - lo:
                return no
            if hi - lo == 1:
                return parts[lo]
            key = (lo, hi, j)
            found = memo.get(key)
            if found is None:
                mid = (lo + hi) // 2
                terms = [
                    join_inner((count(lo, mid, a), count(mid, hi, j - a)))
                    for a in range(max(0, j - (hi - mid)), min(j, mid - lo) + 1)
                ]
                found = memo[key] = join_outer(terms)
            return found

        return count(0, len(parts), k)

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


#: Default of ``--max-ground``: the most assignments one quantifier (or one
#: schema's parameters) may be expanded over; grounding as a whole may visit
#: :data:`TOTAL_FACTOR` times as many.  About a minute of grounding on a
#: laptop-class machine.
DEFAULT_MAX_GROUND = 1_000_000
TOTAL_FACTOR = 20


class GroundingLimit(LimitExceeded):
    """Grounding would expand a quantifier (or a schema) beyond ``--max-ground``."""


class GroundingBudget:
    """Bounds the work of grounding, which ``--max-states`` cannot (it starts later).

    Before a quantifier is expanded its size, the product of its variables'
    domain sizes, is checked against ``limit``; every assignment visited
    counts against ``limit * TOTAL_FACTOR``.  ``context`` names what is being
    grounded (``action 'place-blue'``) for the message; ``tick`` is called
    every few thousand assignments (progress).
    """

    def __init__(self, limit: int | None = None, tick: Callable[[int], None] | None = None):
        self.limit = limit if limit is not None else DEFAULT_MAX_GROUND
        self.total = self.limit * TOTAL_FACTOR
        self.used = 0
        self.context = "the task"
        self.tick = tick
        self.started = time.perf_counter()

    def expand(self, f: NQuant, domains: list[tuple[str, ...]]) -> None:
        """Check that the quantifier ``f`` over ``domains`` expands to at most the limit of
        assignments; raise :class:`GroundingLimit` naming it otherwise.
        """
        size = math.prod(len(d) for d in domains)
        if size > self.limit:
            sizes = " × ".join(f"{len(d):,}" for d in domains)
            raise GroundingLimit(
                f"grounding stopped: {self.context} has a quantifier over "
                f"{describe_quantifier(f)}, which "
                f"expands over {sizes} = {size:,} assignments, more than the limit of "
                f"{self.limit:,} (raise it with --max-ground, or quantify over fewer "
                "variables, e.g. keep a count in a fluent)"
            )

    def count(self, f: NQuant, domain: tuple[str, ...]) -> None:
        """A counting quantifier (grounded as a threshold) visits each of its
        ``domain``'s objects once: check their number against the limit."""
        if len(domain) > self.limit:
            raise GroundingLimit(
                f"grounding stopped: {self.context} has a counting quantifier over "
                f"{describe_quantifier(f)}, which visits {len(domain):,} objects, more than "
                f"the limit of {self.limit:,} (raise it with --max-ground)"
            )

    def enumerate(self, what: str, domains: list[tuple[str, ...]]) -> None:
        """A schema's parameters enumerated over their types (no body atom binds them)."""
        size = math.prod(len(d) for d in domains)
        if size > self.limit:
            raise GroundingLimit(
                f"grounding stopped: {what} has {size:,} assignments of its unbound "
                f"parameters, more than the limit of {self.limit:,} (raise it with "
                "--max-ground, or mention the parameters in a positive precondition)"
            )

    def spend(self) -> None:
        """Count one assignment; past the total budget raise :class:`GroundingLimit` (checked every
        4,096, when progress is reported too).
        """
        self.used += 1
        if self.used & 0xFFF == 0:
            if self.used > self.total:
                raise GroundingLimit(
                    f"grounding stopped while grounding {self.context}: {self.used:,} "
                    f"quantifier and parameter assignments after "
                    f"{time.perf_counter() - self.started:.1f} s, more than "
                    f"{TOTAL_FACTOR} × --max-ground = {self.total:,}"
                )
            if self.tick is not None:
                self.tick(self.used)


def describe_quantifier(f: NQuant) -> str:
    """``(?x ?y ?z - cell)``: the quantifier's variables as PDDL writes them.

    Normalisation renames variables apart (``?x#1``) and may turn
    ``not (exists …)`` into ``forall``; the variables, as written, are what
    the user can find in the file.
    """
    groups: list[tuple[list[str], tuple[str, ...]]] = []
    for full_name, types in f.variables:
        name = full_name.split("#", 1)[0]
        if groups and groups[-1][1] == types:
            groups[-1][0].append(name)
        else:
            groups.append(([name], types))
    parts = []
    for names, types in groups:
        kind = types[0] if len(types) == 1 else f"(either {' '.join(types)})"
        parts.append(f"{' '.join(names)} - {kind}")
    return f"({' '.join(parts)})"


class Instantiator:
    """Grounds normal-form conditions under variable bindings.

    ``static_true`` holds the atoms of static predicates that are true (the
    ``:init`` ones); a static atom is replaced by its constant.  Atoms of
    other predicates become literal nodes.  Results are memoised on the
    condition and the binding of its free variables, so a subformula without
    free variables is expanded once for the whole task.
    """

    #: Whether counting quantifiers are grounded as thresholds (see
    #: :meth:`_counting`); off, every quantifier is expanded assignment by
    #: assignment (tests/test_ground_counting.py and bench/symbolic_ground.py
    #: compare the two).
    count_thresholds = True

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
        self.budget = GroundingBudget()
        self._counted: dict[int, NF | None] = {}

    def domain_of(self, types: tuple[str, ...]) -> tuple[str, ...]:
        """The objects of any of ``types`` (``either``), sorted."""
        if len(types) == 1:
            return self.objects.get(types[0], ())
        merged: set[str] = set()
        for t in types:
            merged.update(self.objects.get(t, ()))
        return tuple(sorted(merged))

    def ground(self, f: NF, env: Mapping[str, str]) -> int:
        """The ground formula node of ``f`` under ``env`` (its free variables bound to objects),
        memoised.
        """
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
        counted = self._counting(f) if self.count_thresholds else None
        if counted is not None:
            return self._ground_counting(f, counted, env)
        # A quantifier: the conjunction (∀) or disjunction (∃) of the body
        # over every assignment of its variables to objects of their types.
        names = [v for v, _ in f.variables]
        domains = [self.domain_of(types) for _, types in f.variables]
        self.budget.expand(f, domains)
        inner = dict(env)
        stop = FALSE if f.universal else TRUE
        parts = []
        for values in itertools.product(*domains):
            self.budget.spend()
            inner.update(zip(names, values, strict=True))
            g = self.ground(f.body, inner)
            if g == stop:
                return stop
            parts.append(g)
        return table.conj(parts) if f.universal else table.disj(parts)

    def _counting(self, f: NQuant) -> NF | None:
        """The part counted by ``f`` if ``f`` is a *counting quantifier*, else None.

        ``∃ x1…xk. ⋀ P(…xi…) ∧ ⋀_{i<j} xi ≠ xj`` (k ≥ 2 variables of one
        type, one literal per variable, all of one predicate and polarity
        and alike but for their variable, every pair of variables distinct)
        says "at least k objects o have P(…o…)"; its NNF dual ``∀ x1…xk.
        ⋁ ¬P(…xi…) ∨ ⋁ xi = xj`` says "fewer than k objects have P(…o…)",
        e.g. the gridworld's "no three cells of my colour".  Each variable
        may also have static literals alike (``(cell ?x)``), decided per
        object.  Grounded by :meth:`FormulaTable.at_least` it takes n objects
        and O(n·k²) nodes, where the expansion takes n^k assignments.  The
        part returned is the first variable's (its literal, or the junction
        of its literals); its other arguments are constants or variables
        bound outside ``f``.
        """
        key = id(f)
        if key in self._counted:
            return self._counted[key]
        found = _counted_part(f, self.static)
        self._counted[key] = found
        self._keep.append(f)
        return found

    def _ground_counting(self, f: NQuant, part: NF, env: Mapping[str, str]) -> int:
        """A counting quantifier (:meth:`_counting`) as a threshold over its n objects."""
        domain = self.domain_of(f.variables[0][1])
        self.budget.count(f, domain)
        variable = f.variables[0][0]
        inner = dict(env)
        leaves = []
        for obj in domain:
            self.budget.spend()
            inner[variable] = obj
            leaves.append(self.ground(part, inner))
        k = len(f.variables)
        if f.universal:
            return self.formulas.fewer_fail(leaves, k)
        return self.formulas.at_least(leaves, k)


def _flat_parts(f: NF, kind: type[NAnd] | type[NOr]) -> list[NF]:
    """The parts of the junction ``f`` of ``kind``, nested junctions of that kind flattened."""
    if not isinstance(f, kind):
        return [f]
    out: list[NF] = []
    for p in f.parts:
        out += _flat_parts(p, kind)
    return out


def _counted_part(f: NQuant, static: frozenset[str]) -> NF | None:
    """See :meth:`Instantiator._counting` (the pattern match, no caching)."""
    names = [v for v, _ in f.variables]
    k = len(names)
    if k < 2 or len(set(names)) != k or len({types for _, types in f.variables}) != 1:
        return None
    # ∃: a conjunction with x ≠ y; ∀ (the dual): a disjunction with x = y.
    junction = NOr if f.universal else NAnd
    parts = _flat_parts(f.body, junction)
    bound = set(names)
    literals_of: dict[str, list[NLit]] = {v: [] for v in names}
    pairs: set[frozenset[str]] = set()
    for p in parts:
        if isinstance(p, NEq):
            if p.negated == f.universal or p.left not in bound or p.right not in bound:
                return None
            if p.left == p.right:
                return None
            pairs.add(frozenset((p.left, p.right)))
        elif isinstance(p, NLit):
            mentioned = {a for a in p.args if a in bound}
            if len(mentioned) != 1:
                return None
            literals_of[mentioned.pop()].append(p)
        else:
            return None
    if len(pairs) != k * (k - 1) // 2:
        return None

    def shape(v: str) -> list[tuple[str, tuple[str, ...], bool]]:
        return sorted((lit.predicate, tuple(names[0] if a == v else a for a in lit.args),
                       lit.negated) for lit in literals_of[v])

    first = literals_of[names[0]]
    # One literal that is not static per variable: the leaves are then
    # literals of distinct atoms, or constants (FormulaTable.at_least).
    if sum(1 for lit in first if lit.predicate not in static) != 1:
        return None
    if any(shape(v) != shape(names[0]) for v in names[1:]):
        return None
    return first[0] if len(first) == 1 else junction(tuple(first))
