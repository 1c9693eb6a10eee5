"""Symbolic templates files: read, validate, and query by BDD evaluation.

The file (``hrli-symbolic-templates``, docs/symbolic.md, "The file") is a
JSON header line and a BDD node table.  Nothing here needs a BDD package:
a BDD is evaluated at the current vertex by walking its nodes, following
``high`` where the node's variable is true.  One walk is at most one step
per variable; the walks of one query share a memo (the guards of all moves
share most of their nodes), so a query at a vertex costs microseconds to a
fraction of a millisecond, whatever the size of the game.

A vertex is a tuple of booleans, one per variable of the header's
``variables`` (the turn bit, the fluents, the automaton bits).  Like
:mod:`hrli.runtime.templates`, this module reads the file and nothing else
of the compiler or the solver.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hrli.errors import TemplateFileError
from hrli.fileio import read_regular

FORMAT = "hrli-symbolic-templates"
SUPPORTED_VERSIONS = (1,)
Vertex = tuple[bool, ...]


@dataclass(frozen=True)
class SymbolicPlayerTemplate:
    """One player's template as node ids: per move, the BDD of the vertices
    where that move's edge is unsafe / co-live; live groups as (condition,
    per-move edge BDDs)."""

    unsafe: tuple[int, ...]
    co_live: tuple[int, ...]
    live_groups: tuple[tuple[int, tuple[int, ...]], ...]
    condition_priority: tuple[int, ...] = ()


class SymbolicTemplates:
    """A loaded symbolic templates file (build it with :func:`load_symbolic_templates`)."""

    def __init__(self, header: Mapping[str, Any], level: list[int], low: list[int],
                 high: list[int], path: str | None) -> None:
        self.path = path
        self.header = header
        self.objective: str = header["objective"]
        self.propositions: tuple[str, ...] = tuple(header["propositions"])
        self.actions: tuple[str, ...] = tuple(header["actions"])
        self.variables: tuple[str, ...] = tuple(header["variables"])
        self.fluents: tuple[str, ...] = tuple(header["fluents"])
        self._position = {v: i for i, v in enumerate(self.variables)}
        self._turn = self._position[header["turn_variable"]]
        self._fluent_pos = [self._position[f] for f in self.fluents]
        self._level, self._low, self._high = level, low, high
        roots = header["roots"]
        self._vertices: int = roots["vertices"]
        self._cooperative: int = roots["cooperative"]
        self._zero_sum: int = roots["zero_sum"]
        self._labels: tuple[int, ...] = tuple(roots["labels"])
        self._priorities: tuple[tuple[int, int], ...] = tuple(
            (int(d), int(node)) for d, node in roots["priorities"]
        )
        aut = header["automaton"]
        self.automaton_propositions: tuple[str, ...] = tuple(aut["propositions"])
        self.automaton_initial = int(aut["initial"])
        self.automaton_states = int(aut["states"])
        self.transitions: dict[tuple[int, int], tuple[int, int]] = {
            (int(q), int(v)): (int(q2), int(p)) for q, v, q2, p in aut["transitions"]
        }
        self.automaton_bits = tuple(self._position[b] for b in header["automaton_bits"])
        index = {p: i for i, p in enumerate(self.propositions)}
        self.label_bits = tuple(index[p] for p in self.automaton_propositions)
        self._guards: tuple[int, ...] = tuple(m["guard"] for m in roots["moves"])
        self._updates: tuple[tuple[tuple[int, int], ...], ...] = tuple(
            tuple((self._position[v], node) for v, node in sorted(m["update"].items()))
            for m in roots["moves"]
        )
        self.robot = self._template(roots["robot"])
        self.human = self._template(roots["human"])
        init = set(header["initial"])
        self.initial: Vertex = tuple(v in init for v in self.variables)

    @staticmethod
    def _template(doc: Mapping[str, Any]) -> SymbolicPlayerTemplate:
        return SymbolicPlayerTemplate(
            tuple(doc["unsafe"]),
            tuple(doc["co_live"]),
            tuple((g["condition"], tuple(g["edges"])) for g in doc["live_groups"]),
            tuple(int(g["condition_priority"]) for g in doc["live_groups"]),
        )

    # ------------------------------------------------------------ evaluation
    def holds(self, node: int, vertex: Vertex, memo: dict[int, int] | None = None) -> bool:
        """The value of the BDD ``node`` at ``vertex``."""
        level, low, high = self._level, self._low, self._high
        memo = {} if memo is None else memo
        path = []
        r = node
        while r > 1:
            known = memo.get(r)
            if known is not None:
                r = known
                break
            path.append(r)
            r = high[r] if vertex[level[r]] else low[r]
        for n in path:
            memo[n] = r
        return r == 1

    # ------------------------------------------------------------ queries
    def template(self, player: str) -> SymbolicPlayerTemplate:
        """The template of ``player`` (``"robot"`` or ``"human"``)."""
        if player == "robot":
            return self.robot
        if player == "human":
            return self.human
        raise ValueError(f"player must be 'robot' or 'human', not {player!r}")

    def turn(self, vertex: Vertex) -> str:
        """Who moves at ``vertex`` in the domain (the turn bit: set = the human)."""
        return "human" if vertex[self._turn] else "robot"

    def is_vertex(self, vertex: Vertex) -> bool:
        """Whether the valuation ``vertex`` is a vertex of the game."""
        return self.holds(self._vertices, vertex)

    def cooperative(self, vertex: Vertex) -> bool:
        """Whether ``vertex`` is in the cooperative winning region."""
        return self.holds(self._cooperative, vertex)

    def zero_sum(self, vertex: Vertex) -> bool:
        """Whether the robot wins alone (zero-sum) from ``vertex``."""
        return self.holds(self._zero_sum, vertex)

    def priority(self, vertex: Vertex) -> int:
        """The vertex's priority (-1 for an assignment that is no vertex)."""
        memo: dict[int, int] = {}
        for d, node in self._priorities:
            if self.holds(node, vertex, memo):
                return d
        return -1

    def automaton_state(self, vertex: Vertex) -> int:
        """The automaton state encoded in ``vertex``'s automaton bits."""
        return sum(1 << j for j, p in enumerate(self.automaton_bits) if vertex[p])

    def enabled(self, vertex: Vertex, memo: dict[int, int] | None = None) -> list[int]:
        """The moves (indices into ``actions``) enabled at ``vertex``."""
        memo = {} if memo is None else memo
        return [k for k, g in enumerate(self._guards) if self.holds(g, vertex, memo)]

    def successor(self, vertex: Vertex, move: int) -> Vertex:
        """The vertex that ``move`` leads to from ``vertex``."""
        memo: dict[int, int] = {}
        out = list(vertex)
        for pos, node in self._updates[move]:
            out[pos] = self.holds(node, vertex, memo)
        return tuple(out)

    def status(self, player: str, vertex: Vertex, moves: Sequence[int],
               memo: dict[int, int] | None = None) -> dict[int, str]:
        """For each of ``moves`` at ``vertex``: ``"unsafe"``, ``"co-live"`` or ``"allowed"``."""
        t = self.template(player)
        memo = {} if memo is None else memo
        out = {}
        for k in moves:
            if self.holds(t.unsafe[k], vertex, memo):
                out[k] = "unsafe"
            elif self.holds(t.co_live[k], vertex, memo):
                out[k] = "co-live"
            else:
                out[k] = "allowed"
        return out

    def live_groups_at(self, player: str, vertex: Vertex, moves: Sequence[int],
                       memo: dict[int, int] | None = None) -> list[tuple[int, list[int]]]:
        """The live groups with an edge from ``vertex``: (group index, its moves here)."""
        t = self.template(player)
        memo = {} if memo is None else memo
        out = []
        for i, (_, edges) in enumerate(t.live_groups):
            here = [k for k in moves if self.holds(edges[k], vertex, memo)]
            if here:
                out.append((i, here))
        return out

    def in_condition(self, player: str, group: int, vertex: Vertex) -> bool:
        """Whether ``vertex`` is in the condition set of live group ``group`` of ``player``'s
        template.
        """
        return self.holds(self.template(player).live_groups[group][0], vertex)

    def atoms(self, vertex: Vertex) -> tuple[str, ...]:
        """The true fluents of the vertex's domain state, sorted."""
        return tuple(sorted(f for f, p in zip(self.fluents, self._fluent_pos, strict=True)
                            if vertex[p]))

    def label_names(self, vertex: Vertex) -> tuple[str, ...]:
        """The propositions true at ``vertex``, in ``propositions`` order."""
        memo: dict[int, int] = {}
        return tuple(p for p, node in zip(self.propositions, self._labels, strict=True)
                     if self.holds(node, vertex, memo))


