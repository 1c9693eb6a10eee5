"""The typed, frozen model of a PDDL domain/problem and of a task file.

Every node is an immutable, slotted dataclass carrying the :class:`SourcePos`
it came from, so that any later stage can point a user at the text that
caused a problem (docs/architecture.md §8).  Positions do not take part in equality:
two formulas that say the same thing are equal wherever they were written,
which the round-trip tests rely on.

Names are stored lower-case: PDDL identifiers are case-insensitive
(McDermott et al., *PDDL — The Planning Domain Definition Language*, 1998,
§2), so ``(On ?x ?y)`` and ``(on ?x ?y)`` are one predicate.

The grammar lives in ``grammars/pddl.lark`` and ``grammars/task.lark``; the
parsers in :mod:`hrli.compiler.pddl` and :mod:`hrli.compiler.task` build these
objects.  This module imports nothing but the neutral error module.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from hrli.errors import SourcePos

NOWHERE = SourcePos("<generated>", 0, 0)


def _pos() -> SourcePos:
    return field(default=NOWHERE, compare=False, repr=False)


# --------------------------------------------------------------------------
# Terms


@dataclass(frozen=True, slots=True)
class Variable:
    """A variable such as ``?x`` (``name`` keeps its ``?`` prefix)."""

    name: str
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Constant:
    """An object or domain constant."""

    name: str
    pos: SourcePos = _pos()


Term = Variable | Constant


@dataclass(frozen=True, slots=True)
class TypedName:
    """A declared name with its type(s): ``?x - (either a b)`` or ``c11 - cell``.

    ``types`` is a tuple because of ``either``; untyped names get
    ``("object",)``.
    """

    name: str
    types: tuple[str, ...] = ("object",)
    pos: SourcePos = _pos()
    #: Where each entry of ``types`` was written (empty when implicit), so an
    #: undeclared type can be reported at its own column.
    type_pos: tuple[SourcePos, ...] = field(default=(), compare=False, repr=False)


# --------------------------------------------------------------------------
# Goal descriptions (preconditions, goals, derived-predicate bodies)


@dataclass(frozen=True, slots=True)
class Atom:
    """``(pred t1 … tn)``."""

    predicate: str
    args: tuple[Term, ...] = ()
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Equals:
    """``(= t1 t2)`` (requirement ``:equality``)."""

    left: Term
    right: Term
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Not:
    """``(not φ)``."""
    arg: Formula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class And:
    """``(and φ1 … φn)``; ``And(())`` is true."""
    args: tuple[Formula, ...]
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Or:
    """``(or φ1 … φn)``; ``Or(())`` is false."""
    args: tuple[Formula, ...]
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Imply:
    """``(imply φ ψ)``."""
    left: Formula
    right: Formula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Exists:
    """``(exists (?x - t …) φ)``."""
    params: tuple[TypedName, ...]
    body: Formula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Forall:
    """``(forall (?x - t …) φ)``."""
    params: tuple[TypedName, ...]
    body: Formula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class NumericComparison:
    """``(< f e)`` and friends: parsed for coverage, not supported in grounding."""

    op: str
    left: NumericExpr
    right: NumericExpr
    pos: SourcePos = _pos()


Formula = Atom | Equals | Not | And | Or | Imply | Exists | Forall | NumericComparison

#: The empty conjunction ``(and)``, i.e. "true".
TRUE = And(())


# --------------------------------------------------------------------------
# Numeric expressions (only as far as ``total-cost`` bookkeeping needs)


@dataclass(frozen=True, slots=True)
class FunctionTerm:
    """``(f t1 … tn)`` for a declared function (e.g. ``(total-cost)``)."""

    name: str
    args: tuple[Term, ...] = ()
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Number:
    """A numeric constant."""
    value: float
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class BinaryOp:
    """A numeric expression ``(op left right)`` with ``op`` one of ``+ - * /``."""
    op: str  # + - * /
    left: NumericExpr
    right: NumericExpr
    pos: SourcePos = _pos()


NumericExpr = FunctionTerm | Number | BinaryOp


# --------------------------------------------------------------------------
# Effects


@dataclass(frozen=True, slots=True)
class Literal:
    """An add (``negated=False``) or delete (``negated=True``) effect."""

    atom: Atom
    negated: bool = False
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class AndEffect:
    """``(and e1 … en)`` in an effect."""
    effects: tuple[Effect, ...]
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class ForallEffect:
    """``(forall (?x - t …) e)``: the effect for every binding of the parameters."""
    params: tuple[TypedName, ...]
    effect: Effect
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class WhenEffect:
    """``(when φ e)``: the conditional effect ``e`` where ``φ`` holds before the action."""
    condition: Formula
    effect: Effect
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class NumericEffect:
    """``(increase (total-cost) 1)`` etc.: bookkeeping that never changes the state space."""

    op: str  # increase decrease assign scale-up scale-down
    target: FunctionTerm
    value: NumericExpr
    pos: SourcePos = _pos()


Effect = Literal | AndEffect | ForallEffect | WhenEffect | NumericEffect


# --------------------------------------------------------------------------
# Domain


@dataclass(frozen=True, slots=True)
class TypeDecl:
    """A type and its parent type(s); ``object`` is the implicit root."""

    name: str
    parents: tuple[str, ...] = ("object",)
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Predicate:
    """A predicate declared in ``(:predicates …)`` with its typed parameters."""
    name: str
    params: tuple[TypedName, ...] = ()
    pos: SourcePos = _pos()

    @property
    def arity(self) -> int:
        """Number of parameters."""
        return len(self.params)


@dataclass(frozen=True, slots=True)
class FunctionDecl:
    """A numeric fluent declared in ``(:functions …)``."""
    name: str
    params: tuple[TypedName, ...] = ()
    type: str = "number"
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Action:
    """An action schema.

    ``agent`` is MA-PDDL's optional ``:agent ?a - type`` clause (Kovacs,
    *A Multi-Agent Extension of PDDL3.1*, 2012); when present it acts as an
    ownership pattern on that parameter (docs/architecture.md §3).
    """

    name: str
    params: tuple[TypedName, ...]
    precondition: Formula
    effect: Effect
    agent: TypedName | None = None
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class DerivedPredicate:
    """``(:derived (p ?x …) body)``: an axiom evaluated by stratified fixpoint."""

    predicate: Predicate
    body: Formula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Domain:
    """A PDDL domain: requirements, types, constants, predicates, functions, actions and derived
    predicates.
    """
    name: str
    requirements: tuple[str, ...] = ()
    types: tuple[TypeDecl, ...] = ()
    constants: tuple[TypedName, ...] = ()
    predicates: tuple[Predicate, ...] = ()
    functions: tuple[FunctionDecl, ...] = ()
    actions: tuple[Action, ...] = ()
    derived: tuple[DerivedPredicate, ...] = ()
    pos: SourcePos = _pos()

    def predicate(self, name: str) -> Predicate | None:
        """The predicate called ``name``, or ``None``."""
        for p in self.predicates:
            if p.name == name:
                return p
        return None

    def action(self, name: str) -> Action | None:
        """The action schema called ``name``, or ``None``."""
        for a in self.actions:
            if a.name == name:
                return a
        return None


# --------------------------------------------------------------------------
# Problem


@dataclass(frozen=True, slots=True)
class NumericFact:
    """``(= (f a b) 3)`` in ``:init``."""

    function: FunctionTerm
    value: float
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Problem:
    """A PDDL problem: objects, initial state (atoms and numeric facts), goal and metric; the
    objectives of the game come from the task file, not from the goal.
    """
    name: str
    domain_name: str
    requirements: tuple[str, ...] = ()
    objects: tuple[TypedName, ...] = ()
    init: tuple[Atom, ...] = ()
    numeric_init: tuple[NumericFact, ...] = ()
    goal: Formula = TRUE
    metric: tuple[str, NumericExpr] | None = None
    pos: SourcePos = _pos()
    #: Where the ``(:domain name)`` reference was written.
    domain_pos: SourcePos = _pos()


# --------------------------------------------------------------------------
# Task file (docs/architecture.md §3-4)


@dataclass(frozen=True, slots=True)
class OwnershipRule:
    """One entry of a ``players`` line.

    ``schema`` names an action schema.  ``pattern`` is ``None`` for the whole
    schema, otherwise one entry per argument position: an object name, ``"_"``
    for any one argument; ``rest`` is true when the pattern ends in ``...``.
    """

    schema: str
    pattern: tuple[str, ...] | None = None
    rest: bool = False
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Players:
    """The ownership rules of the task's ``players`` lines, per player."""
    robot: tuple[OwnershipRule, ...]
    human: tuple[OwnershipRule, ...]


