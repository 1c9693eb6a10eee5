"""``hrli verify`` on a symbolic templates file (docs/symbolic.md, "Verification").

Like the explicit verifier (docs/verifier.md), this shares no code with the
solvers.  It has its own reader of the file, builds the file's BDDs back in
BuDDy, and checks the guarantees of Prop. 2 that are statements about sets,
by symbolic fixpoints:

* ``ownership``: Π_r's edges leave robot vertices, Π_h's human vertices;
* ``region``: the cooperative region W is exactly the set of vertices with a
  winning play.  It is recomputed here priority by priority, not by the
  template recursion: for every even d, the Büchi set
  ``νZ. μY. S_d ∧ ((P_d ∧ EX Z) ∨ EX Y)`` inside ``S_d`` = {priority ≤ d}
  (a cycle whose largest priority is d), and then backward reachability;
* ``closure``: every edge from W to outside W is unsafe for its source's owner;
* ``robot-moves`` / ``human-moves``: (iii) and (iv) of docs/verifier.md;
* ``status``: the zero-sum region lies inside W.

The play-level guarantees (i) and (ii) (every winning play complies with
Π_h; every compliant play wins) quantify over lassos with Emerson–Lei
conditions.  For a game of at most ``max_vertices`` vertices the game is
enumerated from the file and the explicit verifier checks them
(:func:`hrli.solver.verifier.verify`, every check of docs/verifier.md).
Above that they are reported as not checked, and the report says so.
"""

from __future__ import annotations

import json
import sys
from collections import deque
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np

from hrli.errors import HrliError, TemplateFileError
from hrli.fileio import read_regular
from hrli.solver.bdd import BDD, BddManager

FORMAT = "hrli-symbolic-templates"
DEFAULT_MAX_VERTICES = 200_000


@dataclass
class SymbolicFile:
    """The file's BDDs rebuilt in a manager, plus its node table for evaluation."""

    path: str
    header: dict[str, Any]
    bdd: BddManager
    variables: list[str]
    nodes: list[BDD]  # node id -> BDD
    level: list[int]
    low: list[int]
    high: list[int]

    def root(self, node: int) -> BDD:
        """The BDD of stored node ``node``."""
        return self.nodes[node]

    def holds(self, node: int, x: tuple[bool, ...]) -> bool:
        """Whether the BDD at ``node`` is true under the valuation ``x``."""
        while node > 1:
            node = self.high[node] if x[self.level[node]] else self.low[node]
        return node == 1


