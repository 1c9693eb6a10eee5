"""Server-rendered HTML for ``hrli play``: the board of three domain views and the side panel.

The view is chosen from the data of the templates file alone (its atoms and
action names), never from the file's path, so any PDDL domain works:

* :class:`GridView` — the block gridworld of the paper (Fig. 2): every
  action is ``place-``/``remove-`` ``red``/``blue`` on a cell ``cRC`` (row R,
  column C).  The human's red blocks are squares, the robot's blue blocks
  circles; clicking a cell places or removes a red block there.
* :class:`KitchenView` — the Overcooked model of ``domains/overcooked``:
  floor cells ``cXY`` (column X, row Y), stations whose names end in their
  coordinates (``pot20``), agents ``(at A c)`` holding ``(holding A i)``, the
  pot ``(pot-empty p)``/``(pot-onions p oK)``/``(pot-ready p oK)``, the
  counter ``(counter-holds t i)``.  The layout is read off the file's
  actions (a ``move`` joins two cells, an interaction names a station next
  to a cell); names without coordinates fall back to a list of the same facts.
* :class:`GenericView` — any other domain: the true atoms grouped by predicate.

Every view also lists the person's available actions as buttons.  Every
string that reaches the page goes through :func:`html.escape`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from html import escape
from typing import Protocol

from hrli.runtime.play.session import ActionView, PlaySession
from hrli.runtime.templates import Templates, action_words

_GRID_ACTION = re.compile(r"(place|remove)-(red|blue) c(\d)(\d)")
_GRID_ATOM = re.compile(r"\((red|blue) c(\d)(\d)\)")
# cXY (one digit each), or cX_Y for kitchens wider or taller than ten tiles
# (the names hrli.domains.overcooked_ai writes; docs/overcooked-ai.md)
_CELL_XY = re.compile(r"c(?:(\d)(\d)|(\d+)_(\d+))")
_TAIL_XY = re.compile(r"[A-Za-z-]+?(?:(\d)(\d)|(\d+)_(\d+))")
_DIGITS = re.compile(r"(\d+)$")

#: interaction schema -> station kind (the station is the action's third argument)
STATION_SCHEMAS = {
    "pick-onion": "onion",
    "take-dish": "dish",
    "put-onion": "pot",
    "add-onion": "pot",
    "start-cooking": "pot",
    "plate-soup": "pot",
    "put-down": "counter",
    "pick-up": "counter",
    "deliver": "serving",
}
STATION_LABEL = {
    "onion": "onions",
    "dish": "dishes",
    "pot": "pot",
    "counter": "counter",
    "serving": "serve",
}


def words(atom_or_action: str) -> list[str]:
    """``"(at robot c12)"`` -> ``["at", "robot", "c12"]``."""
    return action_words(atom_or_action).split()


def human_actions_by_target(actions: Sequence[ActionView]) -> dict[str, ActionView]:
    """The person's actions keyed by action name."""
    return {a.action: a for a in actions}


class View(Protocol):
    """How a domain is drawn: a name and a board."""
    name: str

    def board(self, session: PlaySession, token: str) -> str:
        """The HTML of the board for the current state."""


# ------------------------------------------------------------------ shared widgets
def hidden(token: str, step: int) -> str:
    """The hidden form fields every move carries: the session token and the step."""
    return (
        f'<input type="hidden" name="token" value="{escape(token)}">'
        f'<input type="hidden" name="step" value="{step}">'
    )


def action_classes(a: ActionView) -> str:
    """The CSS classes of an action's button (``act``, ``unsafe``, ``requested``, ``prohibited``).
    """
    cls = ["act"]
    if a.unsafe:
        cls.append("unsafe")
    if a.requested:
        cls.append("requested")
    if a.prohibited:
        cls.append("prohibited")
    return " ".join(cls)


def action_title(a: ActionView) -> str:
    """The tooltip of an action's button: what the robot says about it."""
    notes = []
    if a.unsafe:
        notes.append("unsafe: the template forbids it (it leaves the cooperative region)")
    if a.requested:
        notes.append("the robot asked for this")
    if a.prohibited and not a.unsafe:
        notes.append("the robot asked you not to do this")
    return a.action + (" — " + "; ".join(notes) if notes else "")


