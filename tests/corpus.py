"""The PDDL corpus of ``tests/data/pddl``: every pair, or the fixed subset ``make test`` runs.

The subset is the first pair (in ``MANIFEST.json`` order) of every domain
folder: every domain, and so every PDDL feature of the corpus, is exercised
by ``make test``; ``make test-corpus`` (``HRLI_FULL_CORPUS=1``) runs all the
pairs.  The choice is a rule on names, never a time budget, so what a test
checks does not depend on how loaded the machine is (tests/data/README.md).
"""

from __future__ import annotations

import os

from conftest import PDDL_CORPUS as PDDL
from conftest import pddl_corpus_pairs

__all__ = ["FULL", "PDDL", "manifest", "pairs", "subset"]

FULL = os.environ.get("HRLI_FULL_CORPUS", "") not in ("", "0")


def manifest() -> list[dict[str, str]]:
    """Every pair of ``MANIFEST.json``, in its order."""
    return pddl_corpus_pairs()


def subset(entries: list[dict[str, str]]) -> list[dict[str, str]]:
    """The first pair of every domain folder."""
    seen: set[str] = set()
    out = []
    for e in entries:
        folder = e["problem"].split("/", 1)[0]
        if folder not in seen:
            seen.add(folder)
            out.append(e)
    return out


def pairs() -> list[dict[str, str]]:
    """The pairs this run checks: all of them with ``HRLI_FULL_CORPUS=1``, else the subset."""
    entries = manifest()
    return entries if FULL else subset(entries)
