"""The paper's Section V claims as tests on ``runs.csv`` (hrli.runtime.claims).

Expected intervals are computed by hand from Student's t (t_{0.975,2} = 4.303).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from hrli.errors import HrliError
from hrli.runtime.claims import (
    claims_table,
    estimate,
    gridworld_claims,
    overcooked_claims,
    read_runs,
)

HEADER = ("scenario,variant,alpha,run,seed,moves,status,soups,robot_pct,human_pct,both_pct,"
          "feedback_frequency,tunable_feedback_frequency,violation_frequency,"
          "robot_goal_frequency,human_goal_frequency,both_goal_frequency")


def test_estimate_is_a_t_interval() -> None:
    e = estimate([1.0, 2.0, 3.0])
    half = 4.303 * 1.0 / math.sqrt(3)
    assert e.mean == 2.0 and e.n == 3
    assert math.isclose(e.low, 2.0 - half) and math.isclose(e.high, 2.0 + half)
    assert estimate([float("nan"), 5.0]).mean == 5.0  # runs without a soup are left out
    assert math.isnan(estimate([]).mean)


def _row(scen: str, alpha: str, robot: float, human: float, both: float, fb: float) -> str:
    return f"{scen},adaptive,{alpha},0,1,500,stopped,10,{robot},{human},{both},{fb},{fb},0,0,0,0"


def _write(tmp_path: Path, rows: list[str]) -> list[dict[str, str]]:
    path = tmp_path / "runs.csv"
    path.write_text("\n".join([HEADER, *rows]) + "\n")
    return read_runs(path)


def test_paper_like_numbers_satisfy_every_claim(tmp_path: Path) -> None:
    rows = []
    for a, rob, hum in (("0", 90, 10), ("0.05", 60, 40), ("0.07", 50, 50), ("0.1", 30, 70)):
        for jitter in (-1, 0, 1):
            rows.append(_row("identical", a, 97 + jitter, 97 + jitter, 97 + jitter, 0.0))
            rows.append(_row("incompatible", a, rob + jitter, hum - jitter, 0, 0.2))
            rows.append(_row("compatible", a, 95 - 10 * float(a) + jitter, 100, 94 + jitter, 0.1))
    verdicts = overcooked_claims(_write(tmp_path, rows))
    assert [v.holds for v in verdicts] == [True, True, True], [v.evidence for v in verdicts]
    table = claims_table({"lasso": verdicts})
    assert table.count("✓") == 3 and table.startswith("| rule |")


def test_each_claim_can_fail(tmp_path: Path) -> None:
    rows = []
    for a in ("0", "0.05", "0.1"):
        for jitter in (-1, 0, 1):
            # identical: feedback at a third of the human turns
            rows.append(_row("identical", a, 97, 97, 97, 0.33 + jitter / 100))
            # incompatible: no trend, the robot always wins
            rows.append(_row("incompatible", a, 90 + jitter, 10, 0, 0.2))
            # compatible: the robot falls to 40 %
            rows.append(_row("compatible", a, 40 + jitter, 100, 40, 0.0))
    verdicts = overcooked_claims(_write(tmp_path, rows))
    assert [v.holds for v in verdicts] == [False, False, False]


def test_gridworld_claim_against_the_baseline(tmp_path: Path) -> None:
    def grid(variant: str, alpha: str, goal: float, fb: float) -> str:
        return (f"gridworld,{variant},{alpha},0,1,500,max_moves,0,,,,{fb},{fb},0,{goal},0,0")

    rows = [grid("adaptive", a, 0.30 + j / 100, 0.05) for a in ("0", "0.05") for j in (-1, 0, 1)]
    rows += [grid("no-feedback", "", 0.2, 0.0) for _ in range(3)]
    adapts, rarely = gridworld_claims(_write(tmp_path, rows))
    assert adapts.holds and rarely.holds, (adapts.evidence, rarely.evidence)
    rows = [grid("adaptive", a, 0.10, 0.30) for a in ("0", "0.05") for _ in range(3)]
    rows += [grid("no-feedback", "", 0.2, 0.0) for _ in range(3)]
    adapts, rarely = gridworld_claims(_write(tmp_path, rows))
    assert not adapts.holds and not rarely.holds


def test_not_a_runs_table(tmp_path: Path) -> None:
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    with pytest.raises(HrliError, match="not a runs.csv"):
        read_runs(tmp_path / "x.csv")


def test_the_documented_tables_follow_from_the_stored_runs() -> None:
    # docs/experiments.md shows the claims tables; recompute them from the runs kept
    # beside the docs, so the page cannot drift from its data.
    docs = Path(__file__).resolve().parents[1] / "docs"
    page = (docs / "experiments.md").read_text(encoding="utf-8")
    rules = ("every-skip", "repeat-skip", "lasso", "progress")
    kitchens = ("forced_coordination", "counter_circuit", "asymmetric_advantages",
                "coordination_ring")
    cases = [("overcooked", "rules-overcooked-p0.9"), ("gridworld", "rules-gridworld")]
    cases += [("overcooked", f"rules-{k}") for k in kitchens]
    for kind, stem in cases:
        check = overcooked_claims if kind == "overcooked" else gridworld_claims
        table = claims_table(
            {r: check(read_runs(docs / "experiments" / f"{stem}-{r}-runs.csv")) for r in rules}
        )
        assert table in page, f"the {stem} claims table in docs/experiments.md is stale"