def action_button(a: ActionView, label: str | None = None, extra: str = "") -> str:
    """The HTML button that plays action ``a`` (with its unsafe/requested/prohibited marks)."""
    badge = ""
    if a.unsafe:
        badge = '<span class="badge b-unsafe">unsafe</span>'
    elif a.prohibited:
        badge = '<span class="badge b-prohibited">asked not to</span>'
    if a.requested:
        badge += '<span class="badge b-requested">asked for</span>'
    return (
        f'<button type="submit" name="action" value="{escape(a.action)}" '
        f'class="{action_classes(a)} {extra}" title="{escape(action_title(a))}" '
        f'data-action="{escape(a.action)}">{label if label is not None else escape(a.action)}'
        f"{badge}</button>"
    )


def action_form(inner: str, token: str, step: int, cls: str = "") -> str:
    """A form that posts the move ``inner`` holds, with the token and step."""
    return (
        f'<form method="post" action="/act" class="js {cls}">{hidden(token, step)}{inner}</form>'
    )


def action_list(session: PlaySession, token: str) -> str:
    """The list of the person's actions now, or a note at the robot's turn."""
    acts = session.human_actions()
    if not acts:
        return ""
    buttons = "".join(action_button(a) for a in acts)
    return (
        '<section class="actions"><h2>Your actions</h2>'
        + action_form(f'<div class="buttons">{buttons}</div>', token, session.step)
        + "</section>"
    )


# ------------------------------------------------------------------ gridworld
@dataclass
class GridView:
    """The paper's block grid (Fig. 2): rows × columns read from the actions' cells."""

    rows: int
    cols: int
    name: str = "gridworld"

    @staticmethod
    def detect(t: Templates) -> GridView | None:
        """The grid view if every action but a wait acts on a cell ``c<row><column>``, else
        ``None``.
        """
        cells: set[tuple[int, int]] = set()
        for a in sorted({x for x in t.action if x is not None}):
            w = action_words(a)
            m = _GRID_ACTION.fullmatch(w)
            if m:
                cells.add((int(m.group(3)), int(m.group(4))))
            elif w.split()[0] not in ("wait", "noop"):
                return None
        if not cells:
            return None
        for atoms in (t.state_atoms or ())[:200]:
            if any(not _GRID_ATOM.fullmatch(x) for x in atoms):
                return None
        return GridView(max(r for r, _ in cells), max(c for _, c in cells))

    def board(self, session: PlaySession, token: str) -> str:
        """The gridworld board: one button per cell, coloured by its block."""
        colour: dict[str, str] = {}
        for atom in session.atoms:
            m = _GRID_ATOM.fullmatch(atom)
            if m:
                colour[f"c{m.group(2)}{m.group(3)}"] = m.group(1)
        acts = human_actions_by_target(session.human_actions())
        changed = _changed_cells(session)
        rows = []
        for r in range(1, self.rows + 1):
            cells = []
            for c in range(1, self.cols + 1):
                name = f"c{r}{c}"
                col = colour.get(name)
                block = ""
                if col == "red":
                    block = '<span class="block red-square" aria-label="red block"></span>'
                elif col == "blue":
                    block = '<span class="block blue-circle" aria-label="blue block"></span>'
                label = f'<span class="cell-name">{name}</span>{block}'
                act = acts.get(f"place-red {name}") or acts.get(f"remove-red {name}")
                extra = "changed" if name in changed else ""
                if act is not None:
                    inner = action_button(act, label, f"cell {extra}")
                    cells.append(
                        f'<td data-cell="{name}">'
                        + action_form(inner, token, session.step, "cellform")
                        + "</td>"
                    )
                else:
                    cells.append(
                        f'<td data-cell="{name}"><div class="cell inert {extra}">{label}</div></td>'
                    )
            rows.append("<tr>" + "".join(cells) + "</tr>")
        legend = (
            '<p class="legend"><span class="block red-square small"></span> your blocks '
            '<span class="block blue-circle small"></span> the robot\'s blocks. '
            "Click an empty cell to place a red block, a red block to remove it.</p>"
        )
        return f'<table class="grid" aria-label="grid">{"".join(rows)}</table>{legend}'


