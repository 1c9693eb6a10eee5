"""Differential tests of the template synthesis against CoSMo (always through pgsolver).

CoSMo (``cosmo-synthesis`` on PyPI, ``.venv/bin/cosmo``) is the reference
implementation of the construction (Nayak et al., HSCC 2024).  Its answers
are compared after a canonical form that removes what differs by design:

* CoSMo names an edge by its vertex pair, so parallel edges collapse; we
  compare sets of (source id, target id) pairs.
* CoSMo merges the condition sets of conditions whose live-group lists are
  identical; since ``(C1, H) and (C2, H)`` means ``(C1 ∪ C2, H)``, both sides
  are brought to the form {live group H: union of the conditions of H}.

Every template solver of the registry is checked.  A random game on which a
solver and CoSMo disagree is saved under ``tests/data/regressions/`` with its
seed and CoSMo's answer before the assertion fails (oink style), and every
saved game is re-checked against its stored answer.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pytest
from conftest import GAMES, REGRESSIONS, ROOT

from hrli.solver.game import ParityGame, Template, TemplatePair
from hrli.solver.pgsolver import parse_pgsolver, read_pgsolver, write_pgsolver
from hrli.solver.registry import SOLVERS

CORPUS = GAMES
COSMO = shutil.which("cosmo", path=str(ROOT / ".venv" / "bin")) or shutil.which("cosmo")

TEMPLATE_SOLVERS = sorted(k for k, info in SOLVERS.items() if info.kind == "templates")

Pair = tuple[int, int]


class Canon:
    """Canonical form of one template: unsafe, co-live, {group: conditions}."""

    def __init__(
        self,
        unsafe: Iterable[Pair],
        co_live: Iterable[Pair],
        groups: Iterable[tuple[frozenset[int], frozenset[Pair]]],
    ) -> None:
        self.unsafe = frozenset(unsafe)
        self.co_live = frozenset(co_live)
        merged: dict[frozenset[Pair], set[int]] = {}
        for condition, group in groups:
            merged.setdefault(group, set()).update(condition)
        self.groups = {g: frozenset(c) for g, c in merged.items()}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Canon) and (
            (self.unsafe, self.co_live, self.groups) == (other.unsafe, other.co_live, other.groups)
        )

    def __hash__(self) -> int:  # pragma: no cover - not used as a key
        return hash((self.unsafe, self.co_live))

    def __repr__(self) -> str:
        groups = sorted((sorted(c), sorted(g)) for g, c in self.groups.items())
        return (
            f"Canon(unsafe={sorted(self.unsafe)}, co_live={sorted(self.co_live)}, "
            f"groups={groups})"
        )


def parse_cosmo(text: str) -> tuple[frozenset[int], Canon, Canon]:
    """Parse CoSMo's output: (winning region, assumption on player 1, template of player 0)."""
    region: frozenset[int] | None = None
    blocks: dict[str, dict[str, list[str]]] = {"assump": {}, "strat": {}}
    block: str | None = None
    section: str | None = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.startswith("Winning Region:"):
            body = line[len("Winning Region:") :].strip()
            region = frozenset(int(x) for x in body.split(",") if x.strip())
        elif line.startswith("-- Assumptions"):
            block, section = "assump", None
        elif line.startswith("-- Strategy Template"):
            block, section = "strat", None
        elif line.startswith("*="):
            break  # what follows (--print-template-size) repeats the sections
        elif block is None:
            continue
        elif line in ("TRUE",):
            section = None
        elif line.endswith(":") and not line.startswith("{"):
            section = line[:-1]
            blocks[block].setdefault(section, [])
        else:
            assert section is not None, f"CoSMo line outside a section: {line!r}"
            blocks[block][section].append(line)
    assert region is not None, "no 'Winning Region' in CoSMo's output"

    def pairs(lines: list[str]) -> list[Pair]:
        out = []
        for line in lines:
            u, v = line.split("->")
            out.append((int(u), int(v)))
        return out

    def canon(b: dict[str, list[str]]) -> Canon:
        assert not b.get("Live groups"), "unconditional live groups in a single-objective game"
        groups = []
        for line in b.get("Conditional live groups", []):
            match = re.fullmatch(r"\{([^}]*)\}: \{(.*)\}", line)
            assert match, f"unexpected live-group line {line!r}"
            cond = frozenset(int(x) for x in match.group(1).split(",") if x.strip())
            edges = frozenset(
                (int(u), int(v)) for u, v in re.findall(r"\((\d+) -> (\d+)\)", match.group(2))
            )
            groups.append((cond, edges))
        return Canon(pairs(b.get("Unsafe edges", [])), pairs(b.get("Colive edges", [])), groups)

    return region, canon(blocks["assump"]), canon(blocks["strat"])


