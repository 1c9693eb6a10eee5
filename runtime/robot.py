"""The robot controller: adaptation by random choice within Π_r (Section IV-C).

*Adaptation* (paper, Section IV-C; docs/architecture.md §7): at each robot turn the
robot picks, uniformly at random with a seeded generator, one of its
template-allowed edges, i.e. out-edges that are neither unsafe nor co-live
in Π_r.  Because each allowed edge has positive probability at every visit,
an edge of a live group whose source is visited infinitely often is taken
infinitely often with probability 1, so the robot's choices comply with Π_r
almost surely, and whenever the run returns to a vertex the robot may try
a different action: this is what lets it adapt to the human.

The *non-adaptive* baseline (``adaptive=False``) draws one allowed edge per
vertex once, at construction, and keeps it for the whole run: a positional
strategy that follows Π_r's unsafe/co-live constraints but may ignore live
groups at vertices where several must be served, which is the behaviour the
paper argues against.

Fallback outside the cooperative region.  Guarantee (iii) of the format page
promises an allowed edge at every robot vertex of the cooperative region.
Elsewhere (the human left the region, or a file without that guarantee)
the robot chooses from the first non-empty tier of:

1. allowed edges (neither unsafe nor co-live);
2. edges that are not unsafe (co-live edges are tolerated: finitely many
   uses are harmless);
3. edges into the cooperative region (try to get back where Π_r applies);
4. all out-edges (a total game always has one).

The tier used is reported with every choice (``tier`` 1 is the normal case).

``progress`` (default 0, the paper's uniform choice) is an optional bias,
not part of the paper's mechanism: with that probability, at a source of
live groups of Π_r, the robot picks uniformly among those groups' allowed
edges at the vertex (the progress edges of the template) instead of among
all allowed edges.  With ``progress < 1`` every allowed edge keeps a
positive probability, so the choice is still adaptive.
"""

from __future__ import annotations

import random
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from hrli.runtime.templates import ROBOT, PlayerTemplate, Templates


@dataclass(frozen=True)
class Choice:
    """An edge chosen by a controller and how it was chosen."""

    edge: int
    tier: int  # 1 = template-allowed; >1 = fallback tier (see module docstring)
    options: int  # how many edges the choice was drawn from


def _tiers(t: Templates, tpl: PlayerTemplate, v: int) -> Iterator[list[int]]:
    """The tiers one at a time: a later tier's flags are looked up only when asked for (on a
    symbolic file each flag is a BDD walk, and the first tier is almost always non-empty)."""
    out = [int(e) for e in t.out_edges(v)]
    yield [e for e in out if not (tpl.unsafe[e] or tpl.co_live[e])]
    yield [e for e in out if not tpl.unsafe[e]]
    yield [e for e in out if t.cooperative[t.target[e]]]
    yield out


def candidate_tiers(t: Templates, tpl: PlayerTemplate, v: int) -> list[list[int]]:
    """The four fallback tiers of the module docstring for vertex ``v``."""
    return list(_tiers(t, tpl, v))


def first_tier(t: Templates, tpl: PlayerTemplate, v: int) -> tuple[int, list[int]]:
    """The first non-empty tier of candidate edges at ``v`` and its number (1: template-allowed)."""
    for tier, edges in enumerate(_tiers(t, tpl, v), start=1):
        if edges:
            return tier, edges
    raise AssertionError("a validated game is total")  # load_templates rejects dead ends


def live_edges(tpl: PlayerTemplate, v: int, among: list[int]) -> list[int]:
    """The edges of ``among`` that belong to a live group of ``tpl`` with source ``v``."""
    groups = tpl.groups_at.get(v)
    if not groups:
        return []
    live: set[int] = set()
    for gi in groups:
        live.update(tpl.live_groups[gi].at_source.get(v, ()))
    return [e for e in among if e in live]


class Robot:
    """The robot of Section IV-C, reading Π_r from ``templates.robot``.

    ``templates`` should be the robot's file (``objective: robot``).
    ``rng_seed`` seeds a private :class:`random.Random`, so two robots built
    with the same seed make the same choices.
    """

    def __init__(
        self,
        templates: Templates,
        rng_seed: int | str = 0,
        adaptive: bool = True,
        *,
        progress: float = 0.0,
    ) -> None:
        if not 0.0 <= progress < 1.0:
            raise ValueError(f"progress must lie in [0, 1), not {progress}")
        self.t = templates
        self.tpl = templates.robot
        self.adaptive = adaptive
        self.progress = progress
        self.rng = random.Random(f"hrli-robot:{rng_seed}")
        # The fixed strategy is drawn once: one uniform number per vertex,
        # turned into an edge index at the first visit.  Drawing the numbers
        # up front keeps the strategy independent of the order of visits.
        self._fixed_draw: np.ndarray | None = None
        if not adaptive:
            # str seeds of random.Random are hashed with SHA-512, so this is
            # independent of PYTHONHASHSEED.
            fixed_seed = random.Random(f"hrli-robot-fixed:{rng_seed}").getrandbits(64)
            gen = np.random.Generator(np.random.PCG64(fixed_seed))
            self._fixed_draw = gen.random(templates.n_vertices)
        self._fixed: dict[int, Choice] = {}

    def allowed_edges(self, v: int) -> list[int]:
        """Template-allowed out-edges of ``v`` (tier 1; may be empty outside the region)."""
        return next(_tiers(self.t, self.tpl, v))

    def choose(self, v: int) -> Choice:
        """The robot's edge at robot vertex ``v``."""
        if int(self.t.owner[v]) != ROBOT:
            raise ValueError(f"vertex {int(self.t.vertex_id[v])} is not a robot vertex")
        if not self.adaptive:
            cached = self._fixed.get(v)
            if cached is None:
                tier, edges = first_tier(self.t, self.tpl, v)
                assert self._fixed_draw is not None
                u = float(self._fixed_draw[v])
                # The same distribution as the adaptive choice, drawn once:
                # with probability ``progress`` a live edge, else any allowed one.
                live = live_edges(self.tpl, v, edges) if self.progress and tier == 1 else []
                if live and u < self.progress:
                    edges, u = live, u / self.progress
                elif live:
                    u = (u - self.progress) / (1.0 - self.progress)
                idx = min(int(u * len(edges)), len(edges) - 1)
                cached = Choice(edges[idx], tier, len(edges))
                self._fixed[v] = cached
            return cached
        tier, edges = first_tier(self.t, self.tpl, v)
        if self.progress and tier == 1 and self.rng.random() < self.progress:
            live = live_edges(self.tpl, v, edges)
            if live:
                return Choice(live[self.rng.randrange(len(live))], tier, len(live))
        return Choice(edges[self.rng.randrange(len(edges))], tier, len(edges))
