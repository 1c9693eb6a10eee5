"""``hrli dump --until STAGE``: run the pipeline up to one stage and show its artefact.

Every stage can be looked at on its own (docs/architecture.md §8, after Fast Downward's
per-stage ``__main__`` blocks): counts, then a readable sample, so that a
user can see where a model goes wrong without reading JSON.
"""

from __future__ import annotations

from typing import IO

import numpy as np

from hrli.driver import split_inputs
from hrli.errors import HrliError

STAGES = ("parse", "ground", "automaton", "product", "game")


def dump(paths: tuple[str, ...], until: str, out: IO[str], sample: int = 5) -> int:
    """Print the artefact of stage ``until`` for the given input files."""
    from hrli.compiler.pddl import load_pddl

    if until not in STAGES:
        raise HrliError(f"unknown stage {until!r}; choose one of {', '.join(STAGES)}")
    pddl, task_path = split_inputs(paths)
    domain, problem = load_pddl(*pddl)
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
    task = None
    if task_path is not None:
        from hrli.compiler.task import load_task, propositions

        task = load_task(task_path, domain, problem)
        props = [name for name, _ in propositions(task)]
        print(f"task {task_path}: first {task.first}; propositions {', '.join(props)}", file=out)
    if until == "parse":
        return 0

    from hrli.compiler.ground import build_state_graph, explore_classical

    graph = (
        build_state_graph(domain, problem, task, progress=False)
        if task is not None
        else explore_classical(domain, problem, progress=False)
    )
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

    from hrli.compiler.automaton import translate
    from hrli.compiler.task import propositions as props_of

    assert task.robot is not None  # load_task requires a robot formula
    aut = translate(task.robot, tuple(n for n, _ in props_of(task)))
    print(
        f"automaton: {aut.n_states} states over {', '.join(aut.propositions) or '(none)'}; "
        f"Spot input {aut.formula}",
        file=out,
    )
    for src, dst, pri, label, _ in aut.edges:
        print(f"  {src} --[{label}] priority {pri}--> {dst}", file=out)
    if until == "automaton":
        return 0

    from hrli.compiler.product import build_product

    prod = build_product(graph, aut, getattr(graph, "lose", None))
    game = prod.game
    print(
        f"product: {game.n} vertices, {game.m} edges, priorities "
        f"{sorted(set(np.unique(game.priority).tolist()))}",
        file=out,
    )
    for v in range(min(sample, game.n)):
        print(
            f"  vertex {v} = (state {int(prod.state[v])}, q{int(prod.automaton_state[v])}) "
            f"owner {'robot' if int(game.owner[v]) == 0 else 'human'} "
            f"priority {int(game.priority[v])}",
            file=out,
        )
    if until == "product":
        return 0

    from hrli.solver.templates import synthesize

    pair = synthesize(game)
    print(
        f"game: cooperative region {int(np.count_nonzero(pair.cooperative))} of {game.n}; "
        f"robot wins alone from {int(np.count_nonzero(pair.robot_wins))}",
        file=out,
    )
    for who, t in (("robot", pair.robot), ("human", pair.human)):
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
