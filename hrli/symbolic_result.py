"""The symbolic backend's result type and the memory rule of ``backend="auto"``.

The stages themselves are composed in :mod:`hrli.driver` (docs/symbolic.md).
``backend="auto"`` counts the reachable states symbolically (cheap: seconds
even for billions of states) and estimates what the explicit engine would
need from the measured stage budgets of :mod:`hrli.compiler.budget`; if
that exceeds the memory available on this machine, the symbolic backend
runs.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from hrli.errors import HrliError

BACKENDS = ("explicit", "symbolic", "auto")

def available_memory() -> int:
    """Bytes of memory available now (``MemAvailable``), else physical memory."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


@dataclass
class SymbolicCompileResult:
    """What the symbolic pipeline produced: the symbolic domain, the product
    game and the :class:`~hrli.solver.symbolic.SymbolicTemplatePair`."""

    domain: Any
    problem: Any
    task: Any
    symbolic_domain: Any
    automaton: Any
    product: Any
    templates: Any
    objective: str
    source: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)
    backend: str = "symbolic"

    @property
    def game(self) -> Any:
        """The symbolic parity game."""
        return self.product.game

    @property
    def stats(self) -> dict[str, Any]:
        """Counts of states, vertices, edges and regions, and the BDD's size, as ``--stats`` prints
        them.
        """
        g = self.product.game
        sd = self.symbolic_domain
        from hrli.compiler.symbolic_ground import TURN

        b = g.bdd
        states = b.count(b.exist(g.vertices, b.cube(self.product.q_bits)),
                         b.cube(sd.variables))
        return {
            "states": states,
            "fluents": len(sd.fluents),
            "propositions": len(sd.propositions),
            "automaton_states": int(self.automaton.n_states),
            "vertices": g.count(g.vertices),
            "edges": g.count_edges(g.edges()),
            "cooperative_vertices": g.count(self.templates.cooperative),
            "zero_sum_vertices": g.count(self.templates.robot_wins),
            "bdd_variables": 2 * len(g.variables),
            "turn_variable": TURN,
        }

    def to_bytes(self) -> bytes:
        """The symbolic templates file (docs/symbolic.md, "The file"), as written."""
        from hrli.compiler.symbolic_export import symbolic_bytes

        return symbolic_bytes(self.product, self.templates, objective=self.objective,
                              source=self.source)

    @property
    def initial_cooperative(self) -> bool:
        """Whether the initial vertex is in the cooperative winning region."""
        g = self.product.game
        return bool(g.bdd.minterm(g.initial) & self.templates.cooperative != g.bdd.false)

    @property
    def initial_robot_wins(self) -> bool:
        """Whether the robot wins alone (zero-sum) from the initial vertex."""
        g = self.product.game
        return bool(g.bdd.minterm(g.initial) & self.templates.robot_wins != g.bdd.false)


def check_backend(backend: str) -> None:
    """Raise :class:`HrliError` unless ``backend`` is one of :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise HrliError(f"unknown backend {backend!r} (one of {', '.join(BACKENDS)})")
