"""The explorer's kernels: counting thresholds, the visited-state table, the label program.

Each is checked against an independent oracle: the naive reference explorer
(:mod:`hrli.compiler.reference`, which evaluates the lifted formulas), the
formula table's own recursive ``evaluate``, or a Python ``dict``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hrli.compiler import model as m
from hrli.compiler.explore import (
    _HASH_MULTIPLIER,
    BatchEval,
    Compiled,
    _Store,
    _Visited,
    successors,
)
from hrli.compiler.ground import build_state_graph, explore_classical
from hrli.compiler.labels import LabelCompiler, label_states
from hrli.compiler.pddl import parse_domain, parse_problem
from hrli.compiler.reachability import ground
from hrli.compiler.reference import reference_explore
from hrli.compiler.task import parse_task
from hrli.compiler.task_query import expand, propositions

# Four cardinality preconditions, each written as PDDL writes them (a
# quantifier over distinct objects), one per (junction, sign) pair, and one
# over neighbouring pairs only (not every pair: no threshold).
COUNTING_DOMAIN = """
(define (domain counting)
  (:requirements :adl)
  (:types obj)
  (:predicates (on ?x - obj) (near ?x ?y - obj))
  (:action switch-on :parameters (?x - obj)
    :precondition (not (on ?x)) :effect (on ?x))
  (:action switch-off :parameters (?x - obj)
    :precondition (on ?x) :effect (not (on ?x)))
  (:action fewer-than-three-on :parameters ()
    :precondition (not (exists (?x ?y ?z - obj)
                    (and (on ?x) (on ?y) (on ?z)
                         (not (= ?x ?y)) (not (= ?x ?z)) (not (= ?y ?z)))))
    :effect (and))
  (:action two-on :parameters ()
    :precondition (exists (?x ?y - obj) (and (on ?x) (on ?y) (not (= ?x ?y))))
    :effect (and))
  (:action fewer-than-two-off :parameters ()
    :precondition (forall (?x ?y - obj) (or (= ?x ?y) (on ?x) (on ?y)))
    :effect (and))
  (:action two-off :parameters ()
    :precondition (exists (?x ?y - obj)
                    (and (not (on ?x)) (not (on ?y)) (not (= ?x ?y))))
    :effect (and))
  (:action no-neighbours-on :parameters ()
    :precondition (not (exists (?x ?y - obj) (and (near ?x ?y) (on ?x) (on ?y))))
    :effect (and)))
"""

COUNTING_PROBLEM = """
(define (problem five) (:domain counting)
  (:objects o1 o2 o3 o4 o5 - obj)
  (:init (near o1 o2) (near o2 o3) (near o3 o4))
  (:goal (and)))
"""

COUNTING_TASK = """
players robot: switch-on fewer-than-three-on two-on
players human: switch-off fewer-than-two-off two-off no-neighbours-on
first robot
define lit(x) := on(x)
define three := count x in obj: lit(x) >= 3
define pair := exists x, y in obj: x != y & on(x) & on(y)
define odd := on(o1) xor on(o2) xor on(o3) xor three
define same := (on(o4) <-> on(o5)) <-> pair
robot: G F (three | odd)
human: G F (same & !pair)
"""


def _counting() -> tuple[m.Domain, m.Problem, m.Task]:
    domain = parse_domain(COUNTING_DOMAIN)
    problem = parse_problem(COUNTING_PROBLEM)
    return domain, problem, parse_task(COUNTING_TASK, "<task>", domain, problem)


def _residual(compiled: Compiled, schema: str) -> int:
    (k,) = [k for k, a in enumerate(compiled.task.actions) if a.schema == schema]
    return int(compiled.residual[k])



def _same_edges(fast: Any, ref: Any) -> None:
    """Every state's out-edges, as (action name, target), equal the reference's."""
    for s in range(fast.n_states):
        assert [(fast.edge_name(e), int(fast.targets[e])) for e in fast.out_edges(s)] \
            == ref.edges[s]


def _same_classical(domain: Any, problem: Any) -> None:
    """The classical (one-player) exploration equals the reference explorer's."""
    fast = explore_classical(domain, problem)
    ref = reference_explore(domain, problem)
    assert (fast.n_states, fast.n_edges) == (ref.n_states, ref.n_edges)
    _same_edges(fast, ref)

