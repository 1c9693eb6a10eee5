"""'-' reads an input from standard input, once, wherever a command reads a file."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from conftest import CORNER, GRID


def hrli(*args: str, stdin: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hrli", *args], input=stdin, cwd=cwd,
                          capture_output=True, text=True, check=False)


def test_a_task_then_templates_from_stdin(tmp_path: Path) -> None:
    task = (GRID / "task.ltl").read_text()
    run = hrli("compile", str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), "-", "-o", "-",
               "-q", stdin=task, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["stats"]["states"] == 6799
    verified = hrli("verify", "-", stdin=run.stdout, cwd=tmp_path)
    assert verified.returncode == 0 and "all checks passed" in verified.stdout


def test_a_game_from_stdin(tmp_path: Path) -> None:
    run = hrli("solve", "-", stdin=(CORNER / "oddmax.pg").read_text(), cwd=tmp_path)
    assert run.returncode in (0, 1), run.stderr
    assert json.loads(run.stdout)["format"]


def test_an_error_in_stdin_has_a_position_and_stdin_counts_once(tmp_path: Path) -> None:
    bad = "players robot: place-blue\nrobot: G F bogus\n"
    run = hrli("compile", str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), "-",
               stdin=bad, cwd=tmp_path)
    assert run.returncode == 2 and "stdin.ltl:2:12" in run.stderr
    assert "Traceback" not in run.stderr
    twice = hrli("compile", "-", "-", stdin="x", cwd=tmp_path)
    assert twice.returncode == 2 and "one input file only" in twice.stderr
