"""Load, validate and index a templates file (docs/format.md, version 1).

This module is the runtime's only window onto the compiler and solver: it
reads the JSON document that ``hrli compile`` writes and nothing else, so a
runtime in another language could do exactly the same.  It imports nothing
from ``hrli.compiler`` or ``hrli.solver``.

What it builds (all positions are 0-based; vertex *ids* of the file are
mapped to positions once, here, so the rest of the runtime works on
positions):

* out-edges per vertex (CSR: ``offsets``/``out``), the action of each edge;
* the vertex of a product pair ``(state, automaton_state)`` (docs/architecture.md §5);
* the automaton transition table ``(q, valuation) -> (q2, priority)`` and the
  projection of a state's label onto the automaton's propositions, so that a
  runtime can advance the automaton itself (format page, "Automaton
  transitions");
* for each player's template (Section III-B of the paper): boolean edge
  masks ``unsafe`` and ``co_live``, and the live groups with their
  condition set, their edge set and their source vertices.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from hrli.errors import HrliError, TemplateFileError, byte_position, parse_json
from hrli.fileio import is_array_file, read_array_file, read_regular

FORMAT = "hrli-templates"
SUPPORTED_VERSIONS = (1,)
ROBOT = 0
HUMAN = 1
PLAYERS = ("robot", "human")

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class LiveGroup:
    """One conditional live group ``(C, H)`` of a template, in positions.

    ``condition`` is the index into the file's ``condition_sets``; ``edges``
    the sorted edge ids of H; ``sources`` the sorted vertex positions that
    are the source of some edge of H.
    """

    index: int
    condition: int
    edges: Sequence[int]
    sources: Sequence[int]
    edge_set: Collection[int] = frozenset()
    #: source vertex -> the group's edges leaving it (so queries at a vertex are O(out-degree))
    at_source: Mapping[int, tuple[int, ...]] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class PlayerTemplate:
    """A template (unsafe, co-live, live groups) indexed for O(1) queries."""

    player: str
    unsafe: Sequence[bool] | BoolArray
    co_live: Sequence[bool] | BoolArray
    live_groups: tuple[LiveGroup, ...]
    #: vertex position -> indices (into ``live_groups``) of groups it is a source of
    groups_at: Mapping[int, tuple[int, ...]]
    #: edge id -> indices of the live groups containing it
    groups_of_edge: Mapping[int, tuple[int, ...]]

    def allowed(self, edge: int) -> bool:
        """Neither unsafe nor co-live: the edges docs/architecture.md §7 lets a player pick."""
        return not (self.unsafe[edge] or self.co_live[edge])


@dataclass(frozen=True, eq=False)
class Templates:
    """An indexed templates file.  Build it with :func:`load_templates`."""

    path: str | None
    objective: str
    propositions: tuple[str, ...]
    # vertices (positions)
    vertex_id: IntArray
    owner: npt.NDArray[np.int8]
    priority: IntArray
    vertex_state: IntArray  # -1 where the file says null
    vertex_automaton_state: IntArray  # -1 where null
    vertex_name: Sequence[str | None]
    initial: int
    # edges (ids = positions)
    source: IntArray
    target: IntArray
    action: Sequence[str | None]
    offsets: IntArray
    #: edge ids in source order (None: edge ids are already grouped by source)
    out: IntArray | None
    # regions and conditions
    cooperative: BoolArray
    zero_sum: BoolArray
    condition_sets: tuple[BoolArray, ...]
    robot: PlayerTemplate
    human: PlayerTemplate
    # domain states (None for a bare game)
    state_atoms: Sequence[tuple[str, ...]] | None
    state_owner: Sequence[int] | None
    state_label: Sequence[int] | None
    # automaton (None for a bare game)
    automaton_propositions: tuple[str, ...] | None
    automaton_initial: int | None
    automaton_states: int
    #: (q, valuation) -> (q2, priority)
    transitions: Mapping[tuple[int, int], tuple[int, int]]
    #: automaton proposition i is top-level proposition ``label_bits[i]``
    label_bits: tuple[int, ...]
    max_automaton_priority: int | None
    status: Mapping[str, Any]
    raw_stats: Mapping[str, Any]
    _vertex_of: Mapping[tuple[int, int], int]
    #: SHA-256 of the file's bytes (None when built from a mapping): what event logs
    #: record, so that a replay can tell the file it was played on from another one
    digest: str | None = None

    # ----------------------------------------------------------------- queries
    @property
    def n_vertices(self) -> int:
        """Number of vertices."""
        return len(self.owner)

    @property
    def n_edges(self) -> int:
        """Number of edges."""
        return len(self.source)

    def template(self, player: str) -> PlayerTemplate:
        """The template of ``player`` (``"robot"`` or ``"human"``)."""
        if player == "robot":
            return self.robot
        if player == "human":
            return self.human
        raise ValueError(f"player must be 'robot' or 'human', not {player!r}")

    def out_edges(self, v: int) -> IntArray:
        """Edge ids leaving vertex position ``v``, in edge-id order."""
        if self.out is None:
            return np.arange(int(self.offsets[v]), int(self.offsets[v + 1]), dtype=np.int64)
        return self.out[self.offsets[v] : self.offsets[v + 1]]

    def vertex_of(self, state: int, automaton_state: int) -> int | None:
        """The vertex position of the product pair, or None if unreachable."""
        return self._vertex_of.get((state, automaton_state))

    def position(self, vertex_id: int) -> int:
        """Position of a vertex id of the file."""
        hits = np.flatnonzero(self.vertex_id == vertex_id)
        if len(hits) != 1:
            raise TemplateFileError(f"no vertex with id {vertex_id}")
        return int(hits[0])

    def atoms(self, state: int) -> tuple[str, ...]:
        """The true ground atoms of domain state ``state`` (empty if the file has none)."""
        return self.state_atoms[state] if self.state_atoms is not None else ()

    def label_names(self, state: int) -> tuple[str, ...]:
        """The propositions true in a domain state, in ``propositions`` order."""
        if self.state_label is None:
            return ()
        mask = int(self.state_label[state])
        return tuple(p for i, p in enumerate(self.propositions) if mask >> i & 1)

    def valuation(self, state: int) -> int:
        """The state's label restricted to ``automaton.propositions`` (format page)."""
        if self.state_label is None:
            raise TemplateFileError("the file has no domain states (a bare game)")
        mask = int(self.state_label[state])
        val = 0
        for i, bit in enumerate(self.label_bits):
            if mask >> bit & 1:
                val |= 1 << i
        return val

    def delta(self, q: int, state: int) -> tuple[int, int]:
        """``(q2, priority)``: the automaton transition from ``q`` reading L(state)."""
        key = (q, self.valuation(state))
        try:
            return self.transitions[key]
        except KeyError:
            raise TemplateFileError(
                f"automaton has no transition from state {q} on valuation {key[1]} "
                "(the format requires a complete automaton)"
            ) from None

    def edge_name(self, edge: int) -> str:
        """The action of an edge without its parentheses, e.g. ``remove-red c22``.

        A bare game has no actions; its edges are named after their target.
        """
        action = self.action[edge]
        if action is None:
            target = int(self.vertex_id[self.target[edge]])
            return f"move to vertex {target}"
        return action_words(action)

    def find_edge(self, v: int, action: str) -> int | None:
        """The out-edge of ``v`` labelled with ``action`` (with or without parentheses)."""
        want = action_words(action)
        for e in self.out_edges(v):
            a = self.action[e]
            if a is not None and action_words(a) == want:
                return int(e)
        return None


