"""Tests of the independent verifier (docs/verifier.md).

Expected verdicts come from hand computation (small games drawn in the
comments), from Spot's Emerson-Lei emptiness check on an automaton that
encodes each check's condition with generic acceptance, and from CoSMo
(``cosmo``, the reference implementation of the template construction), never
from hrli's own solver.
"""

from __future__ import annotations

import io
import json
import random
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest
from conftest import GAMES, GRID, REGRESSIONS, ROOT
from verifier_builder import game_doc, judge, parse_cosmo, template, write

import hrli
from hrli.errors import LimitExceeded, TemplateFileError
from hrli.solver import templates
from hrli.solver.game import ParityGame
from hrli.solver.verifier import Lasso, VerifyReport, main_verify, verify
from hrli.solver.verify_load import load_templates, parse_templates

COSMO = ROOT / ".venv" / "bin" / "cosmo"


def run(doc: dict[str, Any]) -> VerifyReport:
    return verify(parse_templates(doc, "test.json"))


def lasso_facts(doc: dict[str, Any], lasso: Lasso | None) -> dict[str, Any]:
    assert lasso is not None
    return judge(doc, lasso.prefix, lasso.prefix_edges, lasso.cycle, lasso.cycle_edges)


# -- hand-made games ---------------------------------------------------------------------------
#
# G1:   0 (human, priority 1) --e0--> 1 (robot, priority 2) --e2--> 0,   and e1: 0 -> 0.
# A play wins iff it visits 1 infinitely often, i.e. iff it takes e0 infinitely often.
# The robot cannot win alone (the human may loop on e1); the cooperative region is {0, 1}.
# The correct human template is the live group {e0} (condition: all vertices).


def g1(**human: Any) -> dict[str, Any]:
    return game_doc(
        [1, 0],
        [1, 2],
        [(0, 1), (0, 0), (1, 0)],
        cooperative=[0, 1],
        conditions=[[0, 1]],
        human=template(**human),
        actions=["(step)", "(wait)", "(back)"],
    )


def test_g1_correct_templates_pass() -> None:
    report = run(g1(live_groups=[(0, [0])]))
    assert report.ok, report.render()
    assert "all checks passed" in report.render()


def test_g1_without_the_live_group_fails_ii_with_the_waiting_loop() -> None:
    doc = g1()
    report = run(doc)
    assert [c.name for c in report.failures] == ["compliant-wins"]
    cex = report.check("compliant-wins").counterexample
    facts = lasso_facts(doc, cex)
    # The only losing cycle is the human's self-loop e1 at vertex 0.
    assert cex is not None and cex.cycle_edges == (1,) and cex.from_initial
    assert not facts["winning"] and facts["human"]["complies"] and facts["robot"]["complies"]
    text = report.render()
    assert "(wait)" in text and "cycle (repeated forever)" in text


def test_g1_colive_self_loop_fails_i() -> None:
    # A winning play may wait at 0 every other round: e1 on a winning cycle.
    doc = g1(co_live=[1])
    report = run(doc)
    assert [c.name for c in report.failures] == ["winning-complies"]
    facts = lasso_facts(doc, report.check("winning-complies").counterexample)
    assert facts["winning"] and facts["human"]["co_live"] == {1}


def test_g1_unsafe_progress_edge_fails_i_and_its_play_takes_it() -> None:
    doc = g1(unsafe=[0], live_groups=[(0, [0])])
    report = run(doc)
    names = {c.name for c in report.failures}
    assert "winning-complies" in names
    facts = lasso_facts(doc, report.check("winning-complies").counterexample)
    assert facts["winning"] and facts["human"]["unsafe"] == {0}


# G2 (conditional groups):
#   0 human p0 -> 1, 2        1 human p1 -> 0, 3        2 robot p0 -> 0        3 robot p2 -> 0
# Losing cycles are exactly those through 1 that avoid 3 (their maximum is 1); 3 is entered
# only by 1 -> 3.  The group (condition {1}, edges {1 -> 3}) is exactly right.  With
# condition {2} it is too weak: the losing cycle 0, 1 avoids 2.  An extra group (condition
# {0}, edges {0 -> 1}) is too strong: the winning cycle 0, 2 visits 0 and never takes 0 -> 1.

G2_EDGES = [(0, 1), (0, 2), (1, 0), (1, 3), (2, 0), (3, 0)]


def g2(
    conditions: Sequence[Sequence[int]], groups: Sequence[tuple[int, Sequence[int]]]
) -> dict[str, Any]:
    return game_doc(
        [1, 1, 0, 0],
        [0, 1, 0, 2],
        G2_EDGES,
        cooperative=[0, 1, 2, 3],
        conditions=conditions,
        human=template(live_groups=groups),
    )


def test_g2_conditional_group_right_condition_passes() -> None:
    assert run(g2([[1]], [(0, [3])])).ok


def test_g2_condition_on_the_wrong_vertex_fails_ii() -> None:
    doc = g2([[2]], [(0, [3])])
    report = run(doc)
    assert [c.name for c in report.failures] == ["compliant-wins"]
    facts = lasso_facts(doc, report.check("compliant-wins").counterexample)
    assert not facts["winning"] and 2 not in set(
        report.check("compliant-wins").counterexample.cycle
    )