def test_complete_clause_families_become_thresholds() -> None:
    domain, problem, _ = _counting()
    compiled = Compiled(ground(domain, problem), None)
    for schema in ("fewer-than-three-on", "two-on", "fewer-than-two-off", "two-off"):
        thresholds, rest = compiled.junction_plan(_residual(compiled, schema))
        assert len(thresholds) == 1 and rest == (), schema
    # over neighbouring pairs only: 3 of the C(5, 2) = 10 clauses, evaluated one by one
    thresholds, rest = compiled.junction_plan(_residual(compiled, "no-neighbours-on"))
    assert thresholds == () and len(rest) == 3


@pytest.mark.parametrize("dead_end", ["wait", "lose"])
def test_counting_game_matches_reference(dead_end: str) -> None:
    domain, problem, task = _counting()
    props = [(name, expand(atom, task)) for name, atom in propositions(task)]
    assert [name for name, _ in props] == ["three", "odd", "same", "pair"]
    fast = build_state_graph(domain, problem, task, dead_end=dead_end, propositions=props)
    schemas = {r.schema: 0 for r in task.players.robot} | {r.schema: 1 for r in task.players.human}
    ref = reference_explore(domain, problem, owner=lambda schema, args: schemas[schema], first=0,
                            dead_end=dead_end, task=task, propositions=props)
    assert (fast.n_states, fast.n_edges) == (ref.n_states, ref.n_edges)
    assert fast.n_states == 2 * 2**5  # every on/off pattern, with either player to move
    for s in range(fast.n_states):
        got = [(fast.edge_name(e), int(fast.targets[e])) for e in fast.out_edges(s)]
        assert got == ref.edges[s]
        assert tuple(bool(v) for v in fast.labels[s]) == ref.labels[s]


def test_counting_classical_matches_reference() -> None:
    domain, problem, _ = _counting()
    _same_classical(domain, problem)


def test_threshold_over_several_words_matches_formula() -> None:
    """70 fluents span two state words."""
    objects = " ".join(f"o{i}" for i in range(70))
    domain = parse_domain(COUNTING_DOMAIN)
    problem = parse_problem(COUNTING_PROBLEM.replace("o1 o2 o3 o4 o5", objects))
    compiled = Compiled(ground(domain, problem), None)
    assert compiled.words == 2
    nodes = [_residual(compiled, s) for s in ("fewer-than-three-on", "two-on",
                                               "fewer-than-two-off", "two-off")]
    rng = np.random.default_rng(7)
    rows = np.zeros((120, 2), dtype=np.uint64)
    for i in range(len(rows)):
        # popcounts around every bound: 0-4 bits on, or 0-4 bits off
        k = int(rng.integers(0, 5))
        on = rng.choice(70, size=k, replace=False)
        bits = set(on.tolist()) if i % 2 else set(range(70)) - set(on.tolist())
        for b in bits:
            rows[i, b >> 6] |= np.uint64(1 << (b & 63))
    ev = BatchEval(compiled, rows)
    bit_of = compiled.bit_of
    for node in nodes:
        assert compiled.junction_plan(node)[0]
        got = ev.value(node)
        for i, row in enumerate(rows):
            def true(atom: int, row: np.ndarray = row) -> bool:
                b = bit_of[atom]
                return bool((int(row[b >> 6]) >> (b & 63)) & 1)
            assert bool(got[i]) == compiled.formulas.evaluate(node, true)


@pytest.mark.parametrize("words", [1, 2])
def test_visited_numbers_in_order_of_first_occurrence(words: int) -> None:
    rng = np.random.default_rng(words)
    # a pool of distinct rows, many sharing their first word (only the second tells them apart)
    pool = rng.integers(0, 2**63, size=(3000, words), dtype=np.uint64)
    if words == 2:
        pool[1500:, 0] = pool[:1500, 0]
    pool = np.unique(pool, axis=0)
    store = _Store(words)
    visited = _Visited(store, np.int32)
    ids: dict[bytes, int] = {}
    for size in (1, 5, 700, 4000, 0, 9000):  # the table grows on the way
        batch = pool[rng.integers(0, len(pool), size=size)]
        expected = []
        for row in batch:
            expected.append(ids.setdefault(row.tobytes(), len(ids)))
        got = visited.number(batch)
        assert got.tolist() == expected
        assert store.n == len(ids)
    for key, i in ids.items():
        assert store.rows[i].tobytes() == key


