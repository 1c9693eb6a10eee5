"""Relaxed-reachability grounding: the ground actions that can ever fire.

This is the instantiation step of Fast Downward's translator (Helmert,
*Concise finite-domain representations for PDDL planning tasks*, AIJ 173
(2009), Section 5, doi:10.1016/j.artint.2008.10.013): ignore delete effects
and negative conditions, compute the fixpoint of reachable facts, and ground
only the actions and axioms whose positive conditions can all be reached.

It never forms the Cartesian product of the parameters.  Every schema's
relaxed body (the positive atoms of its condition, see
:mod:`hrli.compiler.normalize`) is a Datalog rule.  Facts are processed from a
FIFO queue; a popped fact is unified with each body atom of its predicate and
the remaining body atoms are joined against the facts popped so far through
hash indices on their bound argument positions (semi-naive evaluation: every
combination of facts is produced once, when its last fact is popped).  Only
parameters that no body atom binds are enumerated over their type.

A candidate binding is then grounded exactly (quantifiers expanded, static
atoms and equalities decided).  Its remaining positive top-level literals
must be reached as well before it fires; a counter per waiting item does the
bookkeeping (as in the h_max/h_add computation of Bonet & Geffner, *Planning
as heuristic search*, AIJ 129 (2001)).  Conditional effects wait on their own
condition in the same way, so an effect whose condition can never hold adds
nothing.

Finally every condition is simplified with "atoms never reached are false".
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from hrli import progress as progress_display
from hrli.compiler import model as m
from hrli.compiler.ground_formula import (
    FALSE,
    TRUE,
    AtomTable,
    FormulaTable,
    GroundingBudget,
    Instantiator,
)
from hrli.compiler.normalize import N_TRUE, NLit, NormalizedDomain, NSchema, normalize


@dataclass(frozen=True, slots=True)
class GroundEffect:
    """``condition ▷ (¬)atom`` (``condition`` is a node of the formula table)."""

    condition: int
    atom: int
    negated: bool


@dataclass(frozen=True, slots=True)
class GroundAction:
    """One ground action: its PDDL name, schema and arguments, precondition node and effects."""
    name: str  # "(place-red c11)"
    schema: str
    args: tuple[str, ...]
    precondition: int
    effects: tuple[GroundEffect, ...]


@dataclass(frozen=True, slots=True)
class GroundAxiom:
    """``body ⇒ head`` for a derived atom ``head``, in stratum ``stratum``."""

    head: int
    body: int
    stratum: int


@dataclass(frozen=True, slots=True)
class GroundTask:
    """The grounded task: everything the explorer needs, all ids interned.

    ``fluents`` and ``derived`` are atom ids sorted by their PDDL name;
    ``actions`` are sorted by name, ``axioms`` by stratum and head name.
    """

    atoms: AtomTable
    formulas: FormulaTable
    fluents: tuple[int, ...]
    derived: tuple[int, ...]
    init: frozenset[int]
    actions: tuple[GroundAction, ...]
    axioms: tuple[GroundAxiom, ...]
    n_strata: int
    static_true: frozenset[tuple[str, tuple[str, ...]]]
    objects: Mapping[str, tuple[str, ...]]
    normalized: NormalizedDomain


@dataclass
class _Rule:
    schema: NSchema
    body: tuple[NLit, ...]
    variables: dict[str, tuple[str, ...]]
    # plan[i]: the order in which the other body atoms are joined when atom i
    # is the trigger, each with the argument positions bound at that point.
    plans: list[list[tuple[int, tuple[int, ...]]]]


def _plan(body: tuple[NLit, ...], first: int | None) -> list[tuple[int, tuple[int, ...]]]:
    """Greedy join order: next the atom with most bound arguments (ties: fewest free)."""
    bound: set[str] = set()
    if first is not None:
        bound.update(a for a in body[first].args if a.startswith("?"))
    todo = [i for i in range(len(body)) if i != first]
    plan = []
    while todo:

        def score(i: int) -> tuple[int, int, int]:
            args = body[i].args
            nb = sum(1 for a in args if not a.startswith("?") or a in bound)
            return (-nb, len(args) - nb, i)

        best = min(todo, key=score)
        todo.remove(best)
        positions = tuple(
            k for k, a in enumerate(body[best].args) if not a.startswith("?") or a in bound
        )
        plan.append((best, positions))
        bound.update(a for a in body[best].args if a.startswith("?"))
    return plan


class _Index:
    """Popped facts per predicate, hashed on the bound positions each plan needs."""

    def __init__(self) -> None:
        self.patterns: dict[str, set[tuple[int, ...]]] = {}
        self.tables: dict[tuple[str, tuple[int, ...]], dict[tuple[str, ...], list[tuple[str, ...]]]]
        self.tables = {}

    def need(self, predicate: str, positions: tuple[int, ...]) -> None:
        self.patterns.setdefault(predicate, set()).add(positions)
        self.tables.setdefault((predicate, positions), {})

    def add(self, predicate: str, args: tuple[str, ...]) -> None:
        for positions in self.patterns.get(predicate, ()):
            key = tuple(args[k] for k in positions)
            self.tables[(predicate, positions)].setdefault(key, []).append(args)

    def lookup(
        self, predicate: str, positions: tuple[int, ...], key: tuple[str, ...]
    ) -> list[tuple[str, ...]]:
        return self.tables[(predicate, positions)].get(key, [])


def ground(
    domain: m.Domain,
    problem: m.Problem,
    *,
    max_ground: int | None = None,
    progress: bool | None = None,
) -> GroundTask:
    """Ground ``domain``/``problem`` by relaxed reachability (see module docstring).

    ``max_ground`` bounds the expansion of quantifiers and unbound parameters
    (:class:`~hrli.compiler.ground_formula.GroundingBudget`; default
    :data:`~hrli.compiler.ground_formula.DEFAULT_MAX_GROUND`); ``progress``
    shows the assignments visited on stderr (see :mod:`hrli.progress`).
    """
    with progress_display.counting("grounding", unit="assignments", show=progress) as bar:

        def tick(used: int) -> None:
            bar.update(used - bar.n)

        return _ground(domain, problem, GroundingBudget(max_ground, tick))


def _ground(domain: m.Domain, problem: m.Problem, budget: GroundingBudget) -> GroundTask:
    norm = normalize(domain)
    objects = m.objects_by_type(domain, problem)
    members = {t: frozenset(objs) for t, objs in objects.items()}
    atoms = AtomTable()
    formulas = FormulaTable()
    init_facts = sorted({(a.predicate, tuple(t.name for t in a.args)) for a in problem.init})
    static_true = frozenset(f for f in init_facts if f[0] in norm.static)
    inst = Instantiator(atoms, formulas, objects, norm.static, static_true)
    inst.budget = budget

    def of_type(obj: str, types: tuple[str, ...]) -> bool:
        return any(obj in members.get(t, frozenset()) for t in types)

    # ---- rules ---------------------------------------------------------
    index = _Index()
    rules: list[_Rule] = []
    for schema in norm.actions + norm.axioms:
        variables = dict(schema.params)
        variables.update(schema.join_variables)
        body = schema.relaxed_body
        plans = [_plan(body, i) for i in range(len(body))]
        for i, plan in enumerate(plans):
            index.need(body[i].predicate, ())
            for j, positions in plan:
                index.need(body[j].predicate, positions)
        rules.append(_Rule(schema, body, variables, plans))
    triggers: dict[str, list[tuple[_Rule, int]]] = {}
    for rule in rules:
        for i, lit in enumerate(rule.body):
            triggers.setdefault(lit.predicate, []).append((rule, i))

    # ---- the fixpoint --------------------------------------------------
    reached: set[int] = set()
    queue: deque[tuple[str, tuple[str, ...]]] = deque()
    popped: set[tuple[str, tuple[str, ...]]] = set()
    waiting: dict[int, list[int]] = {}
    pending_count: list[int] = []
    pending_item: list[tuple[str, object]] = []
    seen: dict[int, set[tuple[str, ...]]] = {id(r.schema): set() for r in rules}
    fired_actions: list[GroundAction] = []
    fired_axioms: list[tuple[int, int, str]] = []  # (head, body, predicate)
    fluent_or_derived = norm.fluent | norm.derived

    def reach(atom: int) -> None:
        if atom in reached:
            return
        reached.add(atom)
        queue.append(atoms.atoms[atom])
        for p in waiting.pop(atom, ()):
            pending_count[p] -= 1
            if pending_count[p] == 0:
                fire(p)

    def wait_for(condition: int, item: tuple[str, object]) -> None:
        """Fire ``item`` once the positive top-level atoms of ``condition`` are reached."""
        pos, _neg, _rest = formulas.top_literals(condition)
        missing = sorted({a for a in pos if a not in reached})
        if not missing:
            run(item)
            return
        p = len(pending_count)
        pending_count.append(len(missing))
        pending_item.append(item)
        for a in missing:
            waiting.setdefault(a, []).append(p)

    def fire(p: int) -> None:
        run(pending_item[p])

    def run(item: tuple[str, object]) -> None:
        kind, payload = item
        if kind == "atom":
            assert isinstance(payload, int)
            reach(payload)
        elif kind == "action":
            assert isinstance(payload, GroundAction)
            fired_actions.append(payload)
            for eff in payload.effects:
                if not eff.negated:
                    wait_for(eff.condition, ("atom", eff.atom))
        else:
            assert isinstance(payload, tuple)
            head, body, pred = payload
            fired_axioms.append((head, body, pred))
            reach(head)

    def candidate(rule: _Rule, env: dict[str, str]) -> None:
        schema = rule.schema
        what = f"{'axiom' if schema.head is not None else 'action'} '{schema.name}'"
        budget.context = what
        free = [(v, t) for v, t in schema.params if v not in env]
        domains = [inst.domain_of(t) for _, t in free]
        if free:
            budget.enumerate(what, domains)
        for values in itertools.product(*domains):
            budget.spend()
            full = dict(env)
            full.update(zip((v for v, _ in free), values, strict=True))
            args = tuple(full[v] for v, _ in schema.params)
            done = seen[id(schema)]
            if args in done:
                continue
            done.add(args)
            pre = inst.ground(schema.precondition, full)
            if pre == FALSE:
                continue
            if schema.head is not None:
                head = atoms.intern(schema.head.predicate, args)
                wait_for(pre, ("axiom", (head, pre, schema.name)))
                continue
            effects: list[GroundEffect] = []
            for eff in schema.effects:
                lit = eff.literal
                if not eff.variables and eff.condition == N_TRUE:
                    # the common STRIPS case: an unconditional literal, no forall
                    eargs = tuple(full[a] if a.startswith("?") else a for a in lit.args)
                    effects.append(GroundEffect(TRUE, atoms.intern(lit.predicate, eargs),
                                                lit.negated))
                    continue
                names = [v for v, _ in eff.variables]
                edomains = [inst.domain_of(t) for _, t in eff.variables]
                budget.enumerate(f"a forall effect of {what}", edomains)
                inner = dict(full)
                for evalues in itertools.product(*edomains):
                    budget.spend()
                    inner.update(zip(names, evalues, strict=True))
                    cond = inst.ground(eff.condition, inner)
                    if cond == FALSE:
                        continue
                    eargs = tuple(inner.get(a, a) if a.startswith("?") else a for a in lit.args)
                    effects.append(GroundEffect(cond, atoms.intern(lit.predicate, eargs),
                                                lit.negated))
            name = m.ground_atom(schema.name, args)
            action = GroundAction(name, schema.name, args, pre, tuple(effects))
            wait_for(pre, ("action", action))

    def unify(lit: NLit, args: tuple[str, ...], env: dict[str, str],
              rule: _Rule) -> dict[str, str] | None:
        out = env
        copied = False
        for term, value in zip(lit.args, args, strict=True):
            if not term.startswith("?"):
                if term != value:
                    return None
                continue
            have = out.get(term)
            if have is None:
                if not of_type(value, rule.variables[term]):
                    return None
                if not copied:
                    out = dict(out)
                    copied = True
                out[term] = value
            elif have != value:
                return None
        return out

    def join(rule: _Rule, plan: list[tuple[int, tuple[int, ...]]], k: int,
             env: dict[str, str]) -> Iterator[dict[str, str]]:
        if k == len(plan):
            yield env
            return
        j, positions = plan[k]
        lit = rule.body[j]
        key = tuple(lit.args[p] if not lit.args[p].startswith("?") else env[lit.args[p]]
                    for p in positions)
        for args in index.lookup(lit.predicate, positions, key):
            new = unify(lit, args, env, rule)
            if new is not None:
                yield from join(rule, plan, k + 1, new)

    # Init facts: static ones are known, fluent ones are reached.
    for pred, args in init_facts:
        if pred in fluent_or_derived:
            reach(atoms.intern(pred, args))
        else:
            queue.append((pred, args))
    for rule in rules:
        if not rule.body:
            candidate(rule, {})
    while queue:
        fact = queue.popleft()
        if fact in popped:
            continue
        popped.add(fact)
        pred, args = fact
        index.add(pred, args)
        for rule, i in triggers.get(pred, ()):
            env = unify(rule.body[i], args, {}, rule)
            if env is None:
                continue
            for full in join(rule, rule.plans[i], 0, env):
                candidate(rule, {v: full[v] for v, _ in rule.schema.params if v in full})

    # ---- simplify with "never reached is false" ------------------------
    def value(atom: int) -> bool | None:
        return None if atom in reached else False

    memo: dict[int, int] = {}
    actions: dict[str, GroundAction] = {}
    for a in fired_actions:
        pre = formulas.restrict(a.precondition, value, memo)
        if pre == FALSE:
            continue
        effects = []
        for e in a.effects:
            cond = formulas.restrict(e.condition, value, memo)
            if cond == FALSE or (e.negated and e.atom not in reached):
                continue
            effects.append(GroundEffect(cond, e.atom, e.negated))
        actions[a.name] = GroundAction(a.name, a.schema, a.args, pre, tuple(effects))
    stratum_of = {p: k for k, layer in enumerate(norm.strata) for p in layer}
    axioms = []
    for head, rule_body, pred in fired_axioms:
        b = formulas.restrict(rule_body, value, memo)
        if b != FALSE:
            axioms.append(GroundAxiom(head, b, stratum_of[pred]))
    fluents = sorted((a for a in reached if atoms.atoms[a][0] in norm.fluent), key=atoms.name)
    derived = sorted((a for a in reached if atoms.atoms[a][0] in norm.derived), key=atoms.name)
    axioms.sort(key=lambda ax: (ax.stratum, atoms.name(ax.head), ax.body))
    init = frozenset(atoms.ids[f] for f in init_facts if f[0] in norm.fluent)
    return GroundTask(
        atoms, formulas, tuple(fluents), tuple(derived), init,
        tuple(actions[k] for k in sorted(actions)), tuple(axioms), len(norm.strata),
        static_true, objects, norm,
    )