def action_words(action: str) -> str:
    """``"(remove-red c22)"`` -> ``"remove-red c22"`` (whitespace normalised)."""
    text = action.strip()
    if text.startswith("(") and text.endswith(")"):
        text = text[1:-1]
    return " ".join(text.split())


# --------------------------------------------------------------------- loading
def load_templates(source: str | os.PathLike[str] | Mapping[str, Any]) -> Templates:
    """Read and validate a templates file (a path, or an already parsed document).

    Raises :class:`hrli.errors.TemplateFileError` naming the offending key
    when the document does not follow docs/format.md.
    """
    path: str | None = None
    if isinstance(source, Mapping):
        doc: Any = source
    elif not isinstance(source, (str, os.PathLike)):
        raise TemplateFileError(
            f"a templates file is a path or a JSON object, not {type(source).__name__}"
        )
    else:
        path = os.fspath(source)
        # isfile first: opening a FIFO to look at its first bytes would block.
        if os.path.isfile(path) and is_array_file(path):
            try:
                header, arrays = read_array_file(path)
            except HrliError as exc:
                raise TemplateFileError(str(exc)) from None
            # The digest identifies the file in session logs, as for JSON.
            return dataclasses.replace(_build_binary(header, arrays, path),
                                       digest=_file_digest(path))
        try:
            data = read_regular(path, what="templates file")
        except HrliError as exc:
            raise TemplateFileError(str(exc)) from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            pos, _ = byte_position(path, data, exc.start)
            raise TemplateFileError(f"{pos}: not UTF-8 text ({exc.reason})") from None
        doc = parse_json(text, path, TemplateFileError)
        return dataclasses.replace(_build(doc, path), digest=hashlib.sha256(data).hexdigest())
    return _build(doc, path)


def _file_digest(path: str) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while chunk := handle.read(1 << 24):
            digest.update(chunk)
    return digest.hexdigest()


class _Checker:
    def __init__(self, path: str | None) -> None:
        self.where = f"{path}: " if path else ""

    def fail(self, message: str) -> TemplateFileError:
        return TemplateFileError(f"{self.where}bad templates file: {message}")

    def obj(self, doc: Any, key: str, ctx: str = "") -> Mapping[str, Any]:
        value = doc.get(key) if isinstance(doc, Mapping) else None
        if not isinstance(value, Mapping):
            raise self.fail(f"`{ctx}{key}` must be an object")
        return value

    def ints(self, doc: Mapping[str, Any], key: str, ctx: str, *, null: bool = False) -> list[Any]:
        value = doc.get(key)
        if not isinstance(value, list):
            raise self.fail(f"`{ctx}{key}` must be a list")
        # Fast path (``type(x) is int`` also rules out bools); the loop below
        # only runs to name the first offending entry.
        if null:
            if all((type(x) is int and _I64_MIN <= x <= _I64_MAX) or x is None for x in value):
                return value
        elif all(type(x) is int and _I64_MIN <= x <= _I64_MAX for x in value):
            return value
        for i, x in enumerate(value):
            if x is None and null:
                continue
            if not isinstance(x, int) or isinstance(x, bool):
                raise self.fail(f"`{ctx}{key}[{i}]` must be an integer, not {_short(x)}")
            if not _I64_MIN <= x <= _I64_MAX:
                raise self.fail(f"`{ctx}{key}[{i}]` is beyond the 64-bit integers: {_short(x)}")
        return value


#: Every integer of a templates file is stored in int64 arrays.
_I64_MIN, _I64_MAX = -(1 << 63), (1 << 63) - 1


