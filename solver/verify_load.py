"""The verifier's own reader of templates files (``docs/format.md``).

The verifier must not trust the code that wrote the file, so it does not use
the exporter's reader either: this module reads only the keys the checks
need, validates every reference (vertex ids, edge ids, condition indices) and
turns vertex ids into positions.  A malformed file raises
:class:`hrli.errors.TemplateFileError` naming the offending key, e.g.
``templates.human.live_groups[2].edges[0]: edge id 57 out of range``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from hrli.errors import HrliError, TemplateFileError, byte_position, parse_json
from hrli.fileio import is_array_file, read_array_file, read_regular
from hrli.solver.verify_graph import distinct

__all__ = ["LiveGroupSpec", "TemplateSpec", "VerifierInput", "load_templates", "parse_templates"]

IntArray = npt.NDArray[np.signedinteger[Any]]

FORMAT = "hrli-templates"
VERSIONS = (1,)


def edge_array(edges: Any) -> IntArray:
    """Edge ids as a flat int64 array (no copy when they already are one)."""
    return np.asarray(edges, dtype=np.int64).reshape(-1)


@dataclass(frozen=True, eq=False)
class LiveGroupSpec:
    """A conditional live group: ``condition`` indexes ``VerifierInput.conditions``;
    ``edges`` are sorted, distinct edge ids (any sequence is turned into an array)."""

    condition: int
    edges: IntArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "edges", edge_array(self.edges))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, LiveGroupSpec)
            and self.condition == other.condition
            and np.array_equal(self.edges, other.edges)
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class TemplateSpec:
    """One template as stored in the file: edge ids (sorted, distinct arrays) and live groups."""

    unsafe: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    co_live: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    live_groups: tuple[LiveGroupSpec, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "unsafe", edge_array(self.unsafe))
        object.__setattr__(self, "co_live", edge_array(self.co_live))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, TemplateSpec)
            and np.array_equal(self.unsafe, other.unsafe)
            and np.array_equal(self.co_live, other.co_live)
            and self.live_groups == other.live_groups
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class VerifierInput:
    """A game with its template pair, vertex references turned into positions.

    ``ids[v]`` is the file's id of the vertex at position ``v``; ``source`` and
    ``target`` are positions; edge ids are positions in the edge columns, as
    in the file.  ``cooperative`` (and ``zero_sum`` when present) are sorted
    position arrays; ``conditions`` are sorted position arrays.  ``objective``
    is the player whose task the priorities encode (``"robot"`` unless the
    file says otherwise): the owner of the objective is the one whose
    template is the strategy template, the other one's is the assumption.
    """

    path: str
    ids: IntArray
    owner: npt.NDArray[np.int8]
    priority: IntArray
    source: IntArray
    target: IntArray
    initial: int
    cooperative: IntArray
    robot: TemplateSpec
    human: TemplateSpec
    conditions: tuple[IntArray, ...] = ()
    zero_sum: IntArray | None = None
    objective: str = "robot"
    action: tuple[str | None, ...] | None = None
    names: tuple[str | None, ...] | None = None
    state: tuple[int | None, ...] | None = None
    automaton_state: tuple[int | None, ...] | None = None
    state_atoms: tuple[tuple[str, ...], ...] | None = None
    status: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of vertices."""
        return len(self.ids)

    @property
    def m(self) -> int:
        """Number of edges."""
        return len(self.source)


def load_templates(path: str) -> VerifierInput:
    """Read and validate a templates file (JSON or binary); see :func:`parse_templates`."""
    # isfile first: opening a FIFO to look at its first bytes would block.
    if os.path.isfile(path) and is_array_file(path):
        try:
            header, arrays = read_array_file(path)
        except HrliError as exc:
            raise TemplateFileError(str(exc)) from None
        return parse_binary(header, arrays, path)
    try:
        data = read_regular(path, what="templates file")  # not /dev/zero, not a FIFO
    except HrliError as exc:
        raise TemplateFileError(str(exc)) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        pos, _ = byte_position(str(path), data, exc.start)
        raise TemplateFileError(f"{pos}: not UTF-8 text: {exc.reason}") from None
    doc = parse_json(text, str(path), TemplateFileError)
    return parse_templates(doc, path)


