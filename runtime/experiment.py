"""The paper's experiments (Section V): ``hrli experiment gridworld|overcooked``.

For every scenario of an experiment, every feedback threshold α in
``ALPHAS`` (0.00, 0.01, …, 0.10) and ``runs`` seeds, one interaction is
simulated (hrli.runtime.simulate) until ``soups`` soups are delivered or
``max_moves`` moves are made.  Two baselines run in the same experiment:

* ``non-adaptive``: the robot follows a fixed strategy drawn once from Π_r
  (``Robot(adaptive=False)``), with feedback, for every α;
* ``no-feedback``: the adaptive robot never says anything (α plays no role,
  so it runs once per seed).

What a scenario *is* (its files, what a soup or a goal is, the recipes) is
data in :data:`EXPERIMENTS`, not code.  Compilation is the caller's: pass
``compile_fn`` (the CLI passes ``hrli.driver.compile_files``) or already compiled
``files``.

Outputs, in ``out_dir`` (all written via a temporary file and a rename):
``runs.csv`` (one row per run), ``summary.csv`` (mean and standard
deviation per scenario, variant and α), ``timeseries.csv`` (the mean over
runs of each metric after every ``stride`` moves) and one PNG per scenario
in the style of the paper's Fig. 3, plus ``summary.png``.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
import random
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from hrli.errors import HrliError
from hrli.fileio import write_text_atomic
from hrli.runtime.feedback import DEFAULT_LIVE_RULE
from hrli.runtime.readings import GoalSpec, Recipe, SoupSpec
from hrli.runtime.simulate import (
    CompileFn,
    RunResult,
    SoupsDelivered,
    compile_to_file,
    default_compile_fn,
    simulate,
)

ALPHAS: tuple[float, ...] = tuple(round(0.01 * i, 2) for i in range(11))
VARIANTS = ("adaptive", "non-adaptive", "no-feedback")
MAX_WORKERS = 2  # the machine is shared: never more than two processes


@dataclass(frozen=True)
class Scenario:
    """One row of an experiment: the PDDL files and how to read its outcomes.

    Paths are relative to the directory of the domains (the bundled ones,
    package ``hrli.domains``, or a copy made with ``hrli examples``), which
    the caller passes as ``root``.  ``soup`` set: the metrics
    are % of delivered soups meeting each recipe and runs stop after
    ``soups`` deliveries; ``soup`` None: the metrics are the % of moves that
    reach a goal of each task (``robot_goal``/``human_goal``).
    """

    name: str
    domain: str
    problem: str
    task: str
    soup: SoupSpec | None = None
    robot_goal: GoalSpec = GoalSpec()
    human_goal: GoalSpec = GoalSpec()
    description: str = ""


_OC = "overcooked"
_SHOW = {"==": "=", ">=": ">=", "<=": "<="}


def _overcooked(name: str, robot: Recipe, human: Recipe) -> Scenario:
    """One Table I scenario: ``overcooked/task-<name>.ltl`` on the cramped room."""
    return Scenario(
        name,
        f"{_OC}/domain.pddl",
        f"{_OC}/problem.pddl",
        f"{_OC}/task-{name}.ltl",
        soup=SoupSpec(robot, human),
        description=f"robot {_SHOW[robot.op]}{robot.onions} onions, "
        f"human {_SHOW[human.op]}{human.onions} onions",
    )


EXPERIMENTS: dict[str, tuple[Scenario, ...]] = {
    "gridworld": (
        Scenario(
            "gridworld",
            "gridworld/domain.pddl",
            "gridworld/problem.pddl",
            "gridworld/task.ltl",
            description="robot G F (adj & major), human G F diag (paper, Example 3)",
        ),
    ),
    # Table I of the paper.
    "overcooked": (
        _overcooked("identical", Recipe("==", 3), Recipe("==", 3)),
        _overcooked("incompatible", Recipe("==", 3), Recipe("==", 2)),
        _overcooked("compatible", Recipe(">=", 2), Recipe("<=", 2)),
    ),
}


def scenario_for_task(task: str | os.PathLike[str]) -> Scenario | None:
    """The scenario whose task file ``task`` is, wherever the domains live.

    Matched on the domain directory and file name (``overcooked/task-compatible.ltl``),
    so the bundled files and a copy made with ``hrli examples`` are both recognised.
    """
    tail = Path(os.path.realpath(task)).parts[-2:]
    for scenarios in EXPERIMENTS.values():
        for scen in scenarios:
            if Path(scen.task).parts[-2:] == tail:
                return scen
    return None


# ------------------------------------------------------------------ jobs
@dataclass(frozen=True)
class Job:
    """One simulation run of a scenario: its files, variant, α, run index, seed and limits."""
    scenario: Scenario
    robot_file: str
    human_file: str
    variant: str
    alpha: float | None  # None for no-feedback
    run: int
    seed: int
    max_moves: int
    soups: int
    window: int | None
    comply: float
    stride: int
    progress: float = 0.0
    human_progress: float = 0.0
    live_rule: str = DEFAULT_LIVE_RULE


@dataclass
class RunRow:
    """What a worker sends back: the run's summary and its sampled time series."""

    scenario: str
    variant: str
    alpha: float | None
    run: int
    seed: int
    summary: dict[str, Any]
    #: move -> (robot, human, both, feedback), each after that many moves
    series: list[tuple[int, float, float, float, float]] = field(default_factory=list)