def read(path: str) -> SymbolicFile:
    """Parse the file and rebuild every node bottom-up (``ite(var, high, low)``)."""
    lines = read_regular(path, what="templates file").decode("utf-8", "replace").split("\n")
    try:
        header = json.loads(lines[0])
    except json.JSONDecodeError as exc:
        raise TemplateFileError(f"{path}:1: the header is not JSON: {exc.msg}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise TemplateFileError(f"{path}:1: not a {FORMAT} file")
    variables = list(header["variables"])
    names = []
    for v in variables:
        names += [v, v + "'"]
    b = BddManager(names)
    nodes = [b.false, b.true]
    n_vars = len(variables)
    level, low, high = [n_vars, n_vars], [0, 1], [0, 1]
    for i in range(int(header["nodes"])):
        parts = lines[i + 1].split() if i + 1 < len(lines) else []
        if len(parts) != 4 or not all(p.isdigit() for p in parts):
            raise TemplateFileError(f"{path}:{i + 2}: expected 'id level low high'")
        nid, lvl, lo, hi = (int(p) for p in parts)
        if nid != i + 2 or lvl >= n_vars or max(lo, hi) >= nid or \
                min(level[lo], level[hi]) <= lvl:
            raise TemplateFileError(f"{path}:{i + 2}: malformed node {lines[i + 1]!r}")
        nodes.append(b.ite(b.var(variables[lvl]), nodes[hi], nodes[lo]))
        level.append(lvl)
        low.append(lo)
        high.append(hi)
    return SymbolicFile(path, header, b, variables, nodes, level, low, high)


@dataclass
class SymbolicCheck:
    """The outcome of one set-level check: passed, failed, or not checked (``None``), with a
    message.
    """
    name: str
    passed: bool | None  # None: not checked
    message: str = ""


@dataclass
class SymbolicReport:
    """The verdict on a symbolic templates file: the set-level checks, and the explicit verifier's
    report when the game was small enough to enumerate.
    """
    path: str
    vertices: int
    checks: list[SymbolicCheck] = field(default_factory=list)
    explicit: Any = None  # the explicit verifier's report, when the game was enumerated

    @property
    def ok(self) -> bool:
        """Whether no check failed (checks not run do not count) and the explicit report, if any, is
        ok.
        """
        return all(c.passed is not False for c in self.checks) and (
            self.explicit is None or self.explicit.ok)

    def render(self) -> str:
        """The report as ``hrli verify`` prints it."""
        lines = [f"verifying {self.path} (symbolic): {self.vertices} vertices"]
        for c in self.checks:
            mark = "ok  " if c.passed else ("FAIL" if c.passed is False else "n/a ")
            lines.append(f"{mark}  {c.name}" + (f": {c.message}" if c.message else ""))
        if self.explicit is not None:
            lines.append("the enumerated game, by the explicit verifier:")
            lines.extend("  " + ln for ln in self.explicit.render().splitlines())
        failed = sum(1 for c in self.checks if c.passed is False)
        if self.explicit is not None and not self.explicit.ok:
            failed += len(self.explicit.failures)
        lines.append("all checks passed" if failed == 0 else f"{failed} check(s) failed")
        return "\n".join(lines)


class _Game:
    """Predecessors from the file's guards and updates (own code, no solver)."""

    def __init__(self, f: SymbolicFile) -> None:
        b = self.b = f.bdd
        roots = f.header["roots"]
        self.vertices = f.root(roots["vertices"])
        self.guards = [f.root(m["guard"]) for m in roots["moves"]]
        self.moves = []
        for m in roots["moves"]:
            update = sorted(m["update"].items())
            rel = b.conj(b.iff(b.var(v + "'"), f.root(node)) for v, node in update)
            self.moves.append((rel, b.cube(v + "'" for v, _ in update),
                               [(v, v + "'") for v, _ in update]))
        turn = b.var(f.header["turn_variable"])
        robot_turn = turn if f.header["objective"] == "human" else -turn
        self.robot = self.vertices & robot_turn
        self.human = self.vertices & -robot_turn

    def pre(self, target: BDD) -> list[BDD]:
        """Per move: the vertices whose successor by that move is in ``target``."""
        b = self.b
        return [self.vertices & g & b.and_exist(rel, b.rename(target, pairs), cube)
                for g, (rel, cube, pairs) in zip(self.guards, self.moves, strict=True)]

    def ex(self, target: BDD, inside: BDD) -> BDD:
        return inside & self.b.disj(self.pre(target & inside))


def _region(g: _Game, priorities: list[tuple[int, BDD]]) -> BDD:
    b = g.b
    good = b.false
    for d, p_d in priorities:
        if d % 2:
            continue
        s = b.disj(u for e, u in priorities if e <= d)
        z = s
        while True:
            y = b.false
            base = s & p_d & g.ex(z, s)
            while True:
                grown = base | y | g.ex(y, s)
                if grown == y:
                    break
                y = grown
            if y == z:
                break
            z = y
        good = good | z
    region = good
    while True:
        grown = region | g.ex(region, g.vertices)
        if grown == region:
            return region
        region = grown


def symbolic_checks(f: SymbolicFile) -> list[SymbolicCheck]:
    """The set-level checks of Prop. 2 on a symbolic file, by symbolic fixpoints of its own (no
    solver code).
    """
    b = f.bdd
    g = _Game(f)
    roots = f.header["roots"]
    cube = b.cube(f.variables)
    w = f.root(roots["cooperative"])
    zero_sum = f.root(roots["zero_sum"])
    priorities = [(int(d), f.root(n)) for d, n in roots["priorities"]]
    tpl = {p: roots[p] for p in ("robot", "human")}
    # the objective's owner is player 0 of the game: its template is the file's "robot"
    own = {"robot": g.robot, "human": g.human}
    checks = []

    def edges(nodes: list[int]) -> list[BDD]:
        return [f.root(n) for n in nodes]

    def stray(player: str) -> int:
        t = tpl[player]
        sets = edges(t["unsafe"]) + edges(t["co_live"])
        for grp in t["live_groups"]:
            sets += edges(grp["edges"])
        return sum(b.count(e & -own[player], cube) for e in sets)

    bad = {p: stray(p) for p in ("robot", "human")}
    checks.append(SymbolicCheck("ownership", not any(bad.values()),
                                "" if not any(bad.values()) else
                                f"edges of the other player's vertices: {bad}"))
    region = _region(g, priorities)
    diff = b.count(region ^ w, cube)
    checks.append(SymbolicCheck("region", diff == 0, "" if diff == 0 else
                                f"{diff} vertices differ from the recomputed region"))
    into_w = g.pre(w)
    leaks = 0
    for k, (guard, in_w) in enumerate(zip(g.guards, into_w, strict=True)):
        leaving = w & guard & -in_w
        for player in ("robot", "human"):
            unsafe = f.root(tpl[player]["unsafe"][k])
            leaks += b.count(leaving & own[player] & -unsafe, cube)
    checks.append(SymbolicCheck("closure", leaks == 0, "" if leaks == 0 else
                                f"{leaks} edges leave the region without being unsafe"))
    for name, player, with_co_live in (("robot-moves", "robot", True),
                                       ("human-moves", "human", False)):
        t = tpl[player]
        ok_move = b.false
        for k, guard in enumerate(g.guards):
            allowed = guard & -f.root(t["unsafe"][k])
            if with_co_live:
                allowed = allowed & -f.root(t["co_live"][k])
            ok_move = ok_move | allowed
        stuck = b.count(w & own[player] & -ok_move, cube)
        checks.append(SymbolicCheck(name, stuck == 0, "" if stuck == 0 else
                                    f"{stuck} vertices of the region without such a move"))
    outside = b.count(zero_sum & -w, cube)
    checks.append(SymbolicCheck("status", outside == 0, "" if outside == 0 else
                                f"{outside} zero-sum vertices outside the region"))
    return checks


def enumerate_game(f: SymbolicFile) -> Any:
    """The file's game as the explicit verifier's input (BFS from the initial vertex)."""
    from hrli.solver.verify_load import LiveGroupSpec, TemplateSpec, VerifierInput

    h = f.header
    roots = h["roots"]
    moves = roots["moves"]
    pos = {v: i for i, v in enumerate(f.variables)}
    init = set(h["initial"])
    start = tuple(v in init for v in f.variables)
    index = {start: 0}
    order = [start]
    queue = deque([start])
    src: list[int] = []
    tgt: list[int] = []
    mv: list[int] = []
    while queue:
        x = queue.popleft()
        v = index[x]
        for k, m in enumerate(moves):
            if not f.holds(m["guard"], x):
                continue
            y = list(x)
            for var, node in m["update"].items():
                y[pos[var]] = f.holds(node, x)
            t = tuple(y)
            if t not in index:
                index[t] = len(order)
                order.append(t)
                queue.append(t)
            src.append(v)
            tgt.append(index[t])
            mv.append(k)
    turn = pos[h["turn_variable"]]
    human_moves = h["objective"] != "human"
    owner = np.array([int(x[turn] == human_moves) for x in order], dtype=np.int8)
    prio = np.full(len(order), -1, dtype=np.int64)
    for d, node in roots["priorities"]:
        for i, x in enumerate(order):
            if prio[i] < 0 and f.holds(node, x):
                prio[i] = d
    conditions: list[np.ndarray] = []

    def spec(t: dict[str, Any]) -> TemplateSpec:
        def edge_ids(nodes: list[int]) -> np.ndarray:
            return np.array(
                [e for e in range(len(src)) if f.holds(nodes[mv[e]], order[src[e]])],
                dtype=np.int64,
            )

        groups = []
        for grp in t["live_groups"]:
            conditions.append(np.array([i for i, x in enumerate(order)
                                        if f.holds(grp["condition"], x)], dtype=np.int64))
            groups.append(LiveGroupSpec(len(conditions) - 1, edge_ids(grp["edges"])))
        return TemplateSpec(edge_ids(t["unsafe"]), edge_ids(t["co_live"]), tuple(groups))

    robot, human = spec(roots["robot"]), spec(roots["human"])

    def members(node: int) -> np.ndarray:
        return np.array([i for i, x in enumerate(order) if f.holds(node, x)], dtype=np.int64)

    return VerifierInput(
        path=f.path,
        ids=np.arange(len(order), dtype=np.int64),
        owner=owner,
        priority=prio,
        source=np.array(src, dtype=np.int64),
        target=np.array(tgt, dtype=np.int64),
        initial=0,
        cooperative=members(roots["cooperative"]),
        robot=robot,
        human=human,
        conditions=tuple(conditions),
        zero_sum=members(roots["zero_sum"]),
        objective=h["objective"],
        action=tuple(h["actions"][k] for k in mv),
    )


def verify_symbolic(path: str, max_vertices: int = DEFAULT_MAX_VERTICES) -> SymbolicReport:
    """Verify the symbolic file at ``path``: set-level checks, and the explicit verifier on the
    enumerated game when it has at most ``max_vertices`` vertices.
    """
    f = read(path)
    n = f.bdd.count(f.root(f.header["roots"]["vertices"]), f.bdd.cube(f.variables))
    report = SymbolicReport(path, n, symbolic_checks(f))
    if n <= max_vertices:
        from hrli.solver.verifier import verify

        report.explicit = verify(enumerate_game(f))
    else:
        for name in ("winning-complies", "compliant-wins"):
            report.checks.append(SymbolicCheck(
                name, None, f"not checked: {n} vertices is above the enumeration limit "
                f"{max_vertices} for the play-level checks"))
    return report


def main_verify_symbolic(path: str, out: TextIO | None = None,
                         err: TextIO | None = None) -> int:
    """``hrli verify`` on a symbolic file: print the report; exit 0 if it is ok, 1 if a check fails,
    2 on a bad file.
    """
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    try:
        report = verify_symbolic(path)
    except HrliError as exc:
        print(str(exc), file=err)
        return 2
    print(report.render(), file=out)
    return 0 if report.ok else 1
