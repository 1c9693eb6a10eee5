"""The feedback monitor (Section IV-C; definitions in docs/runtime.md).

Expected frequencies and on/off sequences are computed by hand from the
definitions (cumulative or windowed rate of violating human moves; feedback
on from the next human turn while the rate exceeds α strictly).
"""

from __future__ import annotations

import pytest
import runtime_games as G

from hrli.runtime.feedback import FeedbackMonitor
from hrli.runtime.templates import Templates, load_templates
from hrli.runtime.tracker import Tracker

ROBOT_REPLY = {1: "(ra)", 2: "(rc)"}  # the robot's move back to state 0


def play(t: Templates, monitor: FeedbackMonitor, human_moves: list[str]):
    """Play the scripted human moves on the fork game; yield (feedback, violations, freq)."""
    tr = Tracker(t)
    out = []
    for action in human_moves:
        assert tr.state == 0
        fb = monitor.advise(tr.vertex)
        step = tr.step(action)
        viol = monitor.record(step.edge)
        out.append((fb, viol, monitor.frequency))
        reply = tr.step(ROBOT_REPLY[tr.state])
        assert monitor.record(reply.edge) == []  # robot moves are never violations
        assert monitor.advise(step.target).messages == ()  # and get no feedback
    return out


def test_cumulative_frequency_switches_feedback_exactly_at_alpha() -> None:
    t = load_templates(G.fork_doc())
    m = FeedbackMonitor(t, alpha=0.3, window=None)
    seq = [G.BAD, G.GOOD, G.BAD, G.BAD, G.BAD] + [G.GOOD] * 10  # 15 human moves, 4 violating
    res = play(t, m, seq)
    # Hand computation: after move k the frequency is (#BAD in the first k) / k.
    bads = 0
    expected_freq = []
    for k, a in enumerate(seq, start=1):
        bads += a == G.BAD
        expected_freq.append(bads / k)
    assert [f for _, _, f in res] == pytest.approx(expected_freq)
    # 4/13 = 0.308 > 0.3 but 4/14 = 0.286 is not: on from turn 2 to turn 14.
    on = [bool(fb.requested) for fb, _, _ in res]
    assert on == [False] + [True] * 13 + [False]
    assert [bool(v) for _, v, _ in res] == [a == G.BAD for a in seq]


def test_windowed_frequency_and_equality_is_not_exceeding() -> None:
    t = load_templates(G.fork_doc())
    m = FeedbackMonitor(t, alpha=0.25, window=4)
    B, K = G.BAD, G.GOOD
    seq = [B, K, K, K, K, B, B, K, K, K, K, K]
    res = play(t, m, seq)
    # Windows of the last 4 moves, by hand: 1, 1/2, 1/3, 1/4, 0, 1/4, 2/4, 2/4, 2/4, 1/4, 0, 0.
    assert [f for _, _, f in res] == pytest.approx(
        [1, 1 / 2, 1 / 3, 1 / 4, 0, 1 / 4, 2 / 4, 2 / 4, 2 / 4, 1 / 4, 0, 0])
    on = [bool(fb.requested) for fb, _, _ in res]
    # Feedback at turn k+1 iff the frequency after move k exceeds 0.25 strictly.
    assert on == [False, True, True, True, False, False, False, True, True, True, False, False]


def test_messages_name_the_pddl_actions() -> None:
    t = load_templates(G.fork_doc())
    m = FeedbackMonitor(t, alpha=0.0, window=None)
    res = play(t, m, [G.IDLE, G.GOOD])
    first, second = res[0][0], res[1][0]
    assert first.messages == ("please do not smash c11",)  # only the unsafe action at first
    # After the violation (α = 0): ask for the live-group action, forbid the co-live one.
    assert second.requested == ("place-red c13",)
    assert second.messages == (
        "please place-red c13",
        "please do not wait human",
        "please do not smash c11",
    )
    assert second.unsafe == ("smash c11",)
    kinds = sorted(v.kind for v in res[0][1])
    assert kinds == ["co_live", "live_group"]  # wait human is co-live and skips the group


def test_unsafe_actions_are_always_named() -> None:
    t = load_templates(G.fork_doc())
    # α = 1: the frequency can never exceed it, yet the unsafe action is named every time.
    m = FeedbackMonitor(t, alpha=1.0, window=None)
    res = play(t, m, [G.BAD, G.IDLE, G.BAD] * 5)
    for fb, _, _ in res:
        assert fb.prohibited == ("smash c11",) and fb.requested == ()
        assert fb.messages == ("please do not smash c11",)
        assert not fb.tunable


def test_a_compliant_human_never_gets_co_live_or_live_feedback() -> None:
    t = load_templates(G.fork_doc())
    for window in (None, 1, 10):
        m = FeedbackMonitor(t, alpha=0.0, window=window)
        res = play(t, m, [G.GOOD] * 60)
        assert all(not fb.tunable and not fb.requested for fb, _, _ in res)
        assert all(v == [] for _, v, _ in res)
        assert m.frequency == 0.0 and not m.on


