"""Semantic checks of a parsed PDDL domain and problem.

The parser (:mod:`hrli.compiler.pddl`) only knows the shape of the text; this
module knows what the names mean.  It reports, each at the position of the
offending token and with the nearest known name as a hint:

* undeclared types, predicates, functions, constants/objects and variables
  (a variable used outside the scope of the parameters/quantifiers that bind
  it is *free*);
* wrong arity of an atom or function term;
* a type mismatch in an initial fact (an argument whose declared type is not
  a subtype of the predicate's parameter type);
* duplicate names: types, predicates, functions, actions, constants/objects,
  parameters of one action, predicate or quantifier;
* a problem whose ``(:domain name)`` is not the domain's name;
* a requirement used but not declared.  What "used" means follows the PDDL
  3.1 BNF (Kovacs 2011), where each construct is annotated with the flag that
  licenses it; the flags that imply others (``:adl``,
  ``:quantified-preconditions``, ``:fluents``) are expanded first.  Domain and
  problem are checked together: a problem may declare extra requirements and
  its goal may use features the domain's actions do not.

The policy for requirement flags is in ``docs/pddl.md``: a flag that is used
but not declared is inferred, with a *warning* naming the first use (as Fast
Downward does; IPC files and the PDDL that unified-planning writes omit
flags), and ``strict=True`` makes every warning an error.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from hrli.compiler.model import (
    Action,
    And,
    AndEffect,
    Atom,
    BinaryOp,
    Domain,
    Effect,
    Equals,
    Exists,
    Forall,
    ForallEffect,
    Formula,
    FunctionTerm,
    Imply,
    Literal,
    Not,
    Number,
    NumericComparison,
    NumericEffect,
    NumericExpr,
    Or,
    Problem,
    Term,
    TypedName,
    Variable,
    WhenEffect,
    type_closure,
)
from hrli.errors import InternalError, PDDLSemanticError, SourcePos, did_you_mean

__all__ = ["PDDLWarning", "REQUIREMENT_IMPLIES", "check", "check_domain", "check_problem"]

#: Flags that stand for a set of others (PDDL 3.1 BNF, "Requirements").
REQUIREMENT_IMPLIES: dict[str, tuple[str, ...]] = {
    ":adl": (
        ":strips",
        ":typing",
        ":disjunctive-preconditions",
        ":equality",
        ":quantified-preconditions",
        ":existential-preconditions",
        ":universal-preconditions",
        ":conditional-effects",
    ),
    ":quantified-preconditions": (":existential-preconditions", ":universal-preconditions"),
    ":fluents": (":numeric-fluents", ":object-fluents"),
    ":timed-initial-literals": (":durative-actions",),
}

# Requirements that license numeric bookkeeping.
_NUMERIC = (":action-costs", ":numeric-fluents", ":fluents")


class PDDLWarning(UserWarning):
    """A questionable but accepted construct, with the position that shows it."""

    def __init__(self, message: str, pos: SourcePos, hint: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.pos = pos
        self.hint = hint

    def __repr__(self) -> str:
        return f"PDDLWarning({self.message!r}, {self.pos!r}, hint={self.hint!r})"

    def __str__(self) -> str:
        text = f"{self.pos}: warning: {self.message}"
        return text + (f" (hint: {self.hint})" if self.hint else "")


class _Checker:
    """One run of the checks over a domain and (optionally) a problem."""

    def __init__(
        self,
        domain: Domain,
        sources: Mapping[str, str] | None,
        strict: bool,
    ) -> None:
        self.domain = domain
        self.sources = sources or {}
        self.strict = strict
        self.warnings: list[PDDLWarning] = []
        self.types: dict[str, SourcePos] = {"object": domain.pos}
        self.closure: dict[str, frozenset[str]] = {}
        self.predicates: dict[str, tuple[TypedName, ...]] = {}
        self.derived: set[str] = set()
        self.functions: dict[str, tuple[TypedName, ...]] = {}
        self.constants: dict[str, TypedName] = {}
        self.objects: dict[str, TypedName] = {}
        # Requirement flags declared (expanded) and the first use of each flag.
        self.declared: set[str] = set()
        # flag -> (position, description) of its first use.
        self.used: dict[str, tuple[SourcePos, str]] = {}
        # Where the checker is, for messages: " in action 'move'" (the
        # breadcrumb a syntax error gets as well).
        self.context = ""

    # -- reporting ---------------------------------------------------------

    def error(self, message: str, pos: SourcePos, hint: str | None = None) -> PDDLSemanticError:
        lines = self.sources.get(pos.file)
        line = None
        if lines is not None and pos.line >= 1:
            split = lines.splitlines()
            line = split[pos.line - 1] if pos.line <= len(split) else None
        return PDDLSemanticError(message + self.context, pos, source_line=line, hint=hint)

    def use(self, flag: str, pos: SourcePos, what: str) -> None:
        """Record that the text at ``pos`` (described by ``what``) needs ``flag``."""
        if flag not in self.used:
            self.used[flag] = (pos, what)

    def declare(self, flags: Iterable[str]) -> None:
        stack = list(flags)
        while stack:
            flag = stack.pop()
            if flag not in self.declared:
                self.declared.add(flag)
                stack.extend(REQUIREMENT_IMPLIES.get(flag, ()))

    # -- domain ------------------------------------------------------------

    def check_domain(self) -> None:
        d = self.domain
        self.declare(d.requirements or (":strips",))
        self._types()
        self.constants = self._declare_objects(d.constants, "constant", {})
        for tn in self.constants.values():
            self._typed(tn, "constant")
        self._predicates()
        self._functions()
        seen: dict[str, SourcePos] = {}
        for action in d.actions:
            if action.name in seen:
                raise self.error(
                    f"duplicate action '{action.name}'",
                    action.pos,
                    hint=f"the first one is at line {seen[action.name].line}",
                )
            seen[action.name] = action.pos
            self._action(action)
        for dp in d.derived:
            self.use(":derived-predicates", dp.pos, "':derived'")
            scope = self._scope(dp.predicate.params, {}, "parameter of the derived predicate")
            self.context = f" in derived predicate '{dp.predicate.name}'"
            self._gd(dp.body, scope, "the body of a derived predicate")
            self.context = ""

    def _types(self) -> None:
        parents: dict[str, tuple[str, ...]] = {}
        for decl in self.domain.types:
            self.use(":typing", decl.pos, "'(:types'")
            if decl.name in parents:
                if set(decl.parents) <= set(parents[decl.name]):
                    raise self.error(
                        f"duplicate type '{decl.name}'",
                        decl.pos,
                        hint=f"the first declaration is at line {self.types[decl.name].line}",
                    )
                # IPC's Storage declares `area - object` and later `area -
                # surface`: read as one type with both supertypes.
                self.warn(
                    f"type '{decl.name}' is declared again with another supertype; "
                    "both supertypes apply",
                    decl.pos,
                )
                parents[decl.name] = parents[decl.name] + decl.parents
                continue
            if decl.name == "number":
                raise self.error(
                    "'number' is reserved for numeric functions; it cannot be a type", decl.pos
                )
            parents[decl.name] = decl.parents
            self.types[decl.name] = decl.pos
        # A supertype that is only named (`(:types truck - vehicle)`) is read
        # as declared: the BNF's <types-def> does not ask for more.  It may be
        # a typo, though, so it gets a warning (no corpus domain does this).
        for decl in self.domain.types:
            for parent in decl.parents:
                if parent not in self.types:
                    hint = did_you_mean(parent, self.types) or f"add '{parent}' to (:types …)"
                    self.types[parent] = decl.pos
                    self.warn(
                        f"type '{parent}' (the supertype of '{decl.name}') is not declared",
                        decl.pos,
                        hint=hint,
                    )
            if len(decl.parents) > 1:
                self.use(":typing", decl.pos, "'either'")
        self.closure = type_closure(self.domain)
        for decl in self.domain.types:
            if decl.name != "object" and any(
                decl.name in self.closure.get(p, frozenset()) for p in decl.parents
            ):
                raise self.error(
                    f"type '{decl.name}' is its own supertype (a cycle in :types)", decl.pos
                )

    def _type_ref(self, name: str, pos: SourcePos) -> None:
        if name not in self.types:
            raise self.error(
                f"undeclared type '{name}'",
                pos,
                hint=did_you_mean(name, self.types) or "declare it in (:types …)",
            )

    def _typed(self, tn: TypedName, what: str) -> None:
        """Check the type(s) of one declared name and record :typing use."""
        if tn.types == ("object",):
            return
        positions = tn.type_pos or (tn.pos,) * len(tn.types)
        for t, p in zip(tn.types, positions, strict=True):
            self._type_ref(t, p)
            self.use(":typing", p, f"the type of {what} '{tn.name}'")
        if len(tn.types) > 1:
            self.use(":typing", positions[0], "'either'")

    def _declare_objects(
        self, names: Iterable[TypedName], what: str, known: Mapping[str, TypedName]
    ) -> dict[str, TypedName]:
        """Declared objects (or constants) by name; a name may be declared once.

        An object may not repeat a domain constant either: constants and
        objects share one namespace (Fast Downward rejects this as well).
        """
        out: dict[str, TypedName] = {}
        for tn in names:
            first = out.get(tn.name)
            if first is not None:
                other = "" if first.types == tn.types else " with a different type"
                raise self.error(
                    f"duplicate {what} '{tn.name}'{other}",
                    tn.pos,
                    hint=f"the first declaration is at line {first.pos.line}",
                )
            if tn.name in known:
                raise self.error(
                    f"object '{tn.name}' is already a constant of the domain",
                    tn.pos,
                    hint="remove it from (:objects …): constants are objects of every problem",
                )
            out[tn.name] = tn
        return out

    def warn(self, message: str, pos: SourcePos, hint: str | None = None) -> None:
        if self.strict:
            raise self.error(message, pos, hint)
        self.warnings.append(PDDLWarning(message + self.context, pos, hint))

    def _params(
        self, params: Iterable[TypedName], what: str, *, lenient: bool = False
    ) -> dict[str, TypedName]:
        out: dict[str, TypedName] = {}
        for tn in params:
            if tn.name in out and lenient:
                # The variables of a predicate skeleton only document it, so a
                # repeated one (IPC's logistics00: `(in ?obj ?obj)`) is harmless.
                self.warn(f"duplicate {what} '{tn.name}'", tn.pos)
                self._typed(tn, what)
                continue
            if tn.name in out:
                raise self.error(
                    f"duplicate {what} '{tn.name}'",
                    tn.pos,
                    hint=f"the first one is at column {out[tn.name].pos.column}",
                )
            self._typed(tn, what)
            out[tn.name] = tn
        return out

    def _predicates(self) -> None:
        for p in self.domain.predicates:
            if p.name in self.predicates:
                raise self.error(f"duplicate predicate '{p.name}'", p.pos)
            if p.name == "=":
                raise self.error("'=' is built in and cannot be declared", p.pos)
            self._params(p.params, f"parameter of predicate '{p.name}'", lenient=True)
            self.predicates[p.name] = p.params
        for dp in self.domain.derived:
            pred = dp.predicate
            if pred.name in self.predicates and pred.name not in self.derived:
                # PDDL 3.1 lets a derived predicate be declared in :predicates;
                # its arity must then agree.
                declared = self.predicates[pred.name]
                if len(declared) != len(pred.params):
                    raise self.error(
                        f"derived predicate '{pred.name}' has {len(pred.params)} parameter(s) "
                        f"but is declared with {len(declared)}",
                        pred.pos,
                    )
            elif pred.name not in self.predicates:
                self._params(pred.params, f"parameter of derived predicate '{pred.name}'")
                self.predicates[pred.name] = pred.params
            self.derived.add(pred.name)

    def _functions(self) -> None:
        for f in self.domain.functions:
            # :action-costs (PDDL 3.1) licenses any function whose only use is as
            # the increment of total-cost; other uses are flagged where they occur.
            self.use(":action-costs", f.pos, f"the function '{f.name}'")
            if f.name in self.functions:
                raise self.error(f"duplicate function '{f.name}'", f.pos)
            if f.name in self.predicates:
                raise self.error(f"'{f.name}' is both a predicate and a function", f.pos)
            if f.type != "number":
                raise self.error(
                    f"function '{f.name}' has type '{f.type}': object fluents are not supported",
                    f.pos,
                    hint="only numeric functions (- number) are parsed",
                )
            self._params(f.params, f"parameter of function '{f.name}'")
            self.functions[f.name] = f.params

    def _scope(
        self, params: Iterable[TypedName], outer: Mapping[str, TypedName], what: str
    ) -> dict[str, TypedName]:
        inner = self._params(params, what)
        scope = dict(outer)
        scope.update(inner)  # a quantifier may shadow an outer variable
        return scope

    def _action(self, action: Action) -> None:
        what = f"parameter of action '{action.name}'"
        params = list(action.params)
        if action.agent is not None:
            # MA-PDDL: the agent variable is bound by the action like a parameter.
            if any(p.name == action.agent.name for p in params):
                # Some MA-PDDL files list the agent again in :parameters; the
                # types must then agree.
                other = next(p for p in params if p.name == action.agent.name)
                if other.types != action.agent.types and action.agent.types != ("object",):
                    raise self.error(
                        f"agent '{action.agent.name}' is also a parameter with another type",
                        other.pos,
                    )
            else:
                params.insert(0, action.agent)
        scope = self._scope(params, {}, what)
        self.context = f" in action '{action.name}'"
        self._gd(action.precondition, scope, "a precondition")
        self._effect(action.effect, scope)
        self.context = ""

    # -- formulas ----------------------------------------------------------

    def _term(self, term: Term, scope: Mapping[str, TypedName]) -> None:
        if isinstance(term, Variable):
            if term.name not in scope:
                hint = did_you_mean(term.name, scope) or (
                    "bind it in :parameters or a forall/exists"
                    if scope
                    else "no variable is bound here"
                )
                raise self.error(f"free variable '{term.name}'", term.pos, hint=hint)
        elif term.name not in self.constants and term.name not in self.objects:
            pool = list(self.constants) + list(self.objects)
            where = "constant or object" if self.objects else "constant"
            raise self.error(
                f"undeclared {where} '{term.name}'",
                term.pos,
                hint=did_you_mean(term.name, pool)
                or "declare it in (:constants …) or (:objects …)",
            )

    def _atom(self, atom: Atom, scope: Mapping[str, TypedName]) -> None:
        params = self.predicates.get(atom.predicate)
        if params is None:
            raise self.error(
                f"undeclared predicate '{atom.predicate}'",
                atom.pos,
                hint=did_you_mean(atom.predicate, self.predicates),
            )
        if len(params) != len(atom.args):
            raise self.error(
                f"predicate '{atom.predicate}' takes {len(params)} argument(s), "
                f"{len(atom.args)} given",
                atom.pos,
                hint=f"declared as ({atom.predicate}" + "".join(f" {p.name}" for p in params) + ")",
            )
        for arg in atom.args:
            self._term(arg, scope)

    def _gd(
        self,
        f: Formula,
        scope: Mapping[str, TypedName],
        where: str,
    ) -> None:
        """Check a goal description; ``where`` names the context in messages."""
        if isinstance(f, Atom):
            self._atom(f, scope)
        elif isinstance(f, And):
            for g in f.args:
                self._gd(g, scope, where)
        elif isinstance(f, Not):
            if isinstance(f.arg, (Atom, Equals)):
                if isinstance(f.arg, Atom):
                    # (not <atomic formula>): :negative-preconditions, or the
                    # general (not <GD>) of :disjunctive-preconditions.
                    self.use(":negative-preconditions", f.pos, f"'not' in {where}")
            else:
                what = f"'not' over a compound formula in {where}"
                self.use(":disjunctive-preconditions", f.pos, what)
            self._gd(f.arg, scope, where)
        elif isinstance(f, Or):
            self.use(":disjunctive-preconditions", f.pos, f"'or' in {where}")
            for g in f.args:
                self._gd(g, scope, where)
        elif isinstance(f, Imply):
            self.use(":disjunctive-preconditions", f.pos, f"'imply' in {where}")
            self._gd(f.left, scope, where)
            self._gd(f.right, scope, where)
        elif isinstance(f, (Exists, Forall)):
            kind = "exists" if isinstance(f, Exists) else "forall"
            flag = ":existential-preconditions" if kind == "exists" else ":universal-preconditions"
            self.use(flag, f.pos, f"'{kind}' in {where}")
            inner = self._scope(f.params, scope, f"variable of '{kind}'")
            self._gd(f.body, inner, where)
        elif isinstance(f, Equals):
            self.use(":equality", f.pos, f"'=' in {where}")
            self._term(f.left, scope)
            self._term(f.right, scope)
        elif isinstance(f, NumericComparison):
            self.use(":numeric-fluents", f.pos, f"a numeric comparison in {where}")
            self._fexp(f.left, scope)
            self._fexp(f.right, scope)
        else:  # pragma: no cover - the model has no other formula node
            raise InternalError(f"unknown formula node {type(f).__name__}")

    def _fterm(self, ft: FunctionTerm, scope: Mapping[str, TypedName]) -> None:
        params = self.functions.get(ft.name)
        if params is None:
            hint = did_you_mean(ft.name, self.functions) or "declare it in (:functions …)"
            raise self.error(f"undeclared function '{ft.name}'", ft.pos, hint=hint)
        if len(params) != len(ft.args):
            raise self.error(
                f"function '{ft.name}' takes {len(params)} argument(s), {len(ft.args)} given",
                ft.pos,
            )
        for arg in ft.args:
            self._term(arg, scope)

    def _fexp(self, e: NumericExpr, scope: Mapping[str, TypedName]) -> None:
        if isinstance(e, FunctionTerm):
            self._fterm(e, scope)
        elif isinstance(e, BinaryOp):
            self._fexp(e.left, scope)
            self._fexp(e.right, scope)
        elif not isinstance(e, Number):  # pragma: no cover
            raise InternalError(f"unknown numeric node {type(e).__name__}")

    def _effect(self, e: Effect, scope: Mapping[str, TypedName]) -> None:
        if isinstance(e, Literal):
            self._atom(e.atom, scope)
            if e.atom.predicate in self.derived:
                raise self.error(
                    f"derived predicate '{e.atom.predicate}' cannot occur in an effect",
                    e.atom.pos,
                    hint="derived predicates are defined by their :derived rule only",
                )
        elif isinstance(e, AndEffect):
            for sub in e.effects:
                self._effect(sub, scope)
        elif isinstance(e, ForallEffect):
            # PDDL 3.1 BNF: <c-effect> ::= (forall …) requires :conditional-effects.
            self.use(":conditional-effects", e.pos, "'forall' in an effect")
            self._effect(e.effect, self._scope(e.params, scope, "variable of 'forall'"))
        elif isinstance(e, WhenEffect):
            self.use(":conditional-effects", e.pos, "'when'")
            self._gd(e.condition, scope, "the condition of 'when'")
            self._effect(e.effect, scope)
        elif isinstance(e, NumericEffect):
            self._fterm(e.target, scope)
            self._fexp(e.value, scope)
            if _is_cost_bookkeeping(e):
                self.use(":action-costs", e.pos, f"'{e.op}' of total-cost")
            else:
                self.use(":numeric-fluents", e.pos, f"the numeric effect '{e.op}'")
        else:  # pragma: no cover
            raise InternalError(f"unknown effect node {type(e).__name__}")

    # -- problem -----------------------------------------------------------

    def check_problem(self, problem: Problem) -> None:
        if problem.domain_name != self.domain.name:
            raise self.error(
                f"problem '{problem.name}' is for domain '{problem.domain_name}', "
                f"but the domain is '{self.domain.name}'",
                problem.domain_pos if problem.domain_pos.line else problem.pos,
                hint=f"write (:domain {self.domain.name})",
            )
        self.declare(problem.requirements)
        self.objects = self._declare_objects(problem.objects, "object", self.constants)
        for tn in self.objects.values():
            self._typed(tn, "object")
        closure = self.closure or type_closure(self.domain)
        everything = {**self.constants, **self.objects}
        # Supertypes of each object (for the type check of initial facts).
        object_types: dict[str, frozenset[str]] = {}
        for name, tn in everything.items():
            sup: set[str] = set()
            for t in tn.types:
                sup |= closure.get(t, {t, "object"})
            object_types[name] = frozenset(sup)
        empty: dict[str, TypedName] = {}
        self.context = " in :init"
        for atom in problem.init:
            self._atom(atom, empty)
            if atom.predicate in self.derived:
                raise self.error(
                    f"derived predicate '{atom.predicate}' cannot be set in :init",
                    atom.pos,
                )
            params = self.predicates[atom.predicate]
            for arg, param in zip(atom.args, params, strict=True):
                if param.types == ("object",):
                    continue
                if not object_types[arg.name].intersection(param.types):
                    obj = everything[arg.name]
                    raise self.error(
                        f"'{arg.name}' has type '{' '.join(obj.types)}', but argument "
                        f"'{param.name}' of '{atom.predicate}' needs "
                        + (
                            f"'{param.types[0]}'"
                            if len(param.types) == 1
                            else "one of " + ", ".join(f"'{t}'" for t in param.types)
                        ),
                        arg.pos,
                    )
        for fact in problem.numeric_init:
            self._fterm(fact.function, empty)
            self.use(":action-costs", fact.pos, f"the initial value of '{fact.function.name}'")
        self.context = " in the goal"
        self._gd(problem.goal, empty, "the goal")
        self.context = ""
        if problem.metric is not None:
            _, expr = problem.metric
            if isinstance(expr, FunctionTerm) and expr.name == "total-time" and not expr.args:
                pass  # built in: the makespan of a plan
            else:
                self._fexp(expr, empty)
            if _is_total_cost_expr(expr):
                self.use(":action-costs", problem.pos, ":metric total-cost")
            elif not (isinstance(expr, FunctionTerm) and expr.name == "total-time"):
                self.use(":numeric-fluents", problem.pos, "a numeric :metric")

    # -- requirements ------------------------------------------------------

    def check_requirements(self) -> None:
        def where(item: tuple[str, tuple[SourcePos, str]]) -> tuple[str, int, int]:
            pos = item[1][0]
            return (pos.file, pos.line, pos.column)

        for flag, (pos, what) in sorted(self.used.items(), key=where):
            if flag in self.declared or flag == ":strips":
                continue
            if flag == ":negative-preconditions" and ":disjunctive-preconditions" in self.declared:
                continue  # (not <GD>) of :disjunctive-preconditions covers literals
            if flag == ":action-costs" and any(f in self.declared for f in _NUMERIC):
                continue
            # Inferred, as Fast Downward does: the use says what the domain needs.
            self.warn(
                f"{what} needs the requirement '{flag}', which is not declared",
                pos,
                f"add {flag} to (:requirements …)",
            )


def _is_total_cost(name: str, args: tuple[object, ...]) -> bool:
    return name == "total-cost" and not args


def _is_total_cost_expr(e: NumericExpr) -> bool:
    return isinstance(e, FunctionTerm) and _is_total_cost(e.name, e.args)


def _is_cost_bookkeeping(e: NumericEffect) -> bool:
    """``(increase (total-cost) k)`` with a constant or function term k (:action-costs)."""
    return (
        e.op == "increase"
        and _is_total_cost_expr(e.target)
        and isinstance(e.value, (Number, FunctionTerm))
    )


def check_domain(
    domain: Domain, *, sources: Mapping[str, str] | None = None, strict: bool = False
) -> list[PDDLWarning]:
    """Check a domain on its own; return the warnings, raise on the first error."""
    checker = _Checker(domain, sources, strict)
    checker.check_domain()
    checker.check_requirements()
    return checker.warnings


def check_problem(
    domain: Domain,
    problem: Problem,
    *,
    sources: Mapping[str, str] | None = None,
    strict: bool = False,
) -> list[PDDLWarning]:
    """Check a domain and a problem together (the requirement check spans both)."""
    checker = _Checker(domain, sources, strict)
    checker.check_domain()
    checker.check_problem(problem)
    checker.check_requirements()
    return checker.warnings


check = check_problem
