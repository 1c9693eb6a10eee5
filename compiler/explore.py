"""Explicit-state breadth-first exploration over bitset states, vectorised.

States are rows of ``uint64`` words, one bit per fluent (plus, in the
two-player game, one *turn* bit: set when the human is to move).  Each ground
action is precompiled to masks:

* ``pos``/``neg``: the fluents its precondition needs true/false — the turn
  bit is one of them, so strict alternation (the paper's A_r ⊆ S_r × S_h,
  A_h ⊆ S_h × S_r, Section II-A) costs nothing extra;
* a *residual* condition node (disjunctions, expanded quantifiers, derived
  atoms) evaluated on whole batches of states through the shared formula
  DAG, so a subformula common to many actions is computed once per batch;
* ``add``/``delete`` masks (the turn bit flips) and conditional effects
  (condition node, add, delete), applied with add-after-delete semantics.

Actions are indexed by one positive precondition fact (the one of the
predicate with most ground atoms, i.e. the likeliest to be selective): a
batch of states is checked against an action group only on the rows where
its index fact holds, the vectorised counterpart of Fast Downward's
successor generator.

The frontier is processed in batches of consecutive state numbers.  Because
the successors of a batch are taken in (state, action name) order and new
states are numbered in order of first occurrence, the numbering equals that
of a plain FIFO breadth-first search whatever the batch size.  Visited
states are an open-addressing hash table of state ids, probed for the whole
batch at once (rows compared in full, so a hash collision costs a probe,
never a wrong id), so every step is a numpy call over the whole batch.

A conjunction of the clauses over *all* k-subsets of a set of atoms (how
PDDL says "fewer than k of these hold") is recognised and evaluated as a
popcount threshold (:class:`Threshold`).

Derived predicates are evaluated per state by a stratified fixpoint (PDDL
2.2, Edelkamp & Hoffmann 2004; Thiébaux, Hoffmann & Nebel, *In defense of
PDDL axioms*, AIJ 168 (2005)): strata in order, each iterated until no
derived atom changes.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hrli import progress as progress_display
from hrli.compiler.ground_formula import AND, CONST, LIT, TRUE, FormulaTable
from hrli.compiler.reachability import GroundTask
from hrli.errors import HrliError, LimitExceeded

U64 = np.uint64
Bits = npt.NDArray[np.uint64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

#: Called with (states, edges, seconds) while exploring.
Progress = Callable[[int, int, float], None]

DEAD_END_MODES = ("wait", "error", "lose")

#: The most assignments :meth:`Compiled._as_threshold` evaluates to prove a threshold.
_THRESHOLD_CHECK_ROWS = 1 << 16
#: The most atoms a threshold may count (beyond, C(n, 2) alone exceeds the rows above).
_THRESHOLD_MAX_ATOMS = 2048

#: The multiplier of the state hash: ⌊2^64/φ⌋, odd (so multiplying is a bijection).
_HASH_MULTIPLIER = 0x9E3779B97F4A7C15


class DeadEndError(HrliError):
    """``dead_end="error"``: a player to move has no applicable action."""


class ExplorationInterrupted(LimitExceeded):
    """Ctrl-C during exploration; carries how far it got.

    Exit code 130 like any other interruption (128 + SIGINT): a script must
    not read an interrupted run as bad input."""

    exit_code = 130


@dataclass(frozen=True)
class ExplorationResult:
    """The raw BFS output, before labelling."""

    bits: Bits  # (n, words) including the turn bit
    offsets: IntArray
    targets: IntArray
    edge_action: npt.NDArray[np.int32]
    dead_ends: int
    lose: BoolArray | None
    seconds: float


@dataclass(frozen=True)
class Threshold:
    """``#true(atoms) >= bound`` (``at_least``) or ``< bound`` over state bits.

    ``words`` holds the atoms as (word index, bit mask) pairs, so the count is
    a popcount per word.  A conjunction of the clauses ``¬a ∨ ¬b ∨ ¬c`` over
    *every* 3-subset of a set U says "fewer than 3 of U are true"; such a
    family of C(|U|, k) clauses is evaluated as one count instead of one
    Boolean operation per literal of every clause (see :meth:`Compiled.junction_plan`).
    """

    words: tuple[tuple[int, int], ...]
    at_least: bool
    bound: int


class Compiled:
    """Ground actions as masks, grouped by index fact, plus the condition DAG."""

    def __init__(self, task: GroundTask, owners: list[int] | None) -> None:
        self.task = task
        self.formulas: FormulaTable = task.formulas
        self.n_fluents = len(task.fluents)
        self.bit_of = {a: i for i, a in enumerate(task.fluents)}
        self.derived_col = {a: i for i, a in enumerate(task.derived)}
        self.two_player = owners is not None
        self.turn_bit = self.n_fluents if self.two_player else -1
        total_bits = self.n_fluents + (1 if self.two_player else 0)
        self.words = max(1, (total_bits + 63) // 64)
        n_actions = len(task.actions)
        w = self.words
        self.pos = np.zeros((n_actions, w), dtype=U64)
        self.neg = np.zeros((n_actions, w), dtype=U64)
        self.add = np.zeros((n_actions, w), dtype=U64)
        self.delete = np.zeros((n_actions, w), dtype=U64)
        self.residual = np.full(n_actions, TRUE, dtype=np.int64)
        # conditional effects: action -> list of (condition node, add mask, delete mask)
        self.conditional: dict[int, list[tuple[int, Bits, Bits]]] = {}
        index_fact: list[int] = []
        size_of_pred: dict[str, int] = {}
        for a in task.fluents:
            pred = task.atoms.atoms[a][0]
            size_of_pred[pred] = size_of_pred.get(pred, 0) + 1
        for k, action in enumerate(task.actions):
            pos, neg, rest = self.formulas.top_literals(action.precondition)
            residual_parts = list(rest)
            candidates: list[tuple[int, int]] = []  # (atoms of the predicate, -bit)
            for atom in pos:
                if atom in self.bit_of:
                    b = self.bit_of[atom]
                    self._set(self.pos[k], b)
                    candidates.append((size_of_pred[task.atoms.atoms[atom][0]], -b))
                else:
                    residual_parts.append(self.formulas.lit(atom))
            for atom in neg:
                if atom in self.bit_of:
                    self._set(self.neg[k], self.bit_of[atom])
                else:
                    residual_parts.append(self.formulas.lit(atom, True))
            self.residual[k] = self.formulas.conj(residual_parts)
            conditional: dict[int, tuple[Bits, Bits]] = {}
            for eff in action.effects:
                b = self.bit_of[eff.atom]
                if eff.condition == TRUE:
                    self._set(self.delete[k] if eff.negated else self.add[k], b)
                else:
                    masks = conditional.setdefault(
                        eff.condition, (np.zeros(w, dtype=U64), np.zeros(w, dtype=U64))
                    )
                    self._set(masks[1] if eff.negated else masks[0], b)
            if conditional:
                self.conditional[k] = [(c, ad, de) for c, (ad, de) in sorted(conditional.items())]
            if self.two_player:
                assert owners is not None
                tb = self.turn_bit
                if owners[k] == 1:  # human moves, then the robot
                    self._set(self.pos[k], tb)
                    self._set(self.delete[k], tb)
                else:
                    self._set(self.neg[k], tb)
                    self._set(self.add[k], tb)
                if owners[k] == 1:
                    candidates.append((0, -tb))
            index_fact.append(-max(candidates)[1] if candidates else -1)
        # Applying an action keeps what it does not delete, then adds: an atom
        # both deleted and added is true afterwards (add-after-delete).
        self.keep = ~self.delete
        self.n_actions = n_actions
        # Groups: actions sharing an index fact (-1: checked on every row).
        # With few actions a single dense check is cheaper than indexing.
        if n_actions <= 48:
            index_fact = [-1] * n_actions
        self.dense = n_actions <= 48
        groups: dict[int, list[int]] = {}
        for k, f in enumerate(index_fact):
            groups.setdefault(f, []).append(k)
        self.groups: list[_Group] = []
        singles: list[int] = []
        for f in sorted(groups):
            if f >= 0 and len(groups[f]) == 1:
                singles.extend(groups[f])
            else:
                self.groups.append(_Group(self, f, groups[f]))
        # Groups of one action are checked together (see successors).
        self.singles = _Group(self, -1, singles, narrow=False) if singles else None
        # index fact bit -> position among the singles; the index facts per word
        self.single_of_bit = np.full(64 * self.words, -1, dtype=np.int64)
        by_word: dict[int, int] = {}
        for j, k in enumerate(singles):
            f = index_fact[k]
            self.single_of_bit[f] = j
            by_word[f >> 6] = by_word.get(f >> 6, 0) | (1 << (f & 63))
        self.single_masks = [(w, U64(m)) for w, m in sorted(by_word.items())]
        # Derived atoms: the rules of each stratum, and which nodes depend on
        # derived atoms (those cannot be cached while the fixpoint runs).
        self.n_derived = len(task.derived)
        self.strata: list[list[tuple[int, int]]] = [[] for _ in range(task.n_strata)]
        for ax in task.axioms:
            self.strata[ax.stratum].append((self.derived_col[ax.head], ax.body))
        self._depends: dict[int, bool] = {}
        self._plans: dict[int, tuple[tuple[Threshold, ...], tuple[int, ...]]] = {}
        self._supports: dict[int, tuple[int, frozenset[int]]] = {}

    def junction_plan(self, node: int) -> tuple[tuple[Threshold, ...], tuple[int, ...]]:
        """How to evaluate the junction ``node``: counting thresholds and the remaining children.

        The children that are junctions over fluent literals of one sign are
        grouped by sign and split into connected components by shared atoms.
        The junction of a component (of two or more children) is *monotone*
        in its literals, and a monotone function f of n literals is the
        threshold "at least t hold" exactly when it is false on every
        (t−1)-subset and true on every t-subset of them (monotonicity
        gives every other assignment).  :meth:`_as_threshold` finds t on
        the n+1 prefix assignments and checks those C(n, t−1) + C(n, t)
        assignments on a synthetic batch, so the rewrite is proved, not
        guessed.  PDDL writes cardinality this way ("no three distinct blue
        cells", whether expanded into its C(25, 3) = 2,300 clauses or built as
        a counting DAG), and one popcount per state word replaces hundreds of
        Boolean operations.  Everything else stays a child.  Planned once per
        node.
        """
        found = self._plans.get(node)
        if found is not None:
            return found
        f = self.formulas
        kind = f.kind[node]
        by_sign: dict[int, list[int]] = {}
        children: list[int] = []
        for ch in f.data[node]:
            sign = self._support(ch)[0]
            if sign < 0:
                children.append(ch)
            else:
                by_sign.setdefault(sign, []).append(ch)
        thresholds: list[Threshold] = []
        for sign, members in sorted(by_sign.items()):
            for atoms, component in self._components(members):
                # with its literal children, else (a literal that is a separate
                # conjunct, say) without them
                junctions = [ch for ch in component if f.kind[ch] != LIT]
                t = None
                if len(junctions) > 0 and len(component) > 1:
                    t = self._as_threshold(kind, component, atoms, sign)
                if t is None and 1 < len(junctions) < len(component):
                    inner = sorted(frozenset().union(*(self._support(ch)[1] for ch in junctions)))
                    t = self._as_threshold(kind, junctions, inner, sign)
                    if t is not None:
                        component = [ch for ch in component if f.kind[ch] == LIT]
                        thresholds.append(t)
                        t = None
                if t is None:
                    children.extend(component)
                else:
                    thresholds.append(t)
        # children keep the DAG's order, so evaluation order does not depend on the grouping
        order = {ch: i for i, ch in enumerate(f.data[node])}
        found = (tuple(thresholds), tuple(sorted(children, key=order.__getitem__)))
        self._plans[node] = found
        return found

    def _support(self, node: int) -> tuple[int, frozenset[int]]:
        """(sign, atoms) of a formula over fluent literals of one sign (0 positive, 1 negated);
        sign -1 when the signs are mixed or an atom is not a fluent."""
        found = self._supports.get(node)
        if found is None:
            f = self.formulas
            kind = f.kind[node]
            if kind == CONST:
                found = (-1, frozenset())
            elif kind == LIT:
                atom, neg = f.data[node]
                found = (int(neg), frozenset((atom,))) if atom in self.bit_of \
                    else (-1, frozenset())
            else:
                parts = [self._support(ch) for ch in f.data[node]]
                signs = {sign for sign, _ in parts}
                found = (signs.pop(), frozenset().union(*(a for _, a in parts))) \
                    if len(signs) == 1 and -1 not in signs else (-1, frozenset())
            self._supports[node] = found
        return found

    def _as_threshold(self, kind: str, members: list[int], atoms: list[int],
                      sign: int) -> Threshold | None:
        """The junction (``kind``) of ``members`` as a :class:`Threshold`, if it is one (see
        :meth:`junction_plan`); None when it is not or checking would take too many rows."""
        n = len(atoms)

        bits = np.array([self.bit_of[a] for a in atoms], dtype=np.int64)
        weights = np.left_shift(U64(1), (bits & 63).astype(U64))

        def values(on: BoolArray) -> BoolArray:
            # the junction where exactly the literals ``on[r]`` (one column per atom) hold
            if sign:  # a negated literal holds where its atom is false
                on = ~on
            rows = np.zeros((len(on), self.words), dtype=U64)
            for w in np.unique(bits >> 6).tolist():
                here = (bits >> 6) == w
                rows[:, w] = np.bitwise_or.reduce(np.where(on[:, here], weights[here], U64(0)),
                                                  axis=1)
            ev = BatchEval(self, rows, plain=True)
            op = np.logical_and if kind == AND else np.logical_or
            out = ev.value(members[0]).copy()
            for ch in members[1:]:
                op(out, ev.value(ch), out=out)
            return out

        def subsets(size: int) -> BoolArray:
            chosen = np.array(list(itertools.combinations(range(n), size)), dtype=np.int64)
            on = np.zeros((len(chosen), n), dtype=bool)
            on[np.arange(len(chosen))[:, None], chosen.reshape(len(chosen), size)] = True
            return on

        if n > _THRESHOLD_MAX_ATOMS:  # the prefix rows alone would be n² bits
            return None
        # row m: the first m literals hold
        prefix = values(np.arange(n)[None, :] < np.arange(n + 1)[:, None])
        if prefix[0] or not prefix[-1]:
            return None  # constant (monotone, and true with none or false with all)
        t = int(np.argmax(prefix))
        if math.comb(n, t - 1) + math.comb(n, t) > _THRESHOLD_CHECK_ROWS:
            return None
        below = values(subsets(t - 1))
        at = values(subsets(t))
        if below.any() or not at.all():
            return None
        words: dict[int, int] = {}
        for a in atoms:
            b = self.bit_of[a]
            words[b >> 6] = words.get(b >> 6, 0) | (1 << (b & 63))
        # at least t literals hold: t atoms true, or (negated) at most n − t true
        if sign:
            return Threshold(tuple(sorted(words.items())), at_least=False, bound=n - t + 1)
        return Threshold(tuple(sorted(words.items())), at_least=True, bound=t)

    def _components(self, members: list[int]) -> list[tuple[list[int], list[int]]]:
        """Formulas grouped by shared atoms (union-find): (sorted atoms, formulas) per
        component."""
        parent: dict[int, int] = {}

        def root(a: int) -> int:
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        supports = {m: sorted(self._support(m)[1]) for m in members}
        for m in members:
            atoms = supports[m]
            for a in atoms:
                parent.setdefault(a, a)
            r = root(atoms[0])
            for a in atoms[1:]:
                parent[root(a)] = r
        groups: dict[int, tuple[list[int], list[int]]] = {}
        for a in sorted(parent):
            groups.setdefault(root(a), ([], []))[0].append(a)
        for m in members:
            groups[root(supports[m][0])][1].append(m)
        return [groups[r] for r in sorted(groups, key=lambda r: groups[r][0][0])]

    @staticmethod
    def _set(row: Bits, bit: int) -> None:
        row[bit >> 6] |= U64(1 << (bit & 63))

    def depends_on_derived(self, node: int) -> bool:
        """Whether formula node ``node`` reads a derived atom (such nodes are not cached during the
        fixpoint).
        """
        found = self._depends.get(node)
        if found is None:
            kind = self.formulas.kind[node]
            if kind == CONST:
                found = False
            elif kind == LIT:
                found = self.formulas.data[node][0] in self.derived_col
            else:
                found = any(self.depends_on_derived(c) for c in self.formulas.data[node])
            self._depends[node] = found
        return found


class BatchEval:
    """Values of condition nodes on a batch of states (rows of ``x``)."""

    def __init__(self, compiled: Compiled, x: Bits, plain: bool = False) -> None:
        self.c = compiled
        self.x = x
        self.n = len(x)
        self.plain = plain  # every junction from its children (no thresholds)
        self.cols: dict[int, BoolArray] = {}
        self.cache: dict[int, BoolArray] = {}
        self.counts: dict[Threshold, BoolArray] = {}
        self.derived: npt.NDArray[np.bool_] | None = None
        self._fixpoint = False

    def bit(self, b: int) -> BoolArray:
        """Column of state bit ``b`` over the batch, as booleans (cached)."""
        col = self.cols.get(b)
        if col is None:
            col = ((self.x[:, b >> 6] >> U64(b & 63)) & U64(1)).astype(bool)
            self.cols[b] = col
        return col

    def derived_values(self) -> npt.NDArray[np.bool_]:
        """All derived atoms on the batch, stratum by stratum, each to its fixpoint."""
        if self.derived is None:
            self.derived = np.zeros((self.n, self.c.n_derived), dtype=bool)
            self._fixpoint = True
            try:
                for rules in self.c.strata:
                    changed = True
                    while changed:
                        changed = False
                        for col, body in rules:
                            v = self.value(body)
                            grow = v & ~self.derived[:, col]
                            if grow.any():
                                self.derived[:, col] |= v
                                changed = True
            finally:
                self._fixpoint = False
        return self.derived

    def value(self, node: int) -> BoolArray:
        """Value of formula node ``node`` on every state of the batch (cached unless it reads
        derived atoms mid-fixpoint).

        Values are shared between nodes and with the caller, never modified in
        place: a junction writes into the fresh array of its first operation.
        """
        cached = self.cache.get(node)
        if cached is not None:
            return cached
        f = self.c.formulas
        kind = f.kind[node]
        out: BoolArray
        if kind == CONST:
            out = np.full(self.n, node == TRUE, dtype=bool)
        elif kind == LIT:
            atom, neg = f.data[node]
            b = self.c.bit_of.get(atom)
            if b is not None:
                out = self.bit(b)
            else:
                d = self.derived if self._fixpoint else self.derived_values()
                assert d is not None
                # a copy: the fixpoint keeps growing the derived columns
                out = d[:, self.c.derived_col[atom]].copy()
            if neg:
                out = ~out
        else:
            thresholds, children = ((), f.data[node]) if self.plain \
                else self.c.junction_plan(node)
            op = np.logical_and if kind == AND else np.logical_or
            values = itertools.chain((self.threshold(t) for t in thresholds),
                                     (self.value(ch) for ch in children))
            out = next(values)
            second = next(values, None)
            if second is not None:
                out = op(out, second)
                for v in values:
                    op(out, v, out=out)
        if not (self._fixpoint and self.c.depends_on_derived(node)):
            self.cache[node] = out
        return out

    def threshold(self, t: Threshold) -> BoolArray:
        """Value of a counting threshold on the batch: popcounts of the masked state words."""
        found = self.counts.get(t)
        if found is None:
            # uint8 counts overflow beyond four full words: widen then
            wide = np.int32 if len(t.words) > 3 else np.uint8
            total = np.zeros(self.n, dtype=wide)
            for word, mask in t.words:
                total += _popcount(self.x[:, word] & U64(mask))
            found = total >= t.bound if t.at_least else total < t.bound
            self.counts[t] = found
        return found


def _popcount(words: Bits) -> npt.NDArray[np.uint8]:
    """Set bits of each ``uint64`` (numpy ≥ 2's ``bitwise_count``, else a byte table)."""
    if hasattr(np, "bitwise_count"):
        return np.bitwise_count(words)
    table = np.array([bin(i).count("1") for i in range(256)], dtype=np.uint8)
    return table[np.ascontiguousarray(words).view(np.uint8).reshape(-1, 8)].sum(
        axis=1, dtype=np.uint8)


def _hash(x: Bits) -> npt.NDArray[np.uint64]:
    """A 64-bit hash per row whose *top* bits pick a hash-table slot: multiplicative hashing.

    Each word is folded in and the sum multiplied by an odd constant (⌊2^64/φ⌋,
    Knuth's "Fibonacci hashing", TAOCP vol. 3, §6.4); multiplication carries
    every bit of a word into the top bits, and a collision costs only a probe
    (rows are compared in full), so two passes per word beat a full mixer.
    """
    h = x[:, 0] * U64(_HASH_MULTIPLIER)
    for w in range(1, x.shape[1]):
        h ^= x[:, w]
        h *= U64(_HASH_MULTIPLIER)
    return h


class _Visited:
    """The stored states as an open-addressing hash table of state ids, probed a batch at once.

    Linear probing (Knuth, TAOCP vol. 3, §6.4, algorithm L) at load at most
    1/2.  A slot holds -1 (empty), a state id (its row is in the store) or,
    while a batch is being numbered, ``-2 - p`` for position ``p`` of the
    batch (a state not stored yet).  Rows are compared in full, so the hash
    only picks slots: a collision costs a probe, never a wrong answer.  Each
    probing round is a few numpy operations on the rows still unresolved;
    the table holds 4 bytes per slot (8 beyond 2^31 states).
    """

    def __init__(self, store: _Store, id_type: Any) -> None:
        self.store = store
        self.table: IntArray = np.full(1 << 10, -1, dtype=id_type)

    def _slots(self, h: npt.NDArray[np.uint64]) -> IntArray:
        """Home slots of hashes ``h``: their top bits."""
        bits = len(self.table).bit_length() - 1
        return (h >> U64(64 - bits)).astype(np.int64)

    def _reserve(self, count: int) -> None:
        """Grow the table (and re-insert the stored states) to hold ``count`` at load ≤ 1/2.

        The stored states are distinct, so re-inserting them needs no
        comparisons: inserted in order of their home slot, each state takes
        its home or the slot after its predecessor, whichever is later — a
        running maximum, after one sort of (home, id) pairs packed into
        64-bit words.  The few pushed past the last slot wrap around to the
        front.
        """
        size = len(self.table)
        if 2 * count <= size:
            return
        while 2 * count > size:
            size *= 2
        table = np.full(size, -1, dtype=self.table.dtype)
        self.table = table
        n = self.store.n
        if not n:
            return
        # in place where it can be: these arrays have a word per stored state
        packed = _hash(self.store.rows[:n])
        packed >>= U64(64 - (size.bit_length() - 1))  # the home slot
        packed <<= U64(32)
        packed |= np.arange(n, dtype=U64)
        packed.sort()
        ids = (packed & U64(0xFFFFFFFF)).astype(table.dtype)
        packed >>= U64(32)
        home = packed.view(np.int64)  # below 2^32: the same value
        rank = np.arange(n, dtype=np.int64)
        home -= rank
        np.maximum.accumulate(home, out=home)
        home += rank
        del rank
        wrapped = int(np.searchsorted(home, size))  # home is ascending now
        table[home[:wrapped]] = ids[:wrapped]
        ids = ids[wrapped:]
        slots = np.zeros(len(ids), dtype=np.int64)  # wrapped: probe on from slot 0
        while len(ids):
            free = table[slots] == -1
            table[slots[free]] = ids[free]  # distinct states: a contested slot has one winner
            lost = table[slots] != ids
            ids = ids[lost]
            slots = slots[lost] + 1

    def number(self, succ: Bits) -> IntArray:
        """State ids of the rows ``succ``; unseen rows are stored and numbered in order of first
        occurrence (so the numbering is that of a FIFO breadth-first search).

        A batch repeats many rows (a state reached from several states of
        the batch).  They are merged first, in cache: the rows sorted by
        (top hash bits, position) packed into one word, equal rows are
        adjacent with their first occurrence leading.  Only the distinct
        rows, in order of first occurrence, probe the table.  Rows that share
        the packed hash bits but differ (a collision, checked) send the
        batch through the table as it is.
        """
        n = len(succ)
        h = _hash(succ)
        if n < 64 or n >= 1 << 31:
            return self._probe(succ, h)
        # np.take / np.compress: much cheaper than fancy and boolean indexing
        shift = U64(max(1, (n - 1).bit_length()))
        packed = (h >> shift) << shift
        packed |= np.arange(n, dtype=U64)
        packed.sort()
        pos = (packed & ((U64(1) << shift) - U64(1))).astype(np.int64)
        top = packed >> shift
        del packed
        lead = np.empty(n, dtype=bool)
        lead[0] = True
        np.not_equal(top[1:], top[:-1], out=lead[1:])
        ordered = np.take(_flat(succ), pos, axis=0)
        same = ordered[1:] == ordered[:-1]
        if same.ndim > 1:
            same = same.all(axis=1)
        if not (same | lead[1:]).all():  # equal packed bits, different rows: a collision
            return self._probe(succ, h)
        group_of = np.empty(n, dtype=np.int64)
        group_of[pos] = np.cumsum(lead) - 1
        is_first = np.zeros(n, dtype=bool)
        is_first[np.compress(lead, pos)] = True  # each group's smallest position
        firsts = np.flatnonzero(is_first)  # in order of position
        id_of = np.empty(len(firsts), dtype=self.table.dtype)
        id_of[np.take(group_of, firsts)] = self._probe(np.take(succ, firsts, axis=0),
                                                       np.take(h, firsts))
        return np.take(id_of, group_of)

    def _probe(self, succ: Bits, h: npt.NDArray[np.uint64]) -> IntArray:
        """:meth:`number` through the table, row by row (``h``: the rows' hashes)."""
        n = len(succ)
        store = self.store
        base = store.n
        self._reserve(base + n)
        table = self.table
        mask = len(table) - 1
        # The batch is staged behind the stored rows, so a slot's value v is
        # a row of the store either way: v < base a state, v ≥ base the
        # batch position v - base of a state claimed during this call.
        rows = _flat(store.stage(succ))
        mine = _flat(succ)
        slots = self._slots(h)
        found = np.take(table, slots)  # what each row's slot holds, then the slot it resolves to
        pending: IntArray | None = None  # None: every row (the first round)
        while True:
            at = slots if pending is None else np.take(slots, pending)
            held = found if pending is None else np.take(table, at)
            free = np.flatnonzero(held == -1)
            if len(free):
                # claim: one of the rows contending for a free slot wins it
                claimed = np.take(at, free)
                table[claimed] = (free if pending is None else np.take(pending, free)) + base
                held[free] = np.take(table, claimed)
            if pending is not None:
                found[pending] = held
            differ = np.take(rows, held, axis=0) != \
                (mine if pending is None else np.take(mine, pending, axis=0))
            if differ.ndim > 1:
                differ = differ.any(axis=1)
            left = np.flatnonzero(differ)
            pending = left if pending is None else np.take(pending, left)
            if not len(pending):
                break
            slots[pending] = (np.take(slots, pending) + 1) & mask  # linear probing: next slot
        new = np.flatnonzero(found >= base)
        if len(new):
            new_slots = np.take(slots, new)
            # the first position of each new state: the smallest claim
            np.minimum.at(table, new_slots, (new + base).astype(table.dtype))
            first = np.compress(np.take(table, new_slots) == new + base, new)
            table[np.take(slots, first)] = np.arange(base, base + len(first), dtype=table.dtype)
            store.extend(np.take(succ, first, axis=0))
            found[new] = np.take(table, new_slots)
        return found


def _flat(rows: Bits) -> Bits:
    """One-word rows as a 1-D view (cheaper to gather and compare), others as they are."""
    return rows[:, 0] if rows.shape[1] == 1 else rows


class _Store:
    """A growable (n, words) array of state rows."""

    def __init__(self, words: int) -> None:
        self.rows = np.zeros((1024, words), dtype=U64)
        self.n = 0

    def extend(self, new: Bits) -> None:
        need = self.n + len(new)
        if need > len(self.rows):
            cap = max(need, 2 * len(self.rows))
            grown = np.zeros((cap, self.rows.shape[1]), dtype=U64)
            grown[: self.n] = self.rows[: self.n]
            self.rows = grown
        self.rows[self.n : need] = new
        self.n = need

    def stage(self, rows: Bits) -> Bits:
        """Copy ``rows`` just behind the stored ones, without storing them; return all rows."""
        n = self.n
        self.extend(rows)
        self.n = n
        return self.rows


class _Group:
    """Actions checked together: masks, residual nodes, and what all of them need."""

    def __init__(self, c: Compiled, fact: int, actions: list[int], narrow: bool = True) -> None:
        self.fact = fact  # the index fact (-1: none)
        self.ids = np.array(actions, dtype=np.int64)  # ascending
        self.pos = c.pos[self.ids]
        self.care = c.pos[self.ids] | c.neg[self.ids]  # (state & care) == pos: the literals hold
        self.residual = [(j, int(c.residual[k])) for j, k in enumerate(actions)
                         if c.residual[k] != TRUE]
        # The literals and residual node every action of the group needs: a
        # batch is narrowed to the rows that have them before the per-action
        # check (the turn bit halves the rows, a shared "supply left"
        # condition is evaluated once).
        self.common_pos = np.bitwise_and.reduce(self.pos, axis=0)
        self.common_care = self.common_pos | np.bitwise_and.reduce(c.neg[self.ids], axis=0)
        if fact >= 0:  # the rows have it already
            self.common_care[fact >> 6] &= ~U64(1 << (fact & 63))
            self.common_pos[fact >> 6] &= ~U64(1 << (fact & 63))
        nodes = {node for _, node in self.residual}
        self.common_residual = TRUE
        if narrow and len(nodes) == 1 and len(self.residual) == len(actions) > 1:
            self.common_residual = nodes.pop()
            self.residual = []
        self.narrow = narrow and len(actions) > 1 and \
            (bool(self.common_care.any()) or self.common_residual != TRUE)
        self.residual_of = np.full(len(actions), -1, dtype=np.int64)
        for j, node in self.residual:
            self.residual_of[j] = node


def successors(compiled: Compiled, x: Bits) -> tuple[IntArray, IntArray, Bits]:
    """All (row, action, successor row) of a batch, ordered by row then action."""
    ev = BatchEval(compiled, x)
    n_actions = compiled.n_actions
    # Each group yields its edges as keys row · |A| + action, ascending (rows
    # ascend, and a group's actions are in index order); one sort of the
    # keys, which are distinct, orders all edges by (row, action).
    keys: list[IntArray] = []
    # Facts true in no row of the batch rule out their whole group at once.
    present = np.bitwise_or.reduce(x, axis=0) if len(x) else np.zeros(x.shape[1], dtype=U64)
    present_words = [int(w) for w in present]
    for group in compiled.groups:
        fact = group.fact
        if fact >= 0 and not (present_words[fact >> 6] >> (fact & 63)) & 1:
            continue
        rows: IntArray | None = None if fact < 0 else np.flatnonzero(ev.bit(fact))
        if group.narrow:
            sub = x if rows is None else np.take(x, rows, axis=0)
            keep = ((sub & group.common_care) == group.common_pos).all(axis=1)
            if group.common_residual != TRUE:
                value = ev.value(group.common_residual)
                keep &= value if rows is None else np.take(value, rows)
            kept = np.flatnonzero(keep)
            rows = kept if rows is None else np.take(rows, kept)
        if rows is not None and not len(rows):
            continue
        keys.append(_applicable(ev, group, x if rows is None else np.take(x, rows, axis=0),
                                rows, n_actions))
    if compiled.singles is not None:
        keys.append(_applicable_singles(ev, compiled, x, n_actions))
    if keys:
        key = np.concatenate(keys) if len(keys) > 1 else keys[0]
        if len(keys) > 1 or compiled.singles is not None:
            key.sort()
        src, act = np.divmod(key, n_actions)
    else:
        src = np.empty(0, dtype=np.int64)
        act = np.empty(0, dtype=np.int64)
    if compiled.conditional:
        base = np.take(x, src, axis=0)
        deletes = compiled.delete[act]
        adds = compiled.add[act]
        by_action = np.argsort(act, kind="stable")
        sorted_act = act[by_action]
        for k in sorted(compiled.conditional):
            lo, hi = np.searchsorted(sorted_act, [k, k + 1])
            if lo == hi:
                continue
            edges = by_action[lo:hi]
            for cond, cadd, cdel in compiled.conditional[k]:
                on = edges[ev.value(cond)[src[edges]]]
                adds[on] |= cadd
                deletes[on] |= cdel
        # add-after-delete: an atom both deleted and added is true afterwards
        succ = (base & ~deletes) | adds
    else:  # np.take: much cheaper than fancy indexing
        succ = np.take(x, src, axis=0)
        succ &= np.take(compiled.keep, act, axis=0)
        succ |= np.take(compiled.add, act, axis=0)
    return src, act, succ


def _applicable(ev: BatchEval, group: _Group, sub: Bits, rows: IntArray | None,
                n_actions: int) -> IntArray:
    """Edge keys row · |A| + action of ``group`` on the rows ``sub`` (batch rows ``rows``,
    None: all)."""
    if sub.shape[1] == 1:
        ok = (sub[:, :1] & group.care[None, :, 0]) == group.pos[None, :, 0]
    else:
        ok = ((sub[:, None, :] & group.care[None]) == group.pos[None]).all(axis=2)
    for j, node in group.residual:
        col = ok[:, j]
        if col.any():
            value = ev.value(node)
            ok[:, j] = col & (value if rows is None else np.take(value, rows))
    flat = np.flatnonzero(ok)  # row-major, as np.nonzero, but cheaper for 2-D
    r, g = np.divmod(flat, ok.shape[1])
    return (r if rows is None else np.take(rows, r)) * n_actions + np.take(group.ids, g)


def _applicable_singles(ev: BatchEval, c: Compiled, x: Bits, n_actions: int) -> IntArray:
    """Edge keys of the actions alone in their index group, all at once.

    The (row, index fact) pairs of the batch are read off the state words
    one lowest set bit at a time (masked to the index facts), so the work
    follows the pairs, not rows × actions; each action is then checked on
    the rows where its index fact holds.  The pairs come out in no
    particular order: the caller sorts the keys.
    """
    singles = c.singles
    assert singles is not None
    rs: list[IntArray] = []
    js: list[IntArray] = []
    for word, mask in c.single_masks:
        vals = x[:, word] & mask
        rows = np.flatnonzero(vals)
        vals = np.take(vals, rows)
        while len(rows):
            low = vals & (~vals + U64(1))  # the lowest set bit, two's complement
            bit = np.frexp(low.astype(np.float64))[1] - 1  # exact: a power of two
            rs.append(rows)
            js.append(np.take(c.single_of_bit, bit + 64 * word))
            vals ^= low
            left = np.flatnonzero(vals)
            rows = np.take(rows, left)
            vals = np.take(vals, left)
    if not rs:
        return np.empty(0, dtype=np.int64)
    r = np.concatenate(rs)
    j = np.concatenate(js)
    ok = (_flat(np.take(x, r, axis=0)) & _flat(np.take(singles.care, j, axis=0))) == \
        _flat(np.take(singles.pos, j, axis=0))
    if ok.ndim > 1:
        ok = ok.all(axis=1)
    if singles.residual:
        node_of = np.take(singles.residual_of, j)
        for node in np.unique(np.compress(ok & (node_of >= 0), node_of)).tolist():
            on = np.flatnonzero(ok & (node_of == node))
            ok[on] = np.take(ev.value(node), np.take(r, on))
    return np.compress(ok, r) * n_actions + np.take(singles.ids, np.compress(ok, j))


def explore(
    compiled: Compiled,
    *,
    initial_turn: int = 0,
    dead_end: str = "wait",
    wait_action: int = -1,
    lose_action: int = -1,
    max_states: int = 5_000_000,
    progress: Progress | bool | None = None,
    batch: int = 32768,
    describe: Callable[[Bits], str] | None = None,
) -> ExplorationResult:
    """Breadth-first search from the initial state (see the module docstring).

    ``dead_end`` applies to the two-player game only; in the classical system a
    state without applicable actions simply has no edges (and is counted).
    Raises :class:`LimitExceeded` beyond ``max_states`` states and
    :class:`ExplorationInterrupted` on Ctrl-C.
    """
    if dead_end not in DEAD_END_MODES:
        raise HrliError(f"unknown dead-end mode {dead_end!r} (choose wait, error or lose)")
    return _explore(compiled, initial_turn, dead_end, wait_action, lose_action, max_states,
                    progress, batch, describe)


def _explore(
    c: Compiled,
    initial_turn: int,
    dead_end: str,
    wait_action: int,
    lose_action: int,
    max_states: int,
    progress: Progress | bool | None,
    batch: int,
    describe: Callable[[Bits], str] | None,
) -> ExplorationResult:
    start = time.perf_counter()
    report = _progress_reporter(progress)
    last_report = start
    init = np.zeros((1, c.words), dtype=U64)
    for a in c.task.init:
        Compiled._set(init[0], c.bit_of[a])
    if c.two_player and initial_turn == 1:
        Compiled._set(init[0], c.turn_bit)
    targets: list[IntArray] = []
    actions: list[npt.NDArray[np.int32]] = []
    # Integer widths by size: a state id fits 32 bits below 2^31 states, an
    # action id 16 bits below 2^15 actions (4 + 2 bytes per edge, not 8 + 4).
    state_type: Any = np.int32 if max_states < 2**31 - 2 else np.int64
    store = _Store(c.words)
    visited = _Visited(store, state_type)
    visited.number(init)
    action_type: Any = np.int16 if c.n_actions + 2 < 2**15 else np.int32
    degrees: list[IntArray] = []
    n_edges = 0
    dead_ends = 0
    lose_rows: list[IntArray] = []
    turn_mask = np.zeros(c.words, dtype=U64)
    if c.two_player:
        Compiled._set(turn_mask, c.turn_bit)
    # A dense check materialises (batch × actions × words) words: keep it ~4M.
    if c.dense:  # the dense check materialises batch × actions × words words
        limit = min(batch, max(256, 4_000_000 // max(1, c.n_actions * c.words)))
    else:
        limit = batch
    head = 0
    try:
        while head < store.n:
            # Near the state limit, shrink the batch so that the search stops
            # close to the limit instead of a whole wide batch beyond it.
            degree_estimate = max(1.0, n_edges / head) if head else 1.0
            room = int((max_states - store.n + 1) / degree_estimate)
            end = min(store.n, head + max(64, min(limit, room)))
            x = store.rows[head:end]
            src, act, succ = successors(c, x)
            degree = np.bincount(src, minlength=len(x))
            stuck = np.flatnonzero(degree == 0)
            if len(stuck):
                dead_ends += len(stuck)
                if c.two_player:
                    if dead_end == "error":
                        row = x[stuck[0]]
                        who = "human" if (int(row[c.turn_bit >> 6]) >> (c.turn_bit & 63)) & 1 \
                            else "robot"
                        where = describe(row[None]) if describe else f"state {head + stuck[0]}"
                        raise DeadEndError(
                            f"the {who} has no applicable action in {where}",
                        )
                    if dead_end == "wait":
                        extra = x[stuck] ^ turn_mask
                        extra_act = np.full(len(stuck), wait_action, dtype=np.int64)
                    else:
                        extra = x[stuck].copy()
                        extra_act = np.full(len(stuck), lose_action, dtype=np.int64)
                        lose_rows.append(stuck + head)
                    src = np.concatenate((src, stuck))
                    act = np.concatenate((act, extra_act))
                    succ = np.concatenate((succ, extra))
                    order = np.argsort(src, kind="stable")
                    src, act, succ = src[order], act[order], succ[order]
                    degree[stuck] = 1
            ids = visited.number(succ)
            targets.append(ids.astype(state_type, copy=False))
            actions.append(act.astype(action_type))
            degrees.append(degree)
            n_edges += len(ids)
            head = end
            if store.n > max_states:
                raise LimitExceeded(
                    f"state limit reached: more than {max_states:,} states "
                    f"({store.n:,} found, {head:,} expanded, {n_edges:,} edges) after "
                    f"{time.perf_counter() - start:.1f} s; raise the limit with --max-states"
                )
            if report is not None:
                now = time.perf_counter()
                if now - last_report >= 0.5 and now - start >= 1.0:
                    report(store.n, n_edges, now - start)
                    last_report = now
    except KeyboardInterrupt as exc:
        raise ExplorationInterrupted(
            f"interrupted: {store.n:,} states found, {head:,} expanded, {n_edges:,} edges "
            f"after {time.perf_counter() - start:.1f} s"
        ) from exc
    else:
        if isinstance(report, _Bar):  # the final count (tqdm draws it only after its delay)
            report(store.n, n_edges, time.perf_counter() - start)
    finally:
        if isinstance(report, _Bar):
            report.close()
    seconds = time.perf_counter() - start
    n = store.n
    offsets = np.zeros(n + 1, dtype=np.int64)
    if degrees:
        np.cumsum(np.concatenate(degrees), out=offsets[1:])
    lose: BoolArray | None = None
    if c.two_player and dead_end == "lose":
        lose = np.zeros(n, dtype=bool)
        if lose_rows:
            lose[np.concatenate(lose_rows)] = True
    return ExplorationResult(
        bits=store.rows[:n].copy(),
        offsets=offsets,
        targets=np.concatenate(targets) if targets else np.empty(0, dtype=state_type),
        edge_action=np.concatenate(actions) if actions else np.empty(0, dtype=action_type),
        dead_ends=dead_ends,
        lose=lose,
        seconds=seconds,
    )


class _Bar:
    """The default reporter: a states counter on stderr (hrli.progress), edges beside it."""

    def __init__(self) -> None:
        self.bar = progress_display.bar("exploring", unit="states")

    def __call__(self, states: int, edges: int, seconds: float) -> None:
        self.bar.update(states - self.bar.n)
        self.bar.set_postfix_str(f"{edges:,} edges")

    def close(self) -> None:
        self.bar.close()


def _progress_reporter(progress: Progress | bool | None) -> Progress | None:
    """A callable is used as it is; ``True``/``False``/``None`` follow :mod:`hrli.progress`."""
    if callable(progress):
        return progress
    if not progress_display.enabled(progress):
        return None
    return _Bar()


def derived_of(compiled: Compiled) -> Callable[[Bits], BoolArray]:
    """A function giving the derived atoms of state rows (for ``StateGraph.atoms``)."""

    def values(rows: Bits) -> BoolArray:
        full = np.zeros((len(rows), compiled.words), dtype=U64)
        full[:, : rows.shape[1]] = rows
        return BatchEval(compiled, full).derived_values()

    return values


__all__ = [
    "Compiled",
    "BatchEval",
    "DeadEndError",
    "ExplorationInterrupted",
    "ExplorationResult",
    "explore",
    "successors",
    "derived_of",
]
