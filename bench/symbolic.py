"""Symbolic against explicit: the N×N gridworld through both backends, stage by stage.

For each grid size the paper's gridworld task (``domains/gridworld``, the
problem generated for N×N cells) is compiled by the explicit engine (where
it fits: ``--explicit-max``) and by the symbolic one.  Every stage runs in a
child process of its own, under a time limit of its own, so that peak RSS is
the stage's own and a stage that does not finish is reported as such (and
the stages after it as not run) instead of hanging the bench:

* **compile**: PDDL and task to the templates file on disk (the file's
  writing included);
* **verify**: ``hrli verify`` on the file (symbolic files: the symbolic
  verifier, with the explicit one on the enumerated game only where it has
  at most 200,000 vertices);
* **load**: ``hrli.load`` and a ``Controller`` on the file;
* **play**: 500 moves of that Controller, the robot's choices and a seeded
  random human, feedback asked at every human turn.

Printed per stage: CPU seconds (the machine is shared: CPU seconds are the
comparable figure), wall seconds and peak RSS; and per run the reachable
states (checked against the closed form Σ_{b,r≤3} n!/(b! r! (n−b−r)!),
which depends on no engine), vertices, cooperative and zero-sum vertices,
the file's size and the symbolic/explicit CPU ratio of compile.  ``--order
name`` measures the BDD variable-order heuristic against the explicit
engine's name order.  For symbolic runs the table also gives compile and
verify together (wall seconds: "compile to verified templates"), and
``--verify-baseline REV`` runs the verify stage of the commit REV (checked
out from git into a temporary directory) on the same file in the same run,
with the ratio current / baseline of its wall time.  Usage::

    python bench/symbolic.py                   # 3×3 … 5×5, explicit up to 4×4
    python bench/symbolic.py --sizes 6 7 8 10 --explicit-max 0 --compile-timeout 1800
    python bench/symbolic.py --sizes 6 8 --explicit-max 0 --verify-baseline 67be93f
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bdd_packages import closed_form  # noqa: E402 - the same closed form, one place
from compile import baseline_tree  # noqa: E402 - the same checkout of a baseline, one place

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


STAGES = ("compile", "verify", "load", "play")


def _measure(run: Any) -> dict[str, Any]:
    start, cpu = time.perf_counter(), time.process_time()
    out = run()
    out["seconds"] = round(time.perf_counter() - start, 2)
    out["cpu_seconds"] = round(time.process_time() - cpu, 3)
    out["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    return out


def stage_compile(backend: str, n_side: int, order: str, path: Path) -> dict[str, Any]:
    """Compile the N×N task and write the templates file at ``path``."""
    from hrli.compiler.export import write_atomic
    from hrli.driver import compile_files
    from hrli.fileio import write_bytes_atomic

    def run() -> dict[str, Any]:
        work = path.parent
        prob = work / "problem.pddl"
        prob.write_text(problem_text(n_side))
        task = work / "task.ltl"
        task.write_text(task_text(n_side))
        result = compile_files(str(GRID / "domain.pddl"), str(prob), str(task),
                               backend=backend, variable_order=order,
                               max_states=10**12, progress=False)
        if backend == "symbolic":
            write_bytes_atomic(str(path), result.to_bytes())
        else:
            write_atomic(str(path), result.to_json())
        stats = result.stats
        return {
            "states": int(stats["states"]),
            "vertices": int(stats["vertices"]),
            "cooperative": int(stats["cooperative_vertices"]),
            "zero_sum": int(stats["zero_sum_vertices"]),
            "stages": {k: round(v, 2) for k, v in result.timings.items()},
            "file_mb": round(path.stat().st_size / 2**20, 1),
        }

    return _measure(run)


def stage_verify(backend: str, path: Path) -> dict[str, Any]:
    """``hrli verify`` on the file: its verdict and, for symbolic files, its statistics."""
    def run() -> dict[str, Any]:
        import hrli

        if backend == "symbolic":
            from hrli.solver.symbolic_verify import verify_symbolic

            report = verify_symbolic(str(path))
            failed = [c.name for c in report.checks if c.passed is False]
            if report.explicit is not None:
                failed += [f"explicit {c.name}" for c in report.explicit.failures]
            return {"ok": report.ok, "failed": failed, "explicit_too": report.explicit is not None,
                    "stats": report.stats, "package": hrli.__file__}
        from hrli.solver.verifier import load_templates, verify

        report = verify(load_templates(str(path)))
        return {"ok": report.ok, "failed": [c.name for c in report.failures],
                "explicit_too": True, "stats": {}}

    return _measure(run)


def stage_load(path: Path) -> dict[str, Any]:
    """``hrli.load`` and a Controller on the file."""
    import hrli

    return _measure(lambda: {"controller": type(hrli.Controller(hrli.load(path), alpha=0.05,
                                                                 seed=1)).__name__})


def stage_play(path: Path, moves: int) -> dict[str, Any]:
    """CPU milliseconds per move of a Controller on the file."""
    import hrli

    ctrl = hrli.Controller(hrli.load(path), alpha=0.05, seed=1)
    return _measure(lambda: {"ms_per_move": round(play(ctrl, moves) * 1000, 3)})


def play(ctrl: Any, moves: int) -> float:
    """CPU seconds per move of ``ctrl``: the robot's choices and a seeded
    random human, feedback asked at every human turn."""
    import random

    rng = random.Random(7)
    start = time.process_time()
    for _ in range(moves):
        if ctrl.turn == "robot":
            ctrl.robot()
        else:
            ctrl.feedback()
            ctrl.human(rng.choice(ctrl.available()))
    return (time.process_time() - start) / moves


def child(stage: str, backend: str, n_side: int, order: str, path: Path) -> dict[str, Any]:
    """One stage in this (child) process."""
    if stage == "compile":
        return stage_compile(backend, n_side, order, path)
    if stage == "verify":
        return stage_verify(backend, path)
    if stage == "load":
        return stage_load(path)
    return stage_play(path, 500)


def run_stage(stage: str, backend: str, n_side: int, order: str, path: Path,
              timeout: float, tree: Path | None = None) -> dict[str, Any]:
    """A stage in a child process (of the baseline checked out at ``tree``, if given): its
    measurements, or ``{"error": why}``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    env = dict(os.environ)
    if tree is not None:  # the baseline's package comes first on the path
        env["PYTHONPATH"] = str(tree)
    try:
        out = subprocess.run(
            [sys.executable, __file__, "--child", stage, backend, str(n_side), order, str(path)],
            capture_output=True, text=True, timeout=timeout, check=True, env=env,
        )
    except subprocess.TimeoutExpired:
        # subprocess.run killed and reaped the child, so its CPU time is in RUSAGE_CHILDREN:
        # on a shared machine the CPU seconds say more than the wall-clock limit
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        used = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        return {"error": f"not finished in {timeout:.0f} s wall ({used:.0f} CPU s; stopped)"}
    except subprocess.CalledProcessError as exc:
        last = (exc.stderr.strip().splitlines() or ["exit code " + str(exc.returncode)])[-1]
        return {"error": f"failed: {last}"}
    result: dict[str, Any] = json.loads(out.stdout)
    return result


