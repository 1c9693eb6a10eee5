"""A symbolic templates file seen as a :class:`~hrli.runtime.templates.Templates`.

The controller, tracker, robot and feedback monitor work on vertex and edge
*positions*.  A symbolic file has no enumerated vertices (there may be
billions), so this view numbers them as play discovers them: the initial
vertex is 0, and the first time a vertex's out-edges are asked for, its
enabled moves become edges (ids in discovery order, moves in the file's
action order) and their successors vertices.  Every per-vertex or per-edge
array of ``Templates`` is a lazy sequence here that evaluates the file's
BDDs (:class:`~hrli.runtime.symbolic_templates.SymbolicTemplates`) on first
access and caches the answer.  Positions are therefore those of one run of
play, not of a file; everything the runtime shows by name (actions, atoms)
is the same as with an explicit file.

What cannot be had lazily is refused with a :class:`TemplateFileError`:
``n_vertices`` (the non-adaptive robot draws one number per vertex in
advance) and the full edge or source lists of a live group.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from hrli.errors import TemplateFileError
from hrli.runtime.symbolic_templates import SymbolicTemplates, Vertex
from hrli.runtime.templates import PlayerTemplate, Templates, action_words


class _Lazy:
    """``seq[i]`` computed by ``f(i)`` once, then cached."""

    def __init__(self, f: Callable[[int], Any]) -> None:
        self._f = f
        self._cache: dict[int, Any] = {}

    def __getitem__(self, i: Any) -> Any:
        i = int(i)
        if i not in self._cache:
            self._cache[i] = self._f(i)
        return self._cache[i]


class _Condition(_Lazy):
    """A live group's condition set: ``members[v]``; never empty by construction."""

    def __init__(self, f: Callable[[int], bool], top_priority: int) -> None:
        super().__init__(f)
        self.top_priority = top_priority

    def any(self) -> bool:
        return True


class _Priority(_Lazy):
    """Vertex priorities; indexed by a condition set, the set's largest priority."""

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, _Condition):
            return np.array([i.top_priority])
        return super().__getitem__(i)


class _LazyMap(Mapping[int, Any]):
    """A mapping computed per key (``get`` is what the runtime uses)."""

    def __init__(self, f: Callable[[int], Any]) -> None:
        self._lazy = _Lazy(f)

    def __getitem__(self, key: int) -> Any:
        value = self._lazy[key]
        if not value:
            raise KeyError(key)
        return value

    def __iter__(self) -> Iterator[int]:
        raise TemplateFileError("a symbolic file's vertices and edges are not enumerated")

    def __len__(self) -> int:
        raise TemplateFileError("a symbolic file's vertices and edges are not enumerated")


class _EdgeSet:
    """``edge in group``, evaluated per edge."""

    def __init__(self, f: Callable[[int], bool]) -> None:
        self._lazy = _Lazy(f)

    def __contains__(self, edge: object) -> bool:
        return isinstance(edge, (int, np.integer)) and bool(self._lazy[int(edge)])


class _Group:
    """A live group of a symbolic template, with the queries the runtime makes."""

    def __init__(self, index: int, condition: int, at_source: _LazyMap,
                 edge_set: _EdgeSet) -> None:
        self.index = index
        self.condition = condition  # each group has its own condition set
        self.at_source = at_source
        self.edge_set = edge_set

    @property
    def edges(self) -> tuple[int, ...]:
        raise TemplateFileError("a symbolic live group's edges are not enumerated")

    @property
    def sources(self) -> tuple[int, ...]:
        raise TemplateFileError("a symbolic live group's sources are not enumerated")


