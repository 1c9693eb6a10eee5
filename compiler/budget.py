"""Memory budgets of the explicit engine's stages, checked before a stage starts.

Each stage's peak resident memory is close to linear in the game's size:
``bytes ≈ per_vertex · n + per_edge · m`` (vertices and edges of the product
game; for the grounding stage, states and domain edges).  The coefficients
below are the measured peaks of ``bench/scale.py`` on the gridworlds (3×3 to
5×5, states to 4.8 M, edges to 27 M) rounded up by about a quarter, with
the interpreter and libraries (``BASE``) counted once.  They are what
``hrli compile`` checks against the memory available before the product,
the solver and the export start, so that a game that cannot fit stops at once
with a message saying how large a game would fit — instead of the kernel
killing the process minutes later.  The ceiling this gives on a machine is
stated in the README.
"""

from __future__ import annotations

from dataclasses import dataclass

from hrli.errors import LimitExceeded

#: Interpreter, numpy, SciPy, Lark and the parsed model: present in every stage.
BASE = 120 << 20


@dataclass(frozen=True)
class Budget:
    """Peak bytes of one stage: ``per_vertex · n + per_edge · m`` above :data:`BASE`."""

    per_vertex: float
    per_edge: float

    def bytes(self, n: int, m: int) -> int:
        """The stage's estimated peak for ``n`` vertices and ``m`` edges, :data:`BASE` included."""
        return int(BASE + self.per_vertex * n + self.per_edge * m)


#: The stages' budgets.  ``ground`` holds the state graph while it grows
#: (rows of fluent bits, 32-bit targets, 16-bit actions, the visited index);
#: ``product`` adds the priorities (a one-state automaton relabels the graph),
#: a larger automaton the copied game; ``solve`` the reverse arena and the
#: template construction's masks; ``export`` the narrowed arrays being written.
BUDGETS = {
    "ground": Budget(per_vertex=155, per_edge=27),
    "product": Budget(per_vertex=30, per_edge=6),
    "product-copy": Budget(per_vertex=150, per_edge=40),
    "solve": Budget(per_vertex=150, per_edge=26),
    "export": Budget(per_vertex=30, per_edge=6),
}


def fitting(budget: Budget, available: int, ratio: float) -> int:
    """The most vertices whose stage fits in ``available`` bytes above :data:`BASE`,
    at ``ratio`` edges per vertex."""
    per = budget.per_vertex + budget.per_edge * ratio
    return max(0, int(available / per)) if per > 0 else 0


def per_state(edges_per_state: float = 6.0) -> float:
    """The largest stage's bytes per state at ``edges_per_state`` (the binding budget)."""
    return max(b.per_vertex + b.per_edge * edges_per_state for b in BUDGETS.values())


def check(stage: str, n: int, m: int, available: int | None) -> None:
    """Raise :class:`LimitExceeded` when ``stage`` would need more than ``available`` bytes.

    ``available`` is measured once the front end has loaded (the process then
    holds about :data:`BASE`), so the stage's estimate above ``BASE`` is what
    must fit.

    The message says what was asked, what is available and how many vertices
    (at this game's edges per vertex) would fit, so the user can lower
    ``--max-states`` or free memory.  ``available=None`` skips the check.
    """
    if available is None:
        return
    budget = BUDGETS[stage]
    need = budget.bytes(n, m)
    if need - BASE <= available:
        return
    ratio = m / n if n else 0.0
    fits = fitting(budget, available, ratio)
    name = stage.split("-")[0]
    raise LimitExceeded(
        f"not enough memory for the {name} stage: about {need / 2**30:.1f} GiB for "
        f"{n:,} vertices and {m:,} edges, and {available / 2**30:.2f} GiB are available; "
        f"about {fits:,} vertices would fit (at {ratio:.1f} edges per vertex): lower "
        "--max-states, raise --max-memory, or free memory"
    )


def state_limit(max_states: int, available: int | None, edges_per_state: float = 6.0) -> int:
    """The states the later stages can hold in ``available`` bytes, capped by ``max_states``.

    Exploration stops there instead of growing a graph that the product or
    the solver cannot take (``edges_per_state`` is a guess before any edge is
    known: the gridworlds have 4.7–5.7, the Overcooked models about 3).
    """
    if available is None:
        return max_states
    worst = max(BUDGETS.values(), key=lambda b: b.per_vertex + b.per_edge * edges_per_state)
    return min(max_states, fitting(worst, available, edges_per_state))