def _short(value: Any) -> str:
    text = repr(value) if not isinstance(value, int) else str(value)
    return text if len(text) <= 60 else f"{text[:40]}... ({len(text):,} characters)"


def _build(doc: Any, path: str | None) -> Templates:
    ck = _Checker(path)
    if not isinstance(doc, Mapping):
        raise ck.fail("the document must be a JSON object")
    if doc.get("format") != FORMAT:
        raise ck.fail(f"`format` must be {FORMAT!r}, not {doc.get('format')!r}")
    if doc.get("version") not in SUPPORTED_VERSIONS:
        raise ck.fail(
            f"unsupported `version` {doc.get('version')!r} (this runtime reads "
            f"{', '.join(map(str, SUPPORTED_VERSIONS))})"
        )
    objective = doc.get("objective", "robot")
    if objective not in PLAYERS:
        raise ck.fail(f"`objective` must be 'robot' or 'human', not {objective!r}")
    propositions = doc.get("propositions", [])
    if not isinstance(propositions, list) or not all(isinstance(p, str) for p in propositions):
        raise ck.fail("`propositions` must be a list of strings")

    # ---- vertices
    vx = ck.obj(doc, "vertices")
    ids = ck.ints(vx, "id", "vertices.")
    n = len(ids)
    owner = ck.ints(vx, "owner", "vertices.")
    priority = ck.ints(vx, "priority", "vertices.")
    vstate = ck.ints(vx, "state", "vertices.", null=True) if "state" in vx else [None] * n
    vaut = (
        ck.ints(vx, "automaton_state", "vertices.", null=True)
        if "automaton_state" in vx
        else [None] * n
    )
    names = vx.get("name", [None] * n)
    for key, col in (("owner", owner), ("priority", priority), ("state", vstate),
                     ("automaton_state", vaut), ("name", names)):
        if not isinstance(col, list) or len(col) != n:
            raise ck.fail(f"`vertices.{key}` has {len(col)} entries, `vertices.id` has {n}")
    if any(o not in (ROBOT, HUMAN) for o in owner):
        raise ck.fail("`vertices.owner` entries must be 0 (robot) or 1 (human)")
    if any(p < 0 for p in priority):
        raise ck.fail("`vertices.priority` entries must be non-negative")
    if len(set(ids)) != n:
        raise ck.fail("`vertices.id` has duplicate ids")
    pos_of = {v: i for i, v in enumerate(ids)}

    def pos(vid: Any, ctx: str) -> int:
        try:
            return pos_of[vid]
        except (KeyError, TypeError):
            raise ck.fail(f"`{ctx}` refers to vertex id {vid!r}, which does not exist") from None

    # ---- edges
    ed = ck.obj(doc, "edges")
    esrc = ck.ints(ed, "source", "edges.")
    etgt = ck.ints(ed, "target", "edges.")
    m = len(esrc)
    actions = ed.get("action", [None] * m)
    if len(etgt) != m or not isinstance(actions, list) or len(actions) != m:
        raise ck.fail("`edges.source`, `edges.target` and `edges.action` differ in length")
    if not all(a is None or isinstance(a, str) for a in actions):
        raise ck.fail("`edges.action` entries must be strings or null")
    source = _positions(esrc, ids, pos, "edges.source")
    target = _positions(etgt, ids, pos, "edges.target")
    owner_arr = np.asarray(owner, dtype=np.int8)
    order = np.argsort(source, kind="stable")
    counts = np.bincount(source, minlength=n) if m else np.zeros(n, dtype=np.int64)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    if n and np.any(counts == 0):
        v = int(np.flatnonzero(counts == 0)[0])
        raise ck.fail(f"vertex {ids[v]} has no out-edge (every game in the file must be total)")

    init = doc.get("initial_vertex")
    initial = pos(init, "initial_vertex")

    # ---- regions and conditions
    wr = ck.obj(doc, "winning_regions")
    coop = np.zeros(n, dtype=np.bool_)
    for i, v in enumerate(ck.ints(wr, "cooperative", "winning_regions.")):
        coop[pos(v, f"winning_regions.cooperative[{i}]")] = True
    zkey = "zero_sum" if "zero_sum" in wr else "robot"
    zero = np.zeros(n, dtype=np.bool_)
    if zkey in wr:
        for i, v in enumerate(ck.ints(wr, zkey, "winning_regions.")):
            zero[pos(v, f"winning_regions.{zkey}[{i}]")] = True
    csets_raw = doc.get("condition_sets", [])
    if not isinstance(csets_raw, list):
        raise ck.fail("`condition_sets` must be a list of lists")
    csets: list[BoolArray] = []
    for c, members in enumerate(csets_raw):
        if not isinstance(members, list):
            raise ck.fail(f"`condition_sets[{c}]` must be a list of vertex ids")
        mask = np.zeros(n, dtype=np.bool_)
        for i, v in enumerate(members):
            mask[pos(v, f"condition_sets[{c}][{i}]")] = True
        csets.append(mask)

    tp = ck.obj(doc, "templates")
    robot_t = _template(ck, tp, "robot", m, len(csets), source)
    human_t = _template(ck, tp, "human", m, len(csets), source)

    # ---- domain states
    states = doc.get("states")
    state_atoms = state_owner = state_label = None
    n_states = 0
    if states is not None:
        if not isinstance(states, Mapping):
            raise ck.fail("`states` must be an object or null")
        atoms = states.get("atoms")
        if not isinstance(atoms, list) or not all(
            isinstance(a, list) and all(isinstance(x, str) for x in a) for a in atoms
        ):
            raise ck.fail("`states.atoms` must be a list of lists of strings")
        n_states = len(atoms)
        st_owner = states.get("owner")
        if not isinstance(st_owner, list) or len(st_owner) != n_states or any(
            o not in PLAYERS for o in st_owner
        ):
            raise ck.fail("`states.owner` must list 'robot'/'human' for every state")
        labels = ck.ints(states, "label", "states.")
        if len(labels) != n_states:
            raise ck.fail("`states.label` must have one entry per state")
        if any(lab < 0 or lab >> len(propositions) for lab in labels):
            raise ck.fail("`states.label` has bits beyond the `propositions` list")
        state_atoms = tuple(tuple(a) for a in atoms)
        state_owner = tuple(PLAYERS.index(o) for o in st_owner)
        state_label = tuple(labels)
        for i, g in enumerate(vstate):
            if g is None:
                continue
            if not 0 <= g < n_states:
                raise ck.fail(f"`vertices.state[{i}]` = {g} is not a state index")
            if state_owner[g] != owner[i]:
                raise ck.fail(f"vertex {ids[i]} and its state {g} disagree on the owner")

    # ---- automaton
    aut_props, aut_init, n_q, transitions, label_bits, max_pri = _automaton(
        ck, doc.get("automaton"), propositions
    )
    for i, q in enumerate(vaut):
        if q is not None and not 0 <= q < n_q:
            raise ck.fail(f"`vertices.automaton_state[{i}]` = {q} is not an automaton state")

    vertex_of: dict[tuple[int, int], int] = {}
    for i, (g, q) in enumerate(zip(vstate, vaut, strict=True)):
        if g is not None and q is not None:
            if (g, q) in vertex_of:
                raise ck.fail(f"two vertices for the product pair (state {g}, automaton {q})")
            vertex_of[(g, q)] = i

    status = doc.get("status", {})
    stats = doc.get("stats", {})
    return Templates(
        path=path,
        objective=objective,
        propositions=tuple(propositions),
        vertex_id=np.asarray(ids, dtype=np.int64),
        owner=owner_arr,
        priority=np.asarray(priority, dtype=np.int64),
        vertex_state=np.asarray([-1 if g is None else g for g in vstate], dtype=np.int64),
        vertex_automaton_state=np.asarray([-1 if q is None else q for q in vaut], dtype=np.int64),
        vertex_name=tuple(names),
        initial=initial,
        source=source,
        target=target,
        action=tuple(actions),
        offsets=offsets,
        out=order.astype(np.int64),
        cooperative=coop,
        zero_sum=zero,
        condition_sets=tuple(csets),
        robot=robot_t,
        human=human_t,
        state_atoms=state_atoms,
        state_owner=state_owner,
        state_label=state_label,
        automaton_propositions=aut_props,
        automaton_initial=aut_init,
        automaton_states=n_q,
        transitions=transitions,
        label_bits=label_bits,
        max_automaton_priority=max_pri,
        status=status if isinstance(status, Mapping) else {},
        raw_stats=stats if isinstance(stats, Mapping) else {},
        _vertex_of=vertex_of,
    )


