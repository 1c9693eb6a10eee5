"""The symbolic backend against the explicit one, edge for edge.

Regions (cooperative, zero-sum), priorities and every template edge set
(unsafe, co-live, conditional live groups per player) must be equal as sets
of (vertex, action) pairs.  The explicit engine is the independent side: it
shares with the symbolic one only the PDDL front end and relaxed
reachability, never the state space or the solver.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrli.compiler import model as m
from hrli.compiler.automaton import ParityAutomaton, translate
from hrli.compiler.ground import build_state_graph
from hrli.compiler.pddl import load_pddl
from hrli.compiler.product import build_product
from hrli.compiler.symbolic_ground import build_symbolic_domain, count_compare
from hrli.compiler.symbolic_product import build_symbolic_product
from hrli.compiler.task import parse_task, propositions
from hrli.solver import symbolic
from hrli.solver.bdd import BddManager
from hrli.solver.templates import synthesize
from tests.symbolic_compare import Encoder, assert_equal
from tests.test_ground_hypothesis import tasks

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "domains" / "gridworld"
KITCHEN = ROOT / "domains" / "overcooked"


def both(domain: m.Domain, problem: m.Problem, task: m.Task, automaton: ParityAutomaton,
         dead_end: str = "wait", props: list | None = None, order: str = "object") -> None:
    graph = build_state_graph(domain, problem, task, dead_end=dead_end, propositions=props)
    product = build_product(graph, automaton, graph.lose)
    pair = synthesize(product.game)
    sd = build_symbolic_domain(domain, problem, task, dead_end=dead_end, propositions=props,
                               order=order)
    sp = build_symbolic_product(sd, automaton)
    sym = symbolic.synthesize(sp.game)
    enc = Encoder(graph, product, product.game, sp)
    assert_equal(enc, pair, sym, product.game)


def _task_case(domain_path: Path, problem_path: Path, task_text: str,
               dead_end: str = "wait") -> None:
    domain, problem = load_pddl(str(domain_path), str(problem_path))
    task = parse_task(task_text, "task.ltl", domain, problem)
    names = tuple(name for name, _ in propositions(task))
    assert task.robot is not None
    automaton = translate(task.robot, names)
    both(domain, problem, task, automaton, dead_end)


GRID_HEAD = (GRID / "task.ltl").read_text().split("\nrobot:")[0] + "\n"


@pytest.mark.parametrize("formula", [
    "G F (adj & major)",  # the paper's task: one automaton state
    "F G adj | G F diag",  # several states, odd and even priorities
    "(G F major -> G F diag) & G !(diag & !adj)",
    "adj U (diag & X major)",
])
def test_gridworld_3x3(formula: str) -> None:
    _task_case(GRID / "domain.pddl", GRID / "problem.pddl", GRID_HEAD + f"robot: {formula}\n")


def test_overcooked_small_kitchen() -> None:
    _task_case(KITCHEN / "domain.pddl", KITCHEN / "problem-small.pddl",
               (KITCHEN / "task-compatible.ltl").read_text())


def test_count_thresholds() -> None:
    """The counting construction against brute force over all assignments."""
    b = BddManager([f"x{i}" for i in range(5)])
    xs = [b.var(f"x{i}") for i in range(5)]
    parts = [xs[0] | xs[1], xs[2], xs[3] & xs[4], -xs[1], xs[4]]
    for op in ("<", "<=", "=", "!=", ">=", ">"):
        for bound in range(-1, 7):
            u = count_compare(b, parts, op, bound)
            for bits in range(32):
                env = {f"x{i}": bool((bits >> i) & 1) for i in range(5)}
                point = b.minterm(env)
                n = sum(1 for p in parts if point & p != b.false)
                want = {"<": n < bound, "<=": n <= bound, "=": n == bound,
                        "!=": n != bound, ">=": n >= bound, ">": n > bound}[op]
                assert (point & u != b.false) == want, (op, bound, bits)


@st.composite
def automata(draw: st.DrawFn) -> ParityAutomaton:
    n = draw(st.integers(1, 3))
    delta = [[draw(st.integers(0, n - 1)) for _ in range(2)] for _ in range(n)]
    prio = [[draw(st.integers(0, 4)) for _ in range(2)] for _ in range(n)]
    return ParityAutomaton(("phi",), 0, np.array(delta), np.array(prio), (), "random")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tasks(), automata(), st.sampled_from(["wait", "lose"]), st.sampled_from(["robot", "human"]),
       st.sampled_from(["object", "name"]))
def test_random_pddl(case: tuple, automaton: ParityAutomaton, dead_end: str, first: str,
                     order: str) -> None:
    domain, problem, label = case
    schemas = [a.name for a in domain.actions]
    robot = tuple(m.OwnershipRule(n) for n in schemas[::2])
    human = tuple(m.OwnershipRule(n) for n in schemas[1::2])
    task = m.Task(players=m.Players(robot, human), first=first)
    both(domain, problem, task, automaton, dead_end, [("phi", label)], order)


def _grid_files() -> list[str]:
    return [str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), str(GRID / "task.ltl")]


def test_cli_backend_symbolic(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The CLI's symbolic statistics equal the explicit ones (6,799 states by hand,
    docs/grounding.md); an explicit game file is refused with exit code 2."""
    import json

    from hrli.cli import main

    out = tmp_path / "grid.templates.bdd"
    assert main(["compile", *_grid_files(), "--backend", "symbolic", "--stats", "-q",
                 "-o", str(out)]) == 0
    assert out.read_text().startswith("{")
    stats = json.loads(capsys.readouterr().out)
    assert (stats["states"], stats["vertices"], stats["edges"]) == (6799, 6799, 32058)
    assert stats["cooperative_vertices"] == 6799 and stats["zero_sum_vertices"] == 0
    assert main(["compile", *_grid_files(), "--backend", "symbolic", "--pg", "x.pg"]) == 2
    assert "writes no HOA or pgsolver" in capsys.readouterr().err


