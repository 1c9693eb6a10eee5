"""The solver's vectorised graph kernels against plain fixpoint definitions.

Closures, the incremental layers of the template construction, SCCs and the
small helpers are computed here a second time, by the textbook definitions
written as naive loops over edge lists, on seeded random games with parallel
edges and self-loops; both code paths of each kernel run (numpy for small
games, SciPy's row gather and SCC routine for large ones, forced by lowering
the size thresholds).
"""

from __future__ import annotations

import numpy as np
import pytest

from hrli.solver import attractor as attractor_module
from hrli.solver.attractor import (
    Arena,
    ForceLayers,
    attractor,
    cooperative_attractor,
    force_closure,
    ranges,
)
from hrli.solver.cooperative import components
from hrli.solver.game import HUMAN, ROBOT, ParityGame
from hrli.solver.scc import _tarjan, nontrivial, strongly_connected_components


def random_game(seed: int, n: int = 400) -> ParityGame:
    rng = np.random.default_rng(seed)
    degree = rng.integers(1, 4, size=n)
    sources = np.repeat(np.arange(n), degree)
    targets = rng.integers(0, n, size=len(sources))
    # Parallel edges (two actions between the same states) and self-loops.
    targets[::5] = targets[np.maximum(np.arange(0, len(targets), 5) - 1, 0)]
    targets[::9] = sources[::9]
    return ParityGame.from_edges(rng.integers(0, 2, size=n), rng.integers(0, 4, size=n),
                                 sources, targets)


def successors(game: ParityGame) -> list[list[int]]:
    return [game.targets[game.offsets[v]:game.offsets[v + 1]].tolist() for v in range(game.n)]


def naive_closure(game: ParityGame, target: np.ndarray, mask: np.ndarray,
                  existential: np.ndarray) -> np.ndarray:
    """Least X ⊇ T ∩ M: v ∈ M joins if existential and some successor is in X, or
    if it has successors in M and all of them are in X (iterated to the fixpoint)."""
    succ = successors(game)
    x = target & mask
    changed = True
    while changed:
        changed = False
        for v in range(game.n):
            if x[v] or not mask[v]:
                continue
            inside = [w for w in succ[v] if mask[w]]
            joins = any(x[w] for w in inside) if existential[v] else (
                bool(inside) and all(x[w] for w in inside))
            if joins:
                x[v] = changed = True
    return x