def _automaton(
    ck: _Checker, aut: Any, propositions: Sequence[str]
) -> tuple[
    tuple[str, ...] | None,
    int | None,
    int,
    dict[tuple[int, int], tuple[int, int]],
    tuple[int, ...],
    int | None,
]:
    """Validate the ``automaton`` object; its transition table and label projection."""
    aut_props: tuple[str, ...] | None = None
    aut_init: int | None = None
    n_q = 0
    transitions: dict[tuple[int, int], tuple[int, int]] = {}
    label_bits: tuple[int, ...] = ()
    max_pri: int | None = None
    if aut is not None:
        if not isinstance(aut, Mapping):
            raise ck.fail("`automaton` must be an object or null")
        ap = aut.get("propositions")
        if not isinstance(ap, list) or not all(isinstance(p, str) for p in ap):
            raise ck.fail("`automaton.propositions` must be a list of strings")
        missing = [p for p in ap if p not in propositions]
        if missing:
            raise ck.fail(f"automaton proposition {missing[0]!r} is not in `propositions`")
        aut_props = tuple(ap)
        label_bits = tuple(propositions.index(p) for p in ap)
        n_q_raw, init_raw = aut.get("states"), aut.get("initial")
        if (not isinstance(n_q_raw, int) or not isinstance(init_raw, int)
                or not 0 <= init_raw < n_q_raw):
            raise ck.fail(
                "`automaton.states`/`automaton.initial` must be integers, initial < states"
            )
        n_q, aut_init = n_q_raw, init_raw
        if aut.get("acceptance", "parity max even") != "parity max even":
            raise ck.fail(f"unsupported `automaton.acceptance` {aut.get('acceptance')!r}")
        trans = aut.get("transitions")
        if not isinstance(trans, list):
            raise ck.fail("`automaton.transitions` must be a list")
        for i, t in enumerate(trans):
            ctx = f"automaton.transitions[{i}]."
            if not isinstance(t, Mapping):
                raise ck.fail(f"`automaton.transitions[{i}]` must be an object")
            q, q2, p = t.get("source"), t.get("target"), t.get("priority")
            vals = ck.ints(t, "valuations", ctx)
            if not (isinstance(q, int) and isinstance(q2, int) and 0 <= q < n_q and 0 <= q2 < n_q):
                raise ck.fail(f"`{ctx}source/target` must be automaton states")
            if not isinstance(p, int) or p < 0:
                raise ck.fail(f"`{ctx}priority` must be a non-negative integer")
            for val in vals:
                if not 0 <= val < 1 << len(ap):
                    raise ck.fail(f"`{ctx}valuations` has {val}, beyond {len(ap)} propositions")
                if (q, val) in transitions:
                    raise ck.fail(
                        f"automaton is not deterministic: state {q} has two transitions "
                        f"on valuation {val}"
                    )
                transitions[(q, val)] = (q2, p)
            max_pri = p if max_pri is None else max(max_pri, p)
        if n_q * (1 << len(ap)) <= 1 << 20 and len(transitions) != n_q * (1 << len(ap)):
            raise ck.fail("automaton is not complete (some state lacks a valuation)")

    return aut_props, aut_init, n_q, transitions, label_bits, max_pri