def test_auto_backend_picks_by_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    import hrli
    from hrli import symbolic_result

    assert type(hrli.compile(*_grid_files(), backend="auto")).__name__ == "CompileResult"
    # 6,799 states need ~14 MB explicitly: with 1 MB available, auto goes symbolic
    monkeypatch.setattr(symbolic_result, "available_memory", lambda: 1 << 20)
    result = hrli.compile(*_grid_files(), backend="auto")
    assert result.backend == "symbolic" and result.stats["states"] == 6799


def _vertex_tuples(graph: Any, product: Any, sp: Any, st: Any) -> list[tuple[bool, ...]]:
    """Each explicit product vertex as the file's variable tuple."""
    pos = {v: i for i, v in enumerate(st.variables)}
    bits = np.asarray(graph.bits, dtype=np.uint64)
    out = []
    for v in range(len(product.state)):
        g, q = int(product.state[v]), int(product.automaton_state[v])
        row = [False] * len(st.variables)
        row[pos["(turn)"]] = bool(graph.owner[g])
        for i, f in enumerate(graph.fluents):
            row[pos[f]] = bool((int(bits[g, i >> 6]) >> (i & 63)) & 1)
        for j, name in enumerate(sp.q_bits):
            row[pos[name]] = bool((q >> j) & 1)
        out.append(tuple(row))
    return out