def test_taking_an_unsafe_edge_is_a_violation() -> None:
    t = load_templates(G.fork_doc())
    m = FeedbackMonitor(t, alpha=0.5, window=None)
    tr = Tracker(t)
    step = tr.step(G.HARM)
    kinds = sorted(v.kind for v in m.record(step.edge))
    assert kinds == ["live_group", "unsafe"]


def test_conditional_live_group_is_active_only_after_its_condition() -> None:
    # Condition set = {state 2}: the group {place-red c13} is requested by a
    # visit to state 2 and served by taking place-red c13 (docs/runtime.md).
    doc = G.fork_doc(condition="after-bad")
    t = load_templates(doc)
    m = FeedbackMonitor(t, alpha=0.0, window=None)
    seq = [G.BAD, G.BAD, G.GOOD, G.BAD, G.BAD]
    res = play(t, m, seq)
    # By hand: move 1 happens before any visit to state 2 (inactive: no violation);
    # move 2 follows a visit (violation); move 3 serves the group; move 4 follows
    # the serving and no new visit (no violation); move 5 follows a visit (violation).
    assert [any(v.kind == "live_group" for v in viol) for _, viol, _ in res] == [
        False, True, False, False, True]
    # Requests only while the group is active and feedback is on:
    assert [fb.requested for fb, _, _ in res] == [
        (), (), ("place-red c13",), (), ("place-red c13",)]


def test_disabled_monitor_counts_but_says_nothing() -> None:
    t = load_templates(G.fork_doc())
    m = FeedbackMonitor(t, alpha=0.0, window=None, enabled=False)
    res = play(t, m, [G.BAD] * 5)
    assert all(fb.messages == () for fb, _, _ in res)
    assert m.frequency == 1.0 and m.violating_moves == 5 and not m.on


def test_parameters_are_checked() -> None:
    t = load_templates(G.fork_doc())
    with pytest.raises(ValueError, match="alpha"):
        FeedbackMonitor(t, alpha=1.5)
    with pytest.raises(ValueError, match="window"):
        FeedbackMonitor(t, alpha=0.1, window=0)


def test_repeat_skip_rule_blames_only_returns_without_progress() -> None:
    t = load_templates(G.fork_doc())
    m = FeedbackMonitor(t, alpha=0.0, window=None, live_rule="repeat-skip")
    seq = [G.BAD, G.BAD, G.GOOD, G.BAD, G.BAD]
    res = play(t, m, seq)
    # By hand: the first skip at state 0 is free; coming back to 0 and skipping again
    # is blamed; place-red c13 serves the group and forgets the skips.
    assert [any(v.kind == "live_group" for v in viol) for _, viol, _ in res] == [
        False, True, False, False, True]
    with pytest.raises(ValueError, match="live_rule"):
        FeedbackMonitor(t, alpha=0.0, live_rule="sometimes")


def _detour_play(rule: str, human: list[str]) -> list[bool]:
    """Live-group blame per human move on the detour game (robot moves are forced)."""
    t = load_templates(G.detour_doc())
    m = FeedbackMonitor(t, alpha=0.0, window=None, live_rule=rule)
    tr = Tracker(t)
    blamed = []
    for action in human:
        assert tr.state == 0
        step = tr.step(action)
        blamed.append(any(v.kind == "live_group" for v in m.record(step.edge)))
        while int(t.owner[tr.vertex]) == 0:  # the robot's forced moves back to state 0
            (e,) = t.out_edges(tr.vertex)
            m.record(int(e))
            tr.step_edge(int(e))
    return blamed


def test_lasso_rule_never_blames_another_path_to_the_goal() -> None:
    # Every detour reaches the goal (priority 2 > the condition's 1) before the
    # human is back at the source: the group is discharged each time.
    assert _detour_play("lasso", ["(detour)"] * 6) == [False] * 6
    # The per-move rules blame the same human for not taking the group's edge:
    assert _detour_play("every-skip", ["(detour)"] * 6) == [True] * 6
    assert _detour_play("repeat-skip", ["(detour)"] * 6) == [False] + [True] * 5


def test_lasso_rule_blames_a_stall_from_its_second_round() -> None:
    # By hand: the first stall leaves state 0 once (no cycle yet); the second closes
    # the cycle 0 -> 3 -> 0, which visits the condition (0 and 3 have priority 1)
    # and never the goal: repeated, it loses G F goal.
    assert _detour_play("lasso", ["(stall)"] * 4) == [False, True, True, True]
    # Serving the group forgets the skips; so does reaching the goal by the detour,
    # and a detour after a stall does not repeat the stall's cycle.
    assert _detour_play("lasso", ["(stall)", "(serve)", "(stall)", "(stall)"]) == [
        False, False, False, True]
    assert _detour_play("lasso", ["(stall)", "(detour)", "(stall)", "(stall)"]) == [
        False, False, False, True]


