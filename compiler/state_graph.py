"""The labelled, turn-based state graph of a reactive planning domain.

This is the paper's D = ⟨S = S_r ⊎ S_h, s0, A = A_r ⊎ A_h, AP, L⟩
(Section II-A): reachable states, whose turn it is in each, the edges with
the ground action that makes each, and the label of every state over the
task's propositions.  It is plain numpy data (CSR successor arrays, as oink's
``game.hpp``), so the product (:mod:`hrli.compiler.product`) never touches
PDDL again.

Conventions:

* States are ``0 … n-1``, numbered in breadth-first order from the initial
  state ``0``; the out-edges of ``s`` are ``offsets[s] … offsets[s+1]-1``,
  ordered by ground-action name.  An edge is a (state, applicable ground
  action) pair: two ground actions between the same states are two edges and
  a self-loop is an edge.
* ``owner[s]`` is 0 (robot) or 1 (human), the player to move (the convention
  of :mod:`hrli.solver.game`).  Without a task (classical exploration) every
  state is owned by 0.
* ``bits[s]`` is the bitset of the true fluents of ``s``: fluent ``i`` is bit
  ``i % 64`` of word ``i // 64``.
* ``edge_action[e]`` indexes ``actions``: the sorted ground-action names
  ``"(place-red c11)"``, then the synthetic edges — ``"(wait)"`` (a stuck
  player hands the turn over, ``dead_end="wait"``) and ``"(lose)"`` (the
  self-loop of a state whose stuck player loses, ``dead_end="lose"``).
  Their indices are ``wait_action`` / ``lose_action`` (-1 when absent), so a
  domain action that happens to be called ``wait`` is never confused with one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hrli.solver.game import ROBOT

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class StateGraph:
    """Reachable states, CSR edges, owners and labels (see the module docstring)."""

    fluents: tuple[str, ...]
    bits: npt.NDArray[np.uint64]
    owner: npt.NDArray[np.int8]
    offsets: IntArray
    targets: IntArray
    edge_action: npt.NDArray[np.int32]
    actions: tuple[str, ...]
    propositions: tuple[str, ...]
    labels: npt.NDArray[np.bool_]
    initial: int = 0
    dead_ends: int = 0
    lose: npt.NDArray[np.bool_] | None = None
    wait_action: int = -1
    lose_action: int = -1
    derived: tuple[str, ...] = ()
    ground_actions: int = 0
    two_player: bool = True
    #: states are numbered by the breadth-first search from ``initial`` (as
    #: :func:`hrli.compiler.explore.explore` numbers them), so all are reachable
    bfs_numbered: bool = False
    _derived_of: Callable[[npt.NDArray[np.uint64]], npt.NDArray[np.bool_]] | None = field(
        default=None, repr=False
    )

    @property
    def n_states(self) -> int:
        """Number of reachable states."""
        return int(len(self.owner))

    @property
    def n_edges(self) -> int:
        """Number of edges."""
        return int(len(self.targets))

    def successors(self, s: int) -> IntArray:
        """The targets of the edges leaving state ``s``."""
        return self.targets[self.offsets[s] : self.offsets[s + 1]]

    def out_edges(self, s: int) -> range:
        """The edge ids leaving state ``s``."""
        return range(int(self.offsets[s]), int(self.offsets[s + 1]))

    def derived_values(self, rows: npt.NDArray[np.uint64] | None = None) -> npt.NDArray[np.bool_]:
        """Derived atoms (columns in ``derived`` order) of the states ``rows`` (default: all).

        Derived predicates are not stored in the state; this recomputes them
        by the stratified fixpoint, vectorised over the rows.
        """
        rows = self.bits if rows is None else rows
        if not self.derived or self._derived_of is None:
            return np.zeros((len(rows), len(self.derived)), dtype=bool)
        return self._derived_of(rows)

    def atoms(self, s: int) -> tuple[str, ...]:
        """The true atoms of state ``s``, sorted: fluents, and derived atoms that hold."""
        row = self.bits[s]
        out = [
            name
            for i, name in enumerate(self.fluents)
            if (int(row[i >> 6]) >> (i & 63)) & 1
        ]
        if self.derived:
            values = self.derived_values(self.bits[s : s + 1])[0]
            out.extend(name for name, v in zip(self.derived, values, strict=True) if v)
        return tuple(sorted(out))

    def label(self, s: int) -> tuple[str, ...]:
        """The propositions that hold in ``s`` (the paper's L(s))."""
        return tuple(p for p, v in zip(self.propositions, self.labels[s], strict=True) if v)

    def describe(self, s: int) -> str:
        """A one-line account of ``s``: number, player to move, true atoms, label."""
        who = ("robot" if int(self.owner[s]) == ROBOT else "human") if self.two_player else "-"
        parts = [f"state {s} [{who} to move]"]
        atoms = self.atoms(s)
        parts.append(" ".join(atoms) if atoms else "(no true atoms)")
        if self.propositions:
            parts.append("{" + ", ".join(self.label(s)) + "}")
        if self.lose is not None and bool(self.lose[s]):
            parts.append("stuck: the player to move loses")
        return "  ".join(parts)

    def edge_name(self, e: int) -> str:
        """The ground action of edge ``e`` in PDDL syntax."""
        return self.actions[int(self.edge_action[e])]

    def find(self, atoms: set[str] | frozenset[str], owner: int | None = None) -> list[int]:
        """States whose true fluents are exactly ``atoms`` (optionally of one owner)."""
        index = {name: i for i, name in enumerate(self.fluents)}
        want = np.zeros(self.bits.shape[1], dtype=np.uint64)
        for a in atoms:
            i = index[a]
            want[i >> 6] |= np.uint64(1 << (i & 63))
        hit = (self.bits == want).all(axis=1)
        if owner is not None:
            hit &= self.owner == owner
        return [int(s) for s in np.nonzero(hit)[0]]