@pytest.mark.parametrize("formula", ["G F (adj & major)", "F G adj | G F diag"])
def test_file_answers_equal_explicit(tmp_path: Path, formula: str) -> None:
    """The written file, read back without any BDD package, answers every query
    at every vertex as the explicit templates do."""
    from hrli.compiler.symbolic_export import symbolic_bytes
    from hrli.runtime.symbolic_templates import load_symbolic_templates

    domain, problem = load_pddl(str(GRID / "domain.pddl"), str(GRID / "problem.pddl"))
    task = parse_task(GRID_HEAD + f"robot: {formula}\n", "task.ltl", domain, problem)
    assert task.robot is not None
    automaton = translate(task.robot, tuple(n for n, _ in propositions(task)))
    graph = build_state_graph(domain, problem, task)
    product = build_product(graph, automaton)
    game = product.game
    pair = synthesize(game)
    sp = build_symbolic_product(build_symbolic_domain(domain, problem, task), automaton)
    path = tmp_path / "t.bdd"
    path.write_bytes(symbolic_bytes(sp, symbolic.synthesize(sp.game), objective="robot"))
    st = load_symbolic_templates(path)
    vt = _vertex_tuples(graph, product, sp, st)
    assert st.initial == vt[game.initial]
    move = {a: k for k, a in enumerate(st.actions)}
    edge_move = [move[graph.actions[int(graph.edge_action[int(d)])]]
                 for d in product.domain_edge]
    for v in range(game.n):
        x = vt[v]
        assert st.is_vertex(x) and st.cooperative(x) == bool(pair.cooperative[v])
        assert st.zero_sum(x) == bool(pair.robot_wins[v])
        edges = list(range(int(game.offsets[v]), int(game.offsets[v + 1])))
        assert st.enabled(x) == sorted(edge_move[e] for e in edges)
        for e in edges:
            assert st.successor(x, edge_move[e]) == vt[int(game.targets[e])]
    for player, tpl in (("robot", pair.robot), ("human", pair.human)):
        unsafe, co_live = set(tpl.unsafe), set(tpl.co_live)
        groups: dict[frozenset[int], set[int]] = {}
        for lg in tpl.live_groups:
            groups.setdefault(frozenset(lg.edges), set()).update(pair.conditions[lg.condition])
        got: dict[frozenset[int], set[int]] = {}
        for e in range(game.m):
            x, k = vt[int(game.source[e])], edge_move[e]
            want = "unsafe" if e in unsafe else "co-live" if e in co_live else "allowed"
            assert st.status(player, x, [k])[k] == want
        for i, (_, per_move) in enumerate(st.template(player).live_groups):
            members = frozenset(e for e in range(game.m)
                                if st.holds(per_move[edge_move[e]], vt[int(game.source[e])]))
            cond = {v for v in range(game.n) if st.in_condition(player, i, vt[v])}
            got.setdefault(members, set()).update(cond)
        assert got == groups


@pytest.mark.parametrize("live_rule", ["every-skip", "lasso"])
def test_controller_plays_the_same_on_both_files(tmp_path: Path, live_rule: str) -> None:
    """The same seeds give the same interaction on the explicit and the symbolic
    file: actions, violations, feedback and the monitor's frequency, move by move."""
    import random

    import hrli
    from hrli.cli import main

    text = GRID_HEAD + "robot: F G adj | G F diag\n"
    task = tmp_path / "task.ltl"
    task.write_text(text)
    files = [str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), str(task)]
    main(["compile", *files, "-q", "-o", str(tmp_path / "t.json")])
    main(["compile", *files, "-q", "--backend", "symbolic", "-o", str(tmp_path / "t.bdd")])
    runs = []
    for name in ("t.json", "t.bdd"):
        ctrl = hrli.Controller(hrli.load(tmp_path / name), alpha=0.1, seed=3,
                               live_rule=live_rule)
        rng = random.Random(5)
        log = []
        for _ in range(300):
            if ctrl.turn == "robot":
                allowed = tuple(ctrl.allowed("robot"))
                log.append(("robot", allowed, ctrl.robot()))
            else:
                fb = ctrl.feedback()
                action = rng.choice(ctrl.available())
                log.append(("human", action, tuple(fb.messages), tuple(fb.unsafe),
                            tuple(ctrl.human(action)), round(ctrl.frequency, 9)))
            log.append((tuple(ctrl.state), ctrl.cooperative, ctrl.priority, ctrl.outcome))
        runs.append(log)
    assert runs[0] == runs[1]


