"""The ROS node's protocol (hrli.envs.ros.RobotBridge) without a middleware, and Controller.reseed.

These run where the ``ros`` extra is not installed: the bridge maps one
message to the messages to publish and never imports rclpy.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import GRID_FILES

import hrli
from hrli.envs.ros import FEEDBACK, ROBOT_ACTION, STATE, RobotBridge


@pytest.fixture(scope="module")
def grid_file(compiled_gridworld: tuple[str, str]) -> Path:
    return Path(compiled_gridworld[0])


@pytest.fixture(scope="module")
def grid(grid_file: Path) -> Any:
    return hrli.load(grid_file)


def _payloads(outs: list[Any], topic: str) -> list[Any]:
    return [o.data if topic == ROBOT_ACTION else json.loads(o.data)
            for o in outs if o.topic == topic]


def test_a_move_gives_the_robots_answer_then_feedback_then_state(grid: Any) -> None:
    bridge = RobotBridge(hrli.Controller(grid, alpha=0.0, seed=3))
    first = bridge.start()
    assert [o.topic for o in first] == [FEEDBACK, STATE]  # the human moves first here
    outs = bridge.on_human_action("  (place-red   c22) ")  # spacing is normalised
    assert [o.topic for o in outs] == [ROBOT_ACTION, FEEDBACK, STATE]
    (robot,) = _payloads(outs, ROBOT_ACTION)
    (state,) = _payloads(outs, STATE)
    assert state["step"] == 2 and state["turn"] == "human"
    assert state["last"] == {"step": 1, "player": "robot", "action": robot, "violations": []}
    assert "(red c22)" in state["state"] and state["allowed"]["robot"] == []
    # every state payload is JSON with sorted keys: the same state, the same text
    assert outs[-1].data == bridge.state_out().data


@pytest.mark.parametrize(("text", "kind"), [
    ("(place-red c22", "malformed"),
    ("", "malformed"),
    ("()", "malformed"),
    ("(place-red (c22))", "malformed"),
    ("place-red c22\n(remove-red c22)", "malformed"),
    ("\x00", "malformed"),
    ("a" * 2000, "malformed"),
    (None, "malformed"),
    ("(fly-to c99)", "unavailable"),
    ("(remove-red c11)", "unavailable"),
    ("(place-blue c11)", "not-your-turn"),
])
def test_bad_input_gets_one_error_and_changes_nothing(grid: Any, text: Any, kind: str) -> None:
    bridge = RobotBridge(hrli.Controller(grid, seed=1))
    bridge.start()
    before = bridge.state()
    outs = bridge.on_human_action(text)
    assert len(outs) == 1 and outs[0].topic == FEEDBACK
    err = json.loads(outs[0].data)
    assert err["type"] == "error" and err["kind"] == kind, err
    assert err["available"] == before["available"]
    assert bridge.state() == before


def test_an_internal_failure_is_reported_not_raised(grid: Any, monkeypatch: Any) -> None:
    logged: list[str] = []
    ctrl = hrli.Controller(grid, seed=1)
    bridge = RobotBridge(ctrl, log=logged.append)

    def boom(_action: str) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(ctrl, "human", boom)
    (out,) = bridge.on_human_action("(place-red c11)")
    assert json.loads(out.data)["kind"] == "internal" and "boom" in logged[0]


def test_alpha_takes_effect_at_the_next_human_turn(grid: Any) -> None:
    ctrl = hrli.Controller(grid, alpha=0.0, seed=2)
    bridge = RobotBridge(ctrl)
    bridge.start()
    # a human that ignores Π_h (never unsafe) until a violation switches feedback on
    while not ctrl.feedback_on:
        unsafe = set(ctrl.unsafe("human"))
        bridge.on_human_action(next(a for a in ctrl.available() if a not in unsafe))
    assert ctrl.turn == "human" and bridge.feedback()["on"]
    assert bridge.set_alpha(1.5) is not None and bridge.set_alpha("x") is not None
    assert bridge.set_alpha(True) is not None
    before = bridge.feedback()
    assert bridge.set_alpha(1.0) is None
    assert bridge.feedback() == {**before, "alpha": 1.0}  # this turn's feedback stands
    assert not ctrl.feedback_on  # ... and the next turn's is computed with alpha = 1
    assert bridge.state()["alpha"] == 1.0


def test_reseed_changes_only_the_robots_future_choices(grid: Any) -> None:
    def play(reseed_at: int | None, seed: int) -> list[str]:
        ctrl = hrli.Controller(grid, seed=seed)
        for k in range(40):
            if k == reseed_at:
                ctrl.reseed(99)
            if ctrl.turn == "robot":
                ctrl.robot()
            else:
                unsafe = set(ctrl.unsafe("human"))
                ctrl.human(next(a for a in ctrl.available() if a not in unsafe))
        return [m.action for m in ctrl.history]

    a = play(20, 1)
    assert a[:20] == play(None, 1)[:20]  # the play so far stands
    assert a != play(None, 1)
    # from the reseed on, the robot chooses as a fresh robot seeded with 99 would
    ctrl = hrli.Controller(grid, seed=1)
    ctrl.reseed(99)
    assert ctrl.seed == 99 and len(ctrl.history) == 0
    assert RobotBridge(ctrl).set_seed("7") is not None


def test_hrli_ros_without_the_extra_names_it(grid_file: Path) -> None:
    code = ("import sys; sys.modules['rclpy'] = None\n"
            "from hrli.cli import main\n"
            f"sys.exit(main(['ros', {str(grid_file)!r}]))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2, out.stderr
    assert "pip install 'hrli[ros]'" in out.stderr and "Traceback" not in out.stderr


def test_an_old_lark_is_named_with_the_fix() -> None:
    # lark-parser 0.12 (pulled in by the ROS wheels) over lark 1.x: compiling then failed with
    # "'Meta' object is not subscriptable" deep inside lark.
    code = ("import sys, types\n"
            "sys.modules['lark'] = types.SimpleNamespace(__version__='0.12.0')\n"
            "from hrli.cli import main\n"
            f"sys.exit(main(['compile', '--check', *{list(GRID_FILES)!r}]))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2, out.stderr
    assert "lark 0.12.0 is installed" in out.stderr
    assert "pip uninstall -y lark-parser" in out.stderr and "Traceback" not in out.stderr
