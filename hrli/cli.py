"""The ``hrli`` command line: argument parsing only; the work is in the stages.

Exit codes (tested in ``tests/test_cli.py``): 0 success, 1 a negative answer
(the task cannot be met even with a cooperative human; a verification
failed), 2 a user error (bad input, bad option, a resource limit reached),
3 an internal error (a bug in hrli: one line asks for a report, ``--debug``
shows the traceback), 130 interrupted (SIGINT), 128 + N terminated by signal
N (SIGTERM, SIGHUP).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hrli import __version__, progress
from hrli.errors import HrliError

if TYPE_CHECKING:
    from hrli.driver import Compilation, CompileOptions, CompileResult
    from hrli.runtime.templates import Templates
    from hrli.symbolic_result import SymbolicCompileResult

EXIT_OK, EXIT_NEGATIVE, EXIT_USAGE, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` after an option's help, unless the help already says it.

    Flags (default False) and options without a default (None) show nothing:
    "default: None" would tell a reader nothing.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            "default" in text
            or action.default in (None, False, argparse.SUPPRESS)
            or not action.option_strings
            or action.default == []
        ):
            return text
        return text + " (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """argparse exits 2 on usage errors, which is our user-error code already."""


def _compile_arguments(p: argparse.ArgumentParser, *, dump: bool = False) -> None:
    """The flags of ``hrli compile``; ``hrli dump`` takes the files and every pipeline option."""
    p.add_argument(
        "files",
        nargs="+",
        metavar="FILE",
        help="domain.pddl and problem.pddl (or one file with both), then task.ltl; or a "
        "bundled domain name DOMAIN[:TASK][@PROBLEM] (see 'hrli examples --list')",
    )
    _pipeline_arguments(p)
    if dump:
        return
    p.add_argument(
        "-o",
        "--output",
        metavar="JSON",
        help="templates file to write (default: <task>.templates.json; '-' = stdout)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="only parse and validate the inputs; print a one-line summary",
    )
    p.add_argument(
        "--stats",
        action="store_true",
        help="print statistics as JSON on stdout (without a task file: explore the "
        "classical one-player state space)",
    )
    p.add_argument(
        "--format",
        choices=("auto", "json", "binary"),
        default="auto",
        help="templates encoding (default auto: binary for a .bin output name, JSON "
        "otherwise; without -o, binary beyond 2,000,000 edges)",
    )
    p.add_argument("--hoa", metavar="FILE", help="also write the game in HOA format")
    p.add_argument("--pg", metavar="FILE", help="also write the game in pgsolver format")
    p.add_argument(
        "--no-timings",
        action="store_true",
        help="leave timings out of the JSON (byte-identical output across runs)",
    )
    p.add_argument(
        "-q", "--quiet", action="store_true", help="no summary or progress on stderr"
    )


def _pipeline_arguments(p: argparse.ArgumentParser, *, objective: bool = True) -> None:
    """The options of every pipeline stage (hrli.driver.CompileOptions).

    ``hrli compile`` and ``hrli dump`` choose the objective; ``simulate``,
    ``play`` and ``experiment`` compile both.
    """
    p.add_argument(
        "--dead-end",
        choices=("wait", "error", "lose"),
        default="wait",
        help="what a player with no applicable action does (default: wait)",
    )
    p.add_argument(
        "--backend",
        choices=("explicit", "symbolic", "auto"),
        default="explicit",
        help="explicit state arrays, BDDs (symbolic), or auto: symbolic when the explicit "
        "engine would not fit in memory (docs/symbolic.md; default: explicit)",
    )
    p.add_argument(
        "--max-states",
        type=int,
        default=5_000_000,
        metavar="N",
        help="stop exploring after N states (default: 5,000,000)",
    )
    p.add_argument(
        "--max-memory",
        type=float,
        metavar="GIB",
        help="memory the explicit stages may use, checked against each stage's estimate "
        "before it starts (default: the memory available now)",
    )
    p.add_argument(
        "--max-ground",
        type=_positive_int,
        default=None,
        metavar="N",
        help="stop grounding a quantifier or schema that expands over more than N "
        "assignments (default: 1,000,000; all of grounding: 20 N)",
    )
    p.add_argument(
        "--ltl-timeout",
        type=_positive_seconds,
        default=60.0,
        metavar="SECONDS",
        help="time limit for Spot's LTL translation (default: 60)",
    )
    if objective:
        p.add_argument(
            "--objective",
            choices=("robot", "human"),
            default="robot",
            help="whose LTL formula to compile (human: roles swapped, for the simulated human)",
        )
    p.add_argument(
        "--strict",
        action="store_true",
        help="PDDL sloppiness (a missing requirement, …) is an error, not a warning",
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``hrli`` argument parser: one subcommand per stage or use (compile, solve, verify, dump,
    simulate, play, …).
    """
    parser = _Parser(
        prog="hrli",
        description="hrli: PDDL + LTL task → parity game → permissive strategy "
        "templates (Π_r, Π_h).",
    )
    parser.add_argument("--version", action="version", version=f"hrli {__version__}")
    parser.add_argument(
        "--debug",
        action="store_true",
        help="on an internal error, print the full traceback",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser(
        "compile",
        help="PDDL + task → parity game → template pair (JSON)",
        description="Compile a PDDL domain and an LTL task into the permissive "
        "template pair (Π_r, Π_h).",
    )
    _compile_arguments(p)
    p.set_defaults(run=cmd_compile)

    p = sub.add_parser(
        "solve",
        help="solve a pgsolver or HOA game; write templates JSON",
        description="Synthesise the template pair for a parity game given in "
        "pgsolver (max-even, owner 0 = robot, vertex 0 initial) or "
        "HOA (spot-state-player 1 = robot) format.",
    )
    p.add_argument("game", metavar="GAME",
                   help="a parity game in pgsolver or HOA format ('-': stdin)")
    p.add_argument("-o", "--output", metavar="JSON", help="output file (default: stdout)")
    p.add_argument("--format", choices=("auto", "pg", "hoa"), default="auto",
                   help="the game's format (auto: HOA if it starts with 'HOA:')")
    _solver_argument(p)
    p.add_argument(
        "--output-format",
        choices=("auto", "json", "binary"),
        default="auto",
        help="templates encoding (default auto: binary for a .bin output name)",
    )
    p.add_argument(
        "--dead-end",
        choices=("error", "lose"),
        default="error",
        help="a vertex without successors: report it (error), or let its owner lose",
    )
    p.add_argument("--no-timings", action="store_true",
                   help="leave timings out of the JSON (byte-identical output across runs)")
    p.set_defaults(run=cmd_solve)

    p = sub.add_parser(
        "verify",
        help="check a templates JSON file independently of the solver",
        description="Check the guarantees of Prop. 2 on the game stored in the file, "
        "sharing no code with the solver: ownership of every template constraint, the "
        "cooperative region W, closure of W, (i) every winning play in W complies with the "
        "assumption, (ii) every play in W that complies with both templates wins, (iii) every "
        "vertex of the strategy's owner in W keeps an edge neither unsafe nor co-live, (iv) "
        "every other vertex in W keeps an edge that is not unsafe, and the status fields "
        "(docs/verifier.md). Prints a lasso counterexample on failure (exit 1).",
    )
    p.add_argument("templates", metavar="JSON",
                   help="a templates file written by hrli compile or hrli solve ('-': stdin)")
    p.set_defaults(run=cmd_verify)

    p = sub.add_parser(
        "dump",
        help="run the pipeline up to one stage and print its artefact",
        description="Show counts and a readable sample of one stage's output.",
    )
    _compile_arguments(p, dump=True)
    p.add_argument(
        "--until", choices=("parse", "ground", "automaton", "product", "game"), default="ground",
        help="the last stage to run"
    )
    p.add_argument("--sample", type=int, default=5, help="how many items of each kind to show")
    p.set_defaults(run=cmd_dump)

    p = sub.add_parser(
        "simulate",
        help="run one robot-human interaction and print its trace",
        description="Play one interaction of the adaptive robot (Π_r, feedback at threshold "
        "α) with a simulated human who follows its own templates (its task compiled with roles "
        "swapped) and heeds feedback with probability --comply; print every move, the "
        "feedback given and a summary (docs/runtime.md). Takes PDDL domain, problem and task "
        "(or a bundled name), or one or two compiled templates files (the robot's, then the "
        "human's).",
    )
    _compile_arguments_simulate(p)
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser(
        "play",
        help="play the human side in the browser against the robot",
        description="Start a local web page where a person plays the human "
        "and the adaptive robot answers, with feedback on screen.",
    )
    p.add_argument(
        "files",
        nargs="*",
        metavar="FILE",
        help="domain.pddl problem.pddl task.ltl (omit with --templates)",
    )
    _pipeline_arguments(p, objective=False)
    p.add_argument("--templates", metavar="JSON", help="play a compiled templates file")
    p.add_argument(
        "--human-templates",
        metavar="JSON",
        help="the human's own templates (objective human), for its progress panel",
    )
    p.add_argument("--port", type=int, default=8765, help="the page's TCP port")
    p.add_argument("--host", default="127.0.0.1",
                   help="the address to listen on (0.0.0.0: every interface)")
    p.add_argument(
        "--allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="another name the page may be reached by (the Host header is always checked; "
        "with --host 0.0.0.0 this machine's names are allowed)",
    )
    p.add_argument("--no-browser", action="store_true", help="do not open a browser window")
    p.add_argument("--log", metavar="DIR", help="write one JSON-lines log per game here")
    p.add_argument("--participant", metavar="ID", help="a participant id written into the logs")
    p.add_argument("--seed", type=int, default=0, help="seed of the robot's choices")
    p.add_argument("--alpha", type=float, default=0.05,
                   help="feedback threshold α (changeable on the page)")
    p.add_argument("--robot-delay", type=_delay_seconds, default=0.6, metavar="SECONDS",
                   help="pause before the robot's move, so a person can follow it")
    p.set_defaults(run=cmd_play)

    p = sub.add_parser(
        "replay",
        help="re-run a logged session and check it replays faithfully",
        description="Recompute every field of a log written by simulate --log, experiment "
        "--events or play, with a fresh controller, and report every disagreement (exit 1). "
        "The summary printed is the recomputed one.",
    )
    p.add_argument("log", metavar="LOG", help="an hrli-events log (JSON lines)")
    p.add_argument(
        "--templates",
        metavar="JSON",
        help="the robot's templates file (default: the one the log names, beside the log; "
        "its SHA-256 must match the log's)",
    )
    p.add_argument(
        "--human-templates",
        metavar="JSON",
        help="the human's templates file, to check the human's goal (default: as the log names)",
    )
    p.add_argument("--plot", metavar="PNG", help="also draw the session like the Fig. 3 panels")
    p.set_defaults(run=cmd_replay)

    p = sub.add_parser(
        "experiment",
        help="reproduce the paper's experiments (CSV + figures)",
        description="Section V of the paper: for each scenario, each feedback threshold α and "
        "each run, one interaction between the adaptive robot and a simulated human, with two "
        "baselines (a non-adaptive robot, a robot without feedback). Writes runs.csv (appended "
        "run by run: Ctrl-C keeps every finished run, --resume plays the rest), series.csv, "
        "summary.csv, timeseries.csv and figures (mean over runs, band ± 1 sd). "
        "Two regimes (docs/experiments.md): --preset paper, the protocol as the paper states "
        "it, where robot and human pick uniformly among their template-allowed actions (the "
        "Overcooked cooks then deliver about 2 soups in 500 moves); and --preset "
        "goal-directed (--progress 0.9 --human-progress 0.9), where each agent, at a source of "
        "its own template's live groups, takes one of their edges with probability 0.9 and "
        "otherwise any allowed action, which delivers the paper's 10 soups.",
        epilog="Settings not given come from the preset (default: paper), or with --resume "
        "from the interrupted experiment's experiment.json.",
    )
    p.add_argument("name", choices=("gridworld", "overcooked"), help="which experiment")
    _pipeline_arguments(p, objective=False)
    p.add_argument("--out", default="results", metavar="DIR",
                   help="where to write the results (default: results)")
    p.add_argument(
        "--preset",
        choices=sorted(PRESET_NAMES),
        help="a protocol: paper (α 0.00–0.10, 10 runs, 500 moves or 10 soups, uniform "
        "agents) or goal-directed (the same with --progress 0.9 --human-progress 0.9); "
        "options given beside it win (default: paper)",
    )
    p.add_argument("--resume", action="store_true",
                   help="finish the interrupted experiment in --out: play only the runs "
                   "runs.csv does not have, with its recorded settings")
    p.add_argument("--runs", type=int, metavar="N", help="runs per scenario, variant and α "
                   "(default: 10)")
    p.add_argument("--max-moves", type=int, metavar="N",
                   help="stop a run after N moves, robot's and human's together (default: 500)")
    p.add_argument("--soups", type=int, metavar="N",
                   help="overcooked: stop a run after N delivered soups (default: 10)")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="processes that play runs; never capped (default: the cores this process may "
        "use)",
    )
    p.add_argument(
        "--alphas",
        type=_alphas,
        metavar="A,B,...",
        help="feedback thresholds (default: 0.00,0.01,...,0.10)",
    )
    p.add_argument(
        "--scenarios",
        type=lambda t: t.split(","),
        metavar="NAME,...",
        help="only these scenarios (overcooked: identical,incompatible,compatible; "
        "default: all)",
    )
    p.add_argument("--seed", type=int, help="base of the per-run seeds (default: 0)")
    p.add_argument("--window", type=int, metavar="N",
                   help="violation-frequency window in human moves (default: 100)")
    p.add_argument("--comply", type=float, metavar="P",
                   help="probability the human heeds feedback (default: 1.0)")
    p.add_argument(
        "--progress",
        type=float,
        metavar="P",
        help="the robot's bias towards its own live-group edges: 0 = uniform, the paper's "
        "mechanism; 0.9 = goal-directed (default: 0)",
    )
    p.add_argument(
        "--human-progress",
        type=float,
        metavar="P",
        help="the simulated human's bias towards its own live-group edges (default: 0)",
    )
    p.add_argument(
        "--live-rule",
        choices=("every-skip", "repeat-skip", "lasso", "progress"),
        help="when skipping a live group counts as a violation (docs/runtime.md; "
        "default: every-skip, the paper's reading)",
    )
    p.add_argument("--events", action="store_true",
                   help="also write each run's per-move event log to DIR/events/ (with the "
                   "templates in DIR/compiled/; large: ≈ 25 MB per Overcooked scenario)")
    p.add_argument(
        "--domains",
        metavar="DIR",
        help="read the scenario files from DIR, a copy made with 'hrli examples DIR' "
        "(default: the bundled domains)",
    )
    p.add_argument(
        "--layout",
        metavar="LAYOUT",
        help="overcooked: play the scenarios on this Overcooked-AI layout (a bundled name or "
        "a .layout file) in Overcooked-AI's simulator (docs/overcooked-ai.md)",
    )
    p.set_defaults(run=cmd_experiment)

    p = sub.add_parser(
        "ros",
        help="run the adaptive robot as the ROS 2 node hrli_robot",
        description="Start the ROS 2 node hrli_robot on a robot's templates file: it reads "
        "the human's moves on hrli/human_action and publishes hrli/robot_action, "
        "hrli/feedback and hrli/state (docs/runtime.md, 'ROS 2'). Needs the 'ros' extra.",
    )
    p.add_argument("templates", metavar="TEMPLATES", help="the robot's templates file")
    p.add_argument("--alpha", type=float, default=0.05,
                   help="feedback threshold in [0, 1] (ROS parameter 'alpha')")
    p.add_argument("--seed", type=int, help="seed of the robot's choices (ROS parameter 'seed')")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=None,
                   metavar="ARG", help="the rest are ROS's own arguments, e.g. "
                   "--ros-args -r __ns:=/arm (a namespace for every topic)")
    p.set_defaults(run=cmd_ros)

    from hrli.overcooked_cli import add_parsers as add_overcooked_parsers

    add_overcooked_parsers(sub)

    p = sub.add_parser(
        "examples",
        help="copy the bundled domains into a directory, for editing",
        description="Copy every bundled domain (PDDL domain, problems, tasks) into "
        "DIR/<name>/. The copy is used like the original: 'hrli compile DIR/gridworld'.",
    )
    p.add_argument("dir", nargs="?", metavar="DIR", help="where to copy the domains")
    p.add_argument("--list", action="store_true", help="list the bundled names instead")
    p.add_argument("--force", action="store_true", help="overwrite files that differ")
    p.add_argument(
        "-q", "--quiet", action="store_true", help="no summary or progress on stderr"
    )
    p.set_defaults(run=cmd_examples)
    for command in sub.choices.values():
        _display_arguments(command)
    _help_with_defaults(parser)
    return parser


