"""The adaptive robot and its non-adaptive baseline (Section IV-C, docs/architecture.md §7)."""

from __future__ import annotations

from collections import Counter

import runtime_games as G

from hrli.runtime.robot import Robot, first_tier
from hrli.runtime.templates import load_templates


def test_adaptive_robot_picks_only_allowed_actions_and_all_of_them() -> None:
    doc = G.fork_doc()
    t = load_templates(doc)
    robot = Robot(t, rng_seed=3)
    v2 = G.vertex(doc, 2)
    counts = Counter(t.action[robot.choose(v2).edge] for _ in range(3000))
    # Read off fork_doc: rf is unsafe and re co-live in Π_r; rc and rd remain.
    assert set(counts) == {"(rc)", "(rd)"}
    # Uniform choice: each of the two has probability 1/2 (binomial, 3000 draws;
    # 0.45 is more than 5 standard deviations away).
    assert all(c / 3000 > 0.45 for c in counts.values())
    v1 = G.vertex(doc, 1)
    counts1 = Counter(t.action[robot.choose(v1).edge] for _ in range(2000))
    assert set(counts1) == {"(ra)", "(rb)"}
    assert all(robot.choose(v2).tier == 1 for _ in range(10))


def test_same_seed_same_choices() -> None:
    doc = G.fork_doc()
    t = load_templates(doc)
    v2 = G.vertex(doc, 2)
    r1, r2, r3 = Robot(t, 11), Robot(t, 11), Robot(t, 12)
    seq1 = [r1.choose(v2).edge for _ in range(50)]
    assert seq1 == [r2.choose(v2).edge for _ in range(50)]
    # Another seed: the chance of the same 50 fair coin flips is 2**-50.
    assert seq1 != [r3.choose(v2).edge for _ in range(50)]


def test_non_adaptive_robot_is_fixed_per_vertex() -> None:
    doc = G.fork_doc()
    t = load_templates(doc)
    v1, v2 = G.vertex(doc, 1), G.vertex(doc, 2)
    strategies = set()
    for seed in range(30):
        robot = Robot(t, seed, adaptive=False)
        picks1 = {robot.choose(v1).edge for _ in range(40)}
        picks2 = {robot.choose(v2).edge for _ in range(40)}
        assert len(picks1) == 1 and len(picks2) == 1  # fixed for the whole run
        (e2,) = picks2
        assert t.action[e2] in ("(rc)", "(rd)")  # drawn from the template
        strategies.add((t.action[next(iter(picks1))], t.action[e2]))
        again = Robot(t, seed, adaptive=False)  # same seed, same strategy
        assert again.choose(v2).edge == e2
    # 30 seeds over 4 possible strategies: all appear (each has probability 1/4).
    assert len(strategies) == 4


def test_fallback_when_no_edge_is_allowed() -> None:
    doc = G.fork_doc()
    v2 = G.vertex(doc, 2)
    doc["templates"]["robot"]["co_live"] = sorted(
        G.edge(doc, 2, a) for a in ("(rc)", "(rd)", "(re)"))
    t = load_templates(doc)
    tier, edges = first_tier(t, t.robot, v2)
    # Nothing is allowed; tier 2 keeps the non-unsafe edges (rf stays out).
    assert tier == 2
    assert sorted(t.action[e] for e in edges) == ["(rc)", "(rd)", "(re)"]
    robot = Robot(t, 0)
    picks = {t.action[robot.choose(v2).edge] for _ in range(300)}
    assert picks == {"(rc)", "(rd)", "(re)"}
    doc["templates"]["robot"]["unsafe"] = sorted(
        G.edge(doc, 2, a) for a in ("(rc)", "(rd)", "(re)", "(rf)"))
    t = load_templates(doc)
    tier, edges = first_tier(t, t.robot, v2)
    # Tier 3: edges back into the cooperative region {0, 1, 2}: all but rf.
    assert tier == 3 and sorted(t.action[e] for e in edges) == ["(rc)", "(rd)", "(re)"]


def test_progress_bias_prefers_live_edges_but_keeps_all_allowed() -> None:
    doc = G.fork_doc()
    v2 = G.vertex(doc, 2)
    doc["templates"]["robot"]["live_groups"] = [{"condition": 0, "edges": [G.edge(doc, 2, "(rc)")]}]
    t = load_templates(doc)
    robot = Robot(t, 5, progress=0.5)
    counts = Counter(t.action[robot.choose(v2).edge] for _ in range(4000))
    # P(rc) = 0.5 (bias) + 0.5 * 1/2 (uniform over rc, rd) = 0.75; rd keeps 0.25.
    assert set(counts) == {"(rc)", "(rd)"}
    assert abs(counts["(rc)"] / 4000 - 0.75) < 0.035  # 5 standard deviations
    fixed = Counter(t.action[Robot(t, s, adaptive=False, progress=0.5).choose(v2).edge]
                    for s in range(400))
    assert abs(fixed["(rc)"] / 400 - 0.75) < 0.11  # the fixed draw has the same law
