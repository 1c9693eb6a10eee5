"""One interaction between the adaptive robot and the simulated human.

The robot is a :class:`~hrli.runtime.controller.Controller` on its own file
(``objective: robot``): it picks its moves from Π_r and watches the human
against Π_h; the simulated human tracks
its own file (``objective: human``, same state graph) and picks its moves
with :class:`~hrli.runtime.human.SimulatedHuman`.  The two files talk only
through action names, as a robot and a person would: each side advances its
own tracker on the action the other took, and the domain states they reach
are checked to agree at every step.

What counts as a "goal" or a "soup" is domain knowledge, so it comes in as
data (:class:`GoalSpec`, :class:`SoupSpec`), never hard-wired here.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import IO, Any, Protocol

from hrli.errors import HrliError
from hrli.runtime.controller import Controller
from hrli.runtime.events import EventWriter, StepEvent
from hrli.runtime.feedback import DEFAULT_LIVE_RULE
from hrli.runtime.human import SimulatedHuman
from hrli.runtime.readings import ACCEPTING, GoalSpec, SoupSpec
from hrli.runtime.templates import Templates, action_words, load_templates
from hrli.runtime.tracker import ActionNotAvailable, Tracker


# ------------------------------------------------------------------ results
@dataclass(frozen=True)
class Soup:
    """A delivered soup: the step, its onions, and whether it meets the robot's and the human's
    recipes.
    """
    step: int
    onions: int
    robot: bool
    human: bool


@dataclass
class RunResult:
    """The outcome of one interaction: its events and summary metrics."""

    robot_file: str | None
    human_file: str | None
    alpha: float
    seed: int
    options: dict[str, Any]
    events: list[StepEvent] = field(default_factory=list)
    soups: list[Soup] = field(default_factory=list)
    status: str = "running"  # "max_moves" | "stopped"

    @property
    def moves(self) -> int:
        """Number of moves, both players'."""
        return len(self.events)

    @property
    def human_turns(self) -> int:
        """Number of human moves."""
        return sum(1 for e in self.events if e.mover == "human")

    def _pct(self, pred: Callable[[Soup], bool]) -> float | None:
        return 100.0 * sum(map(pred, self.soups)) / len(self.soups) if self.soups else None

    @property
    def robot_pct(self) -> float | None:
        """% of delivered soups meeting the robot's recipe (None: no soup)."""
        return self._pct(lambda s: s.robot)

    @property
    def human_pct(self) -> float | None:
        """% of delivered soups meeting the human's recipe (None: no soup)."""
        return self._pct(lambda s: s.human)

    @property
    def both_pct(self) -> float | None:
        """% of delivered soups meeting both recipes (None: no soup)."""
        return self._pct(lambda s: s.robot and s.human)

    @property
    def feedback_frequency(self) -> float:
        """Human turns at which the robot said anything / human turns."""
        n = self.human_turns
        return sum(1 for e in self.events if e.feedback) / n if n else 0.0

    @property
    def tunable_feedback_frequency(self) -> float:
        """Human turns with co-live/live-group feedback (the part α controls) / human turns."""
        n = self.human_turns
        return sum(1 for e in self.events if e.tunable_feedback) / n if n else 0.0

    @property
    def violation_frequency(self) -> float:
        """Human moves that violated Π_h / human moves."""
        n = self.human_turns
        return sum(1 for e in self.events if e.violations) / n if n else 0.0

    @property
    def robot_goal_frequency(self) -> float:
        """Moves that reach a robot-goal vertex / moves."""
        return sum(e.robot_goal for e in self.events) / self.moves if self.moves else 0.0

    @property
    def human_goal_frequency(self) -> float:
        """Moves that reach a human-goal vertex / moves."""
        return sum(e.human_goal for e in self.events) / self.moves if self.moves else 0.0

    @property
    def both_goal_frequency(self) -> float:
        """Moves that reach a goal of both tasks at once / moves."""
        n = self.moves
        return sum(e.robot_goal and e.human_goal for e in self.events) / n if n else 0.0

    def summary(self) -> dict[str, Any]:
        """The run's metrics as a flat dict (what ``hrli simulate`` prints)."""
        return {
            "moves": self.moves,
            "status": self.status,
            "soups": len(self.soups),
            "robot_pct": self.robot_pct,
            "human_pct": self.human_pct,
            "both_pct": self.both_pct,
            "feedback_frequency": self.feedback_frequency,
            "tunable_feedback_frequency": self.tunable_feedback_frequency,
            "violation_frequency": self.violation_frequency,
            "robot_goal_frequency": self.robot_goal_frequency,
            "human_goal_frequency": self.human_goal_frequency,
            "both_goal_frequency": self.both_goal_frequency,
        }


class StopRule(Protocol):
    """When to end a run early: called after every move with the result so far."""
    def __call__(self, result: RunResult) -> bool: ...


@dataclass(frozen=True)
class SoupsDelivered:
    """Stop once ``n`` soups have been delivered (the paper's 10)."""

    n: int

    def __call__(self, result: RunResult) -> bool:
        return len(result.soups) >= self.n


