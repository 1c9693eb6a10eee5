"""One person's play session: the human side clicked in a browser, the robot of Section IV-C.

The session is the browser-free core of ``hrli play``.  It drives exactly the
runtime that ``hrli simulate`` uses, on the same JSON: a
:class:`~hrli.runtime.controller.Controller` holds the game of the robot's
file, the adaptive robot (uniformly among Π_r-allowed actions) and the
feedback monitor that watches the person against Π_h and decides what the
robot says.  The only difference from the simulator is that the human's move
comes from a click.

Turn protocol.  At a human vertex the session computes the feedback once
(:meth:`FeedbackMonitor.advise`) and freezes it: what the page shows is what
the log records.  A human move is recorded, then the game waits at the
robot's vertex until :meth:`PlaySession.robot_move` is called (the page calls
it after ``--robot-delay`` seconds), so a person always sees the state their
own move produced before the robot answers.  There is no undo: taking a move
back would falsify the interaction the log records; :meth:`restart` starts a
new game (and a new log file).

Logging.  Each game is one ``hrli-events`` JSON-lines file (hrli.runtime.events):
a run header, then one :class:`~hrli.runtime.events.StepEvent` per move, with
two extra keys per line: ``time`` (UTC, ISO 8601, when the move was made) and
``shown`` (when the human's turn began, so ``time - shown`` is the person's
thinking time).  Lines are appended and flushed one by one, so a session that
is interrupted keeps every completed move; a file is opened with ``"x"`` and
never overwritten.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import IO, Any

from hrli.errors import HrliError, InternalError, parse_json
from hrli.runtime.controller import Controller, Move
from hrli.runtime.events import (
    EVENTS_FORMAT,
    EVENTS_VERSION,
    StepEvent,
    dumps_line,
    keep_templates,
)
from hrli.runtime.feedback import NO_FEEDBACK, Feedback
from hrli.runtime.readings import DELIVERIES, GoalSpec, SoupSpec
from hrli.runtime.templates import Templates, action_words
from hrli.runtime.tracker import Tracker

#: Keys a play log adds to each step line beyond :class:`StepEvent`'s fields.
EXTRA_STEP_KEYS = ("time", "shown")
_SAFE_ID = re.compile(r"[A-Za-z0-9_.-]{1,64}")


class PlayError(HrliError):
    """A request the game cannot honour; ``status`` is the HTTP status to answer with."""

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = status


def utc_now() -> str:
    """The current time in UTC, ISO 8601 with milliseconds (``…Z``)."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def check_participant(participant: str | None) -> str | None:
    """A participant id goes into file names: letters, digits, ``_ . -`` only."""
    if participant is None:
        return None
    if not _SAFE_ID.fullmatch(participant) or participant.startswith("."):
        raise HrliError(
            f"participant id {participant!r} must be 1-64 letters, digits, '_', '.' or '-' "
            "(it becomes part of the log file's name)"
        )
    return participant


@dataclass(frozen=True)
class ActionView:
    """One action the person may take now, as the page draws it."""

    action: str  # name without parentheses, e.g. "place-red c13"
    edge: int
    unsafe: bool  # unsafe in Π_h: always marked
    requested: bool  # the robot asked for it (only while feedback says so)
    prohibited: bool  # the robot asked not to take it


@dataclass
class Progress:
    """Counters of one game, for the progress panel and the log header's summary."""

    moves: int = 0
    human_moves: int = 0
    violating_moves: int = 0
    feedback_turns: int = 0
    complied: int = 0
    ignored: int = 0
    robot_goals: int = 0
    human_goals: int = 0
    #: onions -> number of soups delivered with that many
    soups: dict[int, int] = field(default_factory=dict)
    soups_robot: int = 0
    soups_human: int = 0
    #: violation frequency after each human move (the monitor's definition)
    frequencies: list[float] = field(default_factory=list)


