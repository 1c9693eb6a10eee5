"""Domain readings: what counts as a *goal* or a delivered *soup*, as data.

What a goal or a soup is depends on the domain, so it comes into the runtime
as small value objects (never hard-wired in a loop): :class:`GoalSpec` reads
goal visits off a templates file, :class:`SoupSpec` reads the soup a move
delivered off the reached state's atoms, with the robot's and the human's
:class:`Recipe` (Table I of the paper).  Event logs record them in their
header (``to_json``) so that a replay reads the same way.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from hrli.errors import HrliError
from hrli.runtime.templates import Templates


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

    def to_json(self) -> dict[str, Any]:
        """The spec as a log header records it (hrli.runtime.replay reads it back)."""
        return {"kind": self.kind, "propositions": list(self.propositions)}

    @classmethod
    def from_json(cls, doc: Any) -> GoalSpec:
        """Inverse of :meth:`to_json`; raises ValueError/TypeError/KeyError on a bad record."""
        props = doc["propositions"]
        if not isinstance(props, list) or not all(isinstance(p, str) for p in props):
            raise ValueError("`propositions` must be a list of names")
        return cls(str(doc["kind"]), tuple(props))

    def reader(self, t: Templates) -> Callable[[int], bool]:
        """A function from a vertex position of ``t`` to "is this a goal"; unknown propositions
        raise :class:`HrliError`.
        """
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


#: The default goal reading: visits of the automaton's accepting priority.
ACCEPTING: GoalSpec = GoalSpec()


@dataclass(frozen=True)
class Recipe:
    """A soup recipe of Table I: ``op`` in ``==``, ``>=``, ``<=`` and a number of onions."""

    op: str
    onions: int

    def __post_init__(self) -> None:
        if self.op not in ("==", ">=", "<="):
            raise ValueError(f"recipe op must be ==, >= or <=, not {self.op!r}")

    def accepts(self, k: int) -> bool:
        """Whether a soup of ``k`` onions meets the recipe."""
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
    Without a recipe for a player (None), a soup meets that player's task
    when the delivering move reaches a goal of the task (:class:`GoalSpec`):
    for the tasks ``G F (delivered(oK) | …)`` the same judgement, read from
    the templates instead of written down a second time (``hrli play``
    judges soups this way, whatever the task file is called).
    """

    robot: Recipe | None = None
    human: Recipe | None = None
    predicate: str = "delivered"
    number: str = r"o(\d+)"

    def meets(self, player: str, onions: int, goal: bool) -> bool:
        """Does a soup of ``onions`` meet ``player``'s recipe (its task's goal without one)?"""
        recipe = self.robot if player == "robot" else self.human
        return recipe.accepts(onions) if recipe is not None else goal

    def to_json(self) -> dict[str, str | None]:
        """The reading as a log header records it (``hrli.runtime.replay`` reads it back)."""

        def text(r: Recipe | None) -> str | None:
            return None if r is None else f"{r.op}{r.onions}"

        return {
            "robot": text(self.robot),
            "human": text(self.human),
            "predicate": self.predicate,
            "number": self.number,
        }

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> SoupSpec:
        """Inverse of :meth:`to_json`; raises ValueError/KeyError/TypeError on a bad record."""

        def recipe(text: Any) -> Recipe | None:
            if text is None:
                return None
            m = re.fullmatch(r"(==|>=|<=)(\d+)", str(text))
            if m is None:
                raise ValueError(f"recipe {text!r} is not ==K, >=K or <=K")
            return Recipe(m.group(1), int(m.group(2)))

        number = str(doc["number"])
        re.compile(number)
        return cls(recipe(doc["robot"]), recipe(doc["human"]),
                   predicate=str(doc["predicate"]), number=number)

    def read(self, atoms: tuple[str, ...]) -> int | None:
        """The number of the delivered soup in ``atoms``, or ``None`` if none is delivered."""
        pat = re.compile(r"\(\s*" + re.escape(self.predicate) + r"\s+" + self.number + r"\s*\)")
        for a in atoms:
            m = pat.fullmatch(a)
            if m:
                return int(m.group(1))
        return None


#: Deliveries read from ``(delivered oK)`` atoms and judged by each task's goals (no recipes).
DELIVERIES: SoupSpec = SoupSpec()