def test_bad_symbolic_file_names_the_line(tmp_path: Path) -> None:
    from hrli.cli import main
    from hrli.errors import TemplateFileError
    from hrli.runtime.symbolic_templates import load_symbolic_templates

    path = tmp_path / "t.bdd"
    assert main(["compile", *_grid_files(), "-q", "--backend", "symbolic", "-o", str(path)]) == 0
    lines = path.read_text().split("\n")
    assert lines[-1] == ""  # every node line ends with a newline
    bad = tmp_path / "bad.bdd"

    def rejects(body: list[str], pattern: str, header: str = lines[0]) -> None:
        bad.write_text("\n".join([header, *body]))
        with pytest.raises(TemplateFileError, match=pattern):
            load_symbolic_templates(bad)

    rest = lines[3:]
    rejects([lines[1], "3 0 7 1", *rest], r"bad\.bdd:3: child 7 must be an earlier")
    rejects(lines[1:5], r"bad\.bdd:1: 'nodes' says")
    rejects([lines[1], "3 0 1 x", *rest], r"bad\.bdd:3: expected 'id level low high'")
    rejects([lines[1], "3 0  1 0", *rest], r"bad\.bdd:3: expected")
    rejects([lines[1], "3 0 1", *rest], r"bad\.bdd:3: expected")
    rejects([lines[1], "3 0 1 0 0", *rest], r"bad\.bdd:3: expected")
    rejects([lines[1], "", *lines[2:]], r"bad\.bdd:3: expected")
    rejects([lines[1], "4" + lines[2][1:], *rest], r"bad\.bdd:3: node id 4, expected 3")
    rejects([lines[1], "3 999 0 1", *rest], r"bad\.bdd:3: level 999 beyond")
    rejects([lines[1], "3 0 1 " + "9" * 30, *rest], r"bad\.bdd:3: a number too large")
    # a child at the same level as its parent (levels must grow downwards)
    n2 = lines[2].split()
    rejects([lines[1], f"3 {n2[1]} 2 1", *rest] if lines[1].split()[1] == n2[1] else
            [lines[1], f"3 {lines[1].split()[1]} 2 1", *rest], r"bad\.bdd:3: child 2")
    rejects([*lines[1:], "7 7 7 7"], r"bad\.bdd:\d+: text after the \d+ node lines")
    header = lines[0].replace('"vertices":', '"vertices":99999999,"x":', 1)
    rejects(lines[1:], r"bad\.bdd:1: roots\.vertices: 99999999 is no node id", header)
    # the file without its last newline still loads
    bad.write_text("\n".join(lines).rstrip("\n"))
    assert load_symbolic_templates(bad).initial is not None


def test_node_arrays_are_canonical_and_round_trip() -> None:
    """Rebuilding the table gives the stored functions; children come first; the numbering
    does not depend on what the process did before (BuDDy's internal indices)."""
    import random

    rng = random.Random(3)
    b = BddManager([f"x{i}" for i in range(10)])
    xs = [b.var(f"x{i}") for i in range(10)]

    def random_bdd() -> Any:
        u = b.false
        for _ in range(5):
            cube = b.true
            for v in rng.sample(xs, 3):
                cube = cube & (v if rng.random() < 0.5 else -v)
            u = u | cube
        return u

    roots = [random_bdd() for _ in range(20)]
    # nodes inside earlier roots, as roots of their own: written with those, not again
    for r in roots[:3]:
        inner = r
        while True:
            child = b.b.bdd_high(inner)
            if child == b.true or child == b.false:
                break
            inner = child
        assert inner != r
        roots.append(inner)
    roots += [b.true, b.false]
    roots.append(roots[0])
    level, low, high, ids = b.node_arrays(roots)
    nodes = [b.false, b.true]
    for i in range(len(level)):
        assert low[i] < i + 2 and high[i] < i + 2 and low[i] != high[i]
        for child in (low[i], high[i]):
            assert child < 2 or level[child - 2] > level[i]
        nodes.append(b.ite(xs[int(level[i])], nodes[high[i]], nodes[low[i]]))
    assert all(nodes[i] == r for i, r in zip(ids, roots, strict=True))
    assert ids[-3:] == [1, 0, ids[0]]
    assert len(level) == len(b.node_table(roots)[0])  # the same nodes as the walk
    # the same functions rebuilt in another manager, after other work: the same table
    other = BddManager([f"y{i}" for i in range(10)])
    ys = [other.var(f"y{i}") for i in range(10)]
    _ = [ys[0] & ys[i] for i in range(10)]
    again = [other.false, other.true]
    for i in range(len(level)):
        again.append(other.ite(ys[int(level[i])], again[high[i]], again[low[i]]))
    level2, low2, high2, ids2 = other.node_arrays([again[i] for i in ids])
    assert (level2 == level).all() and (low2 == low).all() and (high2 == high).all()
    assert ids2 == ids


