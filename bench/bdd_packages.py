"""Which BDD package: the same workload on CUDD (``dd.cudd``), BuDDy (Spot's
``spot.buddy``) and ``dd``'s pure-Python ``dd.autoref``.

The workload is the one the symbolic backend runs (docs/symbolic.md): the
N×N block gridworld as a turn-based game, fluents ``blue(c)``, ``red(c)``
and the turn bit as BDD variables with current and next copies interleaved,
one transition BDD per ground action over the variables it changes (its
precondition, including "fewer than three blocks of my colour" by the
counting construction, and ``x' ⇔ f(x)`` for each changed variable), then

* forward reachability from the empty board (human first), by the
  partitioned image ``∃x_M. X ∧ T_a`` renamed back, until nothing is new;
* one backward fixpoint: the states that can reach "cells (1,1) and (N,N)
  occupied and at least four cells occupied" (``μY. G ∨ pre(Y)``).

The reachable-state count is checked against the closed form
``Σ_{b,r≤3} n!/(b! r! (n-b-r)!)`` (n = N² cells; every configuration has
exactly one player to move), which does not depend on any BDD package.

Each package runs in its own child process so its peak RSS is its own.
Usage::

    python bench/bdd_packages.py                 # 6×6 and 7×7 on all three
    python bench/bdd_packages.py --sizes 8 --packages cudd buddy
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from math import factorial
from typing import Any


def closed_form(n_side: int) -> int:
    n = n_side * n_side
    return sum(
        factorial(n) // (factorial(b) * factorial(r) * factorial(n - b - r))
        for b in range(4)
        for r in range(4)
    )


class DdOps:
    """``dd.cudd`` or ``dd.autoref`` (same API)."""

    def __init__(self, module: str) -> None:
        if module == "cudd":
            from dd import cudd

            self.bdd: Any = cudd.BDD()
            # the interleaved order is chosen; sifting would only cost time here
            self.bdd.configure(reordering=False)
        else:
            from dd import autoref

            self.bdd = autoref.BDD()
        self.true = self.bdd.true
        self.false = self.bdd.false

    def declare(self, names: list[str]) -> None:
        self.bdd.declare(*names)

    def var(self, name: str) -> Any:
        return self.bdd.var(name)

    def exist_and(self, names: list[str], u: Any, v: Any) -> Any:
        if hasattr(self.bdd, "and_exists"):
            return self.bdd.and_exists(u, v, set(names))
        return self.bdd.exist(names, u & v)

    def rename(self, u: Any, mapping: dict[str, str]) -> Any:
        return self.bdd.let(mapping, u)

    def count(self, u: Any, names: list[str]) -> int:
        return int(self.bdd.count(u, nvars=len(names)))

    def nodes(self) -> int:
        return len(self.bdd)

    @staticmethod
    def neg(u: Any) -> Any:
        return ~u


class BuddyOps:
    """BuDDy through Spot's Python binding."""

    def __init__(self) -> None:
        from spot import buddy

        self.b = buddy
        # Spot has initialised BuDDy already (bdd_init may run only once).
        self.index: dict[str, int] = {}
        self.true = buddy.bddtrue
        self.false = buddy.bddfalse

    def declare(self, names: list[str]) -> None:
        first = self.b.bdd_extvarnum(len(names))
        for i, name in enumerate(names):
            self.index[name] = first + i

    def var(self, name: str) -> Any:
        return self.b.bdd_ithvar(self.index[name])

    def exist_and(self, names: list[str], u: Any, v: Any) -> Any:
        cube = self.b.bddtrue
        for n in names:
            cube = self.b.bdd_and(cube, self.b.bdd_ithvar(self.index[n]))
        return self.b.bdd_appex(u, v, self.b.bddop_and, cube)

    def rename(self, u: Any, mapping: dict[str, str]) -> Any:
        # Spot's binding exposes no bddPair constructor, so bdd_replace is out
        # of reach: compose one variable at a time (the target variable is
        # never in the support here, so this is a renaming).
        for src, dst in mapping.items():
            u = self.b.bdd_compose(u, self.b.bdd_ithvar(self.index[dst]), self.index[src])
        return u

    def count(self, u: Any, names: list[str]) -> int:
        cube = self.b.bddtrue
        for n in names:
            cube = self.b.bdd_and(cube, self.b.bdd_ithvar(self.index[n]))
        return round(self.b.bdd_satcountset(u, cube))  # a double: exact below 2^53

    def nodes(self) -> int:
        return int(self.b.bdd_getnodenum())

    @staticmethod
    def neg(u: Any) -> Any:
        return -u


def at_most(ops: Any, xs: list[Any], k: int) -> Any:
    """``Σ xs ≤ k`` by dynamic programming over the variables (last first)."""
    # row[j] = "the suffix has at most j more true" for j = 0..k
    row = [ops.true] * (k + 1)
    for x in reversed(xs):
        nx = ops.neg(x)
        row = [(nx & row[j]) | (x & row[j - 1]) if j else (nx & row[0]) for j in range(k + 1)]
    return row[k]


def at_least(ops: Any, xs: list[Any], k: int) -> Any:
    return ops.neg(at_most(ops, xs, k - 1)) if k > 0 else ops.true


def iff(ops: Any, a: Any, b: Any) -> Any:
    return (a & b) | (ops.neg(a) & ops.neg(b))