def test_lasso_rule_catches_alternating_stalls() -> None:
    # Two stalling loops taken in turn never repeat the previous move, but each
    # repeats its own loop: blamed from the second round of each.
    doc = G.detour_doc()
    # A second stall: state 3 also has (back2) -> 0, and state 0 a (stall2) -> 3
    # is modelled by reusing the stall state through another action name.
    doc["edges"]["source"].append(0)
    doc["edges"]["target"].append(3)
    doc["edges"]["action"].append("(stall2)")
    t = load_templates(doc)
    m = FeedbackMonitor(t, alpha=0.0, window=None, live_rule="lasso")
    tr = Tracker(t)
    blamed = []
    for action in ["(stall)", "(stall2)"] * 3:
        step = tr.step(action)
        blamed.append(any(v.kind == "live_group" for v in m.record(step.edge)))
        back = tr.step("(back)")
        m.record(back.edge)
    assert blamed == [False, False, True, True, True, True]


def test_lasso_rule_requests_only_while_undischarged() -> None:
    t = load_templates(G.detour_doc())
    m = FeedbackMonitor(t, alpha=0.0, window=None, live_rule="lasso")
    tr = Tracker(t)
    v0 = tr.vertex
    assert m.active(0)  # the start vertex is in the condition set
    step = tr.step("(detour)")
    m.record(step.edge)
    step = tr.step("(finish)")  # reaches the goal: discharged
    m.record(step.edge)
    assert not m.active(0)
    step = tr.step("(reset)")  # back at state 0, a condition vertex: active again
    m.record(step.edge)
    assert tr.vertex == v0 and m.active(0)


def test_progress_rule_accepts_another_path_and_blames_stalls() -> None:
    # Ranks (cooperative distance to the goal): state 0 → 1, detoured → 1, stalled → 2.
    t = load_templates(G.detour_doc())
    m = FeedbackMonitor(t, alpha=0.0, live_rule="progress")
    assert m._distance == {1: [1.0, 0.0, 1.0, 2.0]}
    assert _detour_play("progress", ["(detour)"] * 6) == [False] * 6
    # A second skip with no rank below the first skip's in between is blamed.
    assert _detour_play("progress", ["(stall)"] * 4) == [False, True, True, True]
    assert _detour_play("progress", ["(stall)", "(serve)", "(stall)", "(stall)"]) == [
        False, False, False, True]
    # The detour right after a stall is the second skip without progress (the goal it
    # reaches shows only after the robot's move); the goal then discharges the group.
    assert _detour_play("progress", ["(stall)", "(detour)", "(stall)", "(stall)"]) == [
        False, True, False, True]


def test_progress_rule_counts_getting_closer_as_progress() -> None:
    # Two sources of one group H = {take1, take2}.  Ranks (cooperative distance to
    # the goal): goal 0, s2 1, the robot states m1/m2 2, s1 3, the wait states 2 more
    # than their source.  The human side-steps at s1 (a skip, by another path to s2),
    # then waits at s2 twice.
    states: list[G.State] = [
        ([], "human", 0),  # 0 s1
        (["(at s2)"], "human", 0),  # 1 s2
        (["(m1)"], "robot", 0),  # 2
        (["(m2)"], "robot", 0),  # 3
        (["(goal)"], "robot", 1),  # 4
        (["(w1)"], "robot", 0),  # 5
        (["(w2)"], "robot", 0),  # 6
    ]
    edges = [(0, 2, "(take1)"), (0, 3, "(side1)"), (0, 5, "(wait1)"),
             (1, 4, "(take2)"), (1, 6, "(wait2)"),
             (2, 1, "(fwd)"), (3, 1, "(fwd)"), (4, 0, "(down)"), (5, 0, "(back)"),
             (6, 1, "(back)")]
    doc = G.product_doc(propositions=["goal"], states=states, edges=edges,
                        automaton=G.BUCHI_GOAL)
    pri = doc["vertices"]["priority"]
    doc["condition_sets"] = [[v for v in range(len(pri)) if pri[v] == 1]]
    doc["templates"]["human"]["live_groups"] = [
        {"condition": 0, "edges": sorted([G.edge(doc, 0, "(take1)"), G.edge(doc, 1, "(take2)")])}]
    t = load_templates(doc)

    def run(rule: str) -> list[bool]:
        m = FeedbackMonitor(t, alpha=0.0, live_rule=rule)
        tr = Tracker(t)
        blamed = []
        for action in ["(side1)", "(wait2)", "(wait2)"]:
            step = tr.step(action)
            blamed.append(any(v.kind == "live_group" for v in m.record(step.edge)))
            (e,) = t.out_edges(tr.vertex)  # the robot's only move
            m.record(int(e))
            tr.step_edge(int(e))
        return blamed

    # The side-step got the play from rank 3 to rank 1: the first wait is not blamed;
    # the second wait follows a skip with no lower rank since.
    assert run("progress") == [False, False, True]
    assert run("every-skip") == [True, True, True]
