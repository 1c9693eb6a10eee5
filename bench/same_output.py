"""Check: this tree writes byte-identical templates files to a baseline commit.

A change that only makes the solver faster must not change a single byte of
what it writes.  This script runs the same commands with a baseline revision
of hrli (unpacked with ``git archive``, as ``bench/scale.py`` does) and with
this tree, each into its own directory, and compares the files with ``cmp``:

* ``hrli compile --no-timings`` of the bundled gridworld and Overcooked models
  (every task of every kitchen), for the robot's and the human's objective;
* the 4×4 gridworld of ``bench/gridworld.py`` (JSON and binary), and with
  ``--large`` the 5×5 one (binary);
* ``hrli solve --no-timings`` of the stored games (``tests/data/games``,
  corner inputs included) and of seeded random games of ``bench/solve.py``
  (out-degree 2-4, priorities 0-7, and a few with sparse priorities up to 40).

    python bench/same_output.py [--baseline main] [--against REV] [--large] [--only SUBSTRING]

``--against REV`` compares with a second unpacked commit instead of this
tree (so the tree may change while the comparison runs).

Exit code 0 when every pair of files is identical (or both commands failed
with the same exit code and message), 1 otherwise.
"""

from __future__ import annotations

import argparse
import filecmp
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from gridworld import write_gridworld  # noqa: E402
from scale import ENV, Side  # noqa: E402

KITCHENS = ("overcooked", "cramped_room", "asymmetric_advantages", "coordination_ring",
            "forced_coordination", "counter_circuit")
TASKS = ("compatible", "identical", "incompatible")

_CLI = "import sys; from hrli.cli import main; sys.exit(main(sys.argv[1:]))"


def _random_games(into: Path) -> list[Path]:
    """Seeded random games in pgsolver format (written once, read by both sides)."""
    import numpy as np

    from hrli.solver.game import ParityGame
    from hrli.solver.pgsolver import write_pgsolver

    games = []
    for n, seed, top in ((300, 1, 8), (5_000, 2, 8), (70_000, 3, 8), (3_000, 4, 41),
                         (2_000, 5, 3), (50_000, 6, 2)):
        rng = np.random.default_rng(seed)
        degree = rng.integers(1, 5, size=n)
        sources = np.repeat(np.arange(n), degree)
        targets = rng.integers(0, n, size=len(sources))
        # A share of parallel edges and self-loops, as products have.
        targets[::7] = targets[np.maximum(np.arange(0, len(targets), 7) - 1, 0)]
        targets[::11] = sources[::11]
        game = ParityGame.from_edges(rng.integers(0, 2, size=n), rng.integers(0, top, size=n),
                                     sources, targets)
        path = into / f"random_{n}_{seed}_{top}.pg"
        path.write_text(write_pgsolver(game))
        games.append(path)
    return games


def cases(work: Path, large: bool) -> list[tuple[str, list[str]]]:
    """(output name, CLI arguments with ``{out}`` for the output path)."""
    out: list[tuple[str, list[str]]] = []
    for objective in ("robot", "human"):
        out.append((f"gridworld.{objective}.json",
                    ["compile", "gridworld", "--objective", objective]))
        for kitchen in KITCHENS:
            for task in TASKS:
                out.append((f"{kitchen}.{task}.{objective}.json",
                            ["compile", f"{kitchen}:{task}", "--objective", objective]))
    grids = [4, 5] if large else [4]
    for n in grids:
        files = [str(p) for p in write_gridworld(n, work / f"grid{n}")]
        if n == 4:
            out.append(("grid4.json", ["compile", *files]))
        out.append((f"grid{n}.bin", ["compile", *files, "--format", "binary"]))
    games = sorted((ROOT / "tests" / "data" / "games").rglob("*.pg"))
    games += sorted((ROOT / "tests" / "data" / "games").rglob("*.hoa"))
    for game in games + _random_games(work):
        out.append((f"{game.stem}.solve.json", ["solve", str(game)]))
    return out


def run_side(side: Side, cmds: list[tuple[str, list[str]]], into: Path) -> dict[str, str]:
    """Run every case; returns name → "exit code + stderr" (the file goes into ``into``)."""
    into.mkdir(parents=True)
    status = {}
    for name, args in cmds:
        target = into / name
        proc = subprocess.run(
            [sys.executable, "-c", _CLI, *args, "-o", str(target), "--no-timings", "-q"],
            env=side.env, capture_output=True, text=True, cwd=str(into),
        )
        status[name] = f"exit {proc.returncode}: {proc.stderr.strip()[-300:]}"
    return status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="main", help="git revision to compare with")
    parser.add_argument("--against", default=None, help="git revision instead of this tree")
    parser.add_argument("--large", action="store_true", help="also the 5x5 gridworld")
    parser.add_argument("--only", default="", help="run the cases whose name contains this")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hrli-same-") as tmp:
        work = Path(tmp)
        cmds = [c for c in cases(work, args.large) if args.only in c[0]]
        base = Side.unpack(args.baseline, work / "base", f"base {args.baseline}")
        if args.against:
            here = Side.unpack(args.against, work / "here", f"rev {args.against}")
        else:
            here = Side("this tree", None)
            here.env = dict(ENV)
        before = run_side(base, cmds, work / "out-base")
        after = run_side(here, cmds, work / "out-here")
        differ = 0
        for name, _ in cmds:
            a, b = work / "out-base" / name, work / "out-here" / name
            if a.exists() and b.exists():
                same = filecmp.cmp(a, b, shallow=False)
                what = "identical" if same else "DIFFERENT"
            elif not a.exists() and not b.exists():
                same = before[name] == after[name]
                what = f"no file on both sides ({after[name]})" if same else (
                    f"DIFFERENT failures: {before[name]} | {after[name]}")
            else:
                same = False
                what = f"file on one side only: {before[name]} | {after[name]}"
            differ += not same
            print(f"{name:55s} {what}")
        print(f"{len(cmds) - differ} of {len(cmds)} identical")
        return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