def test_g2_too_strong_group_fails_i() -> None:
    doc = g2([[1], [0]], [(0, [3]), (1, [0])])
    report = run(doc)
    assert [c.name for c in report.failures] == ["winning-complies"]
    facts = lasso_facts(doc, report.check("winning-complies").counterexample)
    assert facts["winning"] and facts["human"]["groups"] == [1]


# G3 (branching in the Streett refinement): x = 0 human p1 with 0 -> 1 -> 0 and 0 -> 2 -> 0;
# 1 and 2 human p0; 2 -> 3 robot p2 -> 3 (a winning sink).  The group (condition {1},
# edges {2 -> 3}) forbids visiting 1 and 2 together infinitely often without leaving, but the
# losing cycle 0,1 avoids 2: neither "drop the condition" nor "drop the sources" is forced,
# and the verifier must find the cycle 0,1 after branching.


def test_g3_branching_finds_the_cycle_avoiding_the_sources() -> None:
    doc = game_doc(
        [1, 1, 1, 0],
        [1, 0, 0, 2],
        [(0, 1), (1, 0), (0, 2), (2, 0), (2, 3), (3, 3)],
        cooperative=[0, 1, 2, 3],
        conditions=[[1]],
        human=template(live_groups=[(0, [4])]),
    )
    report = run(doc)
    c = report.check("compliant-wins")
    assert not c.passed
    facts = lasso_facts(doc, c.counterexample)
    assert not facts["winning"] and facts["human"]["complies"]
    assert report.stats["refinement_branches"] >= 1


def test_refinement_gives_up_with_a_clear_error_beyond_its_budget() -> None:
    doc = game_doc(
        [1, 1, 1, 0],
        [1, 0, 0, 2],
        [(0, 1), (1, 0), (0, 2), (2, 0), (2, 3), (3, 3)],
        cooperative=[0, 1, 2, 3],
        conditions=[[1]],
        human=template(live_groups=[(0, [4])]),
    )
    with pytest.raises(LimitExceeded, match="gave up after 1 refinement steps"):
        verify(parse_templates(doc), max_steps=1)


def test_g3_only_odd_cycle_needs_both_passes() -> None:
    # 0 human p1 -> 2;  2 human p0 -> 1, 0, 3;  1 human p0 -> 0;  3 robot p2 -> 3 (sink).
    # The unconditional group {2 -> 3} makes every cycle through 2 non-compliant (3 never
    # returns), and every losing cycle passes 2, so (ii) holds; the conditional group is
    # redundant but must not confuse the refinement.
    doc = game_doc(
        [1, 1, 1, 0],
        [1, 0, 0, 2],
        [(0, 2), (2, 1), (1, 0), (2, 0), (2, 3), (3, 3)],
        cooperative=[0, 1, 2, 3],
        conditions=[[1], [0, 1, 2, 3]],
        human=template(live_groups=[(0, [4]), (1, [4])]),
    )
    report = run(doc)
    assert report.check("compliant-wins").passed, report.render()


def test_robot_without_allowed_edge_fails_iii() -> None:
    # Robot vertex 1's only edge is co-live in Pi_r.
    doc = game_doc(
        [1, 0],
        [1, 2],
        [(0, 1), (0, 0), (1, 0)],
        cooperative=[0, 1],
        conditions=[[0, 1]],
        human=template(live_groups=[(0, [0])]),
        robot=template(co_live=[2]),
    )
    report = run(doc)
    c = report.check("robot-moves")
    assert not c.passed and c.vertex == 1
    assert report.check("human-moves").passed


def test_human_without_safe_edge_fails_iv() -> None:
    doc = g1(unsafe=[0, 1])
    report = run(doc)
    assert not report.check("human-moves").passed
    assert report.check("human-moves").vertex == 0


def test_region_closure_and_ownership() -> None:
    # 0 robot p2 -> 0 (win) and 0 -> 1; 1 human p1 -> 1 (lose).  W = {0}.
    base = dict(owner=[0, 1], priority=[2, 1], edges=[(0, 0), (0, 1), (1, 1)])
    ok = game_doc(**base, cooperative=[0], robot=template(unsafe=[1]))  # type: ignore[arg-type]
    assert run(ok).ok
    open_edge = game_doc(**base, cooperative=[0])  # type: ignore[arg-type]
    assert [c.name for c in run(open_edge).failures] == ["closure"]
    wrong_region = game_doc(**base, cooperative=[0, 1], robot=template(unsafe=[1]))  # type: ignore[arg-type]
    report = run(wrong_region)
    assert not report.check("region").passed
    assert "1" in report.check("region").details[0]
    too_small = game_doc(**base, cooperative=[], robot=template(unsafe=[1]))  # type: ignore[arg-type]
    report = run(too_small)
    reg = report.check("region")
    assert not reg.passed and reg.counterexample is not None
    assert lasso_facts(too_small, reg.counterexample)["winning"]
    wrong_owner = game_doc(**base, cooperative=[0], human=template(unsafe=[1]))  # type: ignore[arg-type]
    report = run(wrong_owner)
    assert not report.check("ownership").passed and not report.check("closure").passed


