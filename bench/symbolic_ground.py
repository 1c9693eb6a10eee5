"""Symbolic grounding of the N×N gridworld: stage times and BDD sizes.

For each grid (``bench/gridworld.py``'s files) one child process runs
relaxed reachability with the formula grounding, the symbolic domain (every
guard, update and label as a BDD), the transition relation (one BDD per
move) and forward reachability by partitioned image, and prints CPU seconds
per stage, the reachable states (checked against the closed form
Σ_{b,r≤3} n!/(b! r! (n−b−r)!), which depends on no engine), the BDD sizes of
the reachable set, the partitions and the labels, and peak RSS.

The baseline, in the same run on grids up to ``--baseline-max``, grounds
with counting quantifiers expanded assignment by assignment (the supply
rule's n³) instead of as thresholds; ``--order name`` measures the BDD
variable order against the object order.  Usage::

    python bench/symbolic_ground.py                      # 8×8 and 10×10, baseline at 8×8
    python bench/symbolic_ground.py --sizes 6 8 --baseline-max 6
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bdd_packages import closed_form  # noqa: E402 - the same closed form, one place
from gridworld import write_gridworld  # noqa: E402


def child(n_side: int, order: str, expand: bool) -> dict[str, Any]:
    from hrli.compiler.ground_formula import Instantiator
    from hrli.compiler.pddl import load_pddl
    from hrli.compiler.reachability import ground
    from hrli.compiler.symbolic_ground import build_symbolic_domain, image_parts, reachable_states
    from hrli.compiler.task import load_task

    Instantiator.count_thresholds = not expand
    with tempfile.TemporaryDirectory() as tmp:
        dom, prob, task_file = write_gridworld(n_side, tmp)
        domain, problem = load_pddl(dom, prob)
        task = load_task(task_file, domain, problem)
    cpu = [time.process_time()]

    def lap() -> float:
        cpu.append(time.process_time())
        return round(cpu[-1] - cpu[-2], 2)

    gt = ground(domain, problem, progress=False)
    t_ground = lap()
    sd = build_symbolic_domain(domain, problem, task, grounded=gt, order=order)
    t_domain = lap()
    b = sd.bdd
    parts = image_parts(sd)
    t_relation = lap()
    reached = reachable_states(sd, parts)
    t_reach = lap()
    sizes = [b.node_count(rel) for rel, _, _ in parts]
    return {
        "grid": n_side, "order": order, "expand": expand,
        "ground_actions": len(gt.actions), "formula_nodes": len(gt.formulas.kind),
        "ground": t_ground, "domain": t_domain, "relation": t_relation, "reach": t_reach,
        "states": b.count(reached, b.cube(sd.variables)),
        "reached_nodes": b.node_count(reached),
        "partition_max": max(sizes), "partition_median": statistics.median(sizes),
        "partition_total": sum(sizes),
        "labels": {name: b.node_count(u) for name, u in zip(sd.propositions, sd.labels,
                                                             strict=True)},
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[8, 10])
    parser.add_argument("--baseline-max", type=int, default=8,
                        help="largest N grounded with counting quantifiers expanded too")
    parser.add_argument("--order", default="object", choices=("object", "name"))
    parser.add_argument("--timeout", type=float, default=1800.0)
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        n_side, order, expand = int(args.child[0]), args.child[1], args.child[2] == "expand"
        print(json.dumps(child(n_side, order, expand)))
        return 0
    print("| grid | grounding | ground actions | formula nodes | ground s | domain s "
          "| relation s | reach s | states (closed form) | reached BDD | partitions max / "
          "median / total | labels | peak MB | baseline / threshold (ground + domain) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n_side in args.sizes:
        rows: dict[str, dict[str, Any]] = {}
        for mode in ("expand", "threshold"):
            if mode == "expand" and n_side > args.baseline_max:
                continue
            cmd = [sys.executable, __file__, "--child", str(n_side), args.order, mode]
            try:
                out = subprocess.run(cmd, capture_output=True, text=True,
                                     timeout=args.timeout, check=True)
            except subprocess.TimeoutExpired:
                print(f"| {n_side}×{n_side} | {mode} | timeout after {args.timeout:.0f} s "
                      "| | | | | | | | | | | |", flush=True)
                continue
            r = json.loads(out.stdout)
            rows[mode] = r
            ok = "✓" if r["states"] == closed_form(n_side) else "✗"
            ratio = ""
            if mode == "threshold" and "expand" in rows:
                e = rows["expand"]
                seconds = max(r["ground"] + r["domain"], 0.01)
                ratio = f"{(e['ground'] + e['domain']) / seconds:.0f}×"
                if e["ground_actions"] != r["ground_actions"] or e["states"] != r["states"]:
                    ratio += " (COUNTS DIFFER)"
            labels = " ".join(f"{k} {v:,}" for k, v in r["labels"].items())
            print(f"| {n_side}×{n_side} | {mode} ({r['order']}) | {r['ground_actions']} | "
                  f"{r['formula_nodes']:,} | {r['ground']} | {r['domain']} | {r['relation']} | "
                  f"{r['reach']} | {r['states']:,} {ok} | {r['reached_nodes']:,} | "
                  f"{r['partition_max']:,} / {r['partition_median']:,} / "
                  f"{r['partition_total']:,} | {labels} | {r['peak_rss_mb']} | {ratio} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
