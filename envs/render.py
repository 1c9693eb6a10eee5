"""Images of a state for ``TemplateEnv(render_mode="rgb_array")``: numpy, no drawing library.

The layout comes from the same detection as ``hrli play``'s board
(hrli.runtime.play.views): the block grid of the paper's Fig. 2 (red squares:
the human's blocks, blue discs: the robot's) and the Overcooked kitchen
(walls dark, floor light, stations coloured by kind; the robot a blue disc,
the human a red one, what it holds a small square: onion yellow, dish white,
soup orange; a pot's onions as dots, a ready pot outlined in orange).  Any
other domain is drawn as one square per atom of ``env.atoms``, lit when true.
Images are ``uint8`` arrays of shape (H, W, 3).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hrli.runtime.play.views import GridView, KitchenView
from hrli.runtime.templates import Templates

TILE = 32
_GRID_ATOM = re.compile(r"\((red|blue) c(\d)(\d)\)")

BACKGROUND = (245, 245, 240)
LINE = (180, 180, 175)
RED = (205, 50, 45)
BLUE = (40, 90, 200)
WALL = (70, 70, 75)
FLOOR = (225, 220, 205)
STATION = {
    "onion": (235, 200, 60),
    "dish": (200, 200, 210),
    "pot": (110, 110, 120),
    "counter": (160, 120, 80),
    "serving": (90, 170, 90),
}
ITEM = {"onion": (250, 220, 40), "dish": (255, 255, 255), "soup": (240, 140, 30)}
LIT = (60, 160, 80)
UNLIT = (215, 215, 210)


@dataclass(frozen=True)
class AtomsView:
    """Any domain: one square per atom, in a near-square grid."""

    atoms: tuple[str, ...]


View = GridView | KitchenView | AtomsView


def view_for(t: Templates, atoms: Sequence[str]) -> View:
    """The most specific view whose shape the file fits (as hrli play chooses)."""
    grid = GridView.detect(t)
    if grid is not None:
        return grid
    kitchen = KitchenView.detect(t)
    if kitchen is not None and kitchen.width:
        return kitchen
    return AtomsView(tuple(atoms))


def image(view: View, true_atoms: Sequence[str]) -> np.ndarray:
    """An RGB image of the state whose true atoms are ``true_atoms``."""
    if isinstance(view, GridView):
        return _grid(view, true_atoms)
    if isinstance(view, KitchenView):
        return _kitchen(view, true_atoms)
    return _atoms(view, true_atoms)


def _canvas(rows: int, cols: int, colour: tuple[int, int, int]) -> np.ndarray:
    img = np.empty((max(rows, 1) * TILE, max(cols, 1) * TILE, 3), dtype=np.uint8)
    img[:] = colour
    return img


def _rect(img: np.ndarray, r: int, c: int, colour: tuple[int, int, int], inset: int = 0,
          size: int | None = None) -> None:
    y0, x0 = r * TILE + inset, c * TILE + inset
    n = TILE - 2 * inset if size is None else size
    img[y0:y0 + n, x0:x0 + n] = colour


def _disc(img: np.ndarray, r: int, c: int, colour: tuple[int, int, int], radius: float,
          dy: float = 0.0, dx: float = 0.0) -> None:
    cy, cx = r * TILE + TILE / 2 + dy, c * TILE + TILE / 2 + dx
    y0, y1 = max(int(cy - radius), 0), min(int(math.ceil(cy + radius)) + 1, img.shape[0])
    x0, x1 = max(int(cx - radius), 0), min(int(math.ceil(cx + radius)) + 1, img.shape[1])
    yy, xx = np.mgrid[y0:y1, x0:x1]
    inside = (yy + 0.5 - cy) ** 2 + (xx + 0.5 - cx) ** 2 <= radius ** 2
    img[y0:y1, x0:x1][inside] = colour


def _grid_lines(img: np.ndarray) -> None:
    img[::TILE, :] = LINE
    img[:, ::TILE] = LINE
    img[-1, :] = LINE
    img[:, -1] = LINE


def _grid(view: GridView, true_atoms: Sequence[str]) -> np.ndarray:
    img = _canvas(view.rows, view.cols, BACKGROUND)
    for atom in true_atoms:
        m = _GRID_ATOM.fullmatch(atom)
        if not m:
            continue
        r, c = int(m.group(2)) - 1, int(m.group(3)) - 1
        if not (0 <= r < view.rows and 0 <= c < view.cols):
            continue
        if m.group(1) == "red":
            _rect(img, r, c, RED, inset=6)
        else:
            _disc(img, r, c, BLUE, radius=TILE / 2 - 6)
    _grid_lines(img)
    return img


def _item_colour(item: str) -> tuple[int, int, int]:
    return ITEM["soup"] if item.startswith("soup") else ITEM.get(item.split()[0], (0, 0, 0))


def _kitchen(view: KitchenView, true_atoms: Sequence[str]) -> np.ndarray:
    img = _canvas(view.height, view.width, WALL)
    ox, oy = view.origin
    for xy in view.cells.values():
        if xy is not None:
            _rect(img, xy[1] - oy, xy[0] - ox, FLOOR)
    facts = view.facts(true_atoms)
    for s in view.stations.values():
        if s.xy is None:
            continue
        r, c = s.xy[1] - oy, s.xy[0] - ox
        _rect(img, r, c, STATION[s.kind], inset=2)
        state = facts["station"].get(s.name, "")
        if s.kind == "pot" and state:
            m = re.match(r"(\d+) onion", state)
            n = int(m.group(1)) if m else 0
            if state.startswith("soup"):
                _rect(img, r, c, ITEM["soup"], inset=2)
                _rect(img, r, c, STATION["pot"], inset=5)
                n = int(re.sub(r"\D", "", state) or 0)
            for k in range(n):
                _disc(img, r, c, ITEM["onion"], 3.0, dy=6.0, dx=-9.0 + 9.0 * k)
        elif s.kind == "counter" and state and state != "empty":
            _rect(img, r, c, _item_colour(state), inset=11)
        elif s.kind == "serving" and state:
            _disc(img, r, c, ITEM["soup"], 6.0)
    for agent, cell in facts["at"].items():
        xy = view.cells.get(cell)
        if xy is None:
            continue
        r, c = xy[1] - oy, xy[0] - ox
        _disc(img, r, c, BLUE if agent == "robot" else RED, TILE / 2 - 5)
        held = facts["holding"].get(agent)
        if held:
            y0, x0 = r * TILE + TILE - 13, c * TILE + TILE - 13
            img[y0:y0 + 10, x0:x0 + 10] = (0, 0, 0)
            img[y0 + 1:y0 + 9, x0 + 1:x0 + 9] = _item_colour(held)
    return img


def _atoms(view: AtomsView, true_atoms: Sequence[str]) -> np.ndarray:
    n = max(len(view.atoms), 1)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    img = _canvas(rows, cols, BACKGROUND)
    true = set(true_atoms)
    for i, a in enumerate(view.atoms):
        _rect(img, i // cols, i % cols, LIT if a in true else UNLIT, inset=3)
    return img
