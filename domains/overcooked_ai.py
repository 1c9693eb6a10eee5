"""Overcooked-AI layouts to turn-based PDDL: any ``.layout`` file, and the five classic kitchens.

Overcooked-AI (Carroll et al., *On the Utility of Learning about Humans for
Human-AI Coordination*, NeurIPS 2019) describes a kitchen in a ``.layout``
file: a Python literal dict whose ``grid`` is a string of rows of

    X counter   O onion dispenser   T tomato dispenser   P pot
    D dish dispenser   S serving station   1 2 the cooks' start cells   ' ' floor

plus the orders (``start_all_orders``, ``start_bonus_orders``) and reward
and timing parameters.  :func:`read_layout` reads that format (with
:func:`ast.literal_eval`, never ``eval``) from the package's files or from
any user file; :func:`problem_text` writes the PDDL problem of the layout for
the turn-based kitchen domain of ``domains/overcooked/domain.pddl`` (the same
rules for every layout: several pots, dispensers and serving stations are
several objects of their types); :func:`task_text` writes the three Table I
tasks of the paper (Section V).  ``docs/overcooked-ai.md`` describes the
abstraction: what the model keeps, what it drops, and the state counts.

Cook 1 is the robot and cook 2 the human.  A layout the model cannot express
(a tomato dispenser or a tomato order, one cook or more than two, a custom
start state, a pot size other than three) is refused with an error that names
the feature, the file, the line and the column.

This module is neutral: it imports nothing from hrli but :mod:`hrli.errors`
and :mod:`hrli.fileio`, so the compiler, the runtime's bridges and the CLI
may all use it.
"""

from __future__ import annotations

import ast
import os
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hrli.errors import (
    HrliError,
    SourceError,
    SourcePos,
    UnsupportedFeatureError,
    did_you_mean,
)
from hrli.fileio import write_text_atomic

#: The five layouts of Carroll et al. (2019), bundled with their Table I tasks.
CLASSIC = (
    "cramped_room",
    "asymmetric_advantages",
    "coordination_ring",
    "forced_coordination",
    "counter_circuit",
)
#: Table I of the paper: scenario -> (robot's recipe, human's recipe) as soup sizes.
SCENARIOS: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {
    "identical": ((3,), (3,)),
    "incompatible": ((3,), (2,)),
    "compatible": ((2, 3), (1, 2)),
}
#: The pot's capacity in Overcooked-AI (``Recipe.MAX_NUM_INGREDIENTS``), and so the largest soup.
POT_CAPACITY = 3
TILES = {
    "X": "counter",
    "O": "onion",
    "T": "tomato",
    "P": "pot",
    "D": "dish",
    "S": "serving",
    " ": "floor",
}
#: station kind -> (PDDL type, object-name prefix); the prefixes are those of
#: the hand-written cramped room (domains/overcooked/problem.pddl).
STATION_TYPES = {
    "pot": ("pot", "pot"),
    "onion": ("onion-dispenser", "onion"),
    "dish": ("dish-dispenser", "dish"),
    "serving": ("serving", "serve"),
    "counter": ("counter", "counter"),
}
#: keys of a layout file the model reads, or may ignore because they only set
#: rewards, cooking times or reward shaping (none of which the model has).
KNOWN_KEYS = {
    "grid",
    "start_all_orders",
    "start_bonus_orders",
    "rew_shaping_params",
    "onion_value",
    "tomato_value",
    "onion_time",
    "tomato_time",
    "cook_time",
    "delivery_reward",
    "recipe_values",
    "recipe_times",
    "order_bonus",
    "num_items_for_soup",
    "max_num_ingredients",
}
Cell = tuple[int, int]
_STEPS = ((0, -1), (0, 1), (1, 0), (-1, 0))


class LayoutError(SourceError):
    """A ``.layout`` file that is not in Overcooked-AI's format."""

    kind = "error"


