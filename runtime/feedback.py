"""The tunable feedback mechanism of Section IV-C, reading Π_h (``templates.human``).

Definitions (written out, with their justification, in docs/runtime.md):

*Unsafe.*  At every human turn, every unsafe edge of Π_h leaving the current
vertex is named ("please do not …"), whatever the violation frequency: an
unsafe edge leaves the cooperative region, after which no robot strategy
can guarantee the task.

*Violation at one human move* from vertex ``v`` along edge ``e``:

* ``unsafe``: ``e`` is unsafe in Π_h;
* ``co_live``: ``e`` is co-live in Π_h;
* ``live_group``: for a live group ``(C, H)`` of Π_h that is *active* and has
  ``v`` as a source, ``e`` is not in ``H``.

A move is *violating* if it has at least one violation; frequency counts
violating moves, so it lies in [0, 1] like α.

*Active live group.*  ``(C, H)`` is read as a request/response pair, the
finite-trace reading of its Streett-like semantics ("if C is visited
infinitely often and a source of H infinitely often, some edge of H is taken
infinitely often"): every visit to a vertex of ``C`` (by either player's
move, the current vertex included) opens a request, and taking any edge of
``H`` answers all open requests.  The group is active while a request is
open, i.e. when a vertex of C was visited after the last time an edge of H
was taken.  Unconditional groups (C = all vertices) are therefore always
active, and a group stops being monitored as soon as it has been served.

With ``live_rule="repeat-skip"`` (an alternative, not the default) a
``live_group`` violation needs, in addition, that ``v`` was already left by
another edge while the group was active since the group was last served:
only returning to the same source without progress is blamed.

With ``live_rule="lasso"`` a skip is blamed only when it closes a *losing
lasso* (docs/runtime.md, "The lasso rule"): let ``c`` be the priority of the
group's condition set.  A group is *discharged* by taking one of its edges or
by visiting any vertex of even priority above ``c`` (the objective made the
progress the group asks for, by whatever path).  A human move leaving a
source ``v`` by an edge ``e`` outside ``H`` is a violation iff the human
already took ``e`` earlier, and between that earlier move and now the play
visited the condition set and the group was not discharged.  The segment
between the two moves along ``e`` is then a cycle through ``e`` that visits
``C`` and whose largest priority is odd: repeated, it violates the live
group *and* loses the parity objective, so the human is blamed only for
behaviour that, continued, defeats the robot's task.  A group is active, for
the requests the robot makes, from a visit of ``C`` until it is discharged.

With ``live_rule="progress"`` (docs/runtime.md, "The progress rule") groups are
active and discharged as under ``lasso``; the *rank* of a vertex for a group is
its cooperative distance (moves inside the cooperative region, either
player's) to the vertices of even priority above ``c``.  A human move from a
source of an active group by an edge outside ``H`` is blamed iff the group was
skipped before since it was last discharged, and the lowest rank the play has
reached since then is no lower than it was at that earlier skip: between two
skips the play must get closer to the group's target.

*Frequency.*  The fraction of violating moves among the last ``window``
human moves (all human moves so far while fewer have been made);
``window=None`` uses all human moves since the start (the cumulative rate).

*Mode.*  After each human move the monitor compares: feedback is on while
frequency > α (strictly) and off otherwise, and it takes effect from the
next step on, i.e. at the next human turn.  While on, at a human vertex
``v`` the robot asks for the edges at ``v`` of the active live groups of
which ``v`` is a source ("please A or B") and asks not to take the co-live
edges at ``v`` ("please do not C").
"""

from __future__ import annotations

import operator
from collections import deque
from dataclasses import dataclass, field

from hrli.runtime.templates import HUMAN, Templates


@dataclass(frozen=True)
class Violation:
    """One broken constraint of Π_h at one human move."""

    kind: str  # "unsafe" | "co_live" | "live_group"
    edge: int
    group: int | None = None  # index into templates.human.live_groups

    def to_json(self) -> dict[str, object]:
        """The violation as a JSON object of a log line."""
        out: dict[str, object] = {"kind": self.kind, "edge": self.edge}
        if self.group is not None:
            out["group"] = self.group
        return out