def _changed_cells(session: PlaySession) -> set[str]:
    """Cells the robot's last move changed (highlighted so a person sees the answer)."""
    ev = session.last.get("robot")
    if ev is None or ev.action is None or ev.step != session.step - 1:
        return set()
    m = _GRID_ACTION.fullmatch(action_words(ev.action))
    return {f"c{m.group(3)}{m.group(4)}"} if m else set()


# ------------------------------------------------------------------ kitchen
@dataclass
class Station:
    """A kitchen station of the board: its object name, kind and cell (``None`` if not placed)."""
    name: str
    kind: str
    xy: tuple[int, int] | None


@dataclass
class KitchenView:
    """The Overcooked kitchen, laid out from the file's actions."""

    cells: dict[str, tuple[int, int] | None]
    stations: dict[str, Station]
    agents: list[str]
    width: int = 0
    height: int = 0
    origin: tuple[int, int] = (0, 0)
    name: str = "overcooked"
    #: action (without parentheses) -> the tile it acts on (a cell or a station)
    target_of: dict[str, str] = field(default_factory=dict)

    @staticmethod
    def detect(t: Templates) -> KitchenView | None:
        """The kitchen view if the file's atoms describe an Overcooked kitchen, else ``None``."""
        cells: dict[str, tuple[int, int] | None] = {}
        stations: dict[str, Station] = {}
        agents: set[str] = set()
        target_of: dict[str, str] = {}
        seen_move = False
        for a in sorted({x for x in t.action if x is not None}):
            w = words(a)
            name = " ".join(w)
            if w[0] == "move" and len(w) == 4:
                seen_move = True
                agents.add(w[1])
                for c in w[2:]:
                    cells.setdefault(c, _xy(_CELL_XY, c))
                target_of[name] = w[3]
            elif w[0] in STATION_SCHEMAS and len(w) >= 4:
                agents.add(w[1])
                cells.setdefault(w[2], _xy(_CELL_XY, w[2]))
                stations.setdefault(w[3], Station(w[3], STATION_SCHEMAS[w[0]], _xy(_TAIL_XY, w[3])))
                target_of[name] = w[3]
            elif w[0] == "wait":
                agents.update(w[1:2])
        if not seen_move or not stations:
            return None
        view = KitchenView(cells, stations, sorted(agents), target_of=target_of)
        coords = [xy for xy in cells.values()] + [s.xy for s in stations.values()]
        if all(xy is not None for xy in coords):
            pts = [xy for xy in coords if xy is not None]
            floor = [xy for xy in cells.values() if xy is not None]
            x0, x1 = min(x for x, _ in pts), max(x for x, _ in pts)
            y0, y1 = min(y for _, y in pts), max(y for _, y in pts)
            # A kitchen is walled in: a floor cell on the bounding box's edge means the
            # wall beyond it has no station in it (and so no name); draw it anyway.
            x0 -= any(x == x0 for x, _ in floor)
            x1 += any(x == x1 for x, _ in floor)
            y0 -= any(y == y0 for _, y in floor)
            y1 += any(y == y1 for _, y in floor)
            view.origin = (x0, y0)
            view.width, view.height = x1 - x0 + 1, y1 - y0 + 1
        return view

    # facts of one state, read tolerantly (unknown atoms are simply not drawn here)
    def facts(self, atoms: Iterable[str]) -> dict[str, dict[str, str]]:
        """What the atoms say, per relation: where each cook is, what it holds, each station's
        content.
        """
        at: dict[str, str] = {}
        holding: dict[str, str] = {}
        station: dict[str, str] = {}
        delivered = ""
        for atom in atoms:
            w = words(atom)
            if w[0] == "at" and len(w) == 3:
                at[w[1]] = w[2]
            elif w[0] == "holding" and len(w) == 3:
                holding[w[1]] = _item(w[2])
            elif w[0] == "pot-empty" and len(w) == 2:
                station[w[1]] = "empty"
            elif w[0] == "pot-onions" and len(w) == 3:
                k = _number(w[2])
                station[w[1]] = f"{k} onion{'s' if k != '1' else ''}"
            elif w[0] == "pot-ready" and len(w) == 3:
                station[w[1]] = f"soup of {_number(w[2])} ready"
            elif w[0] == "counter-empty" and len(w) == 2:
                station[w[1]] = "empty"
            elif w[0] == "counter-holds" and len(w) == 3:
                station[w[1]] = _item(w[2])
            elif w[0] == "delivered" and len(w) == 2:
                delivered = f"soup of {_number(w[1])} served!"
        for s in self.stations.values():
            if s.kind == "serving" and delivered:
                station[s.name] = delivered
        return {"at": at, "holding": holding, "station": station}

    def board(self, session: PlaySession, token: str) -> str:
        """The Overcooked board: the kitchen's tiles with cooks, items and pots; moves are on the
        tiles.
        """
        f = self.facts(session.atoms)
        acts = human_actions_by_target(session.human_actions())
        on_tile: dict[str, list[ActionView]] = {}
        for name, a in acts.items():
            tile = self.target_of.get(name)
            if tile is not None:
                on_tile.setdefault(tile, []).append(a)
        summary = self._summary(f)
        if not self.width:
            return summary
        where: dict[tuple[int, int], str] = {}
        for c, xy in self.cells.items():
            if xy is not None:
                where[xy] = c
        for s in self.stations.values():
            if s.xy is not None:
                where[s.xy] = s.name
        occupant = {c: a for a, c in f["at"].items()}
        rows = []
        ox, oy = self.origin
        for y in range(oy, oy + self.height):
            tds = []
            for x in range(ox, ox + self.width):
                found = where.get((x, y))
                if found is None:
                    tds.append('<td class="tile wall"></td>')
                    continue
                name = found
                if name in self.stations:
                    s = self.stations[name]
                    state = f["station"].get(name, "")
                    inner = (
                        f'<span class="st-kind">{escape(STATION_LABEL[s.kind])}</span>'
                        f'<span class="st-state">{escape(state)}</span>'
                    )
                    cls = f"tile station st-{s.kind}"
                else:
                    agent = occupant.get(name)
                    inner = f'<span class="cell-name">{escape(name)}</span>'
                    if agent is not None:
                        held = f["holding"].get(agent, "")
                        inner += (
                            f'<span class="agent ag-{_role(agent)}" title="{escape(agent)}">'
                            f"{escape(agent[:1].upper())}</span>"
                            + (f'<span class="held">{escape(held)}</span>' if held else "")
                        )
                    cls = "tile floor"
                here = on_tile.get(name, [])
                if len(here) == 1:
                    btn = action_button(here[0], inner, "tilebtn")
                    tds.append(
                        f'<td class="{cls}" data-tile="{escape(name)}">'
                        + action_form(btn, token, session.step, "tileform")
                        + "</td>"
                    )
                else:
                    tds.append(f'<td class="{cls}" data-tile="{escape(name)}">{inner}</td>')
            rows.append("<tr>" + "".join(tds) + "</tr>")
        return f'<table class="kitchen" aria-label="kitchen">{"".join(rows)}</table>{summary}'

    def _summary(self, f: dict[str, dict[str, str]]) -> str:
        items = []
        for a in self.agents:
            held = f["holding"].get(a) or "nothing"
            items.append(
                f'<li><span class="agent small ag-{_role(a)}">{escape(a[:1].upper())}</span> '
                f"{escape(a)} at {escape(f['at'].get(a, '?'))}, holding {escape(held)}</li>"
            )
        for s in sorted(self.stations.values(), key=lambda s: s.name):
            state = f["station"].get(s.name)
            if state:
                items.append(f"<li>{escape(s.kind)} {escape(s.name)}: {escape(state)}</li>")
        return f'<ul class="kitchen-facts">{"".join(items)}</ul>'


