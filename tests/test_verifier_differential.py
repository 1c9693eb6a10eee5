"""The vectorised verifier against its per-vertex predecessor, on seeded random games.

``tests/verifier_reference.py`` is the verifier as it was before its checks became
whole-array operations: an independent implementation of the same checks (Python lists,
Tarjan's algorithm, a one-component-at-a-time Streett refinement).  On every random
file both must agree on each check's verdict, message, details and vertex; the
counterexamples of the checks whose search is the same breadth-first search (region,
(i)) must be the same lasso, and (ii)'s must both show the failure (the refinement
order differs, so the component found may too).  A file on which they differ is
saved under ``tests/data/regressions/`` as ``verifier_diff_<family><seed>.json`` and
replayed on every run.
"""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any

import pytest
import verifier_reference as reference
from conftest import REGRESSIONS
from verifier_builder import game_doc, template, write

from hrli.errors import LimitExceeded
from hrli.solver.verifier import verify
from hrli.solver.verify_load import parse_templates

SAME_LASSO = {"region", "winning-complies"}


def random_doc(seed: int, large: bool = False) -> dict[str, Any]:
    """A random game, a cooperative region that is right, a superset or a random set, and
    random templates (unsafe, co-live, live groups with small or large conditions)."""
    rnd = random.Random(seed)
    n = rnd.randint(150, 400) if large else rnd.randint(1, 12)
    owner = [rnd.randint(0, 1) for _ in range(n)]
    prio = [rnd.randint(0, 5) for _ in range(n)]
    edges = []
    for v in range(n):
        for w in sorted(rnd.sample(range(n), rnd.randint(1, min(3, n)))):
            edges.append((v, w))
    if rnd.random() < 0.3:  # edges not grouped by source, a parallel edge
        edges.append(rnd.choice(edges))
        rnd.shuffle(edges)
    conditions = [list(range(n))] + [
        sorted(rnd.sample(range(n), rnd.randint(1, max(1, n // rnd.choice((1, 3, 8))))))
        for _ in range(3)
    ]
    doc = game_doc(owner, prio, edges, cooperative=[], conditions=conditions,
                   objective=rnd.choice(("robot", "robot", "human")))
    probe = reference.verify(parse_templates(doc))
    region = sorted(_true_region(doc, probe))
    choice = rnd.random()
    if choice < 0.6:
        coop = region
    elif choice < 0.8:
        coop = sorted(set(region) | set(rnd.sample(range(n), rnd.randint(0, n))))
    else:
        coop = sorted(rnd.sample(range(n), rnd.randint(0, n)))
    doc["winning_regions"]["cooperative"] = coop
    inside = set(coop)
    for who, player in (("robot", 0), ("human", 1)):
        own = [e for e, (u, _) in enumerate(edges) if owner[u] == player]
        if rnd.random() < 0.1 and edges:  # a wrong owner now and then
            own.append(rnd.randrange(len(edges)))
        leaving = [e for e in own if edges[e][0] in inside and edges[e][1] not in inside]
        if rnd.random() < 0.15:  # an exit left open
            leaving = leaving[1:]
        groups = []
        for _ in range(rnd.randint(0, 5) if own else 0):
            k = rnd.randrange(len(conditions))
            groups.append((k, rnd.sample(own, rnd.randint(1, min(6 if large else 3, len(own))))))
        doc["templates"][who] = template(
            unsafe=sorted(set(leaving) | {e for e in own if rnd.random() < 0.05}),
            co_live=[e for e in own if rnd.random() < rnd.choice((0.0, 0.05, 0.2))],
            live_groups=groups,
        )
    if rnd.random() < 0.2:
        doc["status"] = {"cooperative_win": rnd.random() < 0.5, "wins_alone": False}
    return doc


def _true_region(doc: dict[str, Any], probe: Any) -> set[int]:
    """The vertices from which some play is winning, read off the reference's region check
    on the document with an empty region (it lists the missing vertices only partly, so
    recompute: a vertex is in the region iff it reaches a cycle with an even maximum)."""
    src, tgt = doc["edges"]["source"], doc["edges"]["target"]
    prio = doc["vertices"]["priority"]
    n = len(prio)
    good: set[int] = set()
    for p in range(0, max(prio, default=0) + 1, 2):
        allowed = {v for v in range(n) if prio[v] <= p}
        succ: dict[int, list[int]] = {v: [] for v in allowed}
        for u, w in zip(src, tgt, strict=True):
            if u in allowed and w in allowed:
                succ[u].append(w)
        for v in allowed:
            if prio[v] != p:
                continue
            # v lies on a cycle inside ``allowed`` iff v reaches itself.
            seen, stack = set(), list(succ[v])
            while stack:
                x = stack.pop()
                if x not in seen:
                    seen.add(x)
                    stack.extend(succ[x])
            if v in seen:
                good.add(v)
    region = set(good)
    changed = True
    while changed:
        changed = False
        for u, w in zip(src, tgt, strict=True):
            if w in region and u not in region:
                region.add(u)
                changed = True
    return region


def _summary(report: Any) -> list[tuple[Any, ...]]:
    return [(c.name, c.passed, c.message, c.details, c.vertex) for c in report.checks]


def _lasso(lasso: Any) -> tuple[Any, ...] | None:
    """A lasso of either implementation as plain integers."""
    if lasso is None:
        return None
    parts = (lasso.prefix, lasso.prefix_edges, lasso.cycle, lasso.cycle_edges)
    return (*(tuple(int(x) for x in p) for p in parts), lasso.from_initial)


def compare(doc: dict[str, Any], name: str) -> None:
    data = parse_templates(doc, "diff.json")
    try:
        old = reference.verify(data)
    except LimitExceeded:
        with pytest.raises(LimitExceeded):
            verify(data)
        return
    new = verify(data)
    same = _summary(old) == _summary(new) and list(old.warnings) == list(new.warnings)
    for a, b in zip(old.checks, new.checks, strict=True):
        if (a.counterexample is None) != (b.counterexample is None):
            same = False
        if a.name in SAME_LASSO and _lasso(a.counterexample) != _lasso(b.counterexample):
            same = False
    if not same:
        REGRESSIONS.mkdir(parents=True, exist_ok=True)
        path = REGRESSIONS / f"verifier_diff_{name}.json"
        write(doc, path)
        pytest.fail(
            f"{name}: the verifiers differ (saved as {path})\n"
            f"reference: {_summary(old)}\nnew:       {_summary(new)}\n"
            + "\n".join(
                f"{a.name}: {_lasso(a.counterexample)} / {_lasso(b.counterexample)}"
                for a, b in zip(old.checks, new.checks, strict=True)
                if _lasso(a.counterexample) != _lasso(b.counterexample)
            )
        )


def test_small_random_files_agree_with_the_reference() -> None:
    verdicts: dict[str, set[bool]] = {}
    for seed in range(600):
        doc = random_doc(seed)
        compare(doc, f"small{seed}")
        for c in verify(parse_templates(doc)).checks:
            verdicts.setdefault(c.name, set()).add(c.passed)
    # Every check must have passed and failed somewhere, or the comparison proves little.
    assert all(v == {True, False} for v in verdicts.values()), verdicts


def test_larger_random_files_agree_with_the_reference() -> None:
    """150-400 vertices: many components per tree depth, refined in one round."""
    for seed in range(60):
        compare(random_doc(seed, large=True), f"large{seed}")


SAVED = sorted(REGRESSIONS.glob("verifier_diff_*.json"))


def test_saved_differences_are_there() -> None:
    assert SAVED, f"no saved differential cases in {REGRESSIONS}"


@pytest.mark.parametrize("path", SAVED, ids=lambda p: p.stem)
def test_saved_differences_agree(path: Path) -> None:
    compare(json.loads(path.read_text(encoding="utf-8")), path.stem + "_again")