def _help_with_defaults(parser: argparse.ArgumentParser) -> None:
    """Every (sub)command's help shows the defaults (:class:`_Help`)."""
    parser.formatter_class = _Help
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for command in action.choices.values():
                _help_with_defaults(command)


def _display_arguments(p: argparse.ArgumentParser) -> None:
    """``-q`` and ``--show-progress`` on every subcommand (hrli.progress)."""
    if "-q" not in p._option_string_actions:
        p.add_argument(
            "-q", "--quiet", action="store_true", help="no summary or progress on stderr"
        )
    p.add_argument(
        "--show-progress",
        action="store_true",
        help="show progress on stderr even when it is not a terminal (by default progress "
        "is shown on a terminal only; off with -q)",
    )


def _compile_arguments_simulate(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="domain.pddl problem.pddl task.ltl, or the robot's (and the human's) "
                   "templates JSON")
    _pipeline_arguments(p, objective=False)
    p.add_argument("--alpha", type=float, default=0.05,
                   help="feedback threshold α: the robot asks for compliance once the human's "
                   "violation frequency exceeds it")
    p.add_argument("--seed", type=int, default=0, help="seed of robot's and human's choices")
    p.add_argument("--comply", type=float, default=1.0,
                   help="probability the simulated human heeds feedback")
    p.add_argument("--max-moves", type=int, default=200,
                   help="stop after this many moves (robot's and human's together)")
    p.add_argument("--non-adaptive", action="store_true",
                   help="the robot follows one fixed strategy drawn from Π_r")
    p.add_argument("--no-feedback", action="store_true", help="the robot never gives feedback")
    p.add_argument("--log", metavar="JSONL",
                   help="write the per-move event log here (for hrli replay)")
    p.add_argument("--window", type=int,
                   help="violation-frequency window in human moves (default: 100)")
    p.add_argument("--progress", type=float,
                   help="robot's bias towards its live-group edges (default: 0, uniform)")
    p.add_argument("--human-progress", type=float,
                   help="human's bias towards its live groups (default: 0, uniform)")