@dataclass(frozen=True)
class Layout:
    """One kitchen read from a ``.layout`` file; coordinates are (x, y), x the column.

    ``terrain`` holds the grid rows with the cooks' digits replaced by floor;
    ``starts`` the cooks' start cells (cook 1, the robot; cook 2, the human);
    ``orders`` the soup sizes of ``start_all_orders`` (empty: the file names
    none, and every soup is an order).
    """

    name: str
    path: str
    terrain: tuple[str, ...]
    starts: tuple[Cell, Cell]
    orders: tuple[int, ...] = ()
    params: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def width(self) -> int:
        """Number of columns."""
        return len(self.terrain[0])

    @property
    def height(self) -> int:
        """Number of rows."""
        return len(self.terrain)

    def tile(self, xy: Cell) -> str:
        """The layout character at ``xy`` (``" "`` is floor)."""
        x, y = xy
        return self.terrain[y][x]

    def cells(self, kind: str) -> list[Cell]:
        """Every cell of one tile kind (``"floor"``, ``"pot"``, …), row by row."""
        return [
            (x, y)
            for y, row in enumerate(self.terrain)
            for x, c in enumerate(row)
            if TILES[c] == kind
        ]

    def neighbours(self, xy: Cell) -> list[Cell]:
        """The cells next to ``xy`` (up, down, left, right) inside the grid."""
        x, y = xy
        return [
            (x + dx, y + dy)
            for dx, dy in _STEPS
            if 0 <= x + dx < self.width and 0 <= y + dy < self.height
        ]

    def floor_neighbours(self, xy: Cell) -> list[Cell]:
        """The floor cells next to ``xy``."""
        return [n for n in self.neighbours(xy) if self.tile(n) == " "]

    @property
    def grid(self) -> list[str]:
        """The grid as Overcooked-AI's ``OvercookedGridworld.from_grid`` takes it (cooks drawn)."""
        rows = [list(r) for r in self.terrain]
        for i, (x, y) in enumerate(self.starts):
            rows[y][x] = str(i + 1)
        return ["".join(r) for r in rows]


# ------------------------------------------------------------------ reading
def read_layout(source: str | os.PathLike[str], *, text: str | None = None) -> Layout:
    """Read a ``.layout`` file (Overcooked-AI's format); ``text`` overrides the file's contents.

    Errors name the file, line and column: a syntax error, a grid that is
    not a rectangle of known tiles, a floor cell on the border, and every
    feature the model cannot express (:data:`KNOWN_KEYS`, tomatoes, cooks).
    """
    path = os.fspath(source)
    if text is None:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise HrliError(f"cannot read {path}: {exc.strerror}") from None
    lines = text.splitlines()

    def at(line: int, col: int) -> SourcePos:
        return SourcePos(path, line, col)

    def src(line: int) -> str | None:
        return lines[line - 1] if 0 < line <= len(lines) else None

    try:
        tree = ast.parse(text, filename=path, mode="eval")
    except SyntaxError as exc:
        line, col = exc.lineno or 1, exc.offset or 1
        raise LayoutError(f"not a Python literal: {exc.msg}", at(line, col),
                          source_line=src(line)) from None
    body = tree.body
    if not isinstance(body, ast.Dict):
        raise LayoutError("a layout file is one dict literal { ... }",
                          at(body.lineno, body.col_offset + 1), source_line=src(body.lineno))
    values: dict[str, Any] = {}
    nodes: dict[str, ast.expr] = {}
    for key_node, value_node in zip(body.keys, body.values, strict=True):
        if not (isinstance(key_node, ast.Constant) and isinstance(key_node.value, str)):
            node = key_node if key_node is not None else value_node
            raise LayoutError("every key of a layout must be a string",
                              at(node.lineno, node.col_offset + 1), source_line=src(node.lineno))
        key = key_node.value
        try:
            values[key] = ast.literal_eval(value_node)
        except ValueError:
            raise LayoutError(f"the value of {key!r} is not a literal",
                              at(value_node.lineno, value_node.col_offset + 1),
                              source_line=src(value_node.lineno)) from None
        nodes[key] = key_node
    name = Path(path).stem

    def key_pos(key: str) -> SourcePos:
        node = nodes[key]
        return at(node.lineno, node.col_offset + 1)

    for key in values:
        if key not in KNOWN_KEYS:
            message = (
                f"layout key {key!r} is not supported by the turn-based model"
                + (" (a custom start state: the model starts from the grid)"
                   if key == "start_state" else "")
            )
            raise UnsupportedFeatureError(message, key_pos(key), source_line=src(nodes[key].lineno),
                                          hint=did_you_mean(key, KNOWN_KEYS))
    if "grid" not in values:
        raise LayoutError("the layout has no 'grid'", at(1, 1), source_line=src(1))
    grid = values["grid"]
    if not isinstance(grid, str):
        raise LayoutError("'grid' must be a string", key_pos("grid"),
                          source_line=src(nodes["grid"].lineno))
    size = values.get("max_num_ingredients", values.get("num_items_for_soup", POT_CAPACITY))
    if size != POT_CAPACITY:
        key = "max_num_ingredients" if "max_num_ingredients" in values else "num_items_for_soup"
        raise UnsupportedFeatureError(
            f"a pot of {size!r} ingredients: the model's pot holds {POT_CAPACITY} "
            "(the Table I recipes need 3-onion soups)",
            key_pos(key), source_line=src(nodes[key].lineno))

    grid_node = body.values[list(values).index("grid")]
    positions = _string_positions(grid_node, lines, grid)
    terrain, starts = _read_grid(grid, positions, path, lines)
    orders = _read_orders(values, nodes, body, path, lines)
    return Layout(name, path, terrain, starts, orders, values)


