"""Symbolic against explicit: the N×N gridworld through both backends.

For each grid size the paper's gridworld task (``domains/gridworld``, the
problem generated for N×N cells) is compiled by the explicit engine (where
it fits: ``--explicit-max``) and by the symbolic one, each in its own child
process, so that peak RSS is the backend's own.  Printed per run: reachable
states (checked against the closed form Σ_{b,r≤3} n!/(b! r! (n−b−r)!), which
depends on no engine), vertices, cooperative and zero-sum vertices, wall and
CPU seconds (the machine is shared: CPU seconds are the comparable figure),
seconds per stage, peak RSS, the CPU time per move of a Controller playing
500 moves on the written file, and the symbolic/explicit CPU ratio.
``--order name`` measures the BDD variable-order heuristic against the
explicit engine's name order.  Usage::

    python bench/symbolic.py                   # 3×3 … 5×5, explicit up to 4×4
    python bench/symbolic.py --sizes 6 8 --explicit-max 0
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bdd_packages import closed_form  # noqa: E402 - the same closed form, one place

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "domains" / "gridworld"


def problem_text(n_side: int) -> str:
    """The N×N gridworld problem: cells cRC (zero-padded from 10×10 on)."""
    width = 2 if n_side >= 10 else 1

    def cell(r: int, c: int) -> str:
        return f"c{r:0{width}d}{c:0{width}d}"

    cells = [cell(r, c) for r in range(1, n_side + 1) for c in range(1, n_side + 1)]
    pairs = []
    for r in range(1, n_side + 1):
        for c in range(1, n_side + 1):
            for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                if 1 <= r + dr <= n_side and 1 <= c + dc <= n_side:
                    pairs.append(f"(neighbour {cell(r, c)} {cell(r + dr, c + dc)})")
    return (f"(define (problem gridworld-{n_side}x{n_side}) (:domain gridworld)\n"
            f"  (:objects {' '.join(cells)} - cell)\n  (:init {' '.join(pairs)})\n"
            f"  (:goal (and)))\n")


def task_text(n_side: int) -> str:
    """The paper's task with ``diag`` on the grid's two corner-to-corner diagonals' ends."""
    text = (GRID / "task.ltl").read_text()
    if n_side == 3:
        return text
    width = 2 if n_side >= 10 else 1

    def cell(r: int, c: int) -> str:
        return f"c{r:0{width}d}{c:0{width}d}"

    mid = (n_side + 1) // 2
    a = f"occupied({cell(1, 1)}) & occupied({cell(mid, mid)}) & occupied({cell(n_side, n_side)})"
    b = f"occupied({cell(1, n_side)}) & occupied({cell(mid, mid)}) & occupied({cell(n_side, 1)})"
    lines = [f"define diag  := ({a}) | ({b})" if ln.startswith("define diag") else ln
             for ln in text.splitlines()]
    return "\n".join(lines) + "\n"


def play(path: Path, moves: int) -> float:
    """CPU seconds per move of a Controller on the file: the robot's choices and a
    seeded random human, feedback asked at every human turn."""
    import random

    import hrli

    ctrl = hrli.Controller(hrli.load(path), alpha=0.05, seed=1)
    rng = random.Random(7)
    start = time.process_time()
    for _ in range(moves):
        if ctrl.turn == "robot":
            ctrl.robot()
        else:
            ctrl.feedback()
            ctrl.human(rng.choice(ctrl.available()))
    return (time.process_time() - start) / moves


def child(backend: str, n_side: int, order: str, moves: int = 500) -> dict[str, Any]:
    from hrli.driver import compile_files

    with tempfile.TemporaryDirectory() as tmp:
        prob = Path(tmp) / "problem.pddl"
        prob.write_text(problem_text(n_side))
        task = Path(tmp) / "task.ltl"
        task.write_text(task_text(n_side))
        start = time.perf_counter()
        cpu = time.process_time()
        result = compile_files(str(GRID / "domain.pddl"), str(prob), str(task),
                               backend=backend, variable_order=order,
                               max_states=10**9, progress=False)
        seconds = time.perf_counter() - start
        cpu = time.process_time() - cpu
        path = Path(tmp) / ("t.bdd" if backend == "symbolic" else "t.json")
        path.write_text(result.to_text() if backend == "symbolic" else result.to_json())
        per_move = play(path, moves)
    stats = result.stats
    return {
        "backend": backend,
        "grid": n_side,
        "order": order,
        "states": int(stats["states"]),
        "vertices": int(stats["vertices"]),
        "cooperative": int(stats["cooperative_vertices"]),
        "zero_sum": int(stats["zero_sum_vertices"]),
        "seconds": round(seconds, 2),
        "cpu_seconds": round(cpu, 2),
        "ms_per_move": round(per_move * 1000, 3),
        "stages": {k: round(v, 2) for k, v in result.timings.items()},
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 4, 5])
    parser.add_argument("--explicit-max", type=int, default=4,
                        help="largest N run on the explicit engine (default 4)")
    parser.add_argument("--order", default="object", choices=("object", "name"))
    parser.add_argument("--timeout", type=float, default=1800.0)
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child[0], int(args.child[1]), args.child[2])))
        return 0
    print("| grid | backend | states (closed form) | vertices | coop | zero-sum | wall s "
          "| CPU s | stages (wall) | peak MB | ms/move (CPU, 500 moves) "
          "| symbolic/explicit (CPU) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n_side in args.sizes:
        rows: dict[str, dict[str, Any]] = {}
        for backend in ("explicit", "symbolic"):
            if backend == "explicit" and n_side > args.explicit_max:
                continue
            try:
                out = subprocess.run(
                    [sys.executable, __file__, "--child", backend, str(n_side), args.order],
                    capture_output=True, text=True, timeout=args.timeout, check=True,
                )
            except subprocess.TimeoutExpired:
                print(f"| {n_side}×{n_side} | {backend} | timeout after {args.timeout:.0f} s "
                      "| | | | | | | | | |", flush=True)
                continue
            except subprocess.CalledProcessError as exc:
                print(f"| {n_side}×{n_side} | {backend} | failed: "
                      f"{exc.stderr.strip().splitlines()[-1:]} | | | | | | | | | |", flush=True)
                continue
            row = json.loads(out.stdout)
            rows[backend] = row
            ok = "✓" if row["states"] == closed_form(n_side) else "✗"
            ratio = ""
            if backend == "symbolic" and "explicit" in rows:
                ratio = f"{row['cpu_seconds'] / max(rows['explicit']['cpu_seconds'], 1e-9):.2f}×"
                same = all(rows["explicit"][k] == row[k]
                           for k in ("states", "vertices", "cooperative", "zero_sum"))
                ratio += " (same counts)" if same else " (COUNTS DIFFER)"
            stages = " ".join(f"{k} {v}" for k, v in row["stages"].items())
            print(f"| {n_side}×{n_side} | {backend} ({row['order']}) | {row['states']:,} {ok} | "
                  f"{row['vertices']:,} | {row['cooperative']:,} | {row['zero_sum']:,} | "
                  f"{row['seconds']} | {row['cpu_seconds']} | {stages} | {row['peak_rss_mb']} | "
                  f"{row['ms_per_move']} | {ratio} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
