"""The command line: help, exit codes, user errors without tracebacks, outputs.

Exit codes are part of the interface (docs/architecture.md §8): 0 ok, 1 negative answer,
2 user error.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import GAMES, GRID, PDDL_CORPUS, ROOT

from hrli.cli import compile_main, main


def hrli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hrli", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=False,
    )


@pytest.mark.parametrize(
    "command", ["compile", "solve", "verify", "dump", "simulate", "experiment", "play", "replay"]
)
def test_every_subcommand_has_help(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "usage: hrli" in capsys.readouterr().out


def test_hrli_compile_alias_is_compile(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        compile_main(["--help"])
    assert info.value.code == 0
    assert "--check" in capsys.readouterr().out


def test_missing_file_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "no-such-domain.pddl", "--check"]) == 2
    err = capsys.readouterr().err
    assert "no-such-domain.pddl" in err and "Traceback" not in err


def test_unknown_option_is_a_usage_error() -> None:
    with pytest.raises(SystemExit) as info:
        main(["compile", "--frobnicate"])
    assert info.value.code == 2


def test_two_task_files_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "a.ltl", tmp_path / "b.ltl"
    a.write_text("robot: G F x\n")
    b.write_text("robot: G F y\n")
    d = tmp_path / "d.pddl"
    d.write_text("(define (domain d))\n")
    assert main(["compile", str(d), str(a), str(b)]) == 2
    assert "two task files" in capsys.readouterr().err


# -- end to end on the bundled gridworld ---------------------------------------------------


def test_check_prints_a_one_line_summary() -> None:
    proc = hrli(
        "compile",
        str(GRID / "domain.pddl"),
        str(GRID / "problem.pddl"),
        str(GRID / "task.ltl"),
        "--check",
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ok:")


def test_classical_stats_on_blocks() -> None:
    blocks = PDDL_CORPUS / "blocks"
    proc = hrli(
        "compile", str(blocks / "domain.pddl"), str(blocks / "probBLOCKS-4-1.pddl"), "--stats"
    )
    assert proc.returncode == 0, proc.stderr
    stats = json.loads(proc.stdout)
    # tests/data/README.md: 125 states and 272 edges, from an independent enumeration.
    assert (stats["states"], stats["edges"]) == (125, 272)
    assert set(stats) >= {"states", "edges", "ground_actions", "fluents", "seconds"}


def test_compile_writes_schema_valid_deterministic_json(tmp_path: Path) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    outputs = []
    for seed in ("0", "12345"):
        out = tmp_path / f"t{seed}.json"
        env = {**os.environ, "PYTHONHASHSEED": seed}
        proc = hrli(
            "compile",
            str(GRID / "domain.pddl"),
            str(GRID / "problem.pddl"),
            str(GRID / "task.ltl"),
            "-o",
            str(out),
            "--no-timings",
            env=env,
        )
        assert proc.returncode == 0, proc.stderr
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1], "output differs across PYTHONHASHSEED values"
    doc = json.loads(outputs[0])
    schema = json.loads((ROOT / "hrli" / "schema" / "templates-v1.json").read_text())
    jsonschema.validate(doc, schema)
    assert doc["stats"]["states"] == 6799


def test_bad_task_file_names_line_and_column(tmp_path: Path) -> None:
    task = tmp_path / "bad.ltl"
    task.write_text(
        "players robot: place-blue remove-blue\nplayers human: place-red remove-red\n"
        "robot: G F (adj & majr)\n"
    )
    out = tmp_path / "never.json"
    proc = hrli(
        "compile", str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), str(task), "-o", str(out)
    )
    assert proc.returncode == 2
    assert f"{task}:3:" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists(), "no output file may be written on a user error"


def test_dump_shows_each_stage() -> None:
    files = [str(GRID / "domain.pddl"), str(GRID / "problem.pddl"), str(GRID / "task.ltl")]
    proc = hrli("dump", *files, "--until", "game", "--sample", "1")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    # 6,799 states as the authors' toolchain counts them (docs/architecture.md §9), 32,058
    # edges as tests/test_ground_gridworld.py counts them by hand, 18 fluents (9 cells, 2
    # colours); G F (adj & major) needs one automaton state with priorities {1, 2}.
    assert "6799 states, 32058 edges, 18 fluents" in out
    assert "automaton: 1 states" in out
    assert "priorities [1, 2]" in out
    assert "cooperative region 6799 of 6799" in out and "robot wins alone from 0" in out


def test_solve_with_a_zero_sum_solver_prints_the_regions(tmp_path: Path) -> None:
    # tiny.pg by hand: vertex 0 (robot, priority 2) can loop on itself, so the
    # robot wins there; vertex 1 (human, priority 1) loops on itself, so the
    # human wins there.
    out = tmp_path / "regions.json"
    proc = hrli("solve", str(GAMES / "tiny.pg"), "--solver", "zielonka", "-o", str(out),
                "--no-timings")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert doc["format"] == "hrli-regions" and doc["solver"] == "zielonka"
    assert doc["winning_regions"] == {"robot": [0], "human": [1]}
    assert doc["initial_vertex"] == 0


def test_solver_choices_and_help_come_from_the_registry(tmp_path: Path) -> None:
    from hrli.solver.registry import SOLVERS

    helped = hrli("solve", "--help")
    assert helped.returncode == 0
    text = " ".join(helped.stdout.split())
    for info in SOLVERS.values():
        assert f"{info.id} ({info.kind})" in text
    wrong = hrli("solve", str(GAMES / "tiny.pg"), "--solver", "nope")
    assert wrong.returncode == 2 and "invalid choice" in wrong.stderr
    # the default is the templates solver: the same file as naming it
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert hrli("solve", str(GAMES / "tiny.pg"), "-o", str(a), "--no-timings").returncode == 0
    assert hrli("solve", str(GAMES / "tiny.pg"), "--solver", "cosmo", "-o", str(b),
                "--no-timings").returncode == 0
    assert a.read_bytes() == b.read_bytes() and '"templates"' in a.read_text()