def test_status_flags_are_checked() -> None:
    doc = g1(live_groups=[(0, [0])])
    doc["status"] = {"cooperative_win": False, "wins_alone": False}
    assert [c.name for c in run(doc).failures] == ["status"]
    doc["status"] = {"cooperative_win": True, "wins_alone": True}
    assert [c.name for c in run(doc).failures] == ["status"]
    doc["status"] = {"cooperative_win": True, "wins_alone": False}
    assert run(doc).ok
    doc["winning_regions"]["zero_sum"] = [1]  # the robot wins alone from 1 only ... not from 0
    assert run(doc).ok
    doc["winning_regions"]["cooperative"] = [0]
    assert not run(doc).check("status").passed  # zero-sum region outside the cooperative one


def test_objective_human_swaps_the_roles() -> None:
    """G1 with the owners swapped and ``objective: human``: the priorities are the
    human's task, the robot's template is the assumption (checked by (i)), and the
    human's vertices need an edge that is neither unsafe nor co-live ((iii))."""

    def doc(robot: dict[str, Any], human: dict[str, Any] | None = None) -> dict[str, Any]:
        return game_doc(
            [0, 1],
            [1, 2],
            [(0, 1), (0, 0), (1, 0)],
            cooperative=[0, 1],
            conditions=[[0, 1]],
            robot=robot,
            human=human,
            objective="human",
        )

    report = run(doc(template(live_groups=[(0, [0])])))
    assert report.ok, report.render()
    assert "complies with the robot template" in report.check("winning-complies").title
    report = run(doc(template()))
    assert [c.name for c in report.failures] == ["compliant-wins"]
    d = doc(template(co_live=[1]))
    report = run(d)
    assert [c.name for c in report.failures] == ["winning-complies"]
    assert lasso_facts(d, report.check("winning-complies").counterexample)["robot"]["co_live"] == {
        1
    }
    report = run(doc(template(live_groups=[(0, [0])]), template(co_live=[2])))
    assert [c.name for c in report.failures] == ["human-moves"]
    d = doc(template(live_groups=[(0, [0])]))
    d["objective"] = "nobody"
    with pytest.raises(TemplateFileError, match="objective"):
        parse_templates(d, "test.json")


def test_builder_documents_follow_the_schema() -> None:
    """The hand-made files are real templates files (hrli/schema/templates-v1.json)."""
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((ROOT / "hrli" / "schema" / "templates-v1.json").read_text())
    jsonschema.validate(g1(live_groups=[(0, [0])]), schema)
    jsonschema.validate(random_doc(3), schema)


def test_vertex_ids_and_edge_order_are_the_files() -> None:
    # G1 with pgsolver-style ids 10, 20 and edges not grouped by source.
    doc = game_doc(
        [1, 0],
        [1, 2],
        [(1, 0), (0, 0), (0, 1)],
        cooperative=[0, 1],
        conditions=[[0, 1]],
        ids=[10, 20],
        human=template(live_groups=[(0, [2])]),
        initial=1,
    )
    assert run(doc).ok
    doc["templates"]["human"]["live_groups"] = []
    report = run(doc)
    cex = report.check("compliant-wins").counterexample
    assert cex is not None and cex.cycle == (10,) and cex.cycle_edges == (1,)
    assert cex.prefix == (20,) and cex.prefix_edges == (0,) and cex.from_initial


# -- the loader and the CLI entry ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.pop("templates"), "missing key 'templates'"),
        (
            lambda d: d["templates"]["human"]["co_live"].append(7),
            "co_live[0]: edge id 7 out of range",
        ),
        (
            lambda d: d["edges"]["target"].__setitem__(0, 99),
            "edges.target[0]: unknown vertex id 99",
        ),
        (lambda d: d["vertices"]["owner"].__setitem__(1, 2), "owner must be 0 (robot) or 1"),
        (lambda d: d["vertices"]["priority"].pop(), "has 1 entries but the table has 2 rows"),
        (lambda d: d.__setitem__("format", "other"), "expected 'hrli-templates'"),
        (
            lambda d: d["templates"]["human"]["live_groups"][0].__setitem__("condition", 3),
            "condition index 3",
        ),
        (lambda d: d["vertices"]["id"].__setitem__(1, 0), "duplicate vertex id 0"),
        (
            lambda d: d["winning_regions"].__setitem__("cooperative", [0, True]),
            "expected an integer",
        ),
    ],
)
def test_malformed_files_raise_template_file_error(mutate: Any, message: str) -> None:
    doc = g1(live_groups=[(0, [0])])
    mutate(doc)
    with pytest.raises(TemplateFileError, match="test.json") as info:
        parse_templates(doc, "test.json")
    assert message in str(info.value)


def test_main_verify_exit_codes(tmp_path: Path) -> None:
    good = write(g1(live_groups=[(0, [0])]), tmp_path / "good.json")
    bad = write(g1(), tmp_path / "bad.json")
    broken = tmp_path / "broken.json"
    broken.write_text(
        '{"format": "hrli-templates", "version": 1,\n  "vertices": [}', encoding="utf-8"
    )
    out, err = io.StringIO(), io.StringIO()
    assert main_verify(good, out, err) == 0 and "all checks passed" in out.getvalue()
    out = io.StringIO()
    assert main_verify(bad, out, err) == 1 and "FAIL  compliant-wins" in out.getvalue()
    err = io.StringIO()
    assert main_verify(str(broken), io.StringIO(), err) == 2
    assert "broken.json:2:" in err.getvalue() and "Traceback" not in err.getvalue()
    err = io.StringIO()
    assert main_verify(str(tmp_path / "missing.json"), io.StringIO(), err) == 2
    assert "cannot read" in err.getvalue()
    assert load_templates(good).n == 2