def _positions(
    refs: list[int], ids: list[int], pos: Callable[[Any, str], int], ctx: str
) -> IntArray:
    """Vertex ids -> positions; a vectorised fast path when ids are 0..n-1 (compiled games)."""
    n = len(ids)
    arr = np.asarray(refs, dtype=np.int64) if refs else np.zeros(0, dtype=np.int64)
    contiguous = n == 0 or (ids[0] == 0 and ids[-1] == n - 1
                            and bool(np.all(np.diff(np.asarray(ids)) == 1)))
    if contiguous and (not len(arr) or (arr.min() >= 0 and arr.max() < n)):
        return arr
    return np.fromiter((pos(r, f"{ctx}[{i}]") for i, r in enumerate(refs)),
                       dtype=np.int64, count=len(refs))


def _template(
    ck: _Checker,
    tp: Mapping[str, Any],
    player: str,
    m: int,
    n_conditions: int,
    source: IntArray,
) -> PlayerTemplate:
    t = ck.obj(tp, player, "templates.")
    ctx = f"templates.{player}."

    def edge_mask(key: str) -> BoolArray:
        mask = np.zeros(m, dtype=np.bool_)
        for i, e in enumerate(ck.ints(t, key, ctx)):
            if not 0 <= e < m:
                raise ck.fail(f"`{ctx}{key}[{i}]` = {e} is not an edge id (there are {m} edges)")
            mask[e] = True
        return mask

    unsafe = edge_mask("unsafe")
    co_live = edge_mask("co_live")
    raw_groups = t.get("live_groups")
    if not isinstance(raw_groups, list):
        raise ck.fail(f"`{ctx}live_groups` must be a list")
    groups: list[LiveGroup] = []
    at: dict[int, list[int]] = {}
    of_edge: dict[int, list[int]] = {}
    for gi, g in enumerate(raw_groups):
        gctx = f"{ctx}live_groups[{gi}]."
        if not isinstance(g, Mapping):
            raise ck.fail(f"`{ctx}live_groups[{gi}]` must be an object")
        c = g.get("condition")
        if not isinstance(c, int) or not 0 <= c < n_conditions:
            raise ck.fail(f"`{gctx}condition` = {c!r} is not an index into `condition_sets`")
        edges = ck.ints(g, "edges", gctx)
        if not edges:
            raise ck.fail(f"`{gctx}edges` is empty")
        for i, e in enumerate(edges):
            if not 0 <= e < m:
                raise ck.fail(f"`{gctx}edges[{i}]` = {e} is not an edge id")
        hs = tuple(sorted(set(edges)))
        by_src: dict[int, list[int]] = {}
        for e in hs:
            by_src.setdefault(int(source[e]), []).append(e)
        sources = tuple(sorted(by_src))
        groups.append(LiveGroup(gi, c, hs, sources, frozenset(hs),
                                {v: tuple(es) for v, es in by_src.items()}))
        for v in sources:
            at.setdefault(v, []).append(gi)
        for e in hs:
            of_edge.setdefault(e, []).append(gi)
    return PlayerTemplate(
        player=player,
        unsafe=unsafe,
        co_live=co_live,
        live_groups=tuple(groups),
        groups_at={v: tuple(gs) for v, gs in at.items()},
        groups_of_edge={e: tuple(gs) for e, gs in of_edge.items()},
    )


def edges_of_action_names(t: Templates, v: int, names: Sequence[str]) -> list[int]:
    """Out-edges of ``v`` whose action is one of ``names`` (in edge-id order)."""
    want = {action_words(n) for n in names}
    return [int(e) for e in t.out_edges(v) if t.action[e] is not None
            and action_words(t.action[e] or "") in want]


# ------------------------------------------------------ the binary encoding
# docs/format.md, "Binary encoding": the same fields as typed arrays in one
# memory-mapped file.  Nothing per vertex or per edge becomes a Python object
# here: the sequences and mappings below decode one entry when asked, so a
# runtime starts on a game of millions of vertices without reading it all.


class _Strings(Sequence[str | None]):
    """``table[codes[i]]`` for every ``i`` (a string column stored as codes)."""

    def __init__(self, table: Sequence[str | None], codes: IntArray | None, length: int) -> None:
        self.table = table
        self.codes = codes
        self.length = length

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.length))]
        if not -self.length <= i < self.length:
            raise IndexError(i)
        if self.codes is None:
            return self.table[i] if self.table else None
        return self.table[int(self.codes[i])]

    def __iter__(self) -> Iterator[str | None]:
        if self.codes is None:
            yield from (self.table if self.table else [None] * self.length)
            return
        for lo in range(0, self.length, 1 << 16):
            for c in self.codes[lo : lo + (1 << 16)].tolist():
                yield self.table[c]


