"""``hrli ros``: the adaptive robot of Section IV-C as a ROS 2 node, ``hrli_robot``.

The node wraps one :class:`hrli.Controller` on the robot's templates file and
talks through four ``std_msgs/String`` topics with relative names (so a
namespace or a remapping moves them all):

* ``hrli/human_action`` (subscribed): the human's move, a PDDL action such as
  ``(place-red c22)`` — what a perception node saw the person do;
* ``hrli/robot_action`` (published): the robot's move, a PDDL action, when it
  is the robot's turn — what a motion node should execute;
* ``hrli/feedback`` (published): JSON, at every human turn what the robot says
  (``"type": "feedback"``: the messages, the unsafe actions named, the actions
  asked for and asked not to be taken), or ``"type": "error"`` for a message
  that was refused (malformed text, an action out of turn, an action that is
  not available here) — a refused message changes nothing;
* ``hrli/state`` (published, transient-local, depth 1, so a late subscriber
  gets the current one): JSON with the turn, the true atoms, the actions each
  template allows, the violation frequency, α and the last move.

Parameters ``alpha`` (double in [0, 1]) and ``seed`` (integer) may be set at
run time (``ros2 param set /hrli_robot alpha 0.1``): α takes effect at the
next human turn, a new seed reseeds the robot's choices from the next robot
move on.  docs/runtime.md, "ROS 2", has the payloads and a robot integration.

The protocol lives in :class:`RobotBridge`, which knows nothing of ROS (it
maps one input to the messages to publish), so it is tested without a
middleware; :func:`run_node` is the thin rclpy shell around it.
"""

from __future__ import annotations

import json
import re
import signal
import threading
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from hrli.errors import HrliError
from hrli.runtime.controller import Controller, NotYourTurn
from hrli.runtime.templates import ROBOT, Templates, action_words
from hrli.runtime.tracker import ActionNotAvailable

NODE_NAME = "hrli_robot"
HUMAN_ACTION = "hrli/human_action"
ROBOT_ACTION = "hrli/robot_action"
FEEDBACK = "hrli/feedback"
STATE = "hrli/state"

#: longest message read as an action (a PDDL action name with its objects is far shorter)
MAX_ACTION_CHARS = 1000
#: robot moves in a row before the node stops and waits (a game whose robot never hands
#: the turn back would otherwise keep a callback busy forever)
MAX_ROBOT_MOVES = 1000

# An action: a name and its objects, with or without the outer parentheses.
_ACTION = re.compile(r"\(\s*[^\s()]+(?:\s+[^\s()]+)*\s*\)|[^\s()]+(?:\s+[^\s()]+)*")


@dataclass(frozen=True)
class Out:
    """One message to publish: a topic (relative name) and its text."""

    topic: str
    data: str


def _dumps(payload: dict[str, Any]) -> str:
    # sort_keys: the same state always gives the same text
    return json.dumps(payload, sort_keys=True, ensure_ascii=False)


