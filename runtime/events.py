"""Structured events: one JSON line per step, written atomically and replayable.

A log file (``hrli-events``, version 1) is JSON Lines: the first line is the
run header (``"kind": "run"``: the templates files by name and SHA-256, seed,
α, options, the goal and soup readings), then one line per move (``"kind":
"step"``), keys sorted.  :func:`read_events` reads the steps back as
:class:`StepEvent` objects equal to the ones written; :mod:`hrli.runtime.replay`
recomputes and checks every field (docs/runtime.md, "Events").
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields
from types import TracebackType
from typing import TYPE_CHECKING, Any

from hrli.errors import HrliError
from hrli.fileio import OutputFile, output_kind, read_regular, write_bytes_atomic
from hrli.runtime.readings import SoupSpec
from hrli.runtime.templates import Templates

if TYPE_CHECKING:
    from hrli.runtime.controller import Move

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
        """The event as a JSON object of one log line (``kind: "step"``)."""
        out = asdict(self)
        out["kind"] = "step"
        for key in ("feedback", "requested", "prohibited", "unsafe", "atoms"):
            if out[key] is not None:
                out[key] = list(out[key])
        out["violations"] = [dict(v) for v in self.violations]
        return out

    @classmethod
    def from_move(
        cls,
        templates: Templates,
        move: Move,
        *,
        robot_goal: bool = False,
        human_goal: bool = False,
        soup: SoupSpec | None = None,
        atoms: bool = False,
    ) -> StepEvent:
        """The log record of one :class:`~hrli.runtime.controller.Move` of a controller.

        The one place where a move becomes an event, for every writer
        (``simulate``, ``play``, ``experiment --events``) and for the replay
        that re-checks them.  ``robot_goal``/``human_goal`` are the goal
        readings of the reached vertex, ``soup`` the domain's soup reading (its
        ``read(atoms)`` gives the onions of a soup delivered by the move, and
        ``robot``/``human`` the recipes, or the goals without them), ``atoms`` whether to record the
        reached state's atoms.
        """
        fb = move.feedback.record if move.feedback is not None else None
        g2 = move.next_state
        reached = templates.atoms(g2) if g2 is not None else ()
        onions = soup.read(reached) if soup is not None else None
        return cls(
            step=move.step,
            mover=move.player,
            vertex=int(templates.vertex_id[move.vertex]),
            state=move.state,
            action=templates.action[move.edge],
            edge=move.edge,
            next_state=g2,
            alpha=move.alpha,
            frequency=round(move.frequency, 6),
            feedback_on=move.feedback_on,
            feedback=tuple(fb.messages) if fb is not None else (),
            requested=tuple(fb.requested) if fb is not None else (),
            prohibited=tuple(fb.prohibited) if fb is not None else (),
            unsafe=tuple(fb.unsafe) if fb is not None else (),
            complied=move.complied,
            violations=tuple(v.to_json() for v in move.violations),
            tier=move.tier,
            robot_goal=robot_goal,
            human_goal=human_goal,
            soup=onions,
            soup_robot=soup.meets("robot", onions, robot_goal)
            if soup is not None and onions is not None else None,
            soup_human=soup.meets("human", onions, human_goal)
            if soup is not None and onions is not None else None,
            atoms=tuple(reached) if atoms else None,
        )

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> StepEvent:
        """Inverse of :meth:`to_json` (the ``kind`` key is dropped)."""
        kw = {k: v for k, v in doc.items() if k != "kind"}
        for key in ("feedback", "requested", "prohibited", "unsafe"):
            kw[key] = tuple(kw.get(key, ()))
        if kw.get("atoms") is not None:
            kw["atoms"] = tuple(kw["atoms"])
        kw["violations"] = tuple(dict(v) for v in kw.get("violations", ()))
        return cls(**kw)


def keep_templates(directory: str, role: str, data: bytes) -> tuple[str, str]:
    """Store the bytes of a templates file in ``directory`` under its content hash.

    Returns ``(name, sha256)``; the name is ``templates-<role>-<sha256[:16]>.json``,
    so one copy serves every log on the same game.  An existing copy is kept.
    """
    digest = hashlib.sha256(data).hexdigest()
    name = f"templates-{role}-{digest[:16]}.json"
    dest = os.path.join(directory, name)
    if not os.path.exists(dest):
        write_bytes_atomic(dest, data)
    return name, digest


def store_templates_beside(log: str, templates: Templates, role: str) -> dict[str, str | None]:
    """Keep a copy of the templates file a log is written on, beside the log.

    The header then records the copy's name and its full SHA-256, and a replay
    finds it without recompiling.  Nothing is copied when the log goes to a
    stream (stdout, a FIFO) or the templates were not loaded from a file
    (then the header records what is known).
    """
    if templates.path is None or templates.digest is None or output_kind(log) in (
        "stream",
        "stdout",
    ):
        return {f"{role}_file": templates.path, f"{role}_sha256": templates.digest}
    directory = os.path.dirname(os.path.abspath(log))
    if os.path.dirname(os.path.abspath(templates.path)) == directory:
        return {f"{role}_file": os.path.basename(templates.path),
                f"{role}_sha256": templates.digest}
    data = read_regular(templates.path, what="templates file")
    if hashlib.sha256(data).hexdigest() != templates.digest:
        raise HrliError(
            f"{templates.path} changed on disk after it was loaded; the log cannot record "
            "the file it was played on"
        )
    name, digest = keep_templates(directory, role, data)
    return {f"{role}_file": name, f"{role}_sha256": digest}


def dumps_line(doc: Mapping[str, Any]) -> str:
    """One JSON line: sorted keys, compact, with its newline."""
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False) + "\n"


class EventWriter:
    """Write a log atomically: a temporary file renamed into place on :meth:`close`.

    If the run fails (an exception inside the ``with`` block), the temporary
    file is removed and no half-written log is left behind.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        header: Mapping[str, Any],
        templates: Mapping[str, Templates | None] | None = None,
    ) -> None:
        self.path = os.fspath(path)
        head: dict[str, Any] = {"kind": "run", "format": EVENTS_FORMAT, "version": EVENTS_VERSION}
        head.update(header)
        for role, t in (templates or {}).items():
            if t is not None:
                head.update(store_templates_beside(self.path, t, role))
        self._out: OutputFile | None = OutputFile(self.path)
        self._out.write(dumps_line(head))

    def write(self, event: StepEvent) -> None:
        """Append one move as a JSON line."""
        assert self._out is not None, "log already closed"
        self._out.write(dumps_line(event.to_json()))

    def close(self) -> None:
        """Finish the log: the temporary file replaces the path."""
        if self._out is not None:
            self._out.commit()
            self._out = None

    def abort(self) -> None:
        """Drop the log: nothing is left at the path (the file is written through a temporary)."""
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
    """Write a whole log (header line, then one line per event) atomically."""
    with EventWriter(path, header) as w:
        for ev in events:
            w.write(ev)


