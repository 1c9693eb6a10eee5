"""``hrli overcooked generate|run`` and ``hrli experiment overcooked --layout``.

The commands that put an Overcooked-AI layout (a bundled name such as
``cramped_room`` or a ``.layout`` file) through the whole pipeline: the
layout becomes PDDL (hrli.domains.overcooked_ai), the driver compiles it,
and the bridge (hrli.envs.overcooked) plays the robot in Overcooked-AI's
simulator.  See docs/overcooked-ai.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hrli.domains import overcooked_ai as oa
from hrli.errors import HrliError

EXIT_OK = 0


def add_parsers(sub: Any) -> None:
    """Register ``hrli overcooked …`` on the CLI's subparsers."""
    p = sub.add_parser(
        "overcooked",
        help="Overcooked-AI layouts: generate PDDL, play the robot in the simulator",
        description="Turn an Overcooked-AI layout (a bundled name: "
        + ", ".join(oa.CLASSIC)
        + "; or a .layout file) into PDDL, or play a run in Overcooked-AI's simulator.",
    )
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")

    g = verbs.add_parser("generate", help="write domain, problem and Table I tasks of a layout")
    g.add_argument("layout", metavar="LAYOUT", help="a bundled layout name or a .layout file")
    g.add_argument("-o", "--out", metavar="DIR", help="directory (default: ./LAYOUT)")
    _abstraction_options(g)
    g.set_defaults(run=cmd_generate)

    r = verbs.add_parser("run", help="play one run in Overcooked-AI's simulator, draw it")
    r.add_argument("layout", metavar="LAYOUT", help="a bundled layout name or a .layout file")
    r.add_argument(
        "task",
        nargs="?",
        default="identical",
        metavar="TASK",
        help="a Table I scenario (identical, incompatible, compatible) or a task .ltl file",
    )
    r.add_argument("--moves", type=int, default=500, help="hrli moves, robot and human (500)")
    r.add_argument("--soups", type=int, help="stop after this many soups")
    r.add_argument("--alpha", type=float, default=0.05, help="feedback threshold α (0.05)")
    r.add_argument("--seed", type=int, default=0, help="seed of the robot's and human's choices")
    r.add_argument(
        "--human",
        choices=("template", "uniform"),
        default="template",
        help="cook 2: the simulated human of its own task (template, the default) "
        "or uniformly random moves",
    )
    r.add_argument("--comply", type=float, default=1.0, help="probability the human heeds")
    r.add_argument("--progress", type=float, default=0.0, help="robot's live-group bias")
    r.add_argument("--human-progress", type=float, default=0.0, help="human's live-group bias")
    r.add_argument("-o", "--picture", metavar="FILE", help="draw the run: FILE.gif or FILE.png")
    r.add_argument("--every", type=int, default=1, help="draw every K-th tick (1)")
    r.add_argument("--frames", type=int, help="at most N frames")
    _abstraction_options(r)
    r.set_defaults(run=cmd_run)


def _abstraction_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--counters", type=int, help="counters that hold items (default: automatic)")
    p.add_argument("--pots", type=int, help="pots in the model (default: automatic)")
    p.add_argument(
        "--budget",
        type=int,
        default=oa.STATE_BUDGET,
        help=f"estimated states the automatic choice stays within ({oa.STATE_BUDGET:,})",
    )


def model_of(args: argparse.Namespace) -> oa.Model:
    """The symbolic kitchen model of the layout the arguments name."""
    layout = oa.layout_from(args.layout)
    return oa.model(layout, counters=args.counters, pots=args.pots, budget=args.budget)


def layout_files(args: argparse.Namespace, workdir: str) -> tuple[oa.Model, Path]:
    """The layout's model and a directory holding its PDDL and tasks.

    A bundled layout with the default abstraction is read from the bundled
    files; anything else is generated into ``workdir``.
    """
    m = model_of(args)
    bundled = oa.layout_path(m.layout.name).parent
    default = args.counters is None and args.pots is None and args.budget == oa.STATE_BUDGET
    if m.layout.name in oa.CLASSIC and default and Path(args.layout).suffix != ".layout":
        return m, bundled
    dest = Path(workdir) / m.layout.name
    oa.write_domain(m, dest)
    return m, dest


def cmd_generate(args: argparse.Namespace) -> int:
    """``hrli overcooked generate``: write the PDDL domain, problem and Table I task files of a
    layout.
    """
    m = model_of(args)
    dest = Path(args.out or m.layout.name)
    written = oa.write_domain(m, dest)
    from hrli.fileio import write_text_atomic

    write_text_atomic(dest / "README.md", oa.readme_text(m))
    print(
        f"hrli: {m.layout.name}: {len(m.pots)} pot(s), {len(m.counters)} counter(s) kept, "
        f"about {m.estimated_states():,} states (estimate); wrote {len(written) + 1} files "
        f"into {dest}",
        file=sys.stderr,
    )
    return EXIT_OK