def run(package: str, n_side: int) -> dict[str, Any]:
    ops: Any = DdOps(package) if package in ("cudd", "autoref") else BuddyOps()
    cells = [f"{r}_{c}" for r in range(n_side) for c in range(n_side)]
    current: list[str] = []
    for cell in cells:
        current += [f"b{cell}", f"r{cell}"]
    current.append("turn")  # set: the human moves
    names: list[str] = []
    for v in current:
        names += [v, v + "'"]
    start = time.perf_counter()
    ops.declare(names)
    blue = [ops.var(f"b{c}") for c in cells]
    red = [ops.var(f"r{c}") for c in cells]
    turn = ops.var("turn")
    turn_next = ops.var("turn'")
    blue_ok = at_most(ops, blue, 2)
    red_ok = at_most(ops, red, 2)
    relations: list[tuple[list[str], Any]] = []
    for i, cell in enumerate(cells):
        empty = ops.neg(blue[i]) & ops.neg(red[i])
        sides = (("b", blue, blue_ok, ops.neg(turn)), ("r", red, red_ok, turn))
        for colour, mine, ok, player in sides:
            v = f"{colour}{cell}"
            flip = iff(ops, turn_next, ops.neg(turn))
            place = player & empty & ok & ops.var(v + "'") & flip
            remove = player & mine[i] & ops.neg(ops.var(v + "'")) & flip
            relations.append(([v, "turn"], place))
            relations.append(([v, "turn"], remove))
    build = time.perf_counter() - start

    start = time.perf_counter()
    init = turn
    for b, r in zip(blue, red, strict=True):
        init = init & ops.neg(b) & ops.neg(r)
    reached = init
    frontier = init
    while frontier != ops.false:
        new = ops.false
        for changed, rel in relations:
            img = ops.exist_and(changed, frontier, rel)
            new = new | ops.rename(img, {v + "'": v for v in changed})
        frontier = new & ops.neg(reached)
        reached = reached | frontier
    reach = time.perf_counter() - start
    states = ops.count(reached, current)

    start = time.perf_counter()
    occupied = [b | r for b, r in zip(blue, red, strict=True)]
    goal = reached & occupied[0] & occupied[-1] & at_least(ops, occupied, 4)
    y = goal
    while True:
        pre = ops.false
        for changed, rel in relations:
            # pre_a(Y) = ∃x'_M. T_a ∧ Y[x'_M/x_M]: only the changed copies differ
            part = ops.rename(y, {v: v + "'" for v in changed})
            pre = pre | ops.exist_and([v + "'" for v in changed], rel, part)
        grown = y | (pre & reached)
        if grown == y:
            break
        y = grown
    fixpoint = time.perf_counter() - start
    return {
        "package": package,
        "grid": n_side,
        "states": states,
        "expected": closed_form(n_side),
        "build_s": round(build, 3),
        "reach_s": round(reach, 3),
        "fixpoint_s": round(fixpoint, 3),
        "backward_states": ops.count(y, current),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[6, 7])
    parser.add_argument("--packages", nargs="+", default=["cudd", "buddy", "autoref"])
    parser.add_argument("--child", nargs=2, metavar=("PACKAGE", "N"), help=argparse.SUPPRESS)
    parser.add_argument("--timeout", type=float, default=300.0)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(run(args.child[0], int(args.child[1]))))
        return 0
    rows = []
    import importlib.util

    if importlib.util.find_spec("dd") is None:
        dropped = [p for p in args.packages if p in ("cudd", "autoref")]
        if dropped:
            print(f"skipping {', '.join(dropped)}: the dd package is not installed "
                  "(pip install dd; hrli itself does not need it)")
        args.packages = [p for p in args.packages if p not in ("cudd", "autoref")]
    for n_side in args.sizes:
        for package in args.packages:
            try:
                out = subprocess.run(
                    [sys.executable, __file__, "--child", package, str(n_side)],
                    capture_output=True, text=True, timeout=args.timeout, check=True,
                )
                row = json.loads(out.stdout)
            except subprocess.TimeoutExpired:
                row = {"package": package, "grid": n_side, "timeout": args.timeout}
            rows.append(row)
            print(json.dumps(row), flush=True)
    print()
    print("| grid | package | states (closed form) | build s | reach s | fixpoint s | "
          "vs cudd (reach+fix) | peak MB |")
    print("|---|---|---|---|---|---|---|---|")
    for n_side in args.sizes:
        base = next((r for r in rows if r["grid"] == n_side and r["package"] == "cudd"
                     and "timeout" not in r), None)
        for r in rows:
            if r["grid"] != n_side:
                continue
            if "timeout" in r:
                print(f"| {n_side}×{n_side} | {r['package']} | – | – | > {r['timeout']:.0f} s "
                      f"| – | – | – |")
                continue
            ok = "✓" if r["states"] == r["expected"] else "✗"
            ratio = "–"
            if base is not None:
                t = r["reach_s"] + r["fixpoint_s"]
                ratio = f"{t / max(base['reach_s'] + base['fixpoint_s'], 1e-9):.2f}×"
            print(f"| {n_side}×{n_side} | {r['package']} | {r['states']:,} {ok} | "
                  f"{r['build_s']} | {r['reach_s']} | {r['fixpoint_s']} | {ratio} | "
                  f"{r['peak_rss_mb']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
