"""``hrli dump --until STAGE``: run the pipeline up to one stage and show its artefact.

Every stage can be looked at on its own (docs/architecture.md §8, after Fast Downward's
per-stage ``__main__`` blocks): counts, then a readable sample, so that a
user can see where a model goes wrong without reading JSON.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import IO

import numpy as np

from hrli.driver import STAGES as PIPELINE_STAGES
from hrli.driver import Compilation, CompileOptions, read_inputs
from hrli.errors import HrliError

#: the stages ``--until`` accepts: the pipeline's, with the solved game called "game"
STAGES = (*PIPELINE_STAGES[:-1], "game")


def dump(
    paths: Sequence[str],
    until: str,
    out: IO[str],
    sample: int = 5,
    *,
    options: CompileOptions | None = None,
    objective: str = "robot",
) -> int:
    """Print the artefact of stage ``until`` for the given input files.

    The stages run through :class:`hrli.driver.Compilation` with the same
    ``options`` (dead ends, state limit, LTL time limit, strictness) and
    ``objective`` as ``hrli compile``, so what is shown is what would be compiled.
    """
    if until not in STAGES:
        raise HrliError(f"unknown stage {until!r}; choose one of {', '.join(STAGES)}")
    inputs = read_inputs(paths)
    wants = (objective,) if inputs.task is not None and until not in ("parse", "ground") else ()
    with Compilation(inputs, options, objectives=wants) as run:
        return _dump(run, until, out, sample, objective)


def _dump(run: Compilation, until: str, out: IO[str], sample: int, objective: str) -> int:
    parsed = run.parse()
    domain, problem, task = parsed.domain, parsed.problem, parsed.task
    print(
        f"domain {domain.name}: {len(domain.types)} types, {len(domain.predicates)} predicates, "
        f"{len(domain.actions)} action schemas, {len(domain.derived)} derived predicates",
        file=out,
    )
    print(
        f"problem {problem.name}: {len(problem.objects)} objects, {len(problem.init)} initial "
        f"facts",
        file=out,
    )
    if task is not None and run.inputs.task is not None:
        print(
            f"task {run.inputs.task[0]}: first {task.first}; propositions "
            f"{', '.join(run.propositions)}",
            file=out,
        )
    if until == "parse":
        return 0

    graph = run.ground()
    print(
        f"state graph: {graph.n_states} states, {graph.n_edges} edges, "
        f"{len(graph.fluents)} fluents, {graph.dead_ends} dead ends",
        file=out,
    )
    for s in range(min(sample, graph.n_states)):
        print(f"  {graph.describe(s)}", file=out)
        for e in list(graph.out_edges(s))[:sample]:
            print(f"      {graph.edge_name(e)} → state {int(graph.targets[e])}", file=out)
    if until == "ground":
        return 0
    if task is None:
        raise HrliError(f"stage {until!r} needs a task file")

    aut = run.automaton(objective)
    print(
        f"automaton: {aut.n_states} states over {', '.join(aut.propositions) or '(none)'}; "
        f"Spot input {aut.formula} (the {objective}'s formula)",
        file=out,
    )
    for src, dst, pri, label, _ in aut.edges:
        print(f"  {src} --[{label}] priority {pri}--> {dst}", file=out)
    if until == "automaton":
        return 0

    prod, game = run.product(objective)
    print(
        f"product: {game.n} vertices, {game.m} edges, priorities "
        f"{sorted(set(np.unique(game.priority).tolist()))}",
        file=out,
    )
    # the solver's player 0 holds the objective; show owners as robot/human
    robot_owner = 0 if objective == "robot" else 1
    for v in range(min(sample, game.n)):
        print(
            f"  vertex {v} = (state {int(prod.state[v])}, q{int(prod.automaton_state[v])}) "
            f"owner {'robot' if int(game.owner[v]) == robot_owner else 'human'} "
            f"priority {int(game.priority[v])}",
            file=out,
        )
    if until == "product":
        return 0

    pair = run.solve(objective)
    print(
        f"game: cooperative region {int(np.count_nonzero(pair.cooperative))} of {game.n}; "
        f"the {objective} wins alone from {int(np.count_nonzero(pair.robot_wins))}",
        file=out,
    )
    # pair.robot is the objective's player's template (the solver's player 0)
    other = "human" if objective == "robot" else "robot"
    for who, t in ((objective, pair.robot), (other, pair.human)):
        print(
            f"  Π_{who[0]}: {len(t.unsafe)} unsafe, {len(t.co_live)} co-live, "
            f"{len(t.live_groups)} live groups",
            file=out,
        )
        for g in t.live_groups[:sample]:
            names = [graph.edge_name(int(prod.domain_edge[e])) for e in g.edges[:sample]]
            print(
                f"    live group (condition {g.condition}): {', '.join(names)}"
                + (" …" if len(g.edges) > sample else ""),
                file=out,
            )
    return 0
