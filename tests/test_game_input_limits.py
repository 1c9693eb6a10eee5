"""pgsolver and HOA input that used to give wrong answers or exhaust memory.

Every case is a reproducer: a number that does not fit (refused with its
position, never clamped), a priority whose *value* drove the solve time, a
HOA header whose claims made Spot allocate gigabytes, a file of the other
format than the one named.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrli.cli import main
from hrli.errors import GameFormatError
from hrli.solver.game import ParityGame, priority_ranks
from hrli.solver.pgsolver import MAX_NUMBER, _parse_fast, parse_pgsolver, read_pgsolver
from hrli.solver.templates import synthesize

TWO_VERTICES = "parity 1;\n0 {p} 0 1;\n1 3 1 0;\n"


def test_an_even_priority_above_2_63_is_refused_not_clamped(tmp_path: Path) -> None:
    # 10**23 is even; clamped to 2**63 - 1 it turned odd and flipped the answer.
    path = tmp_path / "g.pg"
    path.write_text(TWO_VERTICES.format(p=10**23))
    with pytest.raises(GameFormatError) as info:
        read_pgsolver(path)
    err = info.value
    assert err.pos is not None and (err.pos.line, err.pos.column) == (2, 3)
    assert "larger than hrli's limit of 2^63 - 1" in err.message and "(24 digits)" in err.message


def test_the_largest_int64_priority_is_kept_exactly(tmp_path: Path) -> None:
    path = tmp_path / "g.pg"
    path.write_text(TWO_VERTICES.format(p=MAX_NUMBER - 1))  # even: 2**63 - 2
    game = read_pgsolver(path)
    assert int(game.priority[0]) == 2**63 - 2
    # One cycle 0 → 1 → 0 whose largest priority 2**63 - 2 is even: the robot wins.
    pair = synthesize(game)
    assert pair.robot_wins.tolist() == [True, True]
    path.write_text(TWO_VERTICES.format(p=2**63))
    with pytest.raises(GameFormatError, match=r"\(19 digits\)"):
        read_pgsolver(path)


def test_fast_reader_leaves_long_numbers_to_the_exact_one() -> None:
    data = TWO_VERTICES.format(p=10**19).encode()
    assert _parse_fast(data) is None
    assert _parse_fast(TWO_VERTICES.format(p=10**17).encode()) is not None


def test_an_id_above_2_63_is_refused(tmp_path: Path) -> None:
    with pytest.raises(GameFormatError) as info:
        parse_pgsolver(f"{2**64} 2 0 {2**64};\n", "g.pg")
    assert info.value.pos is not None and info.value.pos.column == 1
    assert "a vertex id is larger than" in info.value.message


def test_a_100000_digit_successor_is_reported_shortly() -> None:
    with pytest.raises(GameFormatError) as info:
        parse_pgsolver("0 2 0 0," + "7" * 100_000 + ";\n", "g.pg")
    assert "(100,000 characters)" in info.value.message
    assert len(str(info.value)) < 600


def test_non_utf8_byte_is_reported_as_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "g.pg"
    path.write_bytes(b'parity 1;\n0 2 0 1 "caf\xe9";\n1 3 1 0;\n')
    with pytest.raises(GameFormatError) as info:
        read_pgsolver(path)
    assert info.value.pos is not None
    assert (info.value.pos.line, info.value.pos.column) == (2, 13)
    assert "byte 0xe9" in info.value.message


def test_priority_ranks_keep_order_and_parity() -> None:
    # Distinct values 0 < 2 < 5 < 7 < 10**12 get the next integer of the same
    # parity: 0, 2, 3, 5, 6 (worked out by hand).
    assert priority_ranks([0, 5, 10**12, 7, 2]).tolist() == [0, 3, 6, 5, 2]
    assert priority_ranks([3, 4, 4]).tolist() == [3, 4, 4]  # lowest ≥ 2 stays above 0 and 1
    assert priority_ranks([10**15, 10**15 + 2]).tolist() == [2, 4]
    assert priority_ranks([1, 1]).tolist() == [1, 1]
    assert priority_ranks([]).tolist() == []


def _random_game(rng: np.random.Generator, n: int) -> ParityGame:
    owner = rng.integers(0, 2, n)
    priority = rng.integers(0, 6, n)
    sources, targets = [], []
    for v in range(n):
        for t in rng.choice(n, size=int(rng.integers(1, 3)), replace=False):
            sources.append(v)
            targets.append(int(t))
    return ParityGame.from_edges(owner, priority, sources, targets)


@pytest.mark.parametrize("seed", range(12))
def test_spreading_priorities_apart_changes_nothing(seed: int) -> None:
    # p ↦ 10**12 · p + (p mod 2) keeps order and parity, so regions and
    # templates must be identical; before ranks, this made the solver loop
    # over 10**12 priority values.
    game = _random_game(np.random.default_rng(seed), 9)
    spread = ParityGame.from_edges(
        game.owner,
        game.priority * 10**12 + game.priority % 2,
        game.source,
        game.targets,
    )
    a, b = synthesize(game), synthesize(spread)
    assert a.cooperative.tolist() == b.cooperative.tolist()
    assert a.robot_wins.tolist() == b.robot_wins.tolist()
    assert (a.robot, a.human, a.conditions) == (b.robot, b.human, b.conditions)


def test_solving_a_priority_of_10_18_is_instant_and_right(tmp_path: Path) -> None:
    path = tmp_path / "g.pg"
    path.write_text(TWO_VERTICES.format(p=10**18))
    out = tmp_path / "t.json"
    assert main(["solve", str(path), "-o", str(out), "--no-timings"]) == 0
    assert '"priority":[1000000000000000000,3]' in out.read_text()


# -- HOA ----------------------------------------------------------------------------------

pytest.importorskip("spot")

HOA = """HOA: v1
States: {states}
Start: 0
AP: {ap}
acc-name: Buchi
Acceptance: 1 Inf(0)
spot-state-player: 1
--BODY--
State: 0
[t] {dest} {{0}}
--END--
"""


def _hoa(tmp_path: Path, states: str = "1", ap: str = "0", dest: str = "0") -> str:
    path = tmp_path / "g.hoa"
    path.write_text(HOA.format(states=states, ap=ap, dest=dest))
    return str(path)


def _solve_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "bad_alloc" not in err
    return err


def test_hoa_claiming_a_billion_states_is_refused_before_allocating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _hoa(tmp_path, states="1000000000")
    err = _solve_error(["solve", "--format", "hoa", path], capsys)
    assert f"{path}:2:9:" in err and "claims 1,000,000,000 states" in err


@pytest.mark.parametrize("dest", ["900000000", "4000000000"])
def test_hoa_edge_to_a_huge_state_number_is_refused(
    dest: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _hoa(tmp_path, dest=dest)
    err = _solve_error(["solve", path], capsys)
    assert f"{path}:10:5:" in err and "does not exist" in err


def test_hoa_claiming_a_billion_propositions_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _hoa(tmp_path, ap="1000000000")
    err = _solve_error(["solve", path], capsys)
    assert f"{path}:4:5:" in err and "1,000,000,000 atomic propositions" in err


def test_hoa_universal_branching_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _hoa(tmp_path, dest="0&0")
    err = _solve_error(["solve", path], capsys)
    assert f"{path}:10:6:" in err and "universal branching" in err


def test_format_hoa_on_a_pgsolver_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Spot reads pgsolver text too, as a different (dual) game: it answered
    # "wins alone" for a game the robot does not win.
    path = tmp_path / "g.pg"
    path.write_text(TWO_VERTICES.format(p=2))
    err = _solve_error(["solve", "--format", "hoa", str(path)], capsys)
    assert f"{path}:1:1: error: not a HOA file" in err and "--format pg" in err


def test_format_pg_on_a_hoa_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _hoa(tmp_path)
    err = _solve_error(["solve", "--format", "pg", path], capsys)
    assert f"{path}:1:1: error: this is a HOA automaton" in err and "--format hoa" in err
