"""Zero-sum winning regions against Spot's parity-game solver.

Spot (``spot.solve_parity_game``) is an independent oracle.  The game is
given to Spot as a ``parity max even`` automaton whose player ``True`` (the
one who must satisfy the acceptance) is the robot; Spot puts priorities on
edges, so each vertex's priority goes on its out-edges, which gives the same
plays the same colours.  Spot solves the states reachable from the initial
state, so the regions are compared there.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import GAMES

from hrli.solver.game import ParityGame
from hrli.solver.pgsolver import read_pgsolver
from hrli.solver.registry import SOLVERS

spot = pytest.importorskip("spot")
buddy = pytest.importorskip("buddy")

CORPUS = GAMES


def spot_robot_region(game: ParityGame) -> np.ndarray:
    aut = spot.make_twa_graph(spot.make_bdd_dict())
    aut.new_states(game.n)
    k = int(game.priority.max()) + 1
    aut.set_acceptance(k, spot.acc_code.parity_max_even(k))
    for v in range(game.n):
        for w in game.successors(v):
            aut.new_edge(v, int(w), buddy.bddtrue, [int(game.priority[v])])
    aut.set_init_state(game.initial)
    spot.set_state_players(aut, [bool(o == 0) for o in game.owner])
    spot.solve_parity_game(aut)
    return np.array(spot.get_state_winners(aut), dtype=bool)


def reachable(game: ParityGame) -> np.ndarray:
    seen = np.zeros(game.n, dtype=bool)
    seen[game.initial] = True
    stack = [game.initial]
    while stack:
        v = stack.pop()
        for w in game.successors(v):
            if not seen[w]:
                seen[w] = True
                stack.append(int(w))
    return seen


def random_game(seed: int, n: int) -> ParityGame:
    rng = np.random.default_rng(seed)
    degree = rng.integers(1, 5, size=n)
    sources = np.repeat(np.arange(n), degree)
    return ParityGame.from_edges(
        rng.integers(0, 2, size=n),
        rng.integers(0, 8, size=n),
        sources,
        rng.integers(0, n, size=len(sources)),
    )


ALL_SOLVERS = sorted(SOLVERS)


@pytest.mark.parametrize("solver", ALL_SOLVERS)
def test_random_games_agree_with_spot(solver: str) -> None:
    bad = []
    for seed in range(300):
        n = (2, 4, 9, 30, 100, 400)[seed % 6]
        game = random_game(seed, n)
        ours = SOLVERS[solver].factory().solve(game)
        theirs = spot_robot_region(game)
        where = reachable(game)
        if not np.array_equal(ours.robot_wins[where], theirs[where]):
            bad.append(seed)
        # Determinacy: the two regions partition the vertices.
        assert not (ours.robot_wins & ours.human_wins).any()
        assert (ours.robot_wins | ours.human_wins).all()
    assert bad == []


@pytest.mark.parametrize("solver", ALL_SOLVERS)
@pytest.mark.parametrize(
    "name", ["rand_7000.pg", "grid_8x8.pg", "tiny.pg", "tiny2.pg", "corner/oddmax.pg",
             "corner/mm11.pg", "corner/noncontig.pg"]
)
def test_corpus_games_agree_with_spot(solver: str, name: str) -> None:
    path = CORPUS / name
    game = read_pgsolver(path)
    ours = SOLVERS[solver].factory().solve(game).robot_wins
    where = reachable(game)
    assert np.array_equal(ours[where], spot_robot_region(game)[where])


def test_grid_robot_cannot_win_alone_but_cooperation_covers_it() -> None:
    # tests/data/README.md: a robot/human grid world.  Spot's zero-sum solution
    # says the robot cannot win alone; with the human's help it wins everywhere.
    path = CORPUS / "grid_8x8.pg"
    game = read_pgsolver(path)
    assert not spot_robot_region(game)[game.initial]
    pair = SOLVERS["cosmo"].factory().solve(game).templates
    assert pair is not None
    assert not pair.robot_wins[game.initial]
    assert pair.cooperative[reachable(game)].all()
