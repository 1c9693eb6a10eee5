"""A thin layer over BuDDy, the BDD package Spot ships (``spot.buddy``).

Why BuDDy (measured by ``bench/bdd_packages.py``, docs/symbolic.md): on the
symbolic backend's own workload — one transition BDD per ground action of the
N×N gridworld, partitioned forward reachability and one backward fixpoint —
it was 5–10× faster than CUDD through ``dd.cudd`` and used less memory, and
Spot is a dependency already.  Spot's binding has no ``bddPair`` constructor,
so renaming is done either by :func:`BddManager.rename` with one
``bdd_compose`` per variable (the target variable is never in the support, so
it is a renaming) or, for many variables at once, by :func:`BddManager.shift`,
a relational product with the identity relation; and it has no dynamic
reordering: the variable order is chosen once
(:mod:`hrli.compiler.symbolic_ground` documents the heuristic).

BuDDy is one global package per process, shared with Spot: each manager asks
for its own fresh block of variables (``bdd_extvarnum``) and names them, so
several games (and Spot's automata) coexist.  BDD objects are reference
counted by the binding; nothing here needs explicit freeing.

The manager is part of the solver (it knows nothing of PDDL): the symbolic
game type (:mod:`hrli.solver.symbolic`) is built on it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

BDD = Any  # a ``spot.buddy.bdd``; the binding has no type stubs


#: BuDDy's node table grows by at most this many nodes at a time (BuDDy's own
#: limit, as Spot leaves it, is 524,288) ...
NODE_TABLE_STEP = 8_000_000
#: ... whenever fewer than this percentage of its nodes are free after a
#: garbage collection (BuDDy's default is 20).
MIN_FREE_NODES = 50


def _buddy() -> Any:
    from spot import buddy

    return buddy


def _tune(buddy: Any) -> None:
    """Let BuDDy's node table grow in large steps.

    Every garbage collection empties BuDDy's operation caches, and the
    symbolic solver's sets have 10⁵–10⁶ nodes: with BuDDy's defaults the
    table grows in small steps, collecting (and losing the caches) often.
    Measured on the 7×7 gridworld's solve: 20–25 % fewer CPU seconds, for a
    peak of 253 MB instead of 165 MB.  The settings are BuDDy's, one per
    process, so they apply to Spot's BDDs too (which are small).
    """
    buddy.bdd_setmaxincrease(NODE_TABLE_STEP)
    buddy.bdd_setminfreenodes(MIN_FREE_NODES)


class BddManager:
    """Named BDD variables in a fixed order, over BuDDy.

    ``names`` gives the variables from the top of the order to the bottom;
    ``level(name)`` is a variable's position in that list.
    """

    def __init__(self, names: Sequence[str]) -> None:
        self.b = _buddy()
        _tune(self.b)
        self.true: BDD = self.b.bddtrue
        self.false: BDD = self.b.bddfalse
        self.names: tuple[str, ...] = ()
        self._index: dict[str, int] = {}
        self._position: dict[int, int] = {}
        self._vars: dict[str, BDD] = {}
        self.extend(names)

    def extend(self, names: Sequence[str]) -> None:
        """Add variables below all existing ones (BuDDy appends new variables
        at the bottom of the order; nothing here reorders)."""
        if len(set(names)) != len(names) or set(names) & set(self._index):
            raise ValueError("BDD variable names must be distinct")
        if not names:
            return
        first = int(self.b.bdd_extvarnum(len(names)))
        for i, name in enumerate(names):
            self._index[name] = first + i
            self._position[first + i] = len(self.names) + i
            self._vars[name] = self.b.bdd_ithvar(first + i)
        self.names = self.names + tuple(names)

    # --- variables -------------------------------------------------------
    def var(self, name: str) -> BDD:
        """The BDD of the variable called ``name``."""
        return self._vars[name]

    def level(self, name: str) -> int:
        """The position of ``name`` in the order (0 = top)."""
        return self._position[self._index[name]]

    def cube(self, names: Iterable[str]) -> BDD:
        """The conjunction of the positive literals of ``names`` (a variable set)."""
        out = self.true
        for n in names:
            out = out & self.var(n)
        return out

    def minterm(self, values: Mapping[str, bool]) -> BDD:
        """The conjunction of the literals ``name = value``."""
        out = self.true
        for n, v in values.items():
            out = out & (self.var(n) if v else -self.var(n))
        return out

    # --- operations ------------------------------------------------------
    @staticmethod
    def neg(u: BDD) -> BDD:
        """``¬u``."""
        return -u

    def exist(self, u: BDD, cube: BDD) -> BDD:
        """∃ of the variables in ``cube`` over ``u``."""
        return self.b.bdd_exist(u, cube)

    def and_exist(self, u: BDD, v: BDD, cube: BDD) -> BDD:
        """``∃cube. u ∧ v`` in one pass (BuDDy's relational product)."""
        return self.b.bdd_appex(u, v, self.b.bddop_and, cube)

    def identity(self, pairs: Sequence[tuple[str, str]]) -> BDD:
        """``⋀ (src ↔ dst)`` over ``pairs``: the identity relation, for
        :meth:`shift`.  With each ``dst`` next to its ``src`` in the order it
        has three nodes per pair; it is built from the bottom of the order up
        so that every conjunction is with a smaller BDD."""
        out = self.true
        for src, dst in sorted(pairs, key=lambda p: -min(self.level(p[0]), self.level(p[1]))):
            out = out & self.b.bdd_biimp(self.var(src), self.var(dst))
        return out

    def shift(self, u: BDD, identity: BDD, sources: BDD) -> BDD:
        """``u`` renamed along ``identity`` (from :meth:`identity`), in one pass.

        ``u[src := dst] = ∃src. u ∧ ⋀(src ↔ dst)`` when no ``dst`` is in the
        support of ``u``; ``sources`` is the cube of the ``src`` variables.
        Spot's binding of BuDDy cannot build the ``bddPair`` that
        ``bdd_replace`` needs, and this relational product does the same
        renaming in one ``bdd_appex``: with interleaved variables it is linear
        in the size of ``u``, where :meth:`rename` takes one pass per variable.
        """
        return self.b.bdd_appex(u, identity, self.b.bddop_and, sources)

    def rename(self, u: BDD, pairs: Sequence[tuple[str, str]]) -> BDD:
        """``u`` with each variable ``src`` replaced by ``dst`` (``dst`` ∉ support)."""
        for src, dst in pairs:
            u = self.b.bdd_compose(u, self.var(dst), self._index[src])
        return u

    def cofactor(self, u: BDD, literals: BDD, variables: BDD) -> BDD:
        """The cofactor of ``u`` by a conjunction of ``literals`` over ``variables``.

        By BuDDy's ``bdd_constrain`` (Coudert and Madre's generalised
        cofactor), which is the ordinary cofactor when its second argument is
        a cube, as ``literals`` is.  Measured on the 6×6 gridworld's template
        sets: 2.2× faster than ``∃variables. u ∧ literals`` (one relational
        product), which was itself faster than BuDDy's ``bdd_restrict`` (8 ms a
        call against 0.3 ms).  ``variables`` (the support of ``literals``) is
        kept for callers that have it.
        """
        if literals == self.true:
            return u
        return self.b.bdd_constrain(u, literals)

    def intersects(self, u: BDD, v: BDD) -> bool:
        """Whether ``u ∧ v`` is satisfiable, without building ``u ∧ v``."""
        return bool(self.b.bdd_have_common_assignment(u, v))

    def iff(self, u: BDD, v: BDD) -> BDD:
        """``u ↔ v``."""
        return self.b.bdd_biimp(u, v)

    def ite(self, c: BDD, t: BDD, e: BDD) -> BDD:
        """If ``c`` then ``t`` else ``e``."""
        return self.b.bdd_ite(c, t, e)

    def conj(self, parts: Iterable[BDD]) -> BDD:
        """The conjunction of ``parts`` (true when empty)."""
        out = self.true
        for p in parts:
            out = out & p
            if out == self.false:
                break
        return out

    def disj(self, parts: Iterable[BDD]) -> BDD:
        """The disjunction of ``parts`` (false when empty)."""
        out = self.false
        for p in parts:
            out = out | p
            if out == self.true:
                break
        return out

    def count(self, u: BDD, cube: BDD) -> int:
        """The number of assignments to the variables of ``cube`` satisfying ``u``
        (exact, a Python integer); variables of ``u`` outside ``cube`` are
        quantified out first.

        BuDDy's ``bdd_satcountset`` divides a double count over *every* BuDDy
        variable of the process, which overflows once more than about a
        thousand variables exist (many games in one process); so the count is
        a walk over the nodes here.
        """
        b = self.b
        levels: list[int] = []
        c = cube
        while c != self.true and c != self.false:
            levels.append(self._position[int(b.bdd_var(c))])
            c = b.bdd_high(c)
        rank = {lvl: i for i, lvl in enumerate(levels)}  # cube variables in order
        n = len(levels)
        support = b.bdd_support(u)
        other = self.true
        s = support
        while s != self.true and s != self.false:
            if self._position[int(b.bdd_var(s))] not in rank:
                other = other & b.bdd_ithvar(int(b.bdd_var(s)))
            s = b.bdd_high(s)
        if other != self.true:
            u = self.exist(u, other)
        false_id, true_id = self.false.id(), self.true.id()
        memo: dict[int, tuple[int, int]] = {}  # node id -> (count below, rank)

        def rank_of(node: BDD) -> int:
            key = node.id()
            if key in (false_id, true_id):
                return n
            return rank[self._position[int(b.bdd_var(node))]]

        def value(node: BDD) -> int:
            key = node.id()
            if key == false_id:
                return 0
            if key == true_id:
                return 1
            return memo[key][0]

        stack = [(u, False)]
        while stack:
            node, ready = stack.pop()
            key = node.id()
            if key in (false_id, true_id) or key in memo:
                continue
            low, high = b.bdd_low(node), b.bdd_high(node)
            if not ready:
                stack.append((node, True))
                stack.append((low, False))
                stack.append((high, False))
                continue
            r = rank_of(node)
            # a child that skips cube variables stands for 2^skipped assignments
            below_low = value(low) << (rank_of(low) - r - 1)
            below_high = value(high) << (rank_of(high) - r - 1)
            memo[key] = (below_low + below_high, r)
        return value(u) << rank_of(u)

    def node_count(self, u: BDD) -> int:
        """Number of BDD nodes of ``u``."""
        return int(self.b.bdd_nodecount(u))

    def pick(self, u: BDD, names: Sequence[str]) -> dict[str, bool] | None:
        """One satisfying assignment of ``names`` (the lowest in variable order), or None."""
        if u == self.false:
            return None
        out: dict[str, bool] = {}
        for n in sorted(names, key=self.level):
            x = self.var(n)
            low = u & -x
            if low != self.false:
                out[n] = False
                u = low
            else:
                out[n] = True
                u = u & x
        return out

    # --- structure, for export ---------------------------------------------
    def node_table(self, roots: Sequence[BDD]) -> tuple[list[tuple[int, int, int]], list[int]]:
        """The nodes below ``roots`` as ``(level, low, high)`` rows, children first.

        Row ids start at 2 (0 is false, 1 is true); the numbering is a
        depth-first walk of the roots in the order given, so it is the same
        on every run.  Returns the rows and each root's id.
        """
        b = self.b
        ids: dict[int, int] = {}
        rows: list[tuple[int, int, int]] = []
        false_id = self.false.id()
        true_id = self.true.id()

        def node_id(u: BDD) -> int:
            key = u.id()
            if key == false_id:
                return 0
            if key == true_id:
                return 1
            found = ids.get(key)
            if found is not None:
                return found
            # iterative post-order walk (BDDs can be deeper than Python's stack)
            stack = [(u, False)]
            while stack:
                node, expanded = stack.pop()
                k = node.id()
                if k in ids or k in (false_id, true_id):
                    continue
                low, high = b.bdd_low(node), b.bdd_high(node)
                if expanded:
                    ids[k] = len(rows) + 2
                    rows.append((self._position[int(b.bdd_var(node))], _id(low), _id(high)))
                else:
                    stack.append((node, True))
                    stack.append((high, False))
                    stack.append((low, False))
            return ids[key]

        def _id(u: BDD) -> int:
            k = u.id()
            if k == false_id:
                return 0
            if k == true_id:
                return 1
            return ids[k]

        return rows, [node_id(r) for r in roots]

    def node_arrays(self, roots: Sequence[BDD]) -> tuple[Any, Any, Any, list[int]]:
        """The nodes below ``roots`` as arrays ``level, low, high`` (numpy, int64), children first,
        in a numbering that depends only on the functions stored.

        Row ``i`` is node id ``i + 2`` (0 is false, 1 is true).  Nodes are numbered level by
        level from the bottom of the order, and inside a level by their (low, high) ids; since a
        BDD node is unique given its level and children, the numbering is canonical: equal sets
        of functions give equal tables, whatever else the process did before.  Returns the
        arrays and each root's id.

        The walk over the nodes is BuDDy's own ``bdd_fnsave``, one call per distinct root into
        a temporary directory; the files name nodes by BuDDy's internal indices, which are
        shared by all roots.  Each file's rows are kept only for the indices no earlier file
        had (a table of seen indices), so the union is held once: the roots of a templates file
        share most of their nodes, and keeping every file's rows whole, then merging, had
        peaked at 3–4 times the table's size.  A root that an earlier file already holds is
        not written at all.  (A walk in Python costs a few microseconds per node, too slow for
        the millions of nodes of large games.)
        """
        import os
        import tempfile

        import numpy as np

        b = self.b
        false_id, true_id = self.false.id(), self.true.id()
        distinct: dict[int, BDD] = {}
        for r in roots:
            distinct.setdefault(r.id(), r)
        internal = [k for k in distinct if k not in (false_id, true_id)]
        seen = np.zeros(max([int(b.bdd_getallocnum()), *internal]) + 1, dtype=bool)
        chunks: list[Any] = []
        with tempfile.TemporaryDirectory(prefix="hrli-bdd-") as tmp:
            for i, key in enumerate(internal):
                if seen[key]:
                    continue  # written with an earlier root, and so is everything below it
                name = os.path.join(tmp, f"{i}.bdd")
                if int(b.bdd_fnsave(name, distinct[key])) != 0:
                    raise OSError(f"BuDDy could not write {name}")
                with open(name, "rb") as fh:
                    fh.readline()  # "nodes varnum"
                    fh.readline()  # the variable order
                    chunk = np.fromstring(fh.read(), dtype=np.int64, sep=" ").reshape(-1, 4)
                os.unlink(name)
                chunk = chunk[~seen[chunk[:, 0]]]
                seen[chunk[:, 0]] = True
                chunks.append(chunk)
        del seen
        table = np.concatenate(chunks) if chunks else np.zeros((0, 4), np.int64)
        del chunks
        # Sorted by BuDDy index, one column at a time; node indices fit in 32 bits (BuDDy's
        # own are ints), which halves the arrays that live through the numbering below.
        by_id = np.argsort(table[:, 0], kind="stable")
        uid = table[by_id, 0].astype(np.int32)
        var = table[by_id, 1]
        children = [table[by_id, 2], table[by_id, 3]]
        del table, by_id
        n = len(uid)
        var_position = np.full(int(var.max(initial=0)) + 1, -1, dtype=np.int64)
        for v, pos in self._position.items():
            if v < len(var_position):
                var_position[v] = pos
        level = var_position[var]
        del var
        if (level < 0).any():
            raise ValueError("a stored BDD has a variable of another manager")

        def index(child: Any) -> Any:  # row index of a child; -1 for false, -2 for true
            k = np.searchsorted(uid, child).astype(np.int32)
            constant = child <= 1
            k[constant] = -1 - child[constant]
            return k

        lo_idx = index(children[0])
        hi_idx = index(children[1])
        del children
        new_id = np.zeros(n, dtype=np.int32)
        out_level = np.empty(n, dtype=np.int64)
        out_low = np.empty(n, dtype=np.int64)
        out_high = np.empty(n, dtype=np.int64)
        by_level = np.argsort(-level, kind="stable")
        bounds = np.flatnonzero(np.diff(level[by_level])) + 1

        def child_ids(idx: Any) -> Any:  # the new id of each child (constants keep 0 and 1)
            return np.where(idx < 0, -1 - idx, new_id[np.maximum(idx, 0)]).astype(np.int64)

        nxt = 2
        for group in np.split(by_level, bounds) if n else []:
            lo = child_ids(lo_idx[group])
            hi = child_ids(hi_idx[group])
            order = np.lexsort((hi, lo))
            g = group[order]
            ids = np.arange(nxt, nxt + len(g))
            new_id[g] = ids
            out_level[ids - 2] = level[g]
            out_low[ids - 2] = lo[order]
            out_high[ids - 2] = hi[order]
            nxt += len(g)

        def root_id(r: BDD) -> int:
            k = r.id()
            if k == false_id:
                return 0
            if k == true_id:
                return 1
            return int(new_id[int(np.searchsorted(uid, k))])

        return out_level, out_low, out_high, [root_id(r) for r in roots]