# State formulas of the task language (Boolean, evaluated per domain state).


@dataclass(frozen=True, slots=True)
class TAtom:
    """``pred(a, b)``, a 0-ary predicate, or a use of a defined name ``d(x)``.

    Arguments are object names or, inside a definition/quantifier, bound
    variable names.  The checker resolves which of these it is.
    """

    name: str
    args: tuple[str, ...] = ()
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class TConst:
    """``true`` or ``false`` in a state formula."""
    value: bool
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class TNot:
    """``!φ`` in a state formula."""
    arg: TFormula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class TBinary:
    """Boolean connectives: ``&`` ``|`` ``->`` ``<->`` ``xor``."""

    op: str
    left: TFormula
    right: TFormula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class TQuantifier:
    """``forall a, b in cell: φ`` / ``exists x in T: φ``."""

    kind: str  # "forall" | "exists"
    variables: tuple[str, ...]
    type: str
    body: TFormula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class TCount:
    """``count x in T: φ op k`` with op one of ``< <= = == != >= >``."""

    variable: str
    type: str
    body: TFormula
    op: str
    bound: int
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class TEquals:
    """``x = y`` between two bound variables or objects (handy in definitions)."""

    left: str
    right: str
    negated: bool = False
    pos: SourcePos = _pos()


TFormula = TAtom | TConst | TNot | TBinary | TQuantifier | TCount | TEquals