def run_seed(base: int, scenario: str, alpha_index: int, run: int) -> int:
    """A per-run seed, the same for every variant so that variants are paired."""
    return random.Random(f"hrli-exp:{base}:{scenario}:{alpha_index}:{run}").getrandbits(31)


SeriesPoint = tuple[int, float, float, float, float]


def metric_series(
    events: Sequence[Any],
    *,
    soups: bool,
    length: int,
    stride: int,
    tunable: bool = False,
    last_point: bool = False,
) -> list[SeriesPoint]:
    """``(move, robot, human, both, feedback)`` after every ``stride`` moves.

    With ``soups``, the % of delivered soups meeting the robot's / the
    human's / both recipes (NaN before the first soup); without, the % of
    moves so far that reached a goal of each task.  ``feedback`` is the
    fraction of human turns so far with feedback: any at all, or with
    ``tunable`` only the part α controls (beyond the always-on unsafe
    warnings).  The series runs for ``length`` moves; a run that stopped
    early holds its last value.  ``last_point`` adds the final move when it
    is not a multiple of ``stride``.  One definition serves the experiment
    tables and the replay of a logged session, so their figures agree.
    """
    nan = math.nan
    out: list[SeriesPoint] = []
    n_soups = robot = human = both = 0
    goals_r = goals_h = goals_b = 0
    turns = fed = 0
    last = (nan, nan, nan, 0.0)
    for t in range(1, length + 1):
        if t <= len(events):
            ev = events[t - 1]
            if ev.mover == "human":
                turns += 1
                fed += bool(ev.tunable_feedback if tunable else ev.feedback)
            if ev.soup is not None:
                n_soups += 1
                robot += bool(ev.soup_robot)
                human += bool(ev.soup_human)
                both += bool(ev.soup_robot and ev.soup_human)
            goals_r += ev.robot_goal
            goals_h += ev.human_goal
            goals_b += ev.robot_goal and ev.human_goal
            fb = fed / turns if turns else 0.0
            if soups:
                last = (
                    (100.0 * robot / n_soups, 100.0 * human / n_soups, 100.0 * both / n_soups, fb)
                    if n_soups
                    else (nan, nan, nan, fb)
                )
            else:
                last = (100.0 * goals_r / t, 100.0 * goals_h / t, 100.0 * goals_b / t, fb)
        if t % stride == 0 or (last_point and t == length):
            out.append((t, *last))
    return out


def _series(result: RunResult, scen: Scenario, max_moves: int, stride: int) -> list[Any]:
    """Metrics after every ``stride`` moves; a run that stopped early holds its last value."""
    return metric_series(
        result.events, soups=scen.soup is not None, length=max_moves, stride=stride
    )


