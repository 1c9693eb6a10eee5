"""``hrli replay LOG``: re-run a logged interaction and certify it, field by field.

A log (``hrli-events`` v1, hrli.runtime.events) is written by ``hrli
simulate --log``, ``hrli experiment --events`` and ``hrli play``.  Replaying
it trusts only what a log *must* take as given — the templates file it names
(checked against the SHA-256 the header records), the options in its header
(seed, α, window, live rule, …) and each human move's action and α — and
recomputes everything else with a fresh :class:`~hrli.runtime.controller.Controller`:

* every step's ``step``, ``mover``, ``vertex``, ``edge``, ``state``,
  ``next_state`` and ``atoms``: the logged action must be a move of the game
  from where the replay stands;
* every robot move: the robot rebuilt with the logged seed must choose exactly
  the logged action, by the logged ``tier``;
* every human turn's ``feedback``, ``requested``, ``prohibited`` and
  ``unsafe``, and after each move ``violations``, ``frequency``,
  ``feedback_on`` and ``complied``: the monitor fed the same moves must say
  and count the same;
* ``robot_goal``, ``human_goal`` (on the human's file, when the log names one)
  and the soup fields (with the soup reading the header names).

A field that differs is a mismatch (reported, exit code 1).  The summary of a
replay is built from the recomputed events only, never from the logged ones,
so an edited log cannot make replay report what did not happen.  Timestamps
(``time``, ``shown``) and the header's free-text fields (participant, source)
are shown as they are: nothing can check them.

Files named inside a log are read as regular files only, with a size bound
(hrli.fileio.read_regular): a header naming ``/dev/zero`` gets an error.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import IO, Any

from hrli.errors import HrliError
from hrli.fileio import read_regular
from hrli.runtime.controller import Controller
from hrli.runtime.events import StepEvent, read_log
from hrli.runtime.feedback import LIVE_RULES
from hrli.runtime.readings import GoalSpec, SoupSpec
from hrli.runtime.simulate import RunResult, Soup
from hrli.runtime.templates import Templates, action_words, load_templates
from hrli.runtime.tracker import Tracker

_STEP_FIELDS = tuple(f.name for f in fields(StepEvent))


@dataclass
class ReplayReport:
    """What a replay found; ``mismatches`` lists every disagreement (empty: faithful).

    ``events`` are the *recomputed* events (as far as the log could be
    followed), ``extras`` each logged line's keys beyond :class:`StepEvent`
    (``time``, ``shown``); ``result`` summarises the recomputed events.
    """

    log: str
    header: dict[str, Any]
    events: list[StepEvent]
    extras: list[dict[str, Any]]
    templates_file: str
    result: RunResult
    mismatches: list[str] = field(default_factory=list)
    logged_steps: int = 0

    @property
    def ok(self) -> bool:
        """The log replays faithfully: every step followed, every field agrees."""
        return not self.mismatches and len(self.events) == self.logged_steps

    def summary(self) -> dict[str, Any]:
        """Counts of the recomputed interaction (moves, feedback, goals, soups)."""
        ev = self.events
        human = [e for e in ev if e.mover == "human"]
        fed = [e for e in human if e.feedback]
        out = dict(self.result.summary())
        out.update(
            {
                "participant": self.header.get("participant"),
                "game": self.header.get("game"),
                "human_moves": len(human),
                "robot_moves": len(ev) - len(human),
                "feedback_turns": len(fed),
                "complied": sum(1 for e in fed if e.complied),
                "robot_goals": sum(e.robot_goal for e in ev),
                "human_goals": sum(e.human_goal for e in ev),
                "faithful": self.ok,
            }
        )
        return out


# ------------------------------------------------------------------ locating
def _sha256_of(path: str) -> str:
    return hashlib.sha256(read_regular(path, what="templates file")).hexdigest()


def locate_templates(
    log: str, header: Mapping[str, Any], role: str, given: str | Templates | None
) -> tuple[Templates | None, str | None]:
    """The templates file of ``role`` ("robot"/"human") that the log was played on.

    Looked for: ``given``; else the file the header names, beside the log, then
    as recorded.  When the header records a SHA-256 the file must have it; a
    missing or changed file is an error that says which.
    """
    want = header.get(f"{role}_sha256")
    if isinstance(given, Templates):
        if isinstance(want, str) and given.digest not in (None, want):
            raise HrliError(
                f"the {role}'s templates given are not the file this log was played on "
                f"(sha256 {given.digest} ≠ {want})"
            )
        return given, given.path or "(given)"
    name = header.get(f"{role}_file")
    candidates: list[str] = []
    if given is not None:
        candidates.append(os.fspath(given))
    elif isinstance(name, str) and name:
        beside = os.path.join(os.path.dirname(os.path.abspath(log)), os.path.basename(name))
        candidates += [beside, name]
    found = next((c for c in candidates if os.path.exists(c)), None)
    if found is None:
        if not isinstance(name, str) and given is None:
            return None, None
        raise HrliError(
            f"{log}: cannot find the {role}'s templates file {name!r} (looked beside the log"
            + (f" and at {name}" if isinstance(name, str) else "")
            + "); pass it with --templates" + ("" if role == "robot" else " / --human-templates")
        )
    if isinstance(want, str):
        got = _sha256_of(found)
        if got != want:
            raise HrliError(
                f"{found} is not the {role}'s templates file this log was played on: its "
                f"sha256 is {got}, the log records {want} (the file was changed or replaced)"
            )
    return load_templates(found), found


# ------------------------------------------------------------------ options
def _option(header: Mapping[str, Any], key: str, default: Any, check: Any, what: str) -> Any:
    value = header.get(key, default)
    if value is None and default is None:
        return None
    if not check(value):
        raise HrliError(f"log header: `{key}` = {value!r} is not {what}")
    return value


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_prob(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and 0.0 <= x <= 1.0


def controller_from_header(t: Templates, header: Mapping[str, Any]) -> Controller:
    """A fresh controller with the options the header records (validated)."""
    seed = header.get("seed", 0)
    if not (_is_int(seed) or isinstance(seed, str)):
        raise HrliError(f"log header: `seed` = {seed!r} is not an integer or a string")
    window = _option(header, "window", 100,
                     lambda w: w is None or (_is_int(w) and 1 <= w <= 1 << 32),
                     "a positive number of human moves (at most 2^32) or null")
    progress = _option(header, "progress", 0.0,
                       lambda p: _is_prob(p) and p < 1.0, "a number in [0, 1)")
    return Controller(
        t,
        alpha=_option(header, "alpha", 0.05, _is_prob, "a number in [0, 1]"),
        seed=seed,
        window=window,
        live_rule=_option(header, "live_rule", "every-skip", lambda r: r in LIVE_RULES,
                          f"one of {', '.join(LIVE_RULES)}"),
        feedback=_option(header, "feedback", True, lambda b: isinstance(b, bool), "a boolean"),
        adaptive=_option(header, "adaptive", True, lambda b: isinstance(b, bool), "a boolean"),
        progress=float(progress),
    )


def soup_from_header(header: Mapping[str, Any]) -> SoupSpec | None:
    """The soup reading a log names (``"soup"`` in its header), or None."""
    spec = header.get("soup")
    if spec is None:
        return None
    try:
        return SoupSpec.from_json(spec)
    except (TypeError, ValueError, KeyError) as exc:
        raise HrliError(f"log header: `soup` is not a soup reading ({exc})") from None


# ------------------------------------------------------------------ replay
def _differs(logged: Any, recomputed: Any) -> bool:
    if isinstance(recomputed, float) or isinstance(logged, float):
        if not isinstance(logged, (int, float)) or isinstance(logged, bool):
            return True
        if not isinstance(recomputed, (int, float)):  # a logged number where none is due
            return True
        return not math.isclose(float(logged), float(recomputed), rel_tol=0, abs_tol=1e-6)
    if isinstance(recomputed, tuple):
        recomputed = [dict(x) if isinstance(x, Mapping) else x for x in recomputed]
    return bool(logged != recomputed)


def replay(
    log_path: str,
    templates: str | Templates | None = None,
    human_templates: str | Templates | None = None,
) -> ReplayReport:
    """Re-run the log at ``log_path``; see the module docstring for what is checked."""
    header, steps, extras = read_log(log_path)
    t, tfile = locate_templates(log_path, header, "robot", templates)
    if t is None or tfile is None:
        raise HrliError(f"{log_path}: the log names no robot templates file; pass --templates")
    ht, _ = locate_templates(log_path, header, "human", human_templates)
    ctrl = controller_from_header(t, header)
    soup = soup_from_header(header)
    robot_goal = GoalSpec().reader(t)
    human_goal = GoalSpec().reader(ht) if ht is not None else None
    htrack = Tracker(ht) if ht is not None else None
    mismatches: list[str] = []
    events: list[StepEvent] = []

    for i, logged in enumerate(steps):
        where = f"step {i}"
        mover = ctrl.turn
        if logged.get("mover") != mover:
            mismatches.append(f"{where}: the log says the {logged.get('mover')} moved; it is the "
                              f"{mover}'s turn")
            break
        alpha = logged.get("alpha", ctrl.alpha)
        if not _is_prob(alpha):
            mismatches.append(f"{where}: α = {alpha!r} is not a number in [0, 1]")
            break
        if mover == "human":
            ctrl.alpha = float(alpha)  # α in force at the move (hrli play can change it)
            action = logged.get("action")
            if not isinstance(action, str):
                mismatches.append(f"{where}: the human's action is {action!r}, not a name")
                break
            try:
                ctrl.human(action)
            except HrliError as exc:
                mismatches.append(f"{where}: the human's move does not replay: {exc}")
                break
        else:
            chosen = ctrl.robot()
            if not isinstance(logged.get("action"), str) or action_words(chosen) != action_words(
                logged["action"]
            ):
                mismatches.append(
                    f"{where}: the log has the robot take {logged.get('action')!r}; the robot "
                    f"with seed {ctrl.seed!r} takes {chosen!r}"
                )
                break
        move = ctrl.history[-1]
        if htrack is not None:
            try:
                hit = htrack.t.find_edge(htrack.vertex, move.action)
                if hit is None:
                    raise HrliError(f"{move.action!r} is not a move of the human's file there")
                htrack.step_edge(hit)
            except HrliError as exc:
                raise HrliError(
                    f"{log_path}: the human's templates file is not built on the robot's state "
                    f"graph ({where}: {exc})"
                ) from None
        event = StepEvent.from_move(
            t,
            move,
            robot_goal=bool(robot_goal(move.target)),
            human_goal=bool(human_goal(htrack.vertex))
            if human_goal is not None and htrack is not None
            else False,
            soup=soup,
            atoms=logged.get("atoms") is not None,
        )
        events.append(event)
        recomputed = event.to_json()
        for key in _STEP_FIELDS:
            if key == "atoms" and logged.get("atoms") is None:
                continue
            if key == "human_goal" and human_goal is None:
                if logged.get(key):
                    mismatches.append(f"{where}: the log claims the human's goal, but names no "
                                      "human templates file to check it on")
                continue
            if _differs(logged.get(key), recomputed[key]):
                mismatches.append(f"{where}: `{key}` is {logged.get(key)!r} in the log, "
                                  f"{recomputed[key]!r} on replay")
    return _report(log_path, header, events, extras, tfile, mismatches, len(steps), ctrl)


def _report(
    log: str,
    header: dict[str, Any],
    events: list[StepEvent],
    extras: list[dict[str, Any]],
    tfile: str,
    mismatches: list[str],
    logged_steps: int,
    ctrl: Controller,
) -> ReplayReport:
    result = RunResult(
        tfile,
        header.get("human_file"),
        float(header.get("alpha", ctrl.alpha)),
        ctrl.seed if isinstance(ctrl.seed, int) else 0,
        {k: header.get(k) for k in ("mode", "participant", "game", "window") if k in header},
        events=list(events),
        soups=[
            Soup(e.step, e.soup, bool(e.soup_robot), bool(e.soup_human))
            for e in events
            if e.soup is not None
        ],
        status="stopped",
    )
    return ReplayReport(log, header, events, extras, tfile, result, mismatches, logged_steps)


# ------------------------------------------------------------------ output
def series(report: ReplayReport, stride: int = 1) -> list[tuple[int, float, float, float, float]]:
    """``(move, robot, human, both, feedback)`` after every ``stride`` moves.

    The shape of :class:`hrli.runtime.experiment.RunRow` ``.series``: with
    soups, the % of delivered soups meeting the robot's / the human's / both
    recipes; without, the % of moves so far that reached a goal of each task;
    ``feedback`` is the fraction of human turns so far at which the robot said
    anything beyond the always-on unsafe warnings (what α controls).
    """
    from hrli.runtime.experiment import metric_series

    events = report.events
    return metric_series(
        events,
        soups=any(e.soup is not None for e in events),
        length=len(events),
        stride=stride,
        tunable=True,
        last_point=True,
    )


def plot_replay(report: ReplayReport, path: str) -> str:
    """Draw the session as one panel of the experiment figures (hrli.runtime.plots, Fig. 3)."""
    import csv
    import io
    from pathlib import Path

    from hrli.runtime.experiment import RunRow, Scenario, require_figures, timeseries_table

    require_figures()
    from hrli.runtime.plots import scenario_figure
    from hrli.runtime.readings import Recipe

    source = report.header.get("source") or {}
    who = report.header.get("participant") or "anonymous"
    has_soups = any(e.soup is not None for e in report.events)
    scen = Scenario(
        f"{who}, game {report.header.get('game', 1)}",
        str(source.get("domain", "")),
        str(source.get("problem", "")),
        str(source.get("task", "")),
        soup=SoupSpec(Recipe(">=", 0), Recipe(">=", 0)) if has_soups else None,
        description=f"a logged interaction ({len(report.events)} moves)",
    )
    row = RunRow(
        scen.name,
        "adaptive",
        report.result.alpha,
        0,
        report.result.seed,
        report.summary(),
        series(report),
    )
    # Drawn from the table the experiment writes (timeseries.csv), as its figures are.
    table = list(csv.DictReader(io.StringIO(timeseries_table([row]))))
    scenario_figure(scen, table, Path(path))
    return path


def main_replay(
    log_path: str,
    *,
    templates: str | None = None,
    human_templates: str | None = None,
    plot: str | None = None,
    stream: IO[str] | None = None,
) -> int:
    """``hrli replay LOG``: print the recomputed summary (and draw it with ``plot=PNG``).

    Returns 0 if the log replays faithfully, 1 if not (the mismatches are printed).
    """
    out = stream if stream is not None else sys.stdout
    report = replay(log_path, templates, human_templates)
    if plot is not None:
        out.write(f"wrote {plot_replay(report, plot)}\n")
    s = report.summary()
    who = s.get("participant") or "anonymous"
    out.write(
        f"{log_path}: participant {who}, game {s.get('game')}, {s['moves']} of "
        f"{report.logged_steps} logged moves replayed "
        f"({s['human_moves']} by the human, {s['robot_moves']} by the robot)\n"
    )
    out.write(
        f"  feedback at {s['feedback_turns']} of {s['human_moves']} human turns, heeded "
        f"{s['complied']}×; violations at {s['violation_frequency']:.1%} of human turns\n"
    )
    out.write(f"  robot's goal reached {s['robot_goals']}×, human's {s['human_goals']}×\n")
    if s.get("soups"):
        out.write(f"  {s['soups']} soups delivered\n")
    if report.ok:
        out.write(f"  replays faithfully on {report.templates_file}\n")
        return 0
    for m in report.mismatches[:50]:
        out.write(f"  mismatch: {m}\n")
    if len(report.mismatches) > 50:
        out.write(f"  … and {len(report.mismatches) - 50} more mismatches\n")
    return 1