def canon_of(game: ParityGame, template: Template, pair: TemplatePair) -> Canon:
    ids = game.ids if game.ids is not None else np.arange(game.n)
    src, tgt = game.source, game.targets

    def edge(e: int) -> Pair:
        return int(ids[src[e]]), int(ids[tgt[e]])

    groups = [
        (
            frozenset(int(ids[v]) for v in pair.conditions[g.condition]),
            frozenset(edge(e) for e in g.edges),
        )
        for g in template.live_groups
    ]
    return Canon(map(edge, template.unsafe), map(edge, template.co_live), groups)


def run_cosmo(pg_text: str) -> str:
    assert COSMO is not None
    proc = subprocess.run(
        [COSMO], input=pg_text, capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode in (0, 1), f"CoSMo failed ({proc.returncode}): {proc.stdout[-500:]}"
    return proc.stdout


def random_game(rng: np.random.Generator, n: int, max_priority: int = 7) -> ParityGame:
    """Random total game: out-degree 1-4, priorities 0..max_priority, random owners."""
    degree = rng.integers(1, 5, size=n)
    sources = np.repeat(np.arange(n), degree)
    targets = rng.integers(0, n, size=len(sources))
    return ParityGame.from_edges(
        rng.integers(0, 2, size=n), rng.integers(0, max_priority + 1, size=n), sources, targets
    )


def compare(solver: str, pg_text: str, cosmo_out: str) -> list[str]:
    """Differences between ``solver`` on ``pg_text`` and CoSMo's output (empty if none)."""
    game = parse_pgsolver(pg_text)
    pair = SOLVERS[solver].factory().solve(game).templates
    assert pair is not None
    region, assump, strat = parse_cosmo(cosmo_out)
    ids = game.ids if game.ids is not None else np.arange(game.n)
    ours = frozenset(int(ids[v]) for v in np.flatnonzero(pair.cooperative))
    problems = []
    if ours != region:
        problems.append(f"cooperative region: ours-CoSMo {sorted(ours - region)}, "
                        f"CoSMo-ours {sorted(region - ours)}")
    for name, template, expected in (("human", pair.human, assump), ("robot", pair.robot, strat)):
        got = canon_of(game, template, pair)
        if got != expected:
            problems.append(f"{name} template:\n  ours  {got}\n  CoSMo {expected}")
    return problems


needs_cosmo = pytest.mark.skipif(COSMO is None, reason="CoSMo (cosmo-synthesis) is not installed")


@needs_cosmo
def test_parse_cosmo_output_of_tiny_game() -> None:
    # The parser itself against an answer worked out by hand: in tiny.pg the
    # human must eventually leave vertex 1 (priority 1) for vertex 0.
    out = run_cosmo("parity 1;\n0 2 0 0,1;\n1 1 1 1,0;\n")
    region, assump, strat = parse_cosmo(out)
    assert region == {0, 1}
    assert assump == Canon([], [], [(frozenset({1}), frozenset({(1, 0)}))])
    assert strat == Canon([], [], [])


def _corpus_games() -> list[Path]:
    return sorted(CORPUS.glob("*.pg"))


@needs_cosmo
@pytest.mark.parametrize("solver", TEMPLATE_SOLVERS)
@pytest.mark.parametrize("path", _corpus_games(), ids=lambda p: p.name)
def test_corpus_games_agree_with_cosmo(solver: str, path: Path) -> None:
    stored = path.with_suffix(".cosmo.txt")
    text = path.read_text()
    cosmo_out = stored.read_text() if stored.exists() else run_cosmo(text)
    assert compare(solver, text, cosmo_out) == []


def test_corpus_is_present() -> None:
    assert _corpus_games(), "no .pg games in the corpus"


def _save_regression(
    family: str, seed: int, n: int, pg_text: str, cosmo_out: str, problems: list[str]
) -> Path:
    REGRESSIONS.mkdir(parents=True, exist_ok=True)
    path = REGRESSIONS / f"cosmo_{family}_seed{seed}_n{n}.pg"
    for suffix, text in ((".cosmo.txt", cosmo_out), (".log", "\n".join(problems) + "\n")):
        path.with_suffix(suffix).write_text(text)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(pg_text)
    os.replace(tmp, path)  # the game last: a .pg file always has its answer beside it
    return path


RANDOM_CASES = [(seed, n) for seed in range(240) for n in [(2, 5, 12, 40, 120, 300)[seed % 6]]]


@needs_cosmo
@pytest.mark.parametrize("solver", TEMPLATE_SOLVERS)
def test_random_games_agree_with_cosmo(solver: str) -> None:
    failures = []
    for seed, n in RANDOM_CASES:
        rng = np.random.default_rng(seed)
        text = write_pgsolver(random_game(rng, n))
        answer = run_cosmo(text)
        problems = compare(solver, text, answer)
        if problems:
            saved = _save_regression("random", seed, n, text, answer, problems)
            failures.append(f"seed {seed}: saved {saved}")
    assert failures == []


@needs_cosmo
@pytest.mark.parametrize("solver", TEMPLATE_SOLVERS)
def test_sparse_priorities_agree_with_cosmo(solver: str) -> None:
    # Few vertices per priority and gaps in the priorities: stresses the
    # recolouring of the even case and empty odd levels.
    failures = []
    for seed in range(1000, 1060):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(3, 25))
        game = random_game(rng, n, max_priority=int(rng.integers(1, 12)))
        text = write_pgsolver(game)
        answer = run_cosmo(text)
        problems = compare(solver, text, answer)
        if problems:
            saved = _save_regression("sparse", seed, n, text, answer, problems)
            failures.append(f"seed {seed}: saved {saved}")
    assert failures == []


