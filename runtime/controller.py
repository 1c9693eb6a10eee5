"""The interaction loop of Section IV-C as one object: :class:`Controller`.

A :class:`Controller` holds the robot's templates file (``objective:
robot``), the current game vertex, the adaptive robot (paper, Section IV-C,
*Adaptation*: a seeded uniform choice among the actions Π_r enables) and
the feedback monitor (Section IV-C, *Feedback Mechanism*: unsafe actions of
Π_h always named; co-live and live-group requests while the human's
violation frequency exceeds α).  It speaks PDDL action names, as a robot and
a person would: ``"(place-red c22)"``.  It is what ``hrli simulate``,
``hrli play``, ``hrli experiment`` and the bridges in ``hrli.envs`` drive;
docs/runtime.md, "The controller", is its specification.

    >>> ctrl = Controller(load_templates("gridworld.json"), alpha=0.05, seed=1)  # doctest: +SKIP
    >>> while not ctrl.done:                                                     # doctest: +SKIP
    ...     if ctrl.turn == "robot":
    ...         ctrl.robot()
    ...     else:
    ...         print(ctrl.feedback().messages)
    ...         ctrl.human(input(f"{ctrl.available()}? "))

The module imports only the runtime and :mod:`hrli.errors` (it reads the
templates contract and nothing else).
"""

from __future__ import annotations

import os
import random
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

from hrli.errors import suggest
from hrli.runtime.feedback import (
    DEFAULT_LIVE_RULE,
    NO_FEEDBACK,
    Feedback,
    FeedbackMonitor,
    Violation,
)
from hrli.runtime.robot import Robot
from hrli.runtime.templates import HUMAN, PLAYERS, ROBOT, Templates, action_words, load_templates
from hrli.runtime.tracker import ActionNotAvailable, Tracker

__all__ = [
    "Controller", "Move", "NotYourTurn", "TurnFeedback", "Violation", "accepting_priority", "load",
]


def load(source: str | os.PathLike[str] | Mapping[str, Any]) -> Templates:
    """Read and validate a templates file (docs/format.md): a path or a parsed JSON object.

    The same as :func:`hrli.runtime.templates.load_templates`; raises
    :class:`hrli.errors.TemplateFileError` naming the offending key.  A
    symbolic templates file (``hrli compile --backend symbolic``,
    docs/symbolic.md) gives a lazily enumerated view of its game.
    """
    if isinstance(source, (str, os.PathLike)):
        from hrli.runtime.symbolic_templates import is_symbolic_path, load_symbolic_templates

        if is_symbolic_path(source):
            from hrli.runtime.symbolic_view import SymbolicView

            return SymbolicView(load_symbolic_templates(source))
    return load_templates(source)


class NotYourTurn(ActionNotAvailable):
    """A move asked of the player who is not to move (``.human()`` at the robot's turn, or back)."""


@dataclass(frozen=True)
class TurnFeedback:
    """What the robot says at one human turn (paper, Section IV-C, *Feedback Mechanism*).

    ``unsafe`` are the unsafe actions of Π_h available now, named at every
    human turn whatever the frequency; ``requested`` the actions of the
    active live groups of Π_h at this state and ``prohibited`` the actions
    asked not to be taken (the unsafe ones and, while feedback is on, the
    co-live ones), all as PDDL strings ``"(place-red c13)"``.  ``messages``
    are the sentences shown to a person; ``on`` is the monitor's mode at this
    turn (the violation frequency exceeded α after the last human move).
    ``record`` is the monitor's own record of the turn (edge ids and the
    action names without parentheses that the event logs use).  The object
    is true when there is something to say.
    """

    messages: list[str] = field(default_factory=list)
    unsafe: list[str] = field(default_factory=list)
    requested: list[str] = field(default_factory=list)
    prohibited: list[str] = field(default_factory=list)
    on: bool = False
    record: Feedback = field(default=NO_FEEDBACK, repr=False, compare=False)

    def __bool__(self) -> bool:
        return bool(self.messages)