def _string_positions(node: ast.expr, lines: list[str], value: str) -> list[tuple[int, int]] | None:
    """(line, column) in the file of every character of a string literal, or None.

    Exact for a plain (possibly triple-quoted) literal without escapes, the
    form every layout file uses; otherwise errors fall back to the literal's
    first line.
    """
    line, col = node.lineno, node.col_offset  # col: 0-based, at the opening quote
    text = lines[line - 1] if line <= len(lines) else ""
    rest = text[col:]
    quote = next((q for q in ('"""', "'''", '"', "'") if rest.startswith(q)), None)
    if quote is None:
        return None
    col += len(quote)
    out: list[tuple[int, int]] = []
    for ch in value:
        if line > len(lines):
            return None
        row = lines[line - 1]
        if ch == "\n":
            if col != len(row):
                return None
            out.append((line, col + 1))
            line, col = line + 1, 0
            continue
        if col >= len(row) or row[col] != ch:
            return None  # an escape or a concatenation: positions are not exact
        out.append((line, col + 1))
        col += 1
    return out


def _read_grid(
    grid: str, positions: list[tuple[int, int]] | None, path: str, lines: list[str]
) -> tuple[tuple[str, ...], tuple[Cell, Cell]]:
    """Rows as Overcooked-AI cleans them (each stripped), checked tile by tile."""
    rows: list[str] = []
    where: list[list[tuple[int, int]]] = []
    offset = 0
    for raw in grid.split("\n"):
        lead = len(raw) - len(raw.lstrip())
        row = raw.strip()
        start = offset + lead
        if positions is not None:
            where.append([positions[start + i] for i in range(len(row))])
        rows.append(row)
        offset += len(raw) + 1

    def fail(message: str, r: int, x: int, cls: type[SourceError] = LayoutError) -> SourceError:
        if positions is not None and r < len(where) and x < len(where[r]):
            line, col = where[r][x]
        elif positions is not None and r < len(where) and where[r]:
            line, col = where[r][-1]
        else:
            line, col = 1, 1
        return cls(message, SourcePos(path, line, col),
                   source_line=lines[line - 1] if line <= len(lines) else None)

    if not rows or not rows[0]:
        raise fail("the grid is empty", 0, 0)
    width = len(rows[0])
    starts: dict[str, Cell] = {}
    out_rows: list[str] = []
    for y, row in enumerate(rows):
        if len(row) != width:
            raise fail(f"grid row {y} has {len(row)} tiles, row 0 has {width}: "
                       "the grid must be a rectangle", y, min(len(row), width))
        cleaned = []
        for x, c in enumerate(row):
            if c.isdigit() and c != "0":
                if c not in "12":
                    raise fail(f"cook {c}: the turn-based model has exactly two cooks "
                               "(1, the robot, and 2, the human)", y, x, UnsupportedFeatureError)
                if c in starts:
                    raise fail(f"cook {c} appears twice in the grid", y, x)
                starts[c] = (x, y)
                c = " "
            elif c == "T":
                raise fail("a tomato dispenser (T): the model's soups are onion soups only",
                           y, x, UnsupportedFeatureError)
            elif c not in TILES:
                raise fail(f"unknown tile {c!r} (known: X O T P D S, 1 2 and space)", y, x)
            border = y in (0, len(rows) - 1) or x in (0, width - 1)
            if c == " " and border:
                raise fail("a floor cell on the grid's border: a cook could walk off the map",
                           y, x)
            cleaned.append(c)
        out_rows.append("".join(cleaned))
    for cook in "12":
        if cook not in starts:
            raise fail(f"the grid has no cook {cook}: the turn-based model has exactly two "
                       "cooks", 0, 0, UnsupportedFeatureError)
    return tuple(out_rows), (starts["1"], starts["2"])


