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
data in :data:`EXPERIMENTS`, not code.  Compilation is the caller's: the
runtime reads only templates, so ``hrli experiment`` passes ``compile_fn``
(hrli's driver compiling both objectives from one grounding) or already
compiled ``files``.

Outputs, in ``out_dir``: ``runs.csv`` (one row per run) and ``series.csv``
(each run's metrics every ``stride`` moves), both appended run by run so an
interrupted experiment keeps every finished run and ``resume`` completes it
(hrli.runtime.runlog; ``experiment.json`` holds the settings);
``summary.csv`` (mean and standard deviation per scenario, variant and α),
``timeseries.csv`` (mean and standard deviation over runs after every
``stride`` moves), and figures drawn from those two tables: one PNG per
scenario in the style of the paper's Fig. 3, plus ``summary_<name>.png``,
each curve the mean over runs with a band of ± one standard deviation.
Per-move event logs (``events/``, with the templates they were played on
in ``compiled/``) only with ``events``.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import multiprocessing
import os
import random
import signal
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from hrli import progress as display
from hrli.errors import HrliError
from hrli.fileio import write_text_atomic
from hrli.runtime import runlog
from hrli.runtime.feedback import DEFAULT_LIVE_RULE
from hrli.runtime.readings import GoalSpec, Recipe, SoupSpec
from hrli.runtime.simulate import (
    RunResult,
    SoupsDelivered,
    simulate,
)

ALPHAS: tuple[float, ...] = tuple(round(0.01 * i, 2) for i in range(11))
VARIANTS = ("adaptive", "non-adaptive", "no-feedback")


#: ``compile_fn(inputs, robot_path, human_path)``: compile a scenario's (domain, problem,
#: task) files into the robot's and the human's templates files (the CLI passes hrli's driver).
CompileFn = Callable[[Sequence[str], str, str], object]


def default_workers() -> int:
    """The cores this process may run on (its CPU affinity), at least one."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


#: Settings of an experiment (what ``experiment.json`` records and resume compares).
SETTINGS = ("scenarios", "alphas", "runs", "max_moves", "soups", "window", "comply", "seed",
            "baselines", "stride", "progress", "human_progress", "live_rule")
#: ``hrli experiment --preset``: ``paper`` is Section V's protocol as written
#: (agents choose uniformly among allowed actions); ``goal-directed`` adds the
#: bias towards each agent's own live groups with which the cooks deliver the
#: paper's 10 soups (docs/experiments.md, "Two regimes").
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"alphas": list(ALPHAS), "runs": 10, "max_moves": 500, "soups": 10,
              "window": 100, "comply": 1.0, "seed": 0, "progress": 0.0,
              "human_progress": 0.0, "live_rule": "every-skip"},
}
PRESETS["goal-directed"] = {**PRESETS["paper"], "progress": 0.9, "human_progress": 0.9}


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


# ------------------------------------------------------------------ jobs
@dataclass(frozen=True)
class Job:
    """One run to play: a scenario's compiled templates files, the variant, α, the run and
    its seed, and the protocol's settings (picklable, for the worker processes)."""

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
    #: where to write the run's per-move event log (None: no log)
    events: str | None = None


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
        log=job.events,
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


def run_cells(r: RunRow) -> list[Any]:
    """The cells of ``r``'s line in ``runs.csv``."""
    return [r.scenario, r.variant, r.alpha, r.run, r.seed] + [r.summary[c] for c in RUN_COLUMNS]


def _runs_table(rows: Sequence[RunRow]) -> str:
    log = runlog.RunLog(Path(), RUN_COLUMNS)
    return runlog.line(log.runs_header) + "".join(runlog.line(run_cells(r)) for r in rows)


TIMESERIES_COLUMNS = ("robot", "human", "both", "feedback")


def require_figures() -> None:
    """The figures need matplotlib, the ``experiments`` extra: say so, naming the extra."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise HrliError(
            "the figures need the 'experiments' extra (matplotlib): "
            "pip install 'hrli[experiments]'"
        ) from None


def timeseries_table(rows: Sequence[RunRow]) -> str:
    """``timeseries.csv``: per scenario, variant, α and sampled move, mean and sd over runs."""
    groups: dict[tuple[str, int, float], list[RunRow]] = {}
    for r in sorted(rows, key=lambda r: (*_key(r), r.run)):
        groups.setdefault(_key(r), []).append(r)
    ts_rows = []
    for key in sorted(groups):
        g = groups[key]
        for i, (t, *_rest) in enumerate(g[0].series):
            cells = [g[0].scenario, g[0].variant, g[0].alpha, t]
            stats = [_mean_sd([r.series[i][j] for r in g]) for j in range(1, 5)]
            cells += [m for m, _, _ in stats] + [sd for _, sd, _ in stats]
            ts_rows.append(cells)
    header = ("scenario", "variant", "alpha", "move", *TIMESERIES_COLUMNS,
              *(f"{c}_sd" for c in TIMESERIES_COLUMNS))
    return _csv(ts_rows, header)


def write_outputs(
    name: str, scenarios: Sequence[Scenario], rows: list[RunRow], out: Path, figures: bool = True
) -> dict[str, Path]:
    """``runs.csv`` (sorted), ``summary.csv``, ``timeseries.csv`` and, from those, the figures."""
    rows = sorted(rows, key=lambda r: (*_key(r), r.run))
    files: dict[str, Path] = {}
    files["runs"] = out / "runs.csv"
    _write_atomic(files["runs"], _runs_table(rows))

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
    summary_text = _csv(summary_rows, header)
    _write_atomic(files["summary"], summary_text)

    files["timeseries"] = out / "timeseries.csv"
    ts_text = timeseries_table(rows)
    _write_atomic(files["timeseries"], ts_text)
    if figures:
        from hrli.runtime import plots

        # The figures are drawn from the tables just written, not from the runs.
        ts_table = list(csv.DictReader(io.StringIO(ts_text)))
        summary_table = list(csv.DictReader(io.StringIO(summary_text)))
        for scen in scenarios:
            path = out / f"fig_{name}_{scen.name}.png"
            plots.scenario_figure(scen, [r for r in ts_table if r["scenario"] == scen.name], path)
            files[f"fig_{scen.name}"] = path
        path = out / f"summary_{name}.png"
        plots.summary_figure(name, scenarios, summary_table, path)
        files["summary_png"] = path
    return files


# ------------------------------------------------------------------ entry point
def main_experiment_cli(ns: argparse.Namespace) -> int:
    """``hrli experiment NAME …`` from the CLI's Namespace; returns the exit code.

    Settings (:data:`SETTINGS`) left ``None`` come from ``ns.preset``
    (default ``paper``, :data:`PRESETS`), or with ``ns.resume`` from the
    interrupted experiment's ``experiment.json``; a setting given explicitly
    that disagrees with the recorded one is an error.  Other attributes:
    ``out``, ``workers``, ``events``, ``compile_fn`` (see :data:`CompileFn`;
    the CLI passes hrli's driver), ``root`` (the directory of the domains;
    the CLI passes the bundled one).
    """
    out = Path(getattr(ns, "out", None) or "results")
    given = {k: getattr(ns, k) for k in SETTINGS if getattr(ns, k, None) is not None}
    preset = getattr(ns, "preset", None)
    if preset is not None:
        given = {**PRESETS[preset], **given}
    if getattr(ns, "resume", False):
        settings = _recorded(out, ns.name)
        _agree(out, given, settings)
    else:
        settings = {**PRESETS["paper"], **given}
    compile_fn = getattr(ns, "compile_fn", None)
    main_experiment(
        ns.name,
        out,
        compile_fn=compile_fn,
        root=getattr(ns, "root", None),
        workers=getattr(ns, "workers", None),
        resume=bool(getattr(ns, "resume", False)),
        events=bool(getattr(ns, "events", False)),
        **settings,
    )
    return 0


def _normal(key: str, value: Any) -> Any:
    """A setting as JSON keeps it (lists, floats), so that recorded and asked compare equal."""
    if key == "alphas":
        return [float(a) for a in value]
    if key == "scenarios":
        return None if value is None else list(value)
    if key in ("comply", "progress", "human_progress") and value is not None:
        return float(value)
    return value


def _recorded(out: Path, name: str) -> dict[str, Any]:
    config = runlog.RunLog(out, RUN_COLUMNS).read_config()
    if config is None:
        raise HrliError(f"nothing to resume in {out}: it has no experiment.json")
    if config.get("experiment") != name:
        raise HrliError(
            f"{out} holds the experiment {config.get('experiment')!r}, not {name!r}"
        )
    settings: dict[str, Any] = config["settings"]
    return settings


def _agree(out: Path, asked: Mapping[str, Any], recorded: Mapping[str, Any]) -> None:
    for key in sorted(asked):
        if key in recorded and _normal(key, asked[key]) != _normal(key, recorded[key]):
            flag = "--" + key.replace("_", "-")
            raise HrliError(
                f"{out}/experiment.json was started with {flag} {recorded[key]!r}, not "
                f"{asked[key]!r}: resume with the same settings (or leave them out), or "
                "start anew in another --out"
            )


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
    workers: int | None = None,
    stride: int = 5,
    progress: float = 0.0,
    human_progress: float = 0.0,
    live_rule: str = DEFAULT_LIVE_RULE,
    figures: bool = True,
    root: str | os.PathLike[str] | None = None,
    table: Mapping[str, Sequence[Scenario]] | None = None,
    log: IO[str] | None = None,
    runner: Callable[[Job], RunRow] | None = None,
    resume: bool = False,
    events: bool = False,
) -> ExperimentResult:
    """Run experiment ``name`` ("gridworld" or "overcooked") and write CSV and figures.

    ``files`` maps a scenario name to its compiled (robot, human) JSON files;
    scenarios missing from it are compiled with ``compile_fn`` (:data:`CompileFn`, into a
    temporary directory, or ``out_dir/compiled`` with ``events``).
    ``workers`` processes play the runs (default: the cores available,
    :func:`default_workers`; 1 runs in-process).  Every finished run is
    appended to ``runs.csv`` and ``series.csv`` at once; ``resume`` runs
    only the runs those files do not have yet, with the settings recorded in
    ``experiment.json`` (which must equal the ones given).  ``events``
    writes each run's per-move log to ``out_dir/events/``.
    ``name`` may also be the CLI's ``argparse.Namespace`` (see
    :func:`main_experiment_cli`).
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
    if workers is not None and workers < 1:
        raise HrliError(f"--workers must be at least 1, not {workers}")
    if figures:
        require_figures()  # before the runs, not after them
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if log is None:
        log = sys.stderr
    settings = {key: _normal(key, value) for key, value in (
        ("scenarios", scenarios), ("alphas", alphas), ("runs", runs), ("max_moves", max_moves),
        ("soups", soups), ("window", window), ("comply", comply), ("seed", seed),
        ("baselines", baselines), ("stride", stride), ("progress", progress),
        ("human_progress", human_progress), ("live_rule", live_rule))}
    store = runlog.RunLog(out, RUN_COLUMNS)
    done = _finished_runs(store, name, settings, resume, max_moves // stride)

    plan: list[tuple[Scenario, str, float | None, int, int]] = []
    for scen in chosen:
        variants = VARIANTS if baselines else ("adaptive",)
        for variant in variants:
            alpha_list: list[float | None] = [None] if variant == "no-feedback" else list(alphas)
            for ai, alpha in enumerate(alpha_list):
                for run in range(runs):
                    # Paired seeds: run r at α_i uses the same seed in every variant;
                    # the no-feedback baseline reuses the seeds of the first α.
                    plan.append((scen, variant, alpha, run, run_seed(seed, scen.name, ai, run)))
    kept = [done[k] for k in sorted(done, key=_plan_order(plan)) if k in _keys(plan)]
    todo = [p for p in plan if (p[0].name, p[1], p[2], p[3]) not in done]

    with tempfile.TemporaryDirectory(prefix="hrli-experiment-") as scratch:
        where = out / "compiled" if events else Path(scratch)
        compiled = _compiled(name, [s for s in chosen if any(p[0] is s for p in todo)],
                             files, compile_fn, root, where, log)
        jobs = [
            Job(scen, *compiled[scen.name], variant, alpha, run, run_seed_, max_moves, soups,
                window, comply, stride, progress, human_progress, live_rule,
                events=str(_event_path(out, scen.name, variant, alpha, run)) if events else None)
            for scen, variant, alpha, run, run_seed_ in todo
        ]
        store.write_config({"experiment": name, "settings": settings, "finished": False})
        store.start([(run_cells(r), r.series) for r in kept])
        rows = list(kept)
        try:
            rows += _play(name, jobs, workers, runner or _run_job, store, len(kept), len(plan),
                          log)
        except BaseException:
            store.close()
            if todo:
                finished = len(rows) + _count_new(store)
                print(
                    f"{name}: stopped after {finished} of {len(plan)} runs; {store.runs_path} "
                    f"keeps them, and 'hrli experiment {name} --out {out} --resume' "
                    "finishes the experiment",
                    file=log,
                )
            raise
    store.close()
    written = write_outputs(name, chosen, rows, out, figures=figures)
    store.write_config({"experiment": name, "settings": settings, "finished": True})
    for key, path in sorted(written.items()):
        print(f"wrote {key}: {path}", file=log)
    return ExperimentResult(out, rows, written)


def _keys(plan: Sequence[tuple[Scenario, str, float | None, int, int]]) -> set[runlog.Key]:
    return {(s.name, v, a, r) for s, v, a, r, _ in plan}


def _plan_order(
    plan: Sequence[tuple[Scenario, str, float | None, int, int]],
) -> Callable[[runlog.Key], int]:
    index = {(s.name, v, a, r): i for i, (s, v, a, r, _) in enumerate(plan)}
    return lambda key: index.get(key, len(index))


def _count_new(store: runlog.RunLog) -> int:
    """Runs in ``runs.csv`` now, minus those it was started with (for the message)."""
    runs, _ = store.read()
    return len(runs) - store.kept


def _finished_runs(
    store: runlog.RunLog, name: str, settings: dict[str, Any], resume: bool, points: int
) -> dict[runlog.Key, RunRow]:
    """The runs already on disk (with ``resume``), after checking the recorded settings."""
    config = store.read_config()
    if not resume:
        if config is not None and not config.get("finished", True):
            raise HrliError(
                f"{store.out} holds an unfinished experiment ({config.get('experiment')}): "
                "add --resume to finish it, or choose another --out (or remove it) to start anew"
            )
        return {}
    if config is None:
        raise HrliError(f"nothing to resume in {store.out}: it has no experiment.json")
    if config.get("experiment") != name:
        raise HrliError(f"{store.out} holds the experiment {config.get('experiment')!r}, "
                        f"not {name!r}")
    _agree(store.out, settings, config["settings"])
    runs, series = store.read()
    done: dict[runlog.Key, RunRow] = {}
    for r in runs:
        key: runlog.Key = (r["scenario"], r["variant"], r["alpha"], r["run"])
        points_of = series.get(key, [])
        if len(points_of) != points:  # its series was cut short: play the run again
            continue
        summary = {c: r[c] for c in RUN_COLUMNS}
        done[key] = RunRow(r["scenario"], r["variant"], r["alpha"], r["run"], r["seed"],
                           summary, [tuple(p) for p in points_of])
    return done


def _compiled(
    name: str,
    scenarios: Sequence[Scenario],
    files: Mapping[str, tuple[str, str]] | None,
    compile_fn: CompileFn | None,
    root: str | os.PathLike[str] | None,
    where: Path,
    log: IO[str],
) -> dict[str, tuple[str, str]]:
    """The (robot, human) templates files of each scenario: given, or compiled into ``where``."""
    compiled: dict[str, tuple[str, str]] = {}
    for scen in scenarios:
        if files is not None and scen.name in files:
            compiled[scen.name] = files[scen.name]
            continue
        if compile_fn is None:
            raise HrliError(
                f"scenario {scen.name!r} has no compiled files and no compile function was given"
            )
        if root is None:
            raise HrliError(
                f"scenario {scen.name!r}: to compile it, give root, the directory of the domains"
            )
        base = Path(root)
        paths = [str(where / f"{name}-{scen.name}.{objective}.json")
                 for objective in ("robot", "human")]
        print(f"compiling {scen.name} (the robot's and the human's task) ...", file=log)
        compile_fn([str(base / scen.domain), str(base / scen.problem), str(base / scen.task)],
                   paths[0], paths[1])
        compiled[scen.name] = (paths[0], paths[1])
    return compiled


def _event_path(out: Path, scenario: str, variant: str, alpha: float | None, run: int) -> Path:
    tag = "none" if alpha is None else f"{alpha:g}"
    return out / "events" / f"{scenario}-{variant}-a{tag}-r{run}.jsonl"


def _play(
    name: str,
    jobs: list[Job],
    workers: int | None,
    runner: Callable[[Job], RunRow],
    store: runlog.RunLog,
    done: int,
    total: int,
    log: IO[str],
) -> list[RunRow]:
    """Play ``jobs``, appending each finished run to the store; a progress bar on stderr."""
    asked = default_workers() if workers is None else workers
    used = max(1, min(asked, len(jobs)))
    note = f" (only {len(jobs)} runs to play)" if used < asked else ""
    before = f", {done} done before" if done else ""
    print(f"{name}: {len(jobs)} runs{before} on {used} worker(s){note}", file=log)
    rows: list[RunRow] = []
    bar = display.bar(name, total, unit="run", initial=done)
    try:
        for row in _execute(jobs, used, runner):
            store.append(run_cells(row), row.series)
            rows.append(row)
            bar.update(1)
    finally:
        bar.close()
    return rows


def _ignore_interrupts() -> None:
    """In a worker: Ctrl-C and SIGTERM are the parent's to handle (it stops the pool)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _execute(jobs: list[Job], workers: int, runner: Callable[[Job], RunRow]) -> Iterator[RunRow]:
    """Each run's row as soon as it is finished (in any order; the outputs are sorted)."""
    if workers == 1 or len(jobs) < 2:
        for job in jobs:
            yield runner(job)
        return
    # Jobs are ordered by scenario, so each worker loads a scenario's two
    # files about once (hrli.runtime.simulate caches them by path).
    pool = multiprocessing.get_context().Pool(workers, initializer=_ignore_interrupts)
    try:
        yield from pool.imap_unordered(runner, jobs, chunksize=1)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