# LTL over state formulas.


@dataclass(frozen=True, slots=True)
class LProp:
    """A leaf of an LTL formula: a state formula (usually a single atom)."""

    formula: TFormula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class LConst:
    """``true`` or ``false`` in an LTL formula."""
    value: bool
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class LUnary:
    """``!`` ``X`` ``F`` ``G``."""

    op: str
    arg: LTL
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class LBinary:
    """``&`` ``|`` ``->`` ``<->`` ``xor`` ``U`` ``R`` ``W`` ``M``."""

    op: str
    left: LTL
    right: LTL
    pos: SourcePos = _pos()


LTL = LProp | LConst | LUnary | LBinary


@dataclass(frozen=True, slots=True)
class Definition:
    """``define name(params) := formula``."""

    name: str
    params: tuple[str, ...]
    body: TFormula
    pos: SourcePos = _pos()


@dataclass(frozen=True, slots=True)
class Task:
    """A parsed and checked task file.

    ``robot`` is required; ``human`` drives the simulated human and may be
    absent.  ``first`` defaults to ``"human"`` as in the paper's Fig. 2.
    """

    players: Players
    first: str = "human"
    definitions: tuple[Definition, ...] = ()
    robot: LTL | None = None
    human: LTL | None = None
    file: str = "<task>"
    pos: SourcePos = _pos()

    def definition(self, name: str) -> Definition | None:
        """The ``define`` called ``name``, or ``None``."""
        for d in self.definitions:
            if d.name == name:
                return d
        return None


# --------------------------------------------------------------------------
# Queries shared by the checker, the grounder and the task checker


def ground_atom(name: str, args: Iterable[str]) -> str:
    """PDDL syntax of a ground atom or action: ``(blue c11)``, ``(handempty)``."""
    return "(" + " ".join((name, *args)) + ")"


def type_closure(domain: Domain) -> dict[str, frozenset[str]]:
    """Map every declared type to the set of its supertypes, itself included.

    ``object`` is the root of every hierarchy.  Cycles in a (checked) domain
    cannot occur; an unchecked cycle simply stops the walk.
    """
    parents: dict[str, tuple[str, ...]] = {"object": ()}
    for t in domain.types:
        # A type declared twice (`area - object`, later `area - surface`, as in
        # IPC's Storage) keeps the supertypes of both declarations.
        known = parents.get(t.name, ())
        parents[t.name] = known + tuple(p for p in t.parents if p != t.name and p not in known)
    closure: dict[str, frozenset[str]] = {}
    for name in parents:
        seen: set[str] = set()
        stack = [name]
        while stack:
            cur = stack.pop()
            if cur in seen:
                continue
            seen.add(cur)
            stack.extend(parents.get(cur, ("object",)))
        seen.add("object")
        closure[name] = frozenset(seen)
    return closure


def objects_by_type(domain: Domain, problem: Problem | None) -> dict[str, tuple[str, ...]]:
    """Objects (problem objects and domain constants) of every type, sorted by name.

    An object declared ``- (either a b)`` belongs to ``a``, ``b`` and their
    supertypes.  The result is deterministic: each tuple is sorted.
    """
    closure = type_closure(domain)
    members: dict[str, set[str]] = {name: set() for name in closure}
    declared = list(domain.constants) + (list(problem.objects) if problem else [])
    for obj in declared:
        for t in obj.types:
            for sup in closure.get(t, frozenset({t, "object"})):
                members.setdefault(sup, set()).add(obj.name)
    return {t: tuple(sorted(objs)) for t, objs in sorted(members.items())}