def _run_job(job: Job) -> RunRow:
    scen = job.scenario
    result = simulate(
        job.robot_file,
        job.human_file,
        alpha=job.alpha if job.alpha is not None else 1.0,
        seed=job.seed,
        max_moves=job.max_moves,
        stop=SoupsDelivered(job.soups) if scen.soup is not None else None,
        comply=job.comply,
        adaptive=job.variant != "non-adaptive",
        feedback=job.variant != "no-feedback",
        window=job.window,
        soup=scen.soup,
        robot_goal=scen.robot_goal,
        human_goal=scen.human_goal,
        progress=job.progress,
        human_progress=job.human_progress,
        live_rule=job.live_rule,
    )
    return run_row(job, result)


def run_row(job: Job, result: RunResult) -> RunRow:
    """What a worker sends back for one run: its summary and sampled time series."""
    return RunRow(
        job.scenario.name,
        job.variant,
        job.alpha,
        job.run,
        job.seed,
        result.summary(),
        _series(result, job.scenario, job.max_moves, job.stride),
    )


# ------------------------------------------------------------------ writing
def _write_atomic(path: Path, text: str) -> None:
    write_text_atomic(path, text)


def _csv(rows: Iterable[Sequence[Any]], header: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(
            [
                ""
                if x is None or (isinstance(x, float) and math.isnan(x))
                else (f"{x:.6g}" if isinstance(x, float) else x)
                for x in row
            ]
        )
    return buf.getvalue()


def _mean_sd(xs: Sequence[float | None]) -> tuple[float, float, int]:
    vals = [x for x in xs if x is not None and not math.isnan(x)]
    if not vals:
        return math.nan, math.nan, 0
    m = sum(vals) / len(vals)
    sd = math.sqrt(sum((x - m) ** 2 for x in vals) / (len(vals) - 1)) if len(vals) > 1 else 0.0
    return m, sd, len(vals)


RUN_COLUMNS = (
    "moves",
    "status",
    "soups",
    "robot_pct",
    "human_pct",
    "both_pct",
    "feedback_frequency",
    "tunable_feedback_frequency",
    "violation_frequency",
    "robot_goal_frequency",
    "human_goal_frequency",
    "both_goal_frequency",
)
SUMMARY_METRICS = (
    "robot_pct",
    "human_pct",
    "both_pct",
    "feedback_frequency",
    "tunable_feedback_frequency",
    "violation_frequency",
    "robot_goal_frequency",
    "human_goal_frequency",
    "both_goal_frequency",
    "soups",
    "moves",
)


def _key(row: RunRow) -> tuple[str, int, float]:
    return (row.scenario, VARIANTS.index(row.variant), -1.0 if row.alpha is None else row.alpha)


@dataclass
class ExperimentResult:
    """What an experiment wrote; ``int(result)`` is the exit code (0), for CLI wrappers."""

    out_dir: Path
    rows: list[RunRow]
    files: dict[str, Path]
    exit_code: int = 0

    def __int__(self) -> int:
        return self.exit_code


def write_outputs(
    name: str, scenarios: Sequence[Scenario], rows: list[RunRow], out: Path, figures: bool = True
) -> dict[str, Path]:
    """Write ``runs.csv``, ``summary.csv``, ``timeseries.csv`` (and the figures) into ``out``;
    returns the files by name.
    """
    rows = sorted(rows, key=lambda r: (*_key(r), r.run))
    files: dict[str, Path] = {}
    runs_csv = _csv(
        (
            [r.scenario, r.variant, r.alpha, r.run, r.seed] + [r.summary[c] for c in RUN_COLUMNS]
            for r in rows
        ),
        ("scenario", "variant", "alpha", "run", "seed", *RUN_COLUMNS),
    )
    files["runs"] = out / "runs.csv"
    _write_atomic(files["runs"], runs_csv)

    groups: dict[tuple[str, int, float], list[RunRow]] = {}
    for r in rows:
        groups.setdefault(_key(r), []).append(r)
    summary_rows = []
    for key in sorted(groups):
        g = groups[key]
        cells: list[Any] = [g[0].scenario, g[0].variant, g[0].alpha, len(g)]
        for metric in SUMMARY_METRICS:
            m, sd, _ = _mean_sd([r.summary[metric] for r in g])
            cells += [m, sd]
        summary_rows.append(cells)
    header = ["scenario", "variant", "alpha", "runs"]
    for metric in SUMMARY_METRICS:
        header += [f"{metric}_mean", f"{metric}_sd"]
    files["summary"] = out / "summary.csv"
    _write_atomic(files["summary"], _csv(summary_rows, header))

    ts_rows = []
    for key in sorted(groups):
        g = groups[key]
        for i, (t, *_rest) in enumerate(g[0].series):
            vals = [_mean_sd([r.series[i][j] for r in g])[0] for j in range(1, 5)]
            ts_rows.append([g[0].scenario, g[0].variant, g[0].alpha, t, *vals])
    files["timeseries"] = out / "timeseries.csv"
    _write_atomic(
        files["timeseries"],
        _csv(
            ts_rows, ("scenario", "variant", "alpha", "move", "robot", "human", "both", "feedback")
        ),
    )
    if figures:
        from hrli.runtime import plots

        for scen in scenarios:
            path = out / f"fig_{name}_{scen.name}.png"
            plots.scenario_figure(scen, [r for r in rows if r.scenario == scen.name], path)
            files[f"fig_{scen.name}"] = path
        path = out / f"summary_{name}.png"
        plots.summary_figure(name, scenarios, rows, path)
        files["summary_png"] = path
    return files


# ------------------------------------------------------------------ entry point
def main_experiment_cli(ns: argparse.Namespace) -> int:
    """``hrli experiment NAME --out DIR --runs N --max-moves M --workers W`` (a Namespace).

    Optional attributes: ``alphas``, ``seed``, ``window``, ``comply``,
    ``progress``, ``human_progress``, ``scenarios``, ``compile_fn``, ``root``
    (the directory of the domains; the CLI passes the bundled one).  PDDL is
    compiled with ``hrli.driver.compile_files`` unless ``compile_fn`` is given.
    """
    kwargs: dict[str, Any] = {}
    for key in (
        "runs",
        "max_moves",
        "workers",
        "alphas",
        "seed",
        "window",
        "comply",
        "progress",
        "human_progress",
        "scenarios",
        "soups",
        "live_rule",
        "root",
    ):
        value = getattr(ns, key, None)
        if value is not None:
            kwargs[key] = value
    compile_fn = getattr(ns, "compile_fn", None) or default_compile_fn()
    main_experiment(ns.name, getattr(ns, "out", None) or "results", compile_fn=compile_fn, **kwargs)
    return 0


def main_experiment(
    name: str | argparse.Namespace,
    out_dir: str | os.PathLike[str] | None = None,
    *,
    compile_fn: CompileFn | None = None,
    files: Mapping[str, tuple[str, str]] | None = None,
    scenarios: Sequence[str] | None = None,
    alphas: Sequence[float] = ALPHAS,
    runs: int = 10,
    max_moves: int = 500,
    soups: int = 10,
    window: int | None = 100,
    comply: float = 1.0,
    seed: int = 0,
    baselines: bool = True,
    workers: int = MAX_WORKERS,
    stride: int = 5,
    progress: float = 0.0,
    human_progress: float = 0.0,
    live_rule: str = DEFAULT_LIVE_RULE,
    figures: bool = True,
    root: str | os.PathLike[str] | None = None,
    table: Mapping[str, Sequence[Scenario]] | None = None,
    log: IO[str] | None = None,
    runner: Callable[[Job], RunRow] | None = None,
) -> ExperimentResult:
    """Run experiment ``name`` ("gridworld" or "overcooked") and write CSV and figures.

    ``files`` maps a scenario name to its compiled (robot, human) JSON files;
    scenarios missing from it are compiled with ``compile_fn`` into
    ``out_dir/compiled``.  ``workers`` ≤ 2 processes (1 runs in-process).
    ``name`` may also be the CLI's ``argparse.Namespace`` (see
    :func:`main_experiment_cli`, which the CLI may call directly: it
    returns the exit code).
    ``progress``/``human_progress`` set the optional bias of robot and
    human towards their own live-group edges (0, the default, is the
    paper's uniform choice; see docs/runtime.md).  ``runner`` plays one
    run (a picklable function of a :class:`Job`; default: the turn-based
    simulation, hrli.runtime.simulate); the Overcooked-AI bridge passes one
    that plays the run in Overcooked-AI's simulator.
    """
    if isinstance(name, argparse.Namespace):
        # The CLI hands its Namespace over; see main_experiment_cli.
        main_experiment_cli(name)
        return ExperimentResult(Path(getattr(name, "out", None) or "results"), [], {})
    if out_dir is None:
        raise HrliError("main_experiment needs an output directory")
    experiments = dict(table) if table is not None else EXPERIMENTS
    if name not in experiments:
        raise HrliError(
            f"unknown experiment {name!r}; choose one of: {', '.join(sorted(experiments))}"
        )
    chosen = list(experiments[name])
    if scenarios is not None:
        unknown = [s for s in scenarios if s not in {c.name for c in chosen}]
        if unknown:
            raise HrliError(f"experiment {name!r} has no scenario {unknown[0]!r}")
        chosen = [c for c in chosen if c.name in scenarios]
    if any(not 0.0 <= a <= 1.0 for a in alphas):
        raise HrliError("every alpha must lie in [0, 1]")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base = Path(root) if root is not None else None
    if log is None:
        log = sys.stderr

    compiled: dict[str, tuple[str, str]] = {}
    for scen in chosen:
        if files is not None and scen.name in files:
            compiled[scen.name] = files[scen.name]
            continue
        if compile_fn is None:
            raise HrliError(
                f"scenario {scen.name!r} has no compiled files and no compile function was given"
            )
        if base is None:
            raise HrliError(
                f"scenario {scen.name!r}: to compile it, give root, the directory of the domains"
            )
        paths = []
        for objective in ("robot", "human"):
            target = out / "compiled" / f"{name}-{scen.name}.{objective}.json"
            print(f"compiling {scen.name} ({objective}) ...", file=log)
            compile_to_file(
                compile_fn,
                [str(base / scen.domain), str(base / scen.problem), str(base / scen.task)],
                objective,
                str(target),
            )
            paths.append(str(target))
        compiled[scen.name] = (paths[0], paths[1])

    jobs: list[Job] = []
    for scen in chosen:
        rf, hf = compiled[scen.name]
        variants = VARIANTS if baselines else ("adaptive",)
        for variant in variants:
            alpha_list: list[float | None] = [None] if variant == "no-feedback" else list(alphas)
            for ai, alpha in enumerate(alpha_list):
                for run in range(runs):
                    # Paired seeds: run r at α_i uses the same seed in every variant;
                    # the no-feedback baseline reuses the seeds of the first α.
                    jobs.append(
                        Job(
                            scen,
                            rf,
                            hf,
                            variant,
                            alpha,
                            run,
                            run_seed(seed, scen.name, ai, run),
                            max_moves,
                            soups,
                            window,
                            comply,
                            stride,
                            progress,
                            human_progress,
                            live_rule,
                        )
                    )
    print(f"{name}: {len(jobs)} runs on {min(workers, MAX_WORKERS)} worker(s)", file=log)
    rows = _execute(jobs, workers, runner or _run_job)
    written = write_outputs(name, chosen, rows, out, figures=figures)
    for key, path in sorted(written.items()):
        print(f"wrote {key}: {path}", file=log)
    return ExperimentResult(out, rows, written)


def _execute(jobs: list[Job], workers: int, runner: Callable[[Job], RunRow]) -> list[RunRow]:
    workers = max(1, min(workers, MAX_WORKERS))
    if workers == 1 or len(jobs) < 2:
        return [runner(j) for j in jobs]
    # Jobs are ordered by scenario, so with contiguous chunks each worker loads
    # a scenario's two files once (hrli.runtime.simulate caches them by path).
    chunk = max(1, len(jobs) // (workers * 8))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(runner, jobs, chunksize=chunk))