# ---------------------------------------------------------------------------


def _warn(warning: object) -> None:
    print(f"hrli: {warning}", file=sys.stderr)


def _say(args: argparse.Namespace, text: str) -> None:
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr)


def _symbolic_summary(args: argparse.Namespace, result: SymbolicCompileResult,
                      stem: str | None, task_path: str) -> int:
    """Write the symbolic templates file (docs/symbolic.md) and print the verdict."""
    from hrli.fileio import write_bytes_atomic

    if args.hoa or args.pg:
        raise HrliError("the symbolic backend writes no HOA or pgsolver game (it has no "
                        "explicit vertices); drop --hoa/--pg, or use --backend explicit")
    start = time.perf_counter()
    out = args.output or ((stem or Path(task_path).stem) + ".templates.bdd")
    write_bytes_atomic(out, result.to_bytes())
    result.timings["export"] = time.perf_counter() - start
    stats = result.stats
    if args.stats:
        print(json.dumps({**stats, "backend": "symbolic",
                          "seconds": {k: round(v, 4) for k, v in result.timings.items()}},
                         sort_keys=True))
    win = result.initial_cooperative
    alone = result.initial_robot_wins
    _say(
        args,
        f"hrli (symbolic): {stats['states']} states, {stats['automaton_states']} automaton "
        f"states, {stats['vertices']} vertices, {stats['edges']} edges; "
        f"{'cooperative win' if win else 'NOT winnable even with a cooperative human'}"
        f"{f'; the {args.objective} also wins alone' if alone else ''}"
        f"; {sum(result.timings.values()):.2f} s" + ("" if out == "-" else f" → {out}"),
    )
    return EXIT_OK if win else EXIT_NEGATIVE


