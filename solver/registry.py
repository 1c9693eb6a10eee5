"""The registry of solvers: an id, a one-line description, a factory.

Like oink's ``src/solvers.cpp``: the CLI's ``--solver`` and the differential
tests iterate :data:`SOLVERS`, so a new algorithm is tested as soon as it is
registered.  Every solver has the one method of :class:`Solver`.  A
``"zero-sum"`` solver fills in the winning regions; a ``"templates"`` solver
also returns the template pair.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

from hrli.solver.game import BoolArray, ParityGame, TemplatePair

Kind = Literal["zero-sum", "templates"]


@dataclass(frozen=True)
class SolverResult:
    """``robot_wins``/``human_wins``: zero-sum regions; ``templates`` if computed."""

    robot_wins: BoolArray
    human_wins: BoolArray
    templates: TemplatePair | None = None


class Solver(Protocol):
    """What the registry asks of a solver: one ``solve`` method."""

    def solve(self, game: ParityGame) -> SolverResult:
        """Solve ``game``: the zero-sum regions, and the template pair if it makes one."""
        ...


@dataclass(frozen=True)
class SolverInfo:
    """One registry entry: the id ``--solver`` takes, the kind, a one-line description, a factory.
    """
    id: str
    kind: Kind
    description: str
    factory: Callable[[], Solver]


class ZielonkaSolver:
    """Zero-sum regions by Zielonka's recursive algorithm."""

    def solve(self, game: ParityGame) -> SolverResult:
        """The zero-sum winning regions by Zielonka's algorithm (no templates)."""
        from hrli.solver.templates import check_total
        from hrli.solver.zielonka import zielonka

        check_total(game)
        robot, human = zielonka(game)
        return SolverResult(robot, human)


class CosmoSolver:
    """Template pair by CoSMo's single-objective construction, plus Zielonka."""

    def solve(self, game: ParityGame) -> SolverResult:
        """Winning regions and the template pair (Prop. 2) by CoSMo's construction."""
        from hrli.solver.templates import synthesize

        pair = synthesize(game)
        return SolverResult(pair.robot_wins, ~pair.robot_wins, pair)


SOLVERS: dict[str, SolverInfo] = {
    info.id: info
    for info in (
        SolverInfo(
            "zielonka",
            "zero-sum",
            "Zielonka's recursive algorithm (TCS 1998), worklist attractors over CSR",
            ZielonkaSolver,
        ),
        SolverInfo(
            "cosmo",
            "templates",
            "template pair by CoSMo's single-objective construction (HSCC 2024)",
            CosmoSolver,
        ),
    )
}


def get_solver(solver_id: str) -> Solver:
    """A fresh solver for ``solver_id``; unknown ids raise ``KeyError`` with the known ones."""
    try:
        return SOLVERS[solver_id].factory()
    except KeyError:
        known = ", ".join(sorted(SOLVERS))
        raise KeyError(f"unknown solver {solver_id!r}; known: {known}") from None
