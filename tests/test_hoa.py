"""HOA games from the corpus corner cases: each read correctly or refused clearly.

Expected values are worked out by hand from the files (see comments).
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("spot")

from conftest import CORNER

from hrli.compiler.export import game_to_hoa  # noqa: E402
from hrli.compiler.hoa import read_hoa_game  # noqa: E402
from hrli.errors import GameFormatError  # noqa: E402
from hrli.solver.game import HUMAN, ROBOT, ParityGame  # noqa: E402


def corner(name: str) -> str:
    path = CORNER / name
    return str(path)


def edges_with_priority(game: ParityGame) -> set[tuple[int, int, int]]:
    """(source, final target, priority) with split middle vertices collapsed."""
    out = set()
    for v in range(game.n):
        for t in game.successors(v):
            t = int(t)
            if game.names is not None and "->" in (game.names[t] or ""):
                (final,) = game.successors(t)
                out.add((v, int(final), int(game.priority[t])))
            elif game.names is None or "->" not in (game.names[v] or ""):
                out.add((v, t, int(game.priority[v])))
    return out


def test_acceptance_false_means_no_play_is_won() -> None:
    # "Acceptance: 0 f": nothing is accepting; one robot state with a self-loop.
    g = read_hoa_game(corner("acc_t.hoa"))
    assert g.n == 1 and g.owner.tolist() == [ROBOT]
    assert g.successors(0).tolist() == [0]
    assert int(g.priority[0]) % 2 == 1


def test_alias_and_buchi_marks() -> None:
    # State 0 (robot): [@x] 1 {0} is Büchi-accepting, [!@x] 0 is not; state 1 (human): t → 0.
    g = read_hoa_game(corner("alias.hoa"))
    assert g.owner[0] == ROBOT and g.owner[1] == HUMAN
    assert edges_with_priority(g) == {(0, 1, 2), (0, 0, 1), (1, 0, 1)}


def test_implicit_labels_give_one_edge_per_valuation() -> None:
    # State 0: "1 {0} 0" → (!a) to 1 with mark 0, (a) to 0; state 1: "0 1" → to 0 and to 1.
    g = read_hoa_game(corner("implicit.hoa"))
    assert edges_with_priority(g) == {(0, 1, 2), (0, 0, 1), (1, 0, 1), (1, 1, 1)}


def test_state_names_are_kept() -> None:
    g = read_hoa_game(corner("names.hoa"))
    assert g.names is not None and g.names[:2] == ("robot-turn", "human-turn")


def test_two_marks_on_an_edge_follow_parity_semantics() -> None:
    # parity max odd 3: {0 1} and {1} are accepting (max mark 1 is odd), {2} is not.
    g = read_hoa_game(corner("twomarks.hoa"))
    assert g.n == 2
    assert int(g.priority[0]) % 2 == 0 and int(g.priority[1]) % 2 == 1
    assert int(g.priority[1]) > int(g.priority[0])


def test_missing_state_player_is_a_clear_error() -> None:
    with pytest.raises(GameFormatError, match="spot-state-player"):
        read_hoa_game(corner("noplayer.hoa"))


def test_ltl_game_reads_and_keeps_players() -> None:
    # spot-state-player: 0 0 0 1 1 1 1 1 1 → states 3..8 belong to the robot.
    g = read_hoa_game(corner("ltl_game.hoa"))
    assert [int(g.owner[s]) for s in range(9)] == [HUMAN] * 3 + [ROBOT] * 6


def test_syntax_error_has_a_position(tmp_path: Path) -> None:
    bad = tmp_path / "bad.hoa"
    bad.write_text("HOA: v1\nStates: 1\nStart: 0\nAcceptance: 1 Inf(0\n--BODY--\n--END--\n")
    with pytest.raises(GameFormatError) as info:
        read_hoa_game(str(bad))
    assert info.value.pos is not None and info.value.pos.line >= 4


def test_written_hoa_reads_back(tmp_path: Path) -> None:
    g = ParityGame.from_edges([0, 1, 0], [1, 2, 3], [0, 0, 1, 2], [1, 2, 0, 2])
    path = tmp_path / "g.hoa"
    path.write_text(game_to_hoa(g))
    back = read_hoa_game(str(path))
    assert back.n == 3
    assert back.owner.tolist() == g.owner.tolist()
    assert back.priority.tolist() == g.priority.tolist()
    assert back.targets.tolist() == g.targets.tolist()