def _xy(pattern: re.Pattern[str], name: str) -> tuple[int, int] | None:
    m = pattern.fullmatch(name)
    if m is None:
        return None
    x, y = (m.group(1), m.group(2)) if m.group(1) is not None else (m.group(3), m.group(4))
    return int(x), int(y)


def _number(obj: str) -> str:
    m = _DIGITS.search(obj)
    return m.group(1) if m else obj


def _item(obj: str) -> str:
    if obj.startswith("soup"):
        return f"soup ({_number(obj)} onions)"
    return obj


def _role(agent: str) -> str:
    return "robot" if agent == "robot" else "human" if agent == "human" else "other"


# ------------------------------------------------------------------ generic
@dataclass
class GenericView:
    """Any domain: the true atoms of the current state grouped by predicate."""

    name: str = "generic"

    def board(self, session: PlaySession, token: str) -> str:
        """The board of any domain: the true atoms grouped by predicate, and the action list."""
        groups: dict[str, list[str]] = {}
        for atom in session.atoms:
            w = words(atom)
            groups.setdefault(w[0], []).append(" ".join(w[1:]) or "true")
        if not groups:
            t, v = session.t, session.controller.vertex
            if t.state_atoms is None:  # a bare parity game: only vertices have names
                name = t.vertex_name[v]
                label = f" ({escape(name)})" if name else ""
                return f'<p class="vertex">vertex {int(t.vertex_id[v])}{label}</p>'
            return '<p class="atoms-empty">No atom is true in this state.</p>'
        rows = "".join(
            f'<tr><th>{escape(p)}</th><td>{"".join(f"<code>{escape(x)}</code> " for x in args)}'
            "</td></tr>"
            for p, args in sorted(groups.items())
        )
        return f'<table class="atoms" aria-label="true atoms">{rows}</table>'


