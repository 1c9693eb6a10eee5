"""Benchmark: ``hrli compile`` end to end, per stage, with peak memory.

Each model is compiled in a fresh process (so peak RSS is that compile's
alone), ``--repeat`` times; the table prints the median per stage
(parse, ground, automaton, product, solve, export) and the wall time of the
whole command including interpreter start-up, which is what a user waits
for.  Targets: the gridworld under 0.5 s wall, Overcooked under 5 s end to
end.

Beside each model the same compile runs on a baseline revision of hrli,
checked out from git into a temporary directory (``--baseline REV``; by
default ``b4e8801``, the pipeline before the driver became the one composer
of every command), interleaved run by run with the current tree, and the
table prints the ratio current / baseline of the median wall time: ≤ 1.00
means no slower.  ``--baseline none`` skips it.

    python bench/compile.py [--repeat 3] [--only gridworld] [--baseline REV]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import tomllib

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
import hrli
print(json.dumps({"timings": res.timings, "imports": imported, "peak_mb": peak,
                  "stats": res.stats, "package": hrli.__file__}))
"""


# A user's installation has its .pyc files; an environment that forbids
# writing them (PYTHONDONTWRITEBYTECODE) would make every run recompile hrli.
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
DEFAULT_BASELINE = "b4e8801"


def baseline_tree(rev: str, directory: Path) -> Path:
    """Check ``rev`` out of git into ``directory`` and lay it out as the package ``hrli``.

    The repository maps ``hrli.compiler`` to ``compiler/`` and so on
    (pyproject's package-dir); the returned directory holds ``hrli/`` with
    that mapping as symlinks, so ``PYTHONPATH=<it>`` imports the baseline.
    """
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True,
                          check=True).stdout
    src = directory / "src"
    with tarfile.open(fileobj=io.BytesIO(data)) as archive:
        archive.extractall(src, filter="data")
    mapping = tomllib.loads((src / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-dir"]
    tree = directory / "tree"
    pkg = tree / "hrli"
    pkg.mkdir(parents=True)
    for item in (src / mapping["hrli"]).iterdir():
        os.symlink(item, pkg / item.name)
    for name, folder in mapping.items():
        if name != "hrli":
            os.symlink(src / folder, pkg / name.split(".", 1)[1])
    return tree


def run_once(files: tuple[str, str, str], tree: Path | None = None) -> dict:
    env = dict(ENV)
    if tree is not None:  # the baseline's package comes first on the path
        env["PYTHONPATH"] = str(tree)
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "t.json")
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", _CHILD, out, *(str(ROOT / f) for f in files)],
            capture_output=True,
            text=True,
            check=False,
            env=env,
            cwd=tmp,
        )
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise SystemExit(f"compile failed:\n{proc.stderr}")
        data = json.loads(proc.stdout.strip().splitlines()[-1])
        data["wall"] = wall
        data["bytes"] = Path(out).stat().st_size
        return data


def _median_row(runs: list[dict], stages: tuple[str, ...]) -> tuple[dict[str, float], float]:
    med = {s: statistics.median(r["timings"].get(s, 0.0) for r in runs) for s in stages}
    return med, statistics.median(r["wall"] for r in runs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", choices=sorted(MODELS))
    ap.add_argument("--baseline", default=DEFAULT_BASELINE, metavar="REV",
                    help=f"git revision to compare with (default {DEFAULT_BASELINE}; 'none')")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="hrli-bench-baseline-") as tmp:
        tree = None
        if args.baseline != "none":
            tree = baseline_tree(args.baseline, Path(tmp))
        return _table(args, tree)


def _table(args: argparse.Namespace, tree: Path | None) -> int:
    stages = ("parse", "ground", "automaton", "product", "solve", "export")
    header = (
        f"{'model':24} {'states':>8} {'vertices':>9} "
        + " ".join(f"{s:>9}" for s in stages)
        + f" {'wall':>7} {'target':>7} {'peak MB':>8} {'JSON MB':>8}"
        + (f" {'vs base':>8}" if tree is not None else "")
    )
    print(header)
    print("-" * len(header))
    for name, (*files, target) in MODELS.items():
        if args.only and name != args.only:
            continue
        if not all((ROOT / f).exists() for f in files):
            print(f"{name:24} (model files missing)")
            continue
        inputs: tuple[str, str, str] = tuple(files)  # type: ignore[assignment]
        run_once(inputs)  # warm-up: writes .pyc, fills caches
        if tree is not None:
            run_once(inputs, tree)
        runs, base = [], []
        for _ in range(args.repeat):  # interleaved, so both see the same machine load
            runs.append(run_once(inputs))
            if tree is not None:
                base.append(run_once(inputs, tree))
        med, wall = _median_row(runs, stages)
        peak = max(r["peak_mb"] for r in runs)
        st = runs[0]["stats"]
        ratio = ""
        if base:
            assert str(tree) in base[0]["package"], base[0]["package"]  # really the baseline
            _, base_wall = _median_row(base, stages)
            ratio = f" {wall / base_wall:>8.2f}"
        print(
            f"{name:24} {st['states']:>8} {st['vertices']:>9} "
            + " ".join(f"{med[s]:>9.3f}" for s in stages)
            + f" {wall:>7.2f} {'<' + str(target):>7} {peak:>8.0f} "
            f"{runs[0]['bytes'] / 1e6:>8.2f}" + ratio + ("" if wall < target else "  MISSED")
        )
        if base:
            bmed, bwall = _median_row(base, stages)
            print(
                f"{'  baseline ' + args.baseline:24} {'':>8} {'':>9} "
                + " ".join(f"{bmed[s]:>9.3f}" for s in stages)
                + f" {bwall:>7.2f}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