class _Reader:
    """Validation helpers that prefix every message with the file and key."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, where: str, message: str) -> TemplateFileError:
        return TemplateFileError(f"{self.path}: {where}: {message}")

    def obj(self, parent: Any, key: str, where: str) -> dict[str, Any]:
        value = self.get(parent, key, where)
        if not isinstance(value, dict):
            raise self.fail(_join(where, key), f"expected an object, found {_kind(value)}")
        return value

    def get(self, parent: dict[str, Any], key: str, where: str) -> Any:
        if key not in parent:
            raise self.fail(where or "top level", f"missing key {key!r}")
        return parent[key]

    def int_value(self, value: Any, where: str) -> int:
        if type(value) is not int:
            raise self.fail(where, f"expected an integer, found {_kind(value)}")
        return value

    def int_list(self, value: Any, where: str) -> IntArray:
        if not isinstance(value, list):
            raise self.fail(where, f"expected a list of integers, found {_kind(value)}")
        for i, x in enumerate(value):
            if type(x) is not int:
                raise self.fail(f"{where}[{i}]", f"expected an integer, found {_kind(x)}")
            if not -(1 << 63) <= x < 1 << 63:
                raise self.fail(
                    f"{where}[{i}]", f"an integer of {len(str(x)):,} digits, beyond 64 bits"
                )
        return np.asarray(value, dtype=np.int64).reshape(-1)

    def column(self, table: dict[str, Any], key: str, where: str, length: int | None) -> list[Any]:
        value = self.get(table, key, where)
        if not isinstance(value, list):
            raise self.fail(_join(where, key), f"expected a list, found {_kind(value)}")
        if length is not None and len(value) != length:
            raise self.fail(
                _join(where, key), f"has {len(value)} entries but the table has {length} rows"
            )
        return value

    def edge_ids(self, value: Any, where: str, m: int) -> IntArray:
        arr = self.int_list(value, where)
        bad = np.flatnonzero((arr < 0) | (arr >= m))
        if len(bad):
            i = int(bad[0])
            raise self.fail(
                f"{where}[{i}]", f"edge id {int(arr[i])} out of range (the file has {m} edges)"
            )
        return distinct(arr)


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    return {
        dict: "an object",
        list: "a list",
        str: "a string",
        int: "an integer",
        float: "a number",
    }.get(type(value), type(value).__name__)


def parse_templates(doc: Any, path: str = "<templates>") -> VerifierInput:
    """Validate a decoded templates document and convert it to positions.

    Checks, with a message naming the key: the ``format``/``version`` header,
    the column tables (equal lengths, integers, owners 0/1, priorities ≥ 0,
    unique vertex ids), every vertex reference (edge ends, initial vertex,
    regions, condition sets) and every edge reference and condition index of
    both templates.  Duplicate edge ids inside one template list are merged
    (they do not change the meaning).
    """
    r = _Reader(path)
    if not isinstance(doc, dict):
        raise r.fail("top level", f"expected an object, found {_kind(doc)}")
    fmt = r.get(doc, "format", "")
    if fmt != FORMAT:
        raise r.fail("format", f"expected {FORMAT!r}, found {fmt!r}")
    version = r.get(doc, "version", "")
    if version not in VERSIONS or isinstance(version, bool):
        raise r.fail(
            "version", f"unsupported version {version!r} (this verifier reads {list(VERSIONS)})"
        )

    vertices = r.obj(doc, "vertices", "")
    ids = r.int_list(r.column(vertices, "id", "vertices", None), "vertices.id")
    n = len(ids)
    owner = r.int_list(r.column(vertices, "owner", "vertices", n), "vertices.owner")
    bad = np.flatnonzero((owner != 0) & (owner != 1))
    if len(bad):
        i = int(bad[0])
        raise r.fail(
            f"vertices.owner[{i}]", f"owner must be 0 (robot) or 1 (human), found {owner[i]}"
        )
    priority = r.int_list(r.column(vertices, "priority", "vertices", n), "vertices.priority")
    bad = np.flatnonzero(priority < 0)
    if len(bad):
        i = int(bad[0])
        raise r.fail(
            f"vertices.priority[{i}]", f"priority must be non-negative, found {priority[i]}"
        )
    position: dict[int, int] = {}
    for v, vid in enumerate(ids.tolist()):
        if vid in position:
            raise r.fail(
                f"vertices.id[{v}]", f"duplicate vertex id {vid} (also at row {position[vid]})"
            )
        position[vid] = v

    # Vertex id -> position, vectorised: binary search in the sorted ids.
    id_order = np.argsort(ids, kind="stable")
    sorted_ids = ids[id_order]

    def positions(arr: IntArray, where: str) -> IntArray:
        if n == 0:
            if len(arr):
                raise r.fail(f"{where}[0]", f"unknown vertex id {int(arr[0])}")
            return arr.copy()
        at = np.minimum(np.searchsorted(sorted_ids, arr), n - 1)
        unknown = np.flatnonzero(sorted_ids[at] != arr)
        if len(unknown):
            i = int(unknown[0])
            raise r.fail(f"{where}[{i}]", f"unknown vertex id {int(arr[i])}")
        return id_order[at].astype(np.int64)

    names = _optional_column(r, vertices, "name", "vertices", n, (str,))
    state = _optional_column(r, vertices, "state", "vertices", n, (int,))
    automaton_state = _optional_column(r, vertices, "automaton_state", "vertices", n, (int,))

    edges = r.obj(doc, "edges", "")
    source = positions(
        r.int_list(r.column(edges, "source", "edges", None), "edges.source"), "edges.source"
    )
    m = len(source)
    target = positions(
        r.int_list(r.column(edges, "target", "edges", m), "edges.target"), "edges.target"
    )
    action = _optional_column(r, edges, "action", "edges", m, (str,))

    initial_id = r.int_value(r.get(doc, "initial_vertex", ""), "initial_vertex")
    if initial_id not in position:
        raise r.fail("initial_vertex", f"unknown vertex id {initial_id}")
    initial = position[initial_id]

    regions = r.obj(doc, "winning_regions", "")
    coop = positions(
        r.int_list(r.get(regions, "cooperative", "winning_regions"), "winning_regions.cooperative"),
        "winning_regions.cooperative",
    )
    zero_sum = None
    # "zero_sum" is the current name; "robot" the name of early drafts of the format.
    for key in ("zero_sum", "robot"):
        if regions.get(key) is not None:
            where = f"winning_regions.{key}"
            zero_sum = distinct(positions(r.int_list(regions[key], where), where))
            break
    objective = doc.get("objective", "robot")
    if objective not in ("robot", "human"):
        raise r.fail("objective", f"expected 'robot' or 'human', found {objective!r}")

    raw_conditions = r.get(doc, "condition_sets", "")
    if not isinstance(raw_conditions, list):
        raise r.fail("condition_sets", f"expected a list of lists, found {_kind(raw_conditions)}")
    conditions = tuple(
        distinct(positions(r.int_list(c, f"condition_sets[{k}]"), f"condition_sets[{k}]"))
        for k, c in enumerate(raw_conditions)
    )

    templates = r.obj(doc, "templates", "")
    pair = {}
    for who in ("robot", "human"):
        t = r.obj(templates, who, "templates")
        where = f"templates.{who}"
        unsafe = r.edge_ids(r.get(t, "unsafe", where), f"{where}.unsafe", m)
        co_live = r.edge_ids(r.get(t, "co_live", where), f"{where}.co_live", m)
        raw_groups = r.get(t, "live_groups", where)
        if not isinstance(raw_groups, list):
            raise r.fail(f"{where}.live_groups", f"expected a list, found {_kind(raw_groups)}")
        groups = []
        for i, g in enumerate(raw_groups):
            gw = f"{where}.live_groups[{i}]"
            if not isinstance(g, dict):
                raise r.fail(gw, f"expected an object, found {_kind(g)}")
            cond = r.int_value(r.get(g, "condition", gw), f"{gw}.condition")
            if not 0 <= cond < len(conditions):
                raise r.fail(
                    f"{gw}.condition",
                    f"condition index {cond} out of range "
                    f"(the file has {len(conditions)} condition sets)",
                )
            groups.append(LiveGroupSpec(cond, r.edge_ids(r.get(g, "edges", gw), f"{gw}.edges", m)))
        pair[who] = TemplateSpec(unsafe, co_live, tuple(groups))

    state_atoms = None
    states = doc.get("states")
    if isinstance(states, dict) and isinstance(states.get("atoms"), list):
        atoms = states["atoms"]
        if all(isinstance(a, list) and all(isinstance(x, str) for x in a) for a in atoms):
            state_atoms = tuple(tuple(a) for a in atoms)
    if state is not None and state_atoms is not None:
        for v, s in enumerate(state):
            if s is not None and not 0 <= s < len(state_atoms):
                raise r.fail(f"vertices.state[{v}]", f"state index {s} out of range")
    status = doc.get("status")

    return VerifierInput(
        path=path,
        ids=ids,
        owner=owner.astype(np.int8),
        priority=priority,
        source=source,
        target=target,
        initial=initial,
        cooperative=distinct(coop),
        robot=pair["robot"],
        human=pair["human"],
        conditions=conditions,
        zero_sum=zero_sum,
        objective=objective,
        action=action,
        names=names,
        state=state,
        automaton_state=automaton_state,
        state_atoms=state_atoms,
        status=status if isinstance(status, dict) else {},
    )


def _optional_column(
    r: _Reader, table: dict[str, Any], key: str, where: str, length: int, types: tuple[type, ...]
) -> tuple[Any, ...] | None:
    """A nullable column (``name``, ``state``, ``action``…): None if absent or all null."""
    if table.get(key) is None:
        return None
    values = r.column(table, key, where, length)
    for i, x in enumerate(values):
        if x is not None and (type(x) not in types):
            raise r.fail(
                f"{where}.{key}[{i}]", f"expected {types[0].__name__} or null, found {_kind(x)}"
            )
    if all(x is None for x in values):
        return None
    return tuple(values)


class _Decoded(Sequence[Any]):
    """Entry ``i`` decoded on demand (``decode(i)``): counterexamples name a few states only."""

    def __init__(self, length: int, decode: Callable[[int], Any]) -> None:
        self.length = length
        self.decode = decode

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self.decode(j) for j in range(*i.indices(self.length))]
        if not 0 <= i < self.length:
            raise IndexError(i)
        return self.decode(int(i))


def parse_binary(header: Any, arrays: dict[str, Any], path: str) -> VerifierInput:
    """The binary encoding (docs/format.md, "Binary encoding") as a :class:`VerifierInput`.

    Every reference is checked against the sizes it indexes; vertex
    references are positions already.
    """
    r = _Reader(path)
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise r.fail("format", f"expected {FORMAT!r}")
    if header.get("version") not in VERSIONS or header.get("encoding") != "arrays-1":
        raise r.fail("version", "unsupported version or binary encoding")

    def column(name: str, length: int | None = None, narrow: bool = False) -> IntArray:
        a = arrays.get(name)
        if a is None:
            raise r.fail(name, "missing array")
        if a.dtype.kind not in "ui" or (length is not None and len(a) != length):
            raise r.fail(name, f"expected {length} integers, found {len(a)} of {a.dtype}")
        # Per-edge columns stay 4 bytes wide when their values allow it (27 M
        # edges: 109 MB instead of 218 MB); range checks follow.
        if narrow and a.dtype.itemsize <= 4 and (a.dtype.kind == "i" or a.dtype.itemsize < 4):
            return np.asarray(a).astype(np.int32)
        if narrow and a.dtype == np.uint32 and (len(a) == 0 or int(a.max()) < 2**31):
            return np.asarray(a).astype(np.int32)
        return np.asarray(a).astype(np.int64)

    def in_range(name: str, a: IntArray, limit: int) -> IntArray:
        bad = np.flatnonzero((a < 0) | (a >= limit))
        if len(bad):
            i = int(bad[0])
            raise r.fail(f"{name}[{i}]", f"{int(a[i])} out of range (0 … {limit - 1})")
        return a

    def mask(name: str, count: int) -> IntArray:
        bits = column(name, (count + 7) // 8).astype(np.uint8)
        return np.flatnonzero(np.unpackbits(bits, count=count, bitorder="little"))

    owner = column("vertices.owner")
    n = len(owner)
    # Absent ids are the positions themselves (a compiled game).
    ids = column("vertices.id", n) if "vertices.id" in arrays else np.arange(n, dtype=np.int64)
    if len(owner) and int(owner.max()) > 1:
        raise r.fail("vertices.owner", "owner must be 0 (robot) or 1 (human)")
    priority = column("vertices.priority", n)
    offsets = column("edges.offsets", n + 1)
    degree = np.diff(offsets)
    target = column("edges.target", narrow=True)
    m = len(target)
    if int(offsets[0]) != 0 or int(offsets[-1]) != m or bool(np.any(degree < 0)):
        raise r.fail("edges.offsets", "must rise from 0 to the number of edges")
    in_range("edges.target", target, n)
    source = np.repeat(np.arange(n, dtype=target.dtype), degree)
    if len(distinct(ids)) != n:
        raise r.fail("vertices.id", "duplicate vertex ids")
    initial_id = header.get("initial_vertex")
    hits: Any = np.flatnonzero(ids == initial_id) if type(initial_id) is int else []
    if len(hits) != 1:
        raise r.fail("initial_vertex", f"unknown vertex id {initial_id!r}")
    c_off = column("condition_sets.offsets")
    c_vert = in_range("condition_sets.vertices", column("condition_sets.vertices"), n)
    if int(c_off[0]) != 0 or int(c_off[-1]) != len(c_vert) or bool(np.any(np.diff(c_off) < 0)):
        raise r.fail("condition_sets.offsets", "must rise from 0 to the number of members")
    conditions = tuple(distinct(c_vert[c_off[k] : c_off[k + 1]]) for k in range(len(c_off) - 1))
    pair = {}
    for who in ("robot", "human"):
        key = f"templates.{who}"
        cond = in_range(f"{key}.live_groups.condition",
                        column(f"{key}.live_groups.condition"), len(conditions))
        g_off = column(f"{key}.live_groups.offsets", len(cond) + 1)
        g_edges = in_range(f"{key}.live_groups.edges", column(f"{key}.live_groups.edges"), m)
        if int(g_off[0]) != 0 or int(g_off[-1]) != len(g_edges) or bool(np.any(np.diff(g_off) < 0)):
            raise r.fail(f"{key}.live_groups.offsets", "must rise from 0 to the number of edges")
        groups = tuple(
            LiveGroupSpec(int(cond[i]), distinct(g_edges[g_off[i] : g_off[i + 1]]))
            for i in range(len(cond))
        )
        pair[who] = TemplateSpec(mask(f"{key}.unsafe", m), mask(f"{key}.co_live", m), groups)
    objective = header.get("objective", "robot")
    if objective not in ("robot", "human"):
        raise r.fail("objective", f"expected 'robot' or 'human', found {objective!r}")
    action = state = automaton_state = state_atoms = names = None
    if "states.owner" in arrays:
        table = header.get("actions")
        atoms = header.get("atoms")
        if not isinstance(table, list) or not isinstance(atoms, list):
            raise r.fail("actions", "the `actions` and `atoms` tables must be lists")
        # A copy in the file's own width (one byte for up to 256 actions): no
        # view of the memory map outlives the loader, so the map is released.
        raw_codes = arrays.get("edges.action")
        if raw_codes is None or raw_codes.dtype.kind != "u" or len(raw_codes) != m:
            raise r.fail("edges.action", f"expected {m} unsigned integers")
        codes = in_range("edges.action", np.array(raw_codes), len(table))
        action = _Decoded(m, lambda e: table[int(codes[e])])
        n_states = len(arrays["states.owner"])
        if "vertices.state" in arrays:
            state_col = in_range("vertices.state", column("vertices.state", n), n_states)
            aut_col = column("vertices.automaton_state", n)
        elif n == n_states:  # absent: vertex v is (state v, the initial automaton state)
            aut = header.get("automaton")
            initial = aut.get("initial", 0) if isinstance(aut, dict) else 0
            state_col = np.arange(n, dtype=np.int64)
            aut_col = np.full(n, initial if type(initial) is int else 0, dtype=np.int64)
        else:
            raise r.fail("vertices.state", "missing array (the game is not the state graph)")
        state = _Decoded(n, lambda v: int(state_col[v]))
        automaton_state = _Decoded(n, lambda v: int(aut_col[v]))
        packed = arrays.get("states.atoms")
        if packed is None or packed.shape != (n_states, (len(atoms) + 7) // 8):
            raise r.fail("states.atoms", "expected one row of atom bits per state")
        packed = np.array(packed)

        def atoms_of(s: int) -> tuple[str, ...]:
            bits = np.unpackbits(packed[s], bitorder="little")[: len(atoms)]
            return tuple(atoms[j] for j in np.flatnonzero(bits).tolist())

        state_atoms = _Decoded(n_states, atoms_of)
    if header.get("vertex_names") is not None:
        names = tuple(header["vertex_names"])
    status = header.get("status")
    return VerifierInput(
        path=path,
        ids=ids,
        owner=owner.astype(np.int8),
        priority=priority,
        source=source,
        target=target,
        initial=int(hits[0]),
        cooperative=mask("winning_regions.cooperative", n),
        robot=pair["robot"],
        human=pair["human"],
        conditions=conditions,
        zero_sum=mask("winning_regions.zero_sum", n),
        objective=objective,
        action=action,  # type: ignore[arg-type]
        names=names,
        state=state,  # type: ignore[arg-type]
        automaton_state=automaton_state,  # type: ignore[arg-type]
        state_atoms=state_atoms,  # type: ignore[arg-type]
        status=status if isinstance(status, dict) else {},
    )
