"""hrli experiment keeps every finished run: Ctrl-C, then --resume, gives the uninterrupted result.

The toy kitchen of ``runtime_games`` (two templates files, a few moves per
run) stands for a real scenario, so the runs are fast and the expected
files come from the same experiment run without a break.
"""

from __future__ import annotations

import argparse
import csv
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest
import runtime_games as G

from hrli.errors import HrliError
from hrli.runtime import experiment
from hrli.runtime.experiment import Job, RunRow, Scenario, main_experiment
from hrli.runtime.readings import Recipe, SoupSpec

SCENARIO = Scenario("kitchen", "-", "-", "-", soup=SoupSpec(Recipe("==", 3), Recipe("==", 2)))
TABLE = {"toy": (SCENARIO,)}
SETTINGS: dict[str, Any] = {"alphas": (0.0, 0.05, 0.1), "runs": 4, "max_moves": 40, "soups": 10,
                            "stride": 4}
OUTPUTS = ("runs.csv", "series.csv", "summary.csv", "timeseries.csv")


def _files(tmp_path: Path) -> dict[str, tuple[str, str]]:
    robot, human = G.kitchen_docs()
    return {"kitchen": (G.write(robot, tmp_path / "k.robot.json"),
                        G.write(human, tmp_path / "k.human.json"))}


def _run(tmp_path: Path, out: Path, **more: Any) -> experiment.ExperimentResult:
    with open(tmp_path / "log.txt", "a") as log:
        return main_experiment("toy", out, files=_files(tmp_path), table=TABLE, figures=False,
                               log=log, **SETTINGS, **more)


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


class StopAfter:
    """A runner that plays ``n`` runs, then acts as Ctrl-C does."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.played: list[tuple[str, float | None, int]] = []

    def __call__(self, job: Job) -> RunRow:
        if len(self.played) == self.n:
            raise KeyboardInterrupt
        self.played.append((job.variant, job.alpha, job.run))
        return experiment._run_job(job)


class SlowRunner:
    """The default runner, slowed down so that a signal lands in the middle of the runs."""

    def __call__(self, job: Job) -> RunRow:
        time.sleep(0.15)
        return experiment._run_job(job)


def test_interrupted_then_resumed_equals_uninterrupted(tmp_path: Path) -> None:
    reference = tmp_path / "reference"
    _run(tmp_path, reference, workers=1)
    total = len(_rows(reference / "runs.csv"))
    assert total == 4 * (3 + 3 + 1)  # runs × (adaptive α's + non-adaptive α's + no-feedback)

    out = tmp_path / "out"
    stopping = StopAfter(9)
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, out, workers=1, runner=stopping)
    kept = _rows(out / "runs.csv")
    assert len(kept) == 9  # every finished run, as a valid table
    assert {(r["variant"], r["run"]) for r in kept} == {
        (v, str(n)) for v, _, n in stopping.played
    }

    again = StopAfter(10_000)
    _run(tmp_path, out, workers=1, resume=True, runner=again)
    assert len(again.played) == total - 9  # nothing is played twice
    for name in OUTPUTS:
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name


def test_resume_refuses_other_settings_and_a_fresh_start_refuses_an_unfinished_one(
    tmp_path: Path,
) -> None:
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, out, workers=1, runner=StopAfter(3))
    with pytest.raises(HrliError, match="unfinished experiment"):
        _run(tmp_path, out, workers=1)
    with open(tmp_path / "log.txt", "a") as log, pytest.raises(HrliError, match="--runs 4"):
        main_experiment("toy", out, files=_files(tmp_path), table=TABLE, figures=False,
                        log=log, resume=True, **{**SETTINGS, "runs": 5})
    with pytest.raises(HrliError, match="nothing to resume"):
        _run(tmp_path, tmp_path / "empty", resume=True)


def test_a_cut_short_last_line_is_played_again(tmp_path: Path) -> None:
    """A hard kill in the middle of a write leaves a line without its end: it is dropped."""
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, out, workers=1, runner=StopAfter(5))
    runs = out / "runs.csv"
    text = runs.read_text()
    runs.write_text(text[: text.rindex("\n", 0, len(text) - 1) + 1] + text.splitlines()[-1][:9])
    again = StopAfter(10_000)
    _run(tmp_path, out, workers=1, resume=True, runner=again)
    assert len(again.played) == 28 - 4
    assert len(_rows(runs)) == 28


def test_cli_settings_come_from_the_record_on_resume(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, out, workers=1, runner=StopAfter(2))
    ns = argparse.Namespace(name="toy", out=str(out), resume=True, runs=None, preset="paper")
    with pytest.raises(HrliError, match="was started with --alphas"):
        experiment.main_experiment_cli(ns)


def test_presets_are_the_cli_choices() -> None:
    from hrli.cli import PRESET_NAMES

    assert set(PRESET_NAMES) == set(experiment.PRESETS)
    assert experiment.PRESETS["paper"]["progress"] == 0.0  # the paper's uniform choice
    assert experiment.PRESETS["goal-directed"]["progress"] == 0.9


def test_sigint_to_a_child_keeps_finished_runs_and_resume_finishes(tmp_path: Path) -> None:
    out = tmp_path / "out"
    files = _files(tmp_path)
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_experiment_resume import SETTINGS, TABLE, SlowRunner
        from hrli.runtime.experiment import main_experiment
        main_experiment("toy", {str(out)!r}, files={files!r}, table=TABLE, figures=False,
                        workers=2, runner=SlowRunner(), **SETTINGS)
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    runs = out / "runs.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if runs.exists() and runs.read_text().count("\n") >= 4:  # header + 3 runs
            break
        time.sleep(0.05)
    os.kill(child.pid, signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode != 0
    assert "--resume" in err  # the message says how to finish
    kept = _rows(runs)
    assert 3 <= len(kept) < 28, len(kept)
    assert all(r["status"] for r in kept)  # every line is a whole run

    reference = tmp_path / "reference"
    _run(tmp_path, reference, workers=1)
    again = StopAfter(10_000)
    _run(tmp_path, out, workers=1, resume=True, runner=again)
    assert len(again.played) == 28 - len(kept)
    for name in OUTPUTS:
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name


def test_without_matplotlib_the_extra_is_named_before_any_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib now fails
    played = StopAfter(10_000)
    with open(tmp_path / "log.txt", "a") as log, pytest.raises(HrliError) as info:
        main_experiment("toy", tmp_path / "out", files=_files(tmp_path), table=TABLE,
                        log=log, runner=played, workers=1, **SETTINGS)
    assert "pip install 'hrli[experiments]'" in str(info.value)
    assert played.played == []