# ------------------------------------------------------------------ the loop
_CACHE: dict[str, Templates] = {}


def _load(src: str | os.PathLike[str] | Templates | Mapping[str, Any]) -> Templates:
    """Load a templates file, caching by path (worker processes reuse big files)."""
    if isinstance(src, Templates):
        return src
    if isinstance(src, Mapping):
        return load_templates(src)
    key = os.path.abspath(os.fspath(src))
    stamp = f"{key}:{os.stat(key).st_mtime_ns}" if os.path.exists(key) else key
    if stamp not in _CACHE:
        if len(_CACHE) >= 4:  # a worker holds the few files of one experiment
            _CACHE.clear()
        _CACHE[stamp] = load_templates(key)
    return _CACHE[stamp]


def _check_compatible(rt: Templates, ht: Templates) -> None:
    if rt.objective != "robot":
        raise HrliError(f"{rt.path}: the robot's file must have objective 'robot'")
    if ht.objective != "human":
        raise HrliError(f"{ht.path}: the human's file must have objective 'human'")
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


def _edge_for(t: Templates, v: int, other: Templates, edge: int) -> int:
    """The edge of ``t`` at ``v`` that is the move ``edge`` of ``other``."""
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
            f"vertex {int(t.vertex_id[v])} of {t.path or 'the other'}"
        )
    return e


def simulate(
    robot_file: str | os.PathLike[str] | Templates | Mapping[str, Any],
    human_file: str | os.PathLike[str] | Templates | Mapping[str, Any] | None,
    *,
    alpha: float,
    seed: int,
    max_moves: int = 500,
    stop: StopRule | None = None,
    comply: float = 1.0,
    adaptive: bool = True,
    feedback: bool = True,
    window: int | None = 100,
    log: str | os.PathLike[str] | None = None,
    log_atoms: bool = False,
    soup: SoupSpec | None = None,
    robot_goal: GoalSpec = ACCEPTING,
    human_goal: GoalSpec = ACCEPTING,
    progress: float = 0.0,
    human_progress: float = 0.0,
    live_rule: str = DEFAULT_LIVE_RULE,
) -> RunResult:
    """Run one interaction of at most ``max_moves`` moves (robot and human moves).

    ``human_file`` None: the human acts uniformly at random among all its
    actions (no task of its own).  ``feedback=False`` silences the robot
    entirely (violations are still counted).  ``stop`` is checked after each
    move, e.g. :class:`SoupsDelivered`.  ``log`` writes the events as JSON
    lines (hrli.runtime.events).  ``progress``/``human_progress``: the
    optional bias towards one's own live-group edges (hrli.runtime.robot;
    0 = the paper's uniform choice).  ``live_rule``: how skipped live
    groups count (hrli.runtime.feedback.LIVE_RULES).
    """
    if max_moves < 0:
        raise ValueError("max_moves must be non-negative")
    rt = _load(robot_file)
    ht = _load(human_file) if human_file is not None else None
    if ht is not None:
        _check_compatible(rt, ht)
    options = {
        "max_moves": max_moves,
        "comply": comply,
        "adaptive": adaptive,
        "feedback": feedback,
        "window": window,
        "progress": progress,
        "human_progress": human_progress,
        "live_rule": live_rule,
    }
    result = RunResult(rt.path, ht.path if ht else None, alpha, seed, options)
    ctrl = Controller(rt, alpha=alpha, seed=seed, window=window, live_rule=live_rule,
                      feedback=feedback, adaptive=adaptive, progress=progress)
    h_tr = Tracker(ht) if ht is not None else None
    human = SimulatedHuman(ht if ht is not None else rt, seed, comply,
                           own_template=ht is not None, progress=human_progress)
    robot_goal_at = robot_goal.reader(rt)
    if ht is not None:
        human_goal_at = human_goal.reader(ht)
    elif human_goal.kind == "label":
        human_goal_at = human_goal.reader(rt)
    else:
        def human_goal_at(v: int) -> bool:
            return False
    writer = None
    if log is not None:
        writer = EventWriter(
            log,
            {
                "mode": "simulate",
                "alpha": alpha,
                "seed": seed,
                "soup": soup.to_json() if soup is not None else None,
                "robot_goal": robot_goal.to_json(),
                "human_goal": human_goal.to_json(),
                **options,
            },
            templates={"robot": rt, "human": ht},
        )
    try:
        result.status = "max_moves"
        for step in range(max_moves):
            if ctrl.turn == "robot":
                ctrl.robot()
                move = ctrl.history[-1]
                if h_tr is not None and ht is not None:
                    h_tr.step_edge(_edge_for(ht, h_tr.vertex, rt, move.edge))
            else:
                fb = ctrl.feedback().record
                if h_tr is not None and ht is not None:
                    hc = human.choose(h_tr.vertex, fb)
                    edge = _edge_for(rt, ctrl.vertex, ht, hc.edge)
                    h_tr.step_edge(hc.edge)
                else:
                    edge = human.choose(ctrl.vertex, fb).edge
                move = ctrl.step_edge(edge)
            if h_tr is not None and h_tr.state != move.next_state:
                raise HrliError(
                    f"step {step}: the robot's file reaches state {move.next_state}, the "
                    f"human's {h_tr.state} (the files are not built on the same state graph)"
                )
            ev = StepEvent.from_move(
                rt,
                move,
                robot_goal=bool(robot_goal_at(move.target)),
                human_goal=bool(human_goal_at(h_tr.vertex if h_tr is not None else move.target)),
                soup=soup,
                atoms=log_atoms,
            )
            if ev.soup is not None:
                result.soups.append(Soup(step, ev.soup, bool(ev.soup_robot),
                                         bool(ev.soup_human)))
            result.events.append(ev)
            if writer is not None:
                writer.write(ev)
            if stop is not None and stop(result):
                result.status = "stopped"
                break
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    if writer is not None:
        writer.close()
    return result


