"""``hrli ros`` across processes: the node in one child process, a test player in another.

Both run with a private ``ROS_DOMAIN_ID`` (the node in a namespace, so that every
name it uses is shown to be relative) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` (no traffic leaves the machine, no other ROS graph is seen).  The
player (tests/ros_player.py) talks only through the topics; this process
never initialises ROS.  What it received is then checked against a
controller of this process, replaying the same moves: every robot action was
allowed by Π_r where it was taken, the players alternated, every feedback
and state payload is the controller's own at that step (so feedback
arrives once the violation frequency exceeds α, and the α set through the
parameter takes effect at the next human turn), and bad input got an error
and no new state.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest import ROOT

import hrli

pytest.importorskip("rclpy", reason="the ROS 2 wheels (extra 'ros') are not installed")
pytest.importorskip("std_msgs.msg", reason="the ROS 2 wheels (extra 'ros') are not installed")

from hrli.envs.ros import RobotBridge  # noqa: E402 (after the skip: it needs no ROS itself)

PLAYER = Path(__file__).resolve().parent / "ros_player.py"
START_TIMEOUT = 90.0  # an upper bound: discovery is slow on a loaded machine


@pytest.fixture(scope="module")
def grid_file(compiled_gridworld: tuple[str, str]) -> Path:
    return Path(compiled_gridworld[0])


def _ros_env(tmp_path: Path, offset: int) -> dict[str, str]:
    env = dict(os.environ)
    # A domain of our own (0..101 are the ids whose ports never clash with ephemeral ones).
    env["ROS_DOMAIN_ID"] = str(1 + (os.getpid() * 7 + offset) % 100)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["ROS_LOG_DIR"] = str(tmp_path / "roslog")
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Node:
    """``hrli ros`` in a child process, stopped with SIGINT (then killed if it hangs).

    The child starts with SIGINT ignored, as a process that a shell script starts in
    the background does: the node must still stop on SIGINT.
    """

    def __init__(self, args: list[str], env: dict[str, str], tmp_path: Path) -> None:
        self.stderr_path = tmp_path / f"node-{len(list(tmp_path.glob('node-*')))}.stderr"
        self._err = open(self.stderr_path, "w+b")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hrli", "ros", *args],
            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=self._err,
            preexec_fn=_ignore_sigint,
        )

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def wait_ready(self) -> None:
        import time

        end = time.monotonic() + START_TIMEOUT
        while "listening on" not in self.stderr():
            if self.proc.poll() is not None:
                pytest.fail(f"hrli ros exited with {self.proc.returncode}:\n{self.stderr()}")
            if time.monotonic() > end:
                pytest.fail(f"hrli ros did not come up in {START_TIMEOUT} s:\n{self.stderr()}")
            time.sleep(0.05)

    def stop(self, sig: int = signal.SIGINT) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=15)
                pytest.fail(f"hrli ros did not stop on signal {sig}:\n{self.stderr()}")
        if not self._err.closed:
            self._err.close()
        return self.proc.returncode


@pytest.fixture()
def node_factory(tmp_path: Path) -> Iterator[Any]:
    nodes: list[Node] = []

    def start(args: list[str], offset: int = 0) -> tuple[Node, dict[str, str]]:
        env = _ros_env(tmp_path, offset)
        node = Node(args, env, tmp_path)
        nodes.append(node)
        node.wait_ready()
        return node, env

    yield start
    for n in nodes:
        n.stop()


def _play(env: dict[str, str], args: list[str], timeout: float = 90.0) -> dict[str, Any]:
    proc = subprocess.run(
        [sys.executable, str(PLAYER), *args], env=env, stdin=subprocess.DEVNULL,
        capture_output=True, text=True, timeout=timeout,
    )
    assert proc.stdout.strip(), f"the player printed nothing:\n{proc.stderr}"
    out: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["ok"], f"{out.get('error')}\n{proc.stderr[-3000:]}"
    return out


def _robot_action_of_file(t: Any) -> str:
    ctrl = hrli.Controller(t, seed=0)
    ctrl.human(ctrl.available()[0])
    return ctrl.available()[0]  # an action of the robot: out of turn for the human


def test_fifty_moves_through_the_topics(grid_file: Path, node_factory: Any) -> None:
    t = hrli.load(grid_file)
    local = hrli.Controller(t, alpha=0.0, seed=5)
    not_here = next(a for a in ("(remove-red c11)", "(remove-red c22)")
                    if a not in local.available())
    bad = ["((place-red", "", "(place-red c11))", "x" * 5000, "(place-red\x00 c11)",
           "(fly-to c99)", not_here, _robot_action_of_file(t)]
    # In a namespace: every topic and the parameter service are relative names.
    ns = ["--ros-args", "-r", "__ns:=/arm"]
    node, env = node_factory([str(grid_file), "--alpha", "0", "--seed", "5", *ns])
    assert "listening on /arm/hrli/human_action" in node.stderr()
    out = _play(env, ["--moves", "50", "--seed", "3", "--alpha-at", "30", "--new-alpha", "1.0",
                      "--bad", json.dumps(bad), *ns])
    log = out["log"]
    assert node.stop() == 0, node.stderr()

    # Bad input: one error each, of the right kind, and no new state.
    errors = [e["data"] for e in log if e["topic"] == "feedback" and e["data"]["type"] == "error"]
    assert [e["kind"] for e in errors] == ["malformed"] * 5 + ["unavailable"] * 2 + [
        "not-your-turn"]
    assert all(e["step"] == 0 and e["turn"] == "human" for e in errors)
    assert out["bad_new_states"] == [0] * len(bad)
    assert out["alpha_out_of_range_accepted"] is False and out["alpha_accepted"] is True
    assert out["seed_not_an_integer_accepted"] is False and out["seed_accepted"] is True

    # Replay the moves on a controller of our own.
    sent = [e["data"] for e in log if e["topic"] == "sent"][len(bad):]
    robot = [e["data"] for e in log if e["topic"] == "robot_action"]
    states = {e["data"]["step"]: e["data"] for e in log if e["topic"] == "state"}
    feedback = {e["data"]["step"]: e["data"] for e in log
                if e["topic"] == "feedback" and e["data"]["type"] == "feedback"}
    assert len(sent) == 50
    bridge = RobotBridge(local)
    players: list[str] = []
    alpha_set_at = None
    ri = hi = 0
    while hi < len(sent) or ri < len(robot):
        step = len(local.history)
        if local.turn == "robot":
            assert ri < len(robot), f"no robot action received for step {step}"
            assert robot[ri] in local.allowed("robot"), (step, robot[ri])
            # the same seed, the same choice: the node's robot is the controller's
            assert local.robot() == robot[ri], step
            ri += 1
            players.append("robot")
            continue
        if hi == 30 and alpha_set_at is None:  # the player set the parameters before move 31
            alpha_set_at = step
            local.alpha = 1.0
            local.reseed(77)
        elif step > 0:  # the first feedback went out before the player subscribed
            assert feedback[step] == bridge.feedback(), step
        if step in states:
            assert states[step] == bridge.state(), step
        local.human(sent[hi])
        hi += 1
        players.append("human")
    assert len(players) == 100
    pairs = zip(players[:-1], players[1:], strict=True)
    assert all(a != b for a, b in pairs), "the players alternate"
    # Feedback beyond the unsafe warnings came once the frequency exceeded alpha = 0 ...
    tuned = [s for s, f in feedback.items() if f["requested"] or
             len(f["prohibited"]) > len(f["unsafe"])]
    assert tuned and all(feedback[s]["on"] for s in tuned)
    assert alpha_set_at is not None and any(s < alpha_set_at for s in tuned)
    # ... and stopped at the first human turn after alpha became 1.
    after = [f for s, f in feedback.items() if s > alpha_set_at]
    assert after and not any(f["on"] or f["requested"] for f in after)
    assert states[max(states)]["alpha"] == 1.0


def _snippet(name: str) -> str:
    text = (ROOT / "docs" / "runtime.md").read_text()
    block = text.split(f"<!-- snippet: {name} -->", 1)[1]
    return block.split("```python\n", 1)[1].split("```", 1)[0]


def test_the_ten_line_client_of_the_docs(grid_file: Path, node_factory: Any,
                                         tmp_path: Path) -> None:
    import time

    code = _snippet("ros-client")
    assert len(code.strip().splitlines()) <= 12
    node, env = node_factory([str(grid_file), "--seed", "2"], offset=2)
    assert "listening on /hrli/human_action" in node.stderr()  # the default namespace
    out_path = tmp_path / "client.out"
    with open(out_path, "w") as out:
        client = subprocess.Popen([sys.executable, "-c", code], env=env, cwd=tmp_path,
                                  stdin=subprocess.DEVNULL, stdout=out,
                                  stderr=subprocess.STDOUT)
        try:
            end = time.monotonic() + 90
            while out_path.read_text().count("execute (") < 5 and time.monotonic() < end:
                assert client.poll() is None, out_path.read_text()
                time.sleep(0.1)
        finally:
            client.send_signal(signal.SIGINT)
            try:
                client.wait(timeout=15)
            except subprocess.TimeoutExpired:
                client.kill()
                client.wait()
    lines = [x for x in out_path.read_text().splitlines() if x.startswith("execute (")]
    assert len(lines) >= 5, out_path.read_text()
    t = hrli.load(grid_file)
    robot_actions = {t.action[e] for e in range(t.n_edges) if t.owner[t.source[e]] == 0}
    assert all(x.removeprefix("execute ") in robot_actions for x in lines)
    # SIGTERM unwinds too, with the exit code of every hrli command (128 + 15)
    assert node.stop(signal.SIGTERM) == 143
    assert "hrli: terminated by SIGTERM" in node.stderr()


def test_bad_ros_arguments_are_a_user_error(grid_file: Path, tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "hrli", "ros", str(grid_file), "--ros-args", "-r", "bad remap"],
        env=_ros_env(tmp_path, 3), capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 2, out.stderr
    assert "hrli: ROS 2 did not start" in out.stderr and "Traceback" not in out.stderr