def _read_orders(
    values: dict[str, Any], nodes: dict[str, ast.expr], body: ast.Dict, path: str, lines: list[str]
) -> tuple[int, ...]:
    """Soup sizes of ``start_all_orders``; every order (bonus orders too) must be onions only."""
    sizes: set[int] = set()
    keys = list(values)
    for key in ("start_all_orders", "start_bonus_orders"):
        if key not in values:
            continue
        node = body.values[keys.index(key)]
        orders = values[key]
        items = node.elts if isinstance(node, ast.List | ast.Tuple) else []
        if not isinstance(orders, list | tuple):
            raise LayoutError(f"{key!r} must be a list of orders",
                              SourcePos(path, node.lineno, node.col_offset + 1),
                              source_line=lines[node.lineno - 1])
        for i, order in enumerate(orders):
            spot = items[i] if i < len(items) else node
            pos = SourcePos(path, spot.lineno, spot.col_offset + 1)
            source = lines[spot.lineno - 1]
            ingredients = order.get("ingredients") if isinstance(order, dict) else None
            if not isinstance(ingredients, list | tuple) or not ingredients:
                raise LayoutError("an order is a dict {'ingredients': [...]}", pos,
                                  source_line=source)
            if any(ing != "onion" for ing in ingredients):
                other = next(ing for ing in ingredients if ing != "onion")
                raise UnsupportedFeatureError(
                    f"an order with {other!r}: the model's soups are onion soups only",
                    pos, source_line=source)
            if len(ingredients) > POT_CAPACITY:
                raise UnsupportedFeatureError(
                    f"an order of {len(ingredients)} onions: a pot holds {POT_CAPACITY}",
                    pos, source_line=source)
            if key == "start_all_orders":
                sizes.add(len(ingredients))
    return tuple(sorted(sizes))


# ------------------------------------------------------------------ the abstraction
def regions(layout: Layout) -> list[set[Cell]]:
    """The connected regions of floor, in the order of their first cell."""
    seen: set[Cell] = set()
    out: list[set[Cell]] = []
    for start in layout.cells("floor"):
        if start in seen:
            continue
        region = {start}
        todo = deque([start])
        while todo:
            for n in layout.floor_neighbours(todo.popleft()):
                if n not in region:
                    region.add(n)
                    todo.append(n)
        seen |= region
        out.append(region)
    return out


def _distances(layout: Layout, sources: Iterable[Cell]) -> dict[Cell, int]:
    dist = {s: 0 for s in sources}
    todo = deque(dist)
    while todo:
        c = todo.popleft()
        for n in layout.floor_neighbours(c):
            if n not in dist:
                dist[n] = dist[c] + 1
                todo.append(n)
    return dist


def station_ranking(layout: Layout, kind: str) -> list[Cell]:
    """Stations of one kind that a cook can reach, best first (the order the model keeps them).

    A station that joins floor regions the cooks cannot otherwise cross
    (forced_coordination's middle counters) comes first, since without one
    the cooks cannot hand anything over; then the most central one: the
    smallest sum, over every floor cell of the regions it touches, of the
    walking distance to a cell next to it.  Ties go to the first in reading
    order (row, then column).  On the cramped room this ranks the
    bottom-middle counter first, the hand-written model's choice.
    """
    parts = regions(layout)
    region_of = {c: i for i, r in enumerate(parts) for c in r}
    scored = []
    for xy in layout.cells(kind):
        access = layout.floor_neighbours(xy)
        if not access:
            continue
        touched = sorted({region_of[c] for c in access})
        dist = _distances(layout, access)
        total = sum(dist[c] for i in touched for c in parts[i])
        scored.append((-len(touched), total, xy[1], xy[0], xy))
    return [s[-1] for s in sorted(scored)]