# -- cross-check against Spot's Emerson-Lei emptiness ---------------------------------------------

spot = pytest.importorskip("spot")
buddy = pytest.importorskip("buddy")


def _parity(marks: list[int], parity: int) -> str:
    """max-{even,odd} over priority marks: some q of that parity seen inf. often, none above."""
    terms = []
    for q in range(len(marks)):
        if q % 2 == parity:
            conj = [f"Inf({marks[q]})"] + [f"Fin({marks[p]})" for p in range(q + 1, len(marks))]
            terms.append("(" + " & ".join(conj) + ")")
    return "(" + " | ".join(terms) + ")" if terms else "f"


class _Aut:
    """A Spot automaton with one state per vertex (or vertex × flag) and a free init state."""

    def __init__(self, n_states: int) -> None:
        self.aut = spot.make_twa_graph(spot.make_bdd_dict())
        self.aut.new_states(n_states + 1)
        self.init = n_states
        self.aut.set_init_state(self.init)
        self.nmarks = 0

    def mark(self) -> int:
        self.nmarks += 1
        return self.nmarks - 1

    def edge(self, s: int, t: int, marks: list[int]) -> None:
        self.aut.new_edge(s, t, buddy.bddtrue, sorted(set(marks)))

    def empty(self, acceptance: str) -> bool:
        self.aut.set_acceptance(max(self.nmarks, 1), spot.acc_code(acceptance))
        return bool(self.aut.is_empty())


def _doc_sets(doc: dict[str, Any]) -> tuple[list[int], list[int], list[int], list[int], set[int]]:
    ids = doc["vertices"]["id"]
    assert ids == list(range(len(ids)))  # the random games use positions as ids
    return (
        doc["vertices"]["priority"],
        doc["edges"]["source"],
        doc["edges"]["target"],
        ids,
        set(doc["winning_regions"]["cooperative"]),
    )


def spot_region(doc: dict[str, Any]) -> list[int]:
    """Vertices from which some play is winning: non-emptiness per start state."""
    prio, src, tgt, ids, _ = _doc_sets(doc)
    out = []
    for v in ids:
        a = _Aut(len(ids))
        pm = [a.mark() for _ in range(max(prio) + 1)]
        a.edge(a.init, v, [])
        for e in range(len(src)):
            a.edge(src[e], tgt[e], [pm[prio[src[e]]]])
        if not a.empty(_parity(pm, 0)):
            out.append(v)
    return out


def _group_marks(
    a: _Aut, doc: dict[str, Any], who_list: Sequence[str]
) -> list[tuple[int, int, int, dict[str, Any], set[int]]]:
    src = doc["edges"]["source"]
    cond_mark: dict[int, int] = {}
    groups = []
    for who in who_list:
        for g in doc["templates"][who]["live_groups"]:
            k = g["condition"]
            if k not in cond_mark:
                cond_mark[k] = a.mark()
            groups.append((cond_mark[k], a.mark(), a.mark(), g, {src[e] for e in g["edges"]}))
    return groups


def _edge_marks(
    u: int,
    e: int,
    priority_mark: int,
    co_live_mark: int | None,
    groups: list[tuple[int, int, int, dict[str, Any], set[int]]],
    conds: list[list[int]],
) -> list[int]:
    """The acceptance marks of edge ``e`` out of ``u``: its priority, co-live, and per live
    group whether ``u`` is a condition vertex, a source, and whether ``e`` is a group edge."""
    marks = [priority_mark] + ([co_live_mark] if co_live_mark is not None else [])
    for cm, sm, hm, g, sources in groups:
        if u in set(conds[g["condition"]]):
            marks.append(cm)
        if u in sources:
            marks.append(sm)
        if e in g["edges"]:
            marks.append(hm)
    return marks


def spot_ii_holds(doc: dict[str, Any]) -> bool:
    """(ii) as emptiness: a play in W, no unsafe edge, co-live finitely often, every live
    group of both templates satisfied, and an odd maximal priority."""
    prio, src, tgt, ids, w = _doc_sets(doc)
    t = doc["templates"]
    unsafe = set(t["robot"]["unsafe"]) | set(t["human"]["unsafe"])
    co_live = set(t["robot"]["co_live"]) | set(t["human"]["co_live"])
    a = _Aut(len(ids))
    pm = [a.mark() for _ in range(max(prio) + 1)]
    cl = a.mark()
    groups = _group_marks(a, doc, ("robot", "human"))
    conds = doc["condition_sets"]
    for v in sorted(w):
        a.edge(a.init, v, [])
    for e in range(len(src)):
        u, x = src[e], tgt[e]
        if u not in w or x not in w or e in unsafe:
            continue
        marks = _edge_marks(u, e, pm[prio[u]], cl if e in co_live else None, groups, conds)
        a.edge(u, x, marks)
    acc = [_parity(pm, 1), f"Fin({cl})"] + [
        f"(Fin({cm}) | Fin({sm}) | Inf({hm}))" for cm, sm, hm, _, _ in groups
    ]
    return a.empty(" & ".join(acc))


