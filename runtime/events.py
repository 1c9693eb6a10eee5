"""Structured events: one JSON line per step, written atomically and replayable.

A log file (``hrli-events``, version 1) is JSON Lines: the first line is the
run header (``"kind": "run"``: files, seed, α, options), then one line per
move (``"kind": "step"``), keys sorted.  :func:`read_events` reads the steps
back as :class:`StepEvent` objects equal to the ones written, and
:func:`replay` re-tracks a log on a templates file to check that every logged
action is a move of the game (docs/runtime.md, "Events").
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from types import TracebackType
from typing import Any

from hrli.errors import HrliError
from hrli.fileio import OutputFile
from hrli.runtime.templates import Templates
from hrli.runtime.tracker import Tracker

EVENTS_FORMAT = "hrli-events"
EVENTS_VERSION = 1


@dataclass(frozen=True)
class StepEvent:
    """One move of an interaction.

    ``edge`` is the edge id in the robot's file.  ``vertex``/``state`` are
    where the move starts (robot-file vertex id, domain state index),
    ``next_state`` where it ends; ``atoms`` are the
    true atoms of ``next_state`` when the log was written with atoms.
    ``feedback`` holds the sentences shown before a human move (``requested``
    and ``prohibited`` the action names in them, ``unsafe`` the prohibited
    actions that are unsafe, named whatever the frequency),
    ``violations`` the Π_h constraints the move broke, ``frequency`` the
    violation frequency after the move and ``feedback_on`` the resulting
    mode.  ``robot_goal``/``human_goal`` say whether the reached vertex is a
    goal of the robot's/human's task (see docs/runtime.md), ``soup`` the
    number of onions of a soup delivered by the move (or null) and
    ``soup_robot``/``soup_human`` whether it meets each recipe.
    """

    step: int
    mover: str
    vertex: int
    state: int | None
    action: str | None
    edge: int
    next_state: int | None
    alpha: float
    frequency: float
    feedback_on: bool
    feedback: tuple[str, ...] = ()
    requested: tuple[str, ...] = ()
    prohibited: tuple[str, ...] = ()
    unsafe: tuple[str, ...] = ()
    complied: bool | None = None
    violations: tuple[Mapping[str, Any], ...] = ()
    tier: int = 1
    robot_goal: bool = False
    human_goal: bool = False
    soup: int | None = None
    soup_robot: bool | None = None
    soup_human: bool | None = None
    atoms: tuple[str, ...] | None = field(default=None)

    @property
    def tunable_feedback(self) -> bool:
        """Feedback beyond the always-on unsafe warnings: what α controls."""
        return bool(self.requested) or len(self.prohibited) > len(self.unsafe)

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["kind"] = "step"
        for key in ("feedback", "requested", "prohibited", "unsafe", "atoms"):
            if out[key] is not None:
                out[key] = list(out[key])
        out["violations"] = [dict(v) for v in self.violations]
        return out

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> StepEvent:
        kw = {k: v for k, v in doc.items() if k != "kind"}
        for key in ("feedback", "requested", "prohibited", "unsafe"):
            kw[key] = tuple(kw.get(key, ()))
        if kw.get("atoms") is not None:
            kw["atoms"] = tuple(kw["atoms"])
        kw["violations"] = tuple(dict(v) for v in kw.get("violations", ()))
        return cls(**kw)


def dumps_line(doc: Mapping[str, Any]) -> str:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False) + "\n"


class EventWriter:
    """Write a log atomically: a temporary file renamed into place on :meth:`close`.

    If the run fails (an exception inside the ``with`` block), the temporary
    file is removed and no half-written log is left behind.
    """

    def __init__(self, path: str | os.PathLike[str], header: Mapping[str, Any]) -> None:
        self.path = os.fspath(path)
        self._out: OutputFile | None = OutputFile(self.path)
        head = {"kind": "run", "format": EVENTS_FORMAT, "version": EVENTS_VERSION}
        head.update(header)
        self._out.write(dumps_line(head))

    def write(self, event: StepEvent) -> None:
        assert self._out is not None, "log already closed"
        self._out.write(dumps_line(event.to_json()))

    def close(self) -> None:
        if self._out is not None:
            self._out.commit()
            self._out = None

    def abort(self) -> None:
        if self._out is not None:
            self._out.abort()
            self._out = None

    def __enter__(self) -> EventWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_events(
    path: str | os.PathLike[str], header: Mapping[str, Any], events: Iterable[StepEvent]
) -> None:
    with EventWriter(path, header) as w:
        for ev in events:
            w.write(ev)


def _lines(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as handle:
            raw = handle.readlines()
    except OSError as exc:
        raise HrliError(f"cannot read {p}: {exc.strerror}") from None
    docs = []
    for number, line in enumerate(raw, start=1):
        if not line.strip():
            continue
        try:
            doc = json.loads(line)
        except json.JSONDecodeError as exc:
            raise HrliError(f"{p}:{number}: not a JSON line: {exc.msg}") from None
        if not isinstance(doc, dict) or doc.get("kind") not in ("run", "step"):
            raise HrliError(f"{p}:{number}: not an hrli event (no \"kind\": run|step)")
        docs.append(doc)
    if not docs or docs[0]["kind"] != "run" or docs[0].get("format") != EVENTS_FORMAT:
        raise HrliError(f"{p}: not an {EVENTS_FORMAT} log (the first line must be the run header)")
    if docs[0].get("version") != EVENTS_VERSION:
        raise HrliError(f"{p}: unsupported log version {docs[0].get('version')!r}")
    return docs


def read_header(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The run header of a log (its first line)."""
    return _lines(path)[0]


def read_events(path: str | os.PathLike[str]) -> list[StepEvent]:
    """The step events of a log, in order."""
    try:
        return [StepEvent.from_json(d) for d in _lines(path)[1:]]
    except TypeError as exc:
        raise HrliError(f"{os.fspath(path)}: malformed step event: {exc}") from None


def replay(templates: Templates, events: Iterable[StepEvent]) -> list[int]:
    """Re-track a log on a templates file; returns the visited vertex ids.

    Raises :class:`hrli.runtime.tracker.ActionNotAvailable` at the first
    logged action that is not a move of the game, or whose logged states
    disagree with the file.
    """
    tr = Tracker(templates)
    visited = [int(templates.vertex_id[tr.vertex])]
    for ev in events:
        if int(templates.vertex_id[tr.vertex]) != ev.vertex:
            raise HrliError(
                f"step {ev.step}: the log says vertex {ev.vertex}, the replay is at "
                f"{int(templates.vertex_id[tr.vertex])}"
            )
        if ev.action is None:
            tr.step_edge(ev.edge)  # a bare game: edges are the only names
        else:
            tr.step(ev.action, next_state=ev.next_state)
        visited.append(int(templates.vertex_id[tr.vertex]))
    return visited