@dataclass(frozen=True)
class Feedback:
    """What the robot tells the human at one human turn.

    ``requested`` and ``prohibited`` are action names without parentheses
    (``"place-red c13"``); ``unsafe`` is the part of ``prohibited`` that is
    unsafe (named whatever the frequency); ``messages`` are the sentences
    shown to a person.
    """

    requested: tuple[str, ...] = ()
    prohibited: tuple[str, ...] = ()
    unsafe: tuple[str, ...] = ()
    messages: tuple[str, ...] = ()
    requested_edges: tuple[int, ...] = field(default=(), compare=False)
    prohibited_edges: tuple[int, ...] = field(default=(), compare=False)

    @property
    def given(self) -> bool:
        """Whether the robot says anything at this turn."""
        return bool(self.messages)

    @property
    def tunable(self) -> bool:
        """Feedback beyond the always-on unsafe warnings (co-live or live-group)."""
        return bool(self.requested) or len(self.prohibited) > len(self.unsafe)


NO_FEEDBACK = Feedback()

#: How a skipped live group counts (docs/runtime.md): "every-skip" blames every
#: human move that leaves a source of an active group by another edge; "repeat-skip" blames
#: such a move only at a source already skipped since the group was last served (the run came
#: back to the same source without progress); "lasso" and "progress" are derived from the
#: template semantics (module docstring).
LIVE_RULES = ("every-skip", "repeat-skip", "lasso", "progress")
#: The default: the paper's own reading ("takes co-live actions or avoids actions from a
#: live-group", Section IV-C); docs/experiments.md compares the four with numbers.
DEFAULT_LIVE_RULE = "every-skip"


def request_sentence(names: list[str]) -> str:
    """The message that asks for one of the actions ``names``: ``please … or …``."""
    return "please " + " or ".join(names)


def prohibit_sentence(name: str) -> str:
    """The message that forbids action ``name``: ``please do not …``."""
    return f"please do not {name}"


