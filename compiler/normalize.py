"""ADL normalisation: the lifted model in a form the grounder can instantiate.

The PDDL model of :mod:`hrli.compiler.model` allows the full ADL condition
language (``and or not imply exists forall =``) and nested effects
(``and when forall``).  Grounding wants less: this module rewrites every
action schema and derived-predicate rule into

* a precondition in **negation normal form** (NNF): ``imply`` eliminated,
  negation pushed down to atoms and equalities, quantifiers kept (they range
  over the finite object set of their type and are expanded when the
  grounder instantiates the condition, :mod:`hrli.compiler.ground_formula`);
* a flat list of **literal effects** ``∀v̄: cond ▷ (¬)p(t̄)``: every ``forall``
  effect contributes its variables, every ``when`` its condition (nested
  conditions are conjoined), so the grounder never sees a nested effect;
* a **relaxed rule body**: the positive atoms that every satisfying
  assignment must make true (the top-level conjuncts, looking through
  top-level existentials, whose variables become extra join variables).  It
  drives relaxed reachability in :mod:`hrli.compiler.reachability`; negative
  literals, equalities, disjunctions and universals are dropped from it, which
  over-approximates the ground actions that can fire (sound, never missing
  one).

Bound variables are renamed apart (``?x`` becomes ``?x#3``) so that
substitution can never capture a name.  This follows the normalisation step
of Helmert, *Concise finite-domain representations for PDDL planning tasks*,
AIJ 173 (2009), Section 4 (doi:10.1016/j.artint.2008.10.013), except that
disjunctions are not split into several actions: a state would then count one
(state, ground action) pair twice when two disjuncts hold, and hrli counts
edges as such pairs.  Disjunctive and quantified conditions stay formulas
that the explorer evaluates per state.

Numeric effects (``increase (total-cost) 1``) never change the reachable
state space and are dropped; numeric conditions are not supported.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

from hrli.compiler import model as m
from hrli.errors import UnsupportedFeatureError

# --------------------------------------------------------------------------
# Normal-form conditions (lifted).  Terms are strings: a variable keeps its
# leading "?", anything else is an object or domain constant.


@dataclass(frozen=True, slots=True)
class NLit:
    """A literal ``p(t̄)`` or ``¬p(t̄)``."""

    predicate: str
    args: tuple[str, ...]
    negated: bool = False


@dataclass(frozen=True, slots=True)
class NEq:
    """``t1 = t2`` or ``t1 ≠ t2``."""

    left: str
    right: str
    negated: bool = False


@dataclass(frozen=True, slots=True)
class NAnd:
    """A conjunction in negation normal form."""
    parts: tuple[NF, ...]


@dataclass(frozen=True, slots=True)
class NOr:
    """A disjunction in negation normal form."""
    parts: tuple[NF, ...]


@dataclass(frozen=True, slots=True)
class NQuant:
    """``∀`` (``universal``) or ``∃`` over typed variables.

    Each variable comes with its allowed types (several for ``either``).
    """

    universal: bool
    variables: tuple[tuple[str, tuple[str, ...]], ...]
    body: NF


NF = NLit | NEq | NAnd | NOr | NQuant

N_TRUE = NAnd(())
N_FALSE = NOr(())


@dataclass(frozen=True, slots=True)
class NEffect:
    """One literal effect ``∀ variables: condition ▷ literal``."""

    variables: tuple[tuple[str, tuple[str, ...]], ...]
    condition: NF
    literal: NLit


@dataclass(frozen=True, slots=True)
class NSchema:
    """An action schema or a derived-predicate rule in normal form.

    For a rule, ``name`` is the derived predicate, ``params`` its parameters,
    ``effects`` empty and ``head`` the derived atom.  ``join_variables`` are
    the variables hoisted from top-level existentials: they take part in the
    relaxed join only and are projected away (the ground action stays
    ``(name params…)``).
    """

    name: str
    params: tuple[tuple[str, tuple[str, ...]], ...]
    precondition: NF
    effects: tuple[NEffect, ...] = ()
    relaxed_body: tuple[NLit, ...] = ()
    join_variables: tuple[tuple[str, tuple[str, ...]], ...] = ()
    head: NLit | None = None
    pos: m.SourcePos = field(default=m.NOWHERE, compare=False)


@dataclass(frozen=True, slots=True)
class NormalizedDomain:
    """The schemas plus the classification of predicates.

    ``fluent`` predicates occur in some effect, ``derived`` ones are heads of
    ``:derived`` rules, every other predicate is ``static``: its true atoms
    are exactly those of ``:init``.
    """

    actions: tuple[NSchema, ...]
    axioms: tuple[NSchema, ...]
    fluent: frozenset[str]
    derived: frozenset[str]
    static: frozenset[str]
    strata: tuple[tuple[str, ...], ...]


# --------------------------------------------------------------------------


class _Renamer:
    """Hands out fresh names for bound variables (``?x#1``, ``?x#2`` …)."""

    def __init__(self) -> None:
        self.counter = itertools.count(1)

    def fresh(self, name: str) -> str:
        return f"{name}#{next(self.counter)}"


def _term(t: m.Term, env: dict[str, str]) -> str:
    if isinstance(t, m.Variable):
        return env.get(t.name, t.name)
    return t.name


def _bind(
    params: tuple[m.TypedName, ...], env: dict[str, str], renamer: _Renamer
) -> tuple[tuple[tuple[str, tuple[str, ...]], ...], dict[str, str]]:
    inner = dict(env)
    out = []
    for p in params:
        new = renamer.fresh(p.name)
        inner[p.name] = new
        out.append((new, tuple(p.types)))
    return tuple(out), inner


def nnf(
    f: m.Formula, env: dict[str, str], renamer: _Renamer, negated: bool = False
) -> NF:
    """The negation normal form of ``f`` (negated if ``negated``).

    ``imply`` becomes ``¬a ∨ b``; De Morgan and quantifier duality push every
    negation to an atom or an equality.
    """
    if isinstance(f, m.Atom):
        return NLit(f.predicate, tuple(_term(t, env) for t in f.args), negated)
    if isinstance(f, m.Equals):
        return NEq(_term(f.left, env), _term(f.right, env), negated)
    if isinstance(f, m.Not):
        return nnf(f.arg, env, renamer, not negated)
    if isinstance(f, m.And | m.Or):
        parts = tuple(nnf(a, env, renamer, negated) for a in f.args)
        conj = isinstance(f, m.And) != negated
        return NAnd(parts) if conj else NOr(parts)
    if isinstance(f, m.Imply):
        left = nnf(f.left, env, renamer, not negated)
        right = nnf(f.right, env, renamer, negated)
        # a -> b  ==  ¬a ∨ b;   ¬(a -> b)  ==  a ∧ ¬b
        return NAnd((left, right)) if negated else NOr((left, right))
    if isinstance(f, m.Exists | m.Forall):
        variables, inner = _bind(f.params, env, renamer)
        body = nnf(f.body, inner, renamer, negated)
        universal = isinstance(f, m.Forall) != negated
        return NQuant(universal, variables, body)
    if isinstance(f, m.NumericComparison):
        raise UnsupportedFeatureError(
            "numeric conditions are not supported (hrli explores a finite, propositional "
            "state space)",
            f.pos if f.pos.line else None,
            hint="numeric effects on total-cost are fine; comparisons are not",
        )
    raise TypeError(f"not a formula: {f!r}")


def flatten_effect(
    e: m.Effect,
    env: dict[str, str],
    renamer: _Renamer,
    variables: tuple[tuple[str, tuple[str, ...]], ...] = (),
    conditions: tuple[NF, ...] = (),
) -> list[NEffect]:
    """Flatten nested ``and``/``forall``/``when`` effects into literal effects."""
    if isinstance(e, m.Literal):
        lit = NLit(e.atom.predicate, tuple(_term(t, env) for t in e.atom.args), e.negated)
        cond: NF = conditions[0] if len(conditions) == 1 else NAnd(conditions)
        return [NEffect(variables, cond, lit)]
    if isinstance(e, m.AndEffect):
        out: list[NEffect] = []
        for sub in e.effects:
            out.extend(flatten_effect(sub, env, renamer, variables, conditions))
        return out
    if isinstance(e, m.ForallEffect):
        new_vars, inner = _bind(e.params, env, renamer)
        return flatten_effect(e.effect, inner, renamer, variables + new_vars, conditions)
    if isinstance(e, m.WhenEffect):
        cond = nnf(e.condition, env, renamer)
        return flatten_effect(e.effect, env, renamer, variables, conditions + (cond,))
    if isinstance(e, m.NumericEffect):
        return []  # bookkeeping (action costs): no influence on reachable states
    raise TypeError(f"not an effect: {e!r}")


def relaxed_body(
    f: NF,
) -> tuple[list[NLit], list[tuple[str, tuple[str, ...]]]]:
    """Positive atoms every model of ``f`` satisfies, and the hoisted variables.

    Looks through top-level conjunctions and existentials only; what it drops
    makes the relaxation weaker, never unsound.
    """
    atoms: list[NLit] = []
    hoisted: list[tuple[str, tuple[str, ...]]] = []

    def walk(g: NF) -> None:
        if isinstance(g, NLit):
            if not g.negated:
                atoms.append(g)
        elif isinstance(g, NAnd):
            for p in g.parts:
                walk(p)
        elif isinstance(g, NQuant) and not g.universal:
            hoisted.extend(g.variables)
            walk(g.body)

    walk(f)
    return atoms, hoisted


def free_variables(f: NF) -> frozenset[str]:
    """Variables of ``f`` not bound inside it."""
    if isinstance(f, NLit):
        return frozenset(a for a in f.args if a.startswith("?"))
    if isinstance(f, NEq):
        return frozenset(a for a in (f.left, f.right) if a.startswith("?"))
    if isinstance(f, NAnd | NOr):
        out: frozenset[str] = frozenset()
        for p in f.parts:
            out |= free_variables(p)
        return out
    return free_variables(f.body) - {v for v, _ in f.variables}


def _predicates_in(f: NF, out: dict[str, set[bool]]) -> None:
    """Record each predicate of ``f`` with the polarities it occurs in."""
    if isinstance(f, NLit):
        out.setdefault(f.predicate, set()).add(f.negated)
    elif isinstance(f, NAnd | NOr):
        for p in f.parts:
            _predicates_in(p, out)
    elif isinstance(f, NQuant):
        _predicates_in(f.body, out)


def stratify(axioms: tuple[NSchema, ...], derived: frozenset[str]) -> tuple[tuple[str, ...], ...]:
    """Split derived predicates into strata (Apt, Blair & Walker 1988).

    A predicate that depends negatively on a derived predicate sits in a
    strictly higher stratum than it; a positive dependency allows the same
    stratum.  Raises when the rules are not stratifiable (negation through a
    cycle), which PDDL 2.2 forbids (Edelkamp & Hoffmann, *PDDL2.2*, 2004).
    """
    level = {p: 0 for p in sorted(derived)}
    deps: list[tuple[str, str, bool]] = []  # (head, body predicate, negative?)
    for ax in axioms:
        assert ax.head is not None
        pols: dict[str, set[bool]] = {}
        _predicates_in(ax.precondition, pols)
        for pred in sorted(pols):
            if pred in derived:
                for neg in sorted(pols[pred]):
                    deps.append((ax.head.predicate, pred, neg))
    n = len(level)
    changed = True
    while changed:
        changed = False
        for head, body, neg in deps:
            need = level[body] + (1 if neg else 0)
            if level[head] < need:
                level[head] = need
                changed = True
                if level[head] > n:
                    bad = next(a for a in axioms if a.head is not None and a.head.predicate == head)
                    raise UnsupportedFeatureError(
                        f"derived predicate {head!r} depends negatively on itself through a "
                        "cycle: the axioms are not stratifiable",
                        bad.pos if bad.pos.line else None,
                    )
    top = max(level.values(), default=-1)
    return tuple(
        tuple(sorted(p for p, lv in level.items() if lv == k)) for k in range(top + 1)
    )


def normalize(domain: m.Domain) -> NormalizedDomain:
    """Normalise every action schema and derived-predicate rule of ``domain``."""
    renamer = _Renamer()
    actions: list[NSchema] = []
    for a in domain.actions:
        # MA-PDDL's ``:agent ?a`` is the first argument of the ground action
        # unless it is also a parameter (docs/task-language.md, task.py's
        # ``ground_parameters``); ownership patterns count positions so.
        declared = a.params
        if a.agent is not None and all(p.name != a.agent.name for p in a.params):
            declared = (a.agent, *a.params)
        params = tuple((p.name, tuple(p.types)) for p in declared)
        env = {p.name: p.name for p in declared}
        pre = nnf(a.precondition, env, renamer)
        effects = tuple(flatten_effect(a.effect, env, renamer))
        body, hoisted = relaxed_body(pre)
        actions.append(
            NSchema(a.name, params, pre, effects, tuple(body), tuple(hoisted), None, a.pos)
        )
    axioms: list[NSchema] = []
    for d in domain.derived:
        params = tuple((p.name, tuple(p.types)) for p in d.predicate.params)
        env = {p.name: p.name for p in d.predicate.params}
        pre = nnf(d.body, env, renamer)
        body, hoisted = relaxed_body(pre)
        head = NLit(d.predicate.name, tuple(p.name for p in d.predicate.params))
        axioms.append(
            NSchema(d.predicate.name, params, pre, (), tuple(body), tuple(hoisted), head, d.pos)
        )
    derived = frozenset(d.predicate.name for d in domain.derived)
    fluent = frozenset(e.literal.predicate for a in actions for e in a.effects) - derived
    every = {p.name for p in domain.predicates}
    static = frozenset(every - fluent - derived)
    strata = stratify(tuple(axioms), derived)
    return NormalizedDomain(tuple(actions), tuple(axioms), fluent, derived, static, strata)