@dataclass(frozen=True)
class Move:
    """One move of the interaction, as :attr:`Controller.history` keeps it.

    ``vertex``/``target`` are positions in the robot's file, ``state``/
    ``next_state`` domain state indices (None in a bare game); ``feedback``
    is what the robot said before a human move (None for a robot move);
    ``violations`` the constraints of Π_h the move broke (Section IV-C: a
    co-live action taken, an active live group skipped, an unsafe action);
    ``frequency``/``feedback_on`` the monitor after the move; ``complied``
    whether a human move followed the feedback it got (None without
    feedback); ``tier`` how the robot chose (1: among Π_r's allowed actions;
    see hrli.runtime.robot for the fallback tiers outside the cooperative
    region).
    """

    step: int
    player: str
    action: str
    edge: int
    vertex: int
    target: int
    state: int | None
    next_state: int | None
    alpha: float
    frequency: float
    feedback_on: bool
    violations: tuple[Violation, ...] = ()
    feedback: TurnFeedback | None = None
    complied: bool | None = None
    tier: int = 1


class _History(Sequence[Move]):
    """A read-only view of the moves so far (no copy per access)."""

    def __init__(self, moves: list[Move]) -> None:
        self._moves = moves

    @overload
    def __getitem__(self, i: int) -> Move: ...
    @overload
    def __getitem__(self, i: slice) -> Sequence[Move]: ...
    def __getitem__(self, i: int | slice) -> Move | Sequence[Move]:
        return self._moves[i]

    def __len__(self) -> int:
        return len(self._moves)

    def __iter__(self) -> Iterator[Move]:
        return iter(self._moves)

    def __repr__(self) -> str:
        return f"<{len(self._moves)} moves>"


def _player(player: str) -> int:
    if player == "robot":
        return ROBOT
    if player == "human":
        return HUMAN
    raise ValueError(f"player must be 'robot' or 'human', not {player!r}")