#: A log is read whole; far more than a 500-move study session (≈ 1 MB) needs.
LOG_LIMIT = 1 << 30
_STEP_FIELDS = frozenset(f.name for f in fields(StepEvent))


def read_log(
    path: str | os.PathLike[str],
) -> tuple[dict[str, Any], list[dict[str, Any]], list[dict[str, Any]]]:
    """The header, the step lines (the :class:`StepEvent` keys, as logged) and their extras.

    Extras are the keys a writer adds beyond :class:`StepEvent` (``hrli play``:
    ``time``, ``shown``).  Raises :class:`HrliError` naming the line for
    anything that is not an ``hrli-events`` v1 log; only a regular file of at
    most :data:`LOG_LIMIT` bytes is read.
    """
    p = os.fspath(path)
    data = read_regular(p, limit=LOG_LIMIT, what="log")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise HrliError(f"{p}: not UTF-8 text (byte {exc.start})") from None
    header: dict[str, Any] | None = None
    steps: list[dict[str, Any]] = []
    extras: list[dict[str, Any]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            doc = json.loads(line)
        except json.JSONDecodeError as exc:
            raise HrliError(f"{p}:{number}:{exc.colno}: not a JSON line: {exc.msg}") from None
        except RecursionError:
            raise HrliError(f"{p}:{number}: JSON nested too deeply") from None
        except ValueError as exc:  # an integer of more than 4,300 digits
            raise HrliError(f"{p}:{number}: not a JSON line: {exc}") from None
        if not isinstance(doc, dict) or doc.get("kind") not in ("run", "step"):
            raise HrliError(f"{p}:{number}: not an hrli event (no \"kind\": run|step)")
        if header is None:
            if doc["kind"] != "run" or doc.get("format") != EVENTS_FORMAT:
                raise HrliError(
                    f"{p}:{number}: not an {EVENTS_FORMAT} log (the first line must be the "
                    "run header)"
                )
            if doc.get("version") != EVENTS_VERSION:
                raise HrliError(f"{p}:{number}: unsupported log version {doc.get('version')!r}")
            header = doc
            continue
        if doc["kind"] != "step":
            raise HrliError(f"{p}:{number}: a second run header")
        steps.append({k: v for k, v in doc.items() if k in _STEP_FIELDS})
        extras.append({k: v for k, v in doc.items() if k not in _STEP_FIELDS and k != "kind"})
    if header is None:
        raise HrliError(f"{p}: empty log (no run header)")
    return header, steps, extras


def read_events(path: str | os.PathLike[str]) -> list[StepEvent]:
    """The step events of a log, in order (as logged: :mod:`hrli.runtime.replay` checks them)."""
    _, steps, _ = read_log(path)
    try:
        return [StepEvent.from_json(d) for d in steps]
    except (TypeError, ValueError) as exc:
        raise HrliError(f"{os.fspath(path)}: malformed step event: {exc}") from None
