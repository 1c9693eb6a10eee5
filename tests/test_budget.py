"""Memory estimates checked before a stage starts, with a message saying what fits."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hrli.compiler import budget
from hrli.errors import LimitExceeded

ROOT = Path(__file__).resolve().parents[1]
GRID = [str(ROOT / "domains" / "gridworld" / f) for f in ("domain.pddl", "problem.pddl",
                                                         "task.ltl")]


def test_check_names_what_would_fit() -> None:
    n, m = 4_801_351, 27_331_050
    available = 1 << 30
    with pytest.raises(LimitExceeded, match="would fit") as info:
        budget.check("solve", n, m, available)
    fits = int(str(info.value).split("about ")[2].split(" vertices")[0].replace(",", ""))
    ratio = m / n
    # The number offered fits, and a little more would not.
    assert budget.BUDGETS["solve"].bytes(fits, int(fits * ratio)) - budget.BASE <= available
    assert budget.BUDGETS["solve"].bytes(fits + 10_000, int((fits + 10_000) * ratio)) \
        - budget.BASE > available
    budget.check("solve", n, m, 64 << 30)  # fits: no error
    budget.check("solve", n, m, None)  # no limit: no check


def test_state_limit_is_the_tighter_of_the_two() -> None:
    assert budget.state_limit(1000, None) == 1000
    assert budget.state_limit(1000, 64 << 30) == 1000
    low = budget.state_limit(10**9, 1 << 30)
    assert 0 < low < 10**9
    assert low * budget.per_state() <= 1 << 30


def test_compile_stops_with_a_message_when_memory_is_short() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hrli", "compile", *GRID, "-o", "-", "--max-memory", "0.002"],
        capture_output=True, text=True, check=False,
    )
    assert proc.returncode == 2
    assert "--max-memory" in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stdout == ""
