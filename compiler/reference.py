"""A naive reference explorer, written for clarity, to test the fast one.

It shares no code with normalisation, grounding or the vectorised BFS: a
state is a ``frozenset`` of true fluent atoms ``(predicate, args)``, every
action schema is tried under *every* assignment of objects to its
parameters (the Cartesian product the real grounder avoids), conditions are
evaluated recursively on the lifted formulas of :mod:`hrli.compiler.model`,
derived predicates by a naive stratified fixpoint, and visited states live
in a ``dict``.  States are numbered in FIFO order with the applicable ground
actions of a state taken in name order — the same canonical numbering the
fast explorer promises — so the two can be compared array by array.

Only for small tasks: it is thousands of times slower.
"""

from __future__ import annotations

import itertools
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

from hrli.compiler import model as m

Fact = tuple[str, tuple[str, ...]]
State = frozenset[Fact]


@dataclass(frozen=True)
class ReferenceGraph:
    """The turn-based state graph by plain set-based search: the oracle of the grounder's tests."""
    states: list[tuple[State, int]]  # (true fluents, player to move: 0 robot / 1 human)
    edges: list[list[tuple[str, int]]]  # per state: (ground action name, target)
    labels: list[tuple[bool, ...]]
    dead_ends: int
    derived: list[frozenset[Fact]]
    complete: bool = True  # False when ``max_seconds`` stopped the search early
    expanded: int = 0

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def n_edges(self) -> int:
        """Number of edges."""
        return sum(len(e) for e in self.edges)