class RobotBridge:
    """The node's protocol, without ROS: inputs in, messages to publish out.

    Wraps ``controller`` (the robot's :class:`Controller`).  :meth:`start`
    gives the first messages; :meth:`on_human_action` handles one message
    of ``hrli/human_action``; :meth:`set_alpha`/:meth:`set_seed` the
    parameters.  Every method returns the :class:`Out` messages in the order
    they are to be published: the robot's moves, then the feedback of the
    human turn that begins, then the state.  Nothing here raises on bad
    input: a refused message yields one error on ``hrli/feedback``.
    """

    def __init__(self, controller: Controller, *, log: Callable[[str], None] | None = None):
        self.ctrl = controller
        self.log = log or (lambda _text: None)
        t = controller.templates
        self._robot_actions, self._human_actions = _actions_by_owner(t)

    # ------------------------------------------------------------------ payloads
    def state(self) -> dict[str, Any]:
        """The ``hrli/state`` payload of the current state."""
        c = self.ctrl
        last = c.history[-1] if c.history else None
        return {
            "type": "state",
            "step": len(c.history),
            "turn": c.turn,
            "state": c.state,
            "available": c.available(),
            "allowed": {"robot": c.allowed("robot"), "human": c.allowed("human")},
            "unsafe": {"robot": c.unsafe("robot"), "human": c.unsafe("human")},
            "frequency": c.frequency,
            "alpha": c.alpha,
            "feedback_on": c.feedback_on,
            "human_moves": c.human_moves,
            "violating_moves": c.violating_moves,
            "accepting": c.accepting,
            "outcome": c.outcome,
            "seed": c.seed,
            "last": None if last is None else {
                "step": last.step,
                "player": last.player,
                "action": last.action,
                "violations": [v.kind for v in last.violations],
            },
        }

    def feedback(self) -> dict[str, Any]:
        """The ``hrli/feedback`` payload of the current human turn."""
        fb = self.ctrl.feedback()
        return {
            "type": "feedback",
            "step": len(self.ctrl.history),
            "messages": list(fb.messages),
            "unsafe": list(fb.unsafe),
            "requested": list(fb.requested),
            "prohibited": list(fb.prohibited),
            "on": fb.on,
            "frequency": self.ctrl.frequency,
            "alpha": self.ctrl.alpha,
        }

    def error(self, kind: str, text: object, message: str) -> Out:
        """A refusal on ``hrli/feedback``: ``kind`` is malformed, not-your-turn, unavailable,
        bad-parameter or internal."""
        c = self.ctrl
        shown = text if isinstance(text, str) else repr(text)
        return Out(FEEDBACK, _dumps({
            "type": "error",
            "kind": kind,
            "input": shown[:MAX_ACTION_CHARS],
            "message": message,
            "step": len(c.history),
            "turn": c.turn,
            "available": c.available(),
        }))

    # ------------------------------------------------------------------ inputs
    def start(self) -> list[Out]:
        """The messages when the node comes up: the robot's moves if it moves first,
        the feedback if the human is to move, the state."""
        return self._settle([])

    def on_human_action(self, text: object) -> list[Out]:
        """One message of ``hrli/human_action``; never raises."""
        try:
            return self._human(text)
        except Exception as exc:  # the node must outlive any one message; the log keeps why
            self.log(traceback.format_exc())
            return [self.error("internal", text, f"internal error: {exc}")]

    def set_alpha(self, value: object) -> str | None:
        """Set α (Section IV-C's threshold); returns the reason for a refusal, else None.

        Takes effect at the next human turn: the feedback already given for the
        current turn stands.
        """
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"alpha must be a number in [0, 1], not {value!r}"
        if not 0.0 <= float(value) <= 1.0:
            return f"alpha must lie in [0, 1], not {value}"
        self.ctrl.alpha = float(value)
        return None

    def set_seed(self, value: object) -> str | None:
        """Reseed the robot's choices; returns the reason for a refusal, else None."""
        if isinstance(value, bool) or not isinstance(value, int):
            return f"seed must be an integer, not {value!r}"
        self.ctrl.reseed(value)
        return None

    def state_out(self) -> Out:
        """The message that publishes the current state."""
        return Out(STATE, _dumps(self.state()))

    # ------------------------------------------------------------------ internals
    def _human(self, text: object) -> list[Out]:
        if not isinstance(text, str) or len(text) > MAX_ACTION_CHARS:
            return [self.error("malformed", text, "not a PDDL action (too long or not text)")]
        stripped = text.strip()
        if not stripped.isprintable() or not _ACTION.fullmatch(stripped):
            return [self.error(
                "malformed", text,
                f"not a PDDL action: {stripped!r} (expected e.g. "
                f"{(self.ctrl.available() or ['(name object ...)'])[0]})",
            )]
        words = action_words(stripped)
        c = self.ctrl
        if c.turn != "human":
            return [self.error("not-your-turn", text,
                               f"it is the {c.turn}'s turn; wait for the state to say 'human'")]
        if words in self._robot_actions and words not in self._human_actions:
            return [self.error("not-your-turn", text,
                               f"({words}) is an action of the robot, and it is the human's "
                               f"turn; available: {', '.join(c.available()) or 'none'}")]
        try:
            c.human(stripped)
        except NotYourTurn as exc:
            return [self.error("not-your-turn", text, str(exc))]
        except ActionNotAvailable as exc:
            return [self.error("unavailable", text, str(exc))]
        return self._settle([])

    def _settle(self, out: list[Out]) -> list[Out]:
        """Let the robot move while it is its turn, then announce the human's turn."""
        c = self.ctrl
        moves = 0
        while c.turn == "robot" and moves < MAX_ROBOT_MOVES:
            out.append(Out(ROBOT_ACTION, c.robot()))
            moves += 1
        if c.turn == "robot":
            self.log(f"the robot moved {moves} times in a row; waiting")
        else:
            out.append(Out(FEEDBACK, _dumps(self.feedback())))
        out.append(self.state_out())
        return out


