"""The paper's Section V claims, checked against an experiment's ``runs.csv``.

Each claim of the paper's Fig. 3 discussion (Overcooked) and of Example 5
(gridworld) is turned into a test on per-cell means with 95 % confidence
intervals (Student's t over the runs of a cell), so that "holds" is decided
by the numbers and the interval, not by eye.  docs/experiments.md states
the operational reading of every claim; :func:`claims_table` prints them as
one Markdown table row per rule.

Only the adaptive robot's rows (``variant == "adaptive"``) enter the claims;
the no-feedback baseline is reported beside them.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from hrli.errors import HrliError
from hrli.fileio import read_regular

# Two-sided 95 % quantiles of Student's t for 1..30 degrees of freedom; 1.96 beyond.
_T975 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)


@dataclass(frozen=True)
class Estimate:
    """The mean of one metric over the runs of one cell, with its 95 % interval."""

    mean: float
    low: float
    high: float
    n: int

    def __str__(self) -> str:
        if math.isnan(self.mean):
            return "–"
        half = (self.high - self.low) / 2
        return f"{self.mean:.0f} ± {half:.0f}" if self.n > 1 else f"{self.mean:.0f}"


def estimate(values: Iterable[float]) -> Estimate:
    """Mean and two-sided 95 % t-interval; NaN entries (runs without a soup) are left out."""
    xs = [x for x in values if not math.isnan(x)]
    n = len(xs)
    if n == 0:
        return Estimate(math.nan, math.nan, math.nan, 0)
    mean = sum(xs) / n
    if n == 1:
        return Estimate(mean, mean, mean, 1)
    sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1))
    t = _T975[n - 2] if n - 1 <= len(_T975) else 1.96
    half = t * sd / math.sqrt(n)
    return Estimate(mean, mean - half, mean + half, n)


def read_runs(path: str | Path) -> list[dict[str, str]]:
    """The rows of a ``runs.csv`` written by ``hrli experiment``."""
    text = read_regular(path, limit=1 << 30, what="runs table").decode("utf-8")
    rows = list(csv.DictReader(text.splitlines()))
    if not rows or "scenario" not in rows[0]:
        raise HrliError(f"{path}: not a runs.csv of hrli experiment (no 'scenario' column)")
    return rows


def _float(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


Cells = Mapping[tuple[str, float], Mapping[str, Estimate]]


def cells(rows: Sequence[Mapping[str, str]], variant: str = "adaptive") -> Cells:
    """``(scenario, alpha) -> metric -> Estimate`` over the rows of one variant.

    Percentages stay in percent; frequencies are turned into percent of human
    turns (or of moves) as well, so every estimate reads on one scale.
    """
    groups: dict[tuple[str, float], list[Mapping[str, str]]] = defaultdict(list)
    for r in rows:
        if r.get("variant") == variant:
            alpha = _float(r.get("alpha"))
            groups[(r["scenario"], -1.0 if math.isnan(alpha) else alpha)].append(r)
    out: dict[tuple[str, float], dict[str, Estimate]] = {}
    for key, rs in sorted(groups.items()):
        metrics: dict[str, Estimate] = {}
        for name in ("robot_pct", "human_pct", "both_pct"):
            metrics[name] = estimate(_float(r.get(name)) for r in rs)
        for name in (
            "feedback_frequency",
            "tunable_feedback_frequency",
            "violation_frequency",
            "robot_goal_frequency",
            "human_goal_frequency",
            "both_goal_frequency",
        ):
            metrics[name] = estimate(100.0 * _float(r.get(name)) for r in rs)
        out[key] = metrics
    return out


@dataclass(frozen=True)
class Verdict:
    """One claim: does it hold, and the numbers that decided it."""

    claim: str
    holds: bool
    evidence: str


def _scenario(c: Cells, name: str) -> list[tuple[float, Mapping[str, Estimate]]]:
    return sorted((a, m) for (s, a), m in c.items() if s == name)


def overcooked_claims(rows: Sequence[Mapping[str, str]]) -> list[Verdict]:
    """The three Fig. 3 claims (Section V-B), read as in docs/experiments.md.

    * identical: both recipes met (≥ 90 % of soups) at every α, and no feedback
      beyond the unsafe warnings (the upper end of the interval of the tunable
      feedback frequency ≤ 2 % of human turns) at every α ≥ 0.05;
    * incompatible: no joint soup; the robot's share falls and the human's rises
      from α = 0 to the largest α (the intervals at the two ends do not overlap);
      the shares balance (|robot − human| smallest) at an α in [0.04, 0.10],
      where both lie within 50 ± 15 %;
    * compatible: the human's recipe met by ≥ 95 % of soups at every α, the
      robot's by > 70 % at every α (the lower end of its interval), and joint
      satisfaction reaching ≥ 90 % at some α.
    """
    c = cells(rows)
    out: list[Verdict] = []

    ident = _scenario(c, "identical")
    if ident:
        worst_both = min(ident, key=lambda am: am[1]["both_pct"].mean)
        late = [(a, m) for a, m in ident if a >= 0.05 - 1e-9]
        loudest = max(late or ident, key=lambda am: am[1]["tunable_feedback_frequency"].high)
        ok = worst_both[1]["both_pct"].mean >= 90 and (
            loudest[1]["tunable_feedback_frequency"].high <= 2.0
        )
        out.append(Verdict(
            "identical: both satisfied, no feedback",
            ok,
            f"both ≥ {worst_both[1]['both_pct']} % (α={worst_both[0]:g}); feedback ≤ "
            f"{loudest[1]['tunable_feedback_frequency']} % of human turns at α ≥ 0.05 "
            f"(α={loudest[0]:g})",
        ))

    incomp = _scenario(c, "incompatible")
    if incomp:
        first, last = incomp[0][1], incomp[-1][1]
        joint = max(m["both_pct"].mean for _, m in incomp)
        trend = first["robot_pct"].low > last["robot_pct"].high and (
            first["human_pct"].high < last["human_pct"].low
        )
        bal_a, bal = min(incomp, key=lambda am: abs(am[1]["robot_pct"].mean
                                                    - am[1]["human_pct"].mean))
        balanced = 0.04 - 1e-9 <= bal_a <= 0.10 + 1e-9 and all(
            35 <= bal[k].mean <= 65 for k in ("robot_pct", "human_pct")
        )
        out.append(Verdict(
            "incompatible: turn-taking, balance near α = 0.07",
            joint == 0 and trend and balanced,
            f"joint max {joint:.0f} %; robot {first['robot_pct']} → {last['robot_pct']}, "
            f"human {first['human_pct']} → {last['human_pct']} "
            f"(α {incomp[0][0]:g} → {incomp[-1][0]:g}); balance at α={bal_a:g}: robot "
            f"{bal['robot_pct']}, human {bal['human_pct']}",
        ))

    comp = _scenario(c, "compatible")
    if comp:
        human_min = min(comp, key=lambda am: am[1]["human_pct"].mean)
        robot_min = min(comp, key=lambda am: am[1]["robot_pct"].low)
        joint_max = max(comp, key=lambda am: am[1]["both_pct"].mean)
        ok = (human_min[1]["human_pct"].mean >= 95 and robot_min[1]["robot_pct"].low > 70
              and joint_max[1]["both_pct"].mean >= 90)
        out.append(Verdict(
            "compatible: human always, robot > 70 %, joint up to 95 %",
            ok,
            f"human ≥ {human_min[1]['human_pct']} %; robot ≥ {robot_min[1]['robot_pct']} % "
            f"(α={robot_min[0]:g}); joint up to {joint_max[1]['both_pct']} % "
            f"(α={joint_max[0]:g})",
        ))
    return out


def gridworld_claims(rows: Sequence[Mapping[str, str]]) -> list[Verdict]:
    """Example 5: the robot adapts to the human's diagonal and asks only when blocked.

    Two verdicts per scenario: *adapts* — the adaptive robot reaches its goal
    more often than without feedback at every α (the lower end of its interval
    above the baseline's mean); *asks rarely* — the feedback beyond unsafe
    warnings stays below 10 % of human turns (mean) at every α ≥ 0.05.
    """
    c = cells(rows)
    base = cells(rows, variant="no-feedback")
    out: list[Verdict] = []
    for name in sorted({s for s, _ in c}):
        cell = _scenario(c, name)
        baseline = [m for (s, _), m in base.items() if s == name]
        base_goal = baseline[0]["robot_goal_frequency"].mean if baseline else 0.0
        weakest = min(cell, key=lambda am: am[1]["robot_goal_frequency"].low)
        late = [(a, m) for a, m in cell if a >= 0.05 - 1e-9] or cell
        loudest = max(late, key=lambda am: am[1]["tunable_feedback_frequency"].mean)
        out.append(Verdict(
            f"{name}: adapts (robot goal above no feedback)",
            weakest[1]["robot_goal_frequency"].low > base_goal,
            f"robot goal ≥ {weakest[1]['robot_goal_frequency']} % of moves (α={weakest[0]:g})"
            f" vs {base_goal:.1f} % without feedback",
        ))
        out.append(Verdict(
            f"{name}: asks rarely (feedback < 10 %)",
            loudest[1]["tunable_feedback_frequency"].mean < 10,
            f"feedback ≤ {loudest[1]['tunable_feedback_frequency']} % of human turns at "
            f"α ≥ 0.05 (α={loudest[0]:g})",
        ))
    return out


def claims_table(results: Mapping[str, Sequence[Verdict]]) -> str:
    """One Markdown table: a row per rule, a column per claim (✓/✗ and the evidence)."""
    names: list[str] = []
    for verdicts in results.values():
        for v in verdicts:
            if v.claim not in names:
                names.append(v.claim)
    lines = ["| rule | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for rule, verdicts in results.items():
        by = {v.claim: v for v in verdicts}
        cols = []
        for n in names:
            verdict = by.get(n)
            cols.append(
                "–" if verdict is None else f"{'✓' if verdict.holds else '✗'} {verdict.evidence}"
            )
        lines.append(f"| {rule} | " + " | ".join(cols) + " |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hrli.runtime.claims KIND RULE=runs.csv ...``: print the claims table.

    ``KIND`` is ``overcooked`` or ``gridworld``; each ``RULE=PATH`` names the
    ``runs.csv`` of one experiment run with that violation rule.
    """
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) < 2 or args[0] not in ("overcooked", "gridworld") or not all(
        "=" in a for a in args[1:]
    ):
        print("usage: python -m hrli.runtime.claims overcooked|gridworld RULE=runs.csv ...",
              file=sys.stderr)
        return 2
    check = overcooked_claims if args[0] == "overcooked" else gridworld_claims
    results = {}
    for item in args[1:]:
        rule, path = item.split("=", 1)
        results[rule] = check(read_runs(path))
    sys.stdout.write(claims_table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