def counter_ranking(layout: Layout) -> list[Cell]:
    """The counters a cook can reach, in the order the model keeps them (see station_ranking)."""
    return station_ranking(layout, "counter")


def reachable_stations(layout: Layout, kind: str) -> list[Cell]:
    """Stations of one kind next to some floor cell (the others can never be used)."""
    return [xy for xy in layout.cells(kind) if layout.floor_neighbours(xy)]


#: The largest estimated state count (:func:`estimated_states`) for which the
#: model keeps a counter and every pot; see :func:`model`.
STATE_BUDGET = 250_000
#: Values of one hand: empty, onion, dish, or a soup of 1, 2 or 3 onions.
HAND_VALUES = 3 + POT_CAPACITY
#: Values of one pot: empty, k onions not started, or a ready soup of k.
POT_VALUES = 1 + 2 * POT_CAPACITY
#: Values of one counter: empty or one item.
COUNTER_VALUES = HAND_VALUES


@dataclass(frozen=True)
class Model:
    """What the PDDL problem of a layout keeps: its pots and counters, and the names of things."""

    layout: Layout
    pots: tuple[Cell, ...]
    counters: tuple[Cell, ...]

    def cell_name(self, xy: Cell) -> str:
        """The PDDL object of cell ``xy``: ``c<x><y>``, or ``c<x>_<y>`` on grids wider or taller
        than 10.
        """
        x, y = xy
        if self.layout.width <= 10 and self.layout.height <= 10:
            return f"c{x}{y}"
        return f"c{x}_{y}"

    def station_name(self, kind: str, xy: Cell) -> str:
        """The PDDL object of the station of ``kind`` at ``xy`` (its type's prefix and the cell's
        coordinates).
        """
        prefix = STATION_TYPES[kind][1]
        return prefix + self.cell_name(xy)[1:]

    def stations(self) -> list[tuple[str, Cell]]:
        """(kind, cell) of every modelled station, in the domain's type order."""
        out: list[tuple[str, Cell]] = [("pot", xy) for xy in self.pots]
        for kind in ("onion", "dish", "serving"):
            out += [(kind, xy) for xy in reachable_stations(self.layout, kind)]
        out += [("counter", xy) for xy in self.counters]
        return out

    def estimated_states(self) -> int:
        """:func:`estimated_states` of this model."""
        return estimated_states(self.layout, len(self.pots), len(self.counters))


def position_pairs(layout: Layout) -> int:
    """Ordered cells (robot, human) the two cooks can occupy together."""
    parts = regions(layout)
    region_of = {c: i for i, r in enumerate(parts) for c in r}
    robot, human = (region_of[c] for c in layout.starts)
    if robot == human:
        n = len(parts[robot])
        return n * (n - 1)
    return len(parts[robot]) * len(parts[human])


def estimated_states(layout: Layout, pots: int, counters: int) -> int:
    """An upper estimate of the turn-based state count: the product of the parts, two turns.

    Positions × hands × pots × counters × 2; the exact count is somewhat
    lower (unreachable combinations, one mover after a delivery), e.g.
    90,720 against 79,380 on the cramped room.
    """
    return (
        2 * position_pairs(layout) * HAND_VALUES**2 * POT_VALUES**pots
        * COUNTER_VALUES**counters
    )


def _needed_counters(layout: Layout) -> int:
    """1 when the cooks start in regions that a counter joins, and no pot does: they must
    hand over through a counter; else 0."""
    parts = regions(layout)
    region_of = {c: i for i, r in enumerate(parts) for c in r}
    pair = {region_of[c] for c in layout.starts}
    if len(pair) == 1:
        return 0

    def joins(xy: Cell) -> bool:
        return pair <= {region_of[c] for c in layout.floor_neighbours(xy)}

    if any(joins(xy) for xy in reachable_stations(layout, "pot")):
        return 0
    return 1 if any(joins(xy) for xy in counter_ranking(layout)) else 0