def _compile_options(args: argparse.Namespace) -> CompileOptions:
    """The driver's options from the compile flags (commands without a flag get its default)."""
    from hrli.driver import CompileOptions

    return CompileOptions(
        dead_end=getattr(args, "dead_end", "wait"),
        max_states=getattr(args, "max_states", 5_000_000),
        ltl_timeout=getattr(args, "ltl_timeout", 60.0),
        strict=getattr(args, "strict", False),
        max_ground=getattr(args, "max_ground", None),
        max_memory=getattr(args, "max_memory", None),
        progress=None,  # hrli.progress's mode, set from -q / --show-progress
        on_warning=_warn,
        backend=getattr(args, "backend", "explicit"),
    )


def cmd_compile(args: argparse.Namespace) -> int:
    """``hrli compile``: run the pipeline and write the templates file (and
    ``--pg``/``--hoa``/``--stats``).
    """
    from hrli.driver import Compilation, read_inputs

    stem = _name_stem(args.files)
    inputs = read_inputs(_inputs(args.files))
    options = _compile_options(args)
    if args.check:
        return _check(Compilation(inputs, options, objectives=()))
    if inputs.task is None:
        if not args.stats:
            raise HrliError("no task file given: add task.ltl, or use --check / --stats")
        return _classical_stats(Compilation(inputs, options, objectives=()))
    with Compilation(inputs, options, objectives=(args.objective,)) as run:
        if run.backend() == "symbolic":
            symbolic = run.symbolic_result(args.objective)
            return _symbolic_summary(args, symbolic, stem, inputs.task[0])
        result = run.result(args.objective)
    binary = _binary_output(args.format, args.output, result.game.m)
    out = args.output or (
        (stem or Path(inputs.task[0]).stem) + (".templates.bin" if binary else ".templates.json")
    )
    result.save(out, timings=not args.no_timings, binary=binary, hoa=args.hoa, pg=args.pg)
    stats = result.stats
    if args.stats:
        print(
            json.dumps(
                {**stats, "seconds": {k: round(v, 4) for k, v in result.timings.items()}},
                sort_keys=True,
            )
        )
    win, alone = result.cooperative_win, result.wins_alone
    total = sum(result.timings.values())
    _say(
        args,
        (
            f"hrli: {stats['states']} states, {stats['automaton_states']} automaton states, "
            f"{stats['vertices']} vertices, {stats['edges']} edges; "
            f"{'cooperative win' if win else 'NOT winnable even with a cooperative human'}"
            f"{f'; the {args.objective} also wins alone' if alone else ''}"
            f"; {total:.2f} s" + ("" if out == "-" else f" → {out}")
        ),
    )
    return EXIT_OK if win else EXIT_NEGATIVE


