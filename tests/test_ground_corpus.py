"""The grounder on the IPC corpus, checked against the corpus README and unified-planning.

Every pair of ``corpus/pddl/MANIFEST.json`` is explored (classical, one
player) under a per-pair time budget and a state limit; for every pair small
enough, the state and edge counts must equal those of an independent
breadth-first search through unified-planning's sequential simulator
(counting (state, applicable ground action) pairs, as hrli does).
"""

from __future__ import annotations

import json
import signal
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from conftest import PDDL_CORPUS

from hrli.compiler import model as m
from hrli.compiler.ground import explore_classical
from hrli.compiler.pddl import load_pddl
from hrli.compiler.state_graph import StateGraph
from hrli.errors import HrliError, LimitExceeded

CORPUS = PDDL_CORPUS
STATE_LIMIT = 5_000  # pairs above this are "too large" for the unit tests
PAIR_SECONDS = 1  # parse + ground + explore, per pair
ORACLE_STATES = 400  # unified-planning explores ~200 states/s: compare pairs up to this
ORACLE_SECONDS = 20
TOTAL_SECONDS = 80  # phase 1 (stats) gets 45 s of it, the oracle the rest


class _Timeout(Exception):
    pass


@contextmanager
def _time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`_Timeout` after ``seconds`` of this process's CPU time.

    CPU time, not wall time: on a loaded machine the same pairs are explored.
    """

    def alarm(signum: int, frame: Any) -> None:
        raise _Timeout

    previous = signal.signal(signal.SIGVTALRM, alarm)
    signal.setitimer(signal.ITIMER_VIRTUAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_VIRTUAL, 0)
        signal.signal(signal.SIGVTALRM, previous)


def _manifest() -> list[dict[str, str]]:
    if not CORPUS.is_dir():
        pytest.skip(f"corpus not found at {CORPUS}")
    entries: list[dict[str, str]] = json.loads((CORPUS / "MANIFEST.json").read_text())
    # Smallest files first, so that a slow, shared machine spends the time
    # budget on the many small pairs rather than on a few huge ones.
    def size(e: dict[str, str]) -> tuple[int, str]:
        return ((CORPUS / e["domain"]).stat().st_size + (CORPUS / e["problem"]).stat().st_size,
                e["problem"])

    return sorted(entries, key=size)


def _explore(
    entry: dict[str, str], max_states: int = STATE_LIMIT
) -> tuple[m.Domain, m.Problem, StateGraph]:
    domain, problem = load_pddl(str(CORPUS / entry["domain"]), str(CORPUS / entry["problem"]))
    graph = explore_classical(domain, problem, max_states=max_states, progress=False)
    return domain, problem, graph


@pytest.mark.parametrize(
    ("domain", "problem", "states", "edges"),
    [
        ("blocks/domain.pddl", "blocks/probBLOCKS-4-1.pddl", 125, 272),
        ("gripper/domain.pddl", "gripper/prob01.pddl", 256, 1152),
    ],
)
def test_readme_counts(domain: str, problem: str, states: int, edges: int) -> None:
    """The counts the corpus README gives from an independent enumeration."""
    _manifest()
    _, _, g = _explore({"domain": domain, "problem": problem})
    assert (g.n_states, g.n_edges) == (states, edges)


def _strip_costs(effect: m.Effect) -> m.Effect:
    if isinstance(effect, m.AndEffect):
        return m.AndEffect(tuple(_strip_costs(e) for e in effect.effects
                                 if not isinstance(e, m.NumericEffect)))
    if isinstance(effect, m.ForallEffect | m.WhenEffect):
        return replace(effect, effect=_strip_costs(effect.effect))
    return effect


def _without_costs(domain: m.Domain, problem: m.Problem) -> tuple[str, str]:
    """The pair as PDDL text without action costs (UP would count total-cost in the state).

    Costs never change which states are reachable (hrli drops them too), and
    the text is written back by :mod:`hrli.compiler.pddl_writer`, which also
    normalises the spellings UP's reader rejects.
    """
    from hrli.compiler.pddl_writer import write_domain, write_problem

    stripped = replace(
        domain,
        requirements=tuple(r for r in domain.requirements if r != ":action-costs"),
        functions=(),
        actions=tuple(replace(a, effect=_strip_costs(a.effect)) for a in domain.actions),
    )
    return write_domain(stripped), write_problem(replace(problem, numeric_init=(), metric=None))


def _up_counts(domain: str, problem: str, limit: int) -> tuple[int, int]:
    """BFS through unified-planning's simulator: states and (state, action) pairs.

    ``domain`` and ``problem`` are PDDL texts.
    """
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import SequentialSimulator, get_environment

    get_environment().credits_stream = None
    up_problem = PDDLReader().parse_problem_string(domain, problem)
    with SequentialSimulator(problem=up_problem) as sim:
        start = sim.get_initial_state()
        seen = {start}
        queue = deque([start])
        edges = 0
        while queue:
            state = queue.popleft()
            for action, params in sim.get_applicable_actions(state):
                succ = sim.apply(state, action, params)
                edges += 1
                if succ not in seen:
                    seen.add(succ)
                    queue.append(succ)
                    if len(seen) > limit:
                        raise LimitExceeded("oracle limit")
    return len(seen), edges


def test_corpus_stats_and_oracle() -> None:
    entries = _manifest()
    started = time.process_time()
    explored: list[tuple[dict[str, str], m.Domain, m.Problem, StateGraph]] = []
    outcome: dict[str, int] = {"explored": 0, "too large": 0, "timeout": 0, "unsupported": 0}
    for entry in entries:
        if time.process_time() - started > 45:
            break
        try:
            with _time_limit(PAIR_SECONDS):
                domain, problem, g = _explore(entry)
        except _Timeout:
            outcome["timeout"] += 1
            continue
        except LimitExceeded:
            outcome["too large"] += 1
            continue
        except HrliError:
            outcome["unsupported"] += 1
            continue
        outcome["explored"] += 1
        # structural invariants of the CSR graph
        assert g.offsets[0] == 0 and g.offsets[-1] == g.n_edges
        assert (np.diff(g.offsets) >= 0).all()
        assert g.n_edges == 0 or 0 <= g.targets.min() <= g.targets.max() < g.n_states
        assert len({bytes(r) for r in g.bits}) == g.n_states  # states are distinct
        explored.append((entry, domain, problem, g))
    assert outcome["explored"] >= 30, outcome

    compared = 0
    for entry, domain, problem, g in explored:
        if time.process_time() - started > TOTAL_SECONDS:
            break
        if g.n_states > ORACLE_STATES or domain.derived:
            continue  # UP has no axioms
        if domain.functions:
            texts = _without_costs(domain, problem)
        else:
            texts = ((CORPUS / entry["domain"]).read_text(),
                     (CORPUS / entry["problem"]).read_text())
        try:
            with _time_limit(ORACLE_SECONDS):
                want = _up_counts(*texts, ORACLE_STATES)
        except Exception:  # noqa: BLE001 - only UP runs here: its parser/grounder limits
            continue
        assert (g.n_states, g.n_edges) == want, entry
        compared += 1
    print(f"corpus: {outcome}; compared with unified-planning: {compared}")
    assert compared >= 15, compared
