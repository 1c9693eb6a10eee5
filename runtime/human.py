"""The simulated human (paper Section V-B, "a probabilistic strategy for its recipe").

The human pursues its own LTL task.  hrli compiles that task with the roles
swapped (``objective: human``); in that file ``templates.human`` is the
human's own strategy template.  At each human turn the simulated human:

* with probability ``comply``, if the robot gave feedback, heeds it: it picks
  uniformly among the requested actions that are available (never one the
  robot named as forbidden); if the robot only said what *not* to do, it
  picks uniformly among its own template-allowed actions minus the forbidden
  ones (or among all available actions minus the forbidden ones if that
  leaves nothing);
* otherwise (no feedback, or it chose not to listen, or nothing it was asked
  for is available) it acts on its own: uniformly at random among its
  template-allowed edges (neither unsafe nor co-live in its own template),
  with the same fallback tiers as the robot (hrli.runtime.robot) outside
  its cooperative region.

``progress`` (default 0) is the same optional bias as the robot's: with that
probability, when acting on its own at a source of live groups of its own
template, it picks among those groups' edges (its progress edges).

Without a human file (``templates`` is the robot's file and
``own_template=False``) the human acts uniformly among all available actions.
Random draws come from a private, seeded :class:`random.Random`.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from hrli.runtime.feedback import Feedback
from hrli.runtime.robot import first_tier, live_edges
from hrli.runtime.templates import HUMAN, Templates, action_words


@dataclass(frozen=True)
class HumanChoice:
    """A move of the simulated human: the edge, whether it followed feedback (``None``: there was
    none), the tier it came from.
    """
    edge: int  # an edge id of the human's own file
    complied: bool | None  # None: no feedback was given at this turn
    tier: int


class SimulatedHuman:
    """The simulated human of Section V-B: a probabilistic strategy for its own task.

    At each of its turns it picks among the edges its own template allows (from
    its own file, ``objective: human``), and when the robot gives feedback it
    heeds it with probability ``comply``; ``progress`` biases the choice towards
    its goal. Seeded, so runs are reproducible.
    """

    def __init__(
        self,
        templates: Templates,
        rng_seed: int | str = 0,
        comply: float = 1.0,
        *,
        own_template: bool = True,
        progress: float = 0.0,
    ) -> None:
        if not 0.0 <= comply <= 1.0:
            raise ValueError(f"comply must lie in [0, 1], not {comply}")
        if not 0.0 <= progress < 1.0:
            raise ValueError(f"progress must lie in [0, 1), not {progress}")
        self.progress = progress
        self.t = templates
        self.comply = comply
        self.own_template = own_template
        self.rng = random.Random(f"hrli-human:{rng_seed}")

    def own_edges(self, v: int) -> tuple[int, list[int]]:
        """(tier, edges) the human would pick from without feedback."""
        if not self.own_template:
            return 1, [int(e) for e in self.t.out_edges(v)]
        return first_tier(self.t, self.t.human, v)

    def choose(self, v: int, feedback: Feedback | None = None) -> HumanChoice:
        """The human's edge at its own vertex ``v`` given the robot's feedback."""
        t = self.t
        if int(t.owner[v]) != HUMAN:
            raise ValueError(f"vertex {int(t.vertex_id[v])} is not a human vertex")
        tier, own = self.own_edges(v)
        if feedback is None or not feedback.given:
            return HumanChoice(self._own_pick(v, tier, own), None, tier)
        if self.rng.random() < self.comply:
            out = [int(e) for e in t.out_edges(v)]
            forbidden = set(feedback.prohibited)
            if feedback.requested:
                wanted = set(feedback.requested)
                cands = [e for e in out
                         if self._name(e) in wanted and self._name(e) not in forbidden]
            else:
                cands = [e for e in own if self._name(e) not in forbidden]
                if not cands:
                    cands = [e for e in out if self._name(e) not in forbidden]
            if cands:
                return HumanChoice(cands[self.rng.randrange(len(cands))], True, 1)
        return HumanChoice(self._own_pick(v, tier, own), False, tier)

    def _own_pick(self, v: int, tier: int, own: list[int]) -> int:
        if self.progress and self.own_template and tier == 1 and self.rng.random() < self.progress:
            live = live_edges(self.t.human, v, own)
            if live:
                return live[self.rng.randrange(len(live))]
        return own[self.rng.randrange(len(own))]

    def _name(self, edge: int) -> str:
        action = self.t.action[edge]
        return action_words(action) if action is not None else self.t.edge_name(edge)