def detect_view(t: Templates) -> View:
    """The most specific view whose shape the file's actions and atoms fit."""
    grid = GridView.detect(t)
    if grid is not None:
        return grid
    kitchen = KitchenView.detect(t)
    if kitchen is not None:
        return kitchen
    return GenericView()


# ------------------------------------------------------------------ page
def sparkline(freqs: Sequence[float], alpha: float, width: int = 260, height: int = 64) -> str:
    """Violation frequency after each human move (last 100) against the α line."""
    pts = list(freqs)[-100:]
    scale = max([alpha, *pts, 0.1])

    def y(v: float) -> float:
        return round(height - 4 - (height - 8) * v / scale, 1)

    line = ""
    if pts:
        step = (width - 8) / max(len(pts) - 1, 1)
        coords = " ".join(f"{round(4 + i * step, 1)},{y(v)}" for i, v in enumerate(pts))
        line = f'<polyline class="freq" points="{coords}"/>'
    ay = y(alpha)
    return (
        f'<svg class="spark" viewBox="0 0 {width} {height}" width="{width}" height="{height}" '
        f'role="img" aria-label="violation frequency against alpha">'
        f'<line class="alpha" x1="4" x2="{width - 4}" y1="{ay}" y2="{ay}"/>{line}</svg>'
    )


def progress_panel(session: PlaySession) -> str:
    """The panel of how often each task has reached its goal so far."""
    p = session.progress
    rows = [
        f'<tr><th>robot\'s task</th><td id="robot-goals">goal reached {p.robot_goals}×'
        f"{' (now)' if session.robot_goal_now() else ''}</td></tr>"
    ]
    if session.ht is not None:
        now = " (now)" if session.human_goal_now() else ""
        rows.append(
            '<tr><th>your task</th><td id="human-goals">'
            f"goal reached {p.human_goals}×{now}</td></tr>"
        )
    if p.soups:
        soups = ", ".join(
            f"{n}× {k} onion{'s' if k != 1 else ''}" for k, n in sorted(p.soups.items())
        )
        spec = session.soup
        if spec is not None:
            robot = f"robot's recipe {spec.robot}" if spec.robot else "robot's task"
            yours = f"yours {spec.human}" if spec.human else "your task"
            soups += f" — {robot} met {p.soups_robot}×"
            if spec.human is not None or session.ht is not None:
                soups += f", {yours} met {p.soups_human}×"
        rows.append(f"<tr><th>soups</th><td>{escape(soups)}</td></tr>")
    freq = session.controller.frequency
    state = "on" if session.controller.feedback_on else "off"
    rows.append(
        f"<tr><th>violations</th><td>{p.violating_moves} of {p.human_moves} moves</td></tr>"
        f'<tr><th>frequency</th><td id="frequency">{freq:.3f} vs α = {session.alpha:g} '
        f'(feedback <b id="feedback-mode">{state}</b>)</td></tr>'
    )
    window = (
        f"over your last {session.window} moves" if session.window is not None else "over all moves"
    )
    return (
        '<section class="progress"><h2>Progress</h2>'
        f'<table>{"".join(rows)}</table>{sparkline(p.frequencies, session.alpha)}'
        f'<p class="note">Frequency: moves that broke the template, {window}. The robot asks '
        "for the template's actions while it exceeds α.</p></section>"
    )


