"""Benchmark: ``hrli compile`` end to end, per stage, with peak memory.

Each model is compiled in a fresh process (so peak RSS is that compile's
alone), ``--repeat`` times; the table prints the median per stage
(parse, ground, automaton, product, solve, export) and the wall time of the
whole command including interpreter start-up, which is what a user waits
for.  Targets: the gridworld under 0.5 s wall, Overcooked
under 5 s end to end.

    python bench/compile.py [--repeat 3] [--only gridworld]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MODELS = {
    "gridworld": (
        "domains/gridworld/domain.pddl",
        "domains/gridworld/problem.pddl",
        "domains/gridworld/task.ltl",
        0.5,
    ),
    "overcooked-identical": (
        "domains/overcooked/domain.pddl",
        "domains/overcooked/problem.pddl",
        "domains/overcooked/task-identical.ltl",
        5.0,
    ),
    "overcooked-incompatible": (
        "domains/overcooked/domain.pddl",
        "domains/overcooked/problem.pddl",
        "domains/overcooked/task-incompatible.ltl",
        5.0,
    ),
    "overcooked-compatible": (
        "domains/overcooked/domain.pddl",
        "domains/overcooked/problem.pddl",
        "domains/overcooked/task-compatible.ltl",
        5.0,
    ),
}

# Runs inside the child: compile, export, print timings and peak RSS as JSON.
_CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
from hrli.driver import compile_files
from hrli.compiler.export import dumps, write_atomic
imported = time.perf_counter() - t0
res = compile_files(*sys.argv[2:5], progress=False)
t = time.perf_counter()
write_atomic(sys.argv[1], dumps(res.document()))
res.timings["export"] = time.perf_counter() - t
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"timings": res.timings, "imports": imported, "peak_mb": peak,
                  "stats": res.stats}))
"""


# A user's installation has its .pyc files; an environment that forbids
# writing them (PYTHONDONTWRITEBYTECODE) would make every run recompile hrli.
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def run_once(files: tuple[str, str, str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "t.json")
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", _CHILD, out, *(str(ROOT / f) for f in files)],
            capture_output=True,
            text=True,
            check=False,
            env=ENV,
        )
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise SystemExit(f"compile failed:\n{proc.stderr}")
        data = json.loads(proc.stdout.strip().splitlines()[-1])
        data["wall"] = wall
        data["bytes"] = Path(out).stat().st_size
        return data


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", choices=sorted(MODELS))
    args = ap.parse_args()
    stages = ("parse", "ground", "automaton", "product", "solve", "export")
    header = (
        f"{'model':24} {'states':>8} {'vertices':>9} "
        + " ".join(f"{s:>9}" for s in stages)
        + f" {'wall':>7} {'target':>7} {'peak MB':>8} {'JSON MB':>8}"
    )
    print(header)
    print("-" * len(header))
    for name, (*files, target) in MODELS.items():
        if args.only and name != args.only:
            continue
        if not all((ROOT / f).exists() for f in files):
            print(f"{name:24} (model files missing)")
            continue
        run_once(tuple(files))  # type: ignore[arg-type]  # warm-up: writes .pyc, fills caches
        runs = [run_once(tuple(files)) for _ in range(args.repeat)]  # type: ignore[arg-type]
        med = {s: statistics.median(r["timings"].get(s, 0.0) for r in runs) for s in stages}
        wall = statistics.median(r["wall"] for r in runs)
        peak = max(r["peak_mb"] for r in runs)
        st = runs[0]["stats"]
        print(
            f"{name:24} {st['states']:>8} {st['vertices']:>9} "
            + " ".join(f"{med[s]:>9.3f}" for s in stages)
            + f" {wall:>7.2f} {'<' + str(target):>7} {peak:>8.0f} "
            f"{runs[0]['bytes'] / 1e6:>8.2f}" + ("" if wall < target else "  MISSED")
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