class SessionLog:
    """Append-only JSON lines for one game (format ``hrli-events`` v1 plus ``time``/``shown``)."""

    def __init__(self, path: str, header: Mapping[str, Any]) -> None:
        self.path = path
        try:
            self._fh: IO[str] | None = open(path, "x", encoding="utf-8")
        except OSError as exc:
            raise HrliError(f"cannot create log {path}: {exc.strerror}") from None
        head: dict[str, Any] = {"kind": "run", "format": EVENTS_FORMAT, "version": EVENTS_VERSION}
        head.update(header)
        self._write(head)

    def _write(self, doc: Mapping[str, Any]) -> None:
        assert self._fh is not None, "log already closed"
        self._fh.write(dumps_line(doc))
        # One flush per move: a crash or Ctrl-C loses nothing already played.
        self._fh.flush()

    def step(self, event: StepEvent, *, when: str, shown: str | None) -> None:
        """Log one move with the time it was made and when its feedback was shown."""
        doc = event.to_json()
        doc["time"] = when
        doc["shown"] = shown
        self._write(doc)

    def close(self) -> None:
        """Close the log file."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def file_digest(text: str) -> str:
    """SHA-256 of a templates document's UTF-8 bytes (what the log header records)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def store_templates(log_dir: str, text: str, role: str) -> str:
    """Keep a copy of a templates document next to the logs (replays need no recompiling).

    The name carries the document's hash (hrli.runtime.events.keep_templates),
    so one copy serves every session on the same game.
    """
    name, _ = keep_templates(log_dir, role, text.encode("utf-8"))
    return name


def check_same_game(rt: Templates, ht: Templates) -> None:
    """The robot's and the human's files must be built on one state graph (as in simulate)."""
    if rt.objective != "robot":
        raise HrliError("the robot's templates file must have objective 'robot'")
    if ht.objective != "human":
        raise HrliError("the human's templates file must have objective 'human'")
    if rt.state_atoms is None or ht.state_atoms is None or len(rt.state_atoms) != len(
        ht.state_atoms
    ):
        raise HrliError("the robot's and the human's files are not built on the same state graph")
    if int(rt.vertex_state[rt.initial]) != int(ht.vertex_state[ht.initial]):
        raise HrliError("the robot's and the human's files start in different domain states")