class FeedbackMonitor:
    """Counts violations of Π_h and decides when to give feedback.

    Call :meth:`advise` at each human vertex before the human moves and
    :meth:`record` after every move (robot moves too: they visit condition
    vertices and may take live-group edges).
    """

    def __init__(
        self,
        templates: Templates,
        alpha: float,
        *,
        window: int | None = 100,
        enabled: bool = True,
        start: int | None = None,
        live_rule: str = DEFAULT_LIVE_RULE,
    ) -> None:
        if live_rule not in LIVE_RULES:
            raise ValueError(f"live_rule must be one of {', '.join(LIVE_RULES)}, not {live_rule!r}")
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha must lie in [0, 1], not {alpha}")
        if window is not None and window < 1:
            raise ValueError(f"window must be a positive number of human moves, not {window}")
        self.t = templates
        self.tpl = templates.human
        self.alpha = alpha
        self.window = window
        self.enabled = enabled
        self.live_rule = live_rule
        # "repeat-skip": per live group, the sources skipped since it was last served.
        self._skipped: dict[int, set[int]] = {}
        self.human_moves = 0
        self.violating_moves = 0
        self._recent: deque[bool] = deque(maxlen=window)
        self._recent_sum = 0
        self.on = False
        # Logical clock: a visit at step t happens at 2t, the move at step t at
        # 2t + 1, so "visited after last served" is a strict comparison.
        self._clock = 0
        self._last_visit = [-2] * len(templates.condition_sets)
        self._last_served = [-1] * len(self.tpl.live_groups)
        self._conditions_at: dict[int, tuple[int, ...]] = {}
        # "lasso": the priority c of each group's condition set, the last visit of an
        # even priority above each such c, and the last skip of each (group, edge).
        self._group_priority: list[int] = []
        self._thresholds: tuple[int, ...] = ()
        self._last_above: dict[int, int] = {}
        self._last_skip: dict[tuple[int, int], int] = {}
        self._distance: dict[int, list[float]] = {}
        if live_rule in ("lasso", "progress"):
            top = [
                int(templates.priority[members].max()) if members.any() else -1
                for members in templates.condition_sets
            ]
            self._group_priority = [top[g.condition] for g in self.tpl.live_groups]
            self._thresholds = tuple(sorted(set(self._group_priority)))
            self._last_above = {c: -1 for c in self._thresholds}
        # "progress": per group, the lowest rank reached since its last reset (and which
        # reset that was), and the lowest rank at its last skip.
        self._best: list[float] = []
        self._best_since: list[int] = []
        self._skip_best: dict[int, tuple[int, float]] = {}
        if live_rule == "progress":
            self._distance = {c: _distances(templates, c) for c in self._thresholds}
            self._best = [float("inf")] * len(self.tpl.live_groups)
            self._best_since = [-3] * len(self.tpl.live_groups)
        self._visit(templates.initial if start is None else start)

    # ----------------------------------------------------------- state
    @property
    def frequency(self) -> float:
        """Violating human moves / human moves, over the window (0 before any move)."""
        if self.window is None:
            return self.violating_moves / self.human_moves if self.human_moves else 0.0
        return self._recent_sum / len(self._recent) if self._recent else 0.0

    def active(self, group: int) -> bool:
        """Is live group ``group`` of Π_h active (an open request, see module docstring)?"""
        g = self.tpl.live_groups[group]
        return self._last_visit[g.condition] > self._reset(group)

    def _reset(self, group: int) -> int:
        """When the group's obligation was last met: served, or (lasso) discharged."""
        served = self._last_served[group]
        if self.live_rule not in ("lasso", "progress"):
            return served
        return max(served, self._last_above[self._group_priority[group]])

    def _visit(self, v: int) -> None:
        conds = self._conditions_at.get(v)
        if conds is None:
            conds = tuple(c for c, members in enumerate(self.t.condition_sets) if members[v])
            self._conditions_at[v] = conds
        for c in conds:
            self._last_visit[c] = self._clock
        if self._thresholds:
            p = int(self.t.priority[v])
            if p % 2 == 0:
                for c in self._thresholds:
                    if c >= p:
                        break
                    self._last_above[c] = self._clock
        if self._distance:
            self._track_rank(v)

    def _stalled(self, group: int) -> bool:
        """The progress rule: skipped before since the last reset, and no lower rank since."""
        if not self.active(group):
            return False
        earlier = self._skip_best.get(group)
        if earlier is None or earlier[0] != self._reset(group):
            return False
        return self._best[group] >= earlier[1]

    def _track_rank(self, v: int) -> None:
        for gi, c in enumerate(self._group_priority):
            if not self.active(gi):
                continue
            reset = self._reset(gi)
            if self._best_since[gi] != reset:
                self._best[gi] = float("inf")
                self._best_since[gi] = reset
            self._best[gi] = min(self._best[gi], self._distance[c][v])

    def _closes_losing_lasso(self, group: int, edge: int) -> bool:
        """The lasso rule: ``edge`` skipped the group before, C visited since, no reset since."""
        earlier = self._last_skip.get((group, edge))
        if earlier is None or earlier < self._reset(group):
            return False
        return self._last_visit[self.tpl.live_groups[group].condition] > earlier

    # ----------------------------------------------------------- feedback
    def advise(self, v: int) -> Feedback:
        """The feedback at human vertex ``v``, given before the human moves."""
        if not self.enabled or int(self.t.owner[v]) != HUMAN:
            return NO_FEEDBACK
        t, tpl = self.t, self.tpl
        out = [int(e) for e in t.out_edges(v)]
        unsafe = [e for e in out if tpl.unsafe[e]]
        prohibited = list(unsafe)
        requested: list[int] = []
        if self.on:
            prohibited += [e for e in out if tpl.co_live[e] and not tpl.unsafe[e]]
            wanted: set[int] = set()
            for gi in tpl.groups_at.get(v, ()):
                if self.active(gi):
                    wanted.update(tpl.live_groups[gi].at_source.get(v, ()))
            requested = sorted(e for e in wanted if not tpl.unsafe[e])
        prohibited.sort()
        req_names = [t.edge_name(e) for e in requested]
        pro_names = [t.edge_name(e) for e in prohibited]
        messages: list[str] = []
        if req_names:
            messages.append(request_sentence(req_names))
        messages += [prohibit_sentence(n) for n in pro_names]
        return Feedback(
            requested=tuple(req_names),
            prohibited=tuple(pro_names),
            unsafe=tuple(t.edge_name(e) for e in unsafe),
            messages=tuple(messages),
            requested_edges=tuple(requested),
            prohibited_edges=tuple(prohibited),
        )

    # ----------------------------------------------------------- observation
    def violations(self, edge: int) -> list[Violation]:
        """The violations of Π_h of a human move along ``edge`` (no state change)."""
        t, tpl = self.t, self.tpl
        v = int(t.source[edge])
        found: list[Violation] = []
        if tpl.unsafe[edge]:
            found.append(Violation("unsafe", edge))
        if tpl.co_live[edge]:
            found.append(Violation("co_live", edge))
        rule = self.live_rule
        for gi in tpl.groups_at.get(v, ()):
            if edge in tpl.live_groups[gi].edge_set:
                continue
            if rule == "lasso":
                blamed = self._closes_losing_lasso(gi, edge)
            elif rule == "progress":
                blamed = self._stalled(gi)
            else:
                blamed = self.active(gi) and (
                    rule == "every-skip" or v in self._skipped.get(gi, ())
                )
            if blamed:
                found.append(Violation("live_group", edge, gi))
        return found

    def record(self, edge: int) -> list[Violation]:
        """Observe a move along ``edge`` (either player); returns its Π_h violations.

        For a human move this updates the frequency and the mode, which take
        effect from the next :meth:`advise` on.  ``edge`` must be an edge id of
        the file (TypeError/ValueError otherwise, before anything changes).
        """
        t = self.t
        try:
            edge = operator.index(edge)
        except TypeError:
            raise TypeError(f"record() takes an edge id (an integer), not {edge!r}") from None
        if not 0 <= edge < t.n_edges:
            raise ValueError(f"edge {edge} is not an edge of the file (it has {t.n_edges})")
        v = int(t.source[edge])
        found: list[Violation] = []
        if int(t.owner[v]) == HUMAN:
            found = self.violations(edge)
            bad = bool(found)
            self.human_moves += 1
            self.violating_moves += bad
            if self.window is not None:
                if len(self._recent) == self.window:
                    self._recent_sum -= self._recent[0]
                self._recent.append(bad)
                self._recent_sum += bad
            self.on = self.enabled and self.frequency > self.alpha
        if int(t.owner[v]) == HUMAN and self.live_rule == "repeat-skip":
            for gi in self.tpl.groups_at.get(v, ()):
                if self.active(gi) and edge not in self.tpl.live_groups[gi].edge_set:
                    self._skipped.setdefault(gi, set()).add(v)
        if int(t.owner[v]) == HUMAN and self.live_rule == "progress":
            for gi in self.tpl.groups_at.get(v, ()):
                if self.active(gi) and edge not in self.tpl.live_groups[gi].edge_set:
                    self._skip_best[gi] = (self._reset(gi), self._best[gi])
        if int(t.owner[v]) == HUMAN and self.live_rule == "lasso":
            for gi in self.tpl.groups_at.get(v, ()):
                if edge not in self.tpl.live_groups[gi].edge_set:
                    self._last_skip[(gi, edge)] = self._clock + 1
        served = self._clock + 1
        for gi in self.tpl.groups_of_edge.get(edge, ()):
            self._last_served[gi] = served
            self._skipped.pop(gi, None)
        self._clock += 2
        self._visit(int(t.target[edge]))
        return found


def _distances(t: Templates, c: int) -> list[float]:
    """Cooperative distance of every vertex to the vertices of even priority above ``c``.

    Breadth-first search backwards over the edges between vertices of the
    cooperative region (either player's: both cooperate there); vertices that
    cannot reach the target inside the region are at distance infinity.
    """
    n = t.n_vertices
    inf = float("inf")
    dist = [inf] * n
    coop = t.cooperative
    pri = t.priority
    preds: list[list[int]] = [[] for _ in range(n)]
    for a, b in zip(list(t.source), t.target.tolist(), strict=True):
        if coop[a] and coop[b]:
            preds[b].append(a)
    frontier = [v for v in range(n) if coop[v] and pri[v] % 2 == 0 and pri[v] > c]
    for v in frontier:
        dist[v] = 0.0
    level = 0.0
    while frontier:
        level += 1.0
        nxt: list[int] = []
        for v in frontier:
            for u in preds[v]:
                if dist[u] == inf:
                    dist[u] = level
                    nxt.append(u)
        frontier = nxt
    return dist