class Controller:
    """The robot of Section IV-C on one templates file, stepped one move at a time.

    ``robot_templates`` is the robot's file (``objective: robot``), loaded
    (:class:`Templates`) or anything :func:`load` reads.  ``alpha`` is the
    feedback threshold α ∈ [0, 1]; ``seed`` seeds the robot's choices (None:
    a fresh seed, readable afterwards as :attr:`seed`, so a run can be
    repeated).  The monitor's options: ``window`` (violation frequency over
    the last ``window`` human moves; None: since the start), ``live_rule``
    (hrli.runtime.feedback.LIVE_RULES), ``feedback=False`` (a robot that
    never speaks but still counts violations).  The robot's options:
    ``adaptive=False`` (one fixed allowed action per vertex, the paper's
    non-adaptive baseline) and ``progress`` (bias towards live-group actions,
    0 = the paper's uniform choice).  ``max_moves`` makes :attr:`done` true
    after that many moves.  The options stay readable as attributes of the
    same names (``feedback`` as ``feedback_enabled``).

    Moves that are not the mover's, unknown or unavailable raise
    :class:`~hrli.runtime.tracker.ActionNotAvailable` (an ``HrliError``)
    naming the available actions, and change nothing.
    """

    def __init__(
        self,
        robot_templates: Templates | str | os.PathLike[str] | Mapping[str, Any],
        *,
        alpha: float = 0.05,
        seed: int | str | None = None,
        window: int | None = 100,
        live_rule: str = DEFAULT_LIVE_RULE,
        feedback: bool = True,
        adaptive: bool = True,
        progress: float = 0.0,
        max_moves: int | None = None,
    ) -> None:
        t = robot_templates if isinstance(robot_templates, Templates) else load(robot_templates)
        if t.objective != "robot":
            raise ActionNotAvailable(
                f"{t.path or 'the templates'}: the controller needs the robot's file "
                f"(objective 'robot'), not objective {t.objective!r}"
            )
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha must lie in [0, 1], not {alpha}")
        if max_moves is not None and max_moves < 0:
            raise ValueError(f"max_moves must be non-negative, not {max_moves}")
        self.templates = t
        self.seed: int | str = random.SystemRandom().randrange(2**63) if seed is None else seed
        self.max_moves = max_moves
        self.window = window
        self.live_rule = live_rule
        self.feedback_enabled = feedback
        self.adaptive = adaptive
        self.progress = progress
        self._alpha = alpha
        self._top = accepting_priority(t)
        self._sinks = _automaton_sinks(t)
        self._start()

    def _start(self) -> None:
        t = self.templates
        self._tracker = Tracker(t)
        self._robot = Robot(t, self.seed, adaptive=self.adaptive, progress=self.progress)
        self._monitor = FeedbackMonitor(t, self._alpha, window=self.window,
                                        enabled=self.feedback_enabled, live_rule=self.live_rule)
        self._moves: list[Move] = []
        self._history = _History(self._moves)
        self._feedback = TurnFeedback()
        self._enter_turn()

    def reset(self, seed: int | str | None = None) -> None:
        """Start a new interaction from the initial vertex (same seed unless one is given)."""
        if seed is not None:
            self.seed = seed
        self._start()

    def reseed(self, seed: int | str) -> None:
        """Seed the robot's choices anew and go on from the current vertex.

        Unlike :meth:`reset`, the play, its history and the monitor stay: only
        the robot's future choices change (a runtime parameter such as the ROS
        node's ``seed``).  The robot after ``reseed(s)`` chooses as a fresh
        robot seeded with ``s`` would from here.
        """
        self.seed = seed
        self._robot = Robot(self.templates, seed, adaptive=self.adaptive, progress=self.progress)

    # ------------------------------------------------------------------ state
    @property
    def turn(self) -> str:
        """``"robot"`` or ``"human"``: the player to move (the owner of the current vertex)."""
        return PLAYERS[self._tracker.owner]

    @property
    def state(self) -> list[str]:
        """The true ground atoms of the current domain state, as PDDL strings, sorted.

        Derived predicates are included.  Empty for a bare game (no domain).
        """
        g = self._tracker.state
        return list(self.templates.atoms(g)) if g is not None else []

    @property
    def state_index(self) -> int | None:
        """The current domain state's index in the file (``states``), None in a bare game."""
        return self._tracker.state

    @property
    def vertex(self) -> int:
        """The current vertex of the product game, as a position of the file's vertices."""
        return self._tracker.vertex

    @property
    def automaton_state(self) -> int | None:
        """The automaton state q of the current vertex (g, q), before reading L(g)."""
        return self._tracker.automaton_state

    @property
    def priority(self) -> int:
        """The current vertex's priority: that of the automaton transition reading L(g)."""
        return int(self.templates.priority[self._tracker.vertex])

    @property
    def accepting(self) -> bool:
        """Is the current vertex a visit to the task's goal?

        True when its priority is the automaton's largest priority and even
        (for ``G F φ``: exactly the states where φ holds); the task asks for
        such visits again and again.
        """
        return self._top is not None and self.priority == self._top

    @property
    def cooperative(self) -> bool:
        """Is the current vertex in the cooperative region (where the task can still be met)?

        Section IV-B: from here the robot following Π_r wins against every
        human who follows Π_h; outside, no pair of strategies meets the task.
        """
        return bool(self.templates.cooperative[self._tracker.vertex])

    @property
    def outcome(self) -> str | None:
        """``"won"``/``"lost"`` once no continuation can change the task's outcome, else None.

        Lost when the play left the cooperative region; won or lost when the
        automaton reached a state every transition of which loops back with
        one priority (even: won).
        """
        if not self.cooperative:
            return "lost"
        q = self._tracker.automaton_state
        if q is not None and q in self._sinks:
            return "won" if self._sinks[q] % 2 == 0 else "lost"
        return None

    @property
    def done(self) -> bool:
        """True once ``max_moves`` moves were made or the :attr:`outcome` is decided.

        Moves are still accepted afterwards (the game is total).
        """
        if self.max_moves is not None and len(self._moves) >= self.max_moves:
            return True
        return self.outcome is not None

    @property
    def history(self) -> Sequence[Move]:
        """The moves made so far, oldest first (a read-only view)."""
        return self._history

    # ------------------------------------------------------------------ the monitor
    @property
    def alpha(self) -> float:
        """The feedback threshold α (Section IV-C).

        Setting it takes effect at the next human turn: the feedback of a turn
        that has begun is not changed (what was shown is what is recorded).
        """
        return self._alpha

    @alpha.setter
    def alpha(self, value: float) -> None:
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"alpha must lie in [0, 1], not {value}")
        m = self._monitor
        self._alpha = value
        m.alpha = value
        m.on = m.enabled and m.frequency > value

    @property
    def frequency(self) -> float:
        """The human's violation frequency over the last ``window`` human moves (Section IV-C)."""
        return self._monitor.frequency

    @property
    def feedback_on(self) -> bool:
        """The monitor's mode: the frequency exceeds α, so the next human turn gets requests."""
        return self._monitor.on

    @property
    def human_moves(self) -> int:
        """Human moves so far."""
        return self._monitor.human_moves

    @property
    def violating_moves(self) -> int:
        """Human moves with at least one violation of Π_h so far."""
        return self._monitor.violating_moves

    @property
    def monitor(self) -> FeedbackMonitor:
        """The feedback monitor (hrli.runtime.feedback), for its live-group state."""
        return self._monitor

    # ------------------------------------------------------------------ actions
    def _name(self, edge: int) -> str:
        action = self.templates.action[edge]
        return action if action is not None else self.templates.edge_name(edge)

    def _edges(self, player: str | None = None) -> list[int]:
        v = self._tracker.vertex
        if player is not None and _player(player) != self._tracker.owner:
            return []
        return [int(e) for e in self.templates.out_edges(v)]

    def available(self) -> list[str]:
        """Every action of the player to move, in the file's edge order."""
        return [self._name(e) for e in self._edges()]

    def allowed(self, player: str) -> list[str]:
        """The actions ``player``'s template allows here: neither unsafe nor co-live.

        Π_r for ``"robot"``, Π_h for ``"human"`` (Section III-B); empty when
        ``player`` is not to move.  At a robot vertex of the cooperative
        region this is never empty.
        """
        tpl = self.templates.template(player)
        return [self._name(e) for e in self._edges(player) if tpl.allowed(e)]

    def unsafe(self, player: str) -> list[str]:
        """The actions here that are unsafe in ``player``'s template (they leave the region)."""
        tpl = self.templates.template(player)
        return [self._name(e) for e in self._edges(player) if tpl.unsafe[e]]

    def co_live(self, player: str) -> list[str]:
        """The actions here that are co-live in ``player``'s template (taken finitely often)."""
        tpl = self.templates.template(player)
        return [self._name(e) for e in self._edges(player) if tpl.co_live[e]]

    def feedback(self) -> TurnFeedback:
        """What the robot says at this human turn (empty at a robot turn).

        Fixed when the turn begins, so it is the same however often it is asked.
        """
        return self._feedback

    def _enter_turn(self) -> None:
        v = self._tracker.vertex
        if self._tracker.owner != HUMAN:
            self._feedback = TurnFeedback(on=self._monitor.on)
            return
        fb = self._monitor.advise(v)
        hu = self.templates.human
        self._feedback = TurnFeedback(
            messages=list(fb.messages),
            unsafe=[self._name(e) for e in fb.prohibited_edges if hu.unsafe[e]],
            requested=[self._name(e) for e in fb.requested_edges],
            prohibited=[self._name(e) for e in fb.prohibited_edges],
            on=self._monitor.on,
            record=fb,
        )

    def find(self, action: str) -> int | None:
        """The edge of ``action`` at the current vertex (PDDL, with or without parentheses)."""
        t = self.templates
        v = self._tracker.vertex
        edge = t.find_edge(v, action)
        if edge is None and isinstance(action, str):
            want = action_words(action)  # a bare game names its edges "move to vertex N"
            edge = next((int(e) for e in t.out_edges(v) if t.edge_name(int(e)) == want), None)
        return edge

    def _refuse(self, action: str) -> ActionNotAvailable:
        avail = self.available()
        hint = None
        if isinstance(action, str):
            hint = suggest(action_words(action), [action_words(a) for a in avail])
        g = self._tracker.state
        vid = int(self.templates.vertex_id[self.vertex])
        where = f"state {g}" if g is not None else f"vertex {vid}"
        msg = (f"{action!r} is not an action of the {self.turn} at {where}; "
               f"available: {', '.join(avail) or 'none'}")
        if hint is not None:
            msg += f" (did you mean ({hint})?)"
        return ActionNotAvailable(msg)

    def human(self, action: str) -> list[Violation]:
        """The human takes ``action``; returns the violations of Π_h it committed.

        Raises (changing nothing) when it is the robot's turn, or ``action``
        is unknown or not available here; the message names the actions
        available.
        """
        if self._tracker.owner != HUMAN:
            raise NotYourTurn(
                f"it is the robot's turn, not the human's (the robot can: "
                f"{', '.join(self.available()) or 'nothing'})"
            )
        edge = self.find(action) if isinstance(action, str) else None
        if edge is None:
            raise self._refuse(action)
        return list(self.step_edge(edge).violations)

    def robot(self) -> str:
        """The robot chooses and takes its move; returns the action's name.

        Section IV-C, *Adaptation*: uniformly at random (seeded) among the
        actions Π_r allows here; outside the cooperative region, from the
        first non-empty fallback tier of hrli.runtime.robot.
        """
        return self.robot_move().action

    def robot_move(self) -> Move:
        """:meth:`robot`, returning the whole :class:`Move` (tier, vertices, states)."""
        if self._tracker.owner != ROBOT:
            raise NotYourTurn(
                f"it is the human's turn, not the robot's (the human can: "
                f"{', '.join(self.available()) or 'nothing'})"
            )
        choice = self._robot.choose(self._tracker.vertex)
        return self.step_edge(choice.edge, tier=choice.tier)

    def step_edge(self, edge: int, *, tier: int = 1) -> Move:
        """Take edge ``edge`` (an edge id of the file) for the player to move; returns the move.

        The primitive under :meth:`human` and :meth:`robot`, for runtimes that
        work on edge ids (the simulator).  Raises ``ActionNotAvailable`` when
        the edge does not leave the current vertex.
        """
        t = self.templates
        v = self._tracker.vertex
        if not 0 <= edge < t.n_edges or int(t.source[edge]) != v:
            raise ActionNotAvailable(
                f"edge {edge} does not leave the current vertex {int(t.vertex_id[v])}; "
                f"available: {', '.join(self.available()) or 'none'}"
            )
        player = self.turn
        fb = self._feedback if player == "human" else None
        g = self._tracker.state
        step = self._tracker.step_edge(edge)  # checks the product rule before any change
        violations = tuple(self._monitor.record(edge))
        name = self._name(edge)
        complied: bool | None = None
        if fb:
            complied = name not in fb.prohibited and (not fb.requested or name in fb.requested)
        move = Move(
            step=len(self._moves),
            player=player,
            action=name,
            edge=int(edge),
            vertex=v,
            target=step.target,
            state=g,
            next_state=self._tracker.state,
            alpha=self._alpha,
            frequency=self._monitor.frequency,
            feedback_on=self._monitor.on,
            violations=violations,
            feedback=fb,
            complied=complied,
            tier=tier,
        )
        self._moves.append(move)
        self._enter_turn()
        return move


def accepting_priority(t: Templates) -> int | None:
    """The priority of a goal visit: the automaton's largest priority, if even, else None.

    A vertex of this priority is what :attr:`Controller.accepting` reports; the
    PettingZoo bridge rewards visits to it in either player's file.
    """
    top = t.max_automaton_priority
    if top is None:
        top = int(t.priority.max()) if t.n_vertices else 0
    return top if top % 2 == 0 else None


def _automaton_sinks(t: Templates) -> dict[int, int]:
    """Automaton states all of whose transitions loop with one priority -> that priority."""
    loops: dict[int, int | None] = {}
    count: dict[int, int] = {}
    for (q, _), (q2, p) in t.transitions.items():
        count[q] = count.get(q, 0) + 1
        if q2 != q:
            loops[q] = None
        elif loops.setdefault(q, p) != p:
            loops[q] = None
    # Only a complete row is a sink: a valuation without a transition could leave q.
    full = 1 << len(t.automaton_propositions or ())
    return {q: p for q, p in loops.items() if p is not None and count[q] == full}