def _check(run: Compilation) -> int:
    parsed = run.parse()
    domain, problem, task = parsed.domain, parsed.problem, parsed.task
    summary = (
        f"ok: domain {domain.name} ({len(domain.types)} types, {len(domain.predicates)} "
        f"predicates, {len(domain.actions)} actions"
        + (f", {len(domain.derived)} derived" if domain.derived else "")
        + f"), problem {problem.name} ({len(problem.objects)} objects, {len(problem.init)} "
        f"initial facts)"
    )
    if task is not None and run.inputs.task is not None:
        summary += (
            f", task {Path(run.inputs.task[0]).name} ({len(run.propositions)} propositions, "
            f"{len(task.definitions)} definitions, first {task.first})"
        )
    print(summary)
    return EXIT_OK


def _classical_stats(run: Compilation) -> int:
    from hrli.compiler.ground import stats_json

    graph = run.ground()
    seconds = sum(run.seconds.values())
    print(json.dumps(stats_json(graph, graph.ground_actions, seconds), sort_keys=True))
    return EXIT_OK


def _solver_argument(p: argparse.ArgumentParser) -> None:
    """``--solver``: its choices and its help come from the one registry."""
    from hrli.solver.registry import SOLVERS

    lines = "; ".join(f"{i} ({SOLVERS[i].kind}): {SOLVERS[i].description}" for i in sorted(SOLVERS))
    p.add_argument(
        "--solver",
        choices=sorted(SOLVERS),
        default="cosmo",
        metavar="NAME",
        help="a templates solver writes the templates file, a zero-sum solver only the "
        f"winning regions (default: cosmo). Solvers: {lines}",
    )


def cmd_solve(args: argparse.Namespace) -> int:
    """``hrli solve``: solve a pgsolver or HOA game with a registered solver (``--solver``)."""
    from hrli.compiler.export import dumps, templates_document, write_atomic
    from hrli.solver.registry import SOLVERS

    fmt = args.format
    if fmt == "auto":
        fmt = "hoa" if _looks_like_hoa(args.game) else "pg"
    start = time.perf_counter()
    with progress.stage("parse"):
        if fmt == "hoa":
            from hrli.compiler.hoa import read_hoa_game

            game = read_hoa_game(args.game)
        else:
            from hrli.solver.pgsolver import read_pgsolver

            game = read_pgsolver(
                args.game, dead_end="loop-lose" if args.dead_end == "lose" else "error"
            )
    parsed = time.perf_counter()
    with progress.stage("solve"):
        result = SOLVERS[args.solver].factory().solve(game)
    solved = time.perf_counter()
    timings = None if args.no_timings else {"parse": parsed - start, "solve": solved - parsed}
    pair = result.templates
    if pair is None:  # a zero-sum solver: the regions, as oink prints them
        ids = game.ids if game.ids is not None else range(game.n)
        regions = {
            "format": "hrli-regions",
            "version": 1,
            "solver": args.solver,
            "source": {"kind": fmt, "game": args.game},
            "initial_vertex": int(ids[game.initial]) if game.n else None,
            "winning_regions": {
                who: sorted(int(ids[v]) for v in range(game.n) if wins[v])
                for who, wins in (("robot", result.robot_wins), ("human", result.human_wins))
            },
        }
        if timings is not None:
            regions["timings"] = timings
        write_atomic(args.output or "-", dumps(regions))
        return EXIT_OK if game.n and result.robot_wins[game.initial] else EXIT_NEGATIVE
    fields: dict[str, Any] = {
        "source": {"kind": fmt, "game": args.game},
        "stats": {"vertices": game.n, "edges": game.m},
        "timings": timings,
    }
    out = args.output or "-"
    if _binary_output(args.output_format, out, 0):
        from hrli.compiler.export import write_templates_binary

        write_templates_binary(out, game, pair, **fields)
    else:
        write_atomic(out, dumps(templates_document(game, pair, **fields)))
    return EXIT_OK if pair.cooperative[game.initial] else EXIT_NEGATIVE


#: Beyond this many edges a compile without ``-o`` writes the binary encoding.
BINARY_DEFAULT_EDGES = 2_000_000


def _binary_output(choice: str, output: str | None, edges: int) -> bool:
    """Whether to write the binary templates encoding (docs/format.md, "Binary encoding")."""
    if choice != "auto":
        return choice == "binary"
    if output is None:
        return edges > BINARY_DEFAULT_EDGES
    from hrli.compiler.export import binary_path

    return binary_path(output)


def _looks_like_hoa(path: str) -> bool:
    try:
        with open(path, encoding="utf-8", errors="replace") as handle:
            head = handle.read(64)
    except OSError as exc:
        raise HrliError(f"cannot read {path}: {exc.strerror}") from None
    return head.lstrip().startswith("HOA:")


def cmd_dump(args: argparse.Namespace) -> int:
    """``hrli dump --until STAGE``: print one stage's artefact (counts and a sample)."""
    from hrli.dump import dump

    return dump(_inputs(args.files), args.until, sys.stdout, args.sample,
                options=_compile_options(args), objective=args.objective)