class _World:
    def __init__(self, domain: m.Domain, problem: m.Problem) -> None:
        self.domain = domain
        self.objects = m.objects_by_type(domain, problem)
        self.fluent_predicates: set[str] = set()
        for a in domain.actions:
            self._effect_predicates(a.effect, self.fluent_predicates)
        self.derived_rules: dict[str, list[m.DerivedPredicate]] = {
            d.predicate.name: [] for d in domain.derived
        }
        for d in domain.derived:
            self.derived_rules[d.predicate.name].append(d)
        init = {(a.predicate, tuple(t.name for t in a.args)) for a in problem.init}
        self.static = frozenset(f for f in init if f[0] not in self.fluent_predicates)
        self.init = frozenset(f for f in init if f[0] in self.fluent_predicates)
        self.strata = self._strata()

    def _effect_predicates(self, e: m.Effect, out: set[str]) -> None:
        if isinstance(e, m.Literal):
            out.add(e.atom.predicate)
        elif isinstance(e, m.AndEffect):
            for x in e.effects:
                self._effect_predicates(x, out)
        elif isinstance(e, m.ForallEffect | m.WhenEffect):
            self._effect_predicates(e.effect, out)

    def _uses(self, f: m.Formula, negated: bool, out: set[tuple[str, bool]]) -> None:
        if isinstance(f, m.Atom):
            out.add((f.predicate, negated))
        elif isinstance(f, m.Not):
            self._uses(f.arg, not negated, out)
        elif isinstance(f, m.And | m.Or):
            for a in f.args:
                self._uses(a, negated, out)
        elif isinstance(f, m.Imply):
            self._uses(f.left, not negated, out)
            self._uses(f.right, negated, out)
        elif isinstance(f, m.Exists | m.Forall):
            self._uses(f.body, negated, out)

    def _strata(self) -> list[list[str]]:
        level = {p: 0 for p in self.derived_rules}
        for _ in range(len(level) + 1):
            for p, rules in self.derived_rules.items():
                for r in rules:
                    used: set[tuple[str, bool]] = set()
                    self._uses(r.body, False, used)
                    for q, neg in used:
                        if q in level:
                            level[p] = max(level[p], level[q] + (1 if neg else 0))
        top = max(level.values(), default=-1)
        return [sorted(p for p in level if level[p] == k) for k in range(top + 1)]

    def members(self, types: tuple[str, ...]) -> list[str]:
        return sorted({o for t in types for o in self.objects.get(t, ())})

    def holds(self, f: m.Formula, true: frozenset[Fact], env: Mapping[str, str]) -> bool:
        if isinstance(f, m.Atom):
            args = tuple(env[t.name] if isinstance(t, m.Variable) else t.name for t in f.args)
            return (f.predicate, args) in true
        if isinstance(f, m.Equals):
            left = env[f.left.name] if isinstance(f.left, m.Variable) else f.left.name
            right = env[f.right.name] if isinstance(f.right, m.Variable) else f.right.name
            return left == right
        if isinstance(f, m.Not):
            return not self.holds(f.arg, true, env)
        if isinstance(f, m.And):
            return all(self.holds(a, true, env) for a in f.args)
        if isinstance(f, m.Or):
            return any(self.holds(a, true, env) for a in f.args)
        if isinstance(f, m.Imply):
            return not self.holds(f.left, true, env) or self.holds(f.right, true, env)
        if isinstance(f, m.Exists | m.Forall):
            results = (self.holds(f.body, true, {**env, **b}) for b in self.bindings(f.params))
            return any(results) if isinstance(f, m.Exists) else all(results)
        raise NotImplementedError(f"reference explorer: {type(f).__name__}")

    def bindings(self, params: tuple[m.TypedName, ...]) -> Iterator[dict[str, str]]:
        names = [p.name for p in params]
        for values in itertools.product(*(self.members(p.types) for p in params)):
            yield dict(zip(names, values, strict=True))

    def with_derived(self, state: State) -> frozenset[Fact]:
        """Static atoms, the state, and the derived atoms by stratified fixpoint."""
        true = set(self.static) | set(state)
        for stratum in self.strata:
            changed = True
            while changed:
                changed = False
                for p in stratum:
                    for rule in self.derived_rules[p]:
                        for b in self.bindings(rule.predicate.params):
                            fact = (p, tuple(b[q.name] for q in rule.predicate.params))
                            if fact not in true and self.holds(rule.body, frozenset(true), b):
                                true.add(fact)
                                changed = True
        return frozenset(true)

    def effects(self, e: m.Effect, true: frozenset[Fact], env: Mapping[str, str],
                adds: set[Fact], dels: set[Fact]) -> None:
        if isinstance(e, m.Literal):
            args = tuple(env[t.name] if isinstance(t, m.Variable) else t.name
                         for t in e.atom.args)
            (dels if e.negated else adds).add((e.atom.predicate, args))
        elif isinstance(e, m.AndEffect):
            for x in e.effects:
                self.effects(x, true, env, adds, dels)
        elif isinstance(e, m.ForallEffect):
            for b in self.bindings(e.params):
                self.effects(e.effect, true, {**env, **b}, adds, dels)
        elif isinstance(e, m.WhenEffect):
            if self.holds(e.condition, true, env):
                self.effects(e.effect, true, env, adds, dels)

    def applicable(self, state: State) -> list[tuple[str, str, tuple[str, ...], State]]:
        """(name, schema, args, successor) of every applicable ground action, by name."""
        true = self.with_derived(state)
        out = []
        for a in self.domain.actions:
            for b in self.bindings(a.params):
                if self.holds(a.precondition, true, b):
                    adds: set[Fact] = set()
                    dels: set[Fact] = set()
                    self.effects(a.effect, true, b, adds, dels)
                    args = tuple(b[p.name] for p in a.params)
                    name = m.ground_atom(a.name, args)
                    out.append((name, a.name, args, frozenset((state - dels) | adds)))
        out.sort(key=lambda t: t[0])
        return out


