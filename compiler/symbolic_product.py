"""The product of the symbolic domain with the parity automaton (Prop. 1).

The same product as :func:`hrli.compiler.product.build_product`: a vertex
(g, q) is domain state g with the automaton in state q *before* reading
L(g); its priority is that of the automaton transition from q on L(g); every
domain edge g → g' gives the edge (g, q) → (g', δ(q, L(g))).  Here:

* q is held in ``⌈log₂ |Q|⌉`` automaton-state bits ``(q0) (q1) …`` (binary,
  bit 0 least significant), placed below the domain's variables with their
  next copies interleaved;
* the automaton's transitions become a relation over labels: for each
  valuation v of its propositions, ``val_v`` is the BDD of the domain states
  whose label projects to v, and the next value of bit j is
  ``⋁ {code(q) ∧ val_v : bit j of δ(q, v) is set}``;
* priority d is ``⋁ {code(q) ∧ val_v : priority(q, v) = d}``; with
  ``dead_end="lose"`` the stuck states get the priority bad for the state's
  (domain) owner, 1 for the robot and 0 for the human, as in the explicit
  product;
* every move of the domain also updates the automaton bits;
* the vertices are the reachable part from (g0, q0), by forward partitioned
  image (:meth:`hrli.solver.symbolic.SymbolicGame.post`).

``objective="human"`` gives the human's game with roles swapped (player 0
holds the objective), as the explicit driver does.
"""

from __future__ import annotations

from dataclasses import dataclass

from hrli.compiler.automaton import ParityAutomaton
from hrli.compiler.symbolic_ground import TURN, SymbolicDomain, next_name
from hrli.errors import InternalError
from hrli.solver.bdd import BDD
from hrli.solver.symbolic import SymbolicGame


def automaton_bits(n_states: int) -> tuple[str, ...]:
    """The names of the automaton-state bits for ``n_states`` states (at least one)."""
    return tuple(f"(q{j})" for j in range(max(1, (n_states - 1).bit_length())))


@dataclass(frozen=True, eq=False)
class SymbolicProduct:
    """The symbolic game plus what maps it back to the domain and automaton."""

    game: SymbolicGame
    domain: SymbolicDomain
    automaton: ParityAutomaton
    q_bits: tuple[str, ...]
    valuation: tuple[BDD, ...]  # val_v for every valuation v of the automaton's propositions

    def code(self, q: int) -> BDD:
        """The automaton bits' minterm for state ``q``."""
        b = self.game.bdd
        return b.minterm({name: bool((q >> j) & 1) for j, name in enumerate(self.q_bits)})


def build_symbolic_product(
    sd: SymbolicDomain, automaton: ParityAutomaton, objective: str = "robot"
) -> SymbolicProduct:
    """The reachable product game on BDDs (see the module docstring)."""
    b = sd.bdd
    q_bits = automaton_bits(automaton.n_states)
    missing = [q for q in q_bits if q not in b.names]
    if missing:
        b.extend([n for q in missing for n in (q, next_name(q))])
    index = {name: i for i, name in enumerate(sd.propositions)}
    for name in automaton.propositions:
        if name not in index:
            raise InternalError(f"automaton proposition {name!r} is not a domain label")
    literals = [sd.labels[index[name]] for name in automaton.propositions]
    valuation: list[BDD] = []
    for v in range(1 << len(literals)):
        valuation.append(
            b.conj(lit if (v >> i) & 1 else -lit for i, lit in enumerate(literals))
        )

    def code(q: int) -> BDD:
        return b.minterm({name: bool((q >> j) & 1) for j, name in enumerate(q_bits)})

    codes = [code(q) for q in range(automaton.n_states)]
    next_bits = [b.false for _ in q_bits]
    priorities: dict[int, BDD] = {}
    for q in range(automaton.n_states):
        for v, val in enumerate(valuation):
            if val == b.false:
                continue
            cell = codes[q] & val
            dst = int(automaton.delta[q, v])
            for j in range(len(q_bits)):
                if (dst >> j) & 1:
                    next_bits[j] = next_bits[j] | cell
            d = int(automaton.priority[q, v])
            priorities[d] = priorities.get(d, b.false) | cell
    if sd.dead_end == "lose":
        robot_stuck = sd.stuck & -sd.turn
        human_stuck = sd.stuck & sd.turn
        priorities = {d: s & -sd.stuck for d, s in priorities.items()}
        priorities[1] = priorities.get(1, b.false) | robot_stuck
        priorities[0] = priorities.get(0, b.false) | human_stuck
    q_update = tuple(zip(q_bits, next_bits, strict=True))
    moves = sd.moves
    variables = (*sd.variables, *q_bits)
    initial = dict(sd.initial)
    initial.update({name: bool((automaton.initial >> j) & 1) for j, name in enumerate(q_bits)})
    valid_q = b.disj(codes)
    robot = -sd.turn if objective == "robot" else sd.turn
    # Reachability first, on a game over "every assignment"; then the real game.
    scratch = SymbolicGame(
        bdd=b,
        variables=variables,
        next_of={v: next_name(v) for v in variables},
        vertices=valid_q,
        robot=robot,
        priority=(),
        moves=moves,
        initial=initial,
        shared=q_update,
    )
    reached = frontier = b.minterm(initial)
    while frontier != b.false:
        frontier = scratch.post(frontier) & -reached
        reached = reached | frontier
    prio = tuple(
        (d, priorities[d] & reached)
        for d in sorted(priorities)
        if priorities[d] & reached != b.false
    )
    game = SymbolicGame(
        bdd=b,
        variables=variables,
        next_of=scratch.next_of,
        vertices=reached,
        robot=reached & robot,
        priority=prio,
        moves=moves,
        initial=initial,
        shared=q_update,
    )
    return SymbolicProduct(game, sd, automaton, q_bits, tuple(valuation))


__all__ = ["TURN", "SymbolicProduct", "automaton_bits", "build_symbolic_product"]