def _actions_by_owner(t: Templates) -> tuple[frozenset[str], frozenset[str]]:
    """The action names (without parentheses) of the robot's and of the human's edges."""
    robot: set[str] = set()
    human: set[str] = set()
    for e, name in enumerate(t.action):
        if name is None:
            continue
        (robot if int(t.owner[int(t.source[e])]) == ROBOT else human).add(action_words(name))
    return frozenset(robot), frozenset(human)


# ---------------------------------------------------------------------- the rclpy shell
def run_node(
    templates: Templates,
    *,
    alpha: float = 0.05,
    seed: int | None = None,
    ros_args: Sequence[str] = (),
) -> int:
    """Run node ``hrli_robot`` until SIGINT/SIGTERM or ``rclpy`` shuts down; returns 0.

    ``ros_args`` are ROS's own command-line arguments (``--ros-args -r
    __ns:=/arm``).  Needs the ``ros`` extra.
    """
    from hrli.envs import require

    rclpy = require("rclpy", "ros", "hrli ros")
    node_mod = require("rclpy.node", "ros", "hrli ros")
    qos = require("rclpy.qos", "ros", "hrli ros")
    signals = require("rclpy.signals", "ros", "hrli ros")
    std_msgs = require("std_msgs.msg", "ros", "hrli ros")
    rcl = require("rcl_interfaces.msg", "ros", "hrli ros")
    String = std_msgs.String

    ctrl = Controller(templates, alpha=alpha, seed=seed)
    try:
        # Python's own signal handling, not rclpy's: rclpy's handler both shuts the context
        # down and lets Python raise KeyboardInterrupt, at a moment that depends on timing;
        # with Python's alone, SIGINT is one KeyboardInterrupt in the loop below and
        # SIGTERM the CLI's usual unwinding.  SIGINT stops the node even where it was
        # ignored at start (a process started in the background by a script), as rclpy's
        # own handler would.
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.default_int_handler)
        rclpy.init(args=["hrli_robot", *ros_args],
                   signal_handler_options=signals.SignalHandlerOptions.NO)
    except Exception as exc:  # rclpy's RCLError: bad --ros-args, no middleware
        raise HrliError(f"ROS 2 did not start: {exc}") from None
    node = None
    try:
        try:
            node = node_mod.Node(NODE_NAME)
        except Exception as exc:  # e.g. a namespace that is not a valid name
            raise HrliError(f"ROS 2 did not start node {NODE_NAME}: {exc}") from None
        log = node.get_logger()
        bridge = RobotBridge(ctrl, log=log.error)
        latched = qos.QoSProfile(
            depth=1,
            history=qos.HistoryPolicy.KEEP_LAST,
            reliability=qos.ReliabilityPolicy.RELIABLE,
            durability=qos.DurabilityPolicy.TRANSIENT_LOCAL,
        )
        events = qos.QoSProfile(
            depth=50,
            history=qos.HistoryPolicy.KEEP_LAST,
            reliability=qos.ReliabilityPolicy.RELIABLE,
            durability=qos.DurabilityPolicy.VOLATILE,
        )
        pubs = {
            STATE: node.create_publisher(String, STATE, latched),
            ROBOT_ACTION: node.create_publisher(String, ROBOT_ACTION, events),
            FEEDBACK: node.create_publisher(String, FEEDBACK, events),
        }

        def publish(outs: Sequence[Out]) -> None:
            for o in outs:
                pubs[o.topic].publish(String(data=o.data))

        node.declare_parameter(
            "alpha",
            float(alpha),
            rcl.ParameterDescriptor(
                type=rcl.ParameterType.PARAMETER_DOUBLE,
                description="feedback threshold: the robot asks for more when the human's "
                "violation frequency exceeds it (from the next human turn)",
                floating_point_range=[rcl.FloatingPointRange(from_value=0.0, to_value=1.0)],
            ),
        )
        node.declare_parameter(
            "seed",
            int(ctrl.seed) if isinstance(ctrl.seed, int) else 0,
            rcl.ParameterDescriptor(
                type=rcl.ParameterType.PARAMETER_INTEGER,
                description="seed of the robot's choices (a new value reseeds them)",
            ),
        )
        def check(params: list[Any]) -> Any:
            # Validate every value before any is stored: a refused request changes nothing.
            for p in params:
                if p.name == "alpha" and not (isinstance(p.value, float) and 0 <= p.value <= 1):
                    why = f"alpha must lie in [0, 1], not {p.value!r}"
                elif p.name == "seed" and (isinstance(p.value, bool)
                                           or not isinstance(p.value, int)):
                    why = f"seed must be an integer, not {p.value!r}"
                else:
                    continue
                return rcl.SetParametersResult(successful=False, reason=why)
            return rcl.SetParametersResult(successful=True)

        def apply(params: list[Any]) -> None:
            # Called once the values are stored; the state shows them from now on.
            for p in params:
                if p.name == "alpha":
                    bridge.set_alpha(p.value)
                elif p.name == "seed":
                    bridge.set_seed(p.value)
            publish([bridge.state_out()])

        node.add_on_set_parameters_callback(check)
        node.add_post_set_parameters_callback(apply)

        def on_human(msg: Any) -> None:
            publish(bridge.on_human_action(msg.data))

        node.create_subscription(String, HUMAN_ACTION, on_human, events)
        publish(bridge.start())
        log.info(f"hrli_robot: {templates.path or 'templates'}; alpha {ctrl.alpha}, "
                 f"seed {ctrl.seed}; listening on {node.resolve_topic_name(HUMAN_ACTION)}")
        try:
            # spin_once with a timeout returns to Python at least every 0.25 s, so that the
            # signal handlers run; a message is still handled as soon as it arrives.
            while rclpy.ok():
                rclpy.spin_once(node, timeout_sec=0.25)
        except KeyboardInterrupt:
            pass  # Ctrl-C / SIGINT is how a node is stopped (ros2 launch sends it): exit 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main_ros(path: str, *, alpha: float, seed: int | None, ros_args: Sequence[str]) -> int:
    """``hrli ros``: load the robot's templates file and run the node."""
    from hrli.runtime.controller import load

    if not 0.0 <= alpha <= 1.0:
        raise HrliError(f"--alpha must lie in [0, 1], not {alpha}")
    templates = load(path)
    if templates.objective != "robot":
        raise HrliError(f"{path}: hrli ros needs the robot's file (objective 'robot'), "
                        f"not objective {templates.objective!r}")
    return run_node(templates, alpha=alpha, seed=seed, ros_args=ros_args)
