"""Unit tests of the solver primitives on hand-made games with hand-computed answers,
and of the pgsolver reader on every corner input of the corpus."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import CORNER

from hrli.errors import GameFormatError
from hrli.solver.attractor import (
    Arena,
    attractor,
    cooperative_attractor,
    cooperative_safety,
    force_closure,
)
from hrli.solver.cooperative import cooperative_buchi, cooperative_region
from hrli.solver.game import HUMAN, ROBOT, ParityGame
from hrli.solver.pgsolver import parse_pgsolver, read_pgsolver, write_pgsolver
from hrli.solver.registry import SOLVERS, get_solver
from hrli.solver.scc import _tarjan, nontrivial, strongly_connected_components
from hrli.solver.templates import synthesize
from hrli.solver.zielonka import zielonka


def game(owner: list[int], priority: list[int], succ: list[list[int]]) -> ParityGame:
    src = [v for v, ws in enumerate(succ) for _ in ws]
    tgt = [w for ws in succ for w in ws]
    return ParityGame.from_edges(owner, priority, src, tgt)


def verts(mask: np.ndarray) -> list[int]:
    return [int(v) for v in np.flatnonzero(mask)]


# A 5-vertex game:  0(R) -> 1, 2;  1(H) -> 0, 3;  2(H) -> 3;  3(R) -> 3;  4(R) -> 4, 0
CHAIN = game([0, 1, 1, 0, 0], [0, 1, 2, 3, 4], [[1, 2], [0, 3], [3], [3], [4, 0]])


def test_attractors_by_hand() -> None:
    a = Arena(CHAIN)
    target = np.zeros(5, dtype=bool)
    target[3] = True
    # Robot: 2 (human, only successor 3) joins; 1 (human, may go to 0) does
    # not; 0 (robot) joins via 2; then 1 (all successors 0, 3 in) joins; 4 via 0.
    assert verts(attractor(a, target, ROBOT)) == [0, 1, 2, 3, 4]
    # Human: 1 joins (edge to 3), 2 joins; 0 (robot, both successors in) joins;
    # 4 (robot) can stay on its self-loop: not attracted.
    assert verts(attractor(a, target, HUMAN)) == [0, 1, 2, 3]
    # Everybody cooperates: backward reachability.
    assert verts(cooperative_attractor(a, target)) == [0, 1, 2, 3, 4]
    # Nobody cooperates: only 2 is forced; 0 and 1 can cycle 0 -> 1 -> 0.
    assert verts(force_closure(a, target)) == [2, 3]
    # Inside the subgame without vertex 2, the robot at 0 must go to 1,
    # where the human can return to 0 for ever.
    sub = np.ones(5, dtype=bool)
    sub[2] = False
    assert verts(attractor(a, target, ROBOT, sub)) == [3]


def test_cooperative_safety_by_hand() -> None:
    a = Arena(CHAIN)
    safe = np.array([True, True, True, False, False])
    # From 0 and 1 the cycle 0 -> 1 -> 0 stays safe; from 2 every path goes to 3.
    assert verts(cooperative_safety(a, safe)) == [0, 1]


def test_scc_by_hand() -> None:
    comp, count = strongly_connected_components(CHAIN.offsets, CHAIN.targets)
    # SCCs: {0, 1}, {2}, {3} (self-loop), {4} (self-loop).
    assert count == 4
    assert comp[0] == comp[1] and len({int(c) for c in comp}) == 4
    assert verts(nontrivial(CHAIN.offsets, CHAIN.targets, comp, count)) == [0, 1, 3, 4]
    mask = np.array([True, False, True, True, True])
    comp, count = strongly_connected_components(CHAIN.offsets, CHAIN.targets, mask)
    assert comp[1] == -1 and count == 4
    assert verts(nontrivial(CHAIN.offsets, CHAIN.targets, comp, count)) == [3, 4]


def test_scc_on_a_long_path_does_not_recurse() -> None:
    n = 200_000  # a path 0 -> 1 -> ... -> n-1 -> 0: one SCC, deep DFS
    g = ParityGame.from_edges(
        np.zeros(n), np.zeros(n), np.arange(n), (np.arange(n) + 1) % n
    )
    comp, count = _tarjan(g.offsets, g.targets, np.ones(n, dtype=bool))
    assert count == 1 and (comp == 0).all()


def _partition(comp: np.ndarray) -> set[frozenset[int]]:
    groups: dict[int, set[int]] = {}
    for v, c in enumerate(comp.tolist()):
        if c >= 0:
            groups.setdefault(c, set()).add(v)
    return {frozenset(g) for g in groups.values()}


@pytest.mark.parametrize("seed", range(6))
def test_hybrid_scc_equals_tarjan(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(seed)
    n = 9000
    # Sparse: many small SCCs and a big one, plus trivial vertices.
    deg = rng.integers(0, 3, size=n)
    src = np.repeat(np.arange(n), deg)
    g = ParityGame.from_edges(np.zeros(n), np.zeros(n), src, rng.integers(0, n, size=len(src)))
    a = Arena(g)
    mask = rng.random(n) < 0.9
    plain, _ = _tarjan(a.offsets, a.targets, mask)
    fast, _ = strongly_connected_components(a.offsets, a.targets, mask, a.in_offsets, a.in_sources)
    assert _partition(fast) == _partition(plain)
    # The same through SciPy, which runs on large games only.
    monkeypatch.setattr("hrli.solver.scc.SMALL_EDGES", 0)
    compiled, _ = strongly_connected_components(a.offsets, a.targets, mask)
    assert _partition(compiled) == _partition(plain)


def test_zielonka_by_hand() -> None:
    # CHAIN: 3 has a self-loop of priority 3 (odd): human wins 3, and every
    # vertex the human can force there: 2 (only to 3), 1 (edge to 3), 0
    # (robot; both successors lose).  4 loops on priority 4: robot wins 4.
    robot, human = zielonka(CHAIN)
    assert verts(robot) == [4]
    assert verts(human) == [0, 1, 2, 3]
    # Hand example with a nested decision:
    # 0(R,p1) -> 1, 2 ; 1(H,p2) -> 0, 1 ; 2(H,p0) -> 2
    # 2 is a priority-0 sink: robot wins 2, so robot wins 0 by going to 2;
    # at 1 the human can stay (priority 2, robot wins) or go to 0 (robot wins).
    g = game([0, 1, 1], [1, 2, 0], [[1, 2], [0, 1], [2]])
    robot, human = zielonka(g)
    assert verts(robot) == [0, 1, 2]
    # Same game with the sink's priority 1: the robot must avoid 2; from 0
    # going to 1 the human can bounce 1 -> 0 -> 1 ... (max priority 2, even)
    # or stay at 1 (2, even): robot wins 0 and 1, human wins 2.
    g = game([0, 1, 1], [1, 2, 1], [[1, 2], [0, 1], [2]])
    robot, human = zielonka(g)
    assert verts(robot) == [0, 1] and verts(human) == [2]


def test_cooperative_region_and_buchi_by_hand() -> None:
    # CHAIN: good cycles: 4's self-loop (priority 4, even).  The 0-1 cycle has
    # max priority 1, 3's loop 3: both odd.  So only 4 is cooperatively winning.
    a = Arena(CHAIN)
    assert verts(cooperative_region(CHAIN, a)) == [4]
    everything = np.ones(5, dtype=bool)
    t = np.zeros(5, dtype=bool)
    t[1] = True
    # Paths visiting 1 infinitely often: via the 0-1 cycle, from 0, 1, 4.
    assert verts(cooperative_buchi(a, everything, t)) == [0, 1, 4]


def test_synthesize_tiny_by_hand() -> None:
    # tiny.pg: 0(R,2) -> 0, 1 ; 1(H,1) -> 1, 0.  Both players together win
    # everywhere; the human must not stay at 1 for ever: the one live group
    # {1 -> 0} conditioned on {1}.  The robot wins alone only at 0.
    g = parse_pgsolver("parity 1;\n0 2 0 0,1;\n1 1 1 1,0;\n")
    pair = synthesize(g)
    assert verts(pair.cooperative) == [0, 1]
    assert verts(pair.robot_wins) == [0]
    assert pair.robot.unsafe == pair.robot.co_live == pair.robot.live_groups == ()
    assert pair.human.unsafe == pair.human.co_live == ()
    assert pair.conditions == ((1,),)
    (group,) = pair.human.live_groups
    assert group.condition == 0
    assert [(int(g.source[e]), int(g.targets[e])) for e in group.edges] == [(1, 0)]


def test_synthesize_is_deterministic() -> None:
    rng = np.random.default_rng(5)
    n = 300
    deg = rng.integers(1, 4, size=n)
    src = np.repeat(np.arange(n), deg)
    g = ParityGame.from_edges(
        rng.integers(0, 2, size=n), rng.integers(0, 8, size=n), src, rng.integers(0, n, len(src))
    )
    a, b = synthesize(g), synthesize(g)
    assert (a.robot, a.human, a.conditions) == (b.robot, b.human, b.conditions)


def test_registry() -> None:
    assert {"zielonka", "cosmo"} <= set(SOLVERS)
    for info in SOLVERS.values():
        assert info.description and info.id
    with pytest.raises(KeyError, match="known: "):
        get_solver("nope")


# ---- pgsolver corner inputs (expected answers by hand) ----------------------


def corner(name: str) -> Path:
    path = CORNER / name
    return path


def test_corner_deadend_is_reported_with_position() -> None:
    with pytest.raises(GameFormatError) as err:
        read_pgsolver(corner("deadend.pg"))
    text = str(err.value)
    assert "deadend.pg:3:1" in text and "dead end" in text


def test_corner_deadend_loop_lose() -> None:
    # 1 (human, priority 1) has no successor: it becomes a self-loop on an
    # even priority (0), losing for the human.  Then the robot wins everywhere
    # (from 0 it may loop on 2 or go to 1).
    g = read_pgsolver(corner("deadend.pg"), dead_end="loop-lose")
    assert list(g.successors(1)) == [1] and int(g.priority[1]) == 0
    robot, _ = zielonka(g)
    assert verts(robot) == [0, 1]
    # A robot dead end gets an odd priority.
    g = parse_pgsolver("0 2 1 0,1;\n1 2 0;\n", dead_end="loop-lose")
    assert int(g.priority[1]) == 1


def test_corner_noncontig_ids() -> None:
    g = read_pgsolver(corner("noncontig.pg"))
    assert list(g.ids) == [0, 5, 10] and g.initial == 0
    # 10 is a human self-loop on priority 1: lost for the robot; 5 (human)
    # can go there; 0 (robot) must go to 5.  Cooperatively 0 and 5 win via
    # the cycle 0 -> 5 -> 0 (max priority 2).
    pair = synthesize(g)
    assert verts(pair.cooperative) == [0, 1]
    assert verts(pair.robot_wins) == []
    unsafe = [(int(g.ids[g.source[e]]), int(g.ids[g.targets[e]])) for e in pair.human.unsafe]
    assert unsafe == [(5, 10)]


def test_corner_names() -> None:
    g = read_pgsolver(corner("names.pg"))
    assert g.names == ("a", "b")
    assert 'parity 1;\n0 2 0 0,1 "a";\n1 1 1 0 "b";\n' == write_pgsolver(g)
    robot, _ = zielonka(g)
    assert verts(robot) == [0, 1]  # 1 must return to 0, which loops on 2


def test_corner_startline() -> None:
    g = read_pgsolver(corner("startline.pg"))
    assert g.initial == 0 and g.n == 2
    g = parse_pgsolver("parity 1;\nstart 1;\n0 2 0 0,1;\n1 1 1 1;\n")
    assert g.initial == 1
    assert write_pgsolver(g).startswith("parity 1;\nstart 1;\n")


def test_corner_spaces_after_commas_are_read() -> None:
    g = read_pgsolver(corner("spaces.pg"))
    # "0 2 0 1, 0;" is the list 1, 0 (CoSMo reads only 1).
    assert [int(w) for w in g.successors(0)] == [1, 0]
    pair = synthesize(g)
    assert verts(pair.cooperative) == [0]  # 1 loops on priority 1
    with pytest.raises(GameFormatError, match="separated by commas"):
        parse_pgsolver("0 2 0 1 0;\n1 1 1 1;\n")


def test_corner_noheader() -> None:
    g = read_pgsolver(corner("noheader.pg"))
    assert g.n == 2 and [int(w) for w in g.successors(0)] == [0, 1]
    robot, human = zielonka(g)
    assert verts(robot) == [0] and verts(human) == [1]


def test_corner_oddmax() -> None:
    # 0(H,3) -> 1, 2 ; 1(R,2) -> 0, 1 ; 2(H,1) -> 2, 0.  The robot wins at 1
    # (self-loop on 2); the human wins 0 (go to 2) and 2 (stay on 1).
    g = read_pgsolver(corner("oddmax.pg"))
    robot, human = zielonka(g)
    assert verts(robot) == [1] and verts(human) == [0, 2]
    pair = synthesize(g)
    assert verts(pair.cooperative) == [0, 1, 2]


def test_corner_mm11() -> None:
    # Only vertex 0 (priority 2, self-loop) is cooperatively winning; the rest
    # never sees an even priority above 1 infinitely often.
    g = read_pgsolver(corner("mm11.pg"))
    pair = synthesize(g)
    assert verts(pair.cooperative) == [0]
    assert verts(pair.robot_wins) == []
    assert [(int(g.source[e]), int(g.targets[e])) for e in pair.human.unsafe] == [(0, 2)]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("0 2 0 0;\n0 1 1 0;\n", "defined twice"),
        ("0 2 0 7;\n", "successor 7 of vertex 0 is not defined"),
        ("0 2 3 0;\n", "owner must be 0"),
        ("0 -1 0 0;\n", "non-negative"),
        ("0 2 0 0\n", "expected ';'"),
        ("", "no vertex"),
        ("start 4;\n0 2 0 0;\n", "start vertex 4"),
        ("0 2 0 0; foo;\n", "unknown statement"),
    ],
)
def test_pgsolver_errors(text: str, message: str) -> None:
    with pytest.raises(GameFormatError, match=message):
        parse_pgsolver(text, "x.pg")


def test_pgsolver_comments_and_several_statements_per_line() -> None:
    g = parse_pgsolver("parity 1; # header\n0 2 0 0,1; 1 1 1 1,0;\n")
    assert g.n == 2 and g.m == 4


def test_scc_with_parallel_edges_equals_tarjan(monkeypatch: pytest.MonkeyPatch) -> None:
    """Parallel edges (two actions between the same states) must not confuse the SCC routine."""
    monkeypatch.setattr("hrli.solver.scc.SMALL_EDGES", 0)  # the SciPy path
    rng = np.random.default_rng(7)
    n = 300
    src = np.repeat(np.arange(n), 3)
    tgt = rng.integers(0, n, size=len(src))
    tgt[1::3] = tgt[0::3]  # every vertex has a doubled edge
    g = ParityGame.from_edges(np.zeros(n), np.zeros(n), src, tgt)
    a = Arena(g)
    before = a.targets.copy()
    for mask in (None, rng.random(n) < 0.7):
        fast, count = strongly_connected_components(a.offsets, a.targets, mask)
        assert np.array_equal(a.targets, before)  # the caller's arrays are not rewritten
        plain, plain_count = _tarjan(a.offsets, a.targets, mask)
        assert count == plain_count and _partition(fast) == _partition(plain)


@pytest.mark.parametrize("seed", range(4))
def test_canonical_pgsolver_reader_equals_the_general_one(seed: int) -> None:
    """The canonical-layout reader gives the general vectorised reader's game, and
    declines (None) every layout it does not handle, which the others then read."""
    from hrli.solver.pgsolver import _parse_canonical, _parse_fast

    rng = np.random.default_rng(seed)
    n = 200
    degree = rng.integers(1, 4, size=n)
    game = ParityGame.from_edges(
        rng.integers(0, 2, size=n), rng.integers(0, 9, size=n), np.repeat(np.arange(n), degree),
        rng.integers(0, n, size=int(degree.sum())),
    )
    text = write_pgsolver(game, start=False)
    data = text.encode()
    fast, canon = _parse_fast(data), _parse_canonical(data)
    assert fast is not None and canon is not None
    for key in ("owner", "priority", "offsets", "targets", "ids"):
        assert np.array_equal(getattr(fast, key), getattr(canon, key)), key
    assert canon.initial == fast.initial == 0
    # Layouts left to the other readers: extra spaces, ids out of order, a
    # successor that is not defined, a name, a dead end.
    lines = text.splitlines()
    body = "\n".join(lines[1:]) + "\n"
    variants = [
        lines[0] + "\n" + body.replace(",", " , ", 1),
        lines[0] + "\n" + body.replace(" ", "  ", 1),
        "\n".join([lines[0], lines[2], lines[1], *lines[3:]]) + "\n",
        text.replace(";", f",{n + 5};", 2),
        text.replace(";", ' "v";', 2),
        "\n".join([lines[0], "0 1 0;", *lines[2:]]) + "\n",
        text + "start 3;\n",
    ]
    for variant in variants:
        assert _parse_canonical(variant.encode()) is None, variant[:80]
    # ... and the ones the canonical reader declines are still read (or refused) as before.
    swapped = parse_pgsolver(variants[2])
    assert np.array_equal(np.sort(swapped.ids), np.arange(n))
    spaced = parse_pgsolver(variants[0])
    assert np.array_equal(spaced.targets, game.targets)


def test_reverse_csr_through_scipy_equals_the_argsort(monkeypatch: pytest.MonkeyPatch) -> None:
    """The large-game transpose gives the small-game reverse arrays exactly."""
    rng = np.random.default_rng(3)
    n = 2000
    degree = rng.integers(1, 4, size=n)
    g = ParityGame.from_edges(np.zeros(n), np.zeros(n), np.repeat(np.arange(n), degree),
                              rng.integers(0, n, size=int(degree.sum())))
    small = Arena(g)
    monkeypatch.setattr("hrli.solver.attractor.SMALL_EDGES", 0)
    large = Arena(g)
    assert np.array_equal(small.in_offsets, large.in_offsets)
    assert np.array_equal(small.in_sources, large.in_sources)