@pytest.fixture(params=["numpy", "scipy"])
def large_paths(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> bool:
    """Run a test on the small-game kernels, then with the large-game ones."""
    if request.param == "scipy":
        monkeypatch.setattr(attractor_module, "SMALL_EDGES", 0)
        monkeypatch.setattr(attractor_module, "_ROW_GATHER_MIN", 0)
        monkeypatch.setattr("hrli.solver.scc.SMALL_EDGES", 0)
        monkeypatch.setattr("hrli.solver.cooperative.SMALL_EDGES", 0)
        return True
    return False


@pytest.mark.parametrize("seed", range(5))
def test_closures_equal_their_definition(seed: int, large_paths: bool) -> None:
    game = random_game(seed)
    arena = Arena(game)
    assert (arena._rows is not None) == large_paths
    rng = np.random.default_rng(100 + seed)
    nobody = np.zeros(game.n, dtype=bool)
    everybody = np.ones(game.n, dtype=bool)
    for share in (0.02, 0.2):
        target = rng.random(game.n) < share
        for mask in (everybody, rng.random(game.n) < 0.8):
            for player in (ROBOT, HUMAN):
                assert np.array_equal(
                    attractor(arena, target, player, mask),
                    naive_closure(game, target, mask, arena.player_mask(player)),
                )
            assert np.array_equal(force_closure(arena, target, mask),
                                  naive_closure(game, target, mask, nobody))
            assert np.array_equal(cooperative_attractor(arena, target, mask),
                                  naive_closure(game, target, mask, everybody))


@pytest.mark.parametrize("seed", range(4))
def test_force_layers_equal_their_definition(seed: int, large_paths: bool) -> None:
    """After every layer: R is the force closure of what was added, and
    ``pending(p)`` is every vertex of ``p`` outside R with an edge into R."""
    game = random_game(seed, 300)
    arena = Arena(game)
    rng = np.random.default_rng(200 + seed)
    mask = rng.random(game.n) < 0.9
    seed_set = rng.random(game.n) < 0.03
    nobody = np.zeros(game.n, dtype=bool)
    layers = ForceLayers(arena, mask, seed_set)
    added = seed_set & mask
    succ = successors(game)
    for step in range(40):
        region = naive_closure(game, added, mask, nobody)
        assert np.array_equal(layers.region, region)
        player = (ROBOT, HUMAN, None)[step % 3]
        expected = [v for v in range(game.n)
                    if mask[v] and not region[v] and any(region[w] for w in succ[v])
                    and (player is None or game.owner[v] == player)]
        layer = layers.pending(player)
        assert layer.tolist() == expected
        into = [e for v in expected for e in range(game.offsets[v], game.offsets[v + 1])
                if region[game.targets[e]]]
        assert layers.edges_into_region(layer).tolist() == into
        layers.add(layer)
        added[layer] = True


@pytest.mark.parametrize("seed", range(4))
def test_sccs_with_parallel_edges_equal_tarjan(seed: int, large_paths: bool) -> None:
    game = random_game(seed, 600)
    arena = Arena(game)
    assert not arena.parallel_free()
    rng = np.random.default_rng(300 + seed)
    for mask in (None, rng.random(game.n) < 0.7):
        plain, plain_count = _tarjan(arena.offsets, arena.targets, mask)
        for reverse in (False, True):
            extra = (arena.in_offsets, arena.in_sources) if reverse else ()
            comp, count = strongly_connected_components(arena.offsets, arena.targets, mask,
                                                        *extra)
            assert count == plain_count
            assert np.array_equal(comp >= 0, plain >= 0)
            # The same partition: component numbers map one to one.
            pairs = {(int(a), int(b)) for a, b in zip(comp, plain, strict=True) if a >= 0}
            assert len(pairs) == count == len({a for a, _ in pairs}) == len({b for _, b in pairs})
            assert np.array_equal(nontrivial(arena.offsets, arena.targets, comp, count),
                                  nontrivial(arena.offsets, arena.targets, plain, plain_count))
        if mask is not None:
            comp, count = components(arena, mask)
            assert count == plain_count


def test_parallel_free_is_detected(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("hrli.solver.scc.SMALL_EDGES", 0)
    n = 500
    sources = np.repeat(np.arange(n), 3)
    # Three distinct successors each (v+1, v+2, v+3): no parallel edge, one SCC.
    targets = (sources + np.tile([1, 2, 3], n)) % n
    game = ParityGame.from_edges(np.zeros(n), np.zeros(n), sources, targets)
    arena = Arena(game)
    assert arena.parallel_free()
    comp, count = strongly_connected_components(
        arena.offsets, arena.targets, None, arena.in_offsets, arena.in_sources, simple=True)
    plain, plain_count = _tarjan(arena.offsets, arena.targets)
    assert count == plain_count == 1 and (comp == 0).all()
    doubled = ParityGame.from_edges(np.zeros(n), np.zeros(n), np.append(sources, 7),
                                    np.append(targets, targets[21]))
    assert not Arena(doubled).parallel_free()


def test_distinct_and_out_edge_ids_on_both_branches() -> None:
    game = random_game(9, 1000)
    arena = Arena(game)
    rng = np.random.default_rng(9)
    for k in (0, 1, 5, 30, 3000):  # below and above the n/16 switch
        values = rng.integers(0, game.n, size=k).astype(arena.index)
        assert arena.distinct(values).tolist() == sorted(set(values.tolist()))
    for k in (3, 200, 900):  # below and above the n/8 switch
        vertices = np.sort(rng.choice(game.n, size=k, replace=False))
        expected = [e for v in vertices.tolist()
                    for e in range(game.offsets[v], game.offsets[v + 1])]
        assert arena.out_edge_ids(vertices).tolist() == expected
        assert ranges(arena.offsets, vertices).tolist() == expected
    # Unsorted input keeps the order of the vertices given.
    assert arena.out_edge_ids(np.array([5, 2])).tolist() == [
        *range(game.offsets[5], game.offsets[6]), *range(game.offsets[2], game.offsets[3])]


def test_ids_read_as_the_tuple_of_their_ids() -> None:
    from hrli.solver.game import Ids

    values = (3, 7, 8, 20)
    ids = Ids(np.array(values, dtype=np.int32))
    assert len(ids) == 4 and list(ids) == [3, 7, 8, 20] and ids[1] == 7 and ids[-1] == 20
    assert all(type(x) is int for x in ids) and type(ids[0]) is int
    assert ids[1:3] == (7, 8) and isinstance(ids[1:3], Ids)
    assert ids == values and ids == Ids(np.array(values, dtype=np.int64))
    assert hash(ids) == hash(values)
    assert ids != (3, 7, 8) and ids != Ids([3, 7, 8]) and ids != "3 7 8 20"
    assert 8 in ids and 9 not in ids
    # Tuple order: the first difference decides, else the shorter is smaller.
    assert Ids([3, 7]) < ids < Ids([3, 9]) and Ids([3, 7, 8, 20, 1]) > ids >= values
    assert sorted([Ids([2, 5]), Ids([2]), Ids([1, 9])]) == [(1, 9), (2,), (2, 5)]
    assert np.asarray(ids) is np.asarray(ids) and np.asarray(ids, dtype=np.int64).tolist() == [
        3, 7, 8, 20]
    assert Ids() == () and len(Ids()) == 0
    import pickle

    assert pickle.loads(pickle.dumps(ids)) == ids


@pytest.mark.parametrize("seed", range(4))
def test_force_layers_note_the_attractor_only_when_it_is_one(seed: int,
                                                            large_paths: bool) -> None:
    game = random_game(seed, 300)
    rng = np.random.default_rng(400 + seed)
    mask = rng.random(game.n) < 0.9
    target = rng.random(game.n) < 0.05
    for player in (ROBOT, HUMAN):
        arena = Arena(game)
        layers = ForceLayers(arena, mask, target)
        while (layer := layers.pending(player)).size:
            layers.note_attractor(player)  # not exhausted yet: ignored
            assert arena.recall(player, target, mask) is None
            layers.add(layer)
        layers.note_attractor(1 - player)  # not the other player's attractor
        assert arena.recall(1 - player, target, mask) is None
        layers.note_attractor(player)
        expected = naive_closure(game, target, mask, arena.player_mask(player))
        known = arena.recall(player, target, mask)
        assert known is not None and np.array_equal(known, expected)
        assert np.array_equal(attractor(arena, target, player, mask), expected)
        # After a layer of the other player, R is no attractor any more.
        other = layers.pending(1 - player)
        fresh = Arena(game)
        again = ForceLayers(fresh, mask, target)
        while (layer := again.pending(player)).size:
            again.add(layer)
        if other.size:
            again.add(again.pending(1 - player))
            again.note_attractor(player)
            assert fresh.recall(player, target, mask) is None
