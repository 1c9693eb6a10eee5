"""Track the current game vertex from observed actions and domain states.

A product vertex ``(g, q)`` means "domain state g, automaton in q before
reading L(g)" (docs/architecture.md §5, format page).  When the player to move at
``(g, q)`` takes a domain action ``g -> g'``, the game moves to
``(g', δ(q, L(g)))``: the automaton advances on the label of the *current*
state.  The tracker follows that rule itself, from the automaton's
transition table, and checks it against the edge the file lists for the
action, so that a runtime never silently drifts away from the game.
"""

from __future__ import annotations

from dataclasses import dataclass

from hrli.errors import HrliError, TemplateFileError
from hrli.runtime.templates import Templates, action_words


class ActionNotAvailable(HrliError):
    """An observed action is not an out-edge of the current vertex."""


@dataclass
class Step:
    """One tracked move: the edge taken and the vertices it joins (positions)."""

    edge: int
    source: int
    target: int
    action: str | None


class Tracker:
    """The current vertex of one templates file, advanced move by move."""

    def __init__(self, templates: Templates, vertex: int | None = None) -> None:
        self.t = templates
        self.vertex = templates.initial if vertex is None else vertex
        self.history: list[int] = [self.vertex]

    # ------------------------------------------------------------- observers
    @property
    def owner(self) -> int:
        """The player to move: 0 the robot, 1 the human."""
        return int(self.t.owner[self.vertex])

    @property
    def state(self) -> int | None:
        """The domain state of the current vertex (``None`` in a bare game)."""
        g = int(self.t.vertex_state[self.vertex])
        return None if g < 0 else g

    @property
    def automaton_state(self) -> int | None:
        """The automaton state of the current vertex (``None`` in a bare game)."""
        q = int(self.t.vertex_automaton_state[self.vertex])
        return None if q < 0 else q

    def available(self) -> list[str]:
        """Names (without parentheses) of the actions available at the current vertex."""
        return [self.t.edge_name(int(e)) for e in self.t.out_edges(self.vertex)]

    # --------------------------------------------------------------- advance
    def locate(self, state: int, automaton_state: int) -> int:
        """Jump to the vertex of a product pair (e.g. to start from an observed state)."""
        v = self.t.vertex_of(state, automaton_state)
        if v is None:
            raise ActionNotAvailable(
                f"no game vertex for domain state {state} with automaton state "
                f"{automaton_state} (not reachable in this game)"
            )
        self.vertex = v
        self.history.append(v)
        return v

    def step_edge(self, edge: int) -> Step:
        """Take edge ``edge`` (an id of the file) from the current vertex."""
        t = self.t
        if not 0 <= edge < t.n_edges or int(t.source[edge]) != self.vertex:
            raise ActionNotAvailable(
                f"edge {edge} does not leave the current vertex "
                f"{int(t.vertex_id[self.vertex])}"
            )
        target = int(t.target[edge])
        self._check_product_successor(edge, target)
        step = Step(edge, self.vertex, target, t.action[edge])
        self.vertex = target
        self.history.append(target)
        return step

    def step(self, action: str, next_state: int | None = None) -> Step:
        """Take the action named ``action`` (PDDL, with or without parentheses).

        ``next_state``, when given, is the domain state observed after the
        move; it must be the target's state.
        """
        edge = self.t.find_edge(self.vertex, action)
        if edge is None:
            avail = ", ".join(self.available()) or "none"
            raise ActionNotAvailable(
                f"action {action_words(action)!r} is not available at vertex "
                f"{int(self.t.vertex_id[self.vertex])} (state {self.state}); "
                f"available: {avail}"
            )
        if next_state is not None:
            g2 = int(self.t.vertex_state[int(self.t.target[edge])])
            if g2 != next_state:
                raise ActionNotAvailable(
                    f"action {action_words(action)!r} leads to state {g2}, "
                    f"but state {next_state} was observed"
                )
        return self.step_edge(edge)

    def observe_state(self, next_state: int) -> Step:
        """Advance on an observed domain state alone (no action name seen).

        All out-edges into ``next_state`` reach the same vertex (the product
        successor is (g', δ(q, L(g))) whichever action led there), so the
        vertex is determined; the edge with the lowest id stands for the move.
        """
        t = self.t
        hits = [int(e) for e in t.out_edges(self.vertex)
                if int(t.vertex_state[t.target[e]]) == next_state]
        if not hits:
            raise ActionNotAvailable(
                f"state {next_state} is not reachable in one move from state {self.state} "
                f"(vertex {int(t.vertex_id[self.vertex])})"
            )
        return self.step_edge(hits[0])

    def _check_product_successor(self, edge: int, target: int) -> None:
        """The file's edge must agree with the product rule (g', δ(q, L(g)))."""
        t = self.t
        g = self.state
        q = self.automaton_state
        if g is None or q is None or not t.transitions:
            return
        q2, _ = t.delta(q, g)
        if int(t.vertex_automaton_state[target]) != q2:
            raise TemplateFileError(
                f"edge {edge}: the automaton moves from {q} to {q2} on the label of "
                f"state {g}, but the edge's target has automaton state "
                f"{int(t.vertex_automaton_state[target])}"
            )