class _Ints(Sequence[int]):
    """An integer column read from the memory map one entry at a time."""

    def __init__(self, values: IntArray) -> None:
        self.values = values

    def __len__(self) -> int:
        return len(self.values)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return self.values[i].tolist()
        return int(self.values[i])

    def __iter__(self) -> Iterator[int]:
        return iter(self.values.tolist())


class _Bits(Sequence[bool]):
    """A packed edge mask (bit ``e % 8`` of byte ``e // 8``), read one bit at a time."""

    def __init__(self, packed: npt.NDArray[np.uint8], count: int) -> None:
        self.packed = packed
        self.size = count

    def __len__(self) -> int:
        return self.size

    def __getitem__(self, e: Any) -> Any:
        if not isinstance(e, (int, np.integer)):
            return np.asarray(self)[e]
        if not -self.size <= e < self.size:
            raise IndexError(e)
        e = int(e) % self.size
        return bool((int(self.packed[e >> 3]) >> (e & 7)) & 1)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        bits = np.unpackbits(self.packed, count=self.size, bitorder="little").view(np.bool_)
        return bits if dtype is None else bits.astype(dtype)


class _AtomRows(Sequence[tuple[str, ...]]):
    """The sorted true atoms of each state, decoded from the packed bit matrix."""

    def __init__(self, atoms: tuple[str, ...], packed: npt.NDArray[np.uint8]) -> None:
        self.atoms = atoms
        self.packed = packed

    def __len__(self) -> int:
        return len(self.packed)

    def __getitem__(self, s: Any) -> Any:
        if isinstance(s, slice):
            return [self[j] for j in range(*s.indices(len(self)))]
        bits = np.unpackbits(self.packed[s], bitorder="little")[: len(self.atoms)]
        return tuple(self.atoms[j] for j in np.flatnonzero(bits).tolist())


class _SortedEdges(Collection[int]):
    """A live group's sorted edge ids, queried by binary search."""

    def __init__(self, edges: IntArray) -> None:
        self.edges = edges

    def __len__(self) -> int:
        return len(self.edges)

    def __iter__(self) -> Iterator[int]:
        return iter(self.edges.tolist())

    def __contains__(self, e: object) -> bool:
        if not isinstance(e, (int, np.integer)):
            return False
        i = int(np.searchsorted(self.edges, e))
        return i < len(self.edges) and int(self.edges[i]) == int(e)

    def between(self, lo: int, hi: int) -> tuple[int, ...]:
        """The edges with ids in ``lo … hi-1``."""
        a, b = np.searchsorted(self.edges, [lo, hi])
        return tuple(self.edges[a:b].tolist())


class _Lookup(Mapping[int, tuple[int, ...]]):
    """A read-only mapping answered by :meth:`get`; its keys are listed only if asked."""

    _keys: list[int] | None = None

    def get(self, key: Any, default: Any = None) -> Any:
        raise NotImplementedError

    def all_keys(self) -> list[int]:
        raise NotImplementedError

    def __getitem__(self, key: int) -> tuple[int, ...]:
        found = self.get(key)
        if found is None:
            raise KeyError(key)
        return found

    def keys_list(self) -> list[int]:
        if self._keys is None:
            self._keys = self.all_keys()
        return self._keys

    def __iter__(self) -> Iterator[int]:
        return iter(self.keys_list())

    def __len__(self) -> int:
        return len(self.keys_list())


class _AtSource(_Lookup):
    """Vertex -> the group's edges leaving it (edge ids are grouped by source)."""

    def __init__(self, edges: _SortedEdges, offsets: IntArray) -> None:
        self.edges = edges
        self.offsets = offsets
        self._keys = None

    def get(self, v: Any, default: Any = None) -> Any:
        if not isinstance(v, (int, np.integer)) or not 0 <= v < len(self.offsets) - 1:
            return default
        found = self.edges.between(int(self.offsets[v]), int(self.offsets[v + 1]))
        return found if found else default

    def all_keys(self) -> list[int]:
        src = np.searchsorted(self.offsets, self.edges.edges, side="right") - 1
        return list(np.unique(src).tolist())


class _GroupsAt(_Lookup):
    """Vertex (or edge) -> indices of the live groups it belongs to, asked group by group.

    A template has few live groups, so a query looks into each one by binary
    search instead of a table with an entry per vertex.
    """

    def __init__(self, groups: Sequence[LiveGroup], by_edge: bool) -> None:
        self.groups = groups
        self.by_edge = by_edge
        self._keys = None

    def get(self, key: Any, default: Any = None) -> Any:
        if self.by_edge:
            hits = tuple(g.index for g in self.groups if key in g.edge_set)
        else:
            hits = tuple(g.index for g in self.groups if g.at_source.get(key) is not None)
        return hits if hits else default

    def all_keys(self) -> list[int]:
        parts = [np.asarray(list(g.edge_set if self.by_edge else g.at_source), dtype=np.int64)
                 for g in self.groups]
        return list(np.unique(np.concatenate(parts)).tolist()) if parts else []