# More than 48 ground actions, so the explorer indexes them: the actions at
# one position share their index fact (a group, with per-action residuals),
# unmark(?p) is alone with its index fact (checked with the other lone ones,
# one of them with a residual disjunction), and mark's "fewer than two
# marked" is a threshold.
TOKEN_DOMAIN = """
(define (domain token)
  (:requirements :adl)
  (:types pos)
  (:predicates (at ?p - pos) (marked ?p - pos) (next ?p ?q - pos))
  (:action step :parameters (?p ?q - pos)
    :precondition (and (at ?p) (next ?p ?q)) :effect (and (not (at ?p)) (at ?q)))
  (:action jump :parameters (?p ?q - pos)
    :precondition (and (at ?p) (not (= ?p ?q)) (not (marked ?q)))
    :effect (and (not (at ?p)) (at ?q)))
  (:action mark :parameters (?p - pos)
    :precondition (and (at ?p) (not (marked ?p))
                       (not (exists (?x ?y - pos) (and (marked ?x) (marked ?y) (not (= ?x ?y))))))
    :effect (marked ?p))
  (:action unmark :parameters (?p - pos)
    :precondition (and (marked ?p) (or (at ?p) (at p0) (marked p1)))
    :effect (not (marked ?p))))
"""

TOKEN_PROBLEM = """
(define (problem ring) (:domain token)
  (:objects p0 p1 p2 p3 p4 p5 p6 p7 - pos)
  (:init (at p0) (next p0 p1) (next p1 p2) (next p2 p3) (next p3 p4) (next p4 p5)
         (next p5 p6) (next p6 p7) (next p7 p0))
  (:goal (and)))
"""

TOKEN_TASK = """
players robot: step jump
players human: mark unmark
first human
robot: G F at(p3)
human: G F marked(p5)
"""


def test_indexed_actions_match_reference() -> None:
    domain = parse_domain(TOKEN_DOMAIN)
    problem = parse_problem(TOKEN_PROBLEM)
    task = parse_task(TOKEN_TASK, "<task>", domain, problem)
    compiled = Compiled(ground(domain, problem), None)
    assert compiled.n_actions > 48 and compiled.singles is not None
    assert any(len(g.ids) > 1 for g in compiled.groups)
    assert compiled.singles.residual
    schemas = {"step": 0, "jump": 0, "mark": 1, "unmark": 1}
    for dead_end in ("wait", "lose"):
        fast = build_state_graph(domain, problem, task, dead_end=dead_end, propositions=[])
        ref = reference_explore(domain, problem, owner=lambda schema, args: schemas[schema],
                                first=1, dead_end=dead_end, task=task, propositions=[])
        assert (fast.n_states, fast.n_edges, fast.dead_ends) == \
            (ref.n_states, ref.n_edges, ref.dead_ends)
        _same_edges(fast, ref)
    _same_classical(domain, problem)


@pytest.mark.parametrize("two_player", [False, True])
def test_successors_of_arbitrary_rows_match_the_preconditions(two_player: bool) -> None:
    """Random rows (reachable or not: no token, several tokens, only lone actions applicable):
    the edges are exactly the (row, action) pairs whose precondition holds, in that order."""
    gt = ground(parse_domain(TOKEN_DOMAIN), parse_problem(TOKEN_PROBLEM))
    owners = [0 if a.schema in ("step", "jump") else 1 for a in gt.actions] if two_player \
        else None
    compiled = Compiled(gt, owners)
    rng = np.random.default_rng(3)
    total_bits = compiled.n_fluents + (1 if two_player else 0)
    at_bits = [compiled.bit_of[a] for a in gt.fluents if gt.atoms.atoms[a][0] == "at"]
    for density, token in ((0.05, True), (0.2, True), (0.5, True), (0.5, False)):
        on = rng.random((200, total_bits)) < density
        if not token:  # no index fact of a group holds: only lone actions apply
            on[:, at_bits] = False
        x = np.zeros((len(on), compiled.words), dtype=np.uint64)
        for b in range(total_bits):
            x[on[:, b], b >> 6] |= np.uint64(1 << (b & 63))
        src, act, succ = successors(compiled, x)
        expected = []
        for r in range(len(x)):
            def true(atom: int, row: np.ndarray = on[r]) -> bool:
                return bool(row[compiled.bit_of[atom]])
            for k, a in enumerate(gt.actions):
                turn_ok = not two_player or bool(on[r, compiled.turn_bit]) == (owners[k] == 1)
                if turn_ok and compiled.formulas.evaluate(a.precondition, true):
                    expected.append((r, k))
        assert list(zip(src.tolist(), act.tolist(), strict=True)) == expected
        # add-after-delete on every edge
        for e, (r, k) in enumerate(expected):
            want = x[r].copy()
            want &= compiled.keep[k]
            want |= compiled.add[k]
            assert (succ[e] == want).all()


