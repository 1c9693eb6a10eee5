"""N×N instances of the paper's block-placing gridworld (``domains/gridworld``).

The domain file is the bundled one unchanged (each player still has three
blocks); only the problem (cells ``cRC``, horizontal and vertical
``neighbour`` facts) and the task grow with the grid.  The task keeps the
shape of ``domains/gridworld/task.ltl``: the robot wants ``G F (adj &
major)`` — no two occupied cells adjacent, at least four cells occupied (four
of the six blocks, as on the 3×3 grid) — and the human ``G F diag``, where
``diag`` is "one of the two full diagonals is occupied".  For ``n = 3`` the
files say exactly what the bundled ones say.

    python bench/gridworld.py 5 OUTDIR     # writes domain.pddl problem.pddl task.ltl
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "gridworld" / "domain.pddl"


def cell(r: int, c: int) -> str:
    return f"c{r}{c}" if max(r, c) < 10 else f"c{r}_{c}"


def problem_text(n: int) -> str:
    cells = [cell(r, c) for r in range(1, n + 1) for c in range(1, n + 1)]
    facts = []
    for r in range(1, n + 1):
        for c in range(1, n + 1):
            for dr, dc in ((0, 1), (1, 0)):
                if r + dr <= n and c + dc <= n:
                    a, b = cell(r, c), cell(r + dr, c + dc)
                    facts.append(f"(neighbour {a} {b}) (neighbour {b} {a})")
    init = "\n    ".join(facts)
    return (
        f"; The gridworld on an {n}x{n} grid, initially empty (bench/gridworld.py).\n"
        f"(define (problem gridworld-{n}x{n})\n"
        "  (:domain gridworld)\n"
        f"  (:objects {' '.join(cells)} - cell)\n"
        f"  (:init\n    {init})\n"
        "  (:goal (and)))\n"
    )


def task_text(n: int) -> str:
    main = " & ".join(f"occupied({cell(i, i)})" for i in range(1, n + 1))
    anti = " & ".join(f"occupied({cell(i, n + 1 - i)})" for i in range(1, n + 1))
    return (
        "players robot: place-blue remove-blue\n"
        "players human: place-red remove-red\n"
        "first human\n"
        "define occupied(c) := blue(c) | red(c)\n"
        "define adj   := forall a, b in cell: neighbour(a, b) -> !(occupied(a) & occupied(b))\n"
        f"define diag  := ({main}) | ({anti})\n"
        "define major := count c in cell: occupied(c) >= 4\n"
        "robot: G F (adj & major)\n"
        "human: G F diag\n"
    )


def write_gridworld(n: int, directory: str | Path) -> tuple[str, str, str]:
    """Write the three input files of the ``n``×``n`` gridworld; returns their paths."""
    if n < 2:
        raise ValueError("the grid needs at least 2×2 cells")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    domain, problem, task = out / "domain.pddl", out / "problem.pddl", out / "task.ltl"
    shutil.copyfile(DOMAIN, domain)
    problem.write_text(problem_text(n), encoding="utf-8")
    task.write_text(task_text(n), encoding="utf-8")
    return str(domain), str(problem), str(task)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit("usage: python bench/gridworld.py N OUTDIR")
    print(" ".join(write_gridworld(int(sys.argv[1]), sys.argv[2])))