class _PairIndex(Mapping[tuple[int, int], int]):
    """(state, automaton state) -> vertex position, by binary search over sorted keys."""

    def __init__(self, state: IntArray, aut: IntArray, n_q: int) -> None:
        self.state, self.aut, self.n_q = state, aut, max(n_q, 1)
        self._sorted: tuple[IntArray, IntArray] | None = None

    def _index(self) -> tuple[IntArray, IntArray]:
        if self._sorted is None:
            keys = self.state.astype(np.int64) * self.n_q + self.aut
            if len(keys) and bool(np.all(keys[1:] > keys[:-1])):
                order = None
                ordered = keys
            else:
                order = np.argsort(keys, kind="stable")
                ordered = keys[order]
            self._sorted = (ordered, order if order is not None else np.zeros(0, np.int64))
        return self._sorted

    def get(self, key: Any, default: Any = None) -> Any:
        g, q = key
        ordered, order = self._index()
        k = int(g) * self.n_q + int(q)
        i = int(np.searchsorted(ordered, k))
        if i >= len(ordered) or int(ordered[i]) != k:
            return default
        return int(order[i]) if len(order) else i

    def __getitem__(self, key: tuple[int, int]) -> int:
        found = self.get(key)
        if found is None:
            raise KeyError(key)
        return found

    def __iter__(self) -> Iterator[tuple[int, int]]:
        return iter(zip(self.state.tolist(), self.aut.tolist(), strict=True))

    def __len__(self) -> int:
        return len(self.state)


def _unpack(bits: Any, count: int) -> BoolArray:
    return np.unpackbits(np.asarray(bits), count=count, bitorder="little").view(np.bool_)