def cmd_verify(args: argparse.Namespace) -> int:
    """``hrli verify``: check a templates file against Prop. 2 independently of the solver."""
    from hrli.runtime.symbolic_templates import is_symbolic_path
    from hrli.solver.verifier import main_verify

    with progress.stage("verify"):
        if is_symbolic_path(args.templates):
            from hrli.solver.symbolic_verify import main_verify_symbolic

            return main_verify_symbolic(args.templates)
        return main_verify(args.templates)


def _compile_for_runtime(
    files: Sequence[str], args: argparse.Namespace
) -> tuple[CompileResult, CompileResult | None]:
    """Both objectives' templates from one grounding (the runtime reads only templates)."""
    from hrli.driver import compile_pair, read_inputs

    inputs = read_inputs(_inputs(files))
    if inputs.task is None:
        raise HrliError("no task file given (a task.ltl with 'players' and 'robot:' lines)")
    _say(args, "hrli: compiling the robot's and the human's tasks ...")
    return compile_pair(inputs, _compile_options(args))


def cmd_simulate(args: argparse.Namespace) -> int:
    """``hrli simulate``: the adaptive robot against the simulated human, with a printed trace."""
    files = list(args.files)
    if all(f.endswith(".json") and Path(f).is_file() for f in files):
        if len(files) > 2:
            raise HrliError("give at most two templates files: the robot's, then the human's")
        return _simulate(args, files[0], files[1] if len(files) == 2 else None)
    robot, human = _compile_for_runtime(files, args)
    note = "" if human is not None else (
        "# the task has no 'human:' formula: the human acts uniformly at random\n")
    if args.log is None:
        return _simulate(args, robot.load(), human.load() if human is not None else None, note)
    # A log keeps a copy of the templates files it was played on (a replay needs no
    # recompiling), so the run reads them from files, which go with the directory.
    with tempfile.TemporaryDirectory(prefix="hrli-simulate-") as tmp:
        paths = []
        for role, result in (("robot", robot), ("human", human)):
            if result is not None:
                paths.append(str(Path(tmp) / f"{role}.templates.json"))
                result.save(paths[-1], timings=False)
        return _simulate(args, paths[0], paths[1] if len(paths) > 1 else None, note)


def _simulate(
    args: argparse.Namespace, robot: str | Templates, human: str | Templates | None,
    note: str = "",
) -> int:
    from hrli.runtime.simulate import main_simulate

    return main_simulate(
        robot,
        human,
        alpha=args.alpha,
        seed=args.seed,
        max_moves=args.max_moves,
        comply=args.comply,
        adaptive=not args.non_adaptive,
        feedback=not args.no_feedback,
        window=args.window if args.window is not None else 100,
        log=args.log,
        progress=args.progress or 0.0,
        human_progress=args.human_progress or 0.0,
        note=note,
    )


def cmd_experiment(args: argparse.Namespace) -> int:
    """``hrli experiment``: run a Section V scenario table and write its CSV files and figures."""
    from hrli.domains import root
    from hrli.driver import save_pair
    from hrli.runtime.experiment import main_experiment_cli

    if args.layout is not None:
        from hrli.overcooked_cli import cmd_experiment_layout

        return cmd_experiment_layout(args)
    args.root = args.domains or str(root())
    options = _compile_options(args)

    def compile_fn(inputs: Sequence[str], robot: str, human: str) -> object:
        # the runtime reads only templates: both objectives from one grounding, here
        return save_pair(_inputs(inputs), robot, human, options)

    args.compile_fn = compile_fn
    return main_experiment_cli(args)


def cmd_ros(args: argparse.Namespace) -> int:
    """``hrli ros``: run the ROS 2 node that serves the robot's template (extra ``ros``)."""
    from hrli.envs.ros import main_ros

    ros_args = [] if args.ros_args is None else ["--ros-args", *args.ros_args]
    return main_ros(args.templates, alpha=args.alpha, seed=args.seed, ros_args=ros_args)


#: hrli.runtime.experiment.PRESETS, named here so that --help imports nothing more.
PRESET_NAMES = ("paper", "goal-directed")


def _name_stem(files: Sequence[str]) -> str | None:
    """``overcooked-compatible`` for ``overcooked:compatible``: the default output's name."""
    from hrli.domains import is_name

    for arg in files:
        if is_name(arg):
            return arg.replace(":", "-").replace("@", "-")
        if Path(arg).is_dir():
            return Path(arg).resolve().name
    return None


def _inputs(files: Sequence[str]) -> list[str]:
    """Input arguments with bundled domain names (and domain directories) expanded."""
    from hrli.domains import expand_inputs

    return expand_inputs(files)


def cmd_examples(args: argparse.Namespace) -> int:
    """``hrli examples``: list the bundled domains, or copy them into a folder to edit."""
    from hrli.domains import bundled, copy_examples

    if args.list:
        for name, domain in bundled().items():
            tasks = ", ".join(f"{name}:{t}" if t else name for t in sorted(domain.tasks))
            problems = ", ".join(f"@{p}" for p in sorted(domain.problems) if p)
            more = f"; problems {problems}" if problems else ""
            print(f"{name}: tasks {tasks or '(none)'}{more}")
        return EXIT_OK
    if args.dir is None:
        raise HrliError("hrli examples needs a target directory (or --list)")
    written = copy_examples(args.dir, force=args.force)
    _say(args, f"hrli: copied {len(written)} files into {args.dir}")
    return EXIT_OK


