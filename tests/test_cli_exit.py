"""Exit codes of failures that are not answers: internal errors, interrupts, signals.

A crash must never read as "the task cannot be met" (1) or "bad input" (2)
to a script: internal errors exit 3 with one line asking for a report (the
traceback only with ``--debug``), Ctrl-C exits 130, SIGTERM 143.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from hrli.cli import EXIT_INTERNAL, EXIT_INTERRUPTED, build_parser, main, run


def _crash(_args: argparse.Namespace) -> int:
    raise ZeroDivisionError("division by zero\nsecond line")


def _parser_with(handler: object) -> argparse.ArgumentParser:
    parser = build_parser()
    # Replace the verify command's handler: the parser and ``run`` are the real ones.
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    sub.choices["verify"].set_defaults(run=handler)
    return parser


def test_an_uncaught_exception_exits_3_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["verify", "x.json"], _parser_with(_crash)) == EXIT_INTERNAL == 3
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.count("\n") == 1, err
    assert "internal error (ZeroDivisionError: division by zero)" in err
    assert "please report" in err and "--debug" in err


def test_debug_keeps_the_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["--debug", "verify", "x.json"], _parser_with(_crash)) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "ZeroDivisionError" in err


def test_memory_error_is_a_resource_limit_not_a_bug(capsys: pytest.CaptureFixture[str]) -> None:
    def oom(_args: argparse.Namespace) -> int:
        raise MemoryError

    assert run(["verify", "x.json"], _parser_with(oom)) == 2
    err = capsys.readouterr().err
    assert "out of memory" in err and "Traceback" not in err


def test_ctrl_c_during_grounding_exits_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: object
) -> None:
    from hrli.compiler.explore import ExplorationInterrupted

    def interrupted(*_a: object, **_k: object) -> object:
        # What the explorer raises when SIGINT arrives mid-exploration.
        raise ExplorationInterrupted("interrupted: 10 states found, 3 expanded, 20 edges")

    import hrli.compiler.ground

    monkeypatch.setattr(hrli.compiler.ground, "build_state_graph", interrupted)
    grid = Path(__file__).resolve().parent.parent / "domains" / "gridworld"
    files = [str(grid / name) for name in ("domain.pddl", "problem.pddl", "task.ltl")]
    out = str(Path(str(tmp_path)) / "t.json")
    assert main(["compile", *files, "-o", out]) == EXIT_INTERRUPTED == 130
    assert not Path(out).exists()
    assert "interrupted: 10 states found" in capsys.readouterr().err