def task_path(directory: Path, task: str) -> Path:
    """The task file for ``task``: a Table I scenario name in ``directory``, or a path."""
    if task in oa.SCENARIOS:
        return directory / f"task-{task}.ltl"
    if os.path.exists(task):
        return Path(task)
    raise HrliError(
        f"{task}: neither a Table I scenario ({', '.join(oa.SCENARIOS)}) nor a task file"
    )


def compile_templates(directory: Path, task: Path, objective: str) -> Any:
    """Compile a layout directory's problem and ``task`` for ``objective``; loaded templates."""
    from hrli.driver import compile_files
    from hrli.runtime.controller import load

    result = compile_files(
        str(directory / "domain.pddl"), str(directory / "problem.pddl"), str(task),
        objective=objective,
    )
    return load(result.document(timings=False)), result.stats


def cmd_run(args: argparse.Namespace) -> int:
    """``hrli overcooked run``: play a layout's game through the Overcooked-AI bridge."""
    from hrli.envs.overcooked import OvercookedBridge, TemplateHuman, UniformHuman, render
    from hrli.runtime.controller import Controller

    if args.moves < 0:
        raise HrliError("--moves must be ≥ 0")
    with tempfile.TemporaryDirectory(prefix="hrli-overcooked-") as work:
        m, directory = layout_files(args, work)
        task = task_path(directory, args.task)
        start = time.perf_counter()
        robot_t, stats = compile_templates(directory, task, "robot")
        human: Any
        if args.human == "template":
            human_t, _ = compile_templates(directory, task, "human")
            human = TemplateHuman(human_t, seed=args.seed, comply=args.comply,
                                  progress=args.human_progress)
        else:
            human = UniformHuman(args.seed)
        compiled = time.perf_counter() - start
    ctrl = Controller(robot_t, alpha=args.alpha, seed=args.seed, progress=args.progress)
    bridge = OvercookedBridge(ctrl, m.layout.grid, human, params=m.layout.params,
                              record=args.picture is not None)
    start = time.perf_counter()
    run = bridge.run(args.moves, soups=args.soups)
    played = time.perf_counter() - start
    soups = ", ".join(f"{d.cook} {d.onions} onion{'s' if d.onions != 1 else ''}"
                      for d in run.deliveries) or "none"
    print(f"{m.layout.name}, {task.name}: {stats['states']:,} states, compiled in {compiled:.1f} s")
    # a difference at any tick raises StateMismatch, so a run that returns matched throughout
    print(f"moves {len(run.moves)}, simulator ticks {run.ticks}, "
          f"{run.checks} states read back, every one equal to hrli's")
    print(f"soups {len(run.deliveries)} ({soups}); reward {run.reward:g}; "
          f"feedback at {sum(1 for r in run.moves if r.feedback)} of "
          f"{sum(1 for r in run.moves if r.player == 'human')} human turns; {played:.1f} s")
    if args.picture is not None:
        hud = _hud(run)
        n = render(run.states, m.layout.grid, args.picture, hud=hud, every=args.every,
                   max_frames=args.frames)
        print(f"wrote {args.picture} ({n} frames)")
    return EXIT_OK


def _hud(run: Any) -> list[dict[str, Any]]:
    """The text above each frame: the tick, the soups served so far, the reward."""
    out = []
    served = 0
    reward = 0.0
    by_tick = {d.tick: d for d in run.deliveries}
    for tick in range(len(run.states)):
        if tick in by_tick:
            served += 1
            reward += by_tick[tick].reward
        out.append({"timestep": tick, "soups": served, "score": f"{reward:g}"})
    return out


def cmd_experiment_layout(args: argparse.Namespace) -> int:
    """``hrli experiment overcooked --layout NAME``: Section V's protocol in the simulator."""
    from hrli.driver import save_pair
    from hrli.envs.overcooked import EnvironmentRunner
    from hrli.runtime.experiment import EXPERIMENTS, Scenario, main_experiment

    if args.name != "overcooked":
        raise HrliError("--layout goes with 'hrli experiment overcooked'")
    ns = argparse.Namespace(layout=args.layout, counters=None, pots=None, budget=oa.STATE_BUDGET)
    out = Path(getattr(args, "out", None) or "results")
    m, directory = layout_files(ns, str(out / "generated"))
    directory = directory.resolve()
    scenarios = tuple(
        Scenario(
            s.name,
            str(directory / "domain.pddl"),
            str(directory / "problem.pddl"),
            str(directory / f"task-{s.name}.ltl"),
            soup=s.soup,
            description=s.description + f" ({m.layout.name}, in Overcooked-AI's simulator)",
        )
        for s in EXPERIMENTS["overcooked"]
    )
    kwargs: dict[str, Any] = {}
    for key in ("runs", "max_moves", "workers", "alphas", "seed", "window", "comply",
                "progress", "human_progress", "scenarios", "live_rule"):
        value = getattr(args, key, None)
        if value is not None:
            kwargs[key] = value
    runner = EnvironmentRunner(tuple(m.layout.grid), tuple(sorted(m.layout.params.items())))
    main_experiment(
        "overcooked", out, compile_fn=save_pair, root="/",
        table={"overcooked": scenarios}, runner=runner, **kwargs,
    )
    return EXIT_OK