def is_symbolic_file(head: bytes) -> bool:
    """Whether a file starting with ``head`` is a symbolic templates file."""
    return head.startswith(b'{"format":"' + FORMAT.encode() + b'"')


def is_symbolic_path(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a symbolic templates file (by its first bytes)."""
    # isfile first: opening a FIFO to look at its first bytes would block.
    if not os.path.isfile(path):
        return False  # the ordinary loader reports what it is
    try:
        with open(path, "rb") as f:
            return is_symbolic_file(f.read(4096))
    except OSError:
        return False  # the ordinary loader reports the error


def load_symbolic_templates(path: str | os.PathLike[str]) -> SymbolicTemplates:
    """Read and validate a symbolic templates file; errors name the line or key."""
    name = os.fspath(path)
    data = read_regular(name, what="templates file")
    text = data.decode("utf-8", errors="replace")
    lines = text.split("\n")
    try:
        header = json.loads(lines[0])
    except json.JSONDecodeError as exc:
        raise TemplateFileError(f"{name}:1:{exc.colno}: the header is not JSON: {exc.msg}") \
            from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise TemplateFileError(f"{name}:1: not a {FORMAT} file")
    if header.get("version") not in SUPPORTED_VERSIONS:
        raise TemplateFileError(f"{name}:1: unsupported version {header.get('version')!r}")
    for key in ("objective", "propositions", "actions", "variables", "turn_variable",
                "fluents", "initial", "roots", "nodes"):
        if key not in header:
            raise TemplateFileError(f"{name}:1: the header has no {key!r}")
    n = header["nodes"]
    if not isinstance(n, int) or n < 0 or len(lines) < n + 1:
        raise TemplateFileError(f"{name}:1: 'nodes' says {n!r}, the file has "
                                f"{max(len(lines) - 1, 0)} lines after the header")
    n_vars = len(header["variables"])
    level = [n_vars, n_vars]
    low = [0, 1]
    high = [0, 1]
    for i in range(n):
        parts = lines[i + 1].split()
        where = f"{name}:{i + 2}"
        if len(parts) != 4 or not all(p.isdigit() for p in parts):
            raise TemplateFileError(f"{where}: expected 'id level low high'")
        nid, lvl, lo, hi = (int(p) for p in parts)
        if nid != i + 2:
            raise TemplateFileError(f"{where}: node id {nid}, expected {i + 2}")
        if lvl >= n_vars:
            raise TemplateFileError(f"{where}: level {lvl} beyond the {n_vars} variables")
        for child in (lo, hi):
            if child >= nid or level[child] <= lvl:
                raise TemplateFileError(
                    f"{where}: child {child} must be an earlier node of a deeper level")
        level.append(lvl)
        low.append(lo)
        high.append(hi)
    try:
        return SymbolicTemplates(header, level, low, high, name)
    except (KeyError, TypeError, ValueError) as exc:
        raise TemplateFileError(f"{name}:1: malformed header ({exc})") from None