REGRESSION_GAMES = sorted(REGRESSIONS.glob("cosmo_*.pg"))


def test_regression_games_are_there() -> None:
    assert REGRESSION_GAMES, f"no saved games in {REGRESSIONS}"


@pytest.mark.parametrize("solver", TEMPLATE_SOLVERS)
@pytest.mark.parametrize("path", REGRESSION_GAMES, ids=lambda p: p.name)
def test_regressions_agree_with_cosmo(solver: str, path: Path) -> None:
    # Each saved game against CoSMo's stored answer (tests/data/regressions/README.md).
    answer = path.with_suffix(".cosmo.txt").read_text()
    assert compare(solver, path.read_text(), answer) == [], path.name


def test_pgsolver_roundtrip_keeps_ids() -> None:
    game = read_pgsolver(CORPUS / "corner" / "noncontig.pg")
    again = parse_pgsolver(write_pgsolver(game))
    assert again.ids is not None and list(again.ids) == [0, 5, 10]
    assert list(again.targets) == list(game.targets)


# Corner inputs CoSMo reads correctly (it misreads spaces.pg, noheader.pg and
# deadend.pg: see tests/test_solver_units.py for the hand-computed answers).
@needs_cosmo
@pytest.mark.parametrize("name", ["oddmax.pg", "mm11.pg", "noncontig.pg", "names.pg"])
def test_corner_games_agree_with_cosmo(name: str) -> None:
    path = CORPUS / "corner" / name
    text = path.read_text()
    for solver in TEMPLATE_SOLVERS:
        assert compare(solver, text, run_cosmo(text)) == []