class PlaySession:
    """The game one person plays; thread-safe (one lock around every mutation).

    ``robot`` is the robot's templates file (``objective: robot``); ``human``
    optionally the human's own file (``objective: human``, same state graph),
    used only to show progress on the human's task.  ``documents`` are the
    JSON texts of the files (stored next to the logs so that a log can be
    replayed on exactly the game it was played on).
    """

    def __init__(
        self,
        robot: Templates,
        human: Templates | None = None,
        *,
        alpha: float = 0.05,
        seed: int = 0,
        window: int | None = 100,
        participant: str | None = None,
        log_dir: str | None = None,
        documents: Mapping[str, str] | None = None,
        source: Mapping[str, Any] | None = None,
        robot_delay: float = 0.6,
        soup: SoupSpec | None = DELIVERIES,
        clock: Callable[[], str] = utc_now,
    ) -> None:
        if robot.objective != "robot":
            raise HrliError("hrli play needs the robot's templates file (objective 'robot')")
        if human is not None:
            check_same_game(robot, human)
        if not 0.0 <= alpha <= 1.0:
            raise HrliError(f"alpha must lie in [0, 1], not {alpha}")
        if not (math.isfinite(robot_delay) and robot_delay >= 0):
            raise HrliError(f"the robot's delay must be non-negative, not {robot_delay}")
        self.t = robot
        self.ht = human
        self.alpha = alpha
        self.base_seed = seed
        self.window = window
        self.participant = check_participant(participant)
        self.log_dir = log_dir
        self.source = dict(source or {})
        self.robot_delay = robot_delay
        self.soup = soup
        self.clock = clock
        self.lock = threading.RLock()
        self._robot_goal = GoalSpec().reader(robot)
        self._human_goal = GoalSpec().reader(human) if human is not None else None
        self.stored: dict[str, str] = {}
        self.digests: dict[str, str] = {}
        if log_dir is not None:
            if not os.path.isdir(log_dir):
                try:
                    os.makedirs(log_dir, exist_ok=True)
                except OSError as exc:
                    raise HrliError(
                        f"cannot create log directory {log_dir}: {exc.strerror}"
                    ) from None
            for role, text in (documents or {}).items():
                self.stored[role] = store_templates(log_dir, text, role)
                self.digests[role] = file_digest(text)
        self.game = 0
        self.log: SessionLog | None = None
        self.log_paths: list[str] = []
        self._start_game()

    # ------------------------------------------------------------ lifecycle
    def _start_game(self) -> None:
        self.game += 1
        self.seed = self.base_seed + self.game - 1
        self.controller = Controller(self.t, alpha=self.alpha, seed=self.seed,
                                     window=self.window)
        self.htracker = Tracker(self.ht) if self.ht is not None else None
        self.step = 0
        self.progress = Progress()
        self.last: dict[str, StepEvent | None] = {"human": None, "robot": None}
        self.events: list[StepEvent] = []
        self._shown: str | None = None
        self.started = self.clock()
        self._enter_turn()
        if self.log_dir is not None:
            stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
            who = self.participant or "anonymous"
            base = os.path.join(self.log_dir, f"{who}-{stamp}-game{self.game}")
            path, n = base + ".jsonl", 1
            while os.path.exists(path):  # two restarts within one second
                n += 1
                path = f"{base}-{n}.jsonl"
            self.log = SessionLog(path, self._header())
            self.log_paths.append(path)

    def _header(self) -> dict[str, Any]:
        c = self.controller
        return {
            "mode": "play",
            "participant": self.participant,
            "game": self.game,
            "seed": self.seed,
            "alpha": self.alpha,
            "window": self.window,
            "live_rule": c.live_rule,
            "progress": c.progress,
            "robot_delay": self.robot_delay,
            "robot_file": self.stored.get("robot", self.t.path),
            "robot_sha256": self.digests.get("robot", self.t.digest),
            "human_file": self.stored.get("human", self.ht.path if self.ht else None),
            "human_sha256": self.digests.get("human", self.ht.digest if self.ht else None),
            "soup": self.soup.to_json() if self.soup is not None else None,
            "source": self.source,
            "started": self.started,
            "adaptive": c.adaptive,
            "feedback": c.feedback_enabled,
        }

    def restart(self) -> None:
        """End this game and start a new one from the initial vertex (new log file)."""
        with self.lock:
            if self.log is not None:
                self.log.close()
                self.log = None
            self._start_game()

    def close(self) -> None:
        """Close the session's log."""
        with self.lock:
            if self.log is not None:
                self.log.close()
                self.log = None

    def _enter_turn(self) -> None:
        """Note when a human turn begins (the controller froze its feedback then)."""
        self._shown = self.clock() if self.controller.turn == "human" else None

    # ------------------------------------------------------------ queries
    @property
    def turn(self) -> str:
        """``"robot"`` or ``"human"``: who moves now."""
        return self.controller.turn

    @property
    def feedback(self) -> Feedback:
        """What the robot says at this human turn (the monitor's record; empty at robot turns)."""
        fb = self.controller.feedback()
        return fb.record if self.controller.turn == "human" else NO_FEEDBACK

    @property
    def atoms(self) -> tuple[str, ...]:
        """The true ground atoms of the current state."""
        return tuple(self.controller.state)

    def human_actions(self) -> list[ActionView]:
        """The person's actions now (empty at the robot's turn), in edge-id order."""
        c = self.controller
        if c.turn != "human":
            return []
        fb = self.feedback
        req, pro = set(fb.requested_edges), set(fb.prohibited_edges)
        return [
            ActionView(
                self.t.edge_name(int(e)),
                int(e),
                bool(self.t.human.unsafe[e]),
                int(e) in req,
                int(e) in pro,
            )
            for e in self.t.out_edges(c.vertex)
        ]

    def robot_goal_now(self) -> bool:
        """Whether the robot's task is at a goal now."""
        return bool(self._robot_goal(self.controller.vertex))

    def human_goal_now(self) -> bool | None:
        """Whether the human's own task is at a goal now (``None`` without the human's file)."""
        if self._human_goal is None or self.htracker is None:
            return None
        return bool(self._human_goal(self.htracker.vertex))

    # ------------------------------------------------------------ moves
    def set_alpha(self, alpha: float) -> None:
        """Change α; it counts from the next human turn on (the shown feedback stays)."""
        if not 0.0 <= alpha <= 1.0:
            raise PlayError(f"alpha must lie in [0, 1], not {alpha}")
        with self.lock:
            self.alpha = alpha
            self.controller.alpha = alpha

    def _check_step(self, step: int | None) -> None:
        if step is not None and step != self.step:
            raise PlayError(
                f"this page shows step {step} but the game is at step {self.step}; reload", 409
            )

    def human_move(self, action: str, step: int | None = None) -> StepEvent:
        """The person takes ``action`` (PDDL name, with or without parentheses)."""
        with self.lock:
            self._check_step(step)
            c = self.controller
            if c.turn != "human":
                raise PlayError("it is the robot's turn", 409)
            edge = c.find(action)
            if edge is None:
                raise PlayError(f"{action_words(action)!r} is not one of your actions now")
            self._check_human_file(edge)
            return self._record(c.step_edge(edge))

    def robot_move(self, step: int | None = None) -> StepEvent:
        """The robot's move: a uniformly random Π_r-allowed edge (hrli.runtime.robot)."""
        with self.lock:
            self._check_step(step)
            c = self.controller
            if c.turn != "robot":
                raise PlayError("it is your turn, not the robot's", 409)
            for e in self.t.out_edges(c.vertex):  # whichever the robot picks must map
                self._check_human_file(int(e))
            c.robot()
            return self._record(c.history[-1])

    def _check_human_file(self, edge: int) -> None:
        """Look a move up in the human's file before it is made, so a mismatch changes nothing."""
        if self.htracker is None or self.ht is None:
            return
        action = self.t.action[edge]
        if action is None or self.ht.find_edge(self.htracker.vertex, action) is None:
            raise HrliError(
                f"{self.t.edge_name(edge)!r} is a move of the robot's file but not of the "
                "human's (the files are not built on the same state graph)"
            )

    def _record(self, move: Move) -> StepEvent:
        if self.htracker is not None and self.ht is not None:
            he = self.ht.find_edge(self.htracker.vertex, move.action)
            if he is None:
                raise InternalError(f"{move.action!r} was checked against the human's file")
            self.htracker.step_edge(he)
        human_goal = bool(
            self._human_goal is not None
            and self.htracker is not None
            and self._human_goal(self.htracker.vertex)
        )
        ev = StepEvent.from_move(
            self.t,
            move,
            robot_goal=bool(self._robot_goal(move.target)),
            human_goal=human_goal,
            soup=self.soup,
            atoms=True,
        )
        p = self.progress
        p.moves += 1
        p.robot_goals += ev.robot_goal
        p.human_goals += ev.human_goal
        if ev.soup is not None:
            p.soups[ev.soup] = p.soups.get(ev.soup, 0) + 1
            p.soups_robot += bool(ev.soup_robot)
            p.soups_human += bool(ev.soup_human)
        if ev.mover == "human":
            p.human_moves += 1
            p.violating_moves += bool(ev.violations)
            p.frequencies.append(self.controller.frequency)
            if ev.feedback:
                p.feedback_turns += 1
                p.complied += bool(ev.complied)
                p.ignored += not ev.complied
        when = self.clock()
        if self.log is not None:
            self.log.step(ev, when=when, shown=self._shown if ev.mover == "human" else None)
        self.events.append(ev)
        self.last[ev.mover] = ev
        self.step += 1
        self._enter_turn()
        return ev

    # ------------------------------------------------------------ snapshot
    def snapshot(self) -> dict[str, Any]:
        """The state of the game as plain JSON (for ``GET /state`` and the tests)."""
        with self.lock:
            fb = self.feedback
            last_r, last_h = self.last["robot"], self.last["human"]
            return {
                "game": self.game,
                "step": self.step,
                "turn": self.turn,
                "vertex": int(self.t.vertex_id[self.controller.vertex]),
                "state": self.controller.state_index,
                "atoms": list(self.atoms),
                "actions": [
                    {
                        "action": a.action,
                        "unsafe": a.unsafe,
                        "requested": a.requested,
                        "prohibited": a.prohibited,
                    }
                    for a in self.human_actions()
                ],
                "feedback": list(fb.messages),
                "last_robot_action": action_words(last_r.action)
                if last_r is not None and last_r.action is not None
                else None,
                "last_human_action": action_words(last_h.action)
                if last_h is not None and last_h.action is not None
                else None,
                "alpha": self.alpha,
                "frequency": self.controller.frequency,
                "feedback_on": self.controller.feedback_on,
                "robot_goal": self.robot_goal_now(),
                "human_goal": self.human_goal_now(),
                "progress": {
                    "moves": self.progress.moves,
                    "human_moves": self.progress.human_moves,
                    "violating_moves": self.progress.violating_moves,
                    "feedback_turns": self.progress.feedback_turns,
                    "complied": self.progress.complied,
                    "robot_goals": self.progress.robot_goals,
                    "human_goals": self.progress.human_goals
                    if self._human_goal is not None
                    else None,
                    "soups": {str(k): n for k, n in sorted(self.progress.soups.items())},
                },
                "log": os.path.basename(self.log.path) if self.log is not None else None,
                "robot_delay": self.robot_delay,
            }


def load_document(text: str) -> dict[str, Any]:
    """Parse a templates document (a JSON text)."""
    doc = parse_json(text, "templates JSON")
    if not isinstance(doc, dict):
        raise HrliError("templates JSON: the document must be an object")
    return doc
