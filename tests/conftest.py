"""Paths and fixtures shared by the test suite.

Every test finds the bundled domains and the test data through the names
below (``from conftest import GRID``), so a moved folder is changed once.
The data the suite reads lives in ``tests/data/`` (see its README): the
repository is all a test run needs.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOMAINS = ROOT / "domains"
GRID = DOMAINS / "gridworld"
OVERCOOKED = DOMAINS / "overcooked"
DATA = Path(__file__).resolve().parent / "data"
#: Parity games (pgsolver and HOA) with CoSMo's answers, and the corner inputs.
GAMES = DATA / "games"
CORNER = GAMES / "corner"
#: 258 IPC domain/problem pairs, listed in ``MANIFEST.json``.
PDDL_CORPUS = DATA / "pddl"
#: Saved differential cases: each one is re-checked on every run.
REGRESSIONS = DATA / "regressions"

#: The gridworld's three input files, as strings (domain, problem, task).
GRID_FILES = tuple(str(GRID / n) for n in ("domain.pddl", "problem.pddl", "task.ltl"))


def pddl_corpus_pairs() -> list[dict[str, str]]:
    """The corpus's ``{"domain": …, "problem": …}`` entries, paths relative to it."""
    entries: list[dict[str, str]] = json.loads((PDDL_CORPUS / "MANIFEST.json").read_text())
    return entries


@pytest.fixture(scope="session")
def gridworld_model() -> tuple[Any, Any, Any]:
    """The bundled gridworld parsed and checked: ``(domain, problem, task)``."""
    from hrli.compiler.pddl import load_pddl
    from hrli.compiler.task import load_task

    domain, problem = load_pddl(GRID_FILES[0], GRID_FILES[1])
    return domain, problem, load_task(GRID_FILES[2], domain, problem)


def _compile_both(
    directory: Path, domain: Path, problem: Path, task: Path, name: str
) -> tuple[str, str]:
    """Templates files of both objectives (the robot's, the simulated human's)."""
    import hrli

    out = []
    for objective in ("robot", "human"):
        result = hrli.compile(str(domain), str(problem), str(task), objective=objective)
        path = directory / f"{name}.{objective}.json"
        path.write_text(result.to_json(), encoding="utf-8")
        out.append(str(path))
    return out[0], out[1]


@pytest.fixture(scope="session")
def compiled_gridworld(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, str]:
    """The gridworld compiled once per run: paths of the robot's and the human's files."""
    directory = tmp_path_factory.mktemp("gridworld")
    return _compile_both(
        directory, GRID / "domain.pddl", GRID / "problem.pddl", GRID / "task.ltl", "gridworld"
    )


@pytest.fixture(scope="session")
def compile_domain(
    tmp_path_factory: pytest.TempPathFactory,
) -> Callable[[str, str, str], tuple[str, str]]:
    """``compile_domain(domain, problem, task)`` for a folder of ``domains/``, cached per run."""
    cache: dict[tuple[str, str, str], tuple[str, str]] = {}

    def build(domain: str, problem: str, task: str) -> tuple[str, str]:
        key = (domain, problem, task)
        if key not in cache:
            folder = DOMAINS / domain
            directory = tmp_path_factory.mktemp(domain)
            cache[key] = _compile_both(
                directory, folder / "domain.pddl", folder / problem, folder / task, domain
            )
        return cache[key]

    return build