def test_node_lines_format() -> None:
    from hrli.compiler.symbolic_export import node_lines

    rows = np.array([[2, 0, 1, 0], [3, 10, 0, 2], [123456789, 7, 98, 100000]])
    want = "".join(" ".join(str(v) for v in row) + "\n" for row in rows.tolist())
    assert node_lines(rows).decode() == want
    assert node_lines(rows, chunk=2).decode() == want
    assert node_lines(np.zeros((0, 4), dtype=np.int64)) == b""


def test_guard_parts_conjoin_to_the_guards() -> None:
    """The exporter's factoring: each guard is the conjunction of its parts, and the
    gridworld's place actions share one part per schema (the block supply)."""
    from hrli.compiler.symbolic_export import guard_parts

    domain, problem = load_pddl(str(GRID / "domain.pddl"), str(GRID / "problem.pddl"))
    task = parse_task((GRID / "task.ltl").read_text(), "task.ltl", domain, problem)
    sd = build_symbolic_domain(domain, problem, task)
    b = sd.bdd
    moves = sd.moves
    parts = guard_parts(b, [mv.guard for mv in moves], [mv.action for mv in moves])
    assert parts is not None
    for mv, conj in zip(moves, parts, strict=True):
        assert b.conj(conj) == mv.guard
    place = {conj[1] for mv, conj in zip(moves, parts, strict=True)
             if mv.action.startswith("(place-blue") and len(conj) > 1}
    assert len(place) == 1  # one shared "fewer than three blue blocks"
    assert all(len(conj) == 1 for mv, conj in zip(moves, parts, strict=True)
               if mv.action.startswith("(remove"))


_SOLVED: dict[str, tuple[Any, Any]] = {}


def _symbolic_file(tmp_path: Path, formula: str, tamper: Any = None) -> Path:
    """The 3×3 gridworld's symbolic file for ``formula`` (solved once per formula; ``tamper``
    returns a changed copy of the template pair, never changes it in place)."""
    from hrli.compiler.symbolic_export import symbolic_bytes

    if formula not in _SOLVED:
        domain, problem = load_pddl(str(GRID / "domain.pddl"), str(GRID / "problem.pddl"))
        task = parse_task(GRID_HEAD + f"robot: {formula}\n", "task.ltl", domain, problem)
        assert task.robot is not None
        automaton = translate(task.robot, tuple(n for n, _ in propositions(task)))
        sp = build_symbolic_product(build_symbolic_domain(domain, problem, task), automaton)
        _SOLVED[formula] = (sp, symbolic.synthesize(sp.game))
    sp, pair = _SOLVED[formula]
    if tamper is not None:
        pair = tamper(sp.game, pair)
    path = tmp_path / "t.bdd"
    path.write_bytes(symbolic_bytes(sp, pair, objective="robot"))
    return path


ALL_CHECKS = {"ownership", "region", "closure", "winning-complies", "compliant-wins",
              "robot-moves", "human-moves", "status"}


@pytest.mark.parametrize("formula", ["G F (adj & major)", "F G adj | G F diag",
                                     "adj U (diag & X major)",
                                     "(G F major -> G F diag) & G !(diag & !adj)"])
def test_verify_symbolic_file(tmp_path: Path, formula: str) -> None:
    """Symbolic checks pass, and agree with the explicit verifier on the enumerated game."""
    from hrli.solver.symbolic_verify import verify_symbolic

    report = verify_symbolic(str(_symbolic_file(tmp_path, formula)))
    assert report.ok, report.render()
    assert report.explicit is not None and report.explicit.ok
    assert {c.name for c in report.checks} == ALL_CHECKS
    assert all(c.passed for c in report.checks)


def _no_human_groups(game: Any, pair: Any) -> Any:
    import dataclasses

    return dataclasses.replace(pair, human=dataclasses.replace(pair.human, live_groups=()))


def _no_robot_groups(game: Any, pair: Any) -> Any:
    import dataclasses

    return dataclasses.replace(pair, robot=dataclasses.replace(pair.robot, live_groups=()))