def model(
    layout: Layout,
    counters: int | Sequence[Cell] | None = None,
    pots: int | None = None,
    budget: int = STATE_BUDGET,
) -> Model:
    """The abstraction of ``layout``: which pots and counters the model keeps.

    ``counters`` is how many of :func:`counter_ranking`'s counters to keep,
    or their cells; ``pots`` how many of the ranked pots.  Left to None, the
    model starts from every pot and one counter and, while
    :func:`estimated_states` exceeds ``budget``, drops the counter (unless
    the cooks can only hand over through it), then pots down to one.  The
    counters and pots left out are walls of the model (the bridge checks
    that nobody uses them).  Every dispenser and serving station a cook can
    reach is kept.  A layout without a reachable pot, onion dispenser, dish
    dispenser or serving station cannot serve a soup: refused.
    """
    for kind in ("pot", "onion", "dish", "serving"):
        if not reachable_stations(layout, kind):
            raise HrliError(
                f"{layout.path}: no {STATION_TYPES[kind][0]} next to a floor cell, "
                "so no soup can ever be served"
            )
    ranking = counter_ranking(layout)
    pot_ranking = station_ranking(layout, "pot")
    if pots is not None and not 1 <= pots <= len(pot_ranking):
        raise HrliError(
            f"{layout.path}: {pots} pots asked for; the layout has {len(pot_ranking)} "
            "that a cook can reach (at least one is needed)"
        )
    n_pots = len(pot_ranking) if pots is None else pots
    if counters is None:
        n_counters = min(1, len(ranking))
        floor = _needed_counters(layout)
        while estimated_states(layout, n_pots, n_counters) > budget:
            if n_counters > floor:
                n_counters -= 1
            elif pots is None and n_pots > 1:
                n_pots -= 1
            else:
                break
        chosen: tuple[Cell, ...] = tuple(ranking[:n_counters])
    elif isinstance(counters, int):
        if counters < 0:
            raise HrliError(f"{layout.path}: the number of counters must be ≥ 0, not {counters}")
        if counters > len(ranking):
            raise HrliError(
                f"{layout.path}: {counters} counters asked for; the layout has "
                f"{len(ranking)} that a cook can reach"
            )
        chosen = tuple(ranking[:counters])
    else:
        chosen = tuple(sorted({(int(x), int(y)) for x, y in counters}, key=lambda c: (c[1], c[0])))
        for xy in chosen:
            if xy not in ranking:
                raise HrliError(
                    f"{layout.path}: ({xy[0]}, {xy[1]}) is not a counter a cook can reach"
                )
    kept_pots = tuple(sorted(pot_ranking[:n_pots], key=lambda c: (c[1], c[0])))
    return Model(layout, kept_pots, chosen)


# ------------------------------------------------------------------ writing PDDL
def domain_text() -> str:
    """The kitchen's rules: ``domains/overcooked/domain.pddl``, the same for every layout."""
    return (Path(__file__).parent / "overcooked" / "domain.pddl").read_text(encoding="utf-8")