def evaluate_task_formula(
    f: m.TFormula,
    true: frozenset[Fact],
    task: m.Task | None,
    objects: Mapping[str, tuple[str, ...]],
    env: Mapping[str, str] | None = None,
) -> bool:
    """A task-language state formula in a state (its true atoms, statics included)."""
    env = env or {}

    def ev(g: m.TFormula, env: Mapping[str, str]) -> bool:
        if isinstance(g, m.TConst):
            return g.value
        if isinstance(g, m.TEquals):
            return (env.get(g.left, g.left) == env.get(g.right, g.right)) != g.negated
        if isinstance(g, m.TNot):
            return not ev(g.arg, env)
        if isinstance(g, m.TBinary):
            a, b = ev(g.left, env), ev(g.right, env)
            return {"&": a and b, "|": a or b, "->": (not a) or b,
                    "<->": a == b, "xor": a != b}[g.op]
        if isinstance(g, m.TQuantifier):
            combos = itertools.product(objects[g.type], repeat=len(g.variables))
            results = (ev(g.body, {**env, **dict(zip(g.variables, c, strict=True))})
                       for c in combos)
            return all(results) if g.kind == "forall" else any(results)
        if isinstance(g, m.TCount):
            k = sum(ev(g.body, {**env, g.variable: o}) for o in objects[g.type])
            return {"<": k < g.bound, "<=": k <= g.bound, "=": k == g.bound,
                    "==": k == g.bound, "!=": k != g.bound, ">=": k >= g.bound,
                    ">": k > g.bound}[g.op]
        assert isinstance(g, m.TAtom)
        args = tuple(env.get(a, a) for a in g.args)
        d = task.definition(g.name) if task is not None else None
        if d is not None:
            return ev(d.body, dict(zip(d.params, args, strict=True)))
        return (g.name, args) in true

    return ev(f, env)


def reference_explore(
    domain: m.Domain,
    problem: m.Problem,
    *,
    owner: Callable[[str, tuple[str, ...]], int] | None = None,
    first: int = 1,
    dead_end: str = "wait",
    task: m.Task | None = None,
    propositions: list[tuple[str, m.TFormula]] | None = None,
    max_states: int = 100_000,
    max_seconds: float | None = None,
) -> ReferenceGraph:
    """FIFO breadth-first search; ``owner`` None means the classical one-player system.

    ``owner(schema, args)`` gives 0 (robot) or 1 (human).  In the game a stuck
    player ``wait``s (edge ``(wait)``) or, with ``"lose"``, its state gets a
    ``(lose)`` self-loop; ``"error"`` raises ``RuntimeError``.  With
    ``max_seconds`` the search may stop early, returning ``complete=False``
    and the states expanded so far (for benchmarks).
    """
    world = _World(domain, problem)
    start = (world.init, first if owner is not None else 0)
    number = {start: 0}
    states = [start]
    edges: list[list[tuple[str, int]]] = []
    dead = 0
    queue = deque([start])
    deadline = None if max_seconds is None else time.perf_counter() + max_seconds
    while queue:
        if deadline is not None and time.perf_counter() > deadline:
            return ReferenceGraph(states, edges, [], dead, [], False, len(edges))
        state, turn = queue.popleft()
        out = []
        for name, schema, args, succ in world.applicable(state):
            if owner is not None and owner(schema, args) != turn:
                continue
            out.append((name, (succ, 1 - turn if owner is not None else 0)))
        if not out:
            dead += 1
            if owner is not None:
                if dead_end == "error":
                    raise RuntimeError("dead end")
                if dead_end == "wait":
                    out.append(("(wait)", (state, 1 - turn)))
                else:
                    out.append(("(lose)", (state, turn)))
        row = []
        for name, target in out:
            if target not in number:
                number[target] = len(states)
                states.append(target)
                queue.append(target)
                if len(states) > max_states:
                    raise RuntimeError("reference explorer: too many states")
            row.append((name, number[target]))
        edges.append(row)
    objects = world.objects
    labels = []
    derived = []
    for state, _turn in states:
        true = world.with_derived(state)
        derived.append(frozenset(f for f in true if f[0] in world.derived_rules))
        labels.append(tuple(evaluate_task_formula(f, true, task, objects)
                            for _, f in (propositions or [])))
    return ReferenceGraph(states, edges, labels, dead, derived, True, len(edges))
