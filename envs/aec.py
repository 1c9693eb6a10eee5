"""A PettingZoo AEC environment on a templates file: :class:`TemplateEnv`.

The robot and the human take turns as in the game of the file (the owner of
the current vertex moves; Section III-A of the paper).  Everything an agent
sees is read from the templates contract (docs/format.md):

* **actions** — ``Discrete(N)``, ``N`` the largest number of actions at any
  vertex of the file: action ``i`` is the ``i``-th available action at the
  current vertex, in the file's edge order (the order of
  :meth:`hrli.Controller.available`; ``info["available"]`` lists them).  An
  index past the available ones is refused with a ``ValueError``.
* **observations** — a dict: ``"observation"``, an ``int8`` vector of 0/1 of a
  fixed size: one entry per ground atom true in some state of the file
  (sorted by name, ``env.atoms``), then a one-hot of the robot's automaton
  state, then (with ``human_templates``) a one-hot of the human's; a bare game
  (no domain) has a one-hot of the vertex instead of the atoms.  And
  ``"action_mask"``, ``int8`` of length ``N``: 1 at the actions the agent's own
  template allows (neither unsafe nor co-live: Π_r for the robot; for the human
  its own strategy template from ``human_templates``, else Π_h of the robot's
  file).  Where the template allows nothing here (outside the cooperative
  region) the mask falls back to the actions that are not unsafe, then to all
  (``info["mask_tier"]`` 2 or 3, 1 normally).  The mask is advice: any available
  action may be taken, so a learner may be trained against the templates.
* **rewards** — each agent's own task: after every move, +1 to an agent when
  the vertex reached in its file has its automaton's accepting priority (the
  largest, even priority: for ``G F φ`` a state where φ holds), else 0.  The
  robot's file scores the robot; the human's file the human, or, without
  ``human_templates``, the robot's file (the human shares the robot's task).
* **episodes** — terminate when the robot's task is decided
  (:attr:`hrli.Controller.outcome`: the play left the cooperative region, or
  the automaton reached a sink), or the human's file left its cooperative
  region; truncate after ``max_moves`` moves.
* **info** — ``available``, ``allowed``, ``unsafe`` (action names at this vertex
  for the agent to move, empty for the other), ``mask_tier``, ``step``,
  ``outcome``; the human's also has ``feedback`` (what the robot says at this
  turn: messages, unsafe, requested, prohibited, on), ``frequency`` (its
  violation frequency, Section IV-C) and ``violations`` (of its last move).

``adaptive_robot=True`` makes the robot hrli's adaptive robot
(:class:`hrli.Controller`, seeded): the only agent is ``"human"``, the robot
answers inside :meth:`step`, and its moves are in ``info["robot_actions"]``.

``render_mode="ansi"`` returns the state as text; ``"rgb_array"`` an image
(``uint8``, H × W × 3) drawn with the domain's view: the block grid, the
kitchen, or else one square per atom (hrli.envs.render).

Seeding: the environment's seed (the constructor's, or ``reset(seed=s)``)
draws the robot's seed for each episode and seeds each agent's action space,
so a rollout of ``action_space(agent).sample(mask)`` moves is reproducible.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrli.envs import MissingExtra
from hrli.errors import HrliError
from hrli.runtime.controller import Controller, accepting_priority, load
from hrli.runtime.templates import PlayerTemplate, Templates
from hrli.runtime.tracker import ActionNotAvailable, Tracker

try:
    from gymnasium import logger as _logger
    from gymnasium import spaces as _spaces
    from pettingzoo import AECEnv
except ImportError as _exc:
    raise MissingExtra("hrli.envs.TemplateEnv", "pettingzoo", _exc) from None

AGENTS = ("robot", "human")
TemplatesLike = Templates | str | Mapping[str, Any]


@dataclass(frozen=True)
class _Choices:
    """The actions of the agent to move at one vertex, in edge order."""

    edges: list[int]
    names: list[str]
    allowed: list[str]
    unsafe: list[str]
    mask: np.ndarray
    tier: int


class TemplateEnv(AECEnv):
    """The game of a templates file as a PettingZoo AEC environment (module docstring)."""

    metadata: dict[str, Any] = {
        "name": "hrli_templates_v0",
        "render_modes": ["ansi", "rgb_array"],
        "is_parallelizable": False,
        "render_fps": 2,
    }

    def __init__(
        self,
        robot_templates: TemplatesLike,
        human_templates: TemplatesLike | None = None,
        *,
        max_moves: int = 500,
        seed: int | None = None,
        render_mode: str | None = None,
        adaptive_robot: bool = False,
        alpha: float = 0.05,
    ) -> None:
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"not {render_mode!r}"
            )
        if max_moves < 1:
            raise ValueError(f"max_moves must be at least 1, not {max_moves}")
        t = robot_templates if isinstance(robot_templates, Templates) else load(robot_templates)
        self.templates = t
        self.human_templates: Templates | None = None
        if human_templates is not None:
            h = human_templates if isinstance(human_templates, Templates) else load(
                human_templates)
            if h.objective != "human":
                raise HrliError(f"{h.path or 'human_templates'}: expected the human's file "
                                f"(objective 'human'), not objective {h.objective!r}")
            if (h.state_atoms is None) != (t.state_atoms is None) or (
                    h.state_atoms is not None and t.state_atoms is not None
                    and len(h.state_atoms) != len(t.state_atoms)):
                raise HrliError("the robot's and the human's files do not share one state graph "
                                "(compile both from the same domain and problem)")
            self.human_templates = h
        self.max_moves = max_moves
        self.render_mode = render_mode
        self.adaptive_robot = adaptive_robot
        self.ctrl = Controller(t, alpha=alpha, seed=0)
        self._robot_top = accepting_priority(t)
        self._human_top = accepting_priority(self.human_templates) if self.human_templates \
            else self._robot_top
        self._seeds = random.Random(seed)
        self._seed_spaces = seed

        # The encoding: atoms (or vertices), then automaton state one-hots.
        if t.state_atoms is not None:
            self.atoms: tuple[str, ...] = tuple(sorted({a for s in t.state_atoms for a in s}))
        else:
            self.atoms = ()
        self._atom_index = {a: i for i, a in enumerate(self.atoms)}
        base = len(self.atoms) if t.state_atoms is not None else t.n_vertices
        self._q_robot = base
        self._q_human = base + max(t.automaton_states, 0)
        size = self._q_human + (max(self.human_templates.automaton_states, 0)
                                if self.human_templates is not None else 0)
        self.n_actions = max(1, int(np.diff(t.offsets).max()) if t.n_vertices else 1)

        self.possible_agents = ["human"] if adaptive_robot else list(AGENTS)
        obs_space = _spaces.Dict({
            "observation": _spaces.Box(0, 1, shape=(max(size, 1),), dtype=np.int8),
            "action_mask": _spaces.Box(0, 1, shape=(self.n_actions,), dtype=np.int8),
        })
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: _spaces.Discrete(self.n_actions) for a in self.possible_agents}
        self._obs_size = max(size, 1)
        self._view: Any = None
        self._reset_state()

    # ------------------------------------------------------------------ the AEC API
    def observation_space(self, agent: str) -> Any:
        """The observation space of ``agent``: the state encoding and its action mask."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> Any:
        """The action space of ``agent``: an index into the actions available to the player to move.
        """
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        """Start an episode at the file's initial vertex (``options`` are not used)."""
        if seed is not None:
            self._seeds = random.Random(seed)
            self._seed_spaces = seed
        self._reset_state()

    def _reset_state(self) -> None:
        self.ctrl.reset(seed=self._seeds.randrange(2**63))
        self._human_tracker = (Tracker(self.human_templates)
                               if self.human_templates is not None else None)
        if self._seed_spaces is not None:
            for i, a in enumerate(self.possible_agents):
                self.action_spaces[a].seed(self._seed_spaces + i)
            self._seed_spaces = None
        self.agents = list(self.possible_agents)
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self._violations: list[str] = []
        self._robot_actions: list[str] = []
        self._robot_answers()
        self.agent_selection = self._selected()
        self._update_infos()

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        """The state encoding and ``agent``'s action mask (all 0 when it is not to move)."""
        mask = np.zeros(self.n_actions, dtype=np.int8)
        if self._mover() == agent and not self._over():
            m = self._choices().mask
            mask[: len(m)] = m
        return {"observation": self.state(), "action_mask": mask}

    def state(self) -> np.ndarray:
        """The observation vector of the current vertex (module docstring)."""
        vec = np.zeros(self._obs_size, dtype=np.int8)
        c = self.ctrl
        g = c.state_index
        if g is None:
            vec[c.vertex] = 1
        else:
            for a in self.templates.atoms(g):
                vec[self._atom_index[a]] = 1
        q = c.automaton_state
        if q is not None:
            vec[self._q_robot + q] = 1
        if self._human_tracker is not None:
            qh = self._human_tracker.automaton_state
            if qh is not None:
                vec[self._q_human + qh] = 1
        return vec

    def step(self, action: Any) -> None:
        """Play ``action`` (an index into the mover's available actions) for the selected agent."""
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        choices = self._choices()
        i = int(action)
        if not 0 <= i < len(choices.edges):
            raise ValueError(
                f"action {action} of the {agent} is not available here: "
                f"{len(choices.edges)} actions ({', '.join(choices.names)})"
            )
        self._cumulative_rewards[agent] = 0.0
        for a in self.agents:
            self.rewards[a] = 0.0
        self._robot_actions = []
        self._move(choices.edges[i])
        self._robot_answers()
        if not self._over() and len(self.ctrl.history) >= self.max_moves:
            for a in self.agents:
                self.truncations[a] = True
        elif self._over():
            for a in self.agents:
                self.terminations[a] = True
        self.agent_selection = self._selected()
        self._accumulate_rewards()
        self._update_infos()

    def render(self) -> str | np.ndarray | None:
        """The current state as text (``"ansi"``) or an image (``"rgb_array"``)."""
        if self.render_mode is None:
            _logger.warn("render() called without a render_mode; pass render_mode='ansi' "
                         "or 'rgb_array' to TemplateEnv")
            return None
        if self.render_mode == "ansi":
            return self._ansi()
        from hrli.envs import render

        if self._view is None:
            self._view = render.view_for(self.templates, self.atoms)
        return render.image(self._view, self.ctrl.state)

    def close(self) -> None:
        """Release the rendering view, if one was made."""
        self._view = None

    # ------------------------------------------------------------------ internals
    def _mover(self) -> str:
        return self.ctrl.turn

    def _selected(self) -> str:
        mover = self._mover()
        return mover if mover in self.possible_agents else self.possible_agents[0]

    def _over(self) -> bool:
        if self.ctrl.outcome is not None:
            return True
        h = self._human_tracker
        return h is not None and not bool(h.t.cooperative[h.vertex])

    def _template(self, player: str) -> tuple[PlayerTemplate, Templates, int]:
        """The agent's own template, its file and the current vertex in that file."""
        if player == "human" and self._human_tracker is not None:
            h = self._human_tracker
            return h.t.human, h.t, h.vertex
        return self.ctrl.templates.template(player), self.ctrl.templates, self.ctrl.vertex

    def _choices(self) -> _Choices:
        c = self.ctrl
        t = c.templates
        player = c.turn
        edges = [int(e) for e in t.out_edges(c.vertex)]
        names = c.available()
        tpl, own, v = self._template(player)
        if own is t:
            own_edges = edges
        else:  # the same actions, as edges of the human's file
            own_edges = []
            for name in names:
                e = own.find_edge(v, name)
                if e is None:
                    raise HrliError(f"the human's file has no action {name} where the robot's "
                                    "file has it: the files do not share one state graph")
                own_edges.append(e)
        allowed = np.array([tpl.allowed(e) for e in own_edges], dtype=bool)
        unsafe = np.array([bool(tpl.unsafe[e]) for e in own_edges], dtype=bool)
        tier = 1
        mask = allowed
        if not mask.any():
            tier, mask = 2, ~unsafe
            if not mask.any():
                tier, mask = 3, np.ones(len(edges), dtype=bool)
        return _Choices(
            edges=edges,
            names=names,
            allowed=[n for n, ok in zip(names, allowed, strict=True) if ok],
            unsafe=[n for n, bad in zip(names, unsafe, strict=True) if bad],
            mask=mask.astype(np.int8),
            tier=tier,
        )

    def _move(self, edge: int) -> None:
        """Take ``edge`` in the robot's file, follow it in the human's, score the vertex."""
        c = self.ctrl
        move = c.step_edge(edge)
        if move.player == "human":
            self._violations = [v.kind for v in move.violations]
        h = self._human_tracker
        if h is not None:
            try:
                h.step(move.action, next_state=c.state_index)
            except ActionNotAvailable as exc:
                raise HrliError(f"the human's file does not follow the robot's: {exc}") from None
        if "robot" in self.rewards and c.accepting:
            self.rewards["robot"] += 1.0
        if "human" in self.rewards and self._human_accepting():
            self.rewards["human"] += 1.0

    def _human_accepting(self) -> bool:
        h = self._human_tracker
        if h is None:
            return self.ctrl.accepting
        return self._human_top is not None and int(h.t.priority[h.vertex]) == self._human_top

    def _robot_answers(self) -> None:
        """With the adaptive robot: its moves until the human is to move (or the end)."""
        if not self.adaptive_robot:
            return
        c = self.ctrl
        while c.turn == "robot" and not self._over() and len(c.history) < self.max_moves:
            name = c.robot()
            self._robot_actions.append(name)
            self._after_robot(name)

    def _after_robot(self, name: str) -> None:
        c = self.ctrl
        h = self._human_tracker
        if h is not None:
            try:
                h.step(name, next_state=c.state_index)
            except ActionNotAvailable as exc:
                raise HrliError(f"the human's file does not follow the robot's: {exc}") from None
        if "human" in self.rewards and self._human_accepting():
            self.rewards["human"] += 1.0

    def _update_infos(self) -> None:
        c = self.ctrl
        mover = self._mover()
        ch = self._choices() if not self._over() else None
        infos: dict[str, dict[str, Any]] = {}
        for a in self.agents:
            mine = ch is not None and a == mover
            info: dict[str, Any] = {
                "step": len(c.history),
                "outcome": c.outcome,
                "available": list(ch.names) if mine and ch else [],
                "allowed": list(ch.allowed) if mine and ch else [],
                "unsafe": list(ch.unsafe) if mine and ch else [],
                "mask_tier": ch.tier if mine and ch else 0,
            }
            if a == "human":
                fb = c.feedback()
                info["feedback"] = {
                    "messages": list(fb.messages),
                    "unsafe": list(fb.unsafe),
                    "requested": list(fb.requested),
                    "prohibited": list(fb.prohibited),
                    "on": fb.on,
                }
                info["frequency"] = c.frequency
                info["violations"] = list(self._violations)
                if self.adaptive_robot:
                    info["robot_actions"] = list(self._robot_actions)
            infos[a] = info
        self.infos = infos

    def _ansi(self) -> str:
        c = self.ctrl
        lines = [f"step {len(c.history)}: the {c.turn} to move"
                 + (f"; outcome {c.outcome}" if c.outcome else "")]
        if c.state_index is None:
            lines.append(f"vertex {int(c.templates.vertex_id[c.vertex])}")
        else:
            lines.append("true: " + (" ".join(c.state) or "(nothing)"))
        if not self._over():
            ch = self._choices()
            marks = []
            for i, name in enumerate(ch.names):
                tag = "" if ch.mask[i] else " (masked)"
                if name in ch.unsafe:
                    tag += " (unsafe)"
                marks.append(f"  {i}: {name}{tag}")
            lines.append("actions:")
            lines.extend(marks)
        fb = c.feedback()
        if fb.messages:
            lines.append("robot says: " + "; ".join(fb.messages))
        lines.append(f"violation frequency {c.frequency:.2f} (alpha {c.alpha:g})")
        return "\n".join(lines) + "\n"

