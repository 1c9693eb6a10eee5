"""Exit codes of failures that are not answers: internal errors, interrupts, signals.

A crash must never read as "the task cannot be met" (1) or "bad input" (2)
to a script: internal errors exit 3 with one line asking for a report (the
traceback only with ``--debug``), Ctrl-C exits 130, SIGTERM 143.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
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


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_command_blocked_in_a_system_call_still_ends_on_a_signal(
    sig: signal.Signals, code: int, tmp_path: Path
) -> None:
    # Writing to a FIFO nobody reads blocks in open(); the command runs on its
    # own thread, which cannot see the exception, so hrli must end by itself.
    game = tmp_path / "g.pg"
    game.write_text("parity 1;\n0 2 0 1;\n1 3 1 0;\n")
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    proc = subprocess.Popen(
        [sys.executable, "-m", "hrli", "solve", str(game), "-o", str(fifo)],
        stderr=subprocess.PIPE, text=True,
    )
    try:
        time.sleep(2.0)
        assert proc.poll() is None
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == code, err
    assert "did not stop in time" in err and "Traceback" not in err