def problem_text(m: Model) -> str:
    """The PDDL problem of a layout's model (the format of domains/overcooked/problem.pddl)."""
    lay = m.layout
    floor = lay.cells("floor")
    names = {xy: m.cell_name(xy) for xy in floor}
    out = [
        f"; Overcooked-AI layout {lay.name} ({lay.width} wide x {lay.height} high), generated",
        f"; by hrli.domains.overcooked_ai from {Path(lay.path).name}; do not edit.",
        ";",
    ]
    legend = {"P": "pot", "O": "onion dispenser", "D": "dish dispenser", "S": "serving station"}
    out.append(";        x=" + " ".join(str(x % 10) for x in range(lay.width)))
    for y, row in enumerate(lay.grid):
        out.append(f";   y={y % 10}    " + " ".join("." if c == " " else c for c in row))
    kept = ", ".join(m.station_name("counter", xy) for xy in m.counters) or "none"
    walls = [m.station_name("pot", xy) for xy in reachable_stations(lay, "pot") if xy not in m.pots]
    out += [
        ";",
        ";   " + "; ".join(f"{k} {v}" for k, v in legend.items()),
        f";   X counter; the counters that hold items: {kept} (the others are walls)",
        *([f";   pots left out of the model (walls here): {', '.join(walls)}"] if walls else []),
        ";   . floor; 1 the robot's start, 2 the human's",
        "",
        f"(define (problem {lay.name.replace('_', '-')})",
        "  (:domain overcooked)",
        "  (:objects",
        "    robot human - agent",
        "    " + " ".join(names[c] for c in floor) + " - cell",
    ]
    stations = m.stations()
    for kind in ("pot", "onion", "dish", "serving", "counter"):
        objs = [m.station_name(k, xy) for k, xy in stations if k == kind]
        if objs:
            out.append(f"    {' '.join(objs)} - {STATION_TYPES[kind][0]}")
    sizes = range(1, POT_CAPACITY + 1)
    out += [
        "    " + " ".join(f"o{k}" for k in sizes) + " - num",
        "    " + " ".join(f"soup{k}" for k in sizes) + " - soup)",
        "  (:init",
        "    ; walkable neighbours (both directions)",
    ]
    pairs = []
    for c in floor:
        for n in lay.floor_neighbours(c):
            if c < n:
                pairs.append((c, n))
    pairs.sort(key=lambda p: (p[0][1] != p[1][1], p[0][1], p[0][0], p[1][1], p[1][0]))
    for a, b in pairs:
        out.append(f"    (adjacent {names[a]} {names[b]}) (adjacent {names[b]} {names[a]})")
    out.append("    ; stations and the floor cells from which each can be reached")
    for kind, xy in stations:
        for c in sorted(lay.floor_neighbours(xy), key=lambda c: (c[1], c[0])):
            out.append(f"    (next-to {names[c]} {m.station_name(kind, xy)})")
    out += [
        f"    ; onion counts: a pot holds at most {POT_CAPACITY}",
        "    (first-num o1) "
        + " ".join(f"(succ o{k} o{k + 1})" for k in sizes if k < POT_CAPACITY),
        "    " + " ".join(f"(soup-size soup{k} o{k})" for k in sizes),
        "    ; dynamic state",
    ]
    robot, human = lay.starts
    out.append(f"    (at robot {names[robot]}) (at human {names[human]})")
    free = [names[c] for c in floor if c not in (robot, human)]
    out.append("    " + " ".join(f"(free {c})" for c in free))
    out.append("    (hand-empty robot) (hand-empty human)")
    out.append("    " + " ".join(f"(pot-empty {m.station_name('pot', xy)})" for xy in m.pots))
    if m.counters:
        out.append("    " + " ".join(f"(counter-empty {m.station_name('counter', xy)})"
                                     for xy in m.counters))
    out += ["    )", "  (:goal (and)))", ""]
    return "\n".join(out)


_ACTIONS = (
    "move(%s, ...) wait(%s)\n"
    "               pick-onion(%s, ...) take-dish(%s, ...)\n"
    "               put-onion(%s, ...) add-onion(%s, ...) start-cooking(%s, ...)\n"
    "               plate-soup(%s, ...) put-down(%s, ...) pick-up(%s, ...)\n"
    "               deliver(%s, ...)"
)


def recipe_formula(sizes: Sequence[int]) -> str:
    """``G F delivered(o3)``, or ``G F (delivered(o2) | delivered(o3))`` for several sizes."""
    atoms = [f"delivered(o{k})" for k in sizes]
    return "G F " + (atoms[0] if len(atoms) == 1 else "(" + " | ".join(atoms) + ")")


def task_text(scenario: str, layout_name: str) -> str:
    """A Table I task file (the paper's Section V) for any generated layout."""
    if scenario not in SCENARIOS:
        raise HrliError(f"no Table I scenario {scenario!r}; choose one of: {', '.join(SCENARIOS)}")
    robot, human = SCENARIOS[scenario]

    def show(sizes: tuple[int, ...]) -> str:
        if len(sizes) == 1:
            return f"={sizes[0]}"
        return f">={sizes[0]}" if sizes[-1] == POT_CAPACITY else f"<={sizes[-1]}"

    return (
        f"# Overcooked-AI layout {layout_name}, generated by hrli.domains.overcooked_ai.\n"
        f"# Table I, {scenario} recipes: robot {show(robot)} onions, human {show(human)} onions.\n"
        "# delivered(k) holds exactly in the state reached by serving a soup of k onions,\n"
        "# so \"G F delivered(...)\" asks for such soups again and again.\n\n"
        "# Both agents share every schema; the first argument says who acts.\n"
        f"players robot: {_ACTIONS % (('robot',) * 11)}\n"
        f"players human: {_ACTIONS % (('human',) * 11)}\n"
        "first human\n\n"
        f"robot: {recipe_formula(robot)}\n"
        f"human: {recipe_formula(human)}\n"
    )


