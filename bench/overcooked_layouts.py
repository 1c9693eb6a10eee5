"""Benchmark: every bundled Overcooked-AI layout through ``hrli compile`` and ``hrli verify``.

Each layout's three Table I tasks are compiled in a fresh process (peak RSS
is that compile's alone, read with ``os.wait4``), then the templates file is
verified; then one run of 500 moves (the incompatible recipes, both cooks
goal-directed) is played in Overcooked-AI's simulator with every tick read
back (``hrli overcooked run``; needs hrli[overcooked]; ``--no-run`` skips
it).  The baseline, measured in the same run, is the hand-written
cramped room (``domains/overcooked``, identical recipes); every row prints
its compile time and peak memory as a ratio to it.  The paper reports one
kitchen of about 68,000 states compiled in about 3 minutes.

    python bench/overcooked_layouts.py [--only cramped_room] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
HRLI = [sys.executable, "-m", "hrli"]
LAYOUTS = (
    "cramped_room",
    "asymmetric_advantages",
    "coordination_ring",
    "forced_coordination",
    "counter_circuit",
)
SCENARIOS = ("identical", "incompatible", "compatible")


def measured(cmd: list[str]) -> tuple[int, float, float, str]:
    """(exit code, wall seconds, peak RSS in MB, stdout+stderr) of one child process."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=ROOT)
    assert proc.stdout is not None
    out = proc.stdout.read().decode()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.stdout.close()
    return os.waitstatus_to_exitcode(status), wall, usage.ru_maxrss / 1024, out


def one(name: str, files: list[str], work: Path) -> dict[str, Any]:
    target = work / f"{name}.json"
    code, wall, mem, out = measured([*HRLI, "compile", *files, "-o", str(target), "--stats",
                                     "--no-timings"])
    if code != 0:
        raise SystemExit(f"{name}: hrli compile failed ({code}):\n{out}")
    stats = json.loads(next(line for line in out.splitlines() if line.startswith("{")))
    vcode, vwall, vmem, vout = measured([*HRLI, "verify", str(target)])
    row = {
        "name": name,
        "states": stats["states"],
        "vertices": stats["vertices"],
        "edges": stats["edges"],
        "cooperative": stats["cooperative_vertices"],
        "compile_s": round(wall, 2),
        "peak_mb": round(mem),
        "templates_mb": round(target.stat().st_size / 2**20, 1),
        "verify": "ok" if vcode == 0 else f"FAILED ({vcode})",
        "verify_s": round(vwall, 2),
        "verify_peak_mb": round(vmem),
    }
    target.unlink()
    if vcode != 0:
        print(vout, file=sys.stderr)
    return row


def simulator_run(layout: str) -> str:
    """500 moves in Overcooked-AI's simulator; "ok (N ticks, K soups)" when every tick matched."""
    code, wall, _, out = measured([*HRLI, "overcooked", "run", layout, "incompatible",
                                   "--moves", "500", "--progress", "0.9",
                                   "--human-progress", "0.9", "--seed", "1"])
    if code != 0:
        print(out, file=sys.stderr)
        return f"FAILED ({code})"
    ticks = next(line for line in out.splitlines() if line.startswith("moves "))
    soups = next(line for line in out.splitlines() if line.startswith("soups "))
    return (f"ok: {ticks.split(',')[1].strip()}, {soups.split(' (')[0]}, "
            f"{wall:.1f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", action="append", choices=LAYOUTS, help="layouts (repeatable)")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    ap.add_argument("--no-run", action="store_true", help="skip the 500-move simulator runs")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="hrli-bench-") as tmp:
        work = Path(tmp)
        base = one("hand-written cramped room (baseline)", [
            "domains/overcooked/domain.pddl", "domains/overcooked/problem.pddl",
            "domains/overcooked/task-identical.ltl"], work)
        rows.append(base)
        for layout in args.only or LAYOUTS:
            for scenario in SCENARIOS:
                rows.append(one(f"{layout}:{scenario}", [f"{layout}:{scenario}"], work))
            if not args.no_run:
                rows[-2]["run"] = simulator_run(layout)
    head = ("layout:task", "states", "edges", "compile s", "× base", "peak MB", "× base",
            "templates MB", "verify", "verify s")
    print(" | ".join(head))
    for r in rows:
        print(" | ".join(str(x) for x in (
            r["name"], f"{r['states']:,}", f"{r['edges']:,}", r["compile_s"],
            f"{r['compile_s'] / base['compile_s']:.2f}", r["peak_mb"],
            f"{r['peak_mb'] / base['peak_mb']:.2f}", r["templates_mb"], r["verify"],
            r["verify_s"])))
    for r in rows:
        if "run" in r:
            print(f"{r['name'].split(':')[0]}: 500 moves in the simulator: {r['run']}")
    print("paper: one kitchen, about 68,000 states, about 3 minutes")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    ok = all(r["verify"] == "ok" and r.get("run", "ok").startswith("ok") for r in rows)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
