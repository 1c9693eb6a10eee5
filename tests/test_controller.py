"""hrli.Controller through its public names only, on the bundled gridworld and Overcooked.

The human here is a seeded random player that never takes an unsafe action
(so the play stays in the cooperative region, where Π_r always allows a
robot action) but ignores co-live and live-group constraints, so it commits
violations and the feedback of Section IV-C switches on.  The violation
frequency is recomputed from the moves' violations, independently of the
monitor, and compared with what the controller reports.
"""

from __future__ import annotations

import json
import random
from collections import deque
from pathlib import Path
from typing import Any

import pytest
from conftest import GRID, OVERCOOKED

import hrli

DOMAINS = {
    "gridworld": (GRID / "domain.pddl", GRID / "problem.pddl", GRID / "task.ltl"),
    "overcooked": (
        OVERCOOKED / "domain.pddl",
        OVERCOOKED / "problem.pddl",
        OVERCOOKED / "task-compatible.ltl",
    ),
}
WINDOW = 100  # the controller's default window


@pytest.fixture(scope="module", params=sorted(DOMAINS))
def templates(request: pytest.FixtureRequest) -> Any:
    result = hrli.compile(*map(str, DOMAINS[request.param]))
    return hrli.load(json.loads(result.to_json(timings=False)))


def _human_pick(ctrl: hrli.Controller, rng: random.Random) -> str:
    unsafe = set(ctrl.unsafe("human"))
    return rng.choice([a for a in ctrl.available() if a not in unsafe])


def test_two_hundred_moves(templates: Any) -> None:
    alpha = 0.05
    ctrl = hrli.Controller(templates, alpha=alpha, seed=7)
    rng = random.Random(11)
    recent: deque[bool] = deque(maxlen=WINDOW)
    tunable_turns = 0
    players = []
    for _ in range(200):
        assert not ctrl.done
        turn = ctrl.turn
        players.append(turn)
        if turn == "robot":
            allowed = ctrl.allowed("robot")
            assert allowed, "a robot vertex of the cooperative region has an allowed action"
            assert ctrl.allowed("human") == [] and ctrl.feedback().messages == []
            action = ctrl.robot()
            assert action in allowed
            assert ctrl.history[-1].action == action
        else:
            expected_on = bool(recent) and sum(recent) / len(recent) > alpha
            fb = ctrl.feedback()
            assert fb.on == expected_on
            assert isinstance(fb.messages, list)
            # unsafe actions are named at every human turn, whatever the frequency
            assert fb.unsafe == ctrl.unsafe("human")
            assert set(fb.unsafe) <= set(fb.prohibited)
            for name in fb.unsafe:
                assert f"please do not {name.strip('()')}" in fb.messages
            tunable = bool(fb.requested) or len(fb.prohibited) > len(fb.unsafe)
            if not expected_on:
                assert not tunable, "requests only once the frequency exceeds alpha"
            tunable_turns += tunable
            assert set(fb.requested) <= set(ctrl.available())
            action = _human_pick(ctrl, rng)
            co_live = action in ctrl.co_live("human")
            skipped = bool(fb.requested) and action not in fb.requested
            kinds = {v.kind for v in ctrl.human(action)}
            assert "unsafe" not in kinds
            assert ("co_live" in kinds) == co_live
            if skipped:
                assert "live_group" in kinds, "skipping a requested live group is a violation"
            recent.append(bool(kinds))
            assert ctrl.frequency == pytest.approx(sum(recent) / len(recent))
            assert ctrl.feedback_on == (ctrl.frequency > alpha)
    assert all(a != b for a, b in zip(players, players[1:], strict=False)), "the players alternate"
    assert len(ctrl.history) == 200
    assert sum(recent) / len(recent) > alpha, "this human violates more often than alpha"
    assert tunable_turns > 0, "feedback appeared once the frequency exceeded alpha"
    assert all(isinstance(atom, str) and atom.startswith("(") for atom in ctrl.state)


def test_unavailable_human_action_raises_and_changes_nothing(templates: Any) -> None:
    ctrl = hrli.Controller(templates, seed=1)
    if ctrl.turn == "robot":
        ctrl.robot()
    assert ctrl.turn == "human"
    before = (ctrl.state, ctrl.turn, len(ctrl.history), ctrl.frequency, ctrl.feedback())
    available = ctrl.available()
    robot_actions = {m.action for m in ctrl.history}
    for bad in ("(no-such-action c1)", "", *sorted(robot_actions - set(available))):
        with pytest.raises(hrli.HrliError) as err:
            ctrl.human(bad)
        for name in available:
            assert name in str(err.value)
        assert (ctrl.state, ctrl.turn, len(ctrl.history), ctrl.frequency, ctrl.feedback()) == before
    with pytest.raises(hrli.HrliError):
        ctrl.robot()  # not the robot's turn
    assert len(ctrl.history) == before[2]
    # with or without parentheses, the same action
    ctrl.human(available[0].strip("()"))
    assert ctrl.history[-1].action == available[0]
    with pytest.raises(hrli.HrliError):
        ctrl.human(ctrl.available()[0])  # now the robot's turn


def test_seeded_runs_repeat(templates: Any) -> None:
    def run(seed: int) -> list[str]:
        ctrl = hrli.Controller(templates, seed=seed)
        rng = random.Random(5)
        for _ in range(60):
            if ctrl.turn == "robot":
                ctrl.robot()
            else:
                ctrl.human(_human_pick(ctrl, rng))
        return [m.action for m in ctrl.history]

    assert run(3) == run(3)
    ctrl = hrli.Controller(templates)  # a fresh seed, kept for a repeat
    assert hrli.Controller(templates, seed=ctrl.seed).seed == ctrl.seed


def test_alpha_change_takes_effect_at_the_next_human_turn(templates: Any) -> None:
    ctrl = hrli.Controller(templates, alpha=0.0, seed=2)
    rng = random.Random(3)
    for _ in range(400):
        if ctrl.turn == "human" and ctrl.feedback().on:
            break
        if ctrl.turn == "robot":
            ctrl.robot()
        else:
            ctrl.human(_human_pick(ctrl, rng))
    else:
        pytest.fail("feedback never switched on at alpha = 0")
    shown = ctrl.feedback()
    ctrl.alpha = 1.0  # a frequency never exceeds 1
    assert ctrl.feedback() == shown and ctrl.feedback().on, "this turn keeps what was shown"
    assert not ctrl.feedback_on
    ctrl.human(_human_pick(ctrl, rng))
    ctrl.robot()
    fb = ctrl.feedback()
    assert not fb.on and not fb.requested and fb.prohibited == fb.unsafe
    with pytest.raises(ValueError):
        ctrl.alpha = 1.5


def test_controller_needs_the_robots_file(tmp_path: Path) -> None:
    grid = DOMAINS["gridworld"]
    human = hrli.compile(*map(str, grid), objective="human")
    with pytest.raises(hrli.HrliError, match="objective 'robot'"):
        hrli.Controller(hrli.load(json.loads(human.to_json(timings=False))))


def test_monitor_record_refuses_what_is_not_an_edge(templates: Any) -> None:
    # record(None) used to fail deep inside numpy with a bare TypeError
    from hrli.runtime.feedback import FeedbackMonitor

    monitor = FeedbackMonitor(templates, 0.05)
    with pytest.raises(TypeError, match="edge id"):
        monitor.record(None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="not an edge"):
        monitor.record(templates.n_edges)
    assert monitor.human_moves == 0 and monitor.frequency == 0.0
