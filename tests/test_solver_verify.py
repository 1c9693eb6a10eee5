"""The synthesized template pairs pass the independent verifier (``hrli verify``).

The differential test against CoSMo shows that our templates are CoSMo's; this
one checks that they are *right*: the guarantees of Prop. 2, checked by the
verifier's own emptiness checks (``solver/verifier.py``, which shares no code
with the solver), on random games and on the corner inputs.  It also shows the
check can fail: dropping a live group or a co-live edge is caught.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import verifier_builder as builder
from conftest import CORNER

from hrli.solver import verifier, verify_load
from hrli.solver.game import ParityGame, Template, TemplatePair
from hrli.solver.pgsolver import read_pgsolver
from hrli.solver.registry import SOLVERS

TEMPLATE_SOLVERS = sorted(k for k, info in SOLVERS.items() if info.kind == "templates")


def _template(t: Template) -> dict[str, Any]:
    return builder.template(
        t.unsafe, t.co_live, [(g.condition, g.edges) for g in t.live_groups]
    )


def document(game: ParityGame, pair: TemplatePair) -> dict[str, Any]:
    edges = list(zip(game.source.tolist(), game.targets.tolist(), strict=True))
    return builder.game_doc(
        game.owner.tolist(),
        game.priority.tolist(),
        edges,
        cooperative=np.flatnonzero(pair.cooperative).tolist(),
        robot=_template(pair.robot),
        human=_template(pair.human),
        conditions=[list(c) for c in pair.conditions],
        initial=game.initial,
        ids=None if game.ids is None else game.ids.tolist(),
        robot_region=np.flatnonzero(pair.robot_wins).tolist(),
    )


def report(doc: dict[str, Any]) -> Any:
    return verifier.verify(verify_load.parse_templates(doc))


def random_game(seed: int, n: int) -> ParityGame:
    rng = np.random.default_rng(seed)
    degree = rng.integers(1, 4, size=n)
    sources = np.repeat(np.arange(n), degree)
    return ParityGame.from_edges(
        rng.integers(0, 2, size=n),
        rng.integers(0, 8, size=n),
        sources,
        rng.integers(0, n, size=len(sources)),
    )


PLAY_CHECKS = ("region", "closure", "winning-complies", "compliant-wins", "robot-moves",
               "human-moves")


@pytest.mark.parametrize("solver", TEMPLATE_SOLVERS)
def test_random_templates_verify(solver: str) -> None:
    failed = []
    for seed in range(60):
        game = random_game(seed, (3, 6, 10, 20, 40)[seed % 5])
        pair = SOLVERS[solver].factory().solve(game).templates
        assert pair is not None
        rep = report(document(game, pair))
        bad = [c.name for c in rep.checks if c.name in PLAY_CHECKS and not c.passed]
        if bad:
            failed.append((seed, bad))
    assert failed == []


@pytest.mark.parametrize("name", ["oddmax.pg", "mm11.pg", "noncontig.pg", "names.pg",
                                  "spaces.pg", "startline.pg", "noheader.pg"])
def test_corner_templates_verify(name: str) -> None:
    path = CORNER / name
    game = read_pgsolver(path)
    pair = SOLVERS["cosmo"].factory().solve(game).templates
    assert pair is not None
    rep = report(document(game, pair))
    assert [c.name for c in rep.checks if c.name in PLAY_CHECKS and not c.passed] == []


def _first_game_with(pred: Any) -> tuple[ParityGame, TemplatePair]:
    for seed in range(200):
        game = random_game(seed, 12)
        pair = SOLVERS["cosmo"].factory().solve(game).templates
        assert pair is not None
        if pred(pair):
            return game, pair
    raise AssertionError("no suitable random game")


def test_dropping_a_human_live_group_is_caught() -> None:
    game, pair = _first_game_with(lambda p: len(p.human.live_groups) > 0)
    doc = document(game, pair)
    caught = False
    for j in range(len(pair.human.live_groups)):
        mutated = document(game, pair)
        del mutated["templates"]["human"]["live_groups"][j]
        if not report(mutated).check("compliant-wins").passed:
            caught = True
    assert report(doc).check("compliant-wins").passed
    assert caught


def test_dropping_a_co_live_edge_is_caught() -> None:
    # oddmax.pg: 0(H,3) -> 1, 2 ; 1(R,2) -> 0, 1 ; 2(H,1) -> 2, 0.  The human
    # self-loop 2 -> 2 (priority 1) must be co-live: without it the human may
    # stay at 2 for ever, a losing play that complies with both templates.
    path = CORNER / "oddmax.pg"
    game = read_pgsolver(path)
    pair = SOLVERS["cosmo"].factory().solve(game).templates
    assert pair is not None
    loop = [e for e in pair.human.co_live if game.source[e] == 2 and game.targets[e] == 2]
    assert len(loop) == 1
    mutated = document(game, pair)
    mutated["templates"]["human"]["co_live"].remove(loop[0])
    assert report(document(game, pair)).check("compliant-wins").passed
    assert not report(mutated).check("compliant-wins").passed
