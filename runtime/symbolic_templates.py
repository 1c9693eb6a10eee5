"""Symbolic templates files: read, validate, and query by BDD evaluation.

The file (``hrli-symbolic-templates``, docs/symbolic.md, "The file") is a
JSON header line and a BDD node table.  Nothing here needs a BDD package:
a BDD is evaluated at the current vertex by walking its nodes, following
``high`` where the node's variable is true.  One walk is at most one step
per variable, so a query at a vertex costs microseconds, whatever the size
of the game.  Guards stored as conjunctions of parts (the exporter's
factoring) are evaluated part by part, each shared part once per vertex.
The node table is held in three int64 arrays: memory is proportional to
the file, with nothing per state of the game.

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

import numpy as np

from hrli.errors import TemplateFileError
from hrli.fileio import parse_node_table, read_regular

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
    # the vertices with an unsafe / a co-live edge / an edge of each group; node 1 (true)
    # where the file does not say: a filter, so "true" only means "look at the edges"
    unsafe_sources: int = 1
    co_live_sources: int = 1
    group_sources: tuple[int, ...] = ()


class SymbolicTemplates:
    """A loaded symbolic templates file (build it with :func:`load_symbolic_templates`)."""

    def __init__(self, header: Mapping[str, Any], level: Any, low: Any, high: Any,
                 path: str | None) -> None:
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
        # The node table as int64 arrays, read through memoryviews: indexing one gives a Python
        # int as fast as a list does, at 8 bytes an entry (a list of ints costs about 40).
        self._level_array = np.asarray(level, dtype=np.int64)
        # node r's low child at 2r, its high child at 2r + 1
        self._child_array = np.stack([np.asarray(low, dtype=np.int64),
                                      np.asarray(high, dtype=np.int64)], axis=1).ravel()
        self._lv = memoryview(self._level_array)  # type: ignore[arg-type]  # numpy is a buffer
        self._ch = memoryview(self._child_array)  # type: ignore[arg-type]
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
        # A guard given as a conjunction of parts (docs/symbolic.md, "The file"): the first part
        # of a move is its own small cube of literals, the others are shared by many moves and
        # evaluated once per vertex.  Without parts, the guard is its one part.
        self._guard_parts: tuple[tuple[int, ...], ...] = tuple(
            tuple(m.get("guard_parts", (m["guard"],))) for m in roots["moves"])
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
            int(doc.get("unsafe_sources", 1)),
            int(doc.get("co_live_sources", 1)),
            tuple(int(g.get("sources", 1)) for g in doc["live_groups"]),
        )

    # ------------------------------------------------------------ evaluation
    def holds(self, node: int, vertex: Vertex) -> bool:
        """The value of the BDD ``node`` at ``vertex``: one step per node on the path.

        No memo: a walk is at most one step per variable, and a step (two list
        reads) is cheaper than a dictionary look-up, so sharing walks between
        BDDs saves less than it costs (measured on the 6×6 gridworld's file).
        """
        lv, ch = self._lv, self._ch
        r = node
        while r > 1:
            r = ch[r + r + vertex[lv[r]]]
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
        for d, node in self._priorities:
            if self.holds(node, vertex):
                return d
        return -1

    def automaton_state(self, vertex: Vertex) -> int:
        """The automaton state encoded in ``vertex``'s automaton bits."""
        return sum(1 << j for j, p in enumerate(self.automaton_bits) if vertex[p])

    def enabled(self, vertex: Vertex) -> list[int]:
        """The moves (indices into ``actions``) enabled at ``vertex``."""
        lv, ch = self._lv, self._ch
        shared: dict[int, bool] = {}
        out = []
        for k, parts in enumerate(self._guard_parts):
            for i, node in enumerate(parts):
                if i:  # a shared part: once per vertex
                    value = shared.get(node)
                    if value is None:
                        value = shared[node] = self.holds(node, vertex)
                    if not value:
                        break
                    continue
                r = node
                while r > 1:
                    r = ch[r + r + vertex[lv[r]]]
                if r == 0:
                    break
            else:
                out.append(k)
        return out

    def successor(self, vertex: Vertex, move: int) -> Vertex:
        """The vertex that ``move`` leads to from ``vertex``."""
        out = list(vertex)
        for pos, node in self._updates[move]:
            out[pos] = self.holds(node, vertex)
        return tuple(out)

    def status(self, player: str, vertex: Vertex, moves: Sequence[int]) -> dict[int, str]:
        """For each of ``moves`` at ``vertex``: ``"unsafe"``, ``"co-live"`` or ``"allowed"``."""
        t = self.template(player)
        out = {}
        for k in moves:
            if self.holds(t.unsafe[k], vertex):
                out[k] = "unsafe"
            elif self.holds(t.co_live[k], vertex):
                out[k] = "co-live"
            else:
                out[k] = "allowed"
        return out

    def live_groups_at(self, player: str, vertex: Vertex,
                       moves: Sequence[int]) -> list[tuple[int, list[int]]]:
        """The live groups with an edge from ``vertex``: (group index, its moves here)."""
        t = self.template(player)
        out = []
        for i, (_, edges) in enumerate(t.live_groups):
            here = [k for k in moves if self.holds(edges[k], vertex)]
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
        return tuple(p for p, node in zip(self.propositions, self._labels, strict=True)
                     if self.holds(node, vertex))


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
    newline = data.find(b"\n")
    first = data if newline < 0 else data[:newline]
    try:
        header = json.loads(first.decode("utf-8", errors="replace"))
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
    if not isinstance(n, int) or n < 0:
        raise TemplateFileError(f"{name}:1: 'nodes' must be a count, not {n!r}")
    variables = header["variables"]
    if not isinstance(variables, list):
        raise TemplateFileError(f"{name}:1: 'variables' must be a list")
    level, low, high = parse_node_table(name, data[len(first) + 1:] if newline >= 0 else b"", n,
                                   len(variables))
    try:
        for where, node in _root_ids(header["roots"]):
            if not isinstance(node, int) or isinstance(node, bool) or not 0 <= node < n + 2:
                raise TemplateFileError(f"{name}:1: roots.{where}: {node!r} is no node id "
                                        f"(the file has nodes 0 to {n + 1})")
        return SymbolicTemplates(header, level, low, high, name)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise TemplateFileError(f"{name}:1: malformed header ({exc})") from None


def _root_ids(roots: Any, where: str = "") -> list[tuple[str, Any]]:
    """Every node id named in the header's ``roots``, with its key path."""
    out: list[tuple[str, Any]] = []
    if isinstance(roots, dict):
        for key, value in roots.items():
            if key == "condition_priority":
                continue  # a priority, not a node
            if key == "priorities":
                out += [(f"priorities[{i}]", pair[1]) for i, pair in enumerate(value)]
                continue
            out += _root_ids(value, f"{where}.{key}" if where else key)
    elif isinstance(roots, list):
        for i, value in enumerate(roots):
            out += _root_ids(value, f"{where}[{i}]")
    else:
        out.append((where, roots))
    return out