# ------------------------------------------------------------------ presentation
def _diff(before: tuple[str, ...], after: tuple[str, ...]) -> str:
    b, a = set(before), set(after)
    parts = [f"+{x}" for x in sorted(a - b)] + [f"-{x}" for x in sorted(b - a)]
    return " ".join(parts)


def format_trace(result: RunResult, templates: Templates | None = None) -> str:
    """A readable trace: one line per move, feedback and violations indented below.

    With ``templates`` (the robot's file) each move also shows the atoms it
    adds and deletes.
    """
    lines = [
        f"# alpha={result.alpha} seed={result.seed} "
        + " ".join(f"{k}={v}" for k, v in result.options.items())
    ]
    for ev in result.events:
        flags = []
        if ev.robot_goal:
            flags.append("robot goal")
        if ev.human_goal:
            flags.append("human goal")
        if ev.soup is not None:
            meets = [who for who, ok in (("robot", ev.soup_robot), ("human", ev.soup_human)) if ok]
            meet = f" meets {'+'.join(meets)}" if meets else ""
            flags.append(f"soup of {ev.soup} onions{meet}")
        if ev.tier > 1:
            flags.append(f"fallback tier {ev.tier}")
        action = action_words(ev.action) if ev.action is not None else f"edge {ev.edge}"
        line = f"{ev.step:4d} {ev.mover:5s} {action:32s} freq={ev.frequency:.3f}"
        if flags:
            line += "  [" + ", ".join(flags) + "]"
        lines.append(line)
        if templates is not None and ev.state is not None and ev.next_state is not None:
            d = _diff(templates.atoms(ev.state), templates.atoms(ev.next_state))
            if d:
                lines.append(f"{'':11s}{d}")
        for msg in ev.feedback:
            lines.append(f"{'':11s}robot: \"{msg}\"")
        if ev.complied is not None and ev.tunable_feedback:
            lines.append(f"{'':11s}human {'heeds' if ev.complied else 'ignores'} the feedback")
        for viol in ev.violations:
            what = viol["kind"].replace("_", "-")
            if "group" in viol:
                what += f" group {viol['group']}"
            lines.append(f"{'':11s}violation: {what}")
    s = result.summary()
    lines.append(
        f"# {s['moves']} moves ({s['status']}); feedback at {s['feedback_frequency']:.1%} of human"
        f" turns ({s['tunable_feedback_frequency']:.1%} beyond unsafe warnings); violations at"
        f" {s['violation_frequency']:.1%}; robot goal reached at"
        f" {s['robot_goal_frequency']:.1%} of moves, human goal at {s['human_goal_frequency']:.1%}"
    )
    if result.soups:
        lines.append(
            f"# {len(result.soups)} soups: robot's recipe {s['robot_pct']:.0f}%, human's "
            f"{s['human_pct']:.0f}%, both {s['both_pct']:.0f}%"
        )
    return "\n".join(lines) + "\n"


def main_simulate(
    robot: str | os.PathLike[str] | Templates,
    human: str | os.PathLike[str] | Templates | None = None,
    *,
    alpha: float = 0.05,
    seed: int = 0,
    max_moves: int = 200,
    comply: float = 1.0,
    adaptive: bool = True,
    feedback: bool = True,
    window: int | None = 100,
    log: str | None = None,
    soup: SoupSpec | None = None,
    progress: float = 0.0,
    human_progress: float = 0.0,
    note: str = "",
    stream: IO[str] | None = None,
) -> int:
    """``hrli simulate``: run one interaction and print its trace; returns the exit code (0).

    ``robot``/``human`` are compiled templates (files or loaded): the
    runtime reads only templates, so the command line compiles PDDL through
    hrli's driver and hands them over.  Without ``human`` the human acts
    uniformly at random (a note says so, unless ``note`` says why already).
    """
    out = stream if stream is not None else sys.stdout
    if human is None and not note:
        note = "# no human templates: the human acts uniformly at random\n"
    rt = _load(robot)
    result = simulate(
        rt, human, alpha=alpha, seed=seed, max_moves=max_moves, comply=comply,
        adaptive=adaptive, feedback=feedback, window=window, log=log, soup=soup,
        progress=progress, human_progress=human_progress,
    )
    out.write(note + format_trace(result, rt))
    return 0