def _verify_cell(r: dict[str, Any]) -> str:
    return _cell({"verify": r}, "verify")


def _cell(row: dict[str, Any], stage: str) -> str:
    r = row.get(stage)
    if r is None:
        return "not run"
    if "error" in r:
        return r["error"]
    text = f"{r['cpu_seconds']} CPU s ({r['seconds']} wall), {r['peak_rss_mb']} MB"
    if stage == "verify":
        text += "; " + ("all checks pass" if r["ok"] else "FAILED " + ", ".join(r["failed"]))
    if stage == "play":
        text = f"{r['ms_per_move']} ms/move; " + text
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 4, 5])
    parser.add_argument("--explicit-max", type=int, default=4,
                        help="largest N run on the explicit engine (default 4)")
    parser.add_argument("--order", default="object", choices=("object", "name"))
    parser.add_argument("--compile-timeout", type=float, default=1800.0,
                        help="seconds (wall) for the compile stage (default 1800)")
    parser.add_argument("--verify-timeout", type=float, default=1800.0,
                        help="seconds (wall) for the verify stage (default 1800)")
    parser.add_argument("--play-timeout", type=float, default=600.0,
                        help="seconds (wall) for the load and the play stage each (default 600)")
    parser.add_argument("--verify-baseline", metavar="REV",
                        help="also run REV's verify stage on each symbolic file")
    parser.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        stage, backend, n_side, order, path = args.child
        print(json.dumps(child(stage, backend, int(n_side), order, Path(path))))
        return 0
    with tempfile.TemporaryDirectory(prefix="hrli-bench-baseline-") as base:
        tree = baseline_tree(args.verify_baseline, Path(base)) if args.verify_baseline else None
        return table(args, tree)