def _seconds(text: str, *, zero: bool) -> float:
    """A finite number of seconds (``nan``, ``inf`` and negatives are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not math.isfinite(value) or value < 0 or (value == 0 and not zero):
        bound = "zero or more" if zero else "more than zero"
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds, {bound}: {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer: {text!r}")
    return value


def _positive_seconds(text: str) -> float:
    return _seconds(text, zero=False)


def _delay_seconds(text: str) -> float:
    return _seconds(text, zero=True)


def _alphas(text: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a comma-separated list of numbers: {text!r}"
        ) from None
    if not values or any(not 0.0 <= a <= 1.0 for a in values):
        raise argparse.ArgumentTypeError("every alpha must lie in [0, 1]")
    return values


def cmd_play(args: argparse.Namespace) -> int:
    """``hrli play``: serve the browser game in which a person plays the human (extra ``play``)."""
    try:
        from hrli.runtime.play.server import check_play_address, main_play
    except ImportError as exc:  # the optional web stack is missing
        raise HrliError(
            f"hrli play needs the 'play' extra: pip install 'hrli[play]' ({exc})"
        ) from None
    robot = human = None
    documents: dict[str, str] = {}
    source = None
    title = None
    if args.files:
        # before compiling: a busy port should not cost a compilation
        check_play_address(args.host, args.port)
        robot_result, human_result = _compile_for_runtime(args.files, args)
        for role, result in (("robot", robot_result), ("human", human_result)):
            if result is not None:
                documents[role] = result.to_json(timings=False)
        robot = robot_result.load()
        human = human_result.load() if human_result is not None else None
        files = robot_result.source["files"]
        task = robot_result.source["task"]
        pddl = [f for f in files if f != task]
        source = {"domain": pddl[0], "problem": pddl[1] if len(pddl) > 1 else None,
                  "task": task}
        title = Path(pddl[0]).resolve().parent.name
    elif args.templates is None:
        raise HrliError("hrli play needs DOMAIN PROBLEM TASK, or --templates JSON")
    return int(
        main_play(
            robot,
            human,
            documents=documents,
            source=source,
            title=title,
            port=args.port,
            host=args.host,
            open_browser=not args.no_browser,
            log_dir=args.log,
            participant=args.participant,
            seed=args.seed,
            alpha=args.alpha,
            robot_delay=args.robot_delay,
            templates_json=args.templates,
            human_json=args.human_templates,
            allow_hosts=args.allow_host,
        )
        or 0
    )


def cmd_replay(args: argparse.Namespace) -> int:
    """``hrli replay``: recompute a session or simulation log and report any field that differs."""
    from hrli.runtime.replay import main_replay

    return int(
        main_replay(
            args.log,
            templates=args.templates,
            human_templates=args.human_templates,
            plot=args.plot,
        )
    )


# ---------------------------------------------------------------------------


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: unwind (so ``finally`` blocks kill child
    processes and remove temporary files), then exit 128 + the signal number.

    One subclass per signal, so that the exception can be raised by its type
    alone in the command's thread (see :func:`_run_deep`)."""

    signum = 0


_TERMINATED: dict[int, type[Terminated]] = {}


def _terminated(signum: int) -> type[Terminated]:
    if signum not in _TERMINATED:
        _TERMINATED[signum] = type(f"Terminated{signum}", (Terminated,), {"signum": signum})
    return _TERMINATED[signum]


def _raise_terminated(signum: int, _frame: object) -> None:
    raise _terminated(signum)()


#: The stack and recursion depth commands run with.  The front ends and
#: evaluators recurse over the input's nesting; 1,000 nested ``(and`` in
#: PDDL, 500 nested ``!`` in a task, a chain of 1,000 definitions must work.
#: Deeper input is refused by its reader with a position, and anything that
#: still recurses too far is reported as input nested too deeply (exit 2).
COMMAND_STACK_BYTES = 256 << 20
COMMAND_RECURSION_LIMIT = 30_000
#: Commands that must run on the main thread (uvicorn installs signal handlers; the ROS
#: node takes SIGINT itself, to stop cleanly).
_MAIN_THREAD_COMMANDS = ("play", "ros")


def _raise_in(thread: threading.Thread, exc_type: type[BaseException]) -> None:
    """Raise ``exc_type`` in ``thread`` at its next bytecode (how Ctrl-C reaches it)."""
    import ctypes

    if thread.ident is not None:
        ctypes.pythonapi.PyThreadState_SetAsyncExc(
            ctypes.c_ulong(thread.ident), ctypes.py_object(exc_type)
        )


#: Seconds the command may take to unwind after Ctrl-C or SIGTERM.
_UNWIND_SECONDS = 3.0


def _exit_now(exc: BaseException | None) -> None:
    """Leave at once, with the exit code of the signal, killing Spot's child first."""
    code = 128 + exc.signum if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    automaton = sys.modules.get("hrli.compiler.automaton")
    if automaton is not None:
        automaton._kill_all()
    what = "terminated" if isinstance(exc, Terminated) else "interrupted"
    print(f"hrli: {what} (the command did not stop in time)", file=sys.stderr)
    sys.stderr.flush()
    os._exit(code)


def _run_deep(handler: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """Run the command on a thread with a large stack and a high recursion limit.

    The main thread's stack cannot grow, and a high recursion limit on it
    would crash the interpreter instead of raising :class:`RecursionError`.
    Signals reach the main thread, which passes them on as exceptions.
    """
    if (
        args.command in _MAIN_THREAD_COMMANDS
        or threading.current_thread() is not threading.main_thread()
    ):
        return handler(args)
    outcome: dict[str, Any] = {}
    done = threading.Event()

    def target() -> None:
        try:
            outcome["value"] = handler(args)
        except BaseException as exc:  # re-raised on the main thread
            outcome["error"] = exc
        finally:
            done.set()

    previous_stack = threading.stack_size(COMMAND_STACK_BYTES)
    try:
        worker = threading.Thread(target=target, name="hrli-command", daemon=True)
        worker.start()
    finally:
        threading.stack_size(previous_stack)
    previous_limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(previous_limit, COMMAND_RECURSION_LIMIT))
    try:
        # Waiting on an Event, not on join(): an exception that interrupts
        # Thread.join can leave the thread reported dead while it runs.
        deadline: float | None = None
        pending: BaseException | None = None
        while not done.is_set():
            try:
                done.wait(0.25)
            except (KeyboardInterrupt, Terminated) as exc:
                _raise_in(worker, type(exc))
                pending = exc
                deadline = time.monotonic() + _UNWIND_SECONDS
            if deadline is not None and time.monotonic() > deadline and not done.is_set():
                # The command is blocked in a system call (a FIFO, a lock) and
                # cannot see the exception: end the process as the signal would.
                _exit_now(pending)
        worker.join()
    finally:
        sys.setrecursionlimit(previous_limit)
    if "error" in outcome:
        raise outcome["error"]
    return int(outcome["value"])


