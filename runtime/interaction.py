"""One interaction, recorded: the controller plus what a run logs about each move.

:class:`Interaction` is the loop shared by ``hrli simulate``, ``hrli
experiment`` and ``hrli play``: a :class:`~hrli.runtime.controller.Controller`
on the robot's file makes the robot's moves and watches the human; the
human's own file (``objective: human``, the same state graph), when there
is one, is tracked alongside so that the human's goals can be read; and
every move becomes one :class:`~hrli.runtime.events.StepEvent`.  Who picks
the human's move (a simulated human, a click) is the caller's business.

The two files talk through action names only, as a robot and a person
would: a move is looked up in the other file by its name before anything
changes, and the domain states both files reach are checked to agree after
every move.

What counts as a goal or a delivered soup is domain knowledge, so it comes
in as data (:class:`GoalSpec`, :class:`SoupSpec`).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from hrli.errors import HrliError
from hrli.runtime.controller import Controller, Move
from hrli.runtime.events import StepEvent
from hrli.runtime.templates import Templates
from hrli.runtime.tracker import ActionNotAvailable, Tracker


# ------------------------------------------------------------------ domain readings
@dataclass(frozen=True)
class GoalSpec:
    """When a reached vertex counts as a *goal* of a task.

    ``kind="accepting"``: the vertex's priority (that of the automaton
    transition reading the state's label) is the automaton's largest
    priority and even.  For a Büchi task ``G F φ`` translated to a colored
    parity-max-even automaton these are exactly the states where φ holds.
    ``kind="label"``: all of ``propositions`` are true in the state's label.
    """

    kind: str = "accepting"
    propositions: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in ("accepting", "label"):
            raise ValueError(f"GoalSpec.kind must be 'accepting' or 'label', not {self.kind!r}")

    def reader(self, t: Templates) -> Callable[[int], bool]:
        """A test ``vertex position -> is a goal`` on the file ``t``."""
        if self.kind == "label":
            missing = [p for p in self.propositions if p not in t.propositions]
            if missing:
                raise HrliError(
                    f"goal proposition {missing[0]!r} is not a proposition of "
                    f"{t.path or 'the file'} (it has: {', '.join(t.propositions) or 'none'})"
                )
            bits = sum(1 << t.propositions.index(p) for p in self.propositions)
            labels = t.state_label or ()
            return lambda v: (g := int(t.vertex_state[v])) >= 0 and labels[g] & bits == bits
        top = t.max_automaton_priority
        if top is None:
            top = int(t.priority.max()) if t.n_vertices else 0
        if top % 2:
            return lambda v: False
        return lambda v: int(t.priority[v]) == top


#: the default goal: a visit to the automaton's largest even priority
ACCEPTING = GoalSpec()


@dataclass(frozen=True)
class Recipe:
    """A soup recipe of Table I: ``op`` in ``==``, ``>=``, ``<=`` and a number of onions."""

    op: str
    onions: int

    def __post_init__(self) -> None:
        if self.op not in ("==", ">=", "<="):
            raise ValueError(f"recipe op must be ==, >= or <=, not {self.op!r}")

    def accepts(self, k: int) -> bool:
        if self.op == "==":
            return k == self.onions
        if self.op == ">=":
            return k >= self.onions
        return k <= self.onions

    def __str__(self) -> str:
        return ("=" if self.op == "==" else self.op.replace(">=", "≥").replace("<=", "≤")) + str(
            self.onions
        )


@dataclass(frozen=True)
class SoupSpec:
    """How a delivered soup shows in a state, and the recipes it is judged by.

    A delivery is an atom ``(predicate obj)``: the Overcooked model records
    the last delivered soup as ``(delivered oK)``, true exactly in the state
    right after a delivery; ``number`` extracts K from the object name.
    Without a recipe for a player, a soup meets that player's task when the
    delivering move reaches a goal of its task (:class:`GoalSpec`), which for
    the tasks ``G F (delivered(oK) | …)`` is the same judgement read from the
    templates instead of written down twice.
    """

    robot: Recipe | None = None
    human: Recipe | None = None
    predicate: str = "delivered"
    number: str = r"o(\d+)"

    def read(self, atoms: tuple[str, ...] | list[str]) -> int | None:
        """The onions of the soup delivered into the state with ``atoms`` (None: no delivery)."""
        pat = re.compile(r"\(\s*" + re.escape(self.predicate) + r"\s+" + self.number + r"\s*\)")
        for a in atoms:
            m = pat.fullmatch(a)
            if m:
                return int(m.group(1))
        return None


# ------------------------------------------------------------------ the loop
def check_same_game(rt: Templates, ht: Templates) -> None:
    """The robot's and the human's files must be built on one state graph."""
    if rt.objective != "robot":
        raise HrliError(f"{rt.path or 'the robot file'}: the robot's file must have objective "
                        "'robot'")
    if ht.objective != "human":
        raise HrliError(f"{ht.path or 'the human file'}: the human's file must have objective "
                        "'human'")
    if (rt.state_atoms is None) != (ht.state_atoms is None) or (
        rt.state_atoms is not None
        and ht.state_atoms is not None
        and len(rt.state_atoms) != len(ht.state_atoms)
    ):
        raise HrliError("the robot's and the human's files are not built on the same state graph")
    if int(rt.vertex_state[rt.initial]) != int(ht.vertex_state[ht.initial]):
        raise HrliError("the robot's and the human's files start in different domain states")
    if int(rt.owner[rt.initial]) != int(ht.owner[ht.initial]):
        raise HrliError("the robot's and the human's files disagree on who moves first")


def edge_for(t: Templates, v: int, other: Templates, edge: int) -> int:
    """The edge of ``t`` at vertex ``v`` that is the move ``edge`` of ``other`` (by its name)."""
    action = other.action[edge]
    if action is not None:
        e = t.find_edge(v, action)
    else:  # bare games: the same graph, so edges are named by their target id
        tid = int(other.vertex_id[other.target[edge]])
        hits = [int(x) for x in t.out_edges(v) if int(t.vertex_id[t.target[x]]) == tid]
        e = hits[0] if hits else None
    if e is None:
        raise ActionNotAvailable(
            f"{other.edge_name(edge)!r} is a move in {other.path or 'one file'} but not at "
            f"vertex {int(t.vertex_id[v])} of {t.path or 'the other'} (the files are not "
            "built on the same state graph)"
        )
    return e


class Interaction:
    """A :class:`Controller` on the robot's file, the human's file alongside, and the events.

    ``controller`` makes the robot's moves and watches the human's;
    ``human`` (optional) is the human's own file.  Goals are read with
    ``robot_goal``/``human_goal`` (on the human's file when there is one; a
    ``label`` goal is read on the robot's file otherwise), deliveries with
    ``soup``.  ``log_atoms`` puts each reached state's atoms into its event.
    """

    def __init__(
        self,
        controller: Controller,
        human: Templates | None = None,
        *,
        soup: SoupSpec | None = None,
        robot_goal: GoalSpec = ACCEPTING,
        human_goal: GoalSpec = ACCEPTING,
        log_atoms: bool = False,
    ) -> None:
        rt = controller.templates
        if human is not None:
            check_same_game(rt, human)
        self.controller = controller
        self.robot_file = rt
        self.human_file = human
        self.soup = soup
        self.log_atoms = log_atoms
        self._robot_goal = robot_goal.reader(rt)
        self._human_goal: Callable[[int], bool] | None = None
        if human is not None:
            self._human_goal = human_goal.reader(human)
        elif human_goal.kind == "label":
            self._human_goal = human_goal.reader(rt)
        self.htracker = Tracker(human) if human is not None else None
        self.events: list[StepEvent] = []

    # ------------------------------------------------------------ queries
    @property
    def human_vertex(self) -> int:
        """The current vertex in the human's file (in the robot's without one)."""
        return self.htracker.vertex if self.htracker is not None else self.controller.vertex

    def robot_goal_now(self) -> bool:
        return bool(self._robot_goal(self.controller.vertex))

    def human_goal_now(self) -> bool | None:
        """Is the current vertex a goal of the human's task? None: no human task is known."""
        if self._human_goal is None:
            return None
        return bool(self._human_goal(self.human_vertex))

    # ------------------------------------------------------------ moves
    def robot(self) -> StepEvent:
        """The robot's move (:meth:`Controller.robot_move`), recorded."""
        return self._record(self.controller.robot_move(), None)

    def human(self, action: str) -> StepEvent:
        """The human takes ``action`` (a PDDL name), recorded; raises like Controller.human."""
        ctrl = self.controller
        edge = ctrl.find(action) if ctrl.turn == "human" and isinstance(action, str) else None
        if edge is None:
            ctrl.human(action)  # raises, naming the available actions
            raise AssertionError("Controller.human accepted a move Controller.find did not")
        return self.take(edge)

    def human_edge(self, edge: int, *, complied: bool | None = None, tier: int = 1) -> StepEvent:
        """The human's move along ``edge`` of its own file (the robot's without one)."""
        rt, ht = self.robot_file, self.human_file
        if ht is not None:
            edge = edge_for(rt, self.controller.vertex, ht, edge)
        return self.take(edge, tier=tier, complied=complied)

    def take(self, edge: int, *, tier: int = 1, complied: bool | None = None) -> StepEvent:
        """Move along ``edge`` of the robot's file for the player to move; returns the event.

        ``complied`` overrides the controller's reading (whether the move
        did what the feedback asked): a simulated human knows whether it
        chose to heed.  Nothing changes if the move is not one of both files.
        """
        if self.htracker is not None and self.human_file is not None:
            # look the move up in the human's file first, so a mismatch changes nothing
            edge_for(self.human_file, self.htracker.vertex, self.robot_file, edge)
        return self._record(self.controller.step_edge(edge, tier=tier), complied)

    def _record(self, move: Move, complied: bool | None) -> StepEvent:
        if self.htracker is not None and self.human_file is not None:
            he = edge_for(self.human_file, self.htracker.vertex, self.robot_file, move.edge)
            self.htracker.step_edge(he)
            if self.htracker.state != move.next_state:
                raise HrliError(
                    f"step {move.step}: the robot's file reaches state {move.next_state}, the "
                    f"human's {self.htracker.state} (the files are not built on the same "
                    "state graph)"
                )
        event = self._event(move, complied if complied is not None else move.complied)
        self.events.append(event)
        return event

    def _event(self, move: Move, complied: bool | None) -> StepEvent:
        rt = self.robot_file
        g2 = move.next_state
        atoms = rt.atoms(g2) if g2 is not None else ()
        robot_goal = bool(self._robot_goal(move.target))
        human_goal = self.human_goal_now() or False
        onions = self.soup.read(atoms) if self.soup is not None else None
        s_robot = s_human = None
        if self.soup is not None and onions is not None:
            r, h = self.soup.robot, self.soup.human
            s_robot = r.accepts(onions) if r is not None else robot_goal
            s_human = h.accepts(onions) if h is not None else human_goal
        fb = move.feedback.record if move.feedback is not None else None
        return StepEvent(
            step=move.step,
            mover=move.player,
            vertex=int(rt.vertex_id[move.vertex]),
            state=move.state,
            action=rt.action[move.edge],
            edge=move.edge,
            next_state=g2,
            alpha=move.alpha,
            frequency=round(move.frequency, 6),
            feedback_on=move.feedback_on,
            feedback=fb.messages if fb is not None else (),
            requested=fb.requested if fb is not None else (),
            prohibited=fb.prohibited if fb is not None else (),
            unsafe=fb.unsafe if fb is not None else (),
            complied=complied,
            violations=tuple(x.to_json() for x in move.violations),
            tier=move.tier,
            robot_goal=robot_goal,
            human_goal=human_goal,
            soup=onions,
            soup_robot=s_robot,
            soup_human=s_human,
            atoms=tuple(atoms) if self.log_atoms else None,
        )