def spot_i_holds(doc: dict[str, Any]) -> bool:
    """(i) as emptiness: a winning play in W that takes an unsafe human edge (a flag in the
    state remembers it), repeats a co-live human edge, or violates a human live group."""
    prio, src, tgt, ids, w = _doc_sets(doc)
    h = doc["templates"]["human"]
    unsafe, co_live = set(h["unsafe"]), set(h["co_live"])
    n = len(ids)
    a = _Aut(2 * n)
    pm = [a.mark() for _ in range(max(prio) + 1)]
    flag, cl = a.mark(), a.mark()
    groups = _group_marks(a, doc, ("human",))
    conds = doc["condition_sets"]
    for v in sorted(w):
        a.edge(a.init, v, [])
    for e in range(len(src)):
        u, x = src[e], tgt[e]
        if u not in w or x not in w:
            continue
        marks = _edge_marks(u, e, pm[prio[u]], cl if e in co_live else None, groups, conds)
        a.edge(u, x + (n if e in unsafe else 0), marks)
        a.edge(u + n, x + n, marks + [flag])
    bad = [f"Inf({flag})", f"Inf({cl})"] + [
        f"(Inf({cm}) & Inf({sm}) & Fin({hm}))" for cm, sm, hm, _, _ in groups
    ]
    return a.empty(_parity(pm, 0) + " & (" + " | ".join(bad) + ")")


def random_game(
    rnd: random.Random, n_max: int = 8, p_max: int = 4
) -> tuple[list[int], list[int], list[tuple[int, int]]]:
    n = rnd.randint(1, n_max)
    owner = [rnd.randint(0, 1) for _ in range(n)]
    prio = [rnd.randint(0, p_max) for _ in range(n)]
    edges = []
    for v in range(n):
        for w in sorted(rnd.sample(range(n), rnd.randint(1, min(3, n)))):
            edges.append((v, w))
    if rnd.random() < 0.2:  # a parallel edge now and then: edges are ids, not pairs
        edges.append(rnd.choice(edges))
    return owner, prio, edges


def random_template(
    rnd: random.Random, own: list[int], n_conds: int, max_groups: int, co_live: float
) -> dict[str, Any]:
    def pick(p: float) -> list[int]:
        return [e for e in own if rnd.random() < p]

    groups = []
    for _ in range(rnd.randint(0, max_groups) if own else 0):
        groups.append((rnd.randrange(n_conds), rnd.sample(own, rnd.randint(1, min(3, len(own))))))
    return template(unsafe=pick(0.08), co_live=pick(co_live), live_groups=groups)


def random_doc(seed: int, conditional: bool = False) -> dict[str, Any]:
    """A random game with random templates.  The ``conditional`` family has more live
    groups, small condition sets and few co-live edges, which is where the refinement of
    check (ii) has to branch on condition sets."""
    rnd = random.Random(seed)
    owner, prio, edges = random_game(rnd, n_max=9 if conditional else 8)
    n = len(owner)
    size = (1, min(2, n)) if conditional else (1, n)
    conditions = [list(range(n))] + [
        sorted(rnd.sample(range(n), rnd.randint(*size))) for _ in range(2)
    ]
    doc = game_doc(owner, prio, edges, cooperative=[], conditions=conditions)
    doc["winning_regions"]["cooperative"] = spot_region(doc)
    for who, player in (("robot", 0), ("human", 1)):
        own = [e for e, (u, _) in enumerate(edges) if owner[u] == player]
        doc["templates"][who] = random_template(
            rnd, own, len(conditions), 5 if conditional else 3, 0.05 if conditional else 0.2
        )
    return doc


def save_regression(doc: dict[str, Any], name: str) -> Path:
    REGRESSIONS.mkdir(parents=True, exist_ok=True)
    path = REGRESSIONS / f"verifier_{name}.json"
    write(doc, path)
    return path


def compare_with_spot(doc: dict[str, Any], name: str) -> tuple[bool, bool]:
    report = run(doc)
    want_i, want_ii = spot_i_holds(doc), spot_ii_holds(doc)
    got_i = report.check("winning-complies").passed
    got_ii = report.check("compliant-wins").passed
    if (got_i, got_ii) != (want_i, want_ii) or not report.check("region").passed:
        path = save_regression(doc, name)
        pytest.fail(
            f"{name}: verifier (i)={got_i} (ii)={got_ii}, Spot (i)={want_i} (ii)={want_ii}, "
            f"region ok={report.check('region').passed}; saved as {path}\n{report.render()}"
        )
    w = set(doc["winning_regions"]["cooperative"])
    if not got_i:
        f = lasso_facts(doc, report.check("winning-complies").counterexample)
        assert f["winning"] and not f["human"]["complies"] and f["vertices"] <= w
    if not got_ii:
        f = lasso_facts(doc, report.check("compliant-wins").counterexample)
        assert not f["winning"] and f["human"]["complies"] and f["robot"]["complies"]
        assert f["vertices"] <= w
    return got_i, got_ii