def table(args: argparse.Namespace, tree: Path | None) -> int:
    """Run the grids and print the table (``tree``: the verify baseline's checkout)."""
    timeouts = {"compile": args.compile_timeout, "verify": args.verify_timeout,
                "load": args.play_timeout, "play": args.play_timeout}
    extra = f" verify ({args.verify_baseline}) |" if tree is not None else ""
    print("| grid | backend | states (closed form) | vertices | coop | zero-sum | file MB "
          "| compile | verify | load | play (500 moves) | symbolic/explicit compile CPU "
          f"| compile + verify (wall) |{extra}")
    print("|" + "---|" * (14 if tree is not None else 13))
    for n_side in args.sizes:
        rows: dict[str, dict[str, Any]] = {}
        for backend in ("explicit", "symbolic"):
            if backend == "explicit" and n_side > args.explicit_max:
                continue
            row: dict[str, Any] = {}
            with tempfile.TemporaryDirectory(prefix="hrli-bench-") as tmp:
                path = Path(tmp) / ("t.templates.bdd" if backend == "symbolic" else "t.json")
                for stage in STAGES:
                    row[stage] = run_stage(stage, backend, n_side, args.order, path,
                                           timeouts[stage])
                    if "error" in row[stage]:
                        break  # the later stages need this one's output
                if tree is not None and backend == "symbolic" and "error" not in row["compile"]:
                    row["baseline"] = run_stage("verify", backend, n_side, args.order, path,
                                                timeouts["verify"], tree)
                    package = row["baseline"].get("package", str(tree))
                    assert package.startswith(str(tree)), package  # really the baseline
            rows[backend] = row
            comp = row["compile"]
            counts = " | | | | "
            ratio = ""
            if "error" not in comp:
                ok = "✓" if comp["states"] == closed_form(n_side) else "✗ (closed form differs)"
                counts = (f"{comp['states']:,} {ok} | {comp['vertices']:,} | "
                          f"{comp['cooperative']:,} | {comp['zero_sum']:,} | {comp['file_mb']}")
                other = rows.get("explicit", {}).get("compile", {})
                if backend == "symbolic" and "cpu_seconds" in other:
                    ratio = f"{comp['cpu_seconds'] / max(other['cpu_seconds'], 1e-9):.2f}×"
                    same = all(other[k] == comp[k]
                               for k in ("states", "vertices", "cooperative", "zero_sum"))
                    ratio += " (same counts)" if same else " (COUNTS DIFFER)"
            cells = " | ".join(_cell(row, s) for s in STAGES)
            verified = ""
            if backend == "symbolic" and all("seconds" in row.get(s, {})
                                             for s in ("compile", "verify")):
                verified = f"{row['compile']['seconds'] + row['verify']['seconds']:.1f} s"
            base_cell = ""
            if tree is not None:
                base = row.get("baseline")
                base_cell = " not run |" if base is None else f" {_verify_cell(base)}"
                if base is not None and "seconds" in base and "seconds" in row.get("verify", {}):
                    base_cell += f"; ratio {row['verify']['seconds'] / base['seconds']:.2f}×"
                base_cell += " |"
            print(f"| {n_side}×{n_side} | {backend} ({args.order}) | {counts} | {cells} "
                  f"| {ratio} | {verified} |{base_cell}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
