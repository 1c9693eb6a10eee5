"""Check a parsed task against its domain and problem.

Names must resolve (predicates, derived predicates, definitions, objects,
types), arities and types must fit, definitions must not be recursive, and
the ``players`` lines must give every action schema to exactly one player
(``docs/task-language.md``).  The first mistake raises :class:`TaskError`
at its file, line and column, with a hint when one helps.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Mapping
from typing import Any, NoReturn

from hrli.compiler.model import (
    LTL,
    NOWHERE,
    Action,
    Definition,
    Domain,
    LBinary,
    LProp,
    LUnary,
    OwnershipRule,
    Players,
    Predicate,
    Problem,
    Task,
    TAtom,
    TBinary,
    TConst,
    TCount,
    TEquals,
    TFormula,
    TNot,
    TQuantifier,
    TypedName,
    objects_by_type,
)
from hrli.compiler.ownership import (
    PLAYERS,
    agent_index,
    common_instance,
    ground_parameters,
    rules_overlap,
)
from hrli.errors import SourcePos, TaskError, did_you_mean, line_at

__all__ = ["check"]


def check(
    task: Task,
    text: str,
    where: dict[tuple[int, Any], SourcePos],
    domain: Domain,
    problem: Problem,
) -> Task:
    """Check ``task`` (parsed from ``text``) against ``domain`` and ``problem``.

    ``where`` holds the positions of node parts that the model does not
    position itself (an atom's *i*-th argument, a quantifier's type), keyed
    by ``(id(node), key)``; the parser records them.  Returns the task with
    its ``players`` entries resolved into ownership rules.
    """
    return _Checker(task, text, where, domain, problem).run()


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _hint(name: str, candidates: Iterable[str]) -> str | None:
    return did_you_mean(name, candidates, quote="`")


def _order_of(pos: SourcePos) -> tuple[int, int]:
    return (pos.line, pos.column)


class _Checker:
    """Checks a task against a domain and problem (module docstring, §3 of the docs)."""

    def __init__(
        self,
        task: Task,
        text: str,
        where: dict[tuple[int, Any], SourcePos],
        domain: Domain,
        problem: Problem,
    ) -> None:
        self.task = task
        self.lines = text.splitlines()
        self.where = where
        self.domain = domain
        self.problem = problem
        self.objects = objects_by_type(domain, problem)
        self.all_objects = frozenset(self.objects.get("object", ()))
        self.predicates: dict[str, Predicate] = {}
        for p in domain.predicates:
            self.predicates.setdefault(p.name, p)
        for d in domain.derived:
            self.predicates.setdefault(d.predicate.name, d.predicate)
        self.derived = frozenset(d.predicate.name for d in domain.derived)
        self.definitions: dict[str, Definition] = {}
        # definition name → [(callee, position of the call)]
        self.calls: dict[str, list[tuple[str, SourcePos]]] = {}

    # ---------------------------------------------------------- helpers

    def fail(self, message: str, pos: SourcePos, hint: str | None = None) -> NoReturn:
        line = line_at(self.lines, pos) if pos.file == self.task.file else None
        raise TaskError(message, pos, source_line=line, hint=hint)

    def at(self, node: object, key: Any, default: SourcePos) -> SourcePos:
        return self.where.get((id(node), key), default)

    def objects_of(self, types: Iterable[str]) -> frozenset[str]:
        out: set[str] = set()
        for t in types:
            out.update(self.objects.get(t, ()))
        return frozenset(out)

    # ---------------------------------------------------------- driver

    def run(self) -> Task:
        self.check_definitions()
        self.check_recursion()
        for formula in (self.task.robot, self.task.human):
            if formula is not None:
                self.check_ltl(formula)
        players = self.check_players()
        return Task(
            players=players,
            first=self.task.first,
            definitions=self.task.definitions,
            robot=self.task.robot,
            human=self.task.human,
            file=self.task.file,
            pos=self.task.pos,
        )

    # ---------------------------------------------------------- definitions

    def check_definitions(self) -> None:
        for d in self.task.definitions:
            if d.name in self.definitions:
                first = self.definitions[d.name].pos
                self.fail(
                    f"`{d.name}` is defined twice",
                    d.pos,
                    hint=f"the first definition is at line {first.line}",
                )
            if d.name in self.predicates:
                kind = "derived predicate" if d.name in self.derived else "predicate"
                self.fail(
                    f"definition `{d.name}` shadows the {kind} `{d.name}` of domain "
                    f"`{self.domain.name}`",
                    d.pos,
                    hint="choose another name for the definition",
                )
            self.definitions[d.name] = d
        for d in self.task.definitions:
            scope: dict[str, str | None] = {}
            for i, param in enumerate(d.params):
                pos = self.at(d, i, d.pos)
                if param in scope:
                    self.fail(f"parameter `{param}` of `{d.name}` is listed twice", pos)
                if param in self.all_objects:
                    self.fail(
                        f"parameter `{param}` of `{d.name}` has the name of an object",
                        pos,
                        hint="rename the parameter: inside the body it would hide the object",
                    )
                scope[param] = None  # definition parameters are untyped
            self.calls[d.name] = []
            self.check_formula(d.body, scope, d.name)

    def check_formula(self, f: TFormula, scope: dict[str, str | None], owner: str | None) -> None:
        if isinstance(f, TAtom):
            self.check_atom(f, scope, owner)
        elif isinstance(f, TConst):
            return
        elif isinstance(f, TNot):
            self.check_formula(f.arg, scope, owner)
        elif isinstance(f, TBinary):
            self.check_formula(f.left, scope, owner)
            self.check_formula(f.right, scope, owner)
        elif isinstance(f, (TQuantifier, TCount)):
            variables = f.variables if isinstance(f, TQuantifier) else (f.variable,)
            type_pos = self.at(f, "type", f.pos)
            if f.type not in self.objects:
                self.fail(
                    f"unknown type `{f.type}`",
                    type_pos,
                    hint=_hint(f.type, self.objects),
                )
            inner = dict(scope)
            for i, v in enumerate(variables):
                pos = self.at(f, i, f.pos)
                if v in self.all_objects:
                    self.fail(
                        f"variable `{v}` has the name of an object",
                        pos,
                        hint="rename the variable: inside the body it would hide the object",
                    )
                if v in inner:
                    self.fail(
                        f"variable `{v}` is already bound here",
                        pos,
                        hint="choose a fresh name for the inner variable",
                    )
                inner[v] = f.type
            self.check_formula(f.body, inner, owner)
        elif isinstance(f, TEquals):
            for side, name in (("left", f.left), ("right", f.right)):
                if name not in scope and name not in self.all_objects:
                    self.unknown_name(name, self.at(f, side, f.pos), scope)
        else:  # pragma: no cover - the builder makes nothing else
            raise TypeError(f"not a state formula: {f!r}")

    def unknown_name(self, name: str, pos: SourcePos, scope: Mapping[str, object]) -> NoReturn:
        what = "variable or object" if scope else "object"
        self.fail(
            f"unknown {what} `{name}`",
            pos,
            hint=_hint(name, list(scope) + sorted(self.all_objects)),
        )

    def check_atom(self, a: TAtom, scope: dict[str, str | None], owner: str | None) -> None:
        if a.name in scope:
            self.fail(
                f"`{a.name}` is a variable, not a formula",
                a.pos,
                hint=f"use it as an argument, e.g. `pred({a.name})`",
            )
        params: tuple[TypedName, ...] | None = None
        if a.name in self.definitions:
            d = self.definitions[a.name]
            arity = len(d.params)
            if owner is not None:
                self.calls[owner].append((a.name, a.pos))
            kind = "definition"
        elif a.name in self.predicates:
            params = self.predicates[a.name].params
            arity = len(params)
            kind = "derived predicate" if a.name in self.derived else "predicate"
        else:
            self.fail(
                f"unknown atom `{a.name}`: not a predicate, derived predicate or definition",
                a.pos,
                hint=self.unknown_atom_hint(a),
            )
        if len(a.args) != arity:
            self.fail(
                f"{kind} `{a.name}` takes {_plural(arity, 'argument')}, got {len(a.args)}",
                a.pos,
                hint=self.signature_hint(a.name, params),
            )
        for i, arg in enumerate(a.args):
            pos = self.at(a, i, a.pos)
            if arg in scope:
                var_type = scope[arg]
                if params is not None and var_type is not None:
                    members = self.objects_of((var_type,))
                    allowed = self.objects_of(params[i].types)
                    if members and not members & allowed:
                        self.fail(
                            f"no object of type {var_type} is of type "
                            f"{' or '.join(params[i].types)}, so `{a.name}` is never true "
                            f"for `{arg}`",
                            pos,
                            hint=self.signature_hint(a.name, params),
                        )
                continue
            if arg not in self.all_objects:
                self.unknown_name(arg, pos, scope)
            if params is not None and arg not in self.objects_of(params[i].types):
                self.fail(
                    f"object `{arg}` is not of type {' or '.join(params[i].types)} "
                    f"(argument {i + 1} of `{a.name}`)",
                    pos,
                    hint=self.signature_hint(a.name, params),
                )

    def unknown_atom_hint(self, a: TAtom) -> str | None:
        # `GFadj` is one name: Spot would read it as G F adj, we do not.
        raw = self.raw_word(a.pos)
        m = re.fullmatch(r"([FGX]+)(\S+)", raw or "")
        if m and m.group(2).lower() in set(self.predicates) | set(self.definitions):
            ops = " ".join(m.group(1))
            return f"write `{ops} {m.group(2)}`: operators must be apart from names"
        names = set(self.predicates) | set(self.definitions)
        return _hint(a.name, names)

    def raw_word(self, pos: SourcePos) -> str | None:
        line = line_at(self.lines, pos)
        if line is None:
            return None
        m = re.match(r"[A-Za-z0-9_\-]+", line[pos.column - 1 :])
        return m.group(0) if m else None

    def signature_hint(self, name: str, params: tuple[TypedName, ...] | None) -> str:
        if params is None:
            d = self.definitions[name]
            return f"`{name}({', '.join(d.params)})` is defined at line {d.pos.line}"
        shown = " ".join(f"{p.name} - {' '.join(p.types)}" for p in params)
        return f"the domain declares ({name}{' ' if shown else ''}{shown})"

    def check_recursion(self) -> None:
        """Reject definitions that refer to themselves, directly or through others.

        Definitions are macros expanded at compile time (docs/architecture.md §4), so a
        cycle in the call graph has no finite expansion.  Depth-first search in
        definition order; the first back edge found closes the reported cycle.
        """
        state: dict[str, int] = {}  # 1 on the stack, 2 done
        path: list[str] = []

        def visit(name: str) -> None:
            state[name] = 1
            path.append(name)
            for callee, pos in self.calls.get(name, []):
                if state.get(callee) == 1:
                    cycle = path[path.index(callee) :] + [callee]
                    self.fail(
                        f"definition `{callee}` is recursive: {' -> '.join(cycle)}",
                        pos,
                        hint="definitions are expanded at compile time and cannot refer "
                        "to themselves",
                    )
                if callee not in state:
                    visit(callee)
            path.pop()
            state[name] = 2

        for d in self.task.definitions:
            if d.name not in state:
                visit(d.name)

    def check_ltl(self, f: LTL) -> None:
        if isinstance(f, LProp):
            if not isinstance(f.formula, TAtom):  # pragma: no cover - grammar makes atoms
                raise TypeError("LTL leaves are atoms")
            self.check_atom(f.formula, {}, None)
        elif isinstance(f, LUnary):
            self.check_ltl(f.arg)
        elif isinstance(f, LBinary):
            self.check_ltl(f.left)
            self.check_ltl(f.right)

    # ---------------------------------------------------------- players

    def check_players(self) -> Players:
        """Resolve ``players`` entries into ownership rules and check them.

        An entry is an action schema (whole or with an argument pattern) or,
        for MA-PDDL domains, an agent object: ``players robot: r1`` gives every
        action whose ``:agent`` is bound to ``r1`` to the robot (the same as
        the pattern with ``r1`` at the agent's position).  An agent object
        called ``robot`` or ``human`` that no line mentions belongs to the
        player of that name.  Schema-level conflicts are errors here; the
        grounder checks each ground action with :func:`owner_of`.
        """
        actions = {a.name: a for a in self.domain.actions}
        agent_types = [a.agent.types for a in self.domain.actions if a.agent is not None]
        agent_objects = self.objects_of(t for types in agent_types for t in types)
        schema_rules: dict[str, list[OwnershipRule]] = {p: [] for p in PLAYERS}
        agents: dict[str, tuple[str, SourcePos]] = {}
        for player in PLAYERS:
            for rule in getattr(self.task.players, player):
                if rule.schema in actions:
                    self.check_pattern(rule, actions[rule.schema])
                    schema_rules[player].append(rule)
                elif rule.pattern is None and rule.schema in agent_objects:
                    if rule.schema in agents and agents[rule.schema][0] != player:
                        other = agents[rule.schema][1]
                        self.fail(
                            f"agent `{rule.schema}` is given to both players",
                            rule.pos,
                            hint=f"it is also listed at line {other.line}",
                        )
                    agents.setdefault(rule.schema, (player, rule.pos))
                else:
                    candidates = list(actions) + (sorted(agent_objects) if agent_types else [])
                    what = "action schema or agent" if agent_types else "action schema"
                    self.fail(
                        f"unknown {what} `{rule.schema}`",
                        rule.pos,
                        hint=_hint(rule.schema, candidates)
                        or f"domain `{self.domain.name}` has the actions "
                        + ", ".join(sorted(actions)),
                    )
        for player in PLAYERS:
            if player in agent_objects and player not in agents:
                agents[player] = (player, NOWHERE)
        # An agent designation is the pattern with the object at the agent's place.
        for action in self.domain.actions:
            index = agent_index(action)
            if index is None or action.agent is None:
                continue
            members = self.objects_of(action.agent.types)
            for obj, (player, pos) in sorted(agents.items()):
                if obj in members:
                    pattern = ("_",) * index + (obj,)
                    where = pos if pos is not NOWHERE else action.agent.pos
                    schema_rules[player].append(OwnershipRule(action.name, pattern, True, where))
        self.check_coverage(actions, schema_rules)
        return Players(tuple(schema_rules["robot"]), tuple(schema_rules["human"]))

    def check_pattern(self, rule: OwnershipRule, action: Action) -> None:
        if rule.pattern is None:
            return
        params = ground_parameters(action)
        n = len(rule.pattern)
        if n > len(params) or (n < len(params) and not rule.rest):
            self.fail(
                f"the pattern for `{rule.schema}` has {_plural(n, 'argument')}; the schema "
                f"takes {_plural(len(params), 'argument')}",
                rule.pos,
                hint=self.schema_signature(action)
                if n > len(params)
                else f"give all {len(params)}, or end the pattern with `...`",
            )
        for i, item in enumerate(rule.pattern):
            if item == "_":
                continue
            pos = self.at(rule, i, rule.pos)
            if item not in self.all_objects:
                self.fail(
                    f"unknown object `{item}` in the pattern for `{rule.schema}`",
                    pos,
                    hint=_hint(item, self.all_objects),
                )
            if item not in self.objects_of(params[i].types):
                self.fail(
                    f"object `{item}` is not of type {' or '.join(params[i].types)}, so argument "
                    f"{i + 1} of `{rule.schema}` never matches it",
                    pos,
                    hint=self.schema_signature(action),
                )

    def schema_signature(self, action: Action) -> str:
        shown = " ".join(f"{p.name} - {' '.join(p.types)}" for p in ground_parameters(action))
        return f"`{action.name}` takes ({shown})"

    def check_coverage(
        self, actions: Mapping[str, Action], rules: Mapping[str, list[OwnershipRule]]
    ) -> None:
        """Schema-level "owned by neither" and "owned by both" (docs/architecture.md §3).

        Two rules of different players overlap iff at every argument position
        their entries agree or one of them is ``_`` (positions past a ``...``
        are ``_``), and every position has at least one object of its type:
        then some type-correct ground action matches both.  Gaps left between
        patterns are not decided here (they may never be applicable); the
        grounder reports a reachable one through :func:`owner_of`.
        """
        first_line = next(
            (r.pos for p in PLAYERS for r in getattr(self.task.players, p)), self.task.pos
        )
        for name, action in actions.items():
            robot = [r for r in rules["robot"] if r.schema == name]
            human = [r for r in rules["human"] if r.schema == name]
            if not robot and not human:
                self.fail(
                    f"action schema `{name}` is owned by neither player",
                    first_line,
                    hint=f"list `{name}` on `players robot:` or `players human:`"
                    + (f" (declared at {action.pos})" if action.pos != NOWHERE else ""),
                )
            params = ground_parameters(action)
            if any(not self.objects_of(p.types) for p in params):
                continue  # the schema has no ground actions at all
            for r, h in itertools.product(robot, human):
                if rules_overlap(r, h, len(params)):
                    later, earlier = (h, r) if _order_of(h.pos) > _order_of(r.pos) else (r, h)
                    example = tuple(
                        e if e != "_" else min(self.objects_of(p.types))
                        for e, p in zip(common_instance(r, h, len(params)), params, strict=True)
                    )
                    self.fail(
                        f"action schema `{name}` is owned by both players"
                        + (f" (e.g. `{name}({', '.join(example)})`)" if example else ""),
                        later.pos,
                        hint=f"the other player's entry is at {earlier.pos}",
                    )