def test_random_templates_agree_with_spot() -> None:
    verdicts: dict[tuple[bool, bool], int] = {}
    for seed in range(400):
        key = compare_with_spot(random_doc(seed), f"seed{seed}")
        verdicts[key] = verdicts.get(key, 0) + 1
    # Every combination of verdicts must actually occur, or the test proves little.
    assert len(verdicts) == 4, verdicts


def test_random_conditional_groups_agree_with_spot() -> None:
    branched = {True: 0, False: 0}
    for seed in range(800):
        doc = random_doc(seed, conditional=True)
        compare_with_spot(doc, f"cond{seed}")
        report = run(doc)
        if report.stats["refinement_branches"]:
            branched[report.check("compliant-wins").passed] += 1
    # The branching refinement must have been exercised with both outcomes.
    assert branched[True] >= 3 and branched[False] >= 3, branched


SAVED = sorted(REGRESSIONS.glob("verifier_*.json"))


def test_saved_regressions_are_there() -> None:
    assert SAVED, f"no saved verifier cases in {REGRESSIONS}"


@pytest.mark.parametrize("path", SAVED, ids=lambda p: p.stem)
def test_saved_regressions_agree_with_spot(path: Path) -> None:
    compare_with_spot(json.loads(path.read_text(encoding="utf-8")), path.stem + "_again")


# -- CoSMo's templates verify; mutations are rejected exactly when Spot says so ------------------


def cosmo_doc(owner: list[int], prio: list[int], edges: list[tuple[int, int]]) -> dict[str, Any]:
    lines = [f"parity {len(owner) - 1};"]
    for v in range(len(owner)):
        succ = [w for u, w in edges if u == v]
        lines.append(f"{v} {prio[v]} {owner[v]} {','.join(map(str, succ))};")
    text = subprocess.run(
        [str(COSMO)],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    ).stdout
    region, tpl, conditions = parse_cosmo(text, edges)
    doc = game_doc(owner, prio, edges, cooperative=region, conditions=conditions)
    doc["templates"] = tpl
    return doc


@pytest.mark.skipif(not COSMO.exists(), reason="cosmo (cosmo-synthesis) is not installed")
def test_cosmo_templates_verify_and_mutants_agree_with_spot() -> None:
    rejected = kept = 0
    for seed in range(60):
        rnd = random.Random(10_000 + seed)
        owner, prio, edges = random_game(rnd, n_max=9, p_max=5)
        edges = sorted(set(edges))  # pgsolver names an edge by its ends
        doc = cosmo_doc(owner, prio, edges)
        report = run(doc)
        assert report.check("region").passed, (
            f"seed {seed}: CoSMo's region differs\n{report.render()}"
        )
        assert report.ok, f"seed {seed}: CoSMo's templates fail\n{report.render()}"
        compare_with_spot(doc, f"cosmo{seed}")
        # Mutants: drop one live group or one co-live edge.  Dropping can be harmless (another
        # constraint implies it), so whether the mutant must be rejected is decided by Spot.
        for who in ("robot", "human"):
            t = doc["templates"][who]
            for j in range(len(t["live_groups"])):
                mutant = json.loads(json.dumps(doc))
                del mutant["templates"][who]["live_groups"][j]
                i_ok, ii_ok = compare_with_spot(mutant, f"cosmo{seed}_{who}_group{j}")
                rejected += not (i_ok and ii_ok)
                kept += i_ok and ii_ok
            for j in range(len(t["co_live"])):
                mutant = json.loads(json.dumps(doc))
                del mutant["templates"][who]["co_live"][j]
                i_ok, ii_ok = compare_with_spot(mutant, f"cosmo{seed}_{who}_colive{j}")
                rejected += not (i_ok and ii_ok)
                kept += i_ok and ii_ok
    assert rejected >= 50, (rejected, kept)


def read_pg(path: Path) -> tuple[list[int], list[int], list[tuple[int, int]]]:
    """The corpus's pgsolver games have ids 0..n-1 in order and comma-separated successors."""
    owner: list[int] = []
    prio: list[int] = []
    edges: list[tuple[int, int]] = []
    for line in path.read_text().splitlines()[1:]:
        parts = line.rstrip(";").split()
        if len(parts) < 4:
            continue
        v = int(parts[0])
        assert v == len(owner)
        prio.append(int(parts[1]))
        owner.append(int(parts[2]))
        edges.extend((v, int(w)) for w in parts[3].split(","))
    return owner, prio, edges


def test_cosmo_corpus_output_verifies() -> None:
    """The corpus's rand_7000 game with CoSMo's printed templates passes every check."""
    pg = GAMES / "rand_7000.pg"
    txt = GAMES / "rand_7000.cosmo.txt"
    owner, prio, edges = read_pg(pg)
    region, tpl, conditions = parse_cosmo(txt.read_text(), edges)
    doc = game_doc(owner, prio, edges, cooperative=region, conditions=conditions)
    doc["templates"] = tpl
    report = run(doc)
    assert report.ok, report.render()
    assert report.stats["seconds"] < 30


# -- the verifier's own SCC routine ----------------------------------------------------------------