def _install_signal_handlers() -> list[tuple[int, object]]:
    """Turn SIGTERM/SIGHUP into :class:`Terminated` (main thread only)."""
    saved: list[tuple[int, object]] = []
    for name in ("SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is None:
            continue
        try:
            saved.append((signum, signal.signal(signum, _raise_terminated)))
        except ValueError:  # not the main thread (an embedding application)
            break
    return saved


def run(argv: Sequence[str] | None, parser: argparse.ArgumentParser) -> int:
    """Parse ``argv`` with ``parser`` and run the chosen subcommand; user errors exit 2 without a
    traceback.
    """
    args = parser.parse_args(argv)
    handler: Callable[[argparse.Namespace], int] = args.run
    try:
        _read_stdin_arguments(args)
    except HrliError as exc:
        print(f"hrli: {exc}", file=sys.stderr)
        return getattr(exc, "exit_code", EXIT_USAGE)
    previous_display = progress.configured()
    progress.configure(
        False if getattr(args, "quiet", False) else (True if args.show_progress else None)
    )
    saved = _install_signal_handlers()
    try:
        return _run_deep(handler, args)
    except HrliError as exc:
        print(f"hrli: {exc}", file=sys.stderr)
        return getattr(exc, "exit_code", EXIT_USAGE)
    except KeyboardInterrupt:
        print("hrli: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated as exc:
        print(f"hrli: terminated by {signal.Signals(exc.signum).name}", file=sys.stderr)
        return 128 + exc.signum
    except RecursionError:
        print(
            "hrli: the input is nested too deeply for hrli (formulas, expressions or "
            "JSON beyond the nesting limits in the README)",
            file=sys.stderr,
        )
        return EXIT_USAGE
    except BrokenPipeError:
        return EXIT_OK
    except MemoryError:
        # Not a bug: the input needs more memory than this machine has.
        print(
            "hrli: out of memory; the input is too large for this machine "
            "(see 'Resource limits' in the README)",
            file=sys.stderr,
        )
        return EXIT_USAGE
    except Exception as exc:
        # Anything else is a bug in hrli, never an answer about the task:
        # it must not exit 1 ("the task cannot be met") or 2 (bad input).
        if args.debug:
            traceback.print_exc()
        print(
            f"hrli: internal error ({type(exc).__name__}: {_first_line(exc)}); this is a bug "
            "in hrli, please report it with the command and its input files "
            "(rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
    finally:
        progress.configure(previous_display)
        for signum, previous in saved:
            signal.signal(signum, previous)  # type: ignore[arg-type]


#: The arguments of each command that name a file to read, where '-' means standard input.
STDIN_ARGUMENTS = {
    "compile": ("files",), "dump": ("files",), "simulate": ("files",),
    "play": ("files", "templates", "human_templates"), "verify": ("templates",),
    "solve": ("game",), "replay": ("log", "templates", "human_templates"),
}


def _read_stdin_arguments(args: argparse.Namespace) -> None:
    """Replace a '-' input by a file holding standard input, read once.

    The stages read paths (some twice: the task's format is sniffed first), so
    standard input is copied to a private temporary file, removed at exit; an
    error message names that file (``…/hrli-stdin-…/stdin.ltl:3:7``).  Only
    one input can come from standard input.
    """
    names = STDIN_ARGUMENTS.get(getattr(args, "command", ""), ())
    taken = False
    for name in names:
        value = getattr(args, name, None)
        values = value if isinstance(value, list) else [value]
        if "-" not in values:
            continue
        if taken or values.count("-") > 1:
            raise HrliError("standard input ('-') can stand for one input file only")
        taken = True
        path = _stdin_copy()
        replaced = [path if v == "-" else v for v in values]
        setattr(args, name, replaced if isinstance(value, list) else replaced[0])


def _stdin_copy() -> str:
    import atexit
    import shutil
    import tempfile

    data = sys.stdin.buffer.read()
    head = data.lstrip()[:16]
    if head.startswith(b"{") or head.startswith(b"HRLI"):
        suffix = ".json"
    elif head.startswith(b"HOA:"):
        suffix = ".hoa"
    elif head.startswith(b"parity") or head[:1].isdigit():
        suffix = ".pg"
    elif head.startswith((b"(", b";")):
        suffix = ".pddl"
    else:
        suffix = ".ltl"
    directory = tempfile.mkdtemp(prefix="hrli-stdin-")
    atexit.register(shutil.rmtree, directory, ignore_errors=True)
    path = os.path.join(directory, "stdin" + suffix)
    with open(path, "wb") as handle:
        handle.write(data)
    return path


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    line = text.splitlines()[0] if text else ""
    return line[:200]


def main(argv: Sequence[str] | None = None) -> int:
    """``hrli COMMAND …``."""
    return run(argv, build_parser())


def compile_main(argv: Sequence[str] | None = None) -> int:
    """``hrli-compile …`` is ``hrli compile …``, under the name of a standalone compiler."""
    parser = build_parser()
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in ("-h", "--help"):
        return run(["compile", "--help"], parser)
    return run(["compile", *args], parser)


if __name__ == "__main__":
    sys.exit(main())