def controls(session: PlaySession, token: str) -> str:
    """The controls: the feedback threshold α and a restart button."""
    return (
        '<section class="controls">'
        '<form method="post" action="/alpha" class="js alphaform">'
        f'<input type="hidden" name="token" value="{escape(token)}">'
        '<label for="alpha-input">feedback threshold α</label>'
        '<input type="number" name="alpha" min="0" max="1" step="any" '
        f'value="{session.alpha:g}" id="alpha-input" required>'
        '<button type="submit" class="small" id="alpha-set">set</button></form>'
        '<form method="post" action="/restart" class="js" '
        'data-confirm="Start a new game? (This one stays in the log.)">'
        f'<input type="hidden" name="token" value="{escape(token)}">'
        '<button type="submit" id="restart" class="small">restart</button></form>'
        "</section>"
    )


def turn_panel(session: PlaySession, token: str) -> str:
    """The panel of whose turn it is, the robot's last move and the feedback."""
    out = []
    last = session.last.get("robot")
    if last is not None and last.action is not None:
        fresh = " fresh" if last.step == session.step - 1 else ""
        # tier > 1: no template-allowed move at that vertex (outside the cooperative
        # region), so the robot used a fallback (hrli.runtime.robot); say so
        note = (
            ' <span class="note">(no move of its template was possible there)</span>'
            if last.tier > 1
            else ""
        )
        out.append(
            f'<p class="robot-said{fresh}" id="robot-said">The robot: '
            f"<b>{escape(action_words(last.action))}</b>{note}</p>"
        )
    if session.turn == "robot":
        out.append(
            '<p class="turn robot-turn" id="turn">The robot is thinking…</p>'
            '<form method="post" action="/robot" class="js robotform">'
            f"{hidden(token, session.step)}"
            '<button type="submit" class="small">let the robot move</button></form>'
        )
    else:
        out.append('<p class="turn human-turn" id="turn">Your turn.</p>')
        fb = session.feedback
        if fb.given:
            msgs = "".join(f'<li class="message">{escape(m)}</li>' for m in fb.messages)
            out.append(
                f'<div id="feedback" class="feedback" role="status"><h2>The robot says</h2>'
                f"<ul>{msgs}</ul></div>"
            )
    return "".join(out)


def fragment(session: PlaySession, view: View, token: str) -> str:
    """The part of the page that changes with every move (``<main id="game">``)."""
    with session.lock:
        log = escape(session.log.path.rsplit("/", 1)[-1]) if session.log is not None else "off"
        return (
            f'<main id="game" data-turn="{session.turn}" data-step="{session.step}" '
            f'data-delay="{session.robot_delay}" data-game="{session.game}">'
            f'<section class="board">{view.board(session, token)}</section>'
            f'<aside class="side">{turn_panel(session, token)}{action_list(session, token)}'
            f"{progress_panel(session)}{controls(session, token)}"
            f'<p class="meta">game {session.game} · step {session.step} · seed {session.seed}'
            f" · log {log}</p></aside></main>"
        )


def page(session: PlaySession, view: View, token: str, title: str) -> str:
    """The whole HTML page of the game."""
    return (
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>hrli play — {escape(title)}</title>"
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        '<link rel="stylesheet" href="/static/play.css">'
        '<script src="/static/play.js" defer></script></head><body>'
        f'<header><h1>hrli play <small>{escape(title)} · {escape(view.name)} view</small></h1>'
        "<p>You play the human; the robot adapts within its template and tells you "
        "when your moves keep breaking yours.</p></header>"
        '<div id="error" role="alert" hidden></div>'
        f"{fragment(session, view, token)}</body></html>"
    )
