"""The fuzz suite's fixed seed set, and every saved failing input as a regression test.

The rules every case must keep are in :mod:`fuzzing` (tests/fuzzing.py):
a documented exit code, no traceback, a position in every user error, a
wall-clock and a memory bound.  ``make fuzz N=…`` runs many more cases.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("spot")

from fuzzing import SAVED, Case, build_seeds, make_cases, run_cases, saved_case  # noqa: E402

#: Cases in ``make test``: every kind five times over (a few seconds each batch).
FIXED_CASES = 35
FIXED_SEED = 20261216


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, bytes], Path]:
    directory = tmp_path_factory.mktemp("fuzz")
    return build_seeds(directory), directory


def _check(cases: list[Case]) -> None:
    outcomes = run_cases(cases)
    assert len(outcomes) == len(cases)
    failed = [(o.case.path, o.case.mutations, o.problems, o.err[-500:]) for o in outcomes
              if o.problems]
    assert not failed, failed


def test_fixed_seed_set(seeds: tuple[dict[str, bytes], Path]) -> None:
    data, directory = seeds
    cases = make_cases(data, FIXED_CASES, FIXED_SEED, directory)
    assert {c.kind for c in cases} == {"domain", "problem", "task", "pg", "hoa", "templates",
                                       "log"}
    _check(cases)


def test_saved_failures_stay_fixed() -> None:
    files = sorted(p for p in SAVED.iterdir() if p.is_file() and p.name[0] != ".")
    assert files, f"no saved inputs in {SAVED}"
    _check([saved_case(p, i) for i, p in enumerate(files)])


def test_the_checks_catch_what_they_should() -> None:
    # The rules themselves, on outcomes made up for the purpose.
    from fuzzing import problems_of

    assert problems_of(0, "", 0.1, 100) == []
    assert problems_of(2, "hrli: d.pddl:3:4: syntax error: x", 0.1, 100) == []
    assert problems_of(2, "hrli: t.json: vertices.priority[3]: bad", 0.1, 100) == []
    assert "a user error without a position" in problems_of(2, "hrli: bad input", 0.1, 100)
    assert any("exit code 3" in p for p in problems_of(3, "hrli: internal error (X)", 0.1, 1))
    assert "a traceback was printed" in problems_of(2, "a.pddl:1:1\nTraceback (most", 0.1, 1)
    assert any("took" in p for p in problems_of(0, "", 99.0, 100))
    assert any("peak memory" in p for p in problems_of(0, "", 0.1, 99999))