def _build_binary(header: Any, arrays: Mapping[str, Any], path: str) -> Templates:
    """Validate and index the binary encoding (docs/format.md, "Binary encoding")."""
    ck = _Checker(path)
    if header.get("format") != FORMAT:
        raise ck.fail(f"`format` must be {FORMAT!r}, not {header.get('format')!r}")
    if header.get("version") not in SUPPORTED_VERSIONS:
        raise ck.fail(f"unsupported `version` {header.get('version')!r}")
    if header.get("encoding") != "arrays-1":
        raise ck.fail(f"unsupported binary `encoding` {header.get('encoding')!r}")
    objective = header.get("objective", "robot")
    if objective not in PLAYERS:
        raise ck.fail(f"`objective` must be 'robot' or 'human', not {objective!r}")
    propositions = header.get("propositions") or []
    if not isinstance(propositions, list) or not all(isinstance(p, str) for p in propositions):
        raise ck.fail("`propositions` must be a list of strings")

    def arr(name: str, length: int | None = None, *, optional: bool = False) -> Any:
        a = arrays.get(name)
        if a is None:
            if optional:
                return None
            raise ck.fail(f"array `{name}` is missing")
        if a.dtype.kind not in "ui":
            raise ck.fail(f"array `{name}` must hold integers, not {a.dtype}")
        if length is not None and len(a) != length:
            raise ck.fail(f"array `{name}` has {len(a)} entries, expected {length}")
        return a

    def bounded(name: str, a: Any, limit: int) -> None:
        # One pass over the column (an unsigned one cannot be negative).
        if len(a) and ((a.dtype.kind == "i" and int(a.min()) < 0) or int(a.max()) >= limit):
            bad = int(np.flatnonzero((a < 0) | (a >= limit))[0])
            raise ck.fail(f"`{name}[{bad}]` = {int(a[bad])} is out of range (0 … {limit - 1})")

    owner = arr("vertices.owner")
    n = len(owner)
    # Absent ids are the positions themselves (a compiled game).
    ids = arr("vertices.id", n, optional=True)
    if ids is None:
        ids = np.arange(n, dtype=np.int64)
    if len(owner) and int(owner.max()) > 1:
        raise ck.fail("`vertices.owner` entries must be 0 (robot) or 1 (human)")
    priority = arr("vertices.priority", n)
    offsets = arr("edges.offsets", n + 1)
    target = arr("edges.target")
    m = len(target)
    degree = np.diff(offsets.astype(np.int64)) if n else np.zeros(0, np.int64)
    if (n and int(offsets[0]) != 0) or int(offsets[-1]) != m or bool(np.any(degree < 0)):
        raise ck.fail("`edges.offsets` must rise from 0 to the number of edges")
    if n and bool(np.any(degree == 0)):
        v = int(np.flatnonzero(degree == 0)[0])
        raise ck.fail(
            f"vertex {int(ids[v])} has no out-edge (every game in the file must be total)"
        )
    bounded("edges.target", target, n)
    if "vertices.id" in arrays and n and len(np.unique(ids)) != n:
        raise ck.fail("`vertices.id` has duplicate ids")
    init = header.get("initial_vertex")
    hits = np.flatnonzero(ids == init) if isinstance(init, int) else np.zeros(0, np.int64)
    if len(hits) != 1:
        raise ck.fail(f"`initial_vertex` refers to vertex id {init!r}, which does not exist")
    # Edge sources as an array (callers use numpy on it): 4 bytes an edge.
    source: Any = np.repeat(np.arange(n, dtype=np.int32 if n < 2**31 else np.int64), degree)

    coop = _unpack(arr("winning_regions.cooperative", (n + 7) // 8), n)
    zero = _unpack(arr("winning_regions.zero_sum", (n + 7) // 8), n)
    c_off = arr("condition_sets.offsets").astype(np.int64)
    c_vert = arr("condition_sets.vertices")
    bounded("condition_sets.vertices", c_vert, n)
    if len(c_off) < 1 or int(c_off[0]) != 0 or int(c_off[-1]) != len(c_vert) or bool(
        np.any(np.diff(c_off) < 0)
    ):
        raise ck.fail("`condition_sets.offsets` must rise from 0 to the number of members")
    csets: list[BoolArray] = []
    for c in range(len(c_off) - 1):
        mask = np.zeros(n, dtype=np.bool_)
        mask[c_vert[c_off[c] : c_off[c + 1]]] = True
        csets.append(mask)

    def template(player: str) -> PlayerTemplate:
        key = f"templates.{player}."
        unsafe = _Bits(arr(key + "unsafe", (m + 7) // 8), m)
        co_live = _Bits(arr(key + "co_live", (m + 7) // 8), m)
        cond = arr(key + "live_groups.condition")
        bounded(key + "live_groups.condition", cond, len(csets))
        g_off = arr(key + "live_groups.offsets", len(cond) + 1).astype(np.int64)
        g_edges = arr(key + "live_groups.edges")
        bounded(key + "live_groups.edges", g_edges, m)
        rising = bool(np.all(np.diff(g_off) > 0))
        if int(g_off[0]) != 0 or int(g_off[-1]) != len(g_edges) or not rising:
            raise ck.fail(f"`{key}live_groups.offsets` must rise strictly from 0 (no empty group)")
        groups = []
        for gi in range(len(cond)):
            edges = g_edges[g_off[gi] : g_off[gi + 1]]
            if bool(np.any(np.diff(edges.astype(np.int64)) <= 0)):
                raise ck.fail(f"`{key}live_groups` group {gi}: edges must be sorted and distinct")
            run = _SortedEdges(edges)
            at = _AtSource(run, offsets)
            groups.append(LiveGroup(gi, int(cond[gi]), edges, _LazyKeys(at), run, at))
        return PlayerTemplate(
            player=player,
            unsafe=unsafe,
            co_live=co_live,
            live_groups=tuple(groups),
            groups_at=_GroupsAt(groups, by_edge=False),
            groups_of_edge=_GroupsAt(groups, by_edge=True),
        )

    state_atoms: Sequence[tuple[str, ...]] | None = None
    state_owner = state_label = None
    actions: Sequence[str | None] = _Strings((), None, m)
    vstate = vaut = np.full(n, -1, dtype=np.int64)
    aut_props, aut_init, n_q, transitions, label_bits, max_pri = _automaton(
        ck, header.get("automaton"), propositions
    )
    if "states.owner" in arrays:
        state_owner = arr("states.owner")
        n_states = len(state_owner)
        state_label = arr("states.label", n_states)
        if len(state_label) and int(state_label.max()) >> len(propositions):
            raise ck.fail("`states.label` has bits beyond the `propositions` list")
        atoms = header.get("atoms")
        if not isinstance(atoms, list) or not all(isinstance(a, str) for a in atoms):
            raise ck.fail("`atoms` must be a list of strings")
        packed = arrays.get("states.atoms")
        if packed is None or packed.shape != (n_states, (len(atoms) + 7) // 8):
            raise ck.fail("array `states.atoms` must have one row of atom bits per state")
        state_atoms = _AtomRows(tuple(atoms), packed)
        if "vertices.state" in arrays:
            vstate = arr("vertices.state", n)
            bounded("vertices.state", vstate, n_states)
            vaut = arr("vertices.automaton_state", n)
            bounded("vertices.automaton_state", vaut, max(n_q, 1))
        elif n == n_states:  # absent: vertex v is (state v, the initial automaton state)
            vstate = np.arange(n, dtype=np.int64)
            vaut = np.full(n, aut_init or 0, dtype=np.int64)
        else:
            raise ck.fail("array `vertices.state` is missing (the game is not the state graph)")
        if n and bool(np.any(state_owner[vstate] != owner)):
            v = int(np.flatnonzero(state_owner[vstate] != owner)[0])
            raise ck.fail(f"vertex {int(ids[v])} and its state {int(vstate[v])} disagree on "
                          "the owner")
        table = header.get("actions")
        if not isinstance(table, list) or not all(isinstance(a, str) for a in table):
            raise ck.fail("`actions` must be a list of strings")
        codes = arr("edges.action", m)
        bounded("edges.action", codes, len(table))
        actions = _Strings(tuple(table), codes, m)
    names = header.get("vertex_names")
    if names is not None and (not isinstance(names, list) or len(names) != n):
        raise ck.fail("`vertex_names` must list one name (or null) per vertex")
    status = header.get("status", {})
    stats = header.get("stats", {})
    return Templates(
        path=path,
        objective=objective,
        propositions=tuple(propositions),
        vertex_id=ids,
        owner=owner,
        priority=priority,
        vertex_state=vstate,
        vertex_automaton_state=vaut,
        vertex_name=_Strings(tuple(names) if names else (), None, n),
        initial=int(hits[0]),
        source=source,
        target=target,
        action=actions,
        offsets=offsets,
        out=None,
        cooperative=coop,
        zero_sum=zero,
        condition_sets=tuple(csets),
        robot=template("robot"),
        human=template("human"),
        state_atoms=state_atoms,
        state_owner=_Ints(state_owner) if state_owner is not None else None,
        state_label=_Ints(state_label) if state_label is not None else None,
        automaton_propositions=aut_props,
        automaton_initial=aut_init,
        automaton_states=n_q,
        transitions=transitions,
        label_bits=label_bits,
        max_automaton_priority=max_pri,
        status=status if isinstance(status, Mapping) else {},
        raw_stats=stats if isinstance(stats, Mapping) else {},
        _vertex_of=_PairIndex(vstate, vaut, n_q) if state_owner is not None else {},
    )


class _LazyKeys(Sequence[int]):
    """The sorted source vertices of a live group, computed on first use."""

    def __init__(self, at: _AtSource) -> None:
        self.at = at

    def __len__(self) -> int:
        return len(self.at.keys_list())

    def __getitem__(self, i: Any) -> Any:
        return self.at.keys_list()[i]