def _human_co_live(game: Any, pair: Any) -> Any:
    """Every human edge co-live: winning plays take human edges infinitely often."""
    import dataclasses

    human = game.vertices & -game.robot
    co_live = tuple(human & mv.guard for mv in game.moves)
    return dataclasses.replace(pair, human=dataclasses.replace(pair.human, co_live=co_live))


def _human_unsafe(game: Any, pair: Any) -> Any:
    """One human edge inside the region unsafe."""
    import dataclasses

    b = game.bdd
    human = pair.cooperative & -game.robot
    unsafe = list(pair.human.unsafe)
    for k, mv in enumerate(game.moves):
        x = b.pick(human & mv.guard, game.variables)
        if x is not None:
            unsafe[k] = unsafe[k] | b.minterm(x)
            break
    return dataclasses.replace(pair, human=dataclasses.replace(pair.human, unsafe=tuple(unsafe)))


@pytest.mark.parametrize(("formula", "tamper", "failing"), [
    # without the human's live groups the human can stall the robot (the paper's Example 2)
    ("G F (adj & major)", _no_human_groups, "compliant-wins"),
    ("G F (adj & major)", _human_co_live, "winning-complies"),
    ("G F (adj & major)", _human_unsafe, "winning-complies"),
])
def test_verify_symbolic_play_level_checks(tmp_path: Path, formula: str, tamper: Any,
                                           failing: str) -> None:
    """(i) and (ii) by symbolic fixpoints fail exactly where the explicit verifier does."""
    from hrli.solver.symbolic_verify import verify_symbolic

    report = verify_symbolic(str(_symbolic_file(tmp_path, formula, tamper)))
    assert report.check(failing).passed is False, report.render()
    assert not report.explicit.check(failing).passed
    for name in ("winning-complies", "compliant-wins"):
        assert report.check(name).passed == report.explicit.check(name).passed, name


@pytest.mark.parametrize("tamper", [_no_robot_groups, _no_human_groups])
@pytest.mark.parametrize("formula", ["G F (adj & major)", "F G adj | G F diag",
                                     "(G F major -> G F diag) & G !(diag & !adj)"])
def test_verify_symbolic_agrees_on_dropped_groups(tmp_path: Path, formula: str,
                                                  tamper: Any) -> None:
    """A dropped live group may or may not break (ii) (the others can imply it); the
    symbolic and the explicit verifier agree on every play-level check."""
    from hrli.solver.symbolic_verify import verify_symbolic

    report = verify_symbolic(str(_symbolic_file(tmp_path, formula, tamper)))
    for name in ("winning-complies", "compliant-wins"):
        assert report.check(name).passed == report.explicit.check(name).passed, name