@pytest.mark.parametrize("op", ["<", "<=", "=", "==", "!=", ">=", ">"])
def test_label_counts_and_chains_match_plain_evaluation(op: str) -> None:
    """Bit-sliced counts for every comparison and bound (below 0 to past the number of parts),
    and ⊕ / ↔ chains of three, against counting the states' bits in Python."""
    domain = parse_domain(COUNTING_DOMAIN)
    objects = " ".join(f"o{i}" for i in range(9))  # 9 parts: counts need four bit planes
    problem = parse_problem(COUNTING_PROBLEM.replace("o1 o2 o3 o4 o5", objects))
    compiled = Compiled(ground(domain, problem), None)
    labeller = LabelCompiler(compiled, domain, None)
    on = [m.TAtom("on", (f"o{i}",)) for i in range(9)]
    formulas = [m.TCount("x", "obj", m.TAtom("on", ("x",)), op, bound) for bound in range(-1, 11)]
    formulas.append(m.TBinary("xor", m.TBinary("xor", on[0], on[1]), on[2]))
    formulas.append(m.TBinary("<->", m.TBinary("<->", on[0], on[1]), on[2]))
    expressions = [labeller.compile(f) for f in formulas]
    rng = np.random.default_rng(11)
    n = 1000  # not a multiple of 64: the padding bits must not leak
    bits = rng.integers(0, 2**9, size=(n, 1), dtype=np.uint64)
    index = [compiled.bit_of[compiled.task.atoms.ids[("on", (f"o{i}",))]] for i in range(9)]
    truth = np.array([[(int(b) >> i) & 1 for i in index] for b in bits[:, 0]], dtype=bool)
    labels = label_states(compiled, bits, expressions, batch=384)
    compare = {"<": np.less, "<=": np.less_equal, "=": np.equal, "==": np.equal,
               "!=": np.not_equal, ">=": np.greater_equal, ">": np.greater}[op]
    count = truth.sum(axis=1)
    for k, bound in enumerate(range(-1, 11)):
        assert (labels[:, k] == compare(count, bound)).all(), bound
    assert (labels[:, -2] == (truth[:, 0] ^ truth[:, 1] ^ truth[:, 2])).all()
    assert (labels[:, -1] == ((truth[:, 0] == truth[:, 1]) == truth[:, 2])).all()


def test_visited_survives_rows_with_equal_hash_bits() -> None:
    """0 and the multiplier's inverse hash to 0 and 1: equal in every top bit, so a batch of
    them merges by hash, finds the rows differ, and numbers them through the table."""
    inverse = pow(_HASH_MULTIPLIER, -1, 2**64)
    store = _Store(1)
    visited = _Visited(store, np.int32)
    batch = np.array([[inverse], [0], [5], [inverse], [0]] * 20, dtype=np.uint64)
    assert visited.number(batch).tolist() == [0, 1, 2, 0, 1] * 20
    assert store.rows[: store.n, 0].tolist() == [inverse, 0, 5]


def test_thresholds_over_too_many_atoms_are_evaluated_as_formulas(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Proving a threshold over n atoms takes n² bits of prefix rows: beyond the cap the
    junction is evaluated node by node, with the same values."""
    import hrli.compiler.explore as explore_module

    monkeypatch.setattr(explore_module, "_THRESHOLD_MAX_ATOMS", 4)  # the domain has 5 objects
    domain, problem, _ = _counting()
    compiled = Compiled(ground(domain, problem), None)
    node = _residual(compiled, "fewer-than-three-on")
    assert compiled.junction_plan(node)[0] == ()
    rows = np.arange(32, dtype=np.uint64)[:, None]  # every on/off pattern of the 5 fluents
    got = BatchEval(compiled, rows).value(node)
    assert got.tolist() == [bin(r).count("1") < 3 for r in range(32)]


def test_visited_wraps_around_the_end_of_the_table() -> None:
    """Rows whose hashes are 2^64 - k all have the last slot as home: they fill it and wrap
    to the front, both when probed and when the growing table re-inserts them."""
    inverse = pow(_HASH_MULTIPLIER, -1, 2**64)
    crowd = np.array([[(inverse * (2**64 - k)) % 2**64] for k in range(1, 41)],
                     dtype=np.uint64)
    store = _Store(1)
    visited = _Visited(store, np.int32)
    assert visited.number(crowd).tolist() == list(range(40))
    assert visited.number(crowd[::-1]).tolist() == list(range(39, -1, -1))
    visited._reserve(4 * len(visited.table))  # re-inserted in home order, wrapping again
    assert visited.number(crowd).tolist() == list(range(40))
    assert visited.number(np.array([[7], [8]], dtype=np.uint64)).tolist() == [40, 41]