def test_scc_routine_agrees_with_networkx() -> None:
    """The verifier's SCCs (SciPy on CSR arrays, parallel edges, subsets, edge masks and
    ``within`` labels) against networkx, on random subgraphs."""
    nx = pytest.importorskip("networkx")
    import numpy as np

    from hrli.solver import verify_graph

    for seed in range(60):
        rnd = random.Random(seed)
        n = rnd.randint(1, 400)
        m = rnd.randint(0, 3 * n)
        src = [rnd.randrange(n) for _ in range(m)]
        tgt = [rnd.randrange(n) for _ in range(m)]
        if m and seed % 3 == 0:  # repeated edges
            src += src[: m // 4]
            tgt += tgt[: m // 4]
            m = len(src)
        g = verify_graph.Graph(n, src, tgt, [0] * n)
        ok = np.array([rnd.random() < 0.8 for _ in range(m)], dtype=bool)
        members = sorted(rnd.sample(range(n), rnd.randint(1, n)))
        part = {v: rnd.randrange(2) if seed % 2 else 0 for v in members}
        ref = nx.MultiDiGraph()
        ref.add_nodes_from(members)
        ref.add_edges_from(
            (src[e], tgt[e])
            for e in range(m)
            if ok[e] and src[e] in part and tgt[e] in part and part[src[e]] == part[tgt[e]]
        )
        want = sorted(
            sorted(c)
            for c in nx.strongly_connected_components(ref)
            if len(c) > 1 or ref.has_edge(next(iter(c)), next(iter(c)))
        )
        within = np.array([part[v] for v in members])
        labels, count = g.sccs(np.array(members), ok, within if seed % 2 else None)
        got = [sorted(np.array(members)[labels == c].tolist()) for c in range(count)]
        assert got == want, seed  # numbered by smallest vertex, like ``want``


def test_corpus_reports_agree_with_the_per_vertex_reference() -> None:
    """The grid_8x8 game with CoSMo's templates, and with one human live group dropped:
    the same report as the per-vertex implementation the verifier replaced
    (``tests/verifier_reference.py``), counterexamples of region and (i) included."""
    import verifier_reference as reference

    pg, txt = GAMES / "grid_8x8.pg", GAMES / "grid_8x8.cosmo.txt"
    owner, prio, edges = read_pg(pg)
    region, tpl, conditions = parse_cosmo(txt.read_text(), edges)
    doc = game_doc(owner, prio, edges, cooperative=region, conditions=conditions)
    doc["templates"] = tpl
    mutant = json.loads(json.dumps(doc))
    del mutant["templates"]["human"]["live_groups"][0]
    for d in (doc, mutant):
        data = parse_templates(d, "grid.json")
        new, old = verify(data), reference.verify(data)
        assert [(c.name, c.passed, c.message, c.details) for c in new.checks] == [
            (c.name, c.passed, c.message, c.details) for c in old.checks
        ]
        for a, b in zip(new.checks, old.checks, strict=True):
            assert (a.counterexample is None) == (b.counterexample is None)
    assert run(doc).ok and not run(mutant).check("compliant-wins").passed


# -- hrli's own solver output: correct, and mutants are rejected exactly when Spot says so --------


def test_solver_templates_verify_and_mutants_agree_with_spot() -> None:
    """Templates from ``hrli.solver.templates.synthesize`` pass every check on random games;
    dropping one live group or one co-live edge is rejected whenever Spot's emptiness
    check says the mutant breaks (i) or (ii), and accepted otherwise (a dropped constraint
    may be implied by the others, e.g. a co-live edge that no compliant cycle can use)."""
    rejected = kept = 0
    for seed in range(80):
        rnd = random.Random(20_000 + seed)
        owner, prio, edges = random_game(rnd, n_max=9, p_max=5)
        game = ParityGame.from_edges(owner, prio, [u for u, _ in edges], [w for _, w in edges])
        pair = templates.synthesize(game)
        src, tgt = game.source.tolist(), game.targets.tolist()

        def tpl(t: Any) -> dict[str, Any]:
            return template(t.unsafe, t.co_live, [(g.condition, g.edges) for g in t.live_groups])

        doc = game_doc(
            owner,
            prio,
            list(zip(src, tgt, strict=True)),
            cooperative=[v for v in range(game.n) if pair.cooperative[v]],
            robot=tpl(pair.robot),
            human=tpl(pair.human),
            conditions=[list(c) for c in pair.conditions],
            robot_region=[v for v in range(game.n) if pair.robot_wins[v]],
        )
        report = run(doc)
        assert report.ok, f"seed {seed}\n{report.render()}"
        assert sorted(doc["winning_regions"]["cooperative"]) == spot_region(doc)
        compare_with_spot(doc, f"solver{seed}")
        for who in ("robot", "human"):
            t = doc["templates"][who]
            mutants = []
            for j in range(len(t["live_groups"])):
                mutant = json.loads(json.dumps(doc))
                del mutant["templates"][who]["live_groups"][j]
                mutants.append((f"group{j}", mutant))
            for j in range(len(t["co_live"])):
                mutant = json.loads(json.dumps(doc))
                del mutant["templates"][who]["co_live"][j]
                mutants.append((f"colive{j}", mutant))
            for name, mutant in mutants:
                i_ok, ii_ok = compare_with_spot(mutant, f"solver{seed}_{who}_{name}")
                rejected += not (i_ok and ii_ok)
                kept += i_ok and ii_ok
    assert rejected >= 50, (rejected, kept)


# -- end to end: hrli compile's own files ---------------------------------------------------


@pytest.mark.parametrize("objective", ["robot", "human"])
def test_compiled_gridworld_verifies_and_needs_the_human_live_group(objective: str) -> None:
    """The gridworld of the paper, through the whole pipeline and the JSON export.

    Both files (the robot's task, and the human's with roles swapped) pass every check.
    For the robot's task the paper's Example 2 says the human can keep the robot from
    progressing (the robot cannot win alone), so a human template without live groups is
    too weak: a robot following Π_r can be stalled forever by a human who takes no unsafe
    edge (the cooperative region is the whole game, so the human has none), and check (ii)
    must find that losing compliant play."""
    base = GRID
    result = hrli.compile(
        str(base / "domain.pddl"),
        str(base / "problem.pddl"),
        str(base / "task.ltl"),
        objective=objective,
    )
    doc = json.loads(result.to_json())
    report = run(doc)
    assert report.ok, report.render()
    if objective != "robot":
        return
    assert doc["status"]["wins_alone"] is False
    assert doc["templates"]["human"]["live_groups"] and not doc["templates"]["human"]["unsafe"]
    doc["templates"]["human"]["live_groups"] = []
    report = run(doc)
    assert [c.name for c in report.failures] == ["compliant-wins"]
    cex = report.check("compliant-wins").counterexample
    facts = lasso_facts(doc, cex)
    assert not facts["winning"] and facts["robot"]["complies"] and facts["human"]["complies"]
    text = report.render()
    assert "(place-red" in text or "(remove-red" in text  # the play is told in PDDL actions


def nx_region(doc: dict[str, Any]) -> list[int]:
    """The cooperative region by networkx: vertices that reach a non-trivial SCC of the
    priority <= p subgraph containing a vertex of even priority p."""
    nx = pytest.importorskip("networkx")
    prio, src, tgt, ids, _ = _doc_sets(doc)
    full = nx.MultiDiGraph()
    full.add_nodes_from(ids)
    full.add_edges_from(zip(src, tgt, strict=True))
    good: set[int] = set()
    for p in range(0, max(prio) + 1, 2):
        sub = full.subgraph([v for v in ids if prio[v] <= p])
        for comp in nx.strongly_connected_components(sub):
            v0 = next(iter(comp))
            if (len(comp) > 1 or sub.has_edge(v0, v0)) and any(prio[v] == p for v in comp):
                good |= comp
    region = set(good)
    for v in good:
        region |= nx.ancestors(full, v)
    return sorted(region)


def test_larger_random_games_agree_with_spot() -> None:
    """Games of 256-600 vertices, so that the SciPy SCC path and the refinement's cascade
    run on big components; regions from networkx, verdicts from Spot.  Even seeds use
    random templates, odd seeds hrli's own templates with one live group dropped (when
    there is one), so that both verdicts of (ii) occur on large components."""
    verdicts: dict[tuple[bool, bool], int] = {}
    for seed in range(24):
        rnd = random.Random(30_000 + seed)
        n = rnd.randint(256, 600)
        owner = [rnd.randint(0, 1) for _ in range(n)]
        prio = [rnd.randint(0, 5) for _ in range(n)]
        edges = [(v, w) for v in range(n) for w in sorted(rnd.sample(range(n), rnd.randint(1, 3)))]
        if seed % 2:
            game = ParityGame.from_edges(owner, prio, [u for u, _ in edges], [w for _, w in edges])
            pair = templates.synthesize(game)
            edges = list(zip(game.source.tolist(), game.targets.tolist(), strict=True))
            doc = game_doc(
                owner, prio, edges, cooperative=[], conditions=[list(c) for c in pair.conditions]
            )
            for who, t in (("robot", pair.robot), ("human", pair.human)):
                groups = [(g.condition, g.edges) for g in t.live_groups]
                if groups and seed % 4 == 1:
                    del groups[rnd.randrange(len(groups))]
                doc["templates"][who] = template(t.unsafe, t.co_live, groups)
        else:
            conditions = [list(range(n))] + [sorted(rnd.sample(range(n), rnd.randint(1, n // 4)))]
            doc = game_doc(owner, prio, edges, cooperative=[], conditions=conditions)
            for who, player in (("robot", 0), ("human", 1)):
                own = [e for e, (u, _) in enumerate(edges) if owner[u] == player]
                groups = [
                    (rnd.randrange(2), rnd.sample(own, rnd.randint(1, 40)))
                    for _ in range(rnd.randint(0, 3))
                ]
                doc["templates"][who] = template(
                    co_live=[e for e in own if rnd.random() < 0.1], live_groups=groups
                )
        doc["winning_regions"]["cooperative"] = nx_region(doc)
        key = compare_with_spot(doc, f"large{seed}")
        verdicts[key] = verdicts.get(key, 0) + 1
    assert verdicts.get((True, True), 0) >= 3 and len(verdicts) >= 3, verdicts