class SymbolicView(Templates):
    """The lazily enumerated game of a symbolic file (see the module docstring)."""

    def __init__(self, st: SymbolicTemplates) -> None:  # noqa: PLR0915 - one table of fields
        self._st = st
        self._vertices: list[Vertex] = []
        self._pos: dict[Vertex, int] = {}
        self._states: list[Vertex] = []
        self._state_pos: dict[Vertex, int] = {}
        self._out: dict[int, list[int]] = {}
        self._source: list[int] = []
        self._target: list[int] = []
        self._move: list[int] = []
        self._action: list[str] = []
        self._state_part = [i for i in range(len(st.variables)) if i not in st.automaton_bits]
        self._at_vertex: dict[tuple[int, int], bool] = {}  # (source-set node, vertex) -> holds
        set_ = object.__setattr__
        set_(self, "path", st.path)
        set_(self, "objective", st.objective)
        set_(self, "propositions", st.propositions)
        set_(self, "initial", self._vertex(st.initial))
        set_(self, "vertex_id", _Lazy(lambda v: v))
        # player 0 holds the objective: the robot, or the human in a human-objective file
        flipped = st.objective == "human"
        set_(self, "owner", _Lazy(
            lambda v: int((st.turn(self._vertices[v]) == "human") != flipped)))
        set_(self, "priority", _Priority(lambda v: st.priority(self._vertices[v])))
        set_(self, "vertex_state", _Lazy(lambda v: self._state(self._vertices[v])))
        set_(self, "vertex_automaton_state",
             _Lazy(lambda v: st.automaton_state(self._vertices[v])))
        set_(self, "vertex_name", _Lazy(lambda v: None))
        set_(self, "source", self._source)
        set_(self, "target", self._target)
        set_(self, "action", self._action)
        set_(self, "cooperative", _Lazy(lambda v: st.cooperative(self._vertices[v])))
        set_(self, "zero_sum", _Lazy(lambda v: st.zero_sum(self._vertices[v])))
        # the objective's player is the file's "robot"; Π_r and Π_h by player name
        set_(self, "robot", self._player_template("robot"))
        set_(self, "human", self._player_template("human"))
        conditions: list[_Condition] = []
        for player in ("robot", "human"):
            t = st.template(player)
            for i, (node, _) in enumerate(t.live_groups):
                conditions.append(_Condition(self._holds_at(node),
                                             t.condition_priority[i] if t.condition_priority
                                             else -1))
        set_(self, "condition_sets", tuple(conditions))
        set_(self, "state_atoms", None)
        set_(self, "state_owner", None)
        set_(self, "state_label", None)
        set_(self, "automaton_propositions", st.automaton_propositions)
        set_(self, "automaton_initial", st.automaton_initial)
        set_(self, "automaton_states", st.automaton_states)
        set_(self, "transitions", st.transitions)
        set_(self, "label_bits", st.label_bits)
        set_(self, "max_automaton_priority",
             max((p for _, p in st.transitions.values()), default=None))
        set_(self, "status", {})
        set_(self, "raw_stats", {})
        set_(self, "_vertex_of", {})
        set_(self, "digest", None)

    # --------------------------------------------------------------- numbering
    def _vertex(self, x: Vertex) -> int:
        found = self._pos.get(x)
        if found is None:
            found = len(self._vertices)
            self._pos[x] = found
            self._vertices.append(x)
        return found

    def _state(self, x: Vertex) -> int:
        key = tuple(x[i] for i in self._state_part)
        found = self._state_pos.get(key)
        if found is None:
            found = len(self._states)
            self._state_pos[key] = found
            self._states.append(x)
        return found

    def _expand(self, v: int) -> list[int]:
        edges = self._out.get(v)
        if edges is None:
            x = self._vertices[v]
            edges = []
            for k in self._st.enabled(x):
                edges.append(len(self._source))
                self._source.append(v)
                self._move.append(k)
                self._action.append(self._st.actions[k])
                self._target.append(self._vertex(self._st.successor(x, k)))
            self._out[v] = edges
        return edges

    def _holds_at(self, node: int) -> Callable[[int], bool]:
        return lambda v: self._st.holds(node, self._vertices[v])

    def _edge_holds(self, nodes: tuple[int, ...], e: int, sources: int = 1) -> bool:
        """Whether edge ``e`` is in the set given by ``nodes`` (one BDD per move).

        ``sources`` is the BDD of the set's source vertices: one walk per vertex decides it
        (cached), and where it is false no edge there needs its own walk.
        """
        v = self._source[e]
        if sources != 1 and not self._vertex_in(sources, v):
            return False
        return self._st.holds(nodes[self._move[e]], self._vertices[v])

    def _vertex_in(self, node: int, v: int) -> bool:
        """Whether vertex ``v`` is in the BDD ``node`` (cached per node and vertex)."""
        key = (node, v)
        here = self._at_vertex.get(key)
        if here is None:
            here = self._at_vertex[key] = self._st.holds(node, self._vertices[v])
        return here

    def _player_template(self, player: str) -> PlayerTemplate:
        t = self._st.template(player)
        # condition_sets holds the robot's groups' conditions, then the human's
        offset = 0 if player == "robot" else len(self._st.robot.live_groups)
        local: list[_Group] = []
        for j, (_, per_move) in enumerate(t.live_groups):
            src = t.group_sources[j] if t.group_sources else 1

            def at(v: int, per_move: tuple[int, ...] = per_move,
                   src: int = src) -> tuple[int, ...]:
                if src != 1 and not self._vertex_in(src, v):
                    return ()
                return tuple(e for e in self._expand(v) if self._edge_holds(per_move, e))

            def member(e: int, per_move: tuple[int, ...] = per_move, src: int = src) -> bool:
                return self._edge_holds(per_move, e, src)

            local.append(_Group(j, offset + j, _LazyMap(at), _EdgeSet(member)))

        def groups_at(v: int) -> tuple[int, ...]:
            return tuple(j for j, g in enumerate(local) if g.at_source.get(v))

        def groups_of_edge(e: int) -> tuple[int, ...]:
            return tuple(j for j, g in enumerate(local) if e in g.edge_set)

        tpl = object.__new__(PlayerTemplate)
        object.__setattr__(tpl, "player", player)
        object.__setattr__(tpl, "unsafe", _Lazy(
            lambda e: self._edge_holds(t.unsafe, e, t.unsafe_sources)))
        object.__setattr__(tpl, "co_live", _Lazy(
            lambda e: self._edge_holds(t.co_live, e, t.co_live_sources)))
        object.__setattr__(tpl, "live_groups", tuple(local))
        object.__setattr__(tpl, "groups_at", _LazyMap(groups_at))
        object.__setattr__(tpl, "groups_of_edge", _LazyMap(groups_of_edge))
        return tpl

    # --------------------------------------------------------------- queries
    @property
    def n_vertices(self) -> int:
        """Not available: a symbolic file's vertices are not enumerated (raises
        :class:`TemplateFileError`).
        """
        raise TemplateFileError(
            f"{self.path or 'the symbolic templates'}: the vertices of a symbolic file are not "
            "enumerated (the non-adaptive robot needs them; use adaptive=True)"
        )

    @property
    def n_edges(self) -> int:
        """Number of edges enumerated so far."""
        return len(self._source)

    def out_edges(self, v: int) -> Any:
        """The edges leaving vertex ``v``, enumerated on first use."""
        return np.asarray(self._expand(int(v)), dtype=np.int64)

    def vertex_of(self, state: int, automaton_state: int) -> int | None:
        """The vertex of (``state``, ``automaton_state``), enumerated if new; ``None`` if it is not
        in the game.
        """
        x = list(self._states[state])
        for j, p in enumerate(self._st.automaton_bits):
            x[p] = bool((automaton_state >> j) & 1)
        key = tuple(x)
        if key in self._pos:
            return self._pos[key]
        return self._vertex(key) if self._st.is_vertex(key) else None

    def position(self, vertex_id: int) -> int:
        """The position of vertex id ``vertex_id`` (ids are positions here)."""
        if not 0 <= vertex_id < len(self._vertices):
            raise TemplateFileError(f"no vertex with id {vertex_id}")
        return vertex_id

    def atoms(self, state: int) -> tuple[str, ...]:
        """The true ground atoms of enumerated state ``state``."""
        return self._st.atoms(self._states[state])

    def label_names(self, state: int) -> tuple[str, ...]:
        """The propositions true in enumerated state ``state``."""
        return self._st.label_names(self._states[state])

    def valuation(self, state: int) -> int:
        """The valuation of the automaton's propositions in state ``state`` (bit *i*: proposition
        *i*).
        """
        names = set(self.label_names(state))
        return sum(1 << i for i, p in enumerate(self.automaton_propositions or ()) if p in names)

    def edge_name(self, edge: int) -> str:
        """The action of edge ``edge``, without parentheses."""
        return action_words(self._action[edge])

    def find_edge(self, v: int, action: str) -> int | None:
        """The edge out of ``v`` whose action is ``action``, or ``None``."""
        want = action_words(action)
        for e in self._expand(int(v)):
            if action_words(self._action[e]) == want:
                return e
        return None
