"""PDDL parse throughput: hrli beside unified-planning's reader, same files, same run.

Usage::

    python bench/parse.py [--files 5] [--repeat 3] [--no-up]

Takes the largest distinct files of ``tests/data/pddl`` (by content: the
corpus holds several copies of some domains).  A domain file is timed alone;
a problem file is timed together with its domain, since unified-planning
cannot read a problem without one, and the MB/s figure counts both files.
hrli's time is the parse only (``parse_domain``/``parse_problem``, no
semantic checks) and the best of ``--repeat`` runs after one warm-up; UP's is
``PDDLReader().parse_problem`` (which also builds UP's problem object), best
of ``--repeat`` runs as well.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

from hrli.compiler.pddl import _parser, parse_domain, parse_problem

CORPUS = Path(__file__).resolve().parents[1] / "tests" / "data" / "pddl"


def largest(n: int) -> list[tuple[Path, Path | None]]:
    """The ``n`` largest distinct files as (domain, problem-or-None)."""
    entries = json.loads((CORPUS / "MANIFEST.json").read_text())
    candidates: dict[Path, Path | None] = {}
    for e in entries:
        candidates.setdefault(CORPUS / e["domain"], None)
        candidates[CORPUS / e["problem"]] = CORPUS / e["domain"]
    seen: set[str] = set()
    out: list[tuple[Path, Path | None]] = []
    for path in sorted(candidates, key=lambda p: (-p.stat().st_size, str(p))):
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if digest in seen:
            continue
        seen.add(digest)
        domain = candidates[path]
        out.append((path, None) if domain is None else (domain, path))
        if len(out) == n:
            break
    return out


def best_of(repeat: int, fn: Callable[[], object]) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-up", action="store_true", help="skip unified-planning")
    args = ap.parse_args(argv)
    if not (CORPUS / "MANIFEST.json").is_file():
        print(f"corpus not found at {CORPUS}", file=sys.stderr)
        return 2

    start = time.perf_counter()
    _parser()
    print(f"hrli grammar load (LALR tables from Lark's cache): {time.perf_counter() - start:.3f} s")
    reader = None
    if not args.no_up:
        try:
            from unified_planning.io import PDDLReader

            reader = PDDLReader
        except ImportError:
            print("unified-planning not installed: hrli only")

    header = (
        f"{'file':58} {'KB':>7} {'hrli s':>8} {'hrli MB/s':>9} "
        f"{'UP s':>8} {'UP MB/s':>8} {'ratio':>6}"
    )
    print(header)
    print("-" * len(header))
    total_mb = total_h = total_u = 0.0
    for domain, problem in largest(args.files):
        d_text = domain.read_text()
        p_text = problem.read_text() if problem else ""
        size_mb = (len(d_text.encode()) + len(p_text.encode())) / 1e6
        label = str((problem or domain).relative_to(CORPUS)) + (" (+domain)" if problem else "")

        def hrli_run(d_text: str = d_text, p_text: str = p_text, name: str = label) -> None:
            parse_domain(d_text, name)
            if p_text:
                parse_problem(p_text, name)

        hrli_run()  # warm-up
        t_h = best_of(args.repeat, hrli_run)
        t_u = float("nan")
        if reader is not None:

            def up_run(
                make: type = reader,
                d: str = str(domain),
                p: str | None = str(problem) if problem else None,
            ) -> None:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    make().parse_problem(d, p)

            try:
                t_u = best_of(args.repeat, up_run)
            except Exception as exc:  # noqa: BLE001 - report and go on
                print(f"  unified-planning failed on {label}: {type(exc).__name__}")
        total_mb += size_mb
        total_h += t_h
        total_u += t_u
        ratio = t_u / t_h if t_u == t_u else float("nan")
        print(
            f"{label:58} {size_mb * 1e3:7.0f} {t_h:8.3f} {size_mb / t_h:9.2f} "
            f"{t_u:8.3f} {size_mb / t_u if t_u == t_u else float('nan'):8.2f} {ratio:6.1f}x"
        )
    print("-" * len(header))
    ratio = total_u / total_h if total_u == total_u else float("nan")
    print(
        f"{'total':58} {total_mb * 1e3:7.0f} {total_h:8.3f} {total_mb / total_h:9.2f} "
        f"{total_u:8.3f} {total_mb / total_u if total_u == total_u else float('nan'):8.2f} "
        f"{ratio:6.1f}x"
    )
    print("ratio = UP time / hrli time (higher is better for hrli)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
