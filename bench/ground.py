"""Grounding throughput: states/s and peak memory at ~7k, ~80k and ~1M states.

Runs the vectorised explorer (:mod:`hrli.compiler.explore`) and, beside it in
the same process, the naive reference explorer (:mod:`hrli.compiler.reference`,
frozensets and the Cartesian product; capped in time) on

* the paper's 3×3 gridworld as a two-player game (6,799 states),
* Overcooked-AI's cramped room (``domains/overcooked``) as a two-player game
  (79,380 states; the authors' toolchain needs about 612 s, docs/architecture.md §9),
* blocks world with 7 blocks (65,990 states, 4-operator version),
* a generated counters domain: 6 counters with 10 values, one-hot encoded
  (10^6 states, increment/decrement actions).

Each instance is timed without tracing, then run again under ``tracemalloc``
for the peak memory (numpy's buffers included).  Usage::

    python bench/ground.py            # all three
    python bench/ground.py --quick    # skip the 1M-state instance
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hrli.compiler.ground import build_state_graph, explore_classical
from hrli.compiler.ownership import owner_of
from hrli.compiler.pddl import load_pddl, parse_domain, parse_problem
from hrli.compiler.reference import reference_explore
from hrli.compiler.task import load_task

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "domains" / "gridworld"

BLOCKS = """
(define (domain blocks)
  (:requirements :strips :typing)
  (:types block)
  (:predicates (on ?x ?y - block) (ontable ?x - block) (clear ?x - block)
               (handempty) (holding ?x - block))
  (:action pick-up :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
  (:action put-down :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
  (:action stack :parameters (?x ?y - block)
    :precondition (and (holding ?x) (clear ?y))
    :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
  (:action unstack :parameters (?x ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty))
                 (not (on ?x ?y)))))
"""

COUNTERS = """
(define (domain counters)
  (:requirements :strips :typing)
  (:types counter value)
  (:predicates (at ?c - counter ?v - value) (next ?v ?w - value))
  (:action inc :parameters (?c - counter ?v ?w - value)
    :precondition (and (at ?c ?v) (next ?v ?w))
    :effect (and (not (at ?c ?v)) (at ?c ?w)))
  (:action dec :parameters (?c - counter ?v ?w - value)
    :precondition (and (at ?c ?w) (next ?v ?w))
    :effect (and (not (at ?c ?w)) (at ?c ?v))))
"""


def blocks_problem(n: int) -> str:
    blocks = " ".join(f"b{i}" for i in range(n))
    init = " ".join(f"(ontable b{i}) (clear b{i})" for i in range(n))
    return (f"(define (problem blocks-{n}) (:domain blocks) (:objects {blocks} - block)"
            f" (:init (handempty) {init}) (:goal (and)))")


def counters_problem(counters: int, values: int) -> str:
    cs = " ".join(f"k{i}" for i in range(counters))
    vs = " ".join(f"v{j}" for j in range(values))
    init = " ".join(f"(at k{i} v0)" for i in range(counters))
    nxt = " ".join(f"(next v{j} v{j + 1})" for j in range(values - 1))
    return (f"(define (problem counters) (:domain counters)"
            f" (:objects {cs} - counter {vs} - value) (:init {init} {nxt}) (:goal (and)))")


def _peak(run: Callable[[], Any]) -> tuple[Any, float]:
    gc.collect()
    tracemalloc.start()
    try:
        out = run()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return out, peak / 2**20


def _timed(run: Callable[[], Any]) -> tuple[Any, float, float]:
    """Result, wall seconds and CPU seconds (on a shared machine they differ)."""
    gc.collect()
    start, cpu = time.perf_counter(), time.process_time()
    out = run()
    return out, time.perf_counter() - start, time.process_time() - cpu


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 1M-state instance")
    parser.add_argument("--reference-seconds", type=float, default=20.0,
                        help="time cap of each naive reference run")
    args = parser.parse_args(argv)

    gd, gp = load_pddl(str(GRID / "domain.pddl"), str(GRID / "problem.pddl"))
    gtask = load_task(str(GRID / "task.ltl"), gd, gp)
    bd = parse_domain(BLOCKS, "blocks.pddl")
    cd = parse_domain(COUNTERS, "counters.pddl")
    cases: list[tuple[str, Callable[[], Any], Callable[[], Any]]] = [
        ("gridworld 3x3 (game)",
         lambda: build_state_graph(gd, gp, gtask, progress=False),
         lambda: reference_explore(
             gd, gp, owner=lambda s, a: 0 if owner_of(gtask, s, a) == "robot" else 1,
             first=1, max_seconds=args.reference_seconds)),
    ]
    oc = ROOT / "domains" / "overcooked"
    if (oc / "problem.pddl").exists():
        od, op = load_pddl(str(oc / "domain.pddl"), str(oc / "problem.pddl"))
        otask = load_task(str(oc / "task-compatible.ltl"), od, op)
        cases.append(("overcooked cramped (game)",
                      lambda: build_state_graph(od, op, otask, progress=False),
                      lambda: reference_explore(
                          od, op,
                          owner=lambda s, a: 0 if owner_of(otask, s, a) == "robot" else 1,
                          first=0 if otask.first == "robot" else 1,
                          max_seconds=args.reference_seconds, max_states=10**7)))
    bp = parse_problem(blocks_problem(7), "blocks-7.pddl")
    cases.append(("blocks 7 (classical)",
                  lambda: explore_classical(bd, bp, progress=False),
                  lambda: reference_explore(bd, bp, max_seconds=args.reference_seconds,
                                            max_states=10**7)))
    if not args.quick:
        cp = parse_problem(counters_problem(6, 10), "counters.pddl")
        cases.append(("counters 10^6 (classical)",
                      lambda: explore_classical(cd, cp, progress=False,
                                                max_states=2_000_000),
                      lambda: reference_explore(cd, cp, max_seconds=args.reference_seconds,
                                                max_states=10**7)))

    header = (f"{'instance':<27}{'states':>10}{'edges':>11}{'wall s':>8}{'cpu s':>7}"
              f"{'states/s':>11}{'cpu st/s':>11}"
              f"{'peak MiB':>10}{'ref states/s':>14}{'ref peak MiB':>14}{'speed-up':>10}")
    print(header)
    print("-" * len(header))
    for name, fast, ref in cases:
        graph, seconds, cpu = _timed(fast)
        _, peak = _peak(fast)
        rate = graph.n_states / seconds
        rgraph, rseconds, _ = _timed(ref)
        rrate = rgraph.expanded / rseconds if rseconds > 0 else float("nan")
        _, rpeak = _peak(ref)
        mark = "" if rgraph.complete else "*"
        print(f"{name:<27}{graph.n_states:>10,}{graph.n_edges:>11,}{seconds:>8.2f}{cpu:>7.2f}"
              f"{rate:>11,.0f}{graph.n_states / cpu:>11,.0f}{peak:>10.1f}"
              f"{rrate:>13,.0f}{mark:1}{rpeak:>14.1f}"
              f"{rate / rrate:>9,.0f}x", flush=True)
    print("* reference stopped at its time cap; its rate is over the states it expanded")
    print("states/s is over wall time, cpu st/s over this process's CPU time (the two differ")
    print("when other jobs share the cores); peak MiB is tracemalloc's, numpy buffers included")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