def _drop_first_robot_group(game: Any, pair: Any) -> Any:
    import dataclasses

    return dataclasses.replace(pair, robot=dataclasses.replace(
        pair.robot, live_groups=pair.robot.live_groups[1:]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tasks(), automata(), st.sampled_from(["robot", "human"]),
       st.sampled_from([None, _no_robot_groups, _no_human_groups, _drop_first_robot_group,
                        _human_co_live, _human_unsafe]))
def test_random_files_verify_as_the_explicit_verifier(case: tuple, automaton: ParityAutomaton,
                                                      first: str, tamper: Any) -> None:
    """Seeded random games, as solved or with a template weakened: every symbolic check
    (the fixpoints of (i) and (ii) included) passes or fails exactly as the explicit
    verifier's check of the same name on the enumerated game."""
    import tempfile

    from hrli.compiler.symbolic_export import symbolic_bytes
    from hrli.solver.symbolic_verify import verify_symbolic

    domain, problem, label = case
    schemas = [a.name for a in domain.actions]
    task = m.Task(players=m.Players(tuple(m.OwnershipRule(n) for n in schemas[::2]),
                                    tuple(m.OwnershipRule(n) for n in schemas[1::2])),
                  first=first)
    sd = build_symbolic_domain(domain, problem, task, propositions=[("phi", label)])
    sp = build_symbolic_product(sd, automaton)
    pair = symbolic.synthesize(sp.game)
    if tamper is not None:
        pair = tamper(sp.game, pair)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t.bdd"
        path.write_bytes(symbolic_bytes(sp, pair, objective="robot"))
        report = verify_symbolic(str(path))
    assert report.explicit is not None
    for c in report.checks:
        assert c.passed == report.explicit.check(c.name).passed, (c.name, report.render())


def test_verify_symbolic_catches_tampering(tmp_path: Path) -> None:
    import dataclasses

    from hrli.solver.symbolic_verify import verify_symbolic

    def no_unsafe(game: Any, pair: Any) -> Any:
        none = tuple(game.bdd.false for _ in game.moves)
        return dataclasses.replace(pair, robot=dataclasses.replace(pair.robot, unsafe=none),
                                   human=dataclasses.replace(pair.human, unsafe=none))

    def smaller_region(game: Any, pair: Any) -> Any:
        x = game.bdd.pick(pair.cooperative, game.variables)
        assert x is not None
        return dataclasses.replace(pair, cooperative=pair.cooperative & -game.bdd.minterm(x))

    formula = "adj U (diag & X major)"  # a region with exits (unsafe edges exist)
    report = verify_symbolic(str(_symbolic_file(tmp_path, formula, no_unsafe)))
    failed = {c.name for c in report.checks if c.passed is False}
    assert "closure" in failed and not report.explicit.check("closure").passed
    report = verify_symbolic(str(_symbolic_file(tmp_path, formula, smaller_region)))
    failed = {c.name for c in report.checks if c.passed is False}
    assert "region" in failed and not report.explicit.check("region").passed


def test_verify_symbolic_rejects_guard_parts_that_differ(tmp_path: Path) -> None:
    """The runtime evaluates guard parts, the verifier the guard: they must agree."""
    import json

    from hrli.errors import TemplateFileError
    from hrli.solver.symbolic_verify import verify_symbolic

    path = _symbolic_file(tmp_path, "G F (adj & major)")
    head, rest = path.read_text().split("\n", 1)
    header = json.loads(head)
    move = next(m for m in header["roots"]["moves"] if len(m.get("guard_parts", [])) > 1)
    move["guard_parts"] = move["guard_parts"][:1]
    path.write_text(json.dumps(header, separators=(",", ":")) + "\n" + rest)
    with pytest.raises(TemplateFileError, match=r"guard parts do not conjoin"):
        verify_symbolic(str(path))


def test_verify_symbolic_rejects_wrong_source_filters(tmp_path: Path) -> None:
    """The runtime skips the per-edge walks where a set's sources are false: the verifier
    checks that each such filter is exactly the sources of its set."""
    import json

    from hrli.errors import TemplateFileError
    from hrli.solver.symbolic_verify import verify_symbolic

    path = _symbolic_file(tmp_path, "G F (adj & major)")
    head, rest = path.read_text().split("\n", 1)
    header = json.loads(head)
    group = header["roots"]["robot"]["live_groups"][0]
    assert group["sources"] not in (0, 1)
    group["sources"] = 0  # "no sources": the runtime would never offer the group's edges
    path.write_text(json.dumps(header, separators=(",", ":")) + "\n" + rest)
    with pytest.raises(TemplateFileError, match=r"robot\.live_groups\[0\]\.sources: not the"):
        verify_symbolic(str(path))


def test_count_is_exact_with_many_bdd_variables() -> None:
    """Regression: BuDDy's satcountset overflowed (inf) once a process had more
    than about a thousand BDD variables, as after many compilations."""
    BddManager([f"filler{i}" for i in range(1500)])
    b = BddManager([f"x{i}" for i in range(4)] + [f"y{i}" for i in range(70)])
    xs = [b.var(f"x{i}") for i in range(4)]
    u = (xs[0] | xs[1]) & -xs[3]
    assert b.count(u, b.cube(f"x{i}" for i in range(4))) == 6  # 3 of 4 on x0,x1 × x2 free
    everything = b.cube([*(f"x{i}" for i in range(4)), *(f"y{i}" for i in range(70))])
    assert b.count(u, everything) == 6 * 2**70  # exact beyond 2^53


def test_symbolic_sniff_does_not_open_a_fifo(tmp_path: Path) -> None:
    """Regression: telling a symbolic file by its first bytes must not block on a FIFO."""
    import os

    from hrli.runtime.symbolic_templates import is_symbolic_path

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert is_symbolic_path(fifo) is False