# ------------------------------------------------------------------ bundled layouts
def layout_path(name: str) -> Path:
    """Where a classic layout's file is bundled: ``domains/NAME/NAME.layout``."""
    return Path(__file__).parent / name / f"{name}.layout"


def bundled_layout(name: str) -> Layout:
    """One of the classic layouts (:data:`CLASSIC`), from its bundled ``.layout`` file."""
    if name not in CLASSIC:
        hint = did_you_mean(name, CLASSIC)
        raise HrliError(
            f"no bundled Overcooked-AI layout {name!r}"
            + (f" ({hint})" if hint else "")
            + f"; bundled: {', '.join(CLASSIC)}"
        )
    return read_layout(layout_path(name))


def layout_from(arg: str | os.PathLike[str]) -> Layout:
    """A bundled layout's name or a ``.layout`` file's path."""
    text = os.fspath(arg)
    if os.path.isfile(text) or text.endswith(".layout"):
        return read_layout(text)
    return bundled_layout(text)


def write_domain(m: Model, directory: str | os.PathLike[str]) -> list[Path]:
    """Write ``domain.pddl``, ``problem.pddl`` and ``task-<scenario>.ltl`` for a layout's model."""
    dest = Path(directory)
    files = {"domain.pddl": domain_text(), "problem.pddl": problem_text(m)}
    for scenario in SCENARIOS:
        files[f"task-{scenario}.ltl"] = task_text(scenario, m.layout.name)
    written = []
    for fname, body in files.items():
        write_text_atomic(dest / fname, body)
        written.append(dest / fname)
    return written


def readme_text(m: Model) -> str:
    """A short README for a generated layout directory: the grid, what is kept, the files."""
    lay = m.layout
    counters = ", ".join(m.station_name("counter", xy) for xy in m.counters) or "none"
    pots = ", ".join(m.station_name("pot", xy) for xy in m.pots)
    all_pots = reachable_stations(lay, "pot")
    dropped = [m.station_name("pot", xy) for xy in all_pots if xy not in m.pots]
    grid = "\n".join("    " + " ".join("." if c == " " else c for c in row) for row in lay.grid)
    return (
        f"# Overcooked-AI layout `{lay.name}`, turn-based\n\n"
        f"Generated by `hrli overcooked generate` from `{Path(lay.path).name}` (Overcooked-AI's\n"
        "layout format); the abstraction is described in `docs/overcooked-ai.md`.\n\n"
        f"```\n{grid}\n```\n\n"
        f"- floor cells: {len(lay.cells('floor'))}; cook 1 (the robot) starts on "
        f"`{m.cell_name(lay.starts[0])}`, cook 2 (the human) on `{m.cell_name(lay.starts[1])}`\n"
        f"- pots in the model: {pots}"
        + (f" (left out, walls here: {', '.join(dropped)})" if dropped else "")
        + "\n"
        f"- counters that hold items: {counters}; every other counter is a wall\n"
        f"- estimated states (upper bound): {m.estimated_states():,}\n\n"
        "| file | what |\n|---|---|\n"
        "| `domain.pddl` | the kitchen's rules (a copy of `domains/overcooked/domain.pddl`) |\n"
        "| `problem.pddl` | this layout |\n"
        "| `task-identical.ltl` | Table I: robot =3 onions, human =3 |\n"
        "| `task-incompatible.ltl` | Table I: robot =3, human =2 |\n"
        "| `task-compatible.ltl` | Table I: robot ≥2, human ≤2 |\n"
        f"| `{lay.name}.layout` | the layout itself |\n"
    )


def write_bundled(name: str, directory: str | os.PathLike[str] | None = None) -> list[Path]:
    """(Re)write a classic layout's directory from its ``.layout`` file."""
    m = model(bundled_layout(name))
    dest = Path(directory) if directory is not None else layout_path(name).parent
    written = write_domain(m, dest)
    write_text_atomic(dest / "README.md", readme_text(m))
    return [*written, dest / "README.md"]
