"""Write results: the templates JSON (docs/format.md), and games as HOA / pgsolver.

Everything written here is deterministic (docs/architecture.md §8): keys sorted, lists
in id order or sorted, no set ever written in iteration order, and timings
kept under their own key so that ``--no-timings`` output is byte-identical
across runs and ``PYTHONHASHSEED`` values.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from hrli.fileio import write_array_file, write_text_atomic
from hrli.solver.game import ParityGame, Template, TemplatePair

if TYPE_CHECKING:  # the automaton module is not needed to export a bare game
    from hrli.compiler.automaton import ParityAutomaton

FORMAT = "hrli-templates"
VERSION = 1


@dataclass(frozen=True)
class DomainView:
    """What the export needs of the domain side (lists or numpy arrays).

    ``state_atoms[s]`` must already be sorted: the export writes it as given.
    """

    propositions: tuple[str, ...]
    state_atoms: Sequence[Sequence[str]]
    state_owner: Sequence[int] | np.ndarray
    state_label: Sequence[int] | np.ndarray
    vertex_state: Sequence[int] | np.ndarray
    vertex_automaton_state: Sequence[int] | np.ndarray
    edge_action: Sequence[str]


def _ints(values: Sequence[int] | np.ndarray) -> list[int]:
    return np.asarray(values, dtype=np.int64).tolist()


def _template(t: Template) -> dict[str, Any]:
    return {
        "unsafe": list(t.unsafe),
        "co_live": list(t.co_live),
        "live_groups": [
            {"condition": g.condition, "edges": list(g.edges)}
            for g in sorted(t.live_groups, key=lambda g: (g.condition, g.edges))
        ],
    }


def _swap(pair: TemplatePair) -> tuple[Template, Template]:
    return pair.human, pair.robot


def templates_document(
    game: ParityGame,
    pair: TemplatePair,
    *,
    source: Mapping[str, Any],
    objective: str = "robot",
    domain: DomainView | None = None,
    automaton: ParityAutomaton | None = None,
    stats: Mapping[str, Any] | None = None,
    timings: Mapping[str, float] | None = None,
) -> dict[str, Any]:
    """Assemble the JSON document of docs/format.md.

    ``game`` and ``pair`` are in the solver's convention (player 0 holds the
    objective).  For ``objective="human"`` the game was solved with owners
    flipped; here owners and templates are mapped back so that owner 0 is
    always the robot and ``templates.robot`` always the robot's template.
    """
    if objective not in ("robot", "human"):
        raise ValueError("objective must be 'robot' or 'human'")
    ids = np.asarray(game.ids if game.ids is not None else np.arange(game.n), dtype=np.int64)
    owner = np.asarray(game.owner, dtype=np.int64)
    robot_t, human_t = pair.robot, pair.human
    if objective == "human":
        owner = 1 - owner
        robot_t, human_t = _swap(pair)

    def id_set(vertices: Any) -> list[int]:
        # Vertex sets are written as sorted id lists (never in set order).
        return np.sort(ids[np.asarray(vertices, dtype=np.int64)]).tolist()

    nothing_v: list[None] = [None] * game.n
    doc: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "source": dict(source),
        "objective": objective,
        "propositions": list(domain.propositions) if domain else [],
        "states": None,
        "automaton": None,
        "vertices": {
            "id": ids.tolist(),
            "owner": owner.tolist(),
            "priority": np.asarray(game.priority, dtype=np.int64).tolist(),
            "state": _ints(domain.vertex_state) if domain else nothing_v,
            "automaton_state": _ints(domain.vertex_automaton_state) if domain else nothing_v,
            "name": list(game.names) if game.names is not None else nothing_v,
        },
        "edges": {
            "source": ids[game.source].tolist(),
            "target": ids[np.asarray(game.targets, dtype=np.int64)].tolist(),
            "action": list(domain.edge_action) if domain else [None] * game.m,
        },
        "initial_vertex": int(ids[game.initial]) if game.n else None,
        "winning_regions": {
            "cooperative": id_set(np.flatnonzero(pair.cooperative)),
            "zero_sum": id_set(np.flatnonzero(pair.robot_wins)),
        },
        "condition_sets": [id_set(list(c)) for c in pair.conditions],
        "templates": {"robot": _template(robot_t), "human": _template(human_t)},
        "status": {
            "cooperative_win": bool(game.n and pair.cooperative[game.initial]),
            "wins_alone": bool(game.n and pair.robot_wins[game.initial]),
        },
        "stats": dict(stats or {}),
    }
    if domain is not None:
        # state_atoms are sorted per state by contract (DomainView).
        doc["states"] = {
            "atoms": list(domain.state_atoms),
            "owner": np.where(np.asarray(domain.state_owner) == 0, "robot", "human").tolist(),
            "label": _ints(domain.state_label),
        }
    if automaton is not None:
        doc["automaton"] = _automaton_doc(automaton)
    if timings is not None:
        doc["timings"] = {k: round(float(v), 6) for k, v in sorted(timings.items())}
    return doc


def _automaton_doc(automaton: ParityAutomaton) -> dict[str, Any]:
    return {
        "propositions": list(automaton.propositions),
        "states": automaton.n_states,
        "initial": automaton.initial,
        "acceptance": "parity max even",
        "formula": automaton.formula,
        "transitions": [
            {"source": s, "target": t, "priority": p, "label": lab, "valuations": list(v)}
            for (s, t, p, lab, v) in automaton.edges
        ],
    }


# ------------------------------------------------------------ binary encoding
#: The ``encoding`` of the binary header (docs/format.md, "Binary encoding").
BINARY_ENCODING = "arrays-1"


@dataclass(frozen=True)
class BinaryDomain:
    """The domain side for the binary encoding, as arrays (no Python object per state).

    ``atoms`` is the sorted atom-name table and ``state_atoms`` its packed bit
    matrix (row = state, bit ``j % 8`` of byte ``j // 8`` = atom ``j``);
    ``edge_action`` indexes ``actions`` per game edge.
    """

    propositions: tuple[str, ...]
    atoms: tuple[str, ...]
    state_atoms: np.ndarray
    state_owner: np.ndarray
    state_label: np.ndarray
    #: None when vertex ``v`` is state ``v`` with the automaton's initial state
    vertex_state: np.ndarray | None
    vertex_automaton_state: np.ndarray | None
    actions: tuple[str, ...]
    edge_action: np.ndarray


def unsigned(limit: int) -> str:
    """The narrowest little-endian unsigned type holding ``0 … limit``."""
    for dt in ("<u1", "<u2", "<u4"):
        if limit <= np.iinfo(np.dtype(dt)).max:
            return dt
    return "<u8"


def signed(low: int, high: int) -> str:
    """The narrowest little-endian signed type holding ``low … high``."""
    for dt in ("<i1", "<i2", "<i4"):
        info = np.iinfo(np.dtype(dt))
        if info.min <= low and high <= info.max:
            return dt
    return "<i8"


def _bits(mask: np.ndarray) -> np.ndarray:
    return np.packbits(np.asarray(mask, dtype=bool), bitorder="little")


def _edge_mask(edges: Any, m: int) -> np.ndarray:
    mask = np.zeros(m, dtype=bool)
    mask[np.asarray(edges, dtype=np.int64)] = True
    return _bits(mask)


def templates_arrays(
    game: ParityGame,
    pair: TemplatePair,
    *,
    source: Mapping[str, Any],
    objective: str = "robot",
    domain: BinaryDomain | None = None,
    automaton: ParityAutomaton | None = None,
    stats: Mapping[str, Any] | None = None,
    timings: Mapping[str, float] | None = None,
) -> tuple[dict[str, Any], list[tuple[str, Any, str]]]:
    """The binary encoding's header and arrays (docs/format.md, "Binary encoding").

    The same fields as :func:`templates_document`, with every vertex
    reference a *position* (``vertices.id`` keeps the file's ids) and every
    integer column in the narrowest type that holds it.
    """
    if objective not in ("robot", "human"):
        raise ValueError("objective must be 'robot' or 'human'")
    n, m = game.n, game.m
    robot_t, human_t = (pair.human, pair.robot) if objective == "human" else (pair.robot,
                                                                              pair.human)
    ids = game.ids if game.ids is not None else np.arange(n, dtype=np.int64)
    owner = np.asarray(game.owner, dtype=np.uint8)
    if objective == "human":
        owner = 1 - owner
    priority = np.asarray(game.priority)
    arrays: list[tuple[str, Any, str]] = []
    if game.ids is not None:  # absent: the ids are the positions 0 … n-1
        arrays.append(
            ("vertices.id", ids, signed(int(ids.min()) if n else 0, int(ids.max()) if n else 0))
        )
    arrays += [
        ("vertices.owner", owner, "<u1"),
        ("vertices.priority", priority, unsigned(int(priority.max()) if n else 0)),
        ("edges.offsets", game.offsets, unsigned(m)),
        ("edges.target", game.targets, unsigned(max(n - 1, 0))),
        ("winning_regions.cooperative", _bits(pair.cooperative), "<u1"),
        ("winning_regions.zero_sum", _bits(pair.robot_wins), "<u1"),
    ]
    sizes = np.array([len(c) for c in pair.conditions], dtype=np.int64)
    offsets = np.zeros(len(sizes) + 1, dtype=np.int64)
    np.cumsum(sizes, out=offsets[1:])
    members = (np.concatenate([np.asarray(c, dtype=np.int64) for c in pair.conditions])
               if pair.conditions else np.zeros(0, dtype=np.int64))
    arrays += [
        ("condition_sets.offsets", offsets, unsigned(int(offsets[-1]))),
        ("condition_sets.vertices", members, unsigned(max(n - 1, 0))),
    ]
    for who, t in (("robot", robot_t), ("human", human_t)):
        groups = sorted(t.live_groups, key=lambda g: (g.condition, g.edges))
        g_sizes = np.array([len(g.edges) for g in groups], dtype=np.int64)
        g_offsets = np.zeros(len(groups) + 1, dtype=np.int64)
        np.cumsum(g_sizes, out=g_offsets[1:])
        g_edges = (np.concatenate([np.asarray(g.edges, dtype=np.int64) for g in groups])
                   if groups else np.zeros(0, dtype=np.int64))
        arrays += [
            (f"templates.{who}.unsafe", _edge_mask(t.unsafe, m), "<u1"),
            (f"templates.{who}.co_live", _edge_mask(t.co_live, m), "<u1"),
            (f"templates.{who}.live_groups.condition",
             np.array([g.condition for g in groups], dtype=np.int64),
             unsigned(max(len(pair.conditions) - 1, 0))),
            (f"templates.{who}.live_groups.offsets", g_offsets, unsigned(int(g_offsets[-1]))),
            (f"templates.{who}.live_groups.edges", g_edges, unsigned(max(m - 1, 0))),
        ]
    header: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "encoding": BINARY_ENCODING,
        "source": dict(source),
        "objective": objective,
        "propositions": list(domain.propositions) if domain else [],
        "counts": {"vertices": n, "edges": m,
                   "states": int(len(domain.state_owner)) if domain else None},
        "actions": list(domain.actions) if domain else None,
        "atoms": list(domain.atoms) if domain else None,
        "vertex_names": list(game.names) if game.names is not None else None,
        "automaton": _automaton_doc(automaton) if automaton is not None else None,
        "initial_vertex": int(ids[game.initial]) if n else None,
        "status": {
            "cooperative_win": bool(n and pair.cooperative[game.initial]),
            "wins_alone": bool(n and pair.robot_wins[game.initial]),
        },
        "stats": dict(stats or {}),
    }
    if domain is not None:
        n_states = len(domain.state_owner)
        n_q = automaton.n_states if automaton is not None else 1
        if domain.vertex_state is not None and domain.vertex_automaton_state is not None:
            # Absent: vertex v is (state v, the automaton's initial state).
            arrays += [
                ("vertices.state", domain.vertex_state, unsigned(max(n_states - 1, 0))),
                ("vertices.automaton_state", domain.vertex_automaton_state,
                 unsigned(max(n_q - 1, 0))),
            ]
        arrays += [
            ("edges.action", domain.edge_action, unsigned(max(len(domain.actions) - 1, 0))),
            ("states.atoms", domain.state_atoms, "<u1"),
            ("states.owner", domain.state_owner, "<u1"),
            ("states.label", domain.state_label,
             unsigned((1 << len(domain.propositions)) - 1)),
        ]
    if timings is not None:
        header["timings"] = {k: round(float(v), 6) for k, v in sorted(timings.items())}
    return header, arrays


def write_templates_binary(path: str, game: ParityGame, pair: TemplatePair,
                           **fields: Any) -> None:
    """Write the binary encoding of the templates (see :func:`templates_arrays`)."""
    header, arrays = templates_arrays(game, pair, **fields)
    write_array_file(path, header, arrays)


def binary_path(path: str) -> bool:
    """Whether an output name asks for the binary encoding (the ``.bin`` extension)."""
    return path.lower().endswith(".bin")


def dumps(doc: Mapping[str, Any]) -> str:
    """Serialise compactly and deterministically (sorted keys, one trailing newline)."""
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False) + "\n"


def write_atomic(path: str, text: str) -> None:
    """Write ``text`` to ``path`` (``-``: stdout) with :func:`hrli.fileio.write_text_atomic`.

    A failure midway never leaves a half-written output file behind; devices,
    FIFOs and symbolic links are honoured (docs/cli.md, "Output paths").
    """
    write_text_atomic(path, text)


def game_to_hoa(game: ParityGame, name: str = "hrli game") -> str:
    """The game as a HOA v1 automaton with ``spot-state-player`` (1 = robot).

    Priorities are vertex-based in hrli and transition-based in HOA: each
    vertex's priority goes on all its out-edges, with acceptance
    ``parity max even``.  Labels are all ``t`` (a game graph has no letters).
    Read back by :func:`hrli.compiler.hoa.read_hoa_game`, by Spot
    (``spot.automaton``) and by CoSMo/PeSTel's HOA front ends.
    """
    max_p = int(game.priority.max()) if game.n else 0
    n_colors = max_p + 1
    acc = _parity_max_even(n_colors)
    players = " ".join("1" if int(o) == 0 else "0" for o in game.owner)
    out = [
        "HOA: v1",
        f'name: "{name}"',
        f"States: {game.n}",
        f"Start: {game.initial}",
        "AP: 0",
        f"acc-name: parity max even {n_colors}",
        f"Acceptance: {n_colors} {acc}",
        "properties: trans-labels explicit-labels trans-acc colored",
        f"spot-state-player: {players}",
        "--BODY--",
    ]
    for v in range(game.n):
        label = f' "{game.names[v]}"' if game.names is not None and game.names[v] else ""
        out.append(f"State: {v}{label}")
        p = int(game.priority[v])
        for t in game.successors(v):
            out.append(f"[t] {int(t)} {{{p}}}")
    out.append("--END--")
    return "\n".join(out) + "\n"


def _parity_max_even(n: int) -> str:
    """HOA acceptance formula of ``parity max even n`` (HOA format §4, Spot's printer)."""
    if n == 0:
        return "t"
    formula = ""
    for i in range(n):
        term = f"Inf({i})" if i % 2 == 0 else f"Fin({i})"
        if not formula:
            formula = term
        elif i % 2 == 0:
            formula = f"{term} | ({formula})"
        else:
            formula = f"{term} & ({formula})"
    return formula
