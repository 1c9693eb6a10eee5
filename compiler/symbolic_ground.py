"""Symbolic grounding: the reactive planning domain D with BDDs instead of states.

The explicit grounder (:mod:`hrli.compiler.ground`) enumerates the reachable
states; this one describes them (paper Section II-A, D = ⟨S_r ⊎ S_h, s0,
A_r ⊎ A_h, AP, L⟩):

* **Which ground actions exist** is decided exactly as in the explicit
  engine, by relaxed reachability (:func:`hrli.compiler.reachability.ground`,
  Helmert, AIJ 173 (2009), Section 5), and each is owned as there
  (the task's ``players`` lines).
* **Fluents are BDD variables**, one per reached fluent atom, plus the turn
  bit (set: the human moves).  Every variable ``x`` has a next-state copy
  ``x'`` right below it (interleaved order).  The order of the fluents is the
  *object-major* heuristic (:func:`variable_order`): atoms are sorted by
  their argument tuple first and their predicate second, so the atoms about
  one object sit together (``blue c11, red c11, blue c12, …``).  Formulas
  in PDDL and in task propositions mostly relate the atoms of one object
  (``occupied(c) := blue(c) | red(c)``, "the cell is empty"), and a counting
  threshold over per-object formulas then has a BDD linear in the number of
  objects.  The objects themselves are ordered by the problem's structure,
  not their names: breadth-first over the graph of the static facts that
  relate them (``neighbour c11 c12``), from a least-connected object
  (Cuthill & McKee, *Reducing the bandwidth of sparse symmetric matrices*,
  ACM National Conference 1969).  Related objects (the cells around a
  cell) then sit within about one breadth-first layer of each other, which
  keeps the BDDs of formulas relating them (``adj``: no two neighbours
  occupied) narrow whatever the objects are called.
  ``bench/symbolic.py --order`` measures it against the name order.
* **Each ground action is a move**: its precondition as a BDD (the explicit
  grounder's formula DAG converted node by node: quantifiers are already
  expanded over the finite objects, static atoms and equalities decided),
  conjoined with "it is its owner's turn"; its effect as the next value of
  every atom it touches, ``x' = add(x) ∨ (x ∧ ¬del(x))`` where ``add`` and
  ``del`` are the disjunctions of the conditions of its positive and
  negative (conditional) effects — PDDL's add-after-delete semantics, as in
  the explicit explorer — and the turn bit flips.
* **Derived predicates** are BDDs over the fluents, computed by the
  stratified fixpoint (PDDL 2.2; Thiébaux, Hoffmann & Nebel, AIJ 168 (2005)):
  stratum by stratum, every derived atom starts false and its rules are
  re-applied until no BDD changes (BDDs are canonical, so "no change" is an
  identity test).
* **Task propositions are BDDs**: the explicit label compiler's expressions
  (:class:`hrli.compiler.labels.LabelCompiler`) with their leaves converted;
  ``count x in T: φ op k`` by the dynamic-programming construction over the
  part BDDs (how many of the first i parts hold, capped at k+1), which is
  O(n·k) BDD operations and never a disjunction over subsets.
* **Dead ends** follow ``dead_end`` exactly as in the explicit engine: the
  ``(wait)`` move (the player to move has no applicable action: hand the
  turn over), the ``(lose)`` self-loop, or :class:`DeadEndError` if some
  reachable state is stuck.

The result, :class:`SymbolicDomain`, holds no state set: reachability is
computed on the product (:mod:`hrli.compiler.symbolic_product`), which is
where the game's vertices are.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from hrli.compiler import model as m
from hrli.compiler.explore import DeadEndError
from hrli.compiler.ground import _owners, _propositions, warn_first_stuck
from hrli.compiler.ground_formula import AND, CONST, LIT, OR, TRUE
from hrli.compiler.labels import LabelCompiler, LExpr, _Count, _Node, _Not
from hrli.compiler.reachability import GroundTask
from hrli.compiler.reachability import ground as ground_task
from hrli.errors import InternalError
from hrli.solver.bdd import BDD, BddManager
from hrli.solver.symbolic import SymbolicMove

TURN = "(turn)"  # set: the human moves; "(" keeps it apart from PDDL atom names
ORDERS = ("object", "name")


def next_name(v: str) -> str:
    """The next-state copy of BDD variable ``v`` (``v'``)."""
    return v + "'"


def variable_order(gt: GroundTask, order: str = "object") -> list[int]:
    """The fluent atoms in BDD order (see the module docstring).

    ``"object"``: by argument tuple, each object by its rank in
    :func:`object_ranks`, then predicate; ``"name"``: by PDDL name (the
    explicit engine's bit order).
    """
    fluents = list(gt.fluents)
    if order == "name":
        return fluents
    if order != "object":
        raise ValueError(f"unknown variable order {order!r} (one of {', '.join(ORDERS)})")
    rank = object_ranks(gt)

    def key(a: int) -> tuple[tuple[int, ...], str]:
        predicate, args = gt.atoms.atoms[a]
        return tuple(rank[o] for o in args), predicate

    return sorted(fluents, key=key)


def object_ranks(gt: GroundTask) -> dict[str, int]:
    """Every object's position in the Cuthill–McKee order of the static-fact graph.

    Two objects are adjacent when a true static fact has both as arguments.
    Components are taken in order of their first object by name; each is
    visited breadth-first from its object of fewest neighbours, neighbours
    in order of (number of neighbours, name).  Names break every tie, so the
    order is deterministic.
    """
    names = sorted({o for objs in gt.objects.values() for o in objs}
                   | {o for a in gt.fluents for o in gt.atoms.atoms[a][1]})
    adjacent: dict[str, set[str]] = {o: set() for o in names}
    for _predicate, args in sorted(gt.static_true):
        for u in args:
            for v in args:
                if u != v:
                    adjacent[u].add(v)

    def weight(o: str) -> tuple[int, str]:
        return len(adjacent[o]), o

    rank: dict[str, int] = {}
    for first in names:
        if first in rank:
            continue
        component = {first}
        stack = [first]
        while stack:
            for v in adjacent[stack.pop()]:
                if v not in component:
                    component.add(v)
                    stack.append(v)
        start = min(component, key=weight)
        rank[start] = len(rank)
        queue = deque([start])
        while queue:
            for v in sorted(adjacent[queue.popleft()] - rank.keys(), key=weight):
                rank[v] = len(rank)
                queue.append(v)
    return rank


@dataclass(frozen=True, eq=False)
class SymbolicDomain:
    """D as BDDs: variables, moves, initial state, labels (see the module docstring).

    ``fluents`` are the PDDL atom names in the explicit engine's order
    (sorted by name); the BDD variable of a fluent is its name, of the turn
    bit :data:`TURN`.  ``moves`` are the ground actions sorted by name, then
    ``(wait)`` or ``(lose)`` if ``dead_end`` asks for it; ``owner[k]`` is the
    player of ``moves[k]`` (-1 for the synthetic move).  ``stuck`` holds
    where the player to move has no applicable ground action.
    """

    bdd: BddManager
    fluents: tuple[str, ...]
    variables: tuple[str, ...]  # current-state variables, in BDD order
    moves: tuple[SymbolicMove, ...]
    owner: tuple[int, ...]
    initial: dict[str, bool]
    propositions: tuple[str, ...]
    labels: tuple[BDD, ...]
    derived: tuple[str, ...]
    derived_bdd: tuple[BDD, ...]
    stuck: BDD
    dead_end: str
    ground_actions: int
    first: str

    @property
    def next_of(self) -> dict[str, str]:
        """Each current-state variable mapped to its next-state copy."""
        return {v: next_name(v) for v in self.variables}

    @property
    def turn(self) -> BDD:
        """The BDD of "the robot is to move"."""
        return self.bdd.var(TURN)


class _Converter:
    """Formula-DAG nodes to BDDs, memoised per node."""

    def __init__(self, gt: GroundTask, bdd: BddManager, derived: dict[int, BDD]) -> None:
        self.gt = gt
        self.bdd = bdd
        self.derived = derived
        self.fluent_name = {a: gt.atoms.name(a) for a in gt.fluents}
        self.memo: dict[int, BDD] = {}

    def atom(self, a: int) -> BDD:
        if a in self.fluent_name:
            return self.bdd.var(self.fluent_name[a])
        if a in self.derived:
            return self.derived[a]
        return self.bdd.false  # never reached: false in every state

    def node(self, root: int) -> BDD:
        table = self.gt.formulas
        memo = self.memo
        if root in memo:
            return memo[root]
        # iterative post-order: DAGs from expanded quantifiers can be deep
        stack = [(root, False)]
        while stack:
            n, ready = stack.pop()
            if n in memo:
                continue
            kind = table.kind[n]
            if kind == CONST:
                memo[n] = self.bdd.true if n == TRUE else self.bdd.false
            elif kind == LIT:
                atom, neg = table.data[n]
                v = self.atom(atom)
                memo[n] = -v if neg else v
            elif ready:
                parts = [memo[c] for c in table.data[n]]
                memo[n] = self.bdd.conj(parts) if kind == AND else self.bdd.disj(parts)
            else:
                if kind not in (AND, OR):
                    raise InternalError(f"unknown formula node kind {kind!r}")
                stack.append((n, True))
                stack.extend((c, False) for c in table.data[n] if c not in memo)
        return memo[root]


def _derived_fixpoint(gt: GroundTask, bdd: BddManager) -> dict[int, BDD]:
    """Every derived atom as a BDD over the fluents (stratified fixpoint)."""
    values: dict[int, BDD] = {}
    for stratum in range(gt.n_strata):
        axioms = [ax for ax in gt.axioms if ax.stratum == stratum]
        heads = sorted({ax.head for ax in axioms})
        for h in heads:
            values[h] = bdd.false
        while True:
            conv = _Converter(gt, bdd, values)  # fresh memo: the values changed
            new = {h: bdd.false for h in heads}
            for ax in axioms:
                new[ax.head] = new[ax.head] | conv.node(ax.body)
            changed = any(new[h] != values[h] for h in heads)
            values.update(new)
            if not changed:
                break
    return values


def count_compare(bdd: BddManager, parts: Sequence[BDD], op: str, bound: int) -> BDD:
    """``(number of parts that hold) op bound`` by dynamic programming.

    ``row[j]`` is "exactly j of the parts seen so far hold" for j < cap and
    "at least cap hold" for j = cap, with cap = max(bound + 1, 0); each part
    updates the row in O(cap) operations.
    """
    cap = max(bound + 1, 0)
    row = [bdd.true] + [bdd.false] * cap
    for p in parts:
        np_ = -p
        new = [row[0] & np_]
        for j in range(1, cap + 1):
            stay = row[j] & np_ if j < cap else row[j]
            new.append(stay | (row[j - 1] & p))
        if cap == 0:
            new = [bdd.true]
        row = new

    def exactly(j: int) -> BDD:
        return row[j] if 0 <= j < cap else bdd.false

    def below(k: int) -> BDD:  # count < k
        return bdd.disj(exactly(j) for j in range(0, min(k, cap)))

    if op == "<":
        return below(bound)
    if op == "<=":
        return below(bound + 1)
    if op in ("=", "=="):
        return exactly(bound)
    if op == "!=":
        return -exactly(bound)
    if op == ">=":
        return -below(bound)
    if op == ">":
        return -below(bound + 1)
    raise InternalError(f"unknown comparison {op!r}")


def _label(bdd: BddManager, conv: _Converter, expr: LExpr) -> BDD:
    if isinstance(expr, _Node):
        return conv.node(expr.node)
    if isinstance(expr, _Not):
        return -_label(bdd, conv, expr.arg)
    if isinstance(expr, _Count):
        return count_compare(bdd, [_label(bdd, conv, p) for p in expr.parts], expr.op,
                             expr.bound)
    values = [_label(bdd, conv, p) for p in expr.parts]
    if expr.op == "and":
        return bdd.conj(values)
    if expr.op == "or":
        return bdd.disj(values)
    if not values:
        return bdd.true if expr.op == "and" else bdd.false
    out = values[0]
    for v in values[1:]:
        out = (out ^ v) if expr.op == "xor" else bdd.iff(out, v)
    return out


class _LabelShim:
    """What :class:`LabelCompiler` reads of the explicit ``Compiled``."""

    def __init__(self, gt: GroundTask) -> None:
        self.task = gt
        self.formulas = gt.formulas
        self.bit_of = {a: i for i, a in enumerate(gt.fluents)}
        self.derived_col = {a: i for i, a in enumerate(gt.derived)}


def build_symbolic_domain(
    domain: m.Domain,
    problem: m.Problem,
    task: m.Task,
    *,
    dead_end: str = "wait",
    order: str = "object",
    propositions: list[tuple[str, m.TFormula]] | None = None,
    grounded: GroundTask | None = None,
    extra_variables: Sequence[str] = (),
) -> SymbolicDomain:
    """D for ``task`` as BDDs; the same game as
    :func:`hrli.compiler.ground.build_state_graph` with the same arguments.

    ``extra_variables`` are reserved below the domain's (with their next
    copies), e.g. the automaton-state bits of the product.
    """
    if dead_end not in ("wait", "lose", "error"):
        raise ValueError(f"unknown dead_end {dead_end!r}")
    gt = grounded if grounded is not None else ground_task(domain, problem)
    owners = _owners(gt, task)
    fluent_names = tuple(gt.atoms.name(a) for a in gt.fluents)
    ordered = [gt.atoms.name(a) for a in variable_order(gt, order)]
    current = [TURN, *ordered]
    names: list[str] = []
    for v in [*current, *extra_variables]:
        names += [v, next_name(v)]
    bdd = BddManager(names)
    derived = _derived_fixpoint(gt, bdd)
    conv = _Converter(gt, bdd, derived)
    turn = bdd.var(TURN)
    human_turn, robot_turn = turn, -turn
    moves: list[SymbolicMove] = []
    enabled = [bdd.false, bdd.false]
    for action, who in zip(gt.actions, owners, strict=True):
        guard = conv.node(action.precondition) & (human_turn if who else robot_turn)
        adds: dict[int, BDD] = {}
        dels: dict[int, BDD] = {}
        for eff in action.effects:
            target = dels if eff.negated else adds
            target[eff.atom] = target.get(eff.atom, bdd.false) | conv.node(eff.condition)
        update: list[tuple[str, BDD]] = [(TURN, -turn)]
        for atom in sorted(set(adds) | set(dels), key=lambda a: gt.atoms.name(a)):
            x = bdd.var(gt.atoms.name(atom))
            added: BDD = adds.get(atom, bdd.false)
            deleted: BDD = dels.get(atom, bdd.false)
            update.append((gt.atoms.name(atom), added | (x & -deleted)))
        moves.append(SymbolicMove(action.name, guard, tuple(update)))
        enabled[who] = enabled[who] | guard
    stuck = (robot_turn & -enabled[0]) | (human_turn & -enabled[1])
    owner = list(owners)
    if dead_end == "wait":
        moves.append(SymbolicMove("(wait)", stuck, ((TURN, -turn),)))
        owner.append(-1)
    elif dead_end == "lose":
        moves.append(SymbolicMove("(lose)", stuck, ()))
        owner.append(-1)
    initial = {v: False for v in current}
    for a in gt.init:
        if a in conv.fluent_name:
            initial[conv.fluent_name[a]] = True
    initial[TURN] = task.first == "human"
    start = bdd.minterm(initial)
    if start & stuck != bdd.false and dead_end != "error":
        warn_first_stuck(task.first)
    props = propositions if propositions is not None else _propositions(task)
    labeller = LabelCompiler(_LabelShim(gt), domain, task)  # type: ignore[arg-type]
    labels = tuple(_label(bdd, conv, labeller.compile(f)) for _, f in props)
    return SymbolicDomain(
        bdd=bdd,
        fluents=fluent_names,
        variables=tuple(current),
        moves=tuple(moves),
        owner=tuple(owner),
        initial=initial,
        propositions=tuple(name for name, _ in props),
        labels=labels,
        derived=tuple(gt.atoms.name(a) for a in gt.derived),
        derived_bdd=tuple(derived[a] for a in gt.derived),
        stuck=stuck,
        dead_end=dead_end,
        ground_actions=len(gt.actions),
        first=task.first,
    )


def describe(sd: SymbolicDomain, values: dict[str, bool]) -> str:
    """A state in words, as the explicit explorer's messages give it."""
    true = sorted(f for f in sd.fluents if values.get(f))
    return "the state " + (" ".join(true) if true else "with no true atoms")


def check_dead_ends(sd: SymbolicDomain, reachable_states: BDD) -> None:
    """``dead_end="error"``: raise :class:`DeadEndError` for a reachable stuck state."""
    stuck = reachable_states & sd.stuck
    values = sd.bdd.pick(stuck, sd.variables)
    if values is None:
        return
    who = "human" if values[TURN] else "robot"
    raise DeadEndError(f"the {who} has no applicable action in {describe(sd, values)}")


#: One move's image step: its relation over (x, x'), the cube of the
#: variables it changes, and the renaming of their next copies back.
ImagePart = tuple[BDD, BDD, list[tuple[str, str]]]


def image_parts(sd: SymbolicDomain) -> list[ImagePart]:
    """One partition of the transition relation per move: ``guard ∧ ⋀ (x'_v ↔ f_v)``
    over the variables ``v`` the move changes (the others keep their values
    and need no conjunct)."""
    b = sd.bdd
    parts = []
    for mv in sd.moves:
        changed = [v for v, _ in mv.update]
        rel = mv.guard
        for v, f in mv.update:
            rel = rel & b.iff(b.var(next_name(v)), f)
        parts.append((rel, b.cube(changed), [(next_name(v), v) for v in changed]))
    return parts


def reachable_states(sd: SymbolicDomain, parts: list[ImagePart] | None = None) -> BDD:
    """The reachable domain states (both players' turns), by partitioned image."""
    b = sd.bdd
    if parts is None:
        parts = image_parts(sd)
    reached = frontier = b.minterm(sd.initial)
    while frontier != b.false:
        new = b.false
        for rel, cube, back in parts:
            new = new | b.rename(b.and_exist(frontier, rel, cube), back)
        frontier = new & -reached
        reached = reached | frontier
    return reached

