"""A ROS 2 test node that plays the human against ``hrli ros`` through its topics.

Run as a script by tests/test_ros_node.py, in its own process (its own
``ROS_DOMAIN_ID``).  It waits for the node's latched ``hrli/state`` (so it
is a late subscriber), sends the bad inputs given on the command line and
checks that each gets an error and no new state, then plays ``--moves``
human moves: a seeded random choice among the available actions that are
not unsafe, so it commits co-live and live-group violations and the
feedback switches on.  After ``--alpha-at`` human moves it sets the node's
parameters ``alpha`` to ``--new-alpha`` and ``seed`` to ``--new-seed`` (and
tries an out-of-range alpha and a seed that is not an integer, which must be
refused).  It prints one JSON object: everything it sent and
received, in order, for the test to check against its own controller.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from typing import Any

import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String


class Player:
    def __init__(self, node: Node, deadline: float) -> None:
        self.node = node
        self.deadline = deadline
        self.log: list[dict[str, Any]] = []
        self.states: list[dict[str, Any]] = []
        self.feedback: list[dict[str, Any]] = []
        latched = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        events = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST,
                            reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(String, "hrli/state", self._on_state, latched)
        node.create_subscription(String, "hrli/robot_action", self._on_robot, events)
        node.create_subscription(String, "hrli/feedback", self._on_feedback, events)
        self.pub = node.create_publisher(String, "hrli/human_action", events)
        self.params = node.create_client(SetParameters, "hrli_robot/set_parameters")

    def _on_state(self, msg: String) -> None:
        d = json.loads(msg.data)
        self.states.append(d)
        self.log.append({"topic": "state", "data": d})

    def _on_robot(self, msg: String) -> None:
        self.log.append({"topic": "robot_action", "data": msg.data})

    def _on_feedback(self, msg: String) -> None:
        d = json.loads(msg.data)
        self.feedback.append(d)
        self.log.append({"topic": "feedback", "data": d})

    def spin_until(self, cond: Any, what: str, timeout: float = 10.0) -> None:
        end = min(self.deadline, time.monotonic() + timeout)
        while not cond():
            if time.monotonic() > end:
                raise TimeoutError(f"timed out waiting for {what}")
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def send(self, text: str) -> None:
        self.log.append({"topic": "sent", "data": text})
        self.pub.publish(String(data=text))

    def set_param(self, name: str, value: float | int) -> bool:
        self.spin_until(self.params.service_is_ready, "the parameter service")
        req = SetParameters.Request()
        req.parameters = [Parameter(name, value=value).to_parameter_msg()]
        fut = self.params.call_async(req)
        self.spin_until(fut.done, "the parameter service's answer")
        ok = bool(fut.result().results[0].successful)
        self.log.append({"topic": "set_param", "data": {"name": name, "value": value, "ok": ok}})
        return ok


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--moves", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bad", type=json.loads, default=[],
                    help="a JSON list of bad inputs to send first")
    ap.add_argument("--alpha-at", type=int, default=-1)
    ap.add_argument("--new-alpha", type=float, default=1.0)
    ap.add_argument("--new-seed", type=int, default=77)
    ap.add_argument("--timeout", type=float, default=60.0)
    args, ros_args = ap.parse_known_args()
    rclpy.init(args=[sys.argv[0], *ros_args])
    node = Node("hrli_test_player")
    p = Player(node, time.monotonic() + args.timeout)
    rng = random.Random(args.seed)
    result: dict[str, Any] = {"ok": False}
    try:
        p.spin_until(lambda: p.states, "the latched state")
        p.spin_until(lambda: p.pub.get_subscription_count() > 0, "the node's subscription")
        assert p.states[-1]["turn"] == "human", p.states[-1]
        for text in args.bad:
            n_fb, n_state = len(p.feedback), len(p.states)
            p.send(text)
            p.spin_until(lambda n=n_fb: len(p.feedback) > n, f"an error for {text!r}")
            p.spin_for(0.2)  # a new state would come right after the error
            result.setdefault("bad_new_states", []).append(len(p.states) - n_state)
        for k in range(args.moves):
            if k == args.alpha_at:
                result["alpha_out_of_range_accepted"] = p.set_param("alpha", 2.0)
                result["seed_not_an_integer_accepted"] = p.set_param("seed", 0.5)
                result["alpha_accepted"] = p.set_param("alpha", args.new_alpha)
                result["seed_accepted"] = p.set_param("seed", args.new_seed)
                p.spin_until(lambda: p.states[-1]["alpha"] == args.new_alpha
                             and p.states[-1]["seed"] == args.new_seed,
                             "the state showing the new alpha and seed")
            st = p.states[-1]
            unsafe = set(st["unsafe"]["human"])
            choices = [a for a in st["available"] if a not in unsafe]
            step = st["step"]
            p.send(rng.choice(choices))
            p.spin_until(lambda s=step: p.states[-1]["step"] > s
                         and p.states[-1]["turn"] == "human", f"the state after move {k}")
        p.spin_for(0.3)  # messages of other topics published before the last state
        result["ok"] = True
    except (TimeoutError, AssertionError) as exc:
        result["error"] = f"{type(exc).__name__}: {exc}"
    finally:
        result["log"] = p.log
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(result))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
